#pragma once
// Importers: scene files of other programs (pbrt-v4 `.pbrt`, glTF 2.0 `.gltf`/`.glb`) read into
// a native scene, the JSON object docs/scene-format.md describes. `render SCENE` parses what an
// importer returns exactly as it parses a `.json` file (render/scene/scene_file.h), and `render
// convert SCENE --out scene.json` writes it: so every importer is tested through one path, and a
// user can edit what it made. What each importer maps, approximates and refuses: docs/import.md.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <tl/expected.hpp>

#include "render/scene/scene.h"

namespace lensbake::render {

struct ImportOptions {
    // The folder that file names in the native scene are written relative to: the imported
    // file's folder when rendering, the output's folder for `render convert`. Empty: the
    // imported file's folder.
    std::string paths_relative_to;
    // Every unsupported directive, parameter or extension becomes an error instead of a note.
    bool strict = false;
    // glTF: a lens file (`render --lens`): the camera becomes a realistic one with this lens,
    // its sensor sized so that the glTF camera's field of view frames the focus plane.
    std::string lens;
};

struct Imported {
    nlohmann::json scene;  // a native scene (docs/scene-format.md)
    // What was dropped or approximated, each once: "file:line: ..." (pbrt) or
    // "file: /json/pointer: ..." (glTF). `render` prints them as notes.
    std::vector<std::string> notes;
};

// The scene formats `render` reads, by the file name's extension (case ignored): `.pbrt`,
// `.gltf` and `.glb` are imported; anything else is a native scene (`.json`).
enum class SceneFormat { native, pbrt, gltf };
SceneFormat scene_format(const std::string& path);

// A `.pbrt`, `.gltf` or `.glb` file imported (its format's importer); a native file is an error.
tl::expected<Imported, std::string> import_scene(const std::string& path,
                                                 const ImportOptions& options);

// Any scene file `render` reads: a native one parsed (render/scene/scene_file.h), an imported
// one parsed from what its importer made, the import's notes first in Scene::notes. Errors in
// an imported scene's native form name the file and the key ("x.pbrt: shapes[2].radius: ...").
tl::expected<Scene, std::string> load_any_scene(const std::string& path,
                                                const ImportOptions& options);

// `render convert IN --out OUT.json`: IN imported with its file names relative to OUT's folder,
// the native scene checked by loading it as from OUT, then written to OUT (pretty, 2-space indent)
// through a temporary file and a rename, so that an OUT that was there is replaced whole or not
// at all. OUT must end in .json and must not be IN. Named meshes of more than
// kMaxInlineMeshVertices vertices (pbrt's trianglemesh) are written as binary PLY files into the
// folder OUT_STEM.meshes/ beside OUT and named by file. Returns the import's notes.
inline constexpr std::size_t kMaxInlineMeshVertices = 4096;
tl::expected<std::vector<std::string>, std::string> convert_scene(const std::string& in,
                                                                  const std::string& out,
                                                                  ImportOptions options);

// pbrt-v4 scene files (render/import/pbrt.cpp). Errors: "file:line: message".
tl::expected<Imported, std::string> import_pbrt(const std::string& path,
                                                const ImportOptions& options);

// glTF 2.0, `.gltf` (JSON and its buffers) or `.glb` (render/import/gltf.cpp). Errors:
// "file: message" or "file: /json/pointer: message".
tl::expected<Imported, std::string> import_gltf(const std::string& path,
                                                const ImportOptions& options);

}  // namespace lensbake::render
