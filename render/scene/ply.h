#pragma once
// Triangle meshes from PLY files (Stanford polygon files, ASCII and binary, either byte order).
// What lensbake takes from a file: the `vertex` element's x, y, z (and nx, ny, nz when it has
// them; u, v or s, t or texture_u, texture_v as its uv), and the `face` element's vertex index
// lists (polygons triangulated as OBJ faces are, faces of fewer than 3 corners dropped). Other
// elements and properties (colours, edges, materials) are read past. Vertex normals are the
// file's when it has them, else area-weighted face normals (compute_vertex_normals).
//
// lensbake reads PLY itself. Debian has no PLY library of its own; Assimp reads PLY, but its
// loader reached an assertion (an abort) on a truncated file, and its libdraco dependency exports
// a second copy of tinygltf's symbols, which took the place of libtinygltf's in `render` and made
// the glTF importer free an invalid pointer. The format is small: a text header and a body of
// values whose layout the header gives.
//
// Checked: the `ply` magic line, a known format, every element's count against what the file's
// size can hold (an "element vertex 4000000000" in a 1 kB file is refused before anything is
// allocated), a vertex element with x, y and z, a face element with a vertex index list; then
// every value present (a number of its kind, in ASCII), every position finite and every index
// naming a vertex. Errors: "path: message" or "path:line: message" (header lines, ASCII bodies).

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <tl/expected.hpp>

#include "render/scene/mesh.h"

namespace lensbake::render {

// At most 2^28 vertices and as many faces: 12 GiB of vertex data, far past any scanned mesh.
inline constexpr std::uint64_t kMaxPlyElementCount = std::uint64_t{1} << 28;

// Reads a PLY file of at most config::kMaxMeshFileBytes.
tl::expected<TriangleMesh, std::string> load_ply(const std::string& path);

// The same, from the file's bytes; `path` names it in messages.
tl::expected<TriangleMesh, std::string> parse_ply(std::string_view bytes, const std::string& path);

// A binary little-endian PLY file of these vertices (float x, y, z; nx, ny, nz when `normals`
// has one per position; u, v when `uvs` has) and triangles (uchar 3, uint indices): what
// `render convert` writes for a large mesh. parse_ply() reads it back to the same floats.
std::string encode_ply(const std::vector<glm::vec3>& positions,
                       const std::vector<glm::uvec3>& triangles,
                       const std::vector<glm::vec3>& normals, const std::vector<glm::vec2>& uvs);

// Whether a mesh file name ends in .ply (case ignored): read as PLY, else as OBJ.
bool is_ply_file(std::string_view path);

}  // namespace lensbake::render
