#include "render/scene/mesh.h"

#include <cmath>
#include <unordered_map>

#include <fmt/format.h>
#include <tiny_obj_loader.h>
#include <glm/geometric.hpp>

namespace lensbake::render {

void compute_vertex_normals(TriangleMesh& mesh) {
    mesh.normals.assign(mesh.positions.size(), glm::vec3(0.0f));
    for (const glm::uvec3& t : mesh.triangles) {
        const glm::vec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
        const glm::vec3 n = glm::cross(b - a, c - a);  // length = twice the area: area weighting
        mesh.normals[t.x] += n;
        mesh.normals[t.y] += n;
        mesh.normals[t.z] += n;
    }
    for (glm::vec3& n : mesh.normals) {
        const float len = glm::length(n);
        n = len > 0.0f ? n / len : glm::vec3(0.0f, 0.0f, 1.0f);  // unused or degenerate vertex
    }
    mesh.normals_from_file = false;
}

tl::expected<TriangleMesh, std::string> load_obj(const std::string& path) {
    tinyobj::ObjReaderConfig config;
    config.triangulate = true;
    config.vertex_color = false;
    tinyobj::ObjReader reader;
    if (!reader.ParseFromFile(path, config)) {
        std::string error = reader.Error();
        while (!error.empty() && (error.back() == '\n' || error.back() == '\r')) error.pop_back();
        return tl::unexpected(
            fmt::format("{}: cannot read OBJ: {}", path, error.empty() ? "unknown error" : error));
    }
    const tinyobj::attrib_t& attrib = reader.GetAttrib();
    const size_t position_count = attrib.vertices.size() / 3;
    const size_t normal_count = attrib.normals.size() / 3;

    // Do all faces carry normals? Only then are the file's normals used.
    bool all_normals = normal_count > 0;
    size_t index_count = 0;
    for (const tinyobj::shape_t& shape : reader.GetShapes()) {
        index_count += shape.mesh.indices.size();
        for (const tinyobj::index_t& i : shape.mesh.indices) {
            if (i.vertex_index < 0 || static_cast<size_t>(i.vertex_index) >= position_count)
                return tl::unexpected(
                    fmt::format("{}: vertex index {} out of range (the file has {} "
                                "vertices)",
                                path, i.vertex_index + 1, position_count));
            if (i.normal_index < 0 || static_cast<size_t>(i.normal_index) >= normal_count)
                all_normals = false;
        }
    }
    if (index_count < 3 || index_count % 3 != 0)
        return tl::unexpected(fmt::format("{}: no triangles", path));

    TriangleMesh mesh;
    mesh.path = path;
    mesh.triangles.reserve(index_count / 3);
    const auto position = [&](int i) {
        return glm::vec3(attrib.vertices[3 * i], attrib.vertices[3 * i + 1],
                         attrib.vertices[3 * i + 2]);
    };
    if (all_normals) {
        // one mesh vertex per distinct (position, normal) pair
        std::unordered_map<std::uint64_t, std::uint32_t> vertex_of;
        std::vector<std::uint32_t> corner;
        for (const tinyobj::shape_t& shape : reader.GetShapes()) {
            for (const tinyobj::index_t& i : shape.mesh.indices) {
                const std::uint64_t key = (static_cast<std::uint64_t>(i.vertex_index) << 32) |
                                          static_cast<std::uint32_t>(i.normal_index);
                auto [it, inserted] =
                    vertex_of.emplace(key, static_cast<std::uint32_t>(mesh.positions.size()));
                if (inserted) {
                    mesh.positions.push_back(position(i.vertex_index));
                    glm::vec3 n(attrib.normals[3 * i.normal_index],
                                attrib.normals[3 * i.normal_index + 1],
                                attrib.normals[3 * i.normal_index + 2]);
                    const float len = glm::length(n);
                    mesh.normals.push_back(len > 0.0f && std::isfinite(len) ? n / len
                                                                            : glm::vec3(0, 0, 1));
                }
                corner.push_back(it->second);
                if (corner.size() == 3) {
                    mesh.triangles.emplace_back(corner[0], corner[1], corner[2]);
                    corner.clear();
                }
            }
        }
        mesh.normals_from_file = true;
    } else {
        mesh.positions.reserve(position_count);
        for (size_t i = 0; i < position_count; ++i)
            mesh.positions.push_back(position(static_cast<int>(i)));
        for (const tinyobj::shape_t& shape : reader.GetShapes()) {
            const auto& idx = shape.mesh.indices;
            for (size_t k = 0; k + 2 < idx.size(); k += 3)
                mesh.triangles.emplace_back(idx[k].vertex_index, idx[k + 1].vertex_index,
                                            idx[k + 2].vertex_index);
        }
        compute_vertex_normals(mesh);
    }
    for (const glm::vec3& p : mesh.positions)
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            return tl::unexpected(
                fmt::format("{}: a vertex position is not a finite number", path));
    return mesh;
}

}  // namespace lensbake::render
