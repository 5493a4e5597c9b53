#pragma once
// Triangle meshes from Wavefront OBJ files: one position, one normal and (when the file has them)
// one uv per vertex. OBJ normals are used when every face corner has one, otherwise vertex
// normals are the area-weighted sum of the adjacent faces' normals, per position. Texture
// coordinates are used when every face corner has one (`v/vt` or `v/vt/vn`), otherwise the mesh
// has none (uvs is empty). Vertices are split where one position carries different normals or
// different uvs; vertices split only for their uvs (a texture seam) keep one computed normal.
// uv is OBJ's: (u, v) of `vt u v [w]` (v = 0 if absent, w dropped), v = 0 at the bottom of the
// image (render/texture/image_texture.h).
//
// What is read (docs/scene-format.md, "Meshes"): `v x y z` (also `v x y z w` and `v x y z r g b`),
// `vn x y z`, `vt u [v [w]]` and `f` with `v`, `v/vt`, `v//vn` or `v/vt/vn` corners;
// `usemtl NAME` (the faces that follow use that material) and `mtllib FILE...` (material
// libraries, render/scene/mtl.h, read beside the OBJ file); other statements (o, g, s, l, p ...)
// carry no triangles and are skipped. Every number must be a finite float and every index name an
// element of the file; the first problem is an error "file:line: ...". Faces are triangulated in
// linear time when convex (a fan; quads along their shorter diagonal); a face that is not convex is
// ear-clipped (quadratic) up to kMaxConcaveFaceVertices vertices and refused above.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/fwd.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "render/scene/mtl.h"

namespace lensbake::render {

// The most vertices of a face that is not convex (ear clipping is quadratic or worse).
inline constexpr std::uint32_t kMaxConcaveFaceVertices = 256;

struct TriangleMesh {
    std::string path;
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;  // unit, one per position
    std::vector<glm::vec2> uvs;      // one per position, or empty (not every corner has a vt)
    std::vector<glm::uvec3> triangles;
    bool normals_from_file = false;
    // Materials (usemtl / mtllib): each triangle's group, the groups' usemtl names in order of
    // first use ("" for faces before any usemtl), and the libraries' materials. triangle_group
    // is empty when the file has no usemtl at all. A library that cannot be read, or a usemtl
    // name no library defines, is material_problem ("file:line: ..."): an error only for a
    // shape that takes its materials from the file.
    std::vector<std::uint32_t> triangle_group;
    std::vector<std::string> groups;
    std::vector<MtlMaterial> materials;
    std::vector<std::string> material_notes;  // what the libraries had that is not used
    std::string material_problem;
};

// Errors: "path: message" (unreadable, not a regular file, over config::kMaxMeshFileBytes, no
// triangles) or "path:line: message" (a malformed statement, an index out of range, a face that
// cannot be triangulated).
tl::expected<TriangleMesh, std::string> load_obj(const std::string& path);

// Corner index triples (into the face) of a polygon's triangles: a fan when it is convex (quads
// along their shorter diagonal), ear clipping up to kMaxConcaveFaceVertices corners otherwise.
// Errors name the problem only; the caller adds file and line.
tl::expected<void, std::string> triangulate_face(const std::vector<glm::dvec3>& corners,
                                                 std::vector<glm::uvec3>& out);

// n normalised; (0, 0, 1) where it has no direction (zero, not finite). In float as the
// readers always did, and again in double where float lost the length (components below 1e-19,
// whose squares underflow), so that every normal that comes back is unit.
glm::vec3 unit_normal(const glm::vec3& n);

// Area-weighted vertex normals: the sum of cross(e1, e2) of the faces around each vertex.
void compute_vertex_normals(TriangleMesh& mesh);

}  // namespace lensbake::render
