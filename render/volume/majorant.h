#pragma once
// Majorants of a voxel grid: the grid's index space cut into cubic blocks (8 voxels, an OpenVDB
// leaf node, unless the grid is so large that the blocks must be coarser), each holding the
// largest value that trilinear interpolation can produce inside it, and a DDA that walks a ray
// through the blocks. Delta and ratio tracking sample free-flight distances against a block's
// majorant and skip empty blocks (majorant 0) without a single density lookup.
//
// Trilinear interpolation at a point x (index space, voxel centres at integer coordinates)
// reads the voxels floor(x) and floor(x) + 1 on each axis, so a block [o, o + B)^3 reads the
// voxels [o, o + B]^3: its majorant is the largest voxel value in the block and in the blocks
// after it along +x, +y and +z (the 2 x 2 x 2 blocks starting at it).
//
// Coarser levels (blocks of 16, 32 ... voxels) take the largest of the 2 x 2 x 2 blocks they
// cover: still majorants, looser, with fewer blocks to walk. In thin media (haze) a walk spends
// more time stepping from block to block than at tentative collisions; a medium walks the level
// whose blocks hold about one unit of majorant optical depth (render/volume/medium.cpp).
//
// Plain data, no OpenVDB: render/volume/grid_openvdb.cpp fills it from a grid's leaves and tiles.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

namespace lensbake::render {

struct MajorantGrid {
    glm::ivec3 origin{0};    // index-space voxel at the corner of block (0, 0, 0)
    int block = 8;           // voxels per block edge (a multiple of 8)
    glm::ivec3 blocks{0};    // block counts along x, y, z; 0: the grid is empty
    std::vector<float> max;  // per block, x fastest: the largest value interpolated in it

    std::size_t index(int x, int y, int z) const {
        return (static_cast<std::size_t>(z) * static_cast<std::size_t>(blocks.y) +
                static_cast<std::size_t>(y)) *
                   static_cast<std::size_t>(blocks.x) +
               static_cast<std::size_t>(x);
    }
    bool empty() const { return max.empty(); }
};

// Builds a MajorantGrid: the blocks cover the voxels [lo - 1, hi + 1] (the interpolated field is
// zero outside the open box (lo - 1, hi + 1) when every voxel outside [lo, hi] is 0).
class MajorantBuilder {
public:
    // lo, hi: inclusive bounds of the voxels that may be non-zero. The block size doubles from 8
    // until at most max_blocks blocks cover them.
    MajorantBuilder(const glm::ivec3& lo, const glm::ivec3& hi, std::size_t max_blocks = 1u << 21);

    void add_voxel(const glm::ivec3& ijk, float value);
    // A constant box of voxels [lo, hi] (inclusive), as an OpenVDB tile.
    void add_box(const glm::ivec3& lo, const glm::ivec3& hi, float value);

    // The majorants: each block's value becomes the largest of the 2 x 2 x 2 blocks from it.
    MajorantGrid finish() &&;

private:
    MajorantGrid grid_;
    void raise(int x, int y, int z, float value);
};

// The next level: blocks twice as large, each the largest of the (up to) 2 x 2 x 2 it covers.
MajorantGrid coarsen(const MajorantGrid& fine);

// Walks the blocks that o + t d crosses for t in [t0, t1] (index space; t in the caller's unit,
// d need not be unit), in order, calling visit(majorant, t_enter, t_exit) for each block with
// t_enter < t_exit; stops early when visit returns false. Returns false if it stopped early.
template <class Visit>
bool for_each_block(const MajorantGrid& g, const glm::vec3& o, const glm::vec3& d, float t0,
                    float t1, Visit&& visit) {
    if (g.empty()) return true;
    // block coordinates q(t) = (o + t d - origin) / block
    const float inv_block = 1.0f / static_cast<float>(g.block);
    const glm::vec3 q0 = (o - glm::vec3(g.origin)) * inv_block;
    const glm::vec3 dq = d * inv_block;
    // clip to the box [0, blocks]
    for (int a = 0; a < 3; ++a) {
        const float extent = static_cast<float>(g.blocks[a]);
        if (dq[a] == 0.0f) {
            if (!(q0[a] >= 0.0f && q0[a] < extent)) return true;
            continue;
        }
        const float inv = 1.0f / dq[a];
        float ta = (0.0f - q0[a]) * inv, tb = (extent - q0[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    if (!(t0 < t1)) return true;
    // the block of the entry point; the ray leaves block cell[a] along axis a at t_next[a],
    // computed from the block index each time (no accumulated error)
    int cell[3], step[3], end[3];
    float inv_dq[3], t_next[3];
    const auto next_crossing = [&](int a) {
        return (static_cast<float>(cell[a] + (step[a] > 0 ? 1 : 0)) - q0[a]) * inv_dq[a];
    };
    for (int a = 0; a < 3; ++a) {
        const float q = q0[a] + t0 * dq[a];
        cell[a] = std::clamp(static_cast<int>(std::floor(q)), 0, g.blocks[a] - 1);
        step[a] = dq[a] > 0.0f ? 1 : (dq[a] < 0.0f ? -1 : 0);
        end[a] = step[a] > 0 ? g.blocks[a] : -1;
        inv_dq[a] = step[a] != 0 ? 1.0f / dq[a] : 0.0f;
        t_next[a] = step[a] != 0 ? next_crossing(a) : std::numeric_limits<float>::infinity();
    }
    float t = t0;
    for (;;) {
        const int axis = t_next[0] < t_next[1] ? (t_next[0] < t_next[2] ? 0 : 2)
                                               : (t_next[1] < t_next[2] ? 1 : 2);
        const float t_exit = std::min(t_next[axis], t1);
        if (t_exit > t) {
            const float m = g.max[g.index(cell[0], cell[1], cell[2])];
            if (m > 0.0f && !visit(m, t, t_exit)) return false;
            t = t_exit;
        }
        if (t_next[axis] >= t1) return true;
        cell[axis] += step[axis];
        if (cell[axis] == end[axis]) return true;
        t_next[axis] = next_crossing(axis);
    }
}

}  // namespace lensbake::render
