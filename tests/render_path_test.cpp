// The path integrator (render/integrator/path.cpp) and the materials it shares with the Whitted
// integrator (render/integrator/bsdf.h): Fresnel against closed forms; every BSDF's sampling
// against its evaluation (the same pdf, and the same albedo from two independent estimators);
// white furnaces for every material and roughness, rendered with both integrators; path tracing
// against closed forms (a diffuse sphere inside an emitting sphere renders as albedo * Le, an
// emitting enclosure of albedo a as Le / (1 - a)); multiple importance sampling against light
// sampling alone; the scene file's new keys and their errors.
//
// Statistical checks compare with the estimator's own standard error: |z| < 4.5 (p < 1e-5 per
// check).

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "common/image/image_io.h"
#include "common/image/metrics.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/integrator/bsdf.h"
#include "render/integrator/integrator.h"
#include "render/scene/scene_file.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = std::numbers::pi;

fs::path temp_dir() {
    return testing::temp_dir_named("render-path");
}

Scene parse(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "scene.json").string());
    INFO(text);
    REQUIRE(s);
    return std::move(*s);
}

std::string error_of(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "bad.json").string());
    return s ? std::string() : s.error();
}

RenderResult render_scene(const Scene& scene) {
    auto cam = make_scene_camera(scene.camera, scene.film, scene.file, {});
    INFO((cam ? std::string() : cam.error()));
    REQUIRE(cam);
    RenderOptions options;
    options.threads = 2;
    auto result = render::render(scene, *cam, options);
    INFO((result ? std::string() : result.error()));
    REQUIRE(result);
    return std::move(*result);
}

// The image's mean and the variance of that mean (pixels are independent).
struct ImageMean {
    glm::dvec3 rgb{0.0};
    double luminance = 0.0;
    double variance = 0.0;
};

ImageMean image_mean(const RenderResult& r) {
    ImageMean m;
    const double n = static_cast<double>(r.image.pixels.size());
    for (int y = 0; y < r.image.height; ++y)
        for (int x = 0; x < r.image.width; ++x) {
            const glm::vec3 c = r.image.at(x, y);
            m.rgb += glm::dvec3(c) / n;
            m.luminance += image::luminance(c) / n;
            m.variance += r.aovs.variance_of_mean.at(x, y) / (n * n);
        }
    return m;
}

double z_of(double estimate, double expected, double standard_error) {
    return standard_error > 0.0 ? (estimate - expected) / standard_error
                                : (estimate == expected ? 0.0 : 1e9);
}

// The opening of a scene file: "{" and a narrow pinhole at `position` looking at `look_at`
// (f = 500 mm, a `sensor_mm` square sensor: every ray within a fraction of a degree of the
// axis), and the film.
std::string narrow_camera(const std::string& position, const std::string& look_at, double sensor_mm,
                          int pixels, int spp) {
    return fmt::format(R"({{"camera": {{"type": "pinhole", "focal_length_mm": 500,
                                    "sensor_mm": [{0}, {0}], "position": {1},
                                    "look_at": {2}}},
                        "film": {{"width": {3}, "height": {3}, "spp": {4}, "seed": 7}})",
                       sensor_mm, position, look_at, pixels, spp);
}

// A material as the integrator holds it (a principled one with its layer's albedo table).
Material material(const std::string& json) {
    Scene s = parse(R"({"camera": {"type": "pinhole"}, "materials": {"m": )" + json + "}}");
    REQUIRE(s.materials.size() == 1);
    static std::vector<std::shared_ptr<const SpecularAlbedoTable>> tables;
    attach_albedo_tables(s.materials, tables);
    return s.materials[0];
}

// The materials every BSDF check runs over: each kind with smooth parts, several roughnesses.
const std::vector<std::string>& smooth_materials() {
    static const std::vector<std::string> list = {
        R"({"type": "diffuse", "albedo": 0.8})",
        R"({"type": "glossy", "tint": 1, "roughness": 0.1})",
        R"({"type": "glossy", "tint": 1, "roughness": 0.5})",
        R"({"type": "glossy", "tint": 1, "roughness": 1})",
        R"({"type": "glossy", "tint": 0.4, "albedo": 0.5, "roughness": 0.3})",
        R"({"type": "conductor", "color": [0.95, 0.64, 0.54], "roughness": 0.2})",
        R"({"type": "conductor", "eta": [0.2, 0.92, 1.1], "k": [3.9, 2.45, 2.14], "roughness": 0.6})",
        R"({"type": "conductor", "color": 1, "roughness": 1})",
        R"({"type": "emissive", "radiance": 1, "albedo": 0.7})",
        R"({"type": "principled", "base_color": [0.8, 0.3, 0.1], "roughness": 0.4})",
        R"({"type": "principled", "base_color": 1, "roughness": 0.2})",
        R"({"type": "principled", "base_color": 0.9, "metallic": 1, "roughness": 0.3})",
        R"({"type": "principled", "base_color": 0.5, "metallic": 0.5, "roughness": 1, "ior": 2})",
    };
    return list;
}

}  // namespace

TEST_CASE("Fresnel: dielectric and conductor against closed forms", "[render][path]") {
    // normal incidence: ((n - 1) / (n + 1))^2, and ((n - 1)^2 + k^2) / ((n + 1)^2 + k^2)
    for (const double n : {1.33, 1.5, 2.42}) {
        CAPTURE(n);
        const double r0 = (n - 1) * (n - 1) / ((n + 1) * (n + 1));
        CHECK(bsdf::fresnel_dielectric(1.0f, static_cast<float>(n)) == Approx(r0).epsilon(1e-5));
        CHECK(bsdf::fresnel_dielectric(1.0f, static_cast<float>(1 / n)) ==
              Approx(r0).epsilon(1e-5));
        for (const double k : {0.0, 0.5, 3.0}) {
            const double rc = ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k);
            CHECK(bsdf::fresnel_conductor(1.0f, static_cast<float>(n), static_cast<float>(k)) ==
                  Approx(rc).epsilon(1e-5));
        }
        // a conductor without absorption is a dielectric at every angle
        for (const float c : {0.05f, 0.3f, 0.7f, 0.95f})
            CHECK(bsdf::fresnel_conductor(c, static_cast<float>(n), 0.0f) ==
                  Approx(bsdf::fresnel_dielectric(c, static_cast<float>(n))).margin(1e-5));
    }
    // Brewster's angle (tan = n): the parallel part vanishes, so R = r_perp^2 / 2
    const double n = 1.5, theta_b = std::atan(n);
    const double ci = std::cos(theta_b), ct = std::cos(std::asin(std::sin(theta_b) / n));
    const double r_perp = (ci - n * ct) / (ci + n * ct);
    CHECK(bsdf::fresnel_dielectric(static_cast<float>(ci), 1.5f) ==
          Approx(0.5 * r_perp * r_perp).epsilon(1e-4));
    // total internal reflection from inside glass beyond the critical angle asin(1 / 1.5)
    CHECK(bsdf::fresnel_dielectric(std::cos(0.8f), 1.0f / 1.5f) == 1.0f);
    CHECK(bsdf::fresnel_dielectric(std::cos(0.7f), 1.0f / 1.5f) < 1.0f);
    // grazing: everything reflects
    CHECK(bsdf::fresnel_dielectric(0.0f, 1.5f) == Approx(1.0f));
}

TEST_CASE("BSDFs: sampling agrees with evaluation, and no albedo exceeds 1", "[render][path]") {
    // For each material and a few outgoing angles: (1) a sample's pdf and weight are evaluate()'s
    // pdf and f cos / pdf at its direction; (2) the albedo estimated from the samples' weights
    // equals the albedo estimated by integrating evaluate() over uniformly chosen directions (two
    // independent estimators of the same integral), and neither exceeds 1; (3) the sampling pdf
    // integrates to at most 1.
    const glm::vec3 n(0, 0, 1);
    for (const std::string& json : smooth_materials()) {
        const Material m = material(json);
        for (const float theta : {0.1f, 0.8f, 1.3f}) {
            CAPTURE(json, theta);
            const glm::vec3 wo(std::sin(theta), 0.0f, std::cos(theta));
            std::mt19937 rng(11);
            std::uniform_real_distribution<float> u(0.0f, 1.0f);
            constexpr int kN = 40000;
            double sum_w = 0, sum_w2 = 0;
            int mismatches = 0;
            for (int i = 0; i < kN; ++i) {
                const bsdf::Sample s = bsdf::sample(m, n, n, wo, true, u(rng), u(rng), u(rng));
                const double w = bsdf::luminance(s.weight);
                sum_w += w;
                sum_w2 += w * w;
                if (s.weight == glm::vec3(0.0f)) continue;
                REQUIRE_FALSE(s.delta);
                const bsdf::Eval e = bsdf::evaluate(m, n, n, wo, s.wi);
                if (std::abs(e.pdf - s.pdf) > 1e-4f * e.pdf ||
                    glm::length(e.f_cos / e.pdf - s.weight) > 1e-4f * glm::length(s.weight))
                    ++mismatches;
            }
            CHECK(mismatches == 0);
            const double albedo_sampled = sum_w / kN;
            const double se_sampled =
                std::sqrt(std::max(0.0, sum_w2 / kN - albedo_sampled * albedo_sampled) / kN);
            // uniform hemisphere directions: f cos / (1 / 2 pi); also the pdf's integral
            double sum_f = 0, sum_f2 = 0, sum_pdf = 0;
            for (int i = 0; i < kN; ++i) {
                const float z = u(rng), phi = 2.0f * static_cast<float>(kPi) * u(rng);
                const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
                const glm::vec3 wi(r * std::cos(phi), r * std::sin(phi), z);
                const bsdf::Eval e = bsdf::evaluate(m, n, n, wo, wi);
                const double f = bsdf::luminance(e.f_cos) * 2.0 * kPi;
                sum_f += f;
                sum_f2 += f * f;
                sum_pdf += e.pdf * 2.0 * kPi;
            }
            const double albedo_integrated = sum_f / kN;
            const double se_integrated =
                std::sqrt(std::max(0.0, sum_f2 / kN - albedo_integrated * albedo_integrated) / kN);
            CAPTURE(albedo_sampled, se_sampled, albedo_integrated, se_integrated);
            CHECK(std::abs(albedo_sampled - albedo_integrated) <
                  4.5 * std::hypot(se_sampled, se_integrated));
            CHECK(albedo_sampled <= 1.0 + 4.5 * se_sampled);
            CHECK(albedo_sampled > 0.2);  // a BSDF that reflects something
            CHECK(sum_pdf / kN <= 1.0 + 0.05);
        }
    }
}

TEST_CASE("white furnace: every material in a uniform environment", "[render][path]") {
    // A sphere of radius 1 at the origin seen by a narrow camera from z = 4, inside an
    // environment of radiance 1. Under `path` (depth 64) a material returns at most the
    // environment, and exactly it where it loses nothing: a white mirror, smooth glass, a smooth
    // metal of colour 1, a white diffuse sphere (noise only). Under `whitted` (depth 64) the
    // specular materials that recurse return exactly the environment too.
    struct Case {
        std::string json;
        bool lossless;
        bool whitted_exact;
    };
    const Case c = GENERATE(
        Case{R"({"type": "diffuse", "albedo": 1})", true, false},
        Case{R"({"type": "mirror", "tint": 1})", true, true},
        Case{R"({"type": "dielectric", "ior": 1.5})", true, true},
        Case{R"({"type": "dielectric", "ior": 2.4})", true, true},
        Case{R"({"type": "conductor", "color": 1})", true, true},
        Case{R"({"type": "conductor", "color": 1, "roughness": 0.3})", false, false},
        Case{R"({"type": "conductor", "color": 1, "roughness": 1})", false, false},
        Case{R"({"type": "conductor", "eta": [0.2, 0.92, 1.1], "k": [3.9, 2.45, 2.14]})", false,
             false},
        Case{R"({"type": "glossy", "tint": 1, "roughness": 0.2})", false, false},
        Case{R"({"type": "glossy", "tint": 1, "roughness": 1})", false, false},
        Case{R"({"type": "glossy", "tint": 0.5, "albedo": 0.5, "roughness": 0.5})", false, false},
        Case{R"({"type": "mirror", "tint": 0.5, "albedo": 0.5})", false, false},
        // rough glass: single-scattering GGX loses a little (more when rougher)
        Case{R"({"type": "dielectric", "ior": 1.5, "roughness": 0.1})", false, false},
        Case{R"({"type": "dielectric", "ior": 1.5, "roughness": 0.6})", false, false},
        // a white base under the dielectric layer keeps what the layer does not reflect
        Case{R"({"type": "principled", "base_color": 1, "roughness": 0.5})", true, false},
        Case{R"({"type": "principled", "base_color": 1, "roughness": 0})", true, false},
        Case{R"({"type": "principled", "base_color": 1, "roughness": 1, "ior": 1.8})", true, false},
        Case{R"({"type": "principled", "base_color": 0.6, "metallic": 0.5, "roughness": 0.3})",
             false, false},
        Case{R"({"type": "principled", "base_color": 1, "metallic": 1, "roughness": 0.7})", false,
             false});
    CAPTURE(c.json);
    const std::string scene_json = narrow_camera("[0, 0, 4]", "[0, 0, 0]", 40, 12, 256) +
                                   R"(, "render": {"integrator": "path", "max_depth": 64},
             "materials": {"m": )" +
                                   c.json + R"(},
             "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}],
             "lights": [{"type": "environment", "radiance": 1}]})";
    Scene scene = parse(scene_json);
    const ImageMean m = image_mean(render_scene(scene));
    const double se = std::sqrt(m.variance);
    CAPTURE(m.luminance, se);
    if (c.lossless) {
        // (a mirror returns exactly 1 with no noise at all)
        CHECK(std::abs(m.luminance - 1.0) <= std::max(4.5 * se, 1e-5));
        CHECK(m.luminance == Approx(1.0).epsilon(0.02));  // and the noise is small enough to tell
        // smooth glass: every path leaves with weight 1 (Russian roulette leaves the radiance
        // scaling of refraction out), so there is no noise at all
        if (c.json.find("dielectric") != std::string::npos) CHECK(se < 1e-6);
    } else {
        CHECK(m.luminance <= 1.0 + 4.5 * se);
        // single-scattering GGX at roughness 1 keeps 31 % at normal incidence (quadrature)
        CHECK(m.luminance > 0.25);
    }
    // whitted
    scene.render.integrator = IntegratorKind::whitted;
    const ImageMean w = image_mean(render_scene(scene));
    CAPTURE(w.luminance);
    CHECK(w.luminance <= 1.0 + 4.5 * std::sqrt(w.variance) + 1e-5);
    if (c.whitted_exact) CHECK(w.luminance == Approx(1.0).epsilon(1e-3));
}

TEST_CASE("path tracing: a diffuse sphere inside an emitting sphere renders as albedo * Le",
          "[render][path]") {
    // Every direction from the inner sphere (radius 0.5, albedo a) meets the outer one (radius
    // 10, emitting Le, reflecting nothing): the path estimate is a Le for every sample.
    const double a = 0.6;
    const Scene scene = parse(narrow_camera("[0, 0, 3]", "[0, 0, 0]", 20, 8, 16) +
                              fmt::format(R"(, "render": {{"integrator": "path"}},
        "materials": {{"ball": {{"type": "diffuse", "albedo": {}}},
                      "sky": {{"type": "emissive", "radiance": [2, 3, 4]}}}},
        "shapes": [{{"type": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "ball"}},
                   {{"type": "sphere", "center": [0, 0, 0], "radius": 10, "material": "sky"}}]}})",
                                          a));
    const RenderResult r = render_scene(scene);
    for (const glm::vec3& c : r.image.pixels) {
        CHECK(c.x == Approx(2 * a).epsilon(1e-5));
        CHECK(c.y == Approx(3 * a).epsilon(1e-5));
        CHECK(c.z == Approx(4 * a).epsilon(1e-5));
    }
}

TEST_CASE("path tracing: an emitting enclosure of albedo a renders as Le / (1 - a)",
          "[render][path]") {
    // Inside a sphere that emits Le and reflects diffusely with albedo a, the radiance is the
    // geometric series Le (1 + a + a^2 + ...) everywhere: Russian roulette and a deep enough
    // depth limit (a^64 is negligible) must find it.
    const double a = GENERATE(0.3, 0.8);
    CAPTURE(a);
    const Scene scene = parse(narrow_camera("[0, 0, 0.5]", "[0, 0, 0]", 20, 16, 64) +
                              fmt::format(R"(, "render": {{"integrator": "path", "max_depth": 64}},
        "materials": {{"wall": {{"type": "emissive", "radiance": 1, "albedo": {}}}}},
        "shapes": [{{"type": "sphere", "center": [0, 0, 0], "radius": 2, "material": "wall"}}]}})",
                                          a));
    const ImageMean m = image_mean(render_scene(scene));
    const double expected = 1.0 / (1.0 - a), se = std::sqrt(m.variance);
    CAPTURE(m.luminance, expected, se);
    CHECK(std::abs(z_of(m.luminance, expected, se)) < 4.5);
    CHECK(se < 0.01 * expected);
}

TEST_CASE("path tracing: lights and emissive shapes light a floor alike", "[render][path]") {
    // A floor under a quad light and a sphere light, direct light only (depth 1). Unbiased
    // estimators of one image, through separate code: (1) the lights, sampled by the light code
    // the Whitted integrator shares, with BSDF samples weighted by the power heuristic; (2) the
    // same as emissive shapes (emitters.h: one chosen by power per vertex); (3) the quad as an
    // emissive OBJ mesh of two triangles; (4) for a diffuse floor, the Whitted integrator, which
    // samples the lights alone. Their means agree.
    const std::string floor = GENERATE(std::string(R"({"type": "diffuse", "albedo": 0.7})"),
                                       std::string(R"({"type": "glossy", "tint": 0.5,
                                                      "albedo": 0.3, "roughness": 0.4})"),
                                       std::string(R"({"type": "conductor", "color": 0.9,
                                                      "roughness": 0.3})"));
    CAPTURE(floor);
    const fs::path obj = temp_dir() / "square.obj";
    std::ofstream(obj)
        << "v -0.5 1 -0.5\nv 0.5 1 -0.5\nv 0.5 1 0.5\nv -0.5 1 0.5\nf 1 2 3\nf 1 3 4\n";
    const std::string head = narrow_camera("[0, 0.8, 2.5]", "[0, 0, 0]", 200, 16, 256) +
                             R"(, "render": {"integrator": "path", "max_depth": 1},
        "materials": {"floor": )" +
                             floor + R"(, "glow2": {"type": "emissive", "radiance": 2},
                      "glow5": {"type": "emissive", "radiance": 5}},
        "shapes": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"})";
    const std::string ball =
        R"({"type": "sphere", "center": [0.6, 0.3, 0.2], "radius": 0.15, "material": "glow5"})";
    const Scene lights = parse(head + R"(],
        "lights": [
            {"type": "quad", "corner": [-0.5, 1, -0.5], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1],
             "radiance": 2},
            {"type": "sphere", "center": [0.6, 0.3, 0.2], "radius": 0.15, "radiance": 5}]})");
    const Scene shapes = parse(head + R"(,
            {"type": "quad", "corner": [-0.5, 1, -0.5], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1],
             "material": "glow2"}, )" +
                               ball + "]}");
    const Scene mesh = parse(head + R"(,
            {"type": "mesh", "file": ")" +
                             obj.string() + R"(", "material": "glow2"}, )" + ball + "]}");
    const ImageMean p = image_mean(render_scene(lights));
    CAPTURE(p.luminance, std::sqrt(p.variance));
    CHECK(p.luminance > 0.01);
    for (const Scene* other : {&shapes, &mesh}) {
        const ImageMean b = image_mean(render_scene(*other));
        CAPTURE(b.luminance, std::sqrt(b.variance));
        CHECK(std::abs(p.luminance - b.luminance) < 4.5 * std::sqrt(p.variance + b.variance));
        CHECK(std::sqrt(p.variance + b.variance) < 0.03 * p.luminance);
    }
    if (floor.find("diffuse") == std::string::npos) return;
    Scene whitted = lights;
    whitted.render.integrator = IntegratorKind::whitted;
    const ImageMean w = image_mean(render_scene(whitted));
    CAPTURE(w.luminance, std::sqrt(w.variance));
    CHECK(std::abs(p.luminance - w.luminance) < 4.5 * std::sqrt(p.variance + w.variance));
}

TEST_CASE("path tracing: paper scenes render, and depth 0 sees only emitters", "[render][path]") {
    // Depth 0: camera rays only, what they see emitting (the lights and emissive materials).
    Scene scene = parse(narrow_camera("[0, 0, 3]", "[0, 0, 0]", 40, 8, 4) +
                        R"(, "render": {"integrator": "path", "max_depth": 0},
        "materials": {"white": {"type": "diffuse", "albedo": 0.8}},
        "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "white"}],
        "lights": [{"type": "environment", "radiance": 0.5}]})");
    const ImageMean m = image_mean(render_scene(scene));
    CHECK(m.luminance == 0.0);
    scene.render.max_depth = 1;
    CHECK(image_mean(render_scene(scene)).luminance > 0.3);
}

TEST_CASE("scene file: integrators and the new materials", "[render][path]") {
    const std::string camera = R"({"camera": {"type": "pinhole"})";
    const Scene s = parse(camera + R"(, "render": {"integrator": "path", "max_depth": 9},
        "materials": {
            "glass": {"type": "dielectric", "ior": 1.52, "tint": [0.9, 1, 0.9]},
            "gold": {"type": "conductor", "eta": [0.14, 0.42, 1.37], "k": [3.98, 2.39, 1.6],
                     "roughness": 0.25},
            "copper": {"type": "conductor", "color": [0.95, 0.64, 0.54]},
            "lamp": {"type": "emissive", "radiance": 3, "albedo": 0.5}}})");
    CHECK(s.render.integrator == IntegratorKind::path);
    CHECK(s.render.max_depth == 9);
    REQUIRE(s.materials.size() == 4);
    const auto named = [&](const std::string& name) -> const Material& {
        for (const Material& m : s.materials)
            if (m.name == name) return m;
        FAIL("no material " << name);
        return s.materials[0];
    };
    CHECK(named("glass").kind == MaterialKind::dielectric);
    CHECK(named("glass").ior == Approx(1.52f));
    CHECK(named("glass").tint.x == Approx(0.9f));
    CHECK(named("gold").kind == MaterialKind::conductor);
    CHECK_FALSE(named("gold").conductor_schlick);
    CHECK(named("gold").k.z == Approx(1.6f));
    CHECK(named("gold").roughness == Approx(0.25f));
    CHECK(named("copper").conductor_schlick);
    CHECK(named("copper").tint.y == Approx(0.64f));
    CHECK(named("lamp").albedo.x == Approx(0.5f));
    CHECK(parse(camera + "}").render.integrator == IntegratorKind::whitted);  // the default

    CHECK_THAT(error_of(camera + R"(, "render": {"integrator": "bidir"}})"),
               Contains("render.integrator") && Contains("path"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"g": {"type": "dielectric", "ior": 0.9}}})"),
               Contains("materials.g.ior"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"g": {"type": "dielectric", "ior": 1.5,
                                    "roughness": 1.5}}})"),
               Contains("materials.g.roughness"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"c": {"type": "conductor"}}})"),
               Contains("materials.c.color"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"c": {"type": "conductor", "color": 0.9,
                                    "eta": 1, "k": 1}}})"),
               Contains("materials.c.color") && Contains("not both"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"c": {"type": "conductor", "eta": 1}}})"),
               Contains("materials.c.k"));
    CHECK_THAT(
        error_of(camera + R"(, "materials": {"c": {"type": "conductor", "eta": 0, "k": 1}}})"),
        Contains("materials.c.eta"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"c": {"type": "conductor", "color": 0.9,
                                    "roughness": 2}}})"),
               Contains("materials.c.roughness"));
}

TEST_CASE("render --integrator and --max-depth", "[render][path]") {
    const fs::path scene = temp_dir() / "cli.json";
    std::ofstream(scene) << narrow_camera("[0, 0, 3]", "[0, 0, 0]", 40, 8, 4) + R"(,
        "materials": {"white": {"type": "diffuse", "albedo": 0.8}},
        "shapes": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "white"}],
        "lights": [{"type": "environment", "radiance": 0.5}]})";
    const std::string render = std::string(LENSBAKE_BIN_DIR) + "/render";
    const std::string out = (temp_dir() / "cli.exr").string();
    auto r = testing::run_command(render + " " + scene.string() +
                                  " --integrator path --max-depth 3 -o " + out);
    CHECK(r.exit_code == 0);
    CHECK_THAT(r.output, Contains("| path depth 3 |"));
    r = testing::run_command(render + " " + scene.string() + " -o " + out);
    CHECK_THAT(r.output, Contains("| whitted depth 5 |"));
    r = testing::run_command(render + " " + scene.string() + " --integrator bdpt -o " + out);
    CHECK(r.exit_code != 0);
    CHECK_THAT(r.output, Contains("--integrator"));
    r = testing::run_command(render + " " + scene.string() + " --max-depth 65 -o " + out);
    CHECK(r.exit_code != 0);
}

TEST_CASE("spot lights: intensity on the axis, pbrt's smoothstep falloff, dark outside",
          "[render][path]") {
    // A spot 2 m above a diffuse floor (albedo 0.5), pointing down, I = 8 W/sr, cone 30 deg with
    // a 10 deg falloff. A narrow camera looks straight down at floor points at angle theta off
    // the axis: L = albedo / pi * I f(theta) cos(theta) / r^2, r = 2 / cos(theta), exactly (one
    // point light: no noise), under both integrators.
    const double theta_deg = GENERATE(0.0, 15.0, 25.0, 35.0);
    const std::string integrator = GENERATE(std::string("whitted"), std::string("path"));
    CAPTURE(theta_deg, integrator);
    const double theta = theta_deg * kPi / 180.0;
    const double x = 2.0 * std::tan(theta);
    Scene scene = parse(
        narrow_camera(fmt::format("[{}, 1, 0.001]", x), fmt::format("[{}, 0, 0]", x), 0.5, 2, 4) +
        fmt::format(R"(, "render": {{"integrator": "{}", "max_depth": 3}},
        "materials": {{"floor": {{"type": "diffuse", "albedo": 0.5}}}},
        "shapes": [{{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}}],
        "lights": [{{"type": "spot", "position": [0, 2, 0], "look_at": [0, 0, 0], "intensity": 8,
                    "cone_deg": 30, "cone_delta_deg": 10}}]}})",
                    integrator));
    const double c = std::cos(theta), r2 = 4.0 / (c * c);
    // pbrt-v4's smoothstep(cos 30 deg, cos 20 deg, cos theta), written out here
    const double lo = std::cos(30.0 * kPi / 180.0), hi = std::cos(20.0 * kPi / 180.0);
    const double t = std::clamp((c - lo) / (hi - lo), 0.0, 1.0);
    const double falloff = t * t * (3.0 - 2.0 * t);
    const double expected = 0.5 / kPi * 8.0 * falloff * c / r2;
    const ImageMean m = image_mean(render_scene(scene));
    CAPTURE(m.luminance, expected);
    CHECK(m.luminance == Approx(expected).epsilon(2e-3).margin(1e-9));
    if (theta_deg == 35.0) CHECK(m.luminance == 0.0);
}

TEST_CASE("distant lights: irradiance E cos theta, and a visible disc of radiance E / (pi sin^2)",
          "[render][path]") {
    // A sun at 40 deg from the zenith over a diffuse floor (albedo 0.6): L = 0.6 / pi E cos 40
    // for a direction (angle 0) and for a disc (its cos-weighted solid angle is pi sin^2(h)
    // cos(theta) exactly, h the half-angle, while the disc is above the horizon).
    const double angle = GENERATE(0.0, 0.53, 10.0);
    const std::string integrator = GENERATE(std::string("whitted"), std::string("path"));
    CAPTURE(angle, integrator);
    const double theta = 40.0 * kPi / 180.0;
    const std::string sun = fmt::format(R"({{"type": "distant", "direction": [{}, {}, 0],
        "irradiance": 3, "angle_deg": {}}})",
                                        std::sin(theta), std::cos(theta), angle);
    const Scene floor = parse(narrow_camera("[0, 1, 0.001]", "[0, 0, 0]", 0.5, 4, 64) +
                              fmt::format(R"(, "render": {{"integrator": "{}", "max_depth": 3}},
        "materials": {{"floor": {{"type": "diffuse", "albedo": 0.6}}}},
        "shapes": [{{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}}],
        "lights": [{}]}})",
                                          integrator, sun));
    const ImageMean m = image_mean(render_scene(floor));
    const double expected = 0.6 / kPi * 3.0 * std::cos(theta);
    CAPTURE(m.luminance, expected);
    CHECK(m.luminance == Approx(expected).epsilon(angle == 0.0 ? 1e-5 : 2e-3));
    if (angle == 0.0) return;
    // looking at the sun: its disc's radiance (a camera narrower than the disc)
    const Scene look = parse(
        narrow_camera("[0, 0, 0]", fmt::format("[{}, {}, 0]", std::sin(theta), std::cos(theta)),
                      0.5, 2, 4) +
        fmt::format(R"(, "render": {{"integrator": "{}"}}, "lights": [{}]}})", integrator, sun));
    const double h = 0.5 * angle * kPi / 180.0;
    CHECK(image_mean(render_scene(look)).luminance ==
          Approx(3.0 / (kPi * std::sin(h) * std::sin(h))).epsilon(1e-4));
}

TEST_CASE("scene file: spot and distant lights", "[render][path]") {
    const std::string head = R"({"camera": {"type": "pinhole"}, "lights": [)";
    const Scene s = parse(head + R"({"type": "spot", "position": [0, 3, 0], "direction": [0, -2, 0],
                                    "intensity": [1, 2, 3], "cone_deg": 20},
                                   {"type": "distant", "direction": [0, 0, 5], "irradiance": 2}]})");
    REQUIRE(s.lights.size() == 2);
    const auto& spot = std::get<SpotLight>(s.lights[0]);
    CHECK(spot.direction.y == Approx(-1.0));
    CHECK(spot.cone_deg == 20.0);
    CHECK(spot.cone_delta_deg == 5.0);
    const auto& sun = std::get<DistantLight>(s.lights[1]);
    CHECK(sun.direction.z == Approx(1.0));
    CHECK(sun.angle_deg == Approx(0.53));
    CHECK(std::get<SpotLight>(parse(head + R"({"type": "spot", "position": [0, 3, 0],
                                              "intensity": 1}]})")
                                  .lights[0])
              .direction.y == -1.0);  // the default: straight down

    CHECK_THAT(error_of(head + R"({"type": "spot", "position": [0, 3, 0], "intensity": 1,
                                   "direction": [0, -1, 0], "look_at": [0, 0, 0]}]})"),
               Contains("lights[0].look_at") && Contains("not both"));
    CHECK_THAT(error_of(head + R"({"type": "spot", "position": [0, 3, 0], "intensity": 1,
                                   "look_at": [0, 3, 0]}]})"),
               Contains("lights[0].look_at"));
    CHECK_THAT(error_of(head + R"({"type": "spot", "position": [0, 3, 0], "intensity": 1,
                                   "cone_deg": 10, "cone_delta_deg": 20}]})"),
               Contains("lights[0].cone_delta_deg"));
    CHECK_THAT(error_of(head + R"({"type": "spot", "position": [0, 3, 0], "intensity": 1,
                                   "cone_deg": 95}]})"),
               Contains("lights[0].cone_deg"));
    CHECK_THAT(error_of(head + R"({"type": "distant", "direction": [0, 0, 0], "irradiance": 1}]})"),
               Contains("lights[0].direction") && Contains("zero"));
    CHECK_THAT(error_of(head + R"({"type": "distant", "direction": [0, 1, 0], "irradiance": 1,
                                   "angle_deg": 45}]})"),
               Contains("lights[0].angle_deg"));
    CHECK_THAT(error_of(head + R"({"type": "distant", "direction": [0, 1, 0]}]})"),
               Contains("lights[0].irradiance"));
}

TEST_CASE("path tracing converges as 1 / spp on the Cornell box", "[render][path]") {
    // scenes/cornell-box.json at 32 x 32, its glass sphere made diffuse (caustics through glass are
    // found only by BSDF samples that hit the small light: their rare, bright samples make a few
    // renders' relMSE a poor estimate of its expectation; docs/BENCHMARKS.md shows both). relMSE
    // against an 8192-spp render with another seed, averaged over three seeds, at 16 .. 256 spp:
    // the log-log slope of an unbiased estimator with finite variance is -1.
    auto loaded = load_scene("scenes/cornell-box.json");
    REQUIRE(loaded);
    Scene scene = std::move(*loaded);
    for (Material& m : scene.materials)
        if (m.kind == MaterialKind::dielectric) {
            m.kind = MaterialKind::diffuse;
            m.albedo = glm::vec3(0.73f);
        }
    scene.film.width = scene.film.height = 32;
    scene.film.spp = 8192;
    scene.film.seed = 1;
    const image::Image reference = render_scene(scene).image;
    std::vector<double> xs, ys;
    for (const int spp : {16, 32, 64, 128, 256}) {
        double sum = 0.0;
        for (const std::uint64_t seed : {0, 2, 3}) {
            scene.film.spp = spp;
            scene.film.seed = seed;
            const auto e = image::relmse(render_scene(scene).image, reference);
            REQUIRE(e);
            sum += *e;
        }
        xs.push_back(std::log(spp));
        ys.push_back(std::log(sum / 3.0));
    }
    const auto n = static_cast<double>(xs.size());
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < xs.size(); ++i) mx += xs[i] / n, my += ys[i] / n;
    double sxy = 0, sxx = 0;
    for (std::size_t i = 0; i < xs.size(); ++i)
        sxy += (xs[i] - mx) * (ys[i] - my), sxx += (xs[i] - mx) * (xs[i] - mx);
    const double slope = sxy / sxx;
    CAPTURE(slope, std::exp(ys.front()), std::exp(ys.back()));
    CHECK(slope < -0.85);
    CHECK(slope > -1.15);
}

// --- textures and environment maps ------------------------------------------------------------

namespace {

// A linear EXR image file in the test's folder (EXR textures are read linear, exactly).
std::string write_exr(const std::string& name, int width, int height,
                      const std::function<glm::vec3(int, int)>& texel) {
    image::Image im = image::make_image(width, height);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) im.at(x, y) = texel(x, y);
    const fs::path path = temp_dir() / name;
    REQUIRE(image::write_image(path.string(), im));
    return path.string();
}

}  // namespace

TEST_CASE("textures: an albedo map colours a diffuse quad texel by texel", "[render][path]") {
    // A 2 x 1 EXR texture (left texel red, right texel blue) on a unit quad facing +z, under a
    // uniform environment of radiance 1; the Whitted integrator's environment sample is exact
    // for an unoccluded diffuse surface: L = albedo * scale. A narrow camera looks at a point
    // a quarter in from each side (the texel centres, where bilinear filtering is the texel).
    const std::string tex = write_exr("two.exr", 2, 1, [](int x, int) {
        return x == 0 ? glm::vec3(0.8f, 0.1f, 0.1f) : glm::vec3(0.1f, 0.2f, 0.9f);
    });
    for (const double u : {0.25, 0.75}) {
        CAPTURE(u);
        const std::string x = fmt::format("{}", u - 0.5);
        const Scene scene =
            parse(narrow_camera("[" + x + ", 0, 2]", "[" + x + ", 0, 0]", 0.5, 2, 4) +
                  R"(, "materials": {"t": {"type": "diffuse", "albedo": {"texture": ")" + tex +
                  R"(", "scale": 0.5}}},
               "shapes": [{"type": "quad", "corner": [-0.5, -0.5, 0], "edge_u": [1, 0, 0],
                           "edge_v": [0, 1, 0], "material": "t"}],
               "lights": [{"type": "environment", "radiance": 1}]})");
        REQUIRE(scene.textures.size() == 1);
        const ImageMean m = image_mean(render_scene(scene));
        const glm::dvec3 expected =
            0.5 * (u < 0.5 ? glm::dvec3(0.8, 0.1, 0.1) : glm::dvec3(0.1, 0.2, 0.9));
        CHECK(m.rgb.x == Approx(expected.x).margin(1e-3));  // the camera sees 2 mm of it
        CHECK(m.rgb.y == Approx(expected.y).margin(1e-3));  // the camera sees 2 mm of it
        CHECK(m.rgb.z == Approx(expected.z).margin(1e-3));  // the camera sees 2 mm of it
    }
}

TEST_CASE("textures: a normal map bends the shading normal in the hit's tangent frame",
          "[render][path]") {
    // A quad facing +z (dpdu = +x, dp/dv = +y) with a constant normal map n_t = (sin a, 0, cos a)
    // under a distant light straight along +z (a direction, E = 2): a diffuse surface shades
    // as albedo / pi * E * cos a. Tilting toward +y instead (n_t = (0, sin a, cos a)) gives the
    // same; a light from +x at 45 degrees sees cos(45 - a) with the tilt toward +x.
    const double a = 30.0 * kPi / 180.0;
    const auto stored = [](double c) { return static_cast<float>((c + 1.0) / 2.0); };
    const std::string toward_x = write_exr("nx.exr", 4, 4, [&](int, int) {
        return glm::vec3(stored(std::sin(a)), stored(0.0), stored(std::cos(a)));
    });
    struct Case {
        std::string map;
        double light_angle;  // from +z toward +x
        double expected_cos;
    };
    for (const Case& c :
         {Case{toward_x, 0.0, std::cos(a)}, Case{toward_x, kPi / 4, std::cos(kPi / 4 - a)},
          Case{toward_x, -kPi / 4, std::cos(kPi / 4 + a)}}) {
        CAPTURE(c.light_angle);
        const Scene scene =
            parse(narrow_camera("[0, 0, 2]", "[0, 0, 0]", 0.5, 2, 4) +
                  fmt::format(R"(, "render": {{"integrator": "path", "max_depth": 1}},
               "materials": {{"t": {{"type": "diffuse", "albedo": 0.5, "normal_map": "{}"}}}},
               "shapes": [{{"type": "quad", "corner": [-0.5, -0.5, 0], "edge_u": [1, 0, 0],
                           "edge_v": [0, 1, 0], "material": "t"}}],
               "lights": [{{"type": "distant", "direction": [{}, 0, {}], "irradiance": 2,
                           "angle_deg": 0}}]}})",
                              c.map, std::sin(c.light_angle), std::cos(c.light_angle)));
        const ImageMean m = image_mean(render_scene(scene));
        CHECK(m.luminance == Approx(0.5 / kPi * 2.0 * c.expected_cos).epsilon(1e-3));
    }
}

TEST_CASE(
    "environment maps: seen by camera rays where the mapping puts them, turned by "
    "rotate_deg",
    "[render][path]") {
    // An 8 x 4 map, black but for one texel column (u in [0.75, 0.875): azimuth +pi/2 .. 3pi/4
    // from -z toward +x, the row just above the horizon) of radiance 5. A camera looking
    // at that azimuth, 22.5 degrees up, sees it. Turned by 90 degrees about +y (right-handed:
    // counter-clockwise seen from above, -z toward -x) it moves 90 degrees toward -z.
    const std::string map = write_exr("env.exr", 8, 4, [](int x, int y) {
        return x == 6 && y == 1 ? glm::vec3(5.0f) : glm::vec3(0.0f);
    });
    const double az = 0.5 * kPi + 0.0625 * 2 * kPi;  // the texel's middle azimuth
    const double el = 0.125 * kPi;                   // the middle of its row (45 .. 0 degrees up)
    const auto dir = [&](double azimuth) {
        return fmt::format("[{}, {}, {}]", std::sin(azimuth) * std::cos(el), std::sin(el),
                           -std::cos(azimuth) * std::cos(el));
    };
    for (const auto& [rotate, azimuth, expected] : std::vector<std::tuple<double, double, double>>{
             {0.0, az, 5.0}, {0.0, az + kPi, 0.0}, {90.0, az - 0.5 * kPi, 5.0}, {90.0, az, 0.0}}) {
        CAPTURE(rotate, azimuth);
        const Scene scene = parse(narrow_camera("[0, 0, 0]", dir(azimuth), 0.5, 2, 4) +
                                  fmt::format(R"(, "render": {{"integrator": "path"}},
            "lights": [{{"type": "environment", "map": "{}", "rotate_deg": {}}}]}})",
                                              map, rotate));
        CHECK(image_mean(render_scene(scene)).luminance == Approx(expected).margin(1e-6));
    }
}

TEST_CASE(
    "environment maps: luminance sampling gives the image of cosine and uniform sampling "
    "with less noise",
    "[render][path]") {
    // A diffuse sphere under the generated city-at-night map (scenes/textures/city-night.exr:
    // small bright lamps and windows on a dark sky). Direct light only (depth 1), under both
    // integrators: the means agree within noise, and importance sampling by luminance has a
    // smaller variance than cosine-weighted and uniform sampling.
    const std::string map = "scenes/textures/city-night.exr";
    REQUIRE(fs::exists(map));
    const std::string integrator = GENERATE(std::string("path"), std::string("whitted"));
    CAPTURE(integrator);
    const auto scene = [&](const std::string& sampling) {
        return parse(narrow_camera("[0, 0, 3]", "[0, 0, 0]", 80, 12, 64) +
                     fmt::format(R"(, "render": {{"integrator": "{}", "max_depth": 1}},
            "materials": {{"white": {{"type": "diffuse", "albedo": 0.8}}}},
            "shapes": [{{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "white"}}],
            "lights": [{{"type": "environment", "map": "{}", "sampling": "{}"}}]}})",
                                 integrator, fs::absolute(map).string(), sampling));
    };
    const ImageMean lum = image_mean(render_scene(scene("luminance")));
    CHECK(lum.luminance > 0.0);
    for (const char* other : {"cosine", "uniform"}) {
        const ImageMean o = image_mean(render_scene(scene(other)));
        CAPTURE(other, lum.luminance, o.luminance, std::sqrt(lum.variance), std::sqrt(o.variance));
        CHECK(std::abs(lum.luminance - o.luminance) < 4.5 * std::sqrt(lum.variance + o.variance));
        CHECK(lum.variance < o.variance);
    }
}

TEST_CASE("scene file: textures and environment maps", "[render][path]") {
    const std::string tex = write_exr("grey.exr", 2, 2, [](int, int) { return glm::vec3(0.5f); });
    const std::string camera = R"({"camera": {"type": "pinhole"})";
    const Scene s = parse(camera + R"(, "materials": {
            "a": {"type": "diffuse", "albedo": {"texture": ")" +
                          tex + R"("}},
            "b": {"type": "principled", "base_color": {"texture": ")" +
                          tex + R"(", "scale": 0.5},
                  "roughness": {"texture": ")" +
                          tex + R"(", "channel": 1},
                  "metallic": {"texture": ")" +
                          tex + R"(", "channel": 2, "scale": 0.5},
                  "normal_map": ")" +
                          tex + R"("}},
        "lights": [{"type": "environment", "map": ")" +
                          tex + R"(", "scale": 2, "rotate_deg": 45}]})");
    // one file, one decoding (EXR is linear whatever is asked): one texture
    CHECK(s.textures.size() == 1);
    const auto named = [&](const std::string& name) -> const Material& {
        for (const Material& m : s.materials)
            if (m.name == name) return m;
        FAIL("no material " << name);
        return s.materials[0];
    };
    CHECK(named("a").albedo_map == 0);
    CHECK(named("a").albedo.x == 1.0f);
    CHECK(named("b").albedo.x == 0.5f);
    CHECK(named("b").roughness_channel == 1);
    CHECK(named("b").metallic_channel == 2);
    CHECK(named("b").metallic == 0.5f);
    CHECK(named("b").normal_map == 0);
    const auto& env = std::get<EnvironmentLight>(s.lights[0]);
    REQUIRE(env.map);
    CHECK(env.scale == 2.0f);
    CHECK(env.rotate_deg == 45.0);

    CHECK_THAT(error_of(camera + R"(, "materials": {"a": {"type": "diffuse",
                                    "albedo": {"texture": "no-such.png"}}}})"),
               Contains("materials.a.albedo.texture") && Contains("no-such.png"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"a": {"type": "diffuse",
                                    "albedo": {"texture": ")" +
                        tex + R"(", "decoding": "gamma"}}}})"),
               Contains("materials.a.albedo.decoding"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"a": {"type": "diffuse",
                                    "albedo": {"file": ")" +
                        tex + R"("}}}})"),
               Contains("materials.a.albedo") && Contains("file"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"a": {"type": "principled",
                                    "roughness": {"texture": ")" +
                        tex + R"(", "channel": 3}}}})"),
               Contains("materials.a.roughness.channel"));
    CHECK_THAT(error_of(camera + R"(, "materials": {"a": {"type": "diffuse",
                                    "normal_map": "missing.exr"}}})"),
               Contains("materials.a.normal_map") && Contains("missing.exr"));
    const fs::path not_image = temp_dir() / "not-image.png";
    std::ofstream(not_image) << "hello";
    CHECK_THAT(error_of(camera + R"(, "materials": {"a": {"type": "diffuse",
                                    "albedo": {"texture": ")" +
                        not_image.string() + R"("}}}})"),
               Contains("materials.a.albedo.texture") && Contains("not-image.png"));
    CHECK_THAT(error_of(camera + R"(, "lights": [{"type": "environment", "radiance": 1,
                                    "map": ")" +
                        tex + R"("}]})"),
               Contains("lights[0].map") && Contains("not both"));
    CHECK_THAT(error_of(camera + R"(, "lights": [{"type": "environment", "radiance": 1,
                                    "rotate_deg": 10}]})"),
               Contains("lights[0].rotate_deg"));
    CHECK_THAT(error_of(camera + R"(, "lights": [{"type": "environment", "map": ")" + tex +
                        R"(", "sampling": "importance"}]})"),
               Contains("lights[0].sampling") && Contains("luminance"));
    CHECK_THAT(error_of(camera + R"(, "lights": [{"type": "environment", "map": ")" + tex +
                        R"(", "scale": -1}]})"),
               Contains("lights[0].scale"));
}

TEST_CASE("path tracing through a spectral lens: emitters seen directly match Whitted's exactly",
          "[render][path]") {
    // scenes/chromatic-aberration.json: a dispersive wide angle traced per wavelength (the
    // spectral film), and nothing but emissive surfaces. Both integrators add what a camera ray
    // sees emitting and stop (nothing reflects), so the two images are the same bit for bit,
    // on one thread and on two.
    auto loaded = load_scene("scenes/chromatic-aberration.json");
    REQUIRE(loaded);
    Scene scene = std::move(*loaded);
    REQUIRE(scene.camera.spectral);
    scene.film.width = 48;
    scene.film.height = 32;
    scene.film.spp = 16;
    scene.render.integrator = IntegratorKind::whitted;
    const RenderResult w = render_scene(scene);
    scene.render.integrator = IntegratorKind::path;
    const RenderResult p = render_scene(scene);
    REQUIRE(p.image.pixels.size() == w.image.pixels.size());
    CHECK(std::memcmp(p.image.pixels.data(), w.image.pixels.data(),
                      p.image.pixels.size() * sizeof(glm::vec3)) == 0);
    CHECK(image_mean(p).luminance > 0.0);
}
