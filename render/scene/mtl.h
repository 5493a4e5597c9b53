#pragma once
// Wavefront material libraries (.mtl), as OBJ files name them (`mtllib`, `usemtl`): the values
// as written, for the scene reader to map onto the renderer's materials (scene_file.cpp,
// docs/import.md, "OBJ materials").
//
// Read: `newmtl`, `Kd`, `Ks`, `Ke`, `Tf` (colours: r [g b]), `Ns`, `Ni`, `d`, `Tr` (d = 1 - Tr),
// `illum`, `Pr`, `Pm` (the PBR extension's roughness and metallic), and the maps `map_Kd`,
// `norm`, `map_Bump` / `bump`, `map_Pr`, `map_Pm` (options such as `-s` or `-bm` before the file
// name are skipped, each listed as a note). Statements that have no counterpart here (`Ka`,
// `map_Ka`, `map_Ks`, `map_Ns`, `map_d`, `refl`, `disp`, `decal`, ...) are listed
// once each as a note with file:line and otherwise skipped. Numbers must be finite and in range
// (colours and d, Pr, Pm in [0, 1], Ns in [0, 1e4], Ni in [0, 10]), every statement must follow
// a `newmtl` and map files must exist: the first problem is an error "file:line: ...".

#include <cstddef>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

namespace lensbake::render {

struct MtlMaterial {
    std::string name;
    std::string file;      // the .mtl file, for messages
    std::size_t line = 0;  // of its newmtl
    glm::vec3 kd{0.8f}, ks{0.0f}, ke{0.0f}, tf{1.0f};
    float ns = 0.0f;
    float ni = 1.0f;
    float d = 1.0f;
    int illum = -1;                            // -1: not given
    float pr = -1.0f, pm = -1.0f;              // -1: not given (then the material is not PBR)
    std::string map_kd, norm, map_pr, map_pm;  // resolved paths; empty: none
    // map_Bump / bump: a height map in the format, a tangent-space normal map as many exporters
    // write it (Blender's among them); the scene reader looks at the image to tell which
    std::string bump;
    std::size_t bump_line = 0;
};

struct MtlLibrary {
    std::vector<MtlMaterial> materials;
    std::vector<std::string> notes;  // "file:line: ..." for what was skipped
};

// Reads one .mtl file; map files resolve against its folder.
tl::expected<MtlLibrary, std::string> load_mtl(const std::string& path);

}  // namespace lensbake::render
