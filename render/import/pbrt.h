#pragma once
// pbrt-v4 scene files (`.pbrt`, and most of pbrt-v3's) read into a native scene: the JSON object
// docs/scene-format.md describes. What maps to what, what is approximated and what is refused:
// docs/import.md, "pbrt-v4 scenes". In short:
//
// | pbrt                                   | native                                          |
// |----------------------------------------|-------------------------------------------------|
// | 1 unit                                 | 1 m                                             |
// | left-handed world                      | mirrored (z negated) so that the image is not   |
// | Camera perspective / realistic         | camera pinhole, thinlens / realistic (`.dat`)   |
// | Film, Sampler, Integrator              | film width, height, spp, seed; render           |
// | Shape sphere, trianglemesh, bilinear-  | shapes: sphere; mesh (top-level `meshes`,       |
// | mesh, plymesh, disk, loopsubdiv        | `transform.matrix`); mesh `file` for `.ply`     |
// | Material, MakeNamedMaterial, Texture   | materials (and image textures)                  |
// | LightSource, AreaLightSource           | lights; emissive materials                      |
//
// Include and Import files are read in place; every relative file name (Include, lensfile,
// plymesh, imagemap) is found beside the main scene file, as pbrt finds it.
//
// Errors are "file:line: message" and stop the import; what is dropped or approximated is a note
// "file:line: message", once per kind of thing (ImportOptions::strict makes the first an error).

#include <string>
#include <string_view>

#include "render/import/import.h"

namespace lensbake::render {

// The text of a pbrt scene file; `file` names it in messages and gives the folder relative file
// names are found in. import_pbrt(path) reads the file and calls this.
tl::expected<Imported, std::string> import_pbrt_text(std::string_view text, const std::string& file,
                                                     const ImportOptions& options);

}  // namespace lensbake::render
