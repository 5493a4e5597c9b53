// libFuzzer target for the pbrt importer: feeds the bytes to import_pbrt_text() as a pbrt scene
// file (render/import/pbrt.h). Besides crashes, sanitizer reports and exceptions it checks what
// the importer promises:
// - an error starts with a file name and a line ("fuzz-input.pbrt:LINE: ..." for the input
//   itself, the line inside it);
// - every note is "file:line: ..." too;
// - an imported scene holds only the top-level blocks docs/scene-format.md documents, every
//   shape names a material of its "materials" and, for a mesh, a mesh of its "meshes" whose
//   indices are triangles of its vertices; and the native reader (parse_scene) either reads it
//   or returns an error: the JSON is well formed.
// Include files, lenses, meshes and images the input names are looked up beside the
// input, taken to be tests/data/pbrt/fuzz-input.pbrt (beside the seeds): run it from the project
// root.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include "render/import/pbrt.h"
#include "render/scene/scene_file.h"

namespace {

using namespace lensbake::render;
using json = nlohmann::json;

// named as a file among the seeds, so that the names they give resolve as in the tests
constexpr std::string_view kFile = "tests/data/pbrt/fuzz-input.pbrt";

[[noreturn]] void broken(const char* what, const std::string& detail) {
    std::fprintf(stderr, "pbrt_import_fuzz: invariant broken: %s\n%s\n", what, detail.c_str());
    std::abort();
}

// "name:LINE: ...", LINE a positive number within the input when the name is the input's. An
// included file's name may hold a colon itself: for those, some ":LINE:" must follow it.
void check_located(std::string_view text, const std::string& message, const char* what) {
    const std::string prefix = std::string(kFile) + ":";
    if (message.compare(0, prefix.size(), prefix) == 0) {
        const char* after = message.c_str() + prefix.size();
        char* end = nullptr;
        const long line = std::strtol(after, &end, 10);
        if (end == after || *end != ':' || line < 1) broken(what, message);
        const long lines = 1 + std::count(text.begin(), text.end(), '\n');
        if (line > lines) broken("a line outside the input", message);
        return;
    }
    for (std::size_t colon = message.find(':'); colon != std::string::npos;
         colon = message.find(':', colon + 1)) {
        std::size_t i = colon + 1;
        while (i < message.size() && message[i] >= '0' && message[i] <= '9') ++i;
        if (i > colon + 1 && i < message.size() && message[i] == ':') return;
    }
    broken(what, message);
}

void check_scene(const json& scene) {
    static const std::set<std::string> kTopLevel = {"description", "camera", "film",   "render",
                                                    "materials",   "meshes", "shapes", "lights"};
    for (const auto& [key, value] : scene.items())
        if (!kTopLevel.count(key)) broken("an undocumented top-level key", key);
    if (!scene.contains("camera") || !scene.contains("film")) broken("no camera or film", "");
    const json& materials = scene["materials"];
    const json meshes = scene.value("meshes", json::object());
    for (const json& shape : scene["shapes"]) {
        if (!materials.contains(shape["material"].get<std::string>()))
            broken("a shape names a material that is not defined", shape.dump());
        if (!shape.contains("mesh")) continue;
        const std::string name = shape["mesh"];
        if (!meshes.contains(name)) broken("a shape names a mesh that is not defined", name);
        const json& mesh = meshes[name];
        const std::size_t vertices = mesh["positions"].size() / 3;
        if (mesh["positions"].size() % 3 != 0 || mesh["indices"].size() % 3 != 0)
            broken("positions or indices not in threes", name);
        for (const json& i : mesh["indices"])
            if (i.get<std::int64_t>() < 0 ||
                static_cast<std::size_t>(i.get<std::int64_t>()) >= vertices)
                broken("an index out of range", name);
        if (mesh.contains("normals") && mesh["normals"].size() != 3 * vertices)
            broken("not a normal per vertex", name);
        if (mesh.contains("uvs") && mesh["uvs"].size() != 2 * vertices)
            broken("not a uv per vertex", name);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto imported = import_pbrt_text(text, std::string(kFile), {});
    if (!imported) {
        check_located(text, imported.error(), "error not \"file:line: ...\"");
        return 0;
    }
    for (const std::string& note : imported->notes)
        check_located(text, note, "note not \"file:line: ...\"");
    check_scene(imported->scene);
    // the native reader takes the JSON as it takes a file: an error or a scene, never a crash
    (void)parse_scene(imported->scene.dump(), "fuzz-input.json");
    return 0;
}
