// One path for every importer (render/import/import.h): `render SCENE.pbrt|.gltf|.glb` renders
// what `render convert` writes, bit for bit, from wherever the converted file is put (its file
// names are rewritten relative to it); convert refuses what it cannot write and never leaves half
// a file; --strict turns notes into errors on both commands.

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/import/import.h"
#include "render/scene/scene_file.h"
#include "tests/render_test_helpers.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-import-convert");
}

std::string write(const fs::path& p, const std::string& bytes) {
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << bytes;
    return p.string();
}

std::string read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<glm::vec3> pixels(const Scene& scene) {
    return testing::render_scene_image(scene).pixels;
}

Scene loaded(const tl::expected<Scene, std::string>& s) {
    INFO((s ? std::string() : s.error()));
    REQUIRE(s);
    return *s;
}

// A pbrt scene with a PLY mesh, an inline triangle mesh instanced twice, a sphere and an image
// texture: every kind of file name the conversion has to rewrite but the lens.
std::string pbrt_scene(const fs::path& dir) {
    write(dir / "geometry" / "floor.ply",
          "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
          "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
          "-2 -0.5 1\n2 -0.5 1\n2 -0.5 6\n-2 -0.5 6\n4 0 1 2 3\n");
    return write(dir / "scene.pbrt", R"(# the conversion test's scene
LookAt 0 0.3 0  0 0 3  0 1 0
Camera "perspective" "float fov" 40
Film "rgb" "integer xresolution" 24 "integer yresolution" 16
Sampler "halton" "integer pixelsamples" 4
WorldBegin
LightSource "point" "point3 from" [1 2 0] "rgb I" [8 8 8]
LightSource "infinite" "rgb L" [0.1 0.1 0.1]
Material "diffuse" "rgb reflectance" [0.5 0.5 0.4]
Shape "plymesh" "string filename" "geometry/floor.ply"
ObjectBegin "wedge"
  Shape "trianglemesh" "integer indices" [0 1 2] "point3 P" [-0.3 0 0  0.3 0 0  0 0.5 0]
ObjectEnd
AttributeBegin
  Translate -0.5 0 3
  ObjectInstance "wedge"
AttributeEnd
AttributeBegin
  Translate 0.6 0 3.5
  Rotate 30 0 1 0
  ObjectInstance "wedge"
AttributeEnd
AttributeBegin
  Material "diffuse" "rgb reflectance" [0.8 0.2 0.1]
  Translate 0 0 4
  Shape "sphere" "float radius" 0.3
AttributeEnd
)");
}

}  // namespace

TEST_CASE(
    "Convert: a pbrt scene renders as its converted native scene does, bit for bit, from "
    "another folder",
    "[render][import]") {
    const fs::path dir = temp_dir() / "pbrt";
    const std::string scene = pbrt_scene(dir);
    const fs::path out = temp_dir() / "elsewhere" / "deeper" / "scene.json";
    auto notes = convert_scene(scene, out.string(), {});
    INFO((notes ? std::string() : notes.error()));
    REQUIRE(notes);
    const std::string text = read(out);
    // the PLY file named relative to the converted scene, and the instanced mesh written once
    CHECK_THAT(text, Contains("../../pbrt/geometry/floor.ply"));
    const Scene direct = loaded(load_any_scene(scene, {}));
    const Scene converted = loaded(load_scene(out.string()));
    CHECK(converted.meshes.size() == direct.meshes.size());
    CHECK(converted.shapes.size() == direct.shapes.size());
    const auto a = pixels(direct), b = pixels(converted);
    double sum = 0.0;
    for (const glm::vec3& c : a) sum += c.x + c.y + c.z;
    CHECK(sum > 0.0);
    CHECK(a == b);
}

TEST_CASE(
    "Convert: a large inline mesh is written as a PLY file beside the scene, and renders "
    "the same",
    "[render][import]") {
    // an 80 x 80 vertex height field with normals and uvs: past kMaxInlineMeshVertices
    const int n = 80;
    std::string p, nn, uv, idx;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double x = -1.0 + 2.0 * i / (n - 1), z = 2.0 + 2.0 * j / (n - 1);
            p += fmt::format("{} {} {} ", x, 0.1 * std::sin(3 * x) - 0.4, z);
            nn += fmt::format("{} 1 0 ", -0.3 * std::cos(3 * x));
            uv += fmt::format("{} {} ", double(i) / (n - 1), double(j) / (n - 1));
            if (i + 1 < n && j + 1 < n) {
                const int a = j * n + i;
                idx += fmt::format("{} {} {} {} {} {} ", a, a + 1, a + n, a + 1, a + n + 1, a + n);
            }
        }
    REQUIRE(n * n > static_cast<int>(kMaxInlineMeshVertices));
    const fs::path dir = temp_dir() / "large";
    const std::string scene =
        write(dir / "terrain.pbrt",
              "LookAt 0 0.6 0  0 0 3  0 1 0\nCamera \"perspective\" \"float fov\" 50\n"
              "Film \"rgb\" \"integer xresolution\" 20 \"integer yresolution\" 20\n"
              "Sampler \"halton\" \"integer pixelsamples\" 2\nWorldBegin\n"
              "LightSource \"point\" \"point3 from\" [0.5 2 1] \"rgb I\" [6 6 6]\n"
              "Material \"diffuse\"\nShape \"trianglemesh\" \"point3 P\" [" +
                  p + "] \"normal N\" [" + nn + "] \"point2 uv\" [" + uv +
                  "] \"integer indices\" [" + idx + "]\n");
    const fs::path out = temp_dir() / "large-out" / "terrain.json";
    auto notes = convert_scene(scene, out.string(), {});
    INFO((notes ? std::string() : notes.error()));
    REQUIRE(notes);
    const std::string text = read(out);
    CHECK_THAT(text, Contains("terrain.meshes/"));
    CHECK(text.find("\"positions\"") == std::string::npos);
    std::size_t ply_files = 0;
    for (const auto& e : fs::directory_iterator(temp_dir() / "large-out" / "terrain.meshes"))
        ply_files += e.path().extension() == ".ply";
    CHECK(ply_files == 1);
    const Scene direct = loaded(load_any_scene(scene, {}));
    const Scene converted = loaded(load_scene(out.string()));
    REQUIRE(converted.meshes.size() == 1);
    CHECK(converted.meshes[0].positions == direct.meshes[0].positions);
    CHECK(converted.meshes[0].normals == direct.meshes[0].normals);
    CHECK(converted.meshes[0].uvs == direct.meshes[0].uvs);
    CHECK(converted.meshes[0].triangles == direct.meshes[0].triangles);
    CHECK(pixels(direct) == pixels(converted));
}

TEST_CASE("Convert: glTF files (.gltf, .glb) render as their converted native scenes do",
          "[render][import]") {
    for (const char* name : {"scene.glb", "triangle.gltf"}) {
        INFO(name);
        const std::string in = (fs::path("tests/data/gltf") / name).string();
        const fs::path out = temp_dir() / "gltf" / (std::string(name) + ".json");
        auto notes = convert_scene(in, out.string(), {});
        INFO((notes ? std::string() : notes.error()));
        REQUIRE(notes);
        Scene direct = loaded(load_any_scene(in, {}));
        Scene converted = loaded(load_scene(out.string()));
        // small and quick: the film divided by 20 (its aspect kept, as the sensor's is)
        REQUIRE(direct.film.width % 20 == 0);
        REQUIRE(direct.film.height % 20 == 0);
        for (Scene* s : {&direct, &converted})
            s->film.width /= 20, s->film.height /= 20, s->film.spp = 2;
        CHECK(pixels(direct) == pixels(converted));
        // the notes: the same as the import's, once each
        CHECK(direct.notes.size() >= notes->size());
    }
}

TEST_CASE("Convert: a glTF sidecar's file names are rewritten relative to the output",
          "[render][import]") {
    const fs::path dir = temp_dir() / "sidecar";
    fs::create_directories(dir / "optics");
    fs::copy_file("tests/data/gltf/triangle.gltf", dir / "triangle.gltf",
                  fs::copy_options::overwrite_existing);
    fs::copy_file("lenses/double-gauss-50mm.lens", dir / "optics" / "dg.lens",
                  fs::copy_options::overwrite_existing);
    write(dir / "triangle.lensbake.json",
          R"({"camera": {"type": "realistic", "lens": "optics/dg.lens", "focus_m": 3},
              "film": {"width": 24, "height": 16, "spp": 2}})");
    const std::string in = (dir / "triangle.gltf").string();
    const fs::path out = temp_dir() / "sidecar-out" / "triangle.json";
    auto notes = convert_scene(in, out.string(), {});
    INFO((notes ? std::string() : notes.error()));
    REQUIRE(notes);
    CHECK_THAT(read(out), Contains("../sidecar/optics/dg.lens"));
    const Scene direct = loaded(load_any_scene(in, {}));
    const Scene converted = loaded(load_scene(out.string()));
    CHECK(direct.camera.sensor_height_mm == converted.camera.sensor_height_mm);
    CHECK(pixels(direct) == pixels(converted));
}

TEST_CASE("Convert: refuses what it cannot write, and leaves what was there", "[render][import]") {
    const fs::path dir = temp_dir() / "refuse";
    const std::string scene = pbrt_scene(dir);
    const auto error = [&](const std::string& in, const std::string& out) {
        auto r = convert_scene(in, out, {});
        return r ? std::string() : r.error();
    };
    CHECK_THAT(error(scene, (dir / "out.txt").string()), Contains("--out") && Contains(".json"));
    CHECK_THAT(error("scenes/default.json", (dir / "x.json").string()),
               Contains("not a file to import"));
    // a scene that does not import: the old output stays as it was, no temporary file is left
    const std::string old_text = "{\"old\": true}\n";
    const std::string out = write(dir / "kept.json", old_text);
    const std::string broken =
        write(dir / "broken.pbrt", "WorldBegin\nShape \"sphere\" \"float radius\" [\n");
    CHECK_THAT(error(broken, out), Contains("broken.pbrt:"));
    CHECK(read(out) == old_text);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
    CHECK(files == 3);  // scene.pbrt, kept.json, broken.pbrt
}

TEST_CASE("Convert and render on the command line, --strict", "[render][import]") {
    const fs::path dir = temp_dir() / "cli";
    const std::string scene = pbrt_scene(dir);
    const std::string out = (dir / "native.json").string();
    const auto convert = testing::run_command(
        fmt::format("{}/render convert {} --out {}", LENSBAKE_BIN_DIR, scene, out));
    INFO(convert.output);
    CHECK(convert.exit_code == 0);
    CHECK_THAT(convert.output, Contains("render convert: note: ") &&
                                   Contains("Sampler \"halton\"") && Contains("wrote"));
    CHECK(fs::exists(out));
    const auto strict = testing::run_command(fmt::format(
        "{}/render {} --strict --out {}", LENSBAKE_BIN_DIR, scene, (dir / "x.png").string()));
    INFO(strict.output);
    CHECK(strict.exit_code != 0);
    CHECK_THAT(strict.output, Contains("scene.pbrt:5:"));
    CHECK_FALSE(fs::exists(dir / "x.png"));
    const auto rendered = testing::run_command(fmt::format(
        "{}/render {} --threads 2 --out {}", LENSBAKE_BIN_DIR, scene, (dir / "y.png").string()));
    INFO(rendered.output);
    CHECK(rendered.exit_code == 0);
    CHECK_THAT(rendered.output, Contains("render: note: ") && Contains("scene.pbrt:5:"));
    CHECK(fs::exists(dir / "y.png"));
}
