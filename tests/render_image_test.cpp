// Rendering (render/frame/renderer.h): where things land in the image, radiometry against values
// derived by hand, and determinism across thread counts.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>

#include <unistd.h>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "common/sampling/random.h"
#include "render/frame/renderer.h"
#include "render/frame/sample_stream.h"
#include "render/camera/scene_camera.h"
#include "render/scene/scene_file.h"

using namespace lensbake;
using namespace lensbake::render;

namespace {

constexpr double kPi = std::numbers::pi;

RenderResult render_text(const std::string& text, int threads = 1) {
    auto scene = parse_scene(text, "test.json");
    INFO(text);
    REQUIRE(scene);
    auto cam = make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(cam);
    RenderOptions options;
    options.threads = threads;
    auto result = render::render(*scene, *cam, options);
    REQUIRE(result);
    return std::move(*result);
}

// Intensity-weighted centroid of the red channel, in continuous pixel coordinates.
glm::dvec2 centroid(const image::Image& im) {
    double sum = 0.0, sx = 0.0, sy = 0.0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const double v = im.at(x, y).r;
            sum += v;
            sx += v * (x + 0.5);
            sy += v * (y + 0.5);
        }
    REQUIRE(sum > 0.0);
    return {sx / sum, sy / sum};
}

std::string vec(const glm::dvec3& v) {
    return fmt::format("[{}, {}, {}]", v.x, v.y, v.z);
}

// A UV sphere of radius 1 as an OBJ file without normals (written once per test run).
std::string sphere_obj() {
    static const std::string path = [] {
        const auto p = std::filesystem::temp_directory_path() /
                       ("lensbake_render_image_test_" + std::to_string(::getpid()) + ".obj");
        std::ofstream out(p);
        const int rings = 12, segments = 24;
        for (int i = 0; i <= rings; ++i)
            for (int j = 0; j < segments; ++j) {
                const double theta = kPi * i / rings, phi = 2.0 * kPi * j / segments;
                out << fmt::format("v {} {} {}\n", std::sin(theta) * std::cos(phi), std::cos(theta),
                                   std::sin(theta) * std::sin(phi));
            }
        for (int i = 0; i < rings; ++i)
            for (int j = 0; j < segments; ++j) {
                const int a = i * segments + j + 1, b = i * segments + (j + 1) % segments + 1;
                out << fmt::format("f {} {} {}\nf {} {} {}\n", a, a + segments, b, b, a + segments,
                                   b + segments);
            }
        return p.string();
    }();
    return path;
}

}  // namespace

TEST_CASE("render: the integrator's random numbers are sampling::uniform_f", "[render]") {
    for (std::uint32_t s = 0; s < 50; ++s) {
        const sampling::SampleKey key{0x1234u + s, 77u * s, s};
        const SampleStream stream(key);
        for (std::uint32_t d = 0; d < 40; d += 3)
            CHECK(stream.uniform(d) == sampling::uniform_f(key, d));
    }
}

TEST_CASE("render: a small emitter lands at the pixel the camera geometry predicts", "[render]") {
    // Camera at the sensor centre pos, looking at look_at, y up: right r = normalize(cross(f, up)),
    // up u = cross(r, f). The sphere sits 5 m in front of the sensor, 0.3 m to the right and 0.2
    // m below the axis. Through a pinhole f = 50 mm in front of the sensor its image is
    // f X / (5000 mm - f) to the right of the centre and f Y / (5000 - f) below it; a 36 mm
    // sensor over 101 pixels, the centre at pixel coordinate 50.5.
    const glm::dvec3 pos(2, 1, 3), look(0, 1, 0);
    const glm::dvec3 f = glm::normalize(look - pos);
    const glm::dvec3 r = glm::normalize(glm::cross(f, glm::dvec3(0, 1, 0)));
    const glm::dvec3 u = glm::cross(r, f);
    const glm::dvec3 centre = pos + 5.0 * f + 0.3 * r - 0.2 * u;
    const std::string kind = GENERATE("pinhole", "thinlens");
    const std::string text = fmt::format(R"({{
        "camera": {{"type": "{}", "focal_length_mm": 50, "fstop": 8, "focus_m": 5,
                    "sensor_mm": [36, 36], "position": {}, "look_at": {}}},
        "film": {{"width": 101, "height": 101, "spp": 64}},
        "materials": {{"glow": {{"type": "emissive", "radiance": 1}}}},
        "shapes": [{{"type": "sphere", "center": {}, "radius": 0.05, "material": "glow"}}]}})",
                                         kind, vec(pos), vec(look), vec(centre));
    auto scene = parse_scene(text, "test.json");
    REQUIRE(scene);
    auto cam = make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(cam);
    // image distance: f for the pinhole; s_i for the thin lens, which images the plane 5 m from
    // the sensor (s_o = 5000 - s_i) with magnification s_i / s_o
    const double s_i = kind == std::string("pinhole")
                           ? 50.0
                           : std::get<camera::ThinLensCamera>(cam->model).image_distance_mm;
    const double scale = s_i / (5000.0 - s_i) / 36.0 * 101.0;  // pixels per mm of the object
    const glm::dvec2 expected(50.5 + 300.0 * scale, 50.5 + 200.0 * scale);
    const RenderResult result = render_text(text);
    const glm::dvec2 c = centroid(result.image);
    CAPTURE(kind, c.x, c.y, expected.x, expected.y);
    CHECK(std::abs(c.x - expected.x) < 0.05);
    CHECK(std::abs(c.y - expected.y) < 0.05);
}

TEST_CASE("render: 1 and 2 threads give bit-identical images", "[render]") {
    const std::string text = R"({
        "camera": {"type": "thinlens", "focal_length_mm": 35, "fstop": 2, "focus_m": 3,
                   "sensor_mm": [36, 36], "position": [0, 1, 4], "look_at": [0, 0.5, 0]},
        "film": {"width": 40, "height": 40, "spp": 20, "seed": 3},
        "materials": {"floor": {"type": "diffuse", "albedo": 0.5},
                      "chrome": {"type": "mirror", "tint": 0.8},
                      "gold": {"type": "glossy", "tint": [0.8, 0.6, 0.2], "roughness": 0.3, "albedo": 0.1}},
        "shapes": [{"type": "plane", "material": "floor"},
                   {"type": "sphere", "center": [-0.6, 0.5, 0], "radius": 0.5, "material": "chrome"},
                   {"type": "sphere", "center": [0.6, 0.5, 0], "radius": 0.5, "material": "gold"},
                   {"type": "quad", "corner": [-2, 0, -1], "edge_u": [4, 0, 0], "edge_v": [0, 2, 0], "material": "floor"},
                   {"type": "mesh", "file": ")" +
                             sphere_obj() + R"(", "material": "chrome",
                    "transform": {"translate": [0, 0.3, 1], "scale": 0.3}},
                   {"type": "mesh", "file": ")" +
                             sphere_obj() + R"(", "material": "gold",
                    "transform": {"translate": [0.5, 0.2, 1.5], "rotate_deg": [30, 0, 0], "scale": [0.2, 0.1, 0.2]}}],
        "lights": [{"type": "quad", "corner": [-0.5, 3, -0.5], "edge_u": [0, 0, 1], "edge_v": [1, 0, 0], "radiance": 5},
                   {"type": "sphere", "center": [2, 2, 2], "radius": 0.2, "radiance": 10},
                   {"type": "point", "position": [-2, 2, 2], "intensity": 2},
                   {"type": "environment", "radiance": 0.1}]})";
    const RenderResult one = render_text(text, 1);
    const RenderResult two = render_text(text, 2);
    REQUIRE(one.image.pixels.size() == two.image.pixels.size());
    CHECK(std::memcmp(one.image.pixels.data(), two.image.pixels.data(),
                      one.image.pixels.size() * sizeof(glm::vec3)) == 0);
    CHECK(one.stats.rays == two.stats.rays);
    CHECK(one.stats.camera_rays == 40u * 40u * 20u);
    CHECK(one.stats.blocked_samples == 0u);
    // and the picture is not empty
    double sum = 0.0;
    for (const glm::vec3& p : one.image.pixels) sum += p.g;
    CHECK(sum > 0.0);
}

TEST_CASE("render: a constant environment L images to L at the centre", "[render]") {
    // a 4 mm sensor: the centre pixel spans 0.8 mm, where a real lens's cos^4 falloff and
    // vignetting are well below 1 %
    const std::string camera = GENERATE(
        std::string(R"({"type": "pinhole", "sensor_mm": [4, 4]})"),
        std::string(
            R"({"type": "thinlens", "focal_length_mm": 50, "fstop": 2, "sensor_mm": [4, 4]})"),
        std::string(
            R"({"type": "realistic", "lens": "lenses/double-gauss-50mm.lens", "sensor_mm": [4, 4]})"));
    const RenderResult r = render_text(R"({"camera": )" + camera + R"(,
        "film": {"width": 5, "height": 5, "spp": 1024},
        "lights": [{"type": "environment", "radiance": [0.25, 1.5, 3]}]})");
    const glm::vec3 c = r.image.at(2, 2);
    CAPTURE(camera);
    CHECK(c.r == Approx(0.25).epsilon(0.02));
    CHECK(c.g == Approx(1.5).epsilon(0.02));
    CHECK(c.b == Approx(3.0).epsilon(0.02));
}

TEST_CASE("render: a diffuse plane under a constant sky reflects albedo * L", "[render]") {
    // E = integral of L cos over the hemisphere = pi L; L_o = albedo / pi * E = albedo L
    const RenderResult r = render_text(R"({
        "camera": {"type": "pinhole", "sensor_mm": [1, 1], "focal_length_mm": 100,
                   "position": [0, 2, 2], "look_at": [0, 0, 0]},
        "film": {"width": 1, "height": 1, "spp": 64},
        "materials": {"m": {"type": "diffuse", "albedo": [0.2, 0.5, 0.8]}},
        "shapes": [{"type": "plane", "material": "m"}],
        "lights": [{"type": "environment", "radiance": 2}]})");
    const glm::vec3 c = r.image.at(0, 0);
    CHECK(c.r == Approx(0.4).epsilon(0.005));
    CHECK(c.g == Approx(1.0).epsilon(0.005));
    CHECK(c.b == Approx(1.6).epsilon(0.005));
}

TEST_CASE("render: direct light from point, sphere and quad lights matches closed forms",
          "[render]") {
    // The camera looks at the origin of a diffuse plane (albedo 0.5) from the side; its single
    // pixel covers about 0.1 mm there. Each light is centred 1 m above the origin. The whole
    // scene also moves 200 m along x, where ray origins are offset by ~4 mm: the shadow ray must
    // still end short of the light's own surface.
    const double tx = GENERATE(0.0, 200.0);
    const double albedo = 0.5;
    std::string light;
    double expected = 0.0;
    SECTION("point light: L = albedo / pi * I / h^2") {
        light = fmt::format(R"({{"type": "point", "position": [{}, 1, 0], "intensity": 3}})", tx);
        expected = albedo / kPi * 3.0;
    }
    SECTION("sphere light: E = pi L sin^2(theta), sin(theta) = r / h") {
        light = fmt::format(
            R"({{"type": "sphere", "center": [{}, 1, 0], "radius": 0.3, "radiance": 4}})", tx);
        expected = albedo / kPi * (kPi * 4.0 * 0.09);
    }
    SECTION("quad light: E = pi L F, F for a square above the point (four corner rectangles)") {
        // F(corner rectangle a x b at height h) = 1 / (2 pi) (X / sqrt(1 + X^2) atan(Y /
        // sqrt(1 + X^2)) + Y / sqrt(1 + Y^2) atan(X / sqrt(1 + Y^2))), X = a / h, Y = b / h
        light = fmt::format(
            R"({{"type": "quad", "corner": [{}, 1, -0.5], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "radiance": 2}})",
            tx - 0.5);
        // cross(edge_u, edge_v) = (0, -1, 0): it faces the plane
        const double X = 0.5, s = std::sqrt(1.0 + X * X);
        const double f_corner = 1.0 / (2.0 * kPi) * 2.0 * (X / s * std::atan(X / s));
        expected = albedo / kPi * (kPi * 2.0 * 4.0 * f_corner);
    }
    const RenderResult r = render_text(fmt::format(R"({{
        "camera": {{"type": "pinhole", "sensor_mm": [0.05, 0.05], "focal_length_mm": 100,
                   "position": [{}, 0.5, 2], "look_at": [{}, 0, 0]}},
        "film": {{"width": 1, "height": 1, "spp": 4096}},
        "materials": {{"m": {{"type": "diffuse", "albedo": 0.5}}}},
        "shapes": [{{"type": "plane", "point": [{}, 0, 0], "material": "m"}}],
        "lights": [)", tx, tx, tx) + light + "]}");
    CAPTURE(light, tx);
    CHECK(r.image.at(0, 0).r == Approx(expected).epsilon(0.02));
}

TEST_CASE("render: quad lights emit on one side only", "[render]") {
    // the camera looks along -z at a light whose front (cross(edge_u, edge_v)) faces +z or -z
    const bool facing = GENERATE(true, false);
    const std::string edges = facing ? R"("edge_u": [2, 0, 0], "edge_v": [0, 2, 0])"
                                     : R"("edge_u": [0, 2, 0], "edge_v": [2, 0, 0])";
    const RenderResult r = render_text(R"({
        "camera": {"type": "pinhole", "sensor_mm": [1, 1]},
        "film": {"width": 3, "height": 3, "spp": 4},
        "lights": [{"type": "quad", "corner": [-1, -1, -5], )" +
                                       edges + R"(, "radiance": 3}]})");
    CHECK(r.image.at(1, 1).r == (facing ? 3.0f : 0.0f));
}

TEST_CASE("render: mirror and glossy reflection of a constant sky", "[render]") {
    const std::string material =
        GENERATE(std::string(R"({"type": "mirror", "tint": 0.7})"),
                 std::string(R"({"type": "glossy", "tint": 0.7, "roughness": 0.3})"));
    const int max_depth = GENERATE(0, 1);
    const RenderResult r = render_text(R"({
        "camera": {"type": "pinhole", "sensor_mm": [1, 1], "focal_length_mm": 100,
                   "position": [0, 2, 2], "look_at": [0, 0, 0]},
        "film": {"width": 1, "height": 1, "spp": 1024},
        "render": {"max_depth": )" + std::to_string(max_depth) +
                                       R"(},
        "materials": {"m": )" + material +
                                       R"(},
        "shapes": [{"type": "plane", "material": "m"}],
        "lights": [{"type": "environment", "radiance": 2}]})");
    const float c = r.image.at(0, 0).r;
    CAPTURE(material, max_depth);
    if (max_depth == 0) {
        CHECK(c == 0.0f);  // no reflection ray, no albedo: black
    } else if (material.find("mirror") != std::string::npos) {
        CHECK(c == Approx(0.7 * 2.0).epsilon(1e-5));
    } else {
        // weight tint * G1(wi) <= tint: a little energy is lost, none is created (GGX at alpha =
        // 0.09 loses about 1 % at 45 degrees)
        CHECK(c <= 0.7f * 2.0f);
        CHECK(c > 0.95f * 0.7f * 2.0f);
    }
}

TEST_CASE("render: a mesh sphere with interpolated normals shades like the exact sphere",
          "[render]") {
    // Diffuse, lit by a point light: the shading follows the normal, so faceting (face normals)
    // or a wrong instance transform of the normals would show as differences. The instance
    // scales and turns the unit sphere.
    const auto scene = [](const std::string& shape) {
        return R"({
        "camera": {"type": "pinhole", "sensor_mm": [36, 36], "focal_length_mm": 50,
                   "position": [0, 0, 3], "look_at": [0, 0, 0]},
        "film": {"width": 48, "height": 48, "spp": 16},
        "materials": {"m": {"type": "diffuse", "albedo": 0.8}},
        "shapes": [)" +
               shape + R"(],
        "lights": [{"type": "point", "position": [2, 2, 3], "intensity": 20}]})";
    };
    const RenderResult exact = render_text(
        scene(R"({"type": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "m"})"));
    const RenderResult mesh = render_text(
        scene(R"({"type": "mesh", "file": ")" + sphere_obj() +
              R"(", "material": "m", "transform": {"scale": 0.5, "rotate_deg": [30, 40, 90]}})"));
    // compare the pixels well inside the silhouette (the polygon's outline differs)
    double diff = 0.0, sum = 0.0;
    int n = 0;
    for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x) {
            const double dx = x + 0.5 - 24.0, dy = y + 0.5 - 24.0;
            if (std::hypot(dx, dy) > 0.8 * 12.4) continue;  // the sphere's image: radius ~12.4 px
            diff += std::abs(exact.image.at(x, y).r - mesh.image.at(x, y).r);
            sum += exact.image.at(x, y).r;
            ++n;
        }
    REQUIRE(n > 300);
    CAPTURE(diff / sum);
    CHECK(diff / sum < 0.02);
}

TEST_CASE("render: a ray Embree cannot take is never given to it; the render fails instead",
          "[render]") {
    // The scene reader's bounds make such a ray impossible: here the camera is moved past them
    // after the checks, as a bug would, and the render must fail with a message, not abort.
    auto scene = parse_scene(R"({"camera": {"type": "pinhole", "sensor_mm": [36, 36]},
        "film": {"width": 8, "height": 8, "spp": 1},
        "materials": {"m": {"type": "diffuse"}},
        "shapes": [{"type": "sphere", "center": [0, 0, -3], "radius": 1, "material": "m"}],
        "lights": [{"type": "point", "position": [0, 3, 0], "intensity": 1}]})",
                             "test.json");
    REQUIRE(scene);
    auto cam = make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(cam);
    const double where = GENERATE(1e30, std::numeric_limits<double>::quiet_NaN());
    cam->frame.position_m = glm::dvec3(0.0, 0.0, where);
    const auto result = render::render(*scene, *cam, RenderOptions{});
    REQUIRE_FALSE(result);
    CHECK_THAT(result.error(), Catch::Matchers::Contains("64 rays with a coordinate that is not "
                                                         "finite (or beyond 1.8e+18) were not "
                                                         "traced"));
}

TEST_CASE("render: radiance that overflows a float is an error, not an image", "[render]") {
    // past the reader's bound on emission (a Scene built in code): every pixel sees the sky
    auto scene = parse_scene(R"({"camera": {"type": "pinhole", "sensor_mm": [36, 36]},
        "film": {"width": 8, "height": 8, "spp": 1},
        "lights": [{"type": "environment", "radiance": 1}]})",
                             "test.json");
    REQUIRE(scene);
    auto& sky = std::get<EnvironmentLight>(scene->lights[0]);
    sky.radiance = glm::vec3(
        GENERATE(std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN()));
    auto cam = make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(cam);
    const auto result = render::render(*scene, *cam, RenderOptions{});
    REQUIRE_FALSE(result);
    CHECK_THAT(result.error(), Catch::Matchers::StartsWith("pixel (0, 0) came out "));
    CHECK_THAT(result.error(), Catch::Matchers::Contains("no image is written"));
}
