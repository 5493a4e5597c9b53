// OBJ materials (render/scene/mtl.h, render/scene/mesh.h, the scene reader's mapping in
// scene_file.cpp; docs/import.md, "OBJ materials"): usemtl groups become scene materials of the
// kinds the .mtl's values ask for, each face renders with its own, map_Kd is a texture times Kd,
// an emissive group lights the scene alone, and every kind of bad library is an error naming
// file and line (or a note, for what is only not used).

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "common/image/image_io.h"
#include "common/image/metrics.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/scene/mesh.h"
#include "render/scene/scene_file.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-obj-materials");
}

std::string write(const std::string& name, const std::string& text) {
    const fs::path p = temp_dir() / name;
    std::ofstream(p) << text;
    return p.string();
}

// Two unit quads side by side in the z = 0 plane facing +z: the left one (x in [-1, 0]) in
// group "left", the right one in group "right".
std::string two_quads(const std::string& mtllib, const std::string& left,
                      const std::string& right) {
    return (mtllib.empty() ? std::string() : "mtllib " + mtllib + "\n") +
           "v -1 -0.5 0\nv 0 -0.5 0\nv 0 0.5 0\nv -1 0.5 0\n"
           "v 0 -0.5 0\nv 1 -0.5 0\nv 1 0.5 0\nv 0 0.5 0\n"
           "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n" +
           (left.empty() ? std::string() : "usemtl " + left + "\n") + "f 1/1 2/2 3/3 4/4\n" +
           (right.empty() ? std::string() : "usemtl " + right + "\n") + "f 5/1 6/2 7/3 8/4\n";
}

std::string scene_with_mesh(const std::string& obj, const std::string& extra_shape_keys,
                            const std::string& camera_x = "0") {
    return fmt::format(R"({{"camera": {{"type": "pinhole", "focal_length_mm": 500,
                         "sensor_mm": [0.5, 0.5], "position": [{0}, 0, 2], "look_at": [{0}, 0, 0]}},
        "film": {{"width": 2, "height": 2, "spp": 4}},
        "materials": {{"grey": {{"type": "diffuse", "albedo": 0.5}}}},
        "shapes": [{{"type": "mesh", "file": "{1}"{2}}}],
        "lights": [{{"type": "environment", "radiance": 1}}]}})",
                       camera_x, obj, extra_shape_keys);
}

Scene parse(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "scene.json").string());
    INFO(text);
    INFO((s ? std::string() : s.error()));
    REQUIRE(s);
    return std::move(*s);
}

std::string error_of(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "bad.json").string());
    return s ? std::string() : s.error();
}

glm::dvec3 mean_rgb(const Scene& scene) {
    auto cam = make_scene_camera(scene.camera, scene.film, scene.file, {});
    REQUIRE(cam);
    RenderOptions options;
    options.threads = 2;
    auto r = render::render(scene, *cam, options);
    REQUIRE(r);
    glm::dvec3 sum(0.0);
    for (const glm::vec3& c : r->image.pixels) sum += glm::dvec3(c);
    return sum / static_cast<double>(r->image.pixels.size());
}

const Material& named(const Scene& s, const std::string& name) {
    for (const Material& m : s.materials)
        if (m.name == name) return m;
    FAIL("no material " << name);
    return s.materials[0];
}

}  // namespace

TEST_CASE("OBJ materials: usemtl groups become materials of the kinds the library asks for",
          "[render][obj]") {
    write("kinds.mtl",
          "# a library\n"
          "newmtl red\nKd 0.8 0.1 0.1\nillum 1\n"
          "newmtl shiny\nKd 0.5 0.5 0.5\nKs 0.8 0.8 0.8\nNs 98\nillum 2\n"
          "newmtl glass\nNi 1.45\nTf 0.9 1 0.9\nillum 4\n"
          "newmtl chrome\nKs 0.9 0.9 0.9\nillum 3\n"
          "newmtl lamp\nKe 4 3 2\nKd 0.2 0.2 0.2\n"
          "newmtl pbr\nKd 0.7 0.6 0.5\nPr 0.3\nPm 1\n"
          "newmtl bumpy\nKd 0.5 0.5 0.5\nmap_Bump bump.png\nKa 0.1 0.1 0.1\nKa 0.1 0.1 0.1\n"
          "newmtl normals\nKd 0.5 0.5 0.5\nmap_Bump -bm 1 blue.png\n");
    // map_Bump: a grey height map (noted, not applied), and a normal map as exporters write
    // one there (codes 128, 128, 255: read as the normal map it is)
    image::Image grey{4, 4, std::vector<glm::vec3>(16, glm::vec3(0.5f))};
    REQUIRE(image::write_image((temp_dir() / "bump.png").string(), grey));
    image::Image blue{4, 4, std::vector<glm::vec3>(16, glm::vec3(0.2158605f, 0.2158605f, 1.0f))};
    REQUIRE(image::write_image((temp_dir() / "blue.png").string(), blue));
    std::string obj_text = "mtllib kinds.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\n";
    for (const char* g : {"red", "shiny", "glass", "chrome", "lamp", "pbr", "bumpy", "normals"})
        obj_text += fmt::format("usemtl {}\nf 1 2 3\n", g);
    const std::string obj = write("kinds.obj", obj_text);
    const Scene s = parse(scene_with_mesh(obj, ""));
    const auto& shape = std::get<MeshShape>(s.shapes[0]);
    REQUIRE(shape.group_material.size() == 9);  // "" (no faces) and the eight
    CHECK(named(s, "kinds/red").kind == MaterialKind::diffuse);
    CHECK(named(s, "kinds/red").albedo.x == Approx(0.8f));
    const Material& shiny = named(s, "kinds/shiny");
    CHECK(shiny.kind == MaterialKind::glossy);
    // Kd + Ks = 1.3: both scaled into albedo + tint <= 1
    CHECK(shiny.albedo.x + shiny.tint.x == Approx(1.0f));
    CHECK(shiny.tint.x / shiny.albedo.x == Approx(0.8f / 0.5f));
    // Ns 98 -> alpha sqrt(2 / 100) -> roughness = sqrt(alpha)
    CHECK(shiny.roughness == Approx(std::sqrt(std::sqrt(0.02f))));
    CHECK(named(s, "kinds/glass").kind == MaterialKind::dielectric);
    CHECK(named(s, "kinds/glass").ior == Approx(1.45f));
    CHECK(named(s, "kinds/glass").tint.x == Approx(0.9f));
    CHECK(named(s, "kinds/chrome").kind == MaterialKind::mirror);
    CHECK(named(s, "kinds/lamp").kind == MaterialKind::emissive);
    CHECK(named(s, "kinds/lamp").radiance.x == Approx(4.0f));
    CHECK(named(s, "kinds/pbr").kind == MaterialKind::principled);
    CHECK(named(s, "kinds/pbr").metallic == Approx(1.0f));
    CHECK(named(s, "kinds/pbr").roughness == Approx(0.3f));
    // what is not used is noted once per keyword, with file and line
    std::string notes;
    for (const std::string& n : s.notes) notes += n + "\n";
    CAPTURE(notes);
    CHECK_THAT(notes,
               Contains("kinds.mtl:") && Contains("'Ka' is not used") && Contains("scaled") &&
                   Contains("kinds.mtl:26: material bumpy: map_Bump bump.png is a height map") &&
                   Contains("kinds.mtl:31: material normals: map_Bump blue.png is read as a "
                            "tangent-space normal map"));
    CHECK(named(s, "kinds/bumpy").normal_map < 0);
    CHECK(named(s, "kinds/normals").normal_map >= 0);
    CHECK(std::count(s.notes.begin(), s.notes.end(), s.notes.front()) == 1);
    // the same file for a second shape: its materials are made once
    const Scene twice = parse(fmt::format(R"({{"camera": {{"type": "pinhole"}},
        "shapes": [{{"type": "mesh", "file": "{0}"}}, {{"type": "mesh", "file": "{0}"}}]}})",
                                          obj));
    CHECK(twice.materials.size() == 9);
}

TEST_CASE("OBJ materials: each face renders with its group's material; map_Kd times Kd",
          "[render][obj]") {
    // the left quad red (Kd), the right one an EXR texture (linear, 0.5 grey) times Kd 0 1 0.6;
    // under a uniform environment of 1 (Whitted: exact) a diffuse face shows its albedo.
    image::Image tex = image::make_image(2, 2, glm::vec3(0.5f));
    REQUIRE(image::write_image((temp_dir() / "grey.exr").string(), tex));
    write("faces.mtl", "newmtl red\nKd 0.8 0.1 0.1\nnewmtl tex\nKd 0 1 0.6\nmap_Kd grey.exr\n");
    const std::string obj = write("faces.obj", two_quads("faces.mtl", "red", "tex"));
    const glm::dvec3 left = mean_rgb(parse(scene_with_mesh(obj, "", "-0.5")));
    CHECK(left.x == Approx(0.8).margin(1e-4));
    CHECK(left.y == Approx(0.1).margin(1e-4));
    const glm::dvec3 right = mean_rgb(parse(scene_with_mesh(obj, "", "0.5")));
    CHECK(right.x == Approx(0.0).margin(1e-4));
    CHECK(right.y == Approx(0.5).margin(1e-4));
    CHECK(right.z == Approx(0.3).margin(1e-4));
    // a shape's own material overrides the file's for every face
    const glm::dvec3 grey =
        mean_rgb(parse(scene_with_mesh(obj, R"(, "material": "grey")", "-0.5")));
    CHECK(grey.x == Approx(0.5).margin(1e-4));
}

TEST_CASE("OBJ materials: an emissive group lights the scene, its other faces do not",
          "[render][obj]") {
    // A floor under a mesh of two quads at y = 1 facing down: one group glows (Ke 2), the other
    // is black diffuse. Path tracing at depth 1 samples the glowing group as an area light
    // (emitters.h); the same floor under a quad light of the glowing quad alone agrees.
    write("lamp.mtl", "newmtl glow\nKe 2 2 2\nKd 0 0 0\nnewmtl black\nKd 0 0 0\n");
    const std::string obj =
        write("lamp.obj",
              "mtllib lamp.mtl\nv -0.5 1 -0.5\nv 0.5 1 -0.5\nv 0.5 1 0.5\nv -0.5 1 0.5\n"
              "v 0.5 1 -0.5\nv 1.5 1 -0.5\nv 1.5 1 0.5\nv 0.5 1 0.5\n"
              "usemtl glow\nf 1 2 3 4\nusemtl black\nf 5 6 7 8\n");
    const std::string head = R"({"camera": {"type": "pinhole", "focal_length_mm": 500,
                         "sensor_mm": [200, 200], "position": [0, 0.8, 2.5], "look_at": [0, 0, 0]},
        "film": {"width": 16, "height": 16, "spp": 256, "seed": 3},
        "render": {"integrator": "path", "max_depth": 1},
        "materials": {"floor": {"type": "diffuse", "albedo": 0.7}},
        "shapes": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"})";
    const glm::dvec3 mesh_lit =
        mean_rgb(parse(head + R"(, {"type": "mesh", "file": ")" + obj + R"("}]})"));
    const glm::dvec3 light_lit = mean_rgb(parse(head + R"(],
        "lights": [{"type": "quad", "corner": [-0.5, 1, -0.5], "edge_u": [1, 0, 0],
                    "edge_v": [0, 0, 1], "radiance": 2}]})"));
    CAPTURE(mesh_lit.x, light_lit.x);
    CHECK(mesh_lit.x > 0.01);
    CHECK(mesh_lit.x == Approx(light_lit.x).epsilon(0.03));
}

TEST_CASE("OBJ materials: bad libraries are errors naming file and line", "[render][obj]") {
    const auto mesh_error = [&](const std::string& mtl, const std::string& groups = "m") {
        write("bad.mtl", mtl);
        const std::string obj = write("bad.obj", two_quads("bad.mtl", groups, ""));
        return error_of(scene_with_mesh(obj, ""));
    };
    CHECK_THAT(mesh_error("newmtl m\nKd 2 0 0\n"), Contains("bad.mtl:2") && Contains("Kd"));
    CHECK_THAT(mesh_error("Kd 1 1 1\nnewmtl m\n"), Contains("bad.mtl:1") && Contains("before"));
    CHECK_THAT(mesh_error("newmtl m\nNs x\n"), Contains("bad.mtl:2") && Contains("Ns"));
    CHECK_THAT(mesh_error("newmtl m\nKd 0.5 0.5\n"), Contains("bad.mtl:2"));
    CHECK_THAT(mesh_error("newmtl m\nmap_Kd missing.png\n"),
               Contains("bad.mtl:2") && Contains("missing.png"));
    CHECK_THAT(mesh_error("newmtl m\nnewmtl m\n"), Contains("bad.mtl:2") && Contains("twice"));
    CHECK_THAT(mesh_error("newmtl other\n"),
               Contains("bad.obj:") && Contains("usemtl m") && Contains("defines"));
    // a library that is not there
    const std::string lost = write("lost.obj", two_quads("nowhere.mtl", "m", ""));
    CHECK_THAT(error_of(scene_with_mesh(lost, "")),
               Contains("lost.obj:1") && Contains("nowhere.mtl"));
    // ... is no error for a shape with its own material
    CHECK(error_of(scene_with_mesh(lost, R"(, "material": "grey")")).empty());
    // no usemtl at all and no material: the material is missing
    const std::string plain = write("plain.obj", two_quads("", "", ""));
    CHECK_THAT(error_of(scene_with_mesh(plain, "")),
               Contains("shapes[0].material") && Contains("no usemtl"));
    // a bad map file is an error when the texture is read
    write("notimage.png", "not a png");
    CHECK_THAT(mesh_error("newmtl m\nmap_Kd notimage.png\n"), Contains("notimage.png"));
}
