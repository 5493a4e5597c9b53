// Shaped apertures in rendered images (render_cache_test's scene with a hexagonal stop): the
// scene's aperture keys reach the camera; a pixel and a radial lens cache render the live image
// bit for bit; the radial cache of the round lens serves the hexagon; the hexagon's image is not
// the circle's, and its exposure is the open area's share.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <string>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "common/cache/key.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
#include "common/optics/aperture_shape.h"
#include "render/camera/lens_source.h"
#include "render/frame/renderer.h"
#include "render/camera/scene_camera.h"
#include "render/scene/scene_file.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-aperture");
}

constexpr int kSpp = 24;
constexpr std::uint64_t kSeed = 3;

// 32 x 24 px through the 50 mm double Gauss at f/2.8, focused at 2 m: a floor, a mirror sphere,
// two small emitters far out of focus (bokeh), a quad light; `stop` adds camera keys.
std::string scene_text(const std::string& stop) {
    return fmt::format(R"({{
        "camera": {{"type": "realistic", "lens": "lenses/double-gauss-50mm.lens", "fstop": 2.8,
                    "focus_m": 2, "sensor_mm": [24, 18], "position": [0, 0.3, 2],
                    "look_at": [0, 0.15, 0] {}}},
        "film": {{"width": 32, "height": 24, "spp": {}, "seed": {}}},
        "render": {{"max_depth": 2}},
        "materials": {{"floor": {{"type": "diffuse", "albedo": 0.4}},
                      "chrome": {{"type": "mirror", "tint": 0.8}},
                      "glow": {{"type": "emissive", "radiance": [8, 6, 4]}}}},
        "shapes": [{{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}},
                   {{"type": "sphere", "center": [0, 0.15, 0], "radius": 0.15, "material": "chrome"}},
                   {{"type": "sphere", "center": [-0.3, 0.35, -2.5], "radius": 0.03,
                     "material": "glow"}},
                   {{"type": "sphere", "center": [0.4, 0.1, -3], "radius": 0.03,
                     "material": "glow"}}],
        "lights": [{{"type": "quad", "corner": [-0.3, 2, -0.5], "edge_u": [0.6, 0, 0],
                     "edge_v": [0, 0, 0.6], "radiance": [20, 20, 20]}}]}})",
                       stop, kSpp, kSeed);
}

const std::string kHexagon = R"(, "aperture_blades": 6, "aperture_rotation_deg": 15)";

Scene scene(const std::string& stop) {
    auto parsed = parse_scene(scene_text(stop), "test.json");
    REQUIRE(parsed);
    return std::move(*parsed);
}

SceneCamera make_camera(const Scene& sc, const std::string& cache, camera::SamplePlan plan) {
    LensSourceOptions o;
    o.cache = cache;
    o.plan = plan;
    o.cache_dir = (temp_dir() / "no-auto-caches").string();
    auto cam = make_scene_camera(sc.camera, sc.film, sc.file, o);
    REQUIRE(cam);
    return std::move(*cam);
}

image::Image render_image(const Scene& sc, const SceneCamera& cam) {
    RenderOptions options;
    options.threads = 2;
    auto result = render::render(sc, cam, options);
    REQUIRE(result);
    return std::move(result->image);
}

fs::path bake(const Scene& sc, camera::SamplePlan plan, const std::string& name) {
    const fs::path p = temp_dir() / name;
    const auto lens = camera::make_live_lens(camera::lens_setup(sc.camera, sc.film));
    REQUIRE(lens);
    const auto key = cache::make_cache_key(*lens, kSpp, kSeed, plan);
    REQUIRE(key);
    REQUIRE(cache::bake_cache(*lens, *key, p.string()));
    return p;
}

bool same_bits(const image::Image& a, const image::Image& b) {
    return a.width == b.width && a.height == b.height && a.pixels.size() == b.pixels.size() &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec3)) == 0;
}

double total(const image::Image& im) {
    double sum = 0.0;
    for (const glm::vec3& p : im.pixels) sum += p.r + p.g + p.b;
    return sum;
}

}  // namespace

TEST_CASE("render aperture: a hexagonal stop's caches render the live image bit for bit",
          "[render][aperture]") {
    const auto plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    CAPTURE(camera::to_string(plan));
    const Scene hexagon = scene(kHexagon);
    const SceneCamera live_camera = make_camera(hexagon, "off", plan);
    const auto& source = std::get<LensSource>(live_camera.model);
    REQUIRE(source.live->aperture.shape.kind == optics::StopShapeKind::polygon);
    CHECK(source.live->aperture.shape.blades == 6);
    const image::Image live = render_image(hexagon, live_camera);
    REQUIRE(total(live) > 0.0);

    const fs::path path =
        bake(hexagon, plan, fmt::format("hexagon-{}.lbc", camera::to_string(plan)));
    const SceneCamera cached_camera = make_camera(hexagon, path.string(), plan);
    REQUIRE(std::get<LensSource>(cached_camera.model).source == LensRaySource::cached);
    CHECK(cached_camera.notes.empty());
    CHECK(same_bits(render_image(hexagon, cached_camera), live));

    // the circle's image differs, and the hexagon lets through its area's share of the light
    const Scene round = scene("");
    const image::Image circle = render_image(round, make_camera(round, "off", plan));
    CHECK_FALSE(same_bits(circle, live));
    const double fraction = 3.0 * std::sqrt(3.0) / (2.0 * std::numbers::pi);
    CHECK(total(live) == Approx(fraction * total(circle)).epsilon(0.04));
}

TEST_CASE("render aperture: the round lens's radial cache serves the hexagon, bit for bit",
          "[render][aperture]") {
    const Scene round = scene("");
    const fs::path path = bake(round, camera::SamplePlan::radial, "round-radial.lbc");
    const Scene hexagon = scene(kHexagon);
    const SceneCamera cached = make_camera(hexagon, path.string(), camera::SamplePlan::radial);
    REQUIRE(std::get<LensSource>(cached.model).source == LensRaySource::cached);
    const image::Image live =
        render_image(hexagon, make_camera(hexagon, "off", camera::SamplePlan::radial));
    CHECK(same_bits(render_image(hexagon, cached), live));
    // but not the round lens's pixel cache: its key has the stop's shape
    const fs::path pixel = bake(round, camera::SamplePlan::pixel, "round-pixel.lbc");
    const SceneCamera rejected = make_camera(hexagon, pixel.string(), camera::SamplePlan::pixel);
    CHECK(std::get<LensSource>(rejected.model).source == LensRaySource::live_pixel);
    REQUIRE(rejected.notes.size() == 1);
    CHECK(rejected.notes[0].find("cache is for a circular stop, the camera wants a stop of 6 "
                                 "straight blades rotated 15 deg") != std::string::npos);
    // the bake command it suggests makes the cache the camera wants
    CHECK(rejected.notes[0].find("--blades 6 --aperture-rotation 15") != std::string::npos);
}
