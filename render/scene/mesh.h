#pragma once
// Triangle meshes from Wavefront OBJ files: one position and one normal per vertex. OBJ normals
// are used when every face has them (vertices are split where a position carries different
// normals), otherwise vertex normals are the area-weighted sum of the adjacent faces' normals.
//
// What is read (docs/scene-format.md, "Meshes"): `v x y z` (also `v x y z w` and `v x y z r g b`),
// `vn x y z`, `vt` (checked, unused) and `f` with `v`, `v/vt`, `v//vn` or `v/vt/vn` corners;
// other statements (o, g, s, usemtl, mtllib, l, p ...) carry no triangles and are skipped, and
// no other file is opened. Every number must be a finite float and every index name an element
// of the file; the first problem is an error "file:line: ...". Faces are triangulated in linear
// time when convex (a fan; quads along their shorter diagonal); a face that is not convex is
// ear-clipped (quadratic) up to kMaxConcaveFaceVertices vertices and refused above.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

namespace lensbake::render {

// The most vertices of a face that is not convex (ear clipping is quadratic or worse).
inline constexpr std::uint32_t kMaxConcaveFaceVertices = 256;

struct TriangleMesh {
    std::string path;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;  // unit, one per position
    std::vector<glm::uvec3> triangles;
    bool normals_from_file = false;
};

// Errors: "path: message" (unreadable, not a regular file, over config::kMaxMeshFileBytes, no
// triangles) or "path:line: message" (a malformed statement, an index out of range, a face that
// cannot be triangulated).
tl::expected<TriangleMesh, std::string> load_obj(const std::string& path);

// Area-weighted vertex normals: the sum of cross(e1, e2) of the faces around each vertex.
void compute_vertex_normals(TriangleMesh& mesh);

}  // namespace lensbake::render
