// The pbrt-v4 importer (render/import/pbrt.h; docs/import.md, "pbrt-v4 scenes"): a pbrt scene
// and its hand-written native twin render the same image through a real lens, with what pbrt
// shows on the right on the right; the directives map to the native keys docs/scene-format.md
// documents; bad input is an error naming file:line; what is not supported is a note, once,
// and an error under strict.

#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include "common/image/image_io.h"
#include "common/image/metrics.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/import/pbrt.h"
#include "render/scene/scene_file.h"
#include "tests/render_test_helpers.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-import-pbrt");
}

std::string write(const std::string& name, const std::string& text) {
    const fs::path p = temp_dir() / name;
    std::ofstream(p) << text;
    return p.string();
}

std::string scene_path(const std::string& name = "scene.pbrt") {
    return (temp_dir() / name).string();
}

Imported import_ok(const std::string& text, ImportOptions options = {}) {
    auto r = import_pbrt_text(text, scene_path(), options);
    INFO(text);
    INFO((r ? std::string() : r.error()));
    REQUIRE(r);
    return std::move(*r);
}

// Messages with the temporary folder left out: "scene.pbrt:3: ...".
std::string relative(std::string text) {
    const std::string dir = temp_dir().string() + "/";
    for (std::size_t at; (at = text.find(dir)) != std::string::npos;) text.erase(at, dir.size());
    return text;
}

std::string error_of(const std::string& text, ImportOptions options = {}) {
    auto r = import_pbrt_text(text, scene_path(), options);
    return r ? std::string() : relative(r.error());
}

std::string notes_of(const Imported& imported) {
    std::string notes;
    for (const std::string& n : imported.notes) notes += n + "\n";
    return relative(notes);
}

image::Image render_scene(const Scene& scene) {
    return testing::render_scene_image(scene);
}

Scene parse(const std::string& text, const std::string& name) {
    auto s = parse_scene(text, (temp_dir() / name).string());
    INFO(text);
    INFO((s ? std::string() : s.error()));
    REQUIRE(s);
    return std::move(*s);
}

// A red sphere at pbrt +x (on the image's right in pbrt) and a blue one at -x, lit by an
// environment and a distant light from above and behind the camera, through a double Gauss.
constexpr const char* kSpheres = R"(# two spheres through a real lens
LookAt 0 0 0  0 0 1  0 1 0
Camera "realistic" "string lensfile" "double-gauss-50mm.dat"
    "float aperturediameter" 8 "float focusdistance" 3
Film "rgb" "integer xresolution" 32 "integer yresolution" 32 "float diagonal" 24
    "string filename" "spheres.exr"
Sampler "zsobol" "integer pixelsamples" 16
Integrator "volpath" "integer maxdepth" 3
WorldBegin
LightSource "infinite" "rgb L" [0.2 0.2 0.2]
LightSource "distant" "point3 from" [0 1 -1] "point3 to" [0 0 0] "rgb L" [2 2 2]
AttributeBegin
  Material "diffuse" "rgb reflectance" [0.8 0.1 0.1]
  Translate 0.3 0 3
  Shape "sphere" "float radius" 0.2
AttributeEnd
AttributeBegin
  Material "diffuse" "rgb reflectance" [0.1 0.1 0.8]
  Translate -0.3 0.1 3
  Shape "sphere" "float radius" 0.15
AttributeEnd
)";

// The same scene written natively: z negated (pbrt is left-handed), the sensor 24 mm across
// its diagonal.
std::string spheres_twin() {
    const double side = 24.0 / std::sqrt(2.0);
    return fmt::format(R"({{
  "camera": {{"type": "realistic", "lens": "double-gauss-50mm.dat", "aperture_mm": 8,
             "focus_m": 3, "sensor_mm": [{0:.17g}, {0:.17g}], "position": [0, 0, 0],
             "look_at": [0, 0, -1], "up": [0, 1, 0]}},
  "film": {{"width": 32, "height": 32, "spp": 16}},
  "render": {{"integrator": "path", "max_depth": 3}},
  "materials": {{"red": {{"type": "diffuse", "albedo": [0.8, 0.1, 0.1]}},
                "blue": {{"type": "diffuse", "albedo": [0.1, 0.1, 0.8]}}}},
  "shapes": [{{"type": "sphere", "center": [0.3, 0, -3], "radius": 0.2, "material": "red"}},
             {{"type": "sphere", "center": [-0.3, 0.1, -3], "radius": 0.15, "material": "blue"}}],
  "lights": [{{"type": "environment", "radiance": 0.2}},
             {{"type": "distant", "direction": [0, 0.7071067811865476, 0.7071067811865476],
              "irradiance": 2, "angle_deg": 0}}]
}})",
                       side);
}

// Red minus blue, summed over a half of the image.
double red_minus_blue(const image::Image& img, bool right_half) {
    double sum = 0.0;
    for (int y = 0; y < img.height; ++y)
        for (int x = right_half ? img.width / 2 : 0; x < (right_half ? img.width : img.width / 2);
             ++x)
            sum += img.at(x, y).x - img.at(x, y).z;
    return sum;
}

}  // namespace

TEST_CASE(
    "pbrt import: a scene and its native twin render the same image, pbrt's right on the "
    "right",
    "[render][import][pbrt]") {
    fs::copy_file(LENSBAKE_SOURCE_DIR "/tests/data/lenses/double-gauss-50mm.dat",
                  temp_dir() / "double-gauss-50mm.dat", fs::copy_options::overwrite_existing);
    const Imported imported = import_ok(kSpheres);
    CAPTURE(imported.scene.dump(2));
    const Scene from_pbrt = parse(imported.scene.dump(), "spheres-imported.json");
    const Scene twin = parse(spheres_twin(), "spheres-twin.json");
    const image::Image a = render_scene(from_pbrt);
    const image::Image b = render_scene(twin);
    REQUIRE(a.width == 32);
    REQUIRE(a.height == 32);
    // the same rays and the same scene, up to the last bits of converted numbers
    const auto rmse = image::rmse(a, b);
    REQUIRE(rmse);
    double mean = 0.0;
    for (const glm::vec3& c : b.pixels) mean += (c.x + c.y + c.z) / 3.0;
    mean /= static_cast<double>(b.pixels.size());
    CHECK(mean > 0.01);
    CHECK(*rmse <= 0.02 * mean);
    // the red sphere (pbrt +x) is on the right, the blue one on the left
    CHECK(red_minus_blue(a, true) > 0.0);
    CHECK(red_minus_blue(a, false) < 0.0);
    // the film's filename is noted, not an error
    CHECK_THAT(notes_of(imported), Contains("scene.pbrt:6: Film: filename"));
}

// A floor (a triangle mesh), a one-sided light above it facing down (a bilinear patch), a red
// cube from a PLY file at pbrt +x and a blue instanced tetrahedron at -x, seen from above.
constexpr const char* kMeshes = R"(LookAt 0 1.5 -3  0 0.3 0  0 1 0
Camera "perspective" "float fov" 40
Film "rgb" "integer xresolution" 32 "integer yresolution" 32
Sampler "zsobol" "integer pixelsamples" 16
Integrator "path" "integer maxdepth" 2
WorldBegin
LightSource "infinite" "rgb L" [0.05 0.05 0.05]
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [6 6 6]
  Shape "bilinearmesh" "point3 P" [-0.5 2 -0.5  0.5 2 -0.5  -0.5 2 0.5  0.5 2 0.5]
AttributeEnd
Material "diffuse" "rgb reflectance" [0.5 0.5 0.5]
Shape "trianglemesh" "point3 P" [-3 0 -3  3 0 -3  3 0 3  -3 0 3] "integer indices" [0 1 2 0 2 3]
AttributeBegin
  Material "diffuse" "rgb reflectance" [0.8 0.1 0.1]
  Translate 0.4 0 0
  Scale 0.4 0.4 0.4
  Shape "plymesh" "string filename" "cube.ply"
AttributeEnd
ObjectBegin "tetra"
  Material "diffuse" "rgb reflectance" [0.1 0.1 0.8]
  Shape "trianglemesh" "point3 P" [0 0 0  1 0 0  0 1 0  0 0 1]
    "integer indices" [0 2 1  0 1 3  0 3 2  1 2 3]
ObjectEnd
AttributeBegin
  Translate -0.8 0 0
  Scale 0.5 0.5 0.5
  ObjectInstance "tetra"
AttributeEnd
)";

// The same, natively: z negated; the floor a quad, the light a quad light facing down.
std::string meshes_twin() {
    const double f_mm = (24.0 / std::sqrt(2.0)) / 2.0 / std::tan(glm::radians(20.0));
    const glm::dvec3 eye(0.0, 1.5, 3.0), target(0.0, 0.3, 0.0);
    const glm::dvec3 forward = glm::normalize(target - eye);
    const glm::dvec3 sensor = eye - forward * (f_mm * 1e-3);
    return fmt::format(R"({{
  "camera": {{"type": "pinhole", "focal_length_mm": {0:.17g}, "sensor_mm": [{1:.17g}, {1:.17g}],
             "position": [{2:.17g}, {3:.17g}, {4:.17g}],
             "look_at": [{5:.17g}, {6:.17g}, {7:.17g}], "up": [0, 1, 0]}},
  "film": {{"width": 32, "height": 32, "spp": 16}},
  "render": {{"integrator": "path", "max_depth": 2}},
  "materials": {{"grey": {{"type": "diffuse", "albedo": 0.5}},
                "red": {{"type": "diffuse", "albedo": [0.8, 0.1, 0.1]}},
                "blue": {{"type": "diffuse", "albedo": [0.1, 0.1, 0.8]}}}},
  "meshes": {{"tetra": {{"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
                       "indices": [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]}}}},
  "shapes": [
    {{"type": "quad", "corner": [-3, 0, 3], "edge_u": [6, 0, 0], "edge_v": [0, 0, -6],
     "material": "grey"}},
    {{"type": "mesh", "file": "cube.ply", "material": "red",
     "transform": {{"matrix": [0.4, 0, 0, 0.4,  0, 0.4, 0, 0,  0, 0, -0.4, 0,  0, 0, 0, 1]}}}},
    {{"type": "mesh", "mesh": "tetra", "material": "blue",
     "transform": {{"matrix": [0.5, 0, 0, -0.8,  0, 0.5, 0, 0,  0, 0, -0.5, 0,  0, 0, 0, 1]}}}}],
  "lights": [{{"type": "environment", "radiance": 0.05}},
             {{"type": "quad", "corner": [0.5, 2, 0.5], "edge_u": [-1, 0, 0],
              "edge_v": [0, 0, -1], "radiance": 6}}]
}})",
                       f_mm, 24.0 / std::sqrt(2.0), sensor.x, sensor.y, sensor.z,
                       sensor.x + forward.x, sensor.y + forward.y, sensor.z + forward.z);
}

TEST_CASE(
    "pbrt import: meshes, a PLY file, an instance and a one-sided light render as their "
    "native twin",
    "[render][import][pbrt]") {
    fs::copy_file(LENSBAKE_SOURCE_DIR "/tests/data/ply/cube-ascii.ply", temp_dir() / "cube.ply",
                  fs::copy_options::overwrite_existing);
    const Imported imported = import_ok(kMeshes);
    CAPTURE(imported.scene.dump(2));
    const image::Image a = render_scene(parse(imported.scene.dump(), "meshes-imported.json"));
    const image::Image b = render_scene(parse(meshes_twin(), "meshes-twin.json"));
    const auto rmse = image::rmse(a, b);
    REQUIRE(rmse);
    double mean = 0.0;
    for (const glm::vec3& c : b.pixels) mean += (c.x + c.y + c.z) / 3.0;
    mean /= static_cast<double>(b.pixels.size());
    CHECK(mean > 0.01);
    CHECK(*rmse <= 0.05 * mean);
    // the red cube (pbrt +x) on the right, the blue tetrahedron on the left
    CHECK(red_minus_blue(a, true) > 0.0);
    CHECK(red_minus_blue(a, false) < 0.0);
    // the light is one-sided: turned to face up (ReverseOrientation), it leaves the floor dark
    std::string flipped = kMeshes;
    flipped.insert(flipped.find("  AreaLightSource"), "  ReverseOrientation\n");
    const image::Image up = render_scene(parse(import_ok(flipped).scene.dump(), "flipped.json"));
    double mean_up = 0.0;
    for (const glm::vec3& c : up.pixels) mean_up += (c.x + c.y + c.z) / 3.0;
    mean_up /= static_cast<double>(up.pixels.size());
    CHECK(mean_up < 0.5 * mean);
}

TEST_CASE("pbrt import: perspective cameras, fov on the shorter axis, and the thin lens",
          "[render][import][pbrt]") {
    const Imported wide = import_ok(R"(LookAt 1 2 3  1 2 4  0 1 0
Camera "perspective" "float fov" 40
Film "rgb" "integer xresolution" 64 "integer yresolution" 32
WorldBegin
)");
    const json& c = wide.scene["camera"];
    CHECK(c["type"] == "pinhole");
    // the shorter axis (height) spans the fov
    const double h = c["sensor_mm"][1].get<double>();
    const double f = c["focal_length_mm"].get<double>();
    CHECK(2.0 * std::atan(h / 2.0 / f) == Approx(glm::radians(40.0)));
    CHECK(c["sensor_mm"][0].get<double>() == Approx(2.0 * h));
    // the pinhole at pbrt's eye (1, 2, -3 mirrored); the sensor f behind it
    CHECK(c["position"][2].get<double>() == Approx(-3.0 + f * 1e-3));
    CHECK(c["look_at"][2].get<double>() < c["position"][2].get<double>());
    CHECK(wide.scene["film"]["width"] == 64);
    CHECK(parse(wide.scene.dump(), "wide.json").camera.position_m.x == Approx(1.0));

    const Imported thin = import_ok(R"(Camera "perspective" "float fov" 30
    "float lensradius" 0.01 "float focaldistance" 2
Film "rgb" "integer xresolution" 16 "integer yresolution" 16
WorldBegin
)");
    const json& t = thin.scene["camera"];
    CHECK(t["type"] == "thinlens");
    CHECK(t["aperture_mm"].get<double>() == Approx(20.0));
    const double s_i = t["sensor_mm"][0].get<double>() / 2.0 / std::tan(glm::radians(15.0));
    CHECK(t["focus_m"].get<double>() == Approx(2.0 + s_i * 1e-3));
    CHECK(1.0 / t["focal_length_mm"].get<double>() == Approx(1.0 / 2000.0 + 1.0 / s_i));
    parse(thin.scene.dump(), "thin.json");

    // the realistic camera's diaphragm is clamped to the lens's stop, as pbrt clamps it; a bad
    // lens file is an error at its own line
    fs::copy_file(LENSBAKE_SOURCE_DIR "/tests/data/lenses/double-gauss-50mm.dat",
                  temp_dir() / "double-gauss-50mm.dat", fs::copy_options::overwrite_existing);
    const Imported wide_open =
        import_ok(R"(Camera "realistic" "string lensfile" "double-gauss-50mm.dat"
    "float aperturediameter" 1000
WorldBegin
)");
    CHECK(wide_open.scene["camera"]["aperture_mm"].get<double>() < 100.0);
    CHECK_THAT(notes_of(wide_open), Contains("scene.pbrt:2: Camera \"realistic\": "
                                             "aperturediameter 1000 mm is wider than the lens's "
                                             "stop"));
    write("broken.dat", "# a lens\n35 abc 1.5 20\n");
    CHECK_THAT(error_of("Camera \"realistic\" \"string lensfile\" \"broken.dat\"\nWorldBegin"),
               StartsWith("scene.pbrt:1: broken.dat:2: "));

    // pbrt-v3 files often mirror the camera themselves (Scale -1 1 1): then pbrt's image shows
    // world -x on the right, as the native camera does unmirrored, and the world is not mirrored
    const Imported v3 = import_ok(R"(Scale -1 1 1
LookAt 0 0 -5  0 0 0  0 1 0
Camera "perspective"
WorldBegin
Translate 1 0 2
Shape "sphere"
)");
    CHECK(v3.scene["camera"]["look_at"][2].get<double>() >
          v3.scene["camera"]["position"][2].get<double>());
    CHECK(v3.scene["shapes"][0]["center"] == json({1.0, 0.0, 2.0}));
}

TEST_CASE("pbrt import: meshes, instances, transforms and ReverseOrientation",
          "[render][import][pbrt]") {
    const Imported imported = import_ok(R"(WorldBegin
Shape "trianglemesh" "point3 P" [0 0 0 1 0 0 0 1 0] "integer indices" [0 1 2]
    "normal N" [0 0 1 0 0 1 0 0 1] "point2 uv" [0 0 1 0 0 1]
AttributeBegin
  ReverseOrientation
  Translate 1 2 3
  Shape "bilinearmesh" "point3 P" [0 0 0 1 0 0 0 1 0 1 1 0]
AttributeEnd
ObjectBegin "tri"
  Scale 2 2 2
  Shape "trianglemesh" "point3 P" [0 0 0 1 0 0 0 1 0]
ObjectEnd
Translate 5 0 0
ObjectInstance "tri"
Translate 5 0 0
ObjectInstance "tri"
)");
    const json& s = imported.scene;
    CAPTURE(s.dump(2));
    REQUIRE(s["shapes"].size() == 4);
    REQUIRE(s["meshes"].size() == 3);
    const json& first = s["meshes"][s["shapes"][0]["mesh"].get<std::string>()];
    CHECK(first["indices"] == json({0, 1, 2}));
    CHECK(first["normals"].size() == 9);
    CHECK(first["uvs"].size() == 6);
    // the world mirrored: z negated in every transform
    CHECK(s["shapes"][0]["transform"]["matrix"] ==
          json({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1}));
    // the patch: two triangles, wound the other way under ReverseOrientation
    const json& patch = s["meshes"][s["shapes"][1]["mesh"].get<std::string>()];
    CHECK(patch["indices"] == json({0, 3, 1, 0, 2, 3}));
    CHECK(s["shapes"][1]["transform"]["matrix"][11] == -3.0);
    // both instances name one mesh, each placed by its own transform
    CHECK(s["shapes"][2]["mesh"] == s["shapes"][3]["mesh"]);
    CHECK(s["shapes"][2]["transform"]["matrix"][0] == 2.0);
    CHECK(s["shapes"][2]["transform"]["matrix"][3] == 5.0);
    CHECK(s["shapes"][3]["transform"]["matrix"][3] == 10.0);
    // a disk: 64 sectors of one triangle each, wound to face +z as pbrt's disk does
    const Imported disk = import_ok("WorldBegin\nShape \"disk\" \"float radius\" 2");
    const json& d = disk.scene["meshes"][disk.scene["shapes"][0]["mesh"].get<std::string>()];
    REQUIRE(d["indices"].size() == 64 * 3);
    const auto vertex = [&](int i) {
        const int k = d["indices"][i].get<int>();
        return glm::dvec3(d["positions"][3 * k], d["positions"][3 * k + 1],
                          d["positions"][3 * k + 2]);
    };
    CHECK(glm::cross(vertex(1) - vertex(0), vertex(2) - vertex(0)).z > 0.0);
    // pbrt's default material
    const std::string m = s["shapes"][0]["material"];
    CHECK(s["materials"][m] == json({{"type", "diffuse"}, {"albedo", 0.5}}));
}

TEST_CASE("pbrt import: materials, named materials, textures, lights", "[render][import][pbrt]") {
    write("wood.png", "");  // only its existence is checked by the importer
    const Imported imported = import_ok(R"(WorldBegin
Texture "wood" "spectrum" "imagemap" "string filename" "wood.png"
MakeNamedMaterial "gold" "string type" "conductor" "spectrum eta" "metal-Au-eta"
    "spectrum k" "metal-Au-k" "float roughness" 0.01
MakeNamedMaterial "glass" "string type" "dielectric" "float eta" 1.33
MakeNamedMaterial "coat" "string type" "coateddiffuse" "rgb reflectance" [0.2 0.4 0.6]
    "float roughness" 0.0625
MakeNamedMaterial "floor" "string type" "diffuse" "texture reflectance" "wood"
MakeNamedMaterial "old" "string type" "matte" "rgb Kd" [0.3 0.3 0.3]
NamedMaterial "gold"
Shape "sphere"
NamedMaterial "glass"
Shape "sphere"
NamedMaterial "coat"
Shape "sphere"
NamedMaterial "floor"
Shape "sphere"
NamedMaterial "old"
Shape "sphere"
Material "mirror" "rgb Kr" [0.9 0.8 0.7]
Shape "sphere"
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [4 3 2] "float scale" 2
  Shape "sphere" "float radius" 0.1
AttributeEnd
LightSource "point" "point3 from" [1 2 3] "rgb I" [5 5 5]
LightSource "spot" "point3 from" [0 1 0] "point3 to" [0 0 1] "float coneangle" 20
    "float conedelta" 4 "blackbody I" 3000
)");
    const json& s = imported.scene;
    CAPTURE(s.dump(2));
    const auto material_of = [&](int shape) {
        return s["materials"][s["shapes"][shape]["material"].get<std::string>()];
    };
    CHECK(material_of(0)["type"] == "conductor");
    CHECK(material_of(0)["eta"][2].get<double>() == Approx(1.5085));
    CHECK(material_of(0)["roughness"].get<double>() == Approx(std::pow(0.01, 0.25)));
    CHECK(material_of(1) == json({{"type", "dielectric"}, {"ior", 1.33}, {"roughness", 0.0}}));
    CHECK(material_of(2)["type"] == "principled");
    CHECK(material_of(2)["metallic"] == 0);
    CHECK(material_of(2)["roughness"].get<double>() == Approx(0.5));
    CHECK(material_of(3)["albedo"]["texture"] == "wood.png");
    CHECK(material_of(3)["albedo"]["decoding"] == "srgb");
    CHECK(material_of(4) == json({{"type", "diffuse"}, {"albedo", 0.3}}));
    CHECK(material_of(5)["tint"] == json({0.9, 0.8, 0.7}));
    CHECK(material_of(6)["type"] == "emissive");
    CHECK(material_of(6)["radiance"] == json({8.0, 6.0, 4.0}));
    // vroughness alone (a fuzzer's finding: it pointed a message at a parameter not given)
    const Imported v_only =
        import_ok("WorldBegin\nMaterial \"conductor\" \"float vroughness\" 0.01\nShape \"sphere\"");
    CHECK_THAT(notes_of(v_only), Contains("scene.pbrt:2: material \"conductor\": anisotropic"));
    const json& point = s["lights"][0];
    CHECK(point["position"] == json({1.0, 2.0, -3.0}));
    const json& spot = s["lights"][1];
    CHECK(spot["type"] == "spot");
    CHECK(spot["direction"][2].get<double>() == Approx(-1.0 / std::sqrt(2.0)));
    CHECK(spot["cone_delta_deg"] == 4.0);
    // a blackbody is a colour of luminance 1, warm at 3000 K
    CHECK(spot["intensity"][0].get<double>() > spot["intensity"][2].get<double>());
    // every key is one the native reader knows (the texture file is empty: not read here)
    json renderable = s;
    renderable["materials"][s["shapes"][3]["material"].get<std::string>()]["albedo"] = 0.5;
    parse(renderable.dump(), "materials.json");
}

TEST_CASE(
    "pbrt import: file names are found beside the main file and written relative to "
    "paths_relative_to",
    "[render][import][pbrt]") {
    fs::create_directories(temp_dir() / "models");
    write("models/bunny.ply", "ply\n");
    const std::string text =
        "WorldBegin\nShape \"plymesh\" \"string filename\" "
        "\"models/bunny.ply\"\n";
    CHECK(import_ok(text).scene["shapes"][0]["file"] == "models/bunny.ply");
    ImportOptions out_elsewhere;
    out_elsewhere.paths_relative_to = (temp_dir() / "out").string();
    CHECK(import_ok(text, out_elsewhere).scene["shapes"][0]["file"] == "../models/bunny.ply");
}

TEST_CASE("pbrt import: Include files are read in place; cycles and missing files are errors",
          "[render][import][pbrt]") {
    write("inc-geometry.pbrt", "Shape \"sphere\" \"float radius\" 0.5\n");
    const Imported imported = import_ok(
        "WorldBegin\nInclude \"inc-geometry.pbrt\"\n"
        "Import \"inc-geometry.pbrt\"\n");
    CHECK(imported.scene["shapes"].size() == 2);

    write("cycle-a.pbrt", "# a\nInclude \"cycle-b.pbrt\"\n");
    write("cycle-b.pbrt", "\n\nInclude \"cycle-a.pbrt\"\n");
    const std::string cycle = error_of("WorldBegin\nInclude \"cycle-a.pbrt\"\n");
    CHECK_THAT(cycle, Contains("cycle-b.pbrt:3: Include cycle: cycle-a.pbrt includes "
                               "cycle-b.pbrt includes cycle-a.pbrt"));
    CHECK_THAT(error_of("WorldBegin\n\nInclude \"nowhere.pbrt\"\n"),
               Contains("scene.pbrt:3: Include \"nowhere.pbrt\"") && Contains("nowhere.pbrt"));
    // an error in an included file names that file and its line
    write("inc-bad.pbrt", "\nShape \"sphere\" \"float radius\" \"big\"\n");
    CHECK_THAT(error_of("WorldBegin\nInclude \"inc-bad.pbrt\"\n"),
               Contains("inc-bad.pbrt:2: ") && Contains("\"big\" is not a float value"));
}

TEST_CASE("pbrt import: bad input is an error naming file and line", "[render][import][pbrt]") {
    struct Case {
        const char* text;
        const char* error;
    };
    const Case cases[] = {
        {"WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0",
         "scene.pbrt:2: Shape: "
         "parameter \"P\": '[' is "
         "never closed"},
        {"WorldBegin\nShape \"sphere", "scene.pbrt:2: a string is not closed"},
        {"LookAt 0 0 0 0 0", "scene.pbrt:1: the file ends in the middle of LookAt"},
        {"WorldBegin\n\nShape \"sphere\" \"float radius\" \"one\"",
         "scene.pbrt:3: Shape: parameter \"float radius\": \"one\" is not a float value"},
        {"WorldBegin\nShape \"sphere\" \"integer radius\" 1",
         "scene.pbrt:2: parameter \"radius\": expected a float, got \"integer radius\""},
        {"WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\n"
         "  \"integer indices\" [0 1 2 1]",
         "scene.pbrt:3: Shape \"trianglemesh\": 4 indices is not a multiple of 3"},
        {"WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\n"
         "  \"integer indices\" [0 1 7]",
         "scene.pbrt:3: Shape \"trianglemesh\": index 7 is out of range (there are 3 vertices)"},
        {"WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0]",
         "scene.pbrt:2: parameter \"point3 P\": expected a multiple of 3 numbers, got 5 values"},
        {"WorldBegin\nShape \"trianglemesh\" \"integer indices\" [0 1.5 2]",
         "scene.pbrt:2: Shape: parameter \"integer indices\": 1.5 is not an integer"},
        {"Film \"rgb\" \"integer xresolution\" 100000",
         "scene.pbrt:1: Film: xresolution 100000 is not in [1, 16384] pixels"},
        {"Sampler \"halton\" \"integer pixelsamples\" 0",
         "scene.pbrt:1: Sampler: pixelsamples 0 is not in [1, 1e6]"},
        {"WorldBegin\nShape \"plymesh\" \"string filename\" \"missing.ply\"", "scene.pbrt:2: "},
        {"WorldBegin\nTexture \"t\" \"spectrum\" \"imagemap\" \"string filename\" \"no.png\"",
         "scene.pbrt:2: "},
        {"Camera \"realistic\" \"string lensfile\" \"no-such-lens.dat\"\nWorldBegin",
         "scene.pbrt:1: "},
        {"WorldBegin\nScale 1 2 1\nShape \"sphere\"",
         "scene.pbrt:3: Shape \"sphere\": under a non-uniform scale"},
        {"WorldBegin\nAttributeEnd", "scene.pbrt:2: AttributeEnd without a matching begin"},
        {"WorldBegin\nNamedMaterial \"nope\"\nShape \"sphere\"",
         "scene.pbrt:2: NamedMaterial \"nope\" is never defined"},
        {"WorldBegin\nObjectInstance \"nope\"", "scene.pbrt:2: ObjectInstance: no object"},
        {"Shpe \"sphere\"", "scene.pbrt:1: unknown directive 'Shpe' (did you mean 'Shape'?)"},
        {"Shape \"sphere\"", "scene.pbrt:1: Shape before WorldBegin"},
        {"WorldBegin\nShape \"sphere\" \"float radius\" 1e999",
         "scene.pbrt:2: Shape: parameter \"radius\": expected a finite number, got '1e999'"},
        {"WorldBegin\nLightSource \"infinite\" \"string filename\" \"no-sky.exr\"",
         "scene.pbrt:2: "},
        {"WorldBegin\nShape \"sphere\" \"float radius\"",
         "scene.pbrt:2: Shape: parameter "
         "\"radius\" has no value"},
        {"WorldBegin\nShape \"sphere\" \"radius\" 1",
         "scene.pbrt:2: Shape: expected a parameter \"type name\", got \"radius\""},
        {"WorldBegin\nFilm \"rgb\"", "scene.pbrt:2: Film after WorldBegin"},
        {"WorldBegin\nShape \"plymesh\" \"string filename\" \"\xff.ply\"",
         "scene.pbrt:2: the file name \"\\xff.ply\" is not UTF-8"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        const std::string e = error_of(c.text);
        CHECK_THAT(e, StartsWith(c.error));
    }
    // the missing files are named
    CHECK_THAT(error_of("WorldBegin\nShape \"plymesh\" \"string filename\" \"missing.ply\""),
               Contains("missing.ply"));
}

TEST_CASE(
    "pbrt import: what is not supported is a note, once, with file:line; strict makes it "
    "an error",
    "[render][import][pbrt]") {
    const std::string text =
        "PixelFilter \"gaussian\" \"float xradius\" 2\n"
        "WorldBegin\n"
        "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\n"
        "Shape \"sphere\" \"float radius\" 1 \"float foo\" 3\n"
        "MakeNamedMedium \"fog2\" \"string type\" \"homogeneous\"\n";
    const Imported imported = import_ok(text);
    const std::string notes = notes_of(imported);
    CAPTURE(notes);
    CHECK_THAT(notes, Contains("scene.pbrt:1: PixelFilter is not supported"));
    CHECK_THAT(notes, Contains("scene.pbrt:3: MakeNamedMedium is not supported (ignored) (2 "
                               "times)"));
    CHECK_THAT(notes, Contains("scene.pbrt:4: Shape \"sphere\": parameter \"float foo\" is not "
                               "supported"));
    CHECK(std::count_if(imported.notes.begin(), imported.notes.end(), [](const std::string& n) {
              return n.find("MakeNamedMedium") != std::string::npos;
          }) == 1);

    // a UTF-8 byte order mark is not a directive
    CHECK(import_ok("\xEF\xBB\xBFWorldBegin\nShape \"sphere\"").scene["shapes"].size() == 1);

    // the interface material bounds media: its shapes are left out, with one note
    const Imported bounds = import_ok(
        "WorldBegin\n"
        "MakeNamedMaterial \"edge\" \"string type\" \"interface\"\n"
        "NamedMaterial \"edge\"\nShape \"sphere\"\n"
        "Material \"interface\"\nShape \"sphere\"\n");
    CHECK(bounds.scene["shapes"].empty());
    CHECK_THAT(notes_of(bounds), Contains("scene.pbrt:2: the \"interface\" material (a medium "
                                          "boundary): its shapes are left out (2 times)"));

    ImportOptions strict;
    strict.strict = true;
    CHECK_THAT(error_of(text, strict),
               StartsWith("scene.pbrt:1: PixelFilter is not supported (ignored) (an error: "
                          "strict import)"));
}

TEST_CASE("pbrt import: the seeds of the fuzzer import", "[render][import][pbrt]") {
    int seeds = 0;
    for (const auto& entry : fs::directory_iterator(LENSBAKE_SOURCE_DIR "/tests/data/pbrt")) {
        if (entry.path().extension() != ".pbrt") continue;
        ++seeds;
        CAPTURE(entry.path().string());
        // every seed is a valid scene (the fuzzer mutates them from there)
        auto r = import_pbrt(entry.path().string(), {});
        CHECK((r ? std::string() : r.error()) == "");
    }
    CHECK(seeds >= 3);
}

TEST_CASE(
    "pbrt import: a one-sided area light on a parallelogram is a native quad light facing "
    "pbrt's normal",
    "[render][import][pbrt]") {
    // a patch in pbrt's y = 2 plane wound so that its normal is -y (down); the mirror negates z
    const Imported down = import_ok(R"(WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [3 3 3]
  Shape "bilinearmesh" "point3 P" [0 2 0  1 2 0  0 2 1  1 2 1]
AttributeEnd
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [3 3 3]
  ReverseOrientation
  Shape "trianglemesh" "point3 P" [0 3 0  1 3 0  1 3 1  0 3 1] "integer indices" [0 1 2 0 2 3]
AttributeEnd
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [3 3 3] "bool twosided" true
  Shape "bilinearmesh" "point3 P" [0 4 0  1 4 0  0 4 1  1 4 1]
AttributeEnd
)");
    const json& s = down.scene;
    CAPTURE(s.dump(2));
    REQUIRE(s["lights"].size() == 2);
    const auto normal_y = [](const json& quad) {
        const glm::dvec3 u(quad["edge_u"][0], quad["edge_u"][1], quad["edge_u"][2]);
        const glm::dvec3 v(quad["edge_v"][0], quad["edge_v"][1], quad["edge_v"][2]);
        return glm::normalize(glm::cross(u, v)).y;
    };
    // pbrt: cross(p10 - p00, p01 - p00) = cross(+x, +z) = -y
    CHECK(s["lights"][0]["type"] == "quad");
    CHECK(normal_y(s["lights"][0]) == Approx(-1.0));
    // (0 1 2): cross(+x, +x +z) = -y; reversed: +y
    CHECK(normal_y(s["lights"][1]) == Approx(1.0));
    // two-sided: an emissive surface (native emissive surfaces glow on both sides)
    REQUIRE(s["shapes"].size() == 1);
    CHECK(s["materials"][s["shapes"][0]["material"].get<std::string>()]["type"] == "emissive");
}

TEST_CASE(
    "pbrt import: infinite lights: a constant, a lat-long map turned about +y; pbrt-v4's "
    "octahedral maps are refused",
    "[render][import][pbrt]") {
    image::Image latlong;
    latlong.width = 8;
    latlong.height = 4;
    latlong.pixels.assign(32, glm::vec3(0.5f));
    REQUIRE(image::write_image((temp_dir() / "sky-latlong.exr").string(), latlong));
    image::Image square = latlong;
    square.width = square.height = 4;
    square.pixels.resize(16);
    REQUIRE(image::write_image((temp_dir() / "sky-square.exr").string(), square));

    // pbrt-v3's usual sky: Rotate -90 about x puts the map's zenith (+z) on +y
    const Imported sky = import_ok(R"(WorldBegin
AttributeBegin
  Rotate -90 1 0 0
  LightSource "infinite" "string filename" "sky-latlong.exr" "float scale" 2
AttributeEnd
)");
    const json& env = sky.scene["lights"][0];
    CAPTURE(env.dump());
    CHECK(env["map"] == "sky-latlong.exr");
    CHECK(env["scale"].get<double>() == Approx(2.0));
    CHECK(env["rotate_deg"].get<double>() == Approx(90.0));
    CHECK(parse(sky.scene.dump(), "sky.json").lights.size() == 1);

    CHECK_THAT(error_of("WorldBegin\nLightSource \"infinite\" \"string filename\" "
                        "\"sky-latlong.exr\""),
               StartsWith("scene.pbrt:2: LightSource \"infinite\": its transform tilts"));
    CHECK_THAT(error_of("WorldBegin\nLightSource \"infinite\" \"string filename\" "
                        "\"sky-square.exr\""),
               StartsWith("scene.pbrt:2: LightSource \"infinite\": \"sky-square.exr\" is square: "
                          "pbrt-v4's equal-area octahedral environment"));
    const Imported constant = import_ok("WorldBegin\nLightSource \"infinite\" \"rgb L\" [1 2 3]");
    CHECK(constant.scene["lights"][0]["radiance"] == json({1.0, 2.0, 3.0}));
}
