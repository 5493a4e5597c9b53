#pragma once
// glTF 2.0 files (`.gltf` with its buffers and images, or `.glb`), parsed by tinygltf, in three
// roles (docs/import.md, "glTF 2.0"):
// - import_gltf (render/import/import.h) turns a file's default scene into a native scene: its
//   nodes become mesh shapes, its materials principled ones, its punctual lights and its camera
//   the native ones. Geometry and images stay in the glTF file: the native scene names them
//   (docs/scene-format.md, `gltf_mesh`, `gltf_primitive`, `gltf_image`).
// - load_gltf_primitive reads one mesh primitive as a TriangleMesh, when a native scene's mesh
//   shape names it; load_gltf_image decodes one image (PNG, JPEG) as a texture.
// - GltfFiles keeps each file a scene load names, parsed once.
//
// Every problem is an error naming the file and the JSON pointer of what is wrong:
// "scene.gltf: /accessors/3/count: ...", never a crash: the JSON is checked before tinygltf sees
// it (types, required keys, a .glb's header and chunks), and every index, count, offset and
// stride is checked before a byte of a buffer is read. A node hierarchy that is not a forest
// (a cycle, or a node with two parents) is an error; it is walked without recursion. A .gltf or
// .glb file, and each external buffer or image, is read only up to a mesh file's limit
// (config::kMaxMeshFileBytes, 1 GiB).

#include <map>
#include <memory>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

#include "render/import/import.h"
#include "render/scene/mesh.h"
#include "render/texture/image_texture.h"

namespace lensbake::render {

// A parsed glTF file: tinygltf's model and the file's JSON (render/import/gltf.cpp).
struct GltfFile;

// Parses a .gltf (JSON text) or .glb (binary, told by its "glTF" magic) held in memory. `path`
// names it in messages and gives the folder its relative URIs resolve against; with
// `external_files` false, a URI naming a file is an error (only data: URIs and a .glb's BIN
// chunk are read), as when fuzzing.
tl::expected<std::shared_ptr<const GltfFile>, std::string> parse_gltf(std::string_view bytes,
                                                                      const std::string& path,
                                                                      bool external_files);

// The native scene of a parsed file (import_gltf is read_input_file + parse_gltf + this). The
// file names it writes are `file`'s path relative to options.paths_relative_to.
tl::expected<Imported, std::string> import_gltf_file(const GltfFile& file,
                                                     const ImportOptions& options);

// meshes[mesh].primitives[primitive] as a triangle mesh: POSITION, NORMAL (computed, area-
// weighted, where the file has none) and TEXCOORD_0 (as the uv of render/texture/
// image_texture.h: glTF's (s, t) read as (s, 1 - t)); indexed or not; TRIANGLES,
// TRIANGLE_STRIP or TRIANGLE_FAN. Errors "file: /pointer: message".
tl::expected<TriangleMesh, std::string> load_gltf_primitive(const GltfFile& file, int mesh,
                                                            int primitive);

// images[image] decoded (stb_image through tinygltf: PNG, JPEG; 8 or 16 bits) as a 3-channel
// texture (grey as equal R, G and B; alpha dropped).
tl::expected<ImageTexture, std::string> load_gltf_image(const GltfFile& file, int image,
                                                        TextureDecoding decoding);

// Each glTF file of one scene load, parsed on its first use (key: its canonical path). One
// thread: the scene reader's.
class GltfFiles {
public:
    tl::expected<std::shared_ptr<const GltfFile>, std::string> load(const std::string& path);

private:
    std::map<std::string, std::shared_ptr<const GltfFile>> files_;
};

}  // namespace lensbake::render
