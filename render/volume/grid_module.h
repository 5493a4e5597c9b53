#pragma once
// The OpenVDB module: everything of render/volume/grid.h that needs OpenVDB, built as a shared
// module (liblensbake_vdb.so, beside the executables) from volume/grid_openvdb.cpp. The
// renderer does not link OpenVDB: volume/grid.cpp loads the module (dlopen) when a scene first
// reads a VDB grid, so that a process without VDB volumes never maps, relocates or initialises
// the library (its loading and static initialisers cost ~0.08 s per run otherwise).
//
// The module's one exported symbol, lensbake_vdb_module(), returns this table; kVdbModuleAbi
// changes whenever the table or the structs it passes change.

#include <cstdint>
#include <memory>
#include <string>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "render/frame/sample_stream.h"

namespace lensbake::render {

struct VolumeGrid;
struct VdbError;
struct MajorantGrid;

inline constexpr int kVdbModuleAbi = 2;

struct VdbModuleApi {
    int abi = kVdbModuleAbi;
    tl::expected<std::shared_ptr<const VolumeGrid>, VdbError> (*read_grid)(
        const std::string& path, const std::string& grid_name) = nullptr;
    bool (*initialized)() = nullptr;
    float (*value)(const VolumeGrid& grid, const glm::vec3& p_index) = nullptr;
    float (*delta_track)(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                         const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                         const SampleStream& samples, std::uint32_t first_dim,
                         std::uint32_t max_dims) = nullptr;
    float (*ratio_track)(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                         const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                         const SampleStream& samples, std::uint32_t first_dim,
                         std::uint32_t max_dims) = nullptr;
};

using VdbModuleEntry = const VdbModuleApi* (*)();
inline constexpr const char* kVdbModuleEntry = "lensbake_vdb_module";
inline constexpr const char* kVdbModuleFile = "liblensbake_vdb.so";

}  // namespace lensbake::render
