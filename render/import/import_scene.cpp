// The formats' dispatch, `render`'s way into any scene file, and `render convert`
// (render/import/import.h).
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <set>
#include <span>

#include <fmt/format.h>

#include "common/cache/pupil_grid_file.h"
#include "common/config/printable.h"
#include "render/import/import.h"
#include "render/scene/ply.h"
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

namespace {

// A named mesh's flat array, as the native reader reads it (render/scene/scene_file.cpp).
template <typename T>
std::vector<T> flat(const nlohmann::json& mesh, const char* key) {
    std::vector<T> out;
    if (const auto it = mesh.find(key); it != mesh.end() && it->is_array())
        for (const nlohmann::json& x : *it) out.push_back(x.get<T>());
    return out;
}

// A file name from a mesh's name: letters, digits, '-' and '_' kept, anything else '_'.
std::string file_stem(const std::string& name) {
    std::string stem;
    for (const char c : name)
        stem += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
    return stem.empty() ? "mesh" : stem;
}

// Named meshes of more than kMaxInlineMeshVertices vertices, written as binary PLY files into
// `folder` (made when needed) and named by the shapes instead: a scene of JSON numbers would be
// four times the size, slow to read, and past the scene file's limit for a large asset.
tl::expected<void, std::string> write_large_meshes(nlohmann::json& scene, const fs::path& folder,
                                                   const fs::path& relative_to) {
    const auto meshes = scene.find("meshes");
    if (meshes == scene.end() || !meshes->is_object()) return {};
    std::map<std::string, std::string> file_of;  // mesh name -> its file, relative
    std::set<std::string> stems;
    for (const auto& [name, mesh] : meshes->items()) {
        const auto positions = flat<float>(mesh, "positions");
        if (positions.size() / 3 <= kMaxInlineMeshVertices) continue;
        const auto indices = flat<std::uint32_t>(mesh, "indices");
        const auto normals = flat<float>(mesh, "normals");
        const auto uvs = flat<float>(mesh, "uvs");
        std::vector<glm::vec3> p, n;
        std::vector<glm::vec2> uv;
        std::vector<glm::uvec3> t;
        for (std::size_t i = 0; i + 2 < positions.size(); i += 3)
            p.emplace_back(positions[i], positions[i + 1], positions[i + 2]);
        for (std::size_t i = 0; i + 2 < normals.size(); i += 3)
            n.emplace_back(normals[i], normals[i + 1], normals[i + 2]);
        for (std::size_t i = 0; i + 1 < uvs.size(); i += 2) uv.emplace_back(uvs[i], uvs[i + 1]);
        for (std::size_t i = 0; i + 2 < indices.size(); i += 3)
            t.emplace_back(indices[i], indices[i + 1], indices[i + 2]);
        std::string stem = file_stem(name);
        for (int k = 2; !stems.insert(stem).second; ++k)
            stem = file_stem(name) + "-" + std::to_string(k);
        std::error_code ec;
        fs::create_directories(folder, ec);
        if (ec)
            return tl::unexpected(fmt::format("{}: cannot create the folder: {}",
                                              config::printable(folder.string()), ec.message()));
        const fs::path file = folder / (stem + ".ply");
        const std::string bytes = encode_ply(p, t, n, uv);
        if (auto written = cache::write_file_atomically(
                file.string(),
                std::span(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
            !written)
            return tl::unexpected(written.error());
        file_of.emplace(name, fs::relative(file, relative_to).generic_string());
    }
    for (const auto& [name, file] : file_of) meshes->erase(name);
    if (meshes->empty()) scene.erase("meshes");
    if (const auto shapes = scene.find("shapes"); shapes != scene.end() && shapes->is_array())
        for (nlohmann::json& shape : *shapes)
            if (const auto m = shape.find("mesh"); m != shape.end() && m->is_string())
                if (const auto it = file_of.find(m->get<std::string>()); it != file_of.end()) {
                    shape.erase("mesh");
                    shape["file"] = it->second;
                }
    return {};
}

}  // namespace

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
    // OUT's folder must exist for a name relative to it ("../x.ply") to resolve, in the import
    // (a sidecar's lens) and in the check below (the scene loaded as it will be from OUT)
    fs::create_directories(folder, ec);
    if (ec) return fail(fmt::format("cannot create its folder: {}", ec.message()));
    auto imported = import_scene(in, options);
    if (!imported) return tl::unexpected(imported.error());
    // Loaded from OUT before a byte is written (its large meshes still in it: the PLY files they
    // become read back to the same floats, tests/render_import_convert_test.cpp)
    if (auto check = parse_scene_json(imported->scene, out); !check)
        return tl::unexpected(
            fmt::format("{}: the converted scene does not load (nothing was "
                        "written): {}",
                        config::printable(in), check.error()));
    const fs::path mesh_folder = folder / (fs::path(out).stem().string() + ".meshes");
    if (auto meshes = write_large_meshes(imported->scene, mesh_folder, folder); !meshes)
        return tl::unexpected(meshes.error());
    const std::string text = imported->scene.dump(2) + "\n";
    const auto bytes = std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    if (auto written = cache::write_file_atomically(out, bytes); !written)
        return tl::unexpected(written.error());
    return std::move(imported->notes);
}

}  // namespace lensbake::render
