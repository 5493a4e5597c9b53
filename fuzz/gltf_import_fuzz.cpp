// libFuzzer target for the glTF 2.0 importer (render/import/gltf.h): the bytes are a .glb when
// they start with "glTF", else a .gltf's JSON, parsed from memory (parse_gltf: tinygltf's
// LoadBinaryFromMemory / LoadASCIIFromString behind lensbake's own checks; no file is read, so
// only data: URIs and a .glb's BIN chunk hold buffers and images). What parses is imported
// (import_gltf_file), and every primitive and image the native scene names is loaded
// (load_gltf_primitive, load_gltf_image), as a scene load would. Besides crashes, sanitizer
// reports, hangs and exceptions it checks what the importer promises:
// - an error starts with the file name ("fuzz-input.gltf: ...");
// - the native scene has a camera, and every shape names a material it defines;
// - a loaded mesh has finite positions, one unit normal per position, as many uvs or none,
//   and triangle indices inside its vertices; a texture has width x height x channels texels.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <glm/geometric.hpp>

#include "render/import/gltf.h"

namespace {

using namespace lensbake::render;

constexpr std::string_view kFile = "fuzz-input.gltf";

[[noreturn]] void broken(const char* what, const std::string& detail) {
    std::fprintf(stderr, "gltf_import_fuzz: invariant broken: %s\n%s\n", what, detail.c_str());
    std::abort();
}

void check_error(const std::string& e) {
    if (e.size() <= kFile.size() || e.compare(0, kFile.size(), kFile) != 0 ||
        e[kFile.size()] != ':')
        broken("error does not start with the file name", e);
}

void check_mesh(const TriangleMesh& m) {
    if (m.normals.size() != m.positions.size()) broken("not one normal per position", m.path);
    if (!m.uvs.empty() && m.uvs.size() != m.positions.size())
        broken("not one uv per position", m.path);
    for (const glm::vec3& p : m.positions)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            broken("position not finite", m.path);
    for (const glm::vec3& n : m.normals)
        if (!(std::abs(glm::length(n) - 1.0f) < 1e-3f)) broken("normal not unit", m.path);
    for (const glm::uvec3& t : m.triangles)
        if (t.x >= m.positions.size() || t.y >= m.positions.size() || t.z >= m.positions.size())
            broken("triangle index out of range", m.path);
}

void check_texture(const ImageTexture& t) {
    if (t.texels.size() != static_cast<std::size_t>(t.width) * t.height * t.channels)
        broken("texel count", t.path);
}

// Every {"gltf_image": I} below `value` loaded.
void load_images(const GltfFile& file, const nlohmann::json& value) {
    if (value.is_object()) {
        if (value.contains("gltf_image")) {
            auto t = load_gltf_image(file, value["gltf_image"].get<int>(), TextureDecoding::srgb);
            if (t)
                check_texture(*t);
            else
                check_error(t.error());
        }
        for (const auto& [key, v] : value.items()) load_images(file, v);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    auto file = parse_gltf(bytes, std::string(kFile), false);
    if (!file) {
        check_error(file.error());
        return 0;
    }
    auto imported = import_gltf_file(**file, {});
    if (!imported) {
        check_error(imported.error());
        return 0;
    }
    const nlohmann::json& scene = imported->scene;
    if (!scene.contains("camera")) broken("no camera", scene.dump());
    for (const nlohmann::json& shape : scene["shapes"]) {
        if (!scene["materials"].contains(shape["material"].get<std::string>()))
            broken("a shape's material is not defined", shape.dump());
        auto mesh = load_gltf_primitive(**file, shape["gltf_mesh"].get<int>(),
                                        shape["gltf_primitive"].get<int>());
        if (mesh)
            check_mesh(*mesh);
        else
            check_error(mesh.error());
    }
    load_images(**file, scene["materials"]);
    return 0;
}
