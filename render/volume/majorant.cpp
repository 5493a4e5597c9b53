#include "render/volume/majorant.h"

namespace lensbake::render {

namespace {

// floor(a / b) for b > 0
int floor_div(int a, int b) {
    return a >= 0 ? a / b : -((-a + b - 1) / b);
}

}  // namespace

MajorantBuilder::MajorantBuilder(const glm::ivec3& lo, const glm::ivec3& hi,
                                 std::size_t max_blocks) {
    if (hi.x < lo.x || hi.y < lo.y || hi.z < lo.z) return;  // empty
    // the voxels a non-zero interpolated value can read: [lo - 1, hi + 1]
    const glm::ivec3 first = lo - 1, last = hi + 1;
    for (int block = 8;; block *= 2) {
        glm::ivec3 origin, count;
        for (int a = 0; a < 3; ++a) {
            const int b0 = floor_div(first[a], block), b1 = floor_div(last[a], block);
            origin[a] = b0 * block;
            count[a] = b1 - b0 + 1;
        }
        const std::size_t n = static_cast<std::size_t>(count.x) *
                              static_cast<std::size_t>(count.y) * static_cast<std::size_t>(count.z);
        if (n <= max_blocks || block >= (1 << 20)) {
            grid_.origin = origin;
            grid_.block = block;
            grid_.blocks = count;
            grid_.max.assign(n, 0.0f);
            return;
        }
    }
}

void MajorantBuilder::raise(int x, int y, int z, float value) {
    if (x < 0 || y < 0 || z < 0 || x >= grid_.blocks.x || y >= grid_.blocks.y ||
        z >= grid_.blocks.z)
        return;  // outside [lo - 1, hi + 1]: the caller promised such voxels are 0
    float& m = grid_.max[grid_.index(x, y, z)];
    m = std::max(m, value);
}

void MajorantBuilder::add_voxel(const glm::ivec3& ijk, float value) {
    if (grid_.empty() || !(value > 0.0f)) return;
    const glm::ivec3 q = ijk - grid_.origin;
    raise(floor_div(q.x, grid_.block), floor_div(q.y, grid_.block), floor_div(q.z, grid_.block),
          value);
}

void MajorantBuilder::add_box(const glm::ivec3& lo, const glm::ivec3& hi, float value) {
    if (grid_.empty() || !(value > 0.0f)) return;
    glm::ivec3 b0, b1;
    for (int a = 0; a < 3; ++a) {
        b0[a] = std::max(0, floor_div(lo[a] - grid_.origin[a], grid_.block));
        b1[a] = std::min(grid_.blocks[a] - 1, floor_div(hi[a] - grid_.origin[a], grid_.block));
    }
    for (int z = b0.z; z <= b1.z; ++z)
        for (int y = b0.y; y <= b1.y; ++y)
            for (int x = b0.x; x <= b1.x; ++x) raise(x, y, z, value);
}

MajorantGrid MajorantBuilder::finish() && {
    MajorantGrid g = std::move(grid_);
    if (g.empty()) return g;
    // max over the 2 x 2 x 2 blocks from each block, one axis at a time (in place: block i takes
    // max(i, i + 1) in increasing i, so it reads i + 1 before i + 1 changes)
    const glm::ivec3 n = g.blocks;
    for (int z = 0; z < n.z; ++z)
        for (int y = 0; y < n.y; ++y)
            for (int x = 0; x + 1 < n.x; ++x)
                g.max[g.index(x, y, z)] =
                    std::max(g.max[g.index(x, y, z)], g.max[g.index(x + 1, y, z)]);
    for (int z = 0; z < n.z; ++z)
        for (int y = 0; y + 1 < n.y; ++y)
            for (int x = 0; x < n.x; ++x)
                g.max[g.index(x, y, z)] =
                    std::max(g.max[g.index(x, y, z)], g.max[g.index(x, y + 1, z)]);
    for (int z = 0; z + 1 < n.z; ++z)
        for (int y = 0; y < n.y; ++y)
            for (int x = 0; x < n.x; ++x)
                g.max[g.index(x, y, z)] =
                    std::max(g.max[g.index(x, y, z)], g.max[g.index(x, y, z + 1)]);
    return g;
}

MajorantGrid coarsen(const MajorantGrid& fine) {
    MajorantGrid g;
    if (fine.empty()) return g;
    g.origin = fine.origin;
    g.block = 2 * fine.block;
    g.blocks = (fine.blocks + 1) / 2;
    g.max.assign(static_cast<std::size_t>(g.blocks.x) * static_cast<std::size_t>(g.blocks.y) *
                     static_cast<std::size_t>(g.blocks.z),
                 0.0f);
    for (int z = 0; z < fine.blocks.z; ++z)
        for (int y = 0; y < fine.blocks.y; ++y)
            for (int x = 0; x < fine.blocks.x; ++x) {
                float& m = g.max[g.index(x / 2, y / 2, z / 2)];
                m = std::max(m, fine.max[fine.index(x, y, z)]);
            }
    return g;
}

}  // namespace lensbake::render
