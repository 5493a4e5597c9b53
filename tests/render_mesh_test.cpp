// OBJ files that are not what they claim (render/scene/mesh.h): every malformed number or index
// is an error with file:line, never a 0 or a skipped face; faces of any size are triangulated in
// linear time when convex; only regular files are read.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <string>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/vec2.hpp>

#include "render/scene/embree_scene.h"
#include "render/scene/mesh.h"
#include "render/scene/scene.h"
#include "tests/fifo.h"
#include "tests/test_helpers.h"

using namespace lensbake::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return lensbake::testing::temp_dir_named("render-mesh");
}

std::string write_file(const std::string& name, const std::string& text) {
    const fs::path p = temp_dir() / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
}

std::string error_of(const std::string& text) {
    const std::string path = write_file("bad.obj", text);
    const auto m = load_obj(path);
    return m ? std::string("(loaded)") : m.error();
}

// Twice the summed triangle area projected on z (signed: counterclockwise > 0).
double area_z(const TriangleMesh& m) {
    double sum = 0.0;
    for (const glm::uvec3& t : m.triangles) {
        const glm::dvec3 a(m.positions[t.x]), b(m.positions[t.y]), c(m.positions[t.z]);
        sum += glm::cross(b - a, c - a).z;
    }
    return sum;
}

// A regular polygon of n vertices in the xy plane (radius 1), counterclockwise, one face.
std::string polygon_obj(int n) {
    std::string text;
    text.reserve(static_cast<std::size_t>(n) * 40);
    for (int i = 0; i < n; ++i) {
        const double phi = 2.0 * std::numbers::pi * i / n;
        text += fmt::format("v {:.9f} {:.9f} 0\n", std::cos(phi), std::sin(phi));
    }
    text += "f";
    for (int i = 1; i <= n; ++i) text += fmt::format(" {}", i);
    return text + "\n";
}

}  // namespace

TEST_CASE("mesh: malformed statements are errors with file:line", "[render]") {
    struct Case {
        const char* text;
        const char* error;
    };
    const Case c = GENERATE(
        Case{"v 0 0 0\nv 1 abc 0\nv 0 1 0\nf 1 2 3\n",
             "bad.obj:2: vertex field 2: 'abc' is not a finite number"},
        Case{"v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "bad.obj:2: a vertex (v) needs x y z, got 2"},
        Case{"v 0 0 0\nv 1 0 0 1 1\n", "bad.obj:2: a vertex (v) needs x y z, got 5 fields"},
        Case{"v 0 0 nan\n", "bad.obj:1: vertex field 3: 'nan' is not a finite number"},
        Case{"v 0 0 1e39\n", "bad.obj:1: vertex field 3: '1e39' is not a finite number"},
        Case{"v 0 0 0x10\n", "bad.obj:1: vertex field 3: '0x10' is not a finite number"},
        Case{"v 0 0 0\nvn 0 0\n", "bad.obj:2: a normal (vn) needs x y z, got 2 fields"},
        Case{"v 0 0 0\nvt 0.5 x\n", "bad.obj:2: texture coordinate field 2: 'x' is not a finite"},
        Case{"v 0 0 0\nv 1 0 0\nf 1 2\n", "bad.obj:3: a face (f) needs at least 3 vertices, got 2"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
             "bad.obj:4: face vertex 3: refers to vertex 7 (the file has 3)"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2147483648000\n",
             "bad.obj:4: face vertex 3: refers to vertex 2147483648000 (the file has 3)"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n",
             "bad.obj:4: face vertex 3: '99999999999999999999999' has no integer vertex index"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n",
             "bad.obj:4: face vertex 3: '0' refers to "
             "vertex 0"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
             "bad.obj:4: face vertex 3: '-4' refers to "
             "vertex -4 (3 defined so far"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
             "bad.obj:4: face vertex 3: 'x' has no integer vertex index"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.5\n",
             "bad.obj:4: face vertex 3: '3.5' has no integer vertex index"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n",
             "bad.obj:5: face vertex 3: '3//2' refers to normal 2 (1 defined)"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n",
             "bad.obj:4: face vertex 1: '1/1' refers to texture coordinate 1 (0 defined)"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/// 2 3\n", "bad.obj:4: face vertex 1: '1///' is not"},
        Case{"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \x1b[2J\n",
             "bad.obj:4: face vertex 3: '\\x1b[2J' has no integer vertex index"},
        Case{"# only a comment\nv 1 2 3\n", "bad.obj: no triangles"});
    CAPTURE(c.text);
    CHECK_THAT(error_of(c.text), Contains(std::string(temp_dir() / c.error)));
}

TEST_CASE("mesh: what OBJ files really contain still loads", "[render]") {
    // comments, CRLF, tabs, groups, materials (the MTL file is never opened), lines, points,
    // vertex colours and w, relative indices, faces listed before their vertices, v/vt/vn
    const std::string text =
        "# exported\r\nmtllib /dev/zero\r\no thing\r\ng part\r\nusemtl red\r\ns 1\r\n"
        "f 1 2 3 # before its vertices\r\n"
        "v 0 0 0\r\nv\t1 0 0 1.0\r\nv 0 1 0 0.5 0.5 0.5\r\nv +1 1 0\r\n"
        "vt 0 0\nvt 1 0 0\nvn 0 0 1\n"
        "f -4 -3 -1\nf 1/1 2/2 4\nl 1 2\np 3\nf 1/1/1 2/2/1 3/2/1\n";
    const auto m = load_obj(write_file("real.obj", text));
    REQUIRE(m);
    CHECK(m->positions.size() == 4);
    CHECK(m->positions[3] == glm::vec3(1, 1, 0));
    CHECK(m->triangles.size() == 4);
    CHECK_FALSE(m->normals_from_file);  // not every face has normals
}

TEST_CASE("mesh: faces of n vertices triangulate into n - 2 triangles of the same area",
          "[render]") {
    const int n = GENERATE(3, 4, 5, 6, 17, 1000);
    CAPTURE(n);
    const auto m = load_obj(write_file(fmt::format("poly{}.obj", n), polygon_obj(n)));
    REQUIRE(m);
    CHECK(m->triangles.size() == static_cast<std::size_t>(n - 2));
    const double exact = n * std::sin(2.0 * std::numbers::pi / n);  // twice the polygon's area
    CHECK(area_z(*m) == Approx(exact).epsilon(1e-5));
}

TEST_CASE("mesh: a quad splits along its shorter diagonal", "[render]") {
    // a kite: the diagonal 1-3 (length 1) is shorter than 0-2 (length 3)
    const auto m = load_obj(write_file("kite.obj",
                                       "v 0 0 0\nv 1 0.5 0\nv 3 0 0\nv 1 -0.5 0\n"
                                       "f 1 4 3 2\n"));
    REQUIRE(m);
    REQUIRE(m->triangles.size() == 2);
    for (const glm::uvec3& t : m->triangles) {  // both triangles hold vertices 2 and 4
        const auto has = [&](unsigned v) { return t.x == v || t.y == v || t.z == v; };
        CHECK((has(1) && has(3)));
    }
}

TEST_CASE("mesh: a concave face is ear-clipped, not fanned", "[render]") {
    // an L of six vertices (area 3): a fan from vertex 1 would cover the notch
    const std::string l = "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n";
    const std::string order = GENERATE(std::string("f 1 2 3 4 5 6\n"),
                                       std::string("f 4 5 6 1 2 3\n"),   // starts at the notch
                                       std::string("f 6 5 4 3 2 1\n"));  // clockwise
    CAPTURE(order);
    const auto m = load_obj(write_file("l.obj", l + order));
    REQUIRE(m);
    CHECK(m->triangles.size() == 4);
    CHECK(std::abs(area_z(*m)) == Approx(2.0 * 3.0));
    for (const glm::uvec3& t : m->triangles) {  // no triangle covers the notch's point (1.5, 1.5)
        const glm::vec2 a(m->positions[t.x]), b(m->positions[t.y]), c(m->positions[t.z]);
        const glm::vec2 p(1.5f, 1.5f);
        const auto side = [&](glm::vec2 u, glm::vec2 v) {
            return (v.x - u.x) * (p.y - u.y) - (v.y - u.y) * (p.x - u.x);
        };
        const float s0 = side(a, b), s1 = side(b, c), s2 = side(c, a);
        CHECK_FALSE(((s0 > 0 && s1 > 0 && s2 > 0) || (s0 < 0 && s1 < 0 && s2 < 0)));
    }
}

TEST_CASE("mesh: a face of 200000 vertices loads in well under a second", "[render]") {
    const int n = 200000;
    const std::string path = write_file("huge-face.obj", polygon_obj(n));
    const auto t0 = std::chrono::steady_clock::now();
    const auto m = load_obj(path);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(m);
    CHECK(m->triangles.size() == static_cast<std::size_t>(n - 2));
    CHECK(seconds < 1.0);
}

TEST_CASE("mesh: a large face that is not convex is refused, quickly", "[render]") {
    // a star: alternate radii 1 and 0.5
    const int n = 2 * (kMaxConcaveFaceVertices + 1);
    std::string text;
    for (int i = 0; i < n; ++i) {
        const double phi = 2.0 * std::numbers::pi * i / n, r = i % 2 ? 0.5 : 1.0;
        text += fmt::format("v {} {} 0\n", r * std::cos(phi), r * std::sin(phi));
    }
    text += "f";
    for (int i = 1; i <= n; ++i) text += fmt::format(" {}", i);
    const auto m = load_obj(write_file("star.obj", text + "\n"));
    REQUIRE_FALSE(m);
    CHECK_THAT(m.error(),
               Contains(fmt::format("star.obj:{}: a face of {} vertices that is not convex (at "
                                    "most {} are triangulated",
                                    n + 1, n, kMaxConcaveFaceVertices)));
    // a star of kMaxConcaveFaceVertices vertices is ear-clipped
    std::string small;
    const int k = static_cast<int>(kMaxConcaveFaceVertices);
    for (int i = 0; i < k; ++i) {
        const double phi = 2.0 * std::numbers::pi * i / k, r = i % 2 ? 0.5 : 1.0;
        small += fmt::format("v {} {} 0\n", r * std::cos(phi), r * std::sin(phi));
    }
    small += "f";
    for (int i = 1; i <= k; ++i) small += fmt::format(" {}", i);
    const auto ok = load_obj(write_file("small-star.obj", small + "\n"));
    REQUIRE(ok);
    CHECK(ok->triangles.size() == static_cast<std::size_t>(k - 2));
}

TEST_CASE("mesh: a FIFO or a device is refused unread", "[render]") {
    const auto call =
        lensbake::testing::call_on_fifo(temp_dir() / "fifo.obj", [](const std::string& p) {
            const auto m = load_obj(p);
            return m ? std::string("(loaded)") : m.error();
        });
    REQUIRE(call.made);
    CHECK(call.in_time);
    CHECK_THAT(call.result, Contains("fifo.obj: not a regular file (a FIFO)"));
    const auto dev = load_obj("/dev/zero");
    REQUIRE_FALSE(dev);
    CHECK_THAT(dev.error(), Contains("/dev/zero: not a regular file (a character device)"));
}

TEST_CASE("mesh: a 400 kB face of 200000 corners over a few vertices takes linear time",
          "[render]") {
    // corners 1 2 1 2 ...: all on a line, a fan of zero-area triangles; 1 2 3 1 2 3 ...: the
    // boundary winds round a triangle again and again, which is not a convex face: refused
    const int period = GENERATE(2, 3);
    CAPTURE(period);
    std::string text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf";
    for (int i = 0; i < 200000; ++i) text += fmt::format(" {}", 1 + i % period);
    const std::string path = write_file(fmt::format("winding{}.obj", period), text + "\n");
    const auto t0 = std::chrono::steady_clock::now();
    const auto m = load_obj(path);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK(seconds < 1.0);
    if (period == 2) {
        REQUIRE(m);
        CHECK(m->triangles.size() == 199998u);
        CHECK(area_z(*m) == 0.0);
    } else {
        REQUIRE_FALSE(m);
        CHECK_THAT(m.error(),
                   Contains("winding3.obj:4: a face of 200000 vertices that is not convex"));
    }
}

// --- texture coordinates ------------------------------------------------------------------------

TEST_CASE("mesh: vt gives one uv per vertex when every corner has one", "[render][uv]") {
    const std::string quad =
        "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\n"
        "vt 0 0\nvt 1 0 0.5\nvt 1 1\nvt 0.25\n";  // w dropped, v = 0
    const auto m = load_obj(write_file("uv-quad.obj", quad + "f 1/1 2/2 3/3 4/4\n"));
    REQUIRE(m);
    REQUIRE(m->positions.size() == 4);
    REQUIRE(m->uvs.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) {
        CAPTURE(i);
        const glm::vec3 p = m->positions[i];
        // each position kept its own vt
        const glm::vec2 expected = p == glm::vec3(0, 0, 0)   ? glm::vec2(0, 0)
                                   : p == glm::vec3(2, 0, 0) ? glm::vec2(1, 0)
                                   : p == glm::vec3(2, 1, 0) ? glm::vec2(1, 1)
                                                             : glm::vec2(0.25f, 0);
        CHECK(m->uvs[i] == expected);
    }
    // relative vt indices
    const auto rel = load_obj(write_file("uv-rel.obj", quad + "f -4/-4 -3/-3 -2/-2 -1/-1\n"));
    REQUIRE(rel);
    CHECK(rel->uvs == m->uvs);
    // one corner without vt: no uvs at all
    const auto some = load_obj(write_file("uv-some.obj", quad + "f 1/1 2/2 3 4/4\n"));
    REQUIRE(some);
    CHECK(some->uvs.empty());
    CHECK(some->positions.size() == 4);
    // no vt anywhere: as before
    const auto none = load_obj(write_file("uv-none.obj", quad + "f 1 2 3 4\n"));
    REQUIRE(none);
    CHECK(none->uvs.empty());
}

TEST_CASE("mesh: a position with two uvs is split; the halves keep one computed normal",
          "[render][uv]") {
    // two triangles folded along the shared edge 1-2 (a roof), no normals in the file
    const std::string roof =
        "v 0 0 0\nv 1 0 0\nv 0.5 1 1\nv 0.5 1 -1\n"
        "vt 0 0\nvt 1 0\nvt 0.5 1\nvt 0.5 0.5\nvt 0.7 0.1\n";
    // same uvs on both sides of the edge: 4 vertices; a seam (vertex 2 has uv 2 in one face and
    // uv 5 in the other): vertex 2 becomes two
    const auto shared = load_obj(write_file("roof.obj", roof + "f 1/1 2/2 3/3\nf 2/2 1/1 4/4\n"));
    const auto seam = load_obj(write_file("seam.obj", roof + "f 1/1 2/2 3/3\nf 2/5 1/1 4/4\n"));
    REQUIRE(shared);
    REQUIRE(seam);
    CHECK(shared->positions.size() == 4);
    REQUIRE(seam->positions.size() == 5);
    CHECK(seam->uvs.size() == 5);
    CHECK_FALSE(seam->normals_from_file);
    // the two copies of (1, 0, 0): the same normal, that of the unsplit mesh (a smooth crest,
    // not a crease at the seam)
    std::vector<std::size_t> copies;
    for (std::size_t i = 0; i < seam->positions.size(); ++i)
        if (seam->positions[i] == glm::vec3(1, 0, 0)) copies.push_back(i);
    REQUIRE(copies.size() == 2);
    CHECK(seam->uvs[copies[0]] != seam->uvs[copies[1]]);
    CHECK(seam->normals[copies[0]] == seam->normals[copies[1]]);
    glm::vec3 unsplit(0.0f);
    for (std::size_t i = 0; i < shared->positions.size(); ++i)
        if (shared->positions[i] == glm::vec3(1, 0, 0)) unsplit = shared->normals[i];
    CHECK(glm::length(seam->normals[copies[0]] - unsplit) < 1e-6f);
    CHECK(std::abs(unsplit.z) < 1e-6f);  // the crest's normal lies between the two faces'
    // with normals and uvs, both split
    const auto both = load_obj(write_file(
        "both.obj", roof + "vn 0 0 1\nvn 0 0 -1\nf 1/1/1 2/2/1 3/3/1\nf 2/5/2 1/1/2 4/4/2\n"));
    REQUIRE(both);
    CHECK(both->normals_from_file);
    CHECK(both->positions.size() == 6);
    CHECK(both->uvs.size() == 6);
}

namespace {

// The surface a ray from o along d hits first (Embree, as the integrator traces).
std::optional<SurfaceHit> trace(const EmbreeScene& es, glm::vec3 o, glm::vec3 d) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = o.x, rh.ray.org_y = o.y, rh.ray.org_z = o.z;
    rh.ray.dir_x = d.x, rh.ray.dir_y = d.y, rh.ray.dir_z = d.z;
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(es.handle(), &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
    return es.surface(o, d, rh.ray.tfar, rh.hit.geomID, rh.hit.primID, rh.hit.instID[0], rh.hit.u,
                      rh.hit.v);
}

// dpdu's contract: unit, perpendicular to the shading normal.
void check_tangent(const SurfaceHit& h) {
    CHECK(glm::length(h.dpdu) == Approx(1.0f).margin(1e-5));
    CHECK(std::abs(glm::dot(h.dpdu, h.n_shading)) < 1e-5f);
    CHECK(std::abs(h.bitangent_sign) == 1.0f);
}

}  // namespace

TEST_CASE("surface: uv and dp/du of each kind of surface", "[render][uv]") {
    Scene scene;
    // a mesh in the plane z = 0, uv = (x, y) / 2 for the first triangle, mirrored in u for the
    // second, degenerate (all one uv) for the third; placed twice: as is at z = -5 and rotated
    // 90 degrees about y and scaled by 3 at x = 10
    const auto mesh = load_obj(write_file("uv-surface.obj",
                                          "v 0 0 0\nv 2 0 0\nv 0 2 0\n"
                                          "v 4 0 0\nv 6 0 0\nv 4 2 0\n"
                                          "v 8 0 0\nv 10 0 0\nv 8 2 0\n"
                                          "vt 0 0\nvt 1 0\nvt 0 1\nvt -2 0\nvt -3 0\nvt -2 1\n"
                                          "vt 0.5 0.5\n"
                                          "f 1/1 2/2 3/3\nf 4/4 5/5 6/6\nf 7/7 8/7 9/7\n"));
    REQUIRE(mesh);
    scene.meshes.push_back(*mesh);
    MeshShape plain;
    plain.scene_from_mesh = glm::translate(glm::dmat4(1.0), glm::dvec3(0, 0, -5));
    scene.shapes.push_back(plain);
    MeshShape turned;
    turned.scene_from_mesh =
        glm::translate(glm::dmat4(1.0), glm::dvec3(10, 0, 0)) *
        glm::rotate(glm::dmat4(1.0), std::numbers::pi / 2, glm::dvec3(0, 1, 0)) *
        glm::scale(glm::dmat4(1.0), glm::dvec3(3.0));
    scene.shapes.push_back(turned);
    scene.shapes.push_back(SphereShape{glm::dvec3(0, 20, 0), 1.0, 0});
    // a skewed quad: corner (0, -20, 0), edges (4, 0, 0) and (1, 2, 0)
    scene.shapes.push_back(
        QuadShape{glm::dvec3(0, -20, 0), glm::dvec3(4, 0, 0), glm::dvec3(1, 2, 0), 0});
    scene.shapes.push_back(PlaneShape{glm::dvec3(0, -100, 0), glm::dvec3(0, 1, 0), 0});
    const auto built = EmbreeScene::build(scene, 1);
    REQUIRE(built);
    const EmbreeScene& es = **built;
    const glm::vec3 down_z(0, 0, -1);

    SECTION("a mesh: interpolated uvs, dp/du from positions and uvs, in scene space") {
        const auto h = trace(es, {0.5f, 0.3f, 0}, down_z);  // into the first triangle at z = -5
        REQUIRE(h);
        CHECK(h->uv.x == Approx(0.25f));
        CHECK(h->uv.y == Approx(0.15f));
        CHECK(glm::length(h->dpdu - glm::vec3(1, 0, 0)) < 1e-5f);
        CHECK(h->bitangent_sign == 1.0f);
        check_tangent(*h);
        // mirrored: u decreases along +x
        const auto m = trace(es, {4.5f, 0.5f, 0}, down_z);
        REQUIRE(m);
        CHECK(m->uv.x == Approx(-2.25f));
        CHECK(m->uv.y == Approx(0.25f));
        CHECK(glm::length(m->dpdu - glm::vec3(-1, 0, 0)) < 1e-5f);
        CHECK(m->bitangent_sign == -1.0f);  // dp/dv = +y = -cross(n, dpdu)
        check_tangent(*m);
        // degenerate uvs: any tangent, still unit and perpendicular
        const auto d = trace(es, {8.5f, 0.5f, 0}, down_z);
        REQUIRE(d);
        CHECK(d->uv == glm::vec2(0.5f, 0.5f));
        check_tangent(*d);
        // the turned instance: mesh +x is scene -z, scale 3; hit from +x at mesh (0.5, 0.3)
        const auto r = trace(es, {20, 0.9f, -1.5f}, {-1, 0, 0});
        REQUIRE(r);
        CHECK(r->uv.x == Approx(0.25f));
        CHECK(r->uv.y == Approx(0.15f));
        CHECK(glm::length(r->dpdu - glm::vec3(0, 0, -1)) < 1e-5f);
        check_tangent(*r);
    }
    SECTION("a sphere: lat-long, u = 0.5 toward +z growing toward +x, v = 1 at the top") {
        const glm::vec3 c(0, 20, 0);
        const auto front = trace(es, c + glm::vec3(0, 0, 5), down_z);
        REQUIRE(front);
        CHECK(front->uv.x == Approx(0.5f));
        CHECK(front->uv.y == Approx(0.5f));
        CHECK(glm::length(front->dpdu - glm::vec3(1, 0, 0)) < 1e-5f);
        check_tangent(*front);
        const auto side = trace(es, c + glm::vec3(5, 0, 0), {-1, 0, 0});
        REQUIRE(side);
        CHECK(side->uv.x == Approx(0.75f));
        CHECK(glm::length(side->dpdu - glm::vec3(0, 0, -1)) < 1e-5f);
        const auto top = trace(es, c + glm::vec3(0, 5, 0), {0, -1, 0});
        REQUIRE(top);
        CHECK(top->uv.y == Approx(1.0f));
        check_tangent(*top);  // at the pole: any tangent
        // 45 degrees up: v = 1 - 45 / 180
        const auto up = trace(es, c + glm::vec3(0, std::sqrt(0.5f), 5), down_z);
        REQUIRE(up);
        CHECK(up->uv.y == Approx(0.75f).margin(1e-4));
    }
    SECTION("a quad: (a, b) of corner + a edge_u + b edge_v, also skewed") {
        for (const glm::vec2 ab :
             {glm::vec2(0.25f, 0.75f), glm::vec2(0.9f, 0.1f), glm::vec2(0.5f, 0.5f)}) {
            const glm::vec3 p =
                glm::vec3(0, -20, 0) + ab.x * glm::vec3(4, 0, 0) + ab.y * glm::vec3(1, 2, 0);
            const auto h = trace(es, p + glm::vec3(0, 0, 1), down_z);
            REQUIRE(h);
            CHECK(h->uv.x == Approx(ab.x).margin(1e-5));
            CHECK(h->uv.y == Approx(ab.y).margin(1e-5));
            CHECK(glm::length(h->dpdu - glm::vec3(1, 0, 0)) < 1e-5f);
            check_tangent(*h);
        }
    }
    SECTION("a plane: metres along t = +x and b = -z for a floor") {
        const auto h = trace(es, {2, -99, -3}, {0, -1, 0});
        REQUIRE(h);
        CHECK(h->uv.x == Approx(2.0f));
        CHECK(h->uv.y == Approx(3.0f));
        CHECK(glm::length(h->dpdu - glm::vec3(1, 0, 0)) < 1e-6f);
        check_tangent(*h);
    }
}

TEST_CASE("surface: a mesh without uvs has uv 0 and a unit tangent", "[render][uv]") {
    Scene scene;
    const auto mesh = load_obj(write_file("no-uv.obj", "v 0 0 0\nv 2 0 1\nv 0 2 1\nf 1 2 3\n"));
    REQUIRE(mesh);
    scene.meshes.push_back(*mesh);
    scene.shapes.push_back(MeshShape{});
    const auto built = EmbreeScene::build(scene, 1);
    REQUIRE(built);
    const auto h = trace(**built, {0.5f, 0.5f, 5}, {0, 0, -1});
    REQUIRE(h);
    CHECK(h->uv == glm::vec2(0.0f));
    check_tangent(*h);
}

TEST_CASE("surface: a sphere's uv matches the lat-long formula everywhere; it can be turned off",
          "[render][uv]") {
    Scene scene;
    scene.shapes.push_back(SphereShape{glm::dvec3(1, 2, 3), 0.5, 0});
    const auto built = EmbreeScene::build(scene, 1);
    REQUIRE(built);
    EmbreeScene& es = **built;
    const glm::vec3 c(1, 2, 3);
    std::mt19937 rng(17);
    std::normal_distribution<float> g;
    double worst = 0.0;
    for (int k = 0; k < 20000; ++k) {
        const glm::vec3 n = glm::normalize(glm::vec3(g(rng), g(rng), g(rng)));
        const auto h = trace(es, c + 3.0f * n, -n);
        REQUIRE(h);
        check_tangent(*h);
        const glm::dvec3 m = glm::normalize(glm::dvec3(h->n_shading));
        const double u = 0.5 + std::atan2(m.x, m.z) / (2.0 * std::numbers::pi);
        const double v = 1.0 - std::acos(m.y) / std::numbers::pi;
        double du = std::abs(h->uv.x - u);
        du = std::min(du, 1.0 - du);  // across the seam
        worst = std::max({worst, du, std::abs(h->uv.y - v)});
        // dpdu points east: along d/du of the mapping
        const glm::dvec3 east = glm::normalize(glm::dvec3(m.z, 0.0, -m.x));
        if (m.x * m.x + m.z * m.z > 1e-6) CHECK(glm::dot(glm::dvec3(h->dpdu), east) > 0.9999);
    }
    CHECK(worst < 2e-6);
    es.sphere_texture_coordinates = false;
    const auto off = trace(es, c + glm::vec3(0, 0, 3), {0, 0, -1});
    REQUIRE(off);
    CHECK(off->uv == glm::vec2(0.0f));
    check_tangent(*off);
}
