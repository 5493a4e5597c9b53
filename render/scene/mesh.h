#pragma once
// Triangle meshes from Wavefront OBJ files (tinyobjloader): one position and one normal per
// vertex. Faces are triangulated; OBJ normals are used when every face has them (vertices are
// split where a position carries different normals), otherwise vertex normals are the
// area-weighted sum of the adjacent faces' normals.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

namespace lensbake::render {

struct TriangleMesh {
    std::string path;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;  // unit, one per position
    std::vector<glm::uvec3> triangles;
    bool normals_from_file = false;
};

// Errors: "path: message" (unreadable file, OBJ syntax, no triangles, indices out of range).
tl::expected<TriangleMesh, std::string> load_obj(const std::string& path);

// Area-weighted vertex normals: the sum of cross(e1, e2) of the faces around each vertex.
void compute_vertex_normals(TriangleMesh& mesh);

}  // namespace lensbake::render
