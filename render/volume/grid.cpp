// volume/grid.h without OpenVDB: loads the OpenVDB module (volume/grid_module.h) on the first
// read_volume_grid and forwards to it. The module is looked for beside the running executable,
// then in ../lib/lensbake/ (an install), then where the build put it (LENSBAKE_VDB_MODULE); it
// stays loaded until the process ends.
#include "render/volume/grid.h"

#include <dlfcn.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common/config/input_file.h"
#include "render/volume/grid_module.h"

namespace lensbake::render {

namespace {

std::atomic<bool> module_loaded{false};

struct Module {
    const VdbModuleApi* api = nullptr;
    std::string error;  // why it could not be loaded
};

const Module& load_module() {
    static const Module module = [] {
        namespace fs = std::filesystem;
        std::vector<fs::path> candidates;
        std::error_code ec;
        const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
        if (!ec) {
            candidates.push_back(exe.parent_path() / kVdbModuleFile);
            // an installed binary: <prefix>/bin/render, <prefix>/lib/lensbake/<module>
            candidates.push_back(exe.parent_path().parent_path() / "lib" / "lensbake" /
                                 kVdbModuleFile);
        }
#ifdef LENSBAKE_VDB_MODULE
        candidates.emplace_back(LENSBAKE_VDB_MODULE);
#endif
        Module m;
        std::string tried;
        for (const fs::path& path : candidates) {
            tried += (tried.empty() ? "" : "; ") + path.string();
            if (!fs::is_regular_file(path, ec)) {
                tried += " (not there)";
                continue;
            }
            void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
            if (!handle) {
                tried += fmt::format(" ({})", ::dlerror());
                continue;
            }
            VdbModuleEntry entry = nullptr;
            void* symbol = ::dlsym(handle, kVdbModuleEntry);
            static_assert(sizeof(entry) == sizeof(symbol));
            std::memcpy(&entry, &symbol, sizeof(entry));  // a function pointer from dlsym
            const VdbModuleApi* api = entry ? entry() : nullptr;
            if (!api || api->abi != kVdbModuleAbi) {
                tried += " (not the module this renderer was built with)";
                continue;
            }
            m.api = api;
            module_loaded = true;
            return m;
        }
        m.error = fmt::format("cannot load the OpenVDB module {} (tried {}): rebuild the project",
                              kVdbModuleFile, tried);
        return m;
    }();
    return module;
}

}  // namespace

tl::expected<std::shared_ptr<const VolumeGrid>, VdbError> read_volume_grid(
    const std::string& path, const std::string& grid_name) {
    // OpenVDB opens the file by name: a FIFO or a device is refused here, before it can block
    if (auto checked = config::check_input_file(path, config::kMaxVolumeFileBytes, "volume file");
        !checked)
        return tl::unexpected(VdbError{VdbProblem::file, checked.error()});
    const Module& m = load_module();
    if (!m.api)
        return tl::unexpected(VdbError{VdbProblem::file, fmt::format("{}: {}", path, m.error)});
    return m.api->read_grid(path, grid_name);
}

bool openvdb_loaded() {
    return module_loaded.load();
}

bool openvdb_initialized() {
    return openvdb_loaded() && load_module().api->initialized();
}

float grid_value(const VolumeGrid& grid, const glm::vec3& p_index) {
    return grid.module->value(grid, p_index);
}

float delta_track(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                  const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                  const SampleStream& samples, std::uint32_t first_dim, std::uint32_t max_dims) {
    return grid.module->delta_track(grid, majorants, sigma_scale, o, d, t0, t1, samples, first_dim,
                                    max_dims);
}

float ratio_track(const VolumeGrid& grid, const MajorantGrid& majorants, float sigma_scale,
                  const glm::vec3& o, const glm::vec3& d, float t0, float t1,
                  const SampleStream& samples, std::uint32_t first_dim, std::uint32_t max_dims) {
    return grid.module->ratio_track(grid, majorants, sigma_scale, o, d, t0, t1, samples, first_dim,
                                    max_dims);
}

}  // namespace lensbake::render
