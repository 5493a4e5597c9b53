// libFuzzer target for PLY meshes (render/scene/ply.h): feeds the bytes to parse_ply(). Besides
// crashes, sanitizer reports and exceptions, it checks what the reader
// promises: an error starts with the file name; a mesh that comes back has triangles, every
// index names a vertex, every position is finite, one unit normal per vertex, and uvs for every
// vertex or none.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include <glm/geometric.hpp>

#include "render/scene/ply.h"

namespace {

constexpr std::string_view kFile = "fuzz-input.ply";

[[noreturn]] void broken(const char* what) {
    std::fprintf(stderr, "ply_mesh_fuzz: %s\n", what);
    std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    const auto mesh = lensbake::render::parse_ply(bytes, std::string(kFile));
    if (!mesh) {
        if (mesh.error().rfind(kFile, 0) != 0) broken("an error that does not name the file");
        return 0;
    }
    if (mesh->triangles.empty()) broken("a mesh without triangles");
    const std::size_t n = mesh->positions.size();
    if (mesh->normals.size() != n) broken("not one normal per vertex");
    if (!mesh->uvs.empty() && mesh->uvs.size() != n) broken("uvs for some vertices only");
    for (const glm::uvec3& t : mesh->triangles)
        if (t.x >= n || t.y >= n || t.z >= n) broken("an index past the vertices");
    for (const glm::vec3& p : mesh->positions)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            broken("a position that is not finite");
    for (const glm::vec3& v : mesh->normals)
        if (!(std::abs(glm::length(v) - 1.0f) < 1e-3f)) broken("a normal that is not unit");
    return 0;
}
