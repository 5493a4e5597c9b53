// The formats' dispatch, `render`'s way into any scene file, and `render convert`
// (render/import/import.h).
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <span>

#include <fmt/format.h>

#include "common/cache/pupil_grid_file.h"
#include "common/config/printable.h"
#include "render/import/import.h"
#include "render/scene/scene_file.h"

namespace lensbake::render {

namespace fs = std::filesystem;

SceneFormat scene_format(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".pbrt") return SceneFormat::pbrt;
    if (ext == ".gltf" || ext == ".glb") return SceneFormat::gltf;
    return SceneFormat::native;
}

tl::expected<Imported, std::string> import_scene(const std::string& path,
                                                 const ImportOptions& options) {
    switch (scene_format(path)) {
        case SceneFormat::pbrt:
            return import_pbrt(path, options);
        case SceneFormat::gltf:
            return import_gltf(path, options);
        case SceneFormat::native:
            break;
    }
    return tl::unexpected(
        fmt::format("{}: not a file to import (.pbrt, .gltf or .glb); a .json "
                    "scene is lensbake's own",
                    config::printable(path)));
}

tl::expected<Scene, std::string> load_any_scene(const std::string& path,
                                                const ImportOptions& options) {
    if (scene_format(path) == SceneFormat::native) return load_scene(path);
    auto imported = import_scene(path, options);
    if (!imported) return tl::unexpected(imported.error());
    auto scene = parse_scene_json(imported->scene, path);
    if (!scene) return tl::unexpected(scene.error());
    scene->notes.insert(scene->notes.begin(), imported->notes.begin(), imported->notes.end());
    return scene;
}

tl::expected<std::vector<std::string>, std::string> convert_scene(const std::string& in,
                                                                  const std::string& out,
                                                                  ImportOptions options) {
    const auto fail = [&](std::string message) {
        return tl::unexpected(fmt::format("--out {}: {}", config::printable(out), message));
    };
    if (scene_format(out) != SceneFormat::native || fs::path(out).extension() != ".json")
        return fail("expected a .json file name (the native scene)");
    std::error_code ec;
    if (fs::exists(out, ec) && fs::equivalent(in, out, ec))
        return fail("is the scene being converted");
    const fs::path folder = fs::absolute(fs::path(out)).parent_path();
    options.paths_relative_to = folder.string();
    auto imported = import_scene(in, options);
    if (!imported) return tl::unexpected(imported.error());
    const std::string text = imported->scene.dump(2) + "\n";
    // What is written must load as it will be loaded: from OUT, its names relative to OUT's
    // folder, which must exist for a name like "../x.ply" to resolve.
    fs::create_directories(folder, ec);
    if (ec) return fail(fmt::format("cannot create its folder: {}", ec.message()));
    if (auto check = parse_scene_json(imported->scene, out); !check)
        return tl::unexpected(
            fmt::format("{}: the converted scene does not load (nothing was "
                        "written): {}",
                        config::printable(in), check.error()));
    const auto bytes = std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    if (auto written = cache::write_file_atomically(out, bytes); !written)
        return tl::unexpected(written.error());
    return std::move(imported->notes);
}

}  // namespace lensbake::render
