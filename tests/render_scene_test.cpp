// Scene files (render/scene/scene_file.h): what a valid file gives, and the errors every kind of
// mistake produces (docs/scene-format.md). Also OBJ loading (render/scene/mesh.h).
#include <filesystem>
#include <fstream>
#include <string>

#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "render/scene/mesh.h"
#include "render/scene/scene_file.h"
#include "render/volume/grid.h"
#include "tests/fifo.h"

using namespace lensbake::render;
using Catch::Matchers::Contains;

namespace {

// A folder of its own for files a test writes.
std::filesystem::path temp_dir() {
    static const std::filesystem::path dir = [] {
        auto d = std::filesystem::temp_directory_path() /
                 ("lensbake_render_scene_test_" + std::to_string(::getpid()));
        std::filesystem::create_directories(d);
        return d;
    }();
    return dir;
}

std::string write_file(const std::string& name, const std::string& text) {
    const auto path = temp_dir() / name;
    std::ofstream(path) << text;
    return path.string();
}

// A unit square in the xy plane as two triangles, without normals.
const char* kSquareObj =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "f 1 2 3\nf 1 3 4\n";

// A scene around `extra` (JSON members that follow the camera block), with materials.
std::string scene_text(const std::string& extra) {
    return R"({"camera": {"type": "pinhole", "sensor_mm": [36, 36]},
               "materials": {"white": {"type": "diffuse", "albedo": 0.5},
                             "chrome": {"type": "mirror"}})" +
           (extra.empty() ? std::string() : ", " + extra) + "}";
}

std::string error_of(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "bad.json").string());
    return s ? std::string() : s.error();
}

}  // namespace

TEST_CASE("scene_file: a valid scene", "[render]") {
    const std::string obj = write_file("square.obj", kSquareObj);
    const std::string text = scene_text(R"(
        "film": {"width": 32, "height": 32, "spp": 4},
        "render": {"max_depth": 3},
        "shapes": [
            {"type": "sphere", "center": [0, 1, -3], "radius": 0.5, "material": "chrome"},
            {"type": "quad", "corner": [0, 0, 0], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "material": "white"},
            {"type": "plane", "normal": [0, 2, 0], "material": "white"},
            {"type": "mesh", "file": "square.obj", "material": "white"},
            {"type": "mesh", "file": ")" +
                                        obj + R"(", "material": "chrome",
             "transform": {"translate": [1, 0, 0], "rotate_deg": [0, 90, 0], "scale": 2}}],
        "lights": [
            {"type": "point", "position": [0, 5, 0], "intensity": [10, 10, 10]},
            {"type": "quad", "corner": [0, 3, 0], "edge_u": [0, 0, 1], "edge_v": [1, 0, 0], "radiance": 4},
            {"type": "sphere", "center": [2, 2, 2], "radius": 0.1, "radiance": 7},
            {"type": "environment", "radiance": [0.1, 0.2, 0.3]}])");
    auto s = parse_scene(text, (temp_dir() / "good.json").string());
    REQUIRE(s);
    CHECK(s->name == "good");
    CHECK(s->film.width == 32);
    CHECK(s->render.max_depth == 3);
    REQUIRE(s->materials.size() == 2);
    REQUIRE(s->shapes.size() == 5);
    REQUIRE(s->lights.size() == 4);
    // the mesh file named twice (relative and absolute) is loaded once
    CHECK(s->meshes.size() == 1);
    const auto& m1 = std::get<MeshShape>(s->shapes[3]);
    const auto& m2 = std::get<MeshShape>(s->shapes[4]);
    CHECK(m1.mesh == m2.mesh);
    CHECK(s->materials[m1.material].name == "white");
    CHECK(s->materials[m2.material].name == "chrome");
    // transform: scale 2, then 90 degrees about y (x -> -z), then translate by +x
    const glm::dvec4 p = m2.scene_from_mesh * glm::dvec4(1, 0, 0, 1);
    CHECK(p.x == Approx(1.0));
    CHECK(p.z == Approx(-2.0));
    // plane normals are normalised
    CHECK(std::get<PlaneShape>(s->shapes[2]).normal == glm::dvec3(0, 1, 0));
    // defaults
    CHECK(s->materials[0].kind == MaterialKind::mirror);  // "chrome" sorts first
    CHECK(s->materials[0].tint == glm::vec3(1.0f));
}

TEST_CASE("scene_file: mistakes are errors naming the file and key path", "[render]") {
    using Case = std::pair<std::string, std::string>;
    const Case c = GENERATE(
        Case{R"({"camera": {"type": "pinhole"}, "shapez": []})",
             "bad.json: shapez: unknown key (did you mean \"shapes\"?)"},
        Case{
            scene_text(
                R"("shapes": [{"type": "sphere", "center": [0,0,0], "raduis": 1, "material": "white"}])"),
            "bad.json: shapes[0].raduis: unknown key (did you mean \"radius\"?)"},
        Case{
            scene_text(
                R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": -1, "material": "white"}])"),
            "bad.json: shapes[0].radius: expected a number in [1e-6, 1e6] m, got -1"},
        Case{
            scene_text(
                R"("shapes": [{"type": "sphere", "center": "origin", "radius": 1, "material": "white"}])"),
            "bad.json: shapes[0].center: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m, got "
            "\"origin\""},
        Case{
            scene_text(
                R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1, "material": "gold"}])"),
            "bad.json: shapes[0].material: unknown material \"gold\" (materials: chrome, white)"},
        Case{scene_text(R"("shapes": [{"type": "sphere", "center": [0,0,0], "radius": 1}])"),
             "bad.json: shapes[0].material: missing"},
        Case{scene_text(R"("shapes": [{"type": "cube", "material": "white"}])"),
             "bad.json: shapes[0].type: expected sphere, quad, plane or mesh, got \"cube\""},
        Case{
            scene_text(
                R"("shapes": [{"type": "mesh", "file": "no-such-bunny.obj", "material": "white"}])"),
            "bad.json: shapes[0].file: file not found: \"no-such-bunny.obj\""},
        Case{
            scene_text(
                R"("shapes": [{"type": "quad", "corner": [0,0,0], "edge_u": [1,0,0], "edge_v": [2,0,0], "material": "white"}])"),
            "bad.json: shapes[0].edge_v: edge_u and edge_v must not be zero or parallel"},
        Case{scene_text(R"("shapes": [{"type": "plane", "normal": [0,0,0], "material": "white"}])"),
             "bad.json: shapes[0].normal: must not be zero"},
        Case{
            scene_text(
                R"("shapes": [{"type": "mesh", "file": "square.obj", "material": "white", "transform": {"scale": -2}}])"),
            "bad.json: shapes[0].transform.scale: expected a number or 3 numbers in [1e-6, 1e6], "
            "got -2"},
        Case{
            scene_text(
                R"("shapes": [{"type": "mesh", "file": "square.obj", "material": "white", "transform": {"rotate": [0,1,0]}}])"),
            "bad.json: shapes[0].transform.rotate: unknown key (did you mean \"rotate_deg\"?)"},
        Case{scene_text(R"("shapes": {})"),
             "bad.json: shapes: expected an array of shapes, got an object"},
        Case{scene_text(R"("lights": [{"type": "point", "position": [0,1,0], "intensity": -3}])"),
             "bad.json: lights[0].intensity: expected a colour: one number or [r, g, b], "
             "in [0, 1e20], got -3"},
        Case{
            scene_text(
                R"("lights": [{"type": "sphere", "center": [0,1,0], "radius": 0, "radiance": 1}])"),
            "bad.json: lights[0].radius: expected a number in [1e-6, 1e6] m, got 0"},
        Case{
            scene_text(
                R"("lights": [{"type": "environment", "radiance": 1}, {"type": "environment", "radiance": 2}])"),
            "bad.json: lights[1].type: only one environment light is allowed"},
        Case{
            R"({"camera": {"type": "pinhole"}, "materials": {"m": {"type": "diffuse", "albedo": [0.5, 1.5, 0]}}})",
            "bad.json: materials.m.albedo: expected a colour: one number or [r, g, b], in [0, 1], "
            "got [0.5,1.5,0]"},
        Case{
            R"({"camera": {"type": "pinhole"}, "materials": {"m": {"type": "glossy", "roughness": 0}}})",
            "bad.json: materials.m.roughness: expected a number in (0, 1]"},
        Case{
            R"({"camera": {"type": "pinhole"}, "materials": {"m": {"type": "mirror", "albedo": 0.5, "tint": 0.8}}})",
            "bad.json: materials.m.tint: albedo + tint must not exceed 1"},
        Case{R"({"camera": {"type": "pinhole"}, "materials": {"m": {"type": "emissive"}}})",
             "bad.json: materials.m.radiance: missing"},
        Case{
            R"({"camera": {"type": "pinhole", "sensor_mm": [36, 24]}, "film": {"width": 100, "height": 100}})",
            "bad.json: camera.sensor_mm: a 36 x 24 mm sensor does not match the 100 x 100 film"},
        Case{R"({"camera": {"type": "realistic"}})",
             "bad.json: camera.lens: a realistic camera needs a lens file"},
        Case{R"({"film": {"width": 10}})", "bad.json: camera: missing"},
        Case{R"({"camera": {"type": "pinhole"}, "film": {"spp": 0}})",
             "bad.json: film.spp: expected an integer in [1, 1000000], got 0"},
        Case{R"({"camera": {"type": "pinhole"}, "render": {"max_depth": "deep"}})",
             "bad.json: render.max_depth: expected an integer in [0, 64], got \"deep\""},
        Case{R"([1, 2, 3])", "bad.json: (top level): expected an object, got an array"},
        Case{R"({"camera": {"type": "pinhole"},})", "bad.json:1:"});
    write_file("square.obj", kSquareObj);
    CAPTURE(c.first);
    CHECK_THAT(error_of(c.first), Contains(c.second));
}

TEST_CASE("scene_file: an unreadable scene file", "[render]") {
    auto s = load_scene((temp_dir() / "does-not-exist.json").string());
    REQUIRE_FALSE(s);
    CHECK_THAT(s.error(), Contains("does-not-exist.json: cannot open the scene file"));
}

TEST_CASE("mesh: normals from faces, area-weighted, when the OBJ has none", "[render]") {
    // two faces sharing vertices 1 and 2: a big one in the xy plane (normal +z, cross product
    // (0, 0, 16)) and a small one in the xz plane (cross((0, 0, 1), (4, 0, 0)) = (0, 4, 0));
    // the shared vertices' normals lean toward the bigger face
    const std::string path = write_file("two.obj",
                                        "v 0 0 0\nv 4 0 0\nv 0 4 0\nv 0 0 1\n"
                                        "f 1 2 3\nf 1 4 2\n");
    auto m = load_obj(path);
    REQUIRE(m);
    CHECK_FALSE(m->normals_from_file);
    REQUIRE(m->normals.size() == 4);
    CHECK(m->normals[2] == glm::vec3(0, 0, 1));  // only in the big face
    CHECK(m->normals[3] == glm::vec3(0, 1, 0));  // only in the small face
    // vertex 1: (0, 0, 16) + (0, 4, 0) normalised (cross products: twice each area)
    const glm::vec3 expected = glm::normalize(glm::vec3(0, 4, 16));
    CHECK(m->normals[0].y == Approx(expected.y));
    CHECK(m->normals[0].z == Approx(expected.z));
}

TEST_CASE("mesh: OBJ normals are used, splitting vertices where they differ", "[render]") {
    const std::string path = write_file("vn.obj",
                                        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                        "vn 0 0 2\nvn 0 -1 0\n"
                                        "f 1//1 2//1 3//1\nf 1//2 4//2 2//2\n");
    auto m = load_obj(path);
    REQUIRE(m);
    CHECK(m->normals_from_file);
    CHECK(m->positions.size() == 6);  // vertices 1 and 2 carry two normals each
    CHECK(m->triangles.size() == 2);
    CHECK(m->normals[m->triangles[0].x] == glm::vec3(0, 0, 1));
    CHECK(m->normals[m->triangles[1].x] == glm::vec3(0, -1, 0));
}

TEST_CASE("mesh: broken OBJ files are errors", "[render]") {
    CHECK_THAT(load_obj(write_file("empty.obj", "# nothing\n")).error(), Contains("no triangles"));
    CHECK_THAT(load_obj(write_file("range.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n")).error(),
               Contains("range.obj:3: face vertex 3: refers to vertex 7 (the file has 2)"));
    CHECK_FALSE(load_obj((temp_dir() / "missing.obj").string()));
}

TEST_CASE("scene_file: values beyond the documented limits are errors naming the key", "[render]") {
    // each at the extremes a JSON number allows (docs/scene-format.md, "Limits")
    using Case = std::pair<std::string, std::string>;
    // shapes cases end with W (their material); the others close the empty shapes array
    const std::string sphere = R"({"type": "sphere", "material": "white", )";
    const std::string quad = R"({"type": "quad", "material": "white", )";
    const std::string W = R"(], "materials": {"white": {"type": "diffuse"}}})";
    const Case c = GENERATE_COPY(
        Case{sphere + R"("center": [0, 0, 1e300], "radius": 1})" + W,
             "shapes[0].center: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m, got [0,0,1e+300]"},
        Case{sphere + R"("center": [0, 0, 0], "radius": 1e-300})" + W,
             "shapes[0].radius: expected a number in [1e-6, 1e6] m, got 1e-300"},
        Case{sphere + R"("center": [0, 0, 0], "radius": 1e300})" + W,
             "shapes[0].radius: expected a number in [1e-6, 1e6] m"},
        Case{quad + R"("corner": [-2e6, 0, 0], "edge_u": [1, 0, 0], "edge_v": [0, 1, 0]})" + W,
             "shapes[0].corner: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m"},
        Case{quad + R"("corner": [0, 0, 0], "edge_u": [1e300, 0, 0], "edge_v": [0, 1, 0]})" + W,
             "shapes[0].edge_u: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m"},
        Case{quad + R"("corner": [0, 0, 0], "edge_u": [1e-300, 0, 0], "edge_v": [0, 1, 0]})" + W,
             "shapes[0].edge_u: an edge must be at least 1e-6 m long"},
        Case{std::string(R"({"type": "plane", "material": "white", "point": [0, 1e7, 0]})") + W,
             "shapes[0].point: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m"},
        Case{std::string(R"({"type": "plane", "material": "white", "normal": [0, 1e300, 0]})") + W,
             "shapes[0].normal: expected [x, y, z] with |x|, |y|, |z| <= 1e6, got [0,1e+300,0]"},
        Case{std::string(R"({"type": "plane", "material": "white", "normal": [0, 1e-300, 0]})") + W,
             "shapes[0].normal: must not be zero (a length of at least 1e-6)"},
        Case{
            std::string(
                R"({"type": "mesh", "file": "square.obj", "material": "white", "transform": {"scale": 1e300}})") +
                W,
            "shapes[0].transform.scale: expected a number or 3 numbers in [1e-6, 1e6], got 1e+300"},
        Case{
            std::string(
                R"({"type": "mesh", "file": "square.obj", "material": "white", "transform": {"scale": [1, 1, 1e-300]}})") +
                W,
            "shapes[0].transform.scale: expected a number or 3 numbers in [1e-6, 1e6], got an "
            "array"},
        Case{
            std::string(
                R"({"type": "mesh", "file": "square.obj", "material": "white", "transform": {"translate": [0, 1e300, 0]}})") +
                W,
            "shapes[0].transform.translate: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m"},
        Case{
            std::string(
                R"({"type": "mesh", "file": "square.obj", "material": "white", "transform": {"translate": [999999, 0, 0], "scale": 10}})") +
                W,
            "shapes[0].transform: the mesh reaches [1.00001e6, 0, 0] m in the scene: beyond |x|, "
            "|y|, |z| <= 1e6 m"},
        Case{std::string(R"({"type": "mesh", "file": "far.obj", "material": "white"})") + W,
             "shapes[0].file: the mesh reaches [3e30, 0, 0] m in the scene"},
        Case{R"(], "lights": [{"type": "point", "position": [0, 1, 0], "intensity": 1e308})" + W,
             "lights[0].intensity: expected a colour: one number or [r, g, b], in [0, 1e20], got "
             "1e+308"},
        Case{R"(], "lights": [{"type": "point", "position": [1e300, 1, 0], "intensity": 1})" + W,
             "lights[0].position: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m"},
        Case{
            R"(], "lights": [{"type": "sphere", "center": [0, 1, 0], "radius": 1e-300, "radiance": 1})" +
                W,
            "lights[0].radius: expected a number in [1e-6, 1e6] m, got 1e-300"},
        Case{R"(], "lights": [{"type": "environment", "radiance": [1, 1e21, 1]})" + W,
             "lights[0].radiance: expected a colour: one number or [r, g, b], in [0, 1e20]"},
        Case{
            R"(], "lights": [{"type": "environment", "radiance": 6e19}, {"type": "quad", "corner": [0, 2, 0], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "radiance": [1, 5e19, 0]})" +
                W,
            "lights[1].radiance: the lights' emission adds up to more than 1e20"},
        Case{R"(], "materials": {"glow": {"type": "emissive", "radiance": 1e30}}})",
             "materials.glow.radiance: expected a colour: one number or [r, g, b], in [0, 1e20]"},
        Case{
            R"(], "volumes": [{"type": "homogeneous", "sigma_t": 1, "albedo": 0.5, "box": {"min": [0, 0, -1e300], "max": [1, 1, 1]}})" +
                W,
            "volumes[0].box.min: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m"});
    write_file("square.obj", kSquareObj);
    write_file("far.obj", "v 3e30 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n");
    const std::string full =
        R"({"camera": {"type": "pinhole", "sensor_mm": [36, 36]}, "shapes": [)" + c.first;
    CAPTURE(full);
    CHECK_THAT(error_of(full), Contains("bad.json: " + c.second));
}

TEST_CASE("scene_file: values at the limits are accepted", "[render]") {
    write_file("square.obj", kSquareObj);
    const std::string text = scene_text(R"(
        "shapes": [
            {"type": "sphere", "center": [1e6, -1e6, 1e6], "radius": 1e-6, "material": "white"},
            {"type": "sphere", "center": [0, 0, -3], "radius": 1e6, "material": "white"},
            {"type": "mesh", "file": "square.obj", "material": "white",
             "transform": {"translate": [-1e6, 0, 0], "scale": [1e-6, 1e6, 1]}}],
        "lights": [{"type": "point", "position": [0, 1e6, 0], "intensity": 4e19},
                   {"type": "environment", "radiance": [5e19, 0, 1]}])");
    auto s = parse_scene(text, (temp_dir() / "limits.json").string());
    INFO((s ? std::string() : s.error()));
    CHECK(s);
}

TEST_CASE("scene_file: a VDB path that is a FIFO or a device is refused unread", "[render]") {
    const auto read = [](const std::string& p) {
        const auto grid = read_volume_grid(p, "density");
        return grid ? std::string("(read)")
                    : (grid.error().key == VdbProblem::file ? "file: " : "grid: ") +
                          grid.error().message;
    };
    const auto fifo = lensbake::testing::call_on_fifo(temp_dir() / "smoke.vdb", read);
    REQUIRE(fifo.made);
    CHECK(fifo.in_time);
    CHECK_THAT(fifo.result, Contains("file: " + (temp_dir() / "smoke.vdb").string() +
                                     ": not a regular file (a FIFO)"));
    CHECK_THAT(read("/dev/zero"), Contains("file: /dev/zero: not a regular file (a character"));
}
