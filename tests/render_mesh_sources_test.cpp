// Where a mesh shape's triangles come from besides an OBJ file, and how it is placed: PLY files
// (render/scene/ply.h: ASCII and binary, both byte orders), named meshes written in the scene
// (the top-level "meshes" block) and a transform given as a 4 x 4 matrix (docs/scene-format.md).
// The same triangles from any source, placed by the same transform in either form, render the same
// image bit for bit; every malformed input is an error naming the file and line or key.

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/scene/ply.h"
#include "render/scene/scene_file.h"
#include "tests/render_test_helpers.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-mesh-sources");
}

std::string write(const std::string& name, const std::string& bytes) {
    const fs::path p = temp_dir() / name;
    std::ofstream(p, std::ios::binary) << bytes;
    return p.string();
}

// A tetrahedron-like wedge: 4 vertices, one quad and two triangles, not symmetric in x.
const std::vector<float> kPositions{-0.6f, -0.4f, 0.0f, 0.5f,  -0.5f, 0.1f,
                                    0.4f,  0.6f,  0.2f, -0.3f, 0.3f,  0.5f};
const std::vector<unsigned> kTriangles{0, 1, 2, 0, 2, 3, 1, 3, 2, 0, 3, 1};

std::string obj_text() {
    std::string s;
    for (std::size_t i = 0; i < kPositions.size(); i += 3)
        s += fmt::format("v {} {} {}\n", kPositions[i], kPositions[i + 1], kPositions[i + 2]);
    for (std::size_t i = 0; i < kTriangles.size(); i += 3)
        s += fmt::format("f {} {} {}\n", kTriangles[i] + 1, kTriangles[i + 1] + 1,
                         kTriangles[i + 2] + 1);
    return s;
}

std::string ply_header(const std::string& format, std::size_t vertices, std::size_t faces) {
    return fmt::format(
        "ply\nformat {} 1.0\ncomment lensbake test\nelement vertex {}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        format, vertices, faces);
}

std::string ply_ascii() {
    std::string s = ply_header("ascii", kPositions.size() / 3, kTriangles.size() / 3);
    for (std::size_t i = 0; i < kPositions.size(); i += 3)
        s += fmt::format("{} {} {}\n", kPositions[i], kPositions[i + 1], kPositions[i + 2]);
    for (std::size_t i = 0; i < kTriangles.size(); i += 3)
        s += fmt::format("3 {} {} {}\n", kTriangles[i], kTriangles[i + 1], kTriangles[i + 2]);
    return s;
}

template <typename T>
void put(std::string& s, T value, bool big_endian) {
    char bytes[sizeof(T)];
    std::memcpy(bytes, &value, sizeof(T));
    if (big_endian) std::reverse(bytes, bytes + sizeof(T));
    s.append(bytes, sizeof(T));
}

std::string ply_binary(bool big_endian) {
    std::string s = ply_header(big_endian ? "binary_big_endian" : "binary_little_endian",
                               kPositions.size() / 3, kTriangles.size() / 3);
    for (float p : kPositions) put(s, p, big_endian);
    for (std::size_t i = 0; i < kTriangles.size(); i += 3) {
        put(s, std::uint8_t{3}, big_endian);
        for (int k = 0; k < 3; ++k)
            put(s, static_cast<std::int32_t>(kTriangles[i + k]), big_endian);
    }
    return s;
}

std::string json_array(const std::vector<float>& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i ? ", " : "", v[i]);
    return s + "]";
}

std::string json_array(const std::vector<unsigned>& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += fmt::format("{}{}", i ? ", " : "", v[i]);
    return s + "]";
}

// A scene with one mesh shape, `shape` its keys after the type and material.
std::string scene_text(const std::string& shape, const std::string& extra_blocks = "") {
    return fmt::format(R"({{"camera": {{"type": "pinhole", "focal_length_mm": 50,
                         "position": [0.3, 0.2, 3], "look_at": [0, 0, 0]}},
        "film": {{"width": 24, "height": 24, "spp": 2}},
        "materials": {{"grey": {{"type": "diffuse", "albedo": 0.6}}}}, {}
        "shapes": [{{"type": "mesh", "material": "grey", {}}}],
        "lights": [{{"type": "point", "position": [1, 2, 3], "intensity": 20}},
                   {{"type": "environment", "radiance": 0.2}}]}})",
                       extra_blocks, shape);
}

tl::expected<Scene, std::string> parse(const std::string& text) {
    return parse_scene(text, (temp_dir() / "scene.json").string());
}

std::vector<glm::vec3> render_pixels(const std::string& text) {
    auto scene = parse(text);
    INFO(text);
    INFO((scene ? std::string() : scene.error()));
    REQUIRE(scene);
    return testing::render_scene_image(*scene).pixels;
}

std::string error_of(const std::string& text) {
    auto s = parse(text);
    return s ? std::string() : s.error();
}

std::string ply_error(const std::string& bytes) {
    auto m = parse_ply(bytes, "t.ply");
    return m ? std::string() : m.error();
}

}  // namespace

TEST_CASE("PLY: ASCII and binary files of either byte order read the same triangles",
          "[render][ply]") {
    for (const std::string& bytes : {ply_ascii(), ply_binary(false), ply_binary(true)}) {
        auto m = parse_ply(bytes, "t.ply");
        INFO((m ? std::string() : m.error()));
        REQUIRE(m);
        REQUIRE(m->positions.size() == kPositions.size() / 3);
        REQUIRE(m->triangles.size() == kTriangles.size() / 3);
        for (std::size_t v = 0; v < m->positions.size(); ++v)
            for (int k = 0; k < 3; ++k) CHECK(m->positions[v][k] == kPositions[3 * v + k]);
        for (std::size_t t = 0; t < m->triangles.size(); ++t)
            for (int k = 0; k < 3; ++k) CHECK(m->triangles[t][k] == kTriangles[3 * t + k]);
        CHECK_FALSE(m->normals_from_file);
        CHECK(m->uvs.empty());
    }
}

TEST_CASE("PLY: polygons are triangulated, normals and uvs are the file's", "[render][ply]") {
    std::string s =
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "property float s\nproperty float t\nproperty uchar red\nelement face 1\n"
        "property list uchar uint vertex_indices\nelement edge 1\nproperty int vertex1\n"
        "property int vertex2\nend_header\n"
        "0 0 0 0 0 2 0 0 255\n1 0 0 0 0 2 1 0 0\n1 1 0 0 0 2 1 1 0\n0 1 0 0 0 2 0 1 0\n"
        "4 0 1 2 3\n0 1\n";
    auto m = parse_ply(s, "quad.ply");
    INFO((m ? std::string() : m.error()));
    REQUIRE(m);
    CHECK(m->triangles.size() == 2);
    CHECK(m->normals_from_file);
    REQUIRE(m->normals.size() == 4);
    CHECK(m->normals[2] == glm::vec3(0, 0, 1));  // normalised
    // a normal so short that float squares underflow is still made unit; a zero one is (0, 0, 1)
    std::string tiny = s;
    tiny.replace(tiny.find("0 0 0 0 0 2"), 11, "0 0 0 1e-25 0 0");
    tiny.replace(tiny.find("1 0 0 0 0 2"), 11, "1 0 0 0 0 0");
    auto t = parse_ply(tiny, "tiny.ply");
    REQUIRE(t);
    CHECK(t->normals[0] == glm::vec3(1, 0, 0));
    CHECK(t->normals[1] == glm::vec3(0, 0, 1));
    REQUIRE(m->uvs.size() == 4);
    CHECK(m->uvs[2] == glm::vec2(1, 1));
}

TEST_CASE("PLY: bad files are errors naming the file and the header line", "[render][ply]") {
    CHECK_THAT(ply_error("PLY\nformat ascii 1.0\n"), Contains("t.ply: not a PLY file"));
    CHECK_THAT(ply_error("ply\nformat ascii 2.0\nend_header\n"), Contains("t.ply:2: expected"));
    CHECK_THAT(ply_error("ply\nformat utf8 1.0\nend_header\n"),
               Contains("t.ply:2: unknown format"));
    CHECK_THAT(ply_error("ply\nformat ascii 1.0\nelement vertex 3\n"),
               Contains("no end_header line"));
    CHECK_THAT(ply_error("ply\nformat ascii 1.0\nelement vertex 3\nproperty quad x\nend_header\n"),
               Contains("t.ply:4: expected \"property TYPE NAME\""));
    CHECK_THAT(ply_error("ply\nformat ascii 1.0\nproperty float x\nend_header\n"),
               Contains("t.ply:3: a property before any element"));
    CHECK_THAT(ply_error("ply\nformat ascii 1.0\nelement face 1\n"
                         "property list float int vertex_indices\nend_header\n3 0 1 2\n"),
               Contains("t.ply:4: a list property needs integer count and item types"));
    CHECK_THAT(ply_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                         "property float y\nend_header\n0 0\n"),
               Contains("no vertex element with x, y and z"));
    std::string twice = ply_header("ascii", 1, 1);
    twice.insert(twice.find("end_header"), "element face 1\n");
    CHECK_THAT(ply_error(twice), Contains("t.ply:10: a second element face (line 8 has one)"));
    // a point cloud
    CHECK_THAT(ply_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\n0 0 0\n"),
               Contains("no triangles"));
    // absurd counts: refused from the header, before anything is allocated
    CHECK_THAT(ply_error(ply_header("binary_little_endian", 4000000000u, 1)),
               Contains("t.ply:4: element vertex: 4000000000 is more than"));
    CHECK_THAT(ply_error(ply_header("binary_little_endian", 100000000, 1) + "abc"),
               Contains("t.ply:4: element vertex: 100000000 of them cannot fit in the 3 bytes"));
    // truncated: every prefix of the binary file is refused, none crashes
    const std::string whole = ply_binary(false);
    for (std::size_t n = 0; n < whole.size(); ++n) {
        INFO(n);
        CHECK_FALSE(ply_error(whole.substr(0, n)).empty());
    }
    const std::string ascii = ply_ascii();
    for (std::size_t n = ascii.find("end_header"); n + 2 < ascii.size(); n += 7) {
        INFO(n);
        CHECK_FALSE(ply_error(ascii.substr(0, n)).empty());
    }
    CHECK_THAT(ply_error(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 abc 0\n3 0 1 2\n"),
               Contains("t.ply:13: vertex 2: y: 'abc' is not a number"));
    CHECK_THAT(ply_error(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1.5 2\n"),
               Contains("t.ply:14: face 0: vertex_indices: '1.5' is not a whole number"));
    CHECK_THAT(ply_error(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0 7\n0 1 0\n3 0 1 2\n"),
               Contains("t.ply:12: vertex 1: more values on its line than the header's 3"));
    // an index past the vertices, a position that is not finite
    std::string bad = ply_ascii();
    bad.replace(bad.rfind("3 0 3 1"), 7, "3 0 9 1");
    CHECK_THAT(ply_error(bad), Contains("t.ply:18: face 3: refers to vertex 9 (the file has 4)"));
    CHECK_THAT(ply_error(ply_header("ascii", 3, 1) + "0 0 0\n1 0 0\n0 nan 0\n3 0 1 2\n"),
               Contains("t.ply:13: vertex 2: its position is not finite"));
    // a file named in a scene
    CHECK_THAT(error_of(scene_text(R"("file": "missing.ply")")),
               Contains("shapes[0].file") && Contains("missing.ply"));
    write("cloud.ply",
          "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
          "property float y\nproperty float z\nend_header\n0 0 0\n");
    CHECK_THAT(error_of(scene_text(R"("file": "cloud.ply")")), Contains("cloud.ply: no triangles"));
    write("scene.glb", "glTF");
    CHECK_THAT(error_of(scene_text(R"("file": "scene.glb")")),
               Contains("shapes[0].file: a glTF file as a mesh needs \"gltf_mesh\""));
}

TEST_CASE(
    "Mesh sources: OBJ, PLY (ASCII, binary) and a named mesh in the scene render the same "
    "image",
    "[render][ply]") {
    write("wedge.obj", obj_text());
    write("wedge.ply", ply_ascii());
    write("wedge-le.ply", ply_binary(false));
    write("wedge-be.PLY", ply_binary(true));
    const auto reference = render_pixels(scene_text(R"("file": "wedge.obj")"));
    double sum = 0.0;
    for (const glm::vec3& c : reference) sum += c.x;
    REQUIRE(sum > 0.0);  // the wedge is lit and seen
    CHECK(render_pixels(scene_text(R"("file": "wedge.ply")")) == reference);
    CHECK(render_pixels(scene_text(R"("file": "wedge-le.ply")")) == reference);
    CHECK(render_pixels(scene_text(R"("file": "wedge-be.PLY")")) == reference);
    const std::string meshes = fmt::format(R"("meshes": {{"wedge": {{"positions": {},
        "indices": {}}}}},)",
                                           json_array(kPositions), json_array(kTriangles));
    CHECK(render_pixels(scene_text(R"("mesh": "wedge")", meshes)) == reference);
}

TEST_CASE("Mesh transforms: a matrix renders as the translate, rotate and scale it equals",
          "[render][ply]") {
    write("wedge.obj", obj_text());
    const auto reference = render_pixels(scene_text(
        R"("file": "wedge.obj", "transform": {"translate": [0.1, -0.2, 0.3], "rotate_deg": [0, 90, 0], "scale": 0.5})"));
    // translate * Ry(90) * 0.5, row by row: Ry(90) takes x to -z and z to x
    const auto matrix = render_pixels(scene_text(
        R"("file": "wedge.obj", "transform": {"matrix": [0, 0, 0.5, 0.1,  0, 0.5, 0, -0.2,  -0.5, 0, 0, 0.3,  0, 0, 0, 1]})"));
    REQUIRE(matrix.size() == reference.size());
    double largest = 0.0;
    for (std::size_t i = 0; i < matrix.size(); ++i)
        largest = std::max(largest, double(glm::length(matrix[i] - reference[i])));
    // the same map up to the rounding of cos(90 deg) (6e-17): at most a few pixels' edge samples
    CHECK(largest < 0.5);
    std::size_t different = 0;
    for (std::size_t i = 0; i < matrix.size(); ++i) different += matrix[i] != reference[i];
    CHECK(different <= 4);

    // A mirror (x -> -x) is a transform like any other: the mirrored wedge, seen and lit from
    // mirrored places, is the image mirrored (its normals too: it is as bright, in the mirrored
    // place). Not bit for bit: the pixels' sample positions are not mirrored.
    const std::string mirrored =
        R"("file": "wedge.obj", "transform": {"matrix": [-1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]})";
    std::string mirrored_scene = scene_text(mirrored);
    for (const auto& [from, to] :
         {std::pair{"[0.3, 0.2, 3]", "[-0.3, 0.2, 3]"}, std::pair{"[1, 2, 3]", "[-1, 2, 3]"}})
        mirrored_scene.replace(mirrored_scene.find(from), std::strlen(from), to);
    const auto plain = render_pixels(scene_text(R"("file": "wedge.obj")"));
    const auto flipped = render_pixels(mirrored_scene);
    const int w = 24;
    double sum_plain = 0.0, sum_flipped = 0.0, x_plain = 0.0, x_flipped = 0.0;
    for (std::size_t i = 0; i < plain.size(); ++i) {
        const double x = static_cast<double>(i % w) + 0.5;
        sum_plain += plain[i].x, sum_flipped += flipped[i].x;
        x_plain += x * plain[i].x, x_flipped += x * flipped[i].x;
    }
    CHECK(sum_flipped == Approx(sum_plain).epsilon(0.03));
    CHECK(x_flipped / sum_flipped == Approx(w - x_plain / sum_plain).epsilon(0.03));
}

TEST_CASE("Mesh sources: bad named meshes and matrices are errors naming the key",
          "[render][ply]") {
    const auto with_mesh = [](const std::string& mesh) {
        return scene_text(R"("mesh": "m")", R"("meshes": {"m": )" + mesh + "},");
    };
    CHECK_THAT(
        error_of(with_mesh(R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "indices": [0, 1, 3]})")),
        Contains("meshes.m.indices: element 2: refers to vertex 3 (there are 3)"));
    CHECK_THAT(error_of(with_mesh(R"({"positions": [0, 0, 0, 1, 0], "indices": [0, 1, 2]})")),
               Contains("meshes.m.positions: expected a flat array"));
    CHECK_THAT(error_of(with_mesh(
                   R"({"positions": [0, 0, 0, 1, 0, 0, 0, "a", 0], "indices": [0, 1, 2]})")),
               Contains("meshes.m.positions: element 7"));
    CHECK_THAT(
        error_of(with_mesh(R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "indices": [0, 1, -2]})")),
        Contains("meshes.m.indices: element 2"));
    CHECK_THAT(
        error_of(with_mesh(
            R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "indices": [0, 1, 2], "normals": [0, 0, 1]})")),
        Contains("meshes.m.normals: 1 normals for 3 positions"));
    CHECK_THAT(
        error_of(with_mesh(
            R"({"positions": [0, 0, 0, 1, 0, 0, 0, 1, 0], "indices": [0, 1, 2], "uv": [0, 0]})")),
        Contains("meshes.m") && Contains("uv"));
    CHECK_THAT(error_of(with_mesh(R"({"indices": [0, 1, 2]})")), Contains("meshes.m.positions"));
    CHECK_THAT(error_of(scene_text(R"("mesh": "nothing")")),
               Contains("shapes[0].mesh: no mesh \"nothing\""));
    CHECK_THAT(error_of(scene_text(R"("mesh": "m", "file": "a.obj")")),
               Contains("not together with \"file\""));
    write("wedge.obj", obj_text());
    CHECK_THAT(error_of(scene_text(R"("file": "wedge.obj")", R"("meshes": [],)")),
               Contains("meshes: expected an object of named meshes"));

    const auto with_matrix = [](const std::string& transform) {
        return scene_text(R"("file": "wedge.obj", "transform": )" + transform);
    };
    CHECK_THAT(error_of(with_matrix(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0]})")),
               Contains("shapes[0].transform.matrix: expected 16 finite numbers"));
    CHECK_THAT(
        error_of(with_matrix(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0.5, 0, 1]})")),
        Contains("transform.matrix: its last row must be 0 0 0 1"));
    CHECK_THAT(
        error_of(with_matrix(R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 0, 0, 0, 1]})")),
        Contains("transform.matrix: it is singular"));
    CHECK_THAT(error_of(with_matrix(
                   R"({"matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], "scale": 2})")),
               Contains("transform.scale: not together with \"matrix\""));
    CHECK_THAT(
        error_of(with_matrix(R"({"matrix": [1, 0, 0, 2e6, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]})")),
        Contains("transform.matrix: expected 16 finite numbers"));
}
