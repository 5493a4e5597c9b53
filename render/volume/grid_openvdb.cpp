// The OpenVDB module (render/volume/grid_module.h): reading grids and walking them, the only
// code of the renderer that includes OpenVDB. Built as liblensbake_vdb.so, loaded on demand.
#include "render/volume/grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include <fmt/format.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>

#include "render/volume/grid_module.h"

namespace lensbake::render {

struct VolumeGridData {
    openvdb::FloatGrid::ConstPtr grid;
};

const VdbModuleApi* lensbake_vdb_api();

namespace {

constexpr float kInfinity = std::numeric_limits<float>::infinity();

void initialize_openvdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

// The matrix of a linear map, from the images of the origin and the unit vectors (exact for
// the affine maps isLinear() promises).
glm::dmat4 matrix_of(const openvdb::math::Transform& transform) {
    const openvdb::Vec3d o = transform.indexToWorld(openvdb::Vec3d(0.0, 0.0, 0.0));
    glm::dmat4 m(1.0);
    for (int a = 0; a < 3; ++a) {
        openvdb::Vec3d e(0.0, 0.0, 0.0);
        e[a] = 1.0;
        const openvdb::Vec3d column = transform.indexToWorld(e) - o;
        m[a] = glm::dvec4(column[0], column[1], column[2], 0.0);
    }
    m[3] = glm::dvec4(o[0], o[1], o[2], 1.0);
    return m;
}

glm::ivec3 to_ivec(const openvdb::Coord& c) {
    return {c.x(), c.y(), c.z()};
}

// "density (float), velocity (vec3s)"
std::string grid_list(openvdb::io::File& file) {
    std::string names;
    const openvdb::GridPtrVecPtr grids = file.readAllGridMetadata();
    for (const openvdb::GridBase::Ptr& g : *grids)
        names += fmt::format("{}{} ({})", names.empty() ? "" : ", ", g->getName(), g->valueType());
    return names.empty() ? std::string("none") : names;
}

inline float sample(const openvdb::FloatGrid::ConstUnsafeAccessor& accessor, const glm::vec3& p) {
    return openvdb::tools::BoxSampler::sample(accessor, openvdb::Vec3R(p.x, p.y, p.z));
}

bool vdb_initialized() {
    return openvdb::FloatGrid::isRegistered();
}

tl::expected<std::shared_ptr<const VolumeGrid>, VdbError> vdb_read_grid(
    const std::string& path, const std::string& grid_name) {
    initialize_openvdb();
    const auto grid_error = [&](std::string message) {
        return tl::unexpected(VdbError{VdbProblem::grid, fmt::format("{}: {}", path, message)});
    };
    openvdb::GridBase::Ptr base;
    try {
        openvdb::io::File file(path);
        file.open(false);  // read the grid whole: no memory mapping of a file that may change
        if (!file.hasGrid(grid_name))
            return grid_error(
                fmt::format("no grid named \"{}\" (grids: {})", grid_name, grid_list(file)));
        base = file.readGrid(grid_name);
        file.close();
    } catch (const std::exception& e) {
        return tl::unexpected(
            VdbError{VdbProblem::file,
                     fmt::format("{}: cannot read it as an OpenVDB file: {}", path, e.what())});
    }
    const openvdb::FloatGrid::ConstPtr grid = openvdb::gridConstPtrCast<openvdb::FloatGrid>(base);
    if (!grid)
        return grid_error(fmt::format("grid \"{}\" holds {} values, expected float", grid_name,
                                      base->valueType()));
    if (!grid->transform().isLinear())
        return grid_error(fmt::format("grid \"{}\" has a {} transform, expected a linear one",
                                      grid_name, grid->transform().mapType()));
    if (grid->background() != 0.0f)
        return grid_error(fmt::format(
            "grid \"{}\" has background {}, expected 0 (a density must vanish outside it)",
            grid_name, grid->background()));

    // Every value, active or not (interpolation reads both): finite, >= 0; the bounds of those
    // above 0.
    openvdb::CoordBBox bounds;  // empty
    float max_value = 0.0f;
    for (auto it = grid->cbeginValueAll(); it; ++it) {
        const float v = *it;
        if (!std::isfinite(v) || v < 0.0f)
            return grid_error(fmt::format(
                "grid \"{}\" has the value {} at voxel [{}, {}, {}] (expected finite values >= 0)",
                grid_name, v, it.getCoord().x(), it.getCoord().y(), it.getCoord().z()));
        if (v == 0.0f) continue;
        openvdb::CoordBBox box;
        it.getBoundingBox(box);
        bounds.expand(box);
        max_value = std::max(max_value, v);
    }
    if (!(max_value > 0.0f))
        return grid_error(fmt::format("grid \"{}\" is empty (no value above 0)", grid_name));

    auto out = std::make_shared<VolumeGrid>();
    out->file = path;
    out->name = grid_name;
    out->world_from_index = matrix_of(grid->transform());
    out->index_min = to_ivec(bounds.min());
    out->index_max = to_ivec(bounds.max());
    out->max_value = max_value;
    MajorantBuilder majorants(out->index_min, out->index_max);
    for (auto it = grid->cbeginValueAll(); it; ++it) {
        const float v = *it;
        if (!(v > 0.0f)) continue;
        if (it.isVoxelValue()) {
            majorants.add_voxel(to_ivec(it.getCoord()), v);
        } else {
            openvdb::CoordBBox box;
            it.getBoundingBox(box);
            majorants.add_box(to_ivec(box.min()), to_ivec(box.max()), v);
        }
    }
    out->majorants.push_back(std::move(majorants).finish());
    // coarser levels until a level is at most 2 blocks across
    const auto widest = [](const glm::ivec3& n) { return std::max({n.x, n.y, n.z}); };
    while (widest(out->majorants.back().blocks) > 2)
        out->majorants.push_back(coarsen(out->majorants.back()));
    out->data = std::make_shared<const VolumeGridData>(VolumeGridData{grid});
    out->module = lensbake_vdb_api();
    return out;
}

float vdb_value(const VolumeGrid& grid, const glm::vec3& p_index) {
    const auto accessor = grid.data->grid->getConstUnsafeAccessor();
    return sample(accessor, p_index);
}

// Tentative collisions form a Poisson process of rate sigma_bar(t), piecewise constant over the
// blocks: the majorant optical depth between two of them is exponential(1). One such depth is
// drawn per tentative collision and spent across blocks, so that a block the walk crosses costs
// no random number of its own. visit(t, sigma_bar) handles a tentative collision and returns
// false to stop the walk. Returns false when it ran out of random numbers (k reached max_dims).
template <class Visit>
bool tentative_collisions(const MajorantGrid& majorants, float sigma_scale, const glm::vec3& o,
                          const glm::vec3& d, float t0, float t1, const SampleStream& samples,
                          std::uint32_t first_dim, std::uint32_t max_dims, std::uint32_t& k,
                          Visit&& visit) {
    bool enough = true;
    const auto next_depth = [&] {  // room for a depth and the visit's own random number?
        enough = k + 2 <= max_dims;
        return enough;
    };
    if (!next_depth()) return false;
    float depth = -std::log1p(-samples.uniform(first_dim + k++));  // exponential(1)
    for_each_block(majorants, o, d, t0, t1, [&](float majorant, float ta, float tb) {
        const float sigma_bar = majorant * sigma_scale;
        if (!(sigma_bar > 0.0f)) return true;
        for (float t = ta;;) {
            const float block_depth = sigma_bar * (tb - t);
            if (depth >= block_depth) {  // the next tentative collision lies beyond this block
                depth -= block_depth;
                return true;
            }
            t += depth / sigma_bar;
            if (!visit(t, sigma_bar)) return false;
            if (!next_depth()) return false;
            depth = -std::log1p(-samples.uniform(first_dim + k++));
        }
    });
    return enough;
}

float vdb_delta_track(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                      const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                      const SampleStream& samples, std::uint32_t first_dim,
                      std::uint32_t max_dims) {
    const auto accessor = grid.data->grid->getConstUnsafeAccessor();
    std::uint32_t k = 0;
    float result = kInfinity;
    // a tentative collision is real with probability sigma / sigma_bar
    const bool enough =
        tentative_collisions(majorants, sigma_scale, o, d, t0, t1, samples, first_dim, max_dims, k,
                             [&](float t, float sigma_bar) {
                                 const float sigma = sigma_scale * sample(accessor, o + t * d);
                                 if (samples.uniform(first_dim + k++) * sigma_bar < sigma) {
                                     result = t;
                                     return false;
                                 }
                                 return true;
                             });
    return enough || result < kInfinity ? result : -1.0f;
}

float vdb_ratio_track(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                      const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                      const SampleStream& samples, std::uint32_t first_dim,
                      std::uint32_t max_dims) {
    const auto accessor = grid.data->grid->getConstUnsafeAccessor();
    std::uint32_t k = 0;
    float transmittance = 1.0f;
    const bool enough =
        tentative_collisions(majorants, sigma_scale, o, d, t0, t1, samples, first_dim, max_dims, k,
                             [&](float t, float sigma_bar) {
                                 const float sigma = sigma_scale * sample(accessor, o + t * d);
                                 // the null-collision fraction; sigma <= sigma_bar but for rounding
                                 transmittance *= std::max(0.0f, 1.0f - sigma / sigma_bar);
                                 if (transmittance < 0.1f) {
                                     // Russian roulette: go on with probability T, as 1 (E = T * 1
                                     // + (1 - T) * 0)
                                     if (!(samples.uniform(first_dim + k++) < transmittance)) {
                                         transmittance = 0.0f;
                                         return false;
                                     }
                                     transmittance = 1.0f;
                                 }
                                 return true;
                             });
    return enough ? transmittance : 0.0f;
}

}  // namespace

const VdbModuleApi* lensbake_vdb_api() {
    static const VdbModuleApi api{kVdbModuleAbi, vdb_read_grid,   vdb_initialized,
                                  vdb_value,     vdb_delta_track, vdb_ratio_track};
    return &api;
}

}  // namespace lensbake::render

extern "C" const lensbake::render::VdbModuleApi* lensbake_vdb_module() {
    return lensbake::render::lensbake_vdb_api();
}
