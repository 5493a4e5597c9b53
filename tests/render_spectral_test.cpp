// The spectral film (render/frame/renderer.h, docs/spectral.md): exposure matches the RGB film, a lens
// without dispersion renders the RGB image within the wavelength noise, and with spectral on
// cached and live rays (pixel and radial plans) and 1 or 2 threads give the same image bit for
// bit.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common/cache/key.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
#include "common/color/linear_srgb.h"
#include "common/color/rgb_to_spectrum.h"
#include "common/color/wavelength_sampling.h"
#include "render/camera/lens_source.h"
#include "render/frame/renderer.h"
#include "render/camera/scene_camera.h"
#include "render/scene/scene_file.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
namespace fs = std::filesystem;

namespace {

const std::string source_dir = LENSBAKE_SOURCE_DIR;
fs::path temp_dir() {
    return testing::temp_dir_named("render-spectral");
}

Scene parse_ok(const std::string& text) {
    auto s = parse_scene(text, "test.json");
    if (!s) FAIL(s.error());
    return std::move(*s);
}

SceneCamera camera_of(const Scene& sc, const LensSourceOptions& options = {}) {
    auto cam = make_scene_camera(sc.camera, sc.film, sc.file, options);
    if (!cam) FAIL(cam.error());
    return std::move(*cam);
}

image::Image render_ok(const Scene& sc, const SceneCamera& cam, int threads,
                       bool spectral_film = false) {
    RenderOptions options;
    options.threads = threads;
    options.spectral_film = spectral_film;
    auto result = render::render(sc, cam, options);
    if (!result) FAIL(result.error());
    return std::move(result->image);
}

bool same_bits(const image::Image& a, const image::Image& b) {
    return a.width == b.width && a.height == b.height && a.pixels.size() == b.pixels.size() &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec3)) == 0;
}

glm::dvec3 mean_of(const image::Image& im) {
    glm::dvec3 sum(0.0);
    for (const glm::vec3& p : im.pixels) sum += glm::dvec3(p);
    return sum / static_cast<double>(im.pixels.size());
}

bool joined_notes_contain(const std::vector<std::string>& notes, const std::string& what) {
    for (const std::string& n : notes)
        if (n.find(what) != std::string::npos) return true;
    return false;
}

// A copy of a shipped lens with every V_d replaced by '-': no dispersion data.
std::string without_dispersion(const std::string& lens_path) {
    std::ifstream in(lens_path);
    std::string out, line;
    const std::regex row(R"(^(surface\s+\S+\s+\S+\s+\S+\s+)(\S+)(.*)$)");
    while (std::getline(in, line)) out += std::regex_replace(line, row, "$1-$3") + "\n";
    return out;
}

// 5 x 5 px at the centre of a 2 x 2 mm sensor patch (no vignetting to speak of), looking into a
// uniform environment of radiance `c` (a sphere behind the camera: the scene needs a shape).
std::string environment_scene(const std::string& lens, glm::dvec3 c, int spp, bool spectral) {
    return fmt::format(R"({{
        "camera": {{"type": "realistic", "lens": "{}", "focus_m": 2, "sensor_mm": [2, 2],
                    "spectral": {}}},
        "film": {{"width": 5, "height": 5, "spp": {}, "seed": 3}},
        "materials": {{"grey": {{"type": "diffuse", "albedo": 0.5}}}},
        "shapes": [{{"type": "sphere", "center": [0, 0, 50], "radius": 1, "material": "grey"}}],
        "lights": [{{"type": "environment", "radiance": [{}, {}, {}]}}]}})",
                       lens, spectral ? "true" : "false", spp, c.r, c.g, c.b);
}

// Mean over the film of the squared camera weight, E[w^2] (the samples the render takes).
double mean_weight_sq(const SceneCamera& cam, const camera::FilmConfig& film) {
    std::vector<camera::CameraRay> rays(static_cast<size_t>(film.spp));
    double sum = 0.0;
    for (int y = 0; y < film.height; ++y)
        for (int x = 0; x < film.width; ++x) {
            camera_rays(cam, film.seed, x, y, 0, film.spp, rays.data());
            for (const camera::CameraRay& r : rays)
                sum += static_cast<double>(r.weight) * static_cast<double>(r.weight);
        }
    return sum / (static_cast<double>(film.width) * film.height * film.spp);
}

// Per-sample variance of the single-wavelength estimate r_i(k) s(k) / P_k of a colour whose
// spectrum is s: sum_k r_i(k)^2 s(k)^2 / P_k - c_i^2, for independent bins (the film's bins are
// stratified per pixel, which only lowers it: docs/spectral.md measures 0.5 sigma at 4096).
glm::dvec3 wavelength_variance(glm::dvec3 c) {
    const color::RgbSpectrum s = color::rgb_to_spectrum(c);
    const auto& r = color::srgb_response();
    const auto& pmf = color::wavelength_pmf();
    glm::dvec3 second(0.0);
    for (int k = 0; k < color::kWavelengthBins; ++k) {
        const double v = color::spectrum_value(s, k);
        second += r[k] * r[k] * (v * v / pmf[k]);
    }
    return second - c * c;
}

}  // namespace

TEST_CASE("render spectral: the spectral film's exposure matches the RGB film's",
          "[render][spectral]") {
    // A dispersive lens (the 50 mm double Gauss, V_d on every glass) in a uniform white
    // environment, centre of the sensor: the RGB film gives the calibrated exposure E[w] ~ 1;
    // the spectral film adds (r(k) / P_k) w per sample, whose mean is sum_k r(k) = 1 (white
    // balance) times the same E[w] (focus and calibration at the d line; the pupil moves with
    // the wavelength by far less than the noise). The difference of the two means has per-sample
    // variance V_i E[w^2] (V = the single-wavelength variance of white, (4.04, 1.94, 2.92)), so
    // it must lie within 4 sqrt(V_i E[w^2] / N) for N samples.
    const std::string lens = source_dir + "/lenses/double-gauss-50mm.lens";
    constexpr int spp = 16384;
    const Scene rgb_scene = parse_ok(environment_scene(lens, glm::dvec3(1.0), spp, false));
    const Scene spectral_scene = parse_ok(environment_scene(lens, glm::dvec3(1.0), spp, true));
    const SceneCamera rgb_cam = camera_of(rgb_scene);
    const SceneCamera spectral_cam = camera_of(spectral_scene);
    REQUIRE_FALSE(rgb_cam.spectral());
    REQUIRE(spectral_cam.spectral());
    const glm::dvec3 rgb = mean_of(render_ok(rgb_scene, rgb_cam, 0));
    const glm::dvec3 spectral = mean_of(render_ok(spectral_scene, spectral_cam, 0));
    const double n = 25.0 * spp;
    const double w2 = mean_weight_sq(spectral_cam, spectral_scene.film);
    const glm::dvec3 v = wavelength_variance(glm::dvec3(1.0));
    CHECK(v.g == Approx(1.94).margin(0.01));
    for (int i = 0; i < 3; ++i) {
        const double tolerance = 4.0 * std::sqrt(v[i] * w2 / n);
        INFO("channel " << i << ": RGB " << rgb[i] << ", spectral " << spectral[i] << ", tolerance "
                        << tolerance);
        CHECK(rgb[i] == Approx(1.0).margin(0.02));  // the RGB film's calibration
        CHECK(std::abs(spectral[i] - rgb[i]) < tolerance);
    }
}

TEST_CASE(
    "render spectral: a lens without dispersion renders the RGB image within the "
    "wavelength noise",
    "[render][spectral]") {
    // The double Gauss with its V_d removed: no lens table, so the camera's rays are the RGB
    // ones bit for bit (same seed), and the spectral film (forced) differs from the RGB film
    // only by the wavelength choice: per sample (r(k) s_c(k) / P_k - c) w, mean 0 exactly (the
    // round trip RGB -> spectrum -> RGB is exact), variance V_i(c) E[w^2]. Coloured
    // environments, each channel within 4 sqrt(V_i(c) E[w^2] / N).
    const fs::path plain = temp_dir() / "double-gauss-no-vd.lens";
    std::ofstream(plain) << without_dispersion(source_dir + "/lenses/double-gauss-50mm.lens");
    const glm::dvec3 c =
        GENERATE(glm::dvec3(0.8, 0.3, 0.1), glm::dvec3(0.1, 0.5, 0.9), glm::dvec3(0.2, 0.9, 0.3));
    CAPTURE(c.r, c.g, c.b);
    constexpr int spp = 4096;
    const Scene sc = parse_ok(environment_scene(plain.string(), c, spp, true));
    const SceneCamera cam = camera_of(sc);
    REQUIRE_FALSE(cam.spectral());  // spectral asked for, but nothing disperses: RGB rays
    REQUIRE(joined_notes_contain(cam.notes, "no dispersion data"));
    const image::Image rgb = render_ok(sc, cam, 0);
    const image::Image spectral = render_ok(sc, cam, 0, true);
    REQUIRE_FALSE(same_bits(rgb, spectral));  // the spectral film did run
    const glm::dvec3 m_rgb = mean_of(rgb), m_spectral = mean_of(spectral);
    const double n = 25.0 * spp;
    const double w2 = mean_weight_sq(cam, sc.film);
    const glm::dvec3 v = wavelength_variance(c);
    for (int i = 0; i < 3; ++i) {
        const double tolerance = 4.0 * std::sqrt(v[i] * w2 / n);
        INFO("channel " << i << ": RGB " << m_rgb[i] << ", spectral " << m_spectral[i]
                        << ", tolerance " << tolerance);
        CHECK(m_rgb[i] == Approx(c[i]).epsilon(0.02));
        CHECK(std::abs(m_spectral[i] - m_rgb[i]) < tolerance);
    }
}

namespace {

constexpr int kCacheSpp = 40;  // the pixel layout's passes [0,16) [16,40): a render crosses chunks
constexpr std::uint64_t kCacheSeed = 7;

// render_cache_test's scene (32 x 24 px, the 50 mm double Gauss at f/2, a mirror sphere in
// focus, a small emitter far out of focus), spectral or not.
std::string cache_scene_text(bool spectral) {
    return fmt::format(R"({{
        "camera": {{"type": "realistic", "lens": "lenses/double-gauss-50mm.lens", "focus_m": 2,
                    "sensor_mm": [24, 18], "position": [0, 0.3, 2], "look_at": [0, 0.15, 0],
                    "spectral": {}}},
        "film": {{"width": 32, "height": 24, "spp": {}, "seed": {}}},
        "render": {{"max_depth": 3}},
        "materials": {{"floor": {{"type": "diffuse", "albedo": [0.6, 0.4, 0.2]}},
                      "chrome": {{"type": "mirror", "tint": 0.8}},
                      "glow": {{"type": "emissive", "radiance": [8, 6, 4]}}}},
        "shapes": [{{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}},
                   {{"type": "sphere", "center": [0, 0.15, 0], "radius": 0.15, "material": "chrome"}},
                   {{"type": "sphere", "center": [-0.3, 0.35, -2.5], "radius": 0.03,
                     "material": "glow"}}],
        "lights": [{{"type": "quad", "corner": [-0.3, 2, -0.5], "edge_u": [0.6, 0, 0],
                     "edge_v": [0, 0, 0.6], "radiance": [20, 20, 20]}}]}})",
                       spectral ? "true" : "false", kCacheSpp, kCacheSeed);
}

LensSourceOptions with_cache(const std::string& cache, camera::SamplePlan plan) {
    LensSourceOptions o;
    o.cache = cache;
    o.plan = plan;
    o.cache_dir = (temp_dir() / "no-auto-caches").string();
    return o;
}

}  // namespace

TEST_CASE("render spectral: cached and live agree bit for bit, pixel and radial, 1 and 2 threads",
          "[render][spectral][cache]") {
    const auto plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    CAPTURE(camera::to_string(plan));
    const Scene sc = parse_ok(cache_scene_text(true));
    const SceneCamera live = camera_of(sc, with_cache("off", plan));
    REQUIRE(live.spectral());
    const image::Image live1 = render_ok(sc, live, 1);
    const image::Image live2 = render_ok(sc, live, 2);
    CHECK(same_bits(live1, live2));

    // the RGB render of the same scene: another image (the wavelengths matter), the same
    // exposure within this small render's noise (its image mean moves by up to 15 % per channel
    // from seed to seed, RGB or spectral, measured over seeds 1-3: the bokeh of the tiny emitter
    // and the mirrored light are rare paths); a film that mis-scaled its samples (a pmf or
    // white balance off) would be off by far more
    const Scene rgb_scene = parse_ok(cache_scene_text(false));
    const image::Image rgb = render_ok(rgb_scene, camera_of(rgb_scene, with_cache("off", plan)), 2);
    CHECK_FALSE(same_bits(rgb, live1));
    const glm::dvec3 m_rgb = mean_of(rgb), m_spectral = mean_of(live1);
    for (int i = 0; i < 3; ++i) CHECK(m_spectral[i] == Approx(m_rgb[i]).epsilon(0.3));

    // bake the spectral camera's cache: its records carry the wavelengths
    const auto lens = camera::make_live_lens(camera::lens_setup(sc.camera, sc.film));
    REQUIRE(lens);
    REQUIRE(lens->spectral);
    const auto key = cache::make_cache_key(*lens, kCacheSpp, kCacheSeed, plan);
    REQUIRE(key);
    CHECK(key->spectral == 1);
    const fs::path path = temp_dir() / fmt::format("{}.lbc", camera::to_string(plan));
    REQUIRE(cache::bake_cache(*lens, *key, path.string()));

    const SceneCamera cached = camera_of(sc, with_cache(path.string(), plan));
    const LensSource& source = std::get<LensSource>(cached.model);
    REQUIRE(source.source == LensRaySource::cached);
    REQUIRE(cached.spectral());
    CHECK(same_bits(render_ok(sc, cached, 1), live1));
    CHECK(same_bits(render_ok(sc, cached, 2), live1));
    CHECK(source.cached->stats().samples_traced_live == 0);

    // the RGB camera does not take the spectral cache (and says why)
    const SceneCamera rgb_cached = camera_of(rgb_scene, with_cache(path.string(), plan));
    CHECK(std::get<LensSource>(rgb_cached.model).source != LensRaySource::cached);
    CHECK(joined_notes_contain(rgb_cached.notes, "spectral rays"));
}
