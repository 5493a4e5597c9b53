#pragma once
// A float grid of an OpenVDB file, ready to render: the grid itself (opaque), its index -> world
// transform, the bounds of its non-zero values and its majorants (render/volume/majorant.h),
// and the tracking estimators that walk it.
//
// OpenVDB is not linked into the renderer: reading the first grid loads the OpenVDB module
// (render/volume/grid_module.h: liblensbake_vdb.so, which links the library) and initialises
// OpenVDB (openvdb::initialize(), once per process). Nothing else does, so a process that
// renders no VDB volume never loads, let alone initialises, the library.
//
// A grid is checked when it is read: a float grid (not double, vector, bool ...), a linear
// (affine) transform, background 0, and every value finite and >= 0; at least one value > 0.
//
// Index space: voxel centres at integer coordinates; values are interpolated trilinearly
// (openvdb::tools::BoxSampler), and are zero beyond the voxels [index_min - 1, index_max + 1].

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "render/frame/sample_stream.h"
#include "render/volume/majorant.h"

namespace lensbake::render {

struct VolumeGridData;  // the OpenVDB grid (volume/grid_openvdb.cpp)
struct VdbModuleApi;    // volume/grid_module.h

struct VolumeGrid {
    std::string file;
    std::string name;
    glm::dmat4 world_from_index{1.0};        // the file's transform (affine)
    glm::ivec3 index_min{0}, index_max{-1};  // inclusive bounds of the voxels with a value > 0
    float max_value = 0.0f;
    // majorants[0]: blocks of 8 voxels (the leaf nodes; coarser if the grid is huge); each next
    // level twice as coarse, down to a few blocks across
    std::vector<MajorantGrid> majorants;
    std::shared_ptr<const VolumeGridData> data;
    const VdbModuleApi* module = nullptr;  // the functions that read `data`
};

// Which key of the scene's volume a reading problem concerns: the file (cannot be opened, not a
// VDB file) or the grid (absent, not a float grid, bad values or transform).
enum class VdbProblem { file, grid };

struct VdbError {
    VdbProblem key = VdbProblem::file;
    std::string message;  // "path: what is wrong"
};

// Reads the float grid `grid_name` of the VDB file at `path` (loading the OpenVDB module and
// initialising OpenVDB first; a module that cannot be loaded is a VdbProblem::file error).
tl::expected<std::shared_ptr<const VolumeGrid>, VdbError> read_volume_grid(
    const std::string& path, const std::string& grid_name);

// Whether this process has loaded the OpenVDB module.
bool openvdb_loaded();

// Whether OpenVDB has been initialised in this process (its float grid type is registered);
// false while the module is not loaded.
bool openvdb_initialized();

// The interpolated value at an index-space point.
float grid_value(const VolumeGrid& grid, const glm::vec3& p_index);

// --- tracking along an index-space ray o + t d, t in (t0, t1) ------------------------------------
// t is in the caller's unit (scene metres; d is the scene direction mapped to index space, not
// unit); sigma_scale turns a grid value into an extinction coefficient per unit of t;
// `majorants` is one of grid.majorants (any level gives the same expectation). The random
// numbers are samples.uniform(first_dim + k), k = 0, 1, ... < max_dims; a walk that would need
// more (an optical depth of thousands) ends as absorbed.

// Delta tracking (Woodcock): the distance to the first real collision, sampled with density
// sigma(t) exp(-integral sigma); +infinity when the ray leaves (t1) first; -1 when it ran out of
// random numbers (treat as absorbed).
float delta_track(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                  const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                  const SampleStream& samples, std::uint32_t first_dim, std::uint32_t max_dims);

// Ratio tracking (Novak et al. 2014): an unbiased estimate of the transmittance
// exp(-integral sigma) over (t0, t1), the product of (1 - sigma / majorant) over tentative
// collisions, with Russian roulette once it falls below 0.1.
float ratio_track(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                  const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                  const SampleStream& samples, std::uint32_t first_dim, std::uint32_t max_dims);

}  // namespace lensbake::render
