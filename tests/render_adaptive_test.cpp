// Adaptive sampling (render/frame/adaptive.h): the estimator and the dilation against values worked
// out by hand, the pass logic on hand-made sums, and on rendered scenes: the same rays as a
// uniform render, region means that agree with a uniform high-spp image within the noise, error
// that falls as the target tightens, thread-count independence, samples that concentrate in an
// out-of-focus highlight, and the --aov files.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <png.h>
#include <unistd.h>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/glm.hpp>

#include "common/cache/key.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
#include "common/image/heatmap.h"
#include "common/image/image_io.h"
#include "common/image/metrics.h"
#include "common/image/srgb.h"
#include "render/camera/lens_source.h"
#include "render/camera/scene_camera.h"
#include "render/frame/adaptive.h"
#include "render/frame/renderer.h"
#include "render/scene/scene_file.h"

using namespace lensbake;
using namespace lensbake::render;
namespace fs = std::filesystem;

namespace {

// A pixel's sums for RGB samples.
PixelSums rgb_sums(const std::vector<glm::dvec3>& values) {
    PixelSums p;
    for (const glm::dvec3& c : values) {
        p.sum += c;
        p.sum_c2 += c * c;
        p.sum_y2 += luminance_d(c) * luminance_d(c);
        ++p.samples;
    }
    return p;
}

// A pixel's sums for grey samples (luminance of (v, v, v) is v: the weights add up to 1).
PixelSums grey_sums(const std::vector<double>& values) {
    PixelSums p;
    for (double v : values) {
        p.sum += glm::dvec3(v);
        p.sum_c2 += glm::dvec3(v * v);
        p.sum_y2 += v * v;
        ++p.samples;
    }
    return p;
}

// A thin lens focused at 0.5 m looks at a diffuse wall 10 m away; a small emitter at 8 m, on the
// axis, is far out of focus and images to a bokeh disc at the centre. Its diameter on the sensor
// (thin lens, D = 50/1.4 mm, image distances s = 1/(1/50 - 1/(z - s)) for the focus plane and
// the emitter): c = D |s_focus - s_light| / s_light = 4.3 mm = 23 px of 0.1875 mm.
//   bokeh: a bright emitter (radiance 20) against a smooth wall, lit by a large quad light
//          behind the camera (area-light sampling 11 m away: nearly noiseless);
//   mixed: a dimmer emitter (5), the wall lit from the side by a quad light 3 m in front of it
//          (a gradient with per-sample noise of the order of the mean), so that every part of
//          the image converges somewhere between 64 and 1024 samples as the target tightens.
std::string test_scene(bool mixed, int spp, int seed) {
    const char* glow = mixed ? "5" : "20";
    const char* light = mixed
                            ? R"("corner": [1.5, -1, -7], "edge_u": [0, 2, 0], "edge_v": [2, 0, 0])"
                            : R"("corner": [-1, -1, 1], "edge_u": [0, 2, 0], "edge_v": [2, 0, 0])";
    return fmt::format(R"({{
        "camera": {{"type": "thinlens", "focal_length_mm": 50, "fstop": 1.4, "focus_m": 0.5,
                    "sensor_mm": [12, 12], "position": [0, 0, 0], "look_at": [0, 0, -1]}},
        "film": {{"width": 64, "height": 64, "spp": {}, "seed": {}}},
        "materials": {{"wall": {{"type": "diffuse", "albedo": 0.5}},
                       "glow": {{"type": "emissive", "radiance": {}}}}},
        "shapes": [{{"type": "quad", "corner": [-3, -3, -10], "edge_u": [6, 0, 0],
                     "edge_v": [0, 6, 0], "material": "wall"}},
                   {{"type": "sphere", "center": [0, 0, -8], "radius": 0.05, "material": "glow"}}],
        "lights": [{{"type": "quad", {}, "radiance": 20}}]}})",
                       spp, seed, glow, light);
}

std::string bokeh_scene(int spp, int seed) {
    return test_scene(false, spp, seed);
}

std::string mixed_scene(int spp, int seed) {
    return test_scene(true, spp, seed);
}

RenderResult render_scene(const Scene& scene, const SceneCamera& cam,
                          const AdaptiveOptions& adaptive, int threads) {
    RenderOptions options;
    options.threads = threads;
    options.adaptive = adaptive;
    auto result = render::render(scene, cam, options);
    REQUIRE(result);
    return std::move(*result);
}

RenderResult render_text(const std::string& text, const AdaptiveOptions& adaptive, int threads) {
    auto scene = parse_scene(text, "test.json");
    INFO(text);
    REQUIRE(scene);
    auto cam = make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(cam);
    RenderOptions options;
    options.threads = threads;
    options.adaptive = adaptive;
    auto result = render::render(*scene, *cam, options);
    REQUIRE(result);
    return std::move(*result);
}

AdaptiveOptions adaptive_at(double target, int min_spp = 64) {
    AdaptiveOptions a;
    a.enabled = true;
    a.target_error = target;
    a.min_spp = min_spp;
    return a;
}

// Uniform high-spp images (seed 2; the adaptive renders use seed 1, so that their noise is
// independent of the reference's), rendered once for all tests.
constexpr int kReferenceSpp = 2048;

const RenderResult& reference(bool mixed) {
    if (mixed) {
        static const RenderResult mix =
            render_text(mixed_scene(kReferenceSpp, 2), AdaptiveOptions{}, 2);
        return mix;
    }
    static const RenderResult bokeh =
        render_text(bokeh_scene(kReferenceSpp, 2), AdaptiveOptions{}, 2);
    return bokeh;
}

bool same_pixels(const image::Image& a, const image::Image& b) {
    return a.width == b.width && a.height == b.height &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec3)) == 0;
}

struct TempDir {
    fs::path path;
    TempDir() {
        path = fs::temp_directory_path() / ("lensbake_adaptive_test_" + std::to_string(::getpid()));
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

// Reads an 8-bit RGB PNG with libpng's simplified API.
std::vector<unsigned char> read_png_rgb8(const std::string& path, int& width, int& height) {
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&png, path.c_str()) != 0);
    png.format = PNG_FORMAT_RGB;
    std::vector<unsigned char> pixels(PNG_IMAGE_SIZE(png));
    REQUIRE(png_image_finish_read(&png, nullptr, pixels.data(), 0, nullptr) != 0);
    width = static_cast<int>(png.width);
    height = static_cast<int>(png.height);
    return pixels;
}

}  // namespace

// --- the estimator and the pass logic ------------------------------------------------------------

TEST_CASE("adaptive: the relative error of worked examples", "[render][adaptive]") {
    // samples 1, 3: mean 2, s^2 = ((1-2)^2 + (3-2)^2) / 1 = 2, s^2 / n = 1; bright (m >= 1): / m
    const PixelSums p = grey_sums({1.0, 3.0});
    CHECK(variance_of_mean(p) == Approx(1.0));
    CHECK(relative_error(p, 1.0) == Approx(1.0 / (1e-4 + 2.0)));
    // two stops down (k = 1/4): k m = 0.5 < 1, so / sqrt(k m); the standard error scales by k
    CHECK(relative_error(p, 0.25) == Approx(0.25 / (1e-4 + std::sqrt(0.5))));
    // 0, 0, 0, 0.04: mean 0.01, s^2 = (3 * 0.01^2 + 0.03^2) / 3 = 4e-4, s^2 / n = 1e-4: the
    // standard error 0.01 over sqrt(0.01) = 0.1
    const PixelSums dark = grey_sums({0.0, 0.0, 0.0, 0.04});
    CHECK(variance_of_mean(dark) == Approx(1e-4));
    CHECK(relative_error(dark, 1.0) == Approx(0.01 / (1e-4 + 0.1)));
    // the same relative noise at a brightness 100x higher: dark pixels are judged by sqrt
    const PixelSums bright = grey_sums({0.0, 0.0, 0.0, 4.0});
    CHECK(relative_error(bright, 1.0) == Approx(1.0 / (1e-4 + 1.0)));
    // constant pixels have no error; one sample says nothing (infinite error)
    CHECK(relative_error(grey_sums({0.7, 0.7, 0.7}), 1.0) == Approx(0.0).margin(1e-7));
    CHECK(relative_error(grey_sums({0.0, 0.0}), 1.0) == 0.0);
    CHECK(std::isinf(relative_error(grey_sums({5.0}), 1.0)));
    // colour: samples (0,0,0), (4,0,0). Red: m = 2, s^2 = (16 - 2 * 4) / 1 = 8, s^2 / n = 4,
    // bright: 2 / 2; green and blue are constant 0 (no error); e is the largest channel's
    const PixelSums red = rgb_sums({glm::dvec3(0.0), glm::dvec3(4.0, 0.0, 0.0)});
    const glm::dvec3 v = channel_variance_of_mean(red);
    CHECK(v.x == Approx(4.0));
    CHECK(v.y == 0.0);
    CHECK(v.z == 0.0);
    const glm::dvec3 e = channel_relative_errors(red, 1.0);
    CHECK(e.x == Approx(2.0 / (1e-4 + 2.0)));
    CHECK(e.y == 0.0);
    CHECK(e.z == 0.0);
    CHECK(relative_error(red, 1.0) == Approx(2.0 / (1e-4 + 2.0)));
    // variance_of_mean is still the luminance's: luminance 0 and 0.8504, m = 0.4252,
    // s^2 = 2 * 0.4252^2, s^2 / n = 0.4252^2 (and the luminance rule: dark, / sqrt(m))
    CHECK(variance_of_mean(red) == Approx(0.4252 * 0.4252));
    CHECK(luminance_relative_error(red, 1.0) == Approx(0.4252 / (1e-4 + std::sqrt(0.4252))));
    // a negative channel mean (the spectral film's out-of-gamut samples) is judged by |m|
    const PixelSums negative = rgb_sums({glm::dvec3(0.0, -2.0, 0.0), glm::dvec3(0.0, 0.0, 0.0)});
    CHECK(channel_relative_errors(negative, 1.0).y == Approx(1.0 / (1e-4 + 1.0)));
    CHECK(std::isinf(channel_relative_errors(rgb_sums({glm::dvec3(1.0)}), 1.0).x));
}

TEST_CASE("adaptive: a noisy red channel keeps a pixel live that luminance calls converged",
          "[render][adaptive]") {
    // 64 samples: red alternates 0.2 and 0.8 (mean 0.5, s^2 = 0.09 * 64 / 63), green and blue
    // are 1 throughout. Red: se = sqrt(0.09 / 63) = 0.0378 over sqrt(0.5): e_R = 0.053. The
    // luminance sees 0.2126 of red's deviation on a mean of 0.894: 0.2126 * 0.0378 / sqrt(0.894)
    // = 0.0085, under a target of 0.02 that red misses by 2.7x
    std::vector<glm::dvec3> samples;
    for (int i = 0; i < 64; ++i) samples.emplace_back(i % 2 ? 0.8 : 0.2, 1.0, 1.0);
    const PixelSums p = rgb_sums(samples);
    const double se_red = std::sqrt(0.09 / 63.0);
    const glm::dvec3 e = channel_relative_errors(p, 1.0);
    CHECK(e.x == Approx(se_red / (1e-4 + std::sqrt(0.5))));
    CHECK(e.y == Approx(0.0).margin(1e-6));
    CHECK(e.z == Approx(0.0).margin(1e-6));
    CHECK(relative_error(p, 1.0) == Approx(e.x));
    const double y_mean = 0.2126 * 0.5 + 0.7152 + 0.0722;
    CHECK(luminance_relative_error(p, 1.0) == Approx(0.2126 * se_red / (1e-4 + std::sqrt(y_mean))));
    CHECK(luminance_relative_error(p, 1.0) < 0.02);
    CHECK(relative_error(p, 1.0) > 0.05);

    // and the sampler: one such pixel among quiet grey ones stays live (with its neighbourhood)
    AdaptiveState s = make_adaptive_state(8, 8, 1024, 16, adaptive_at(0.02, 64), 0.0);
    s.next_pass = 1;  // the sums below are those of [0, 64)
    for (PixelSums& q : s.pixels) q = grey_sums(std::vector<double>(64, 0.5));
    s.pixels[3 * 8 + 3] = p;
    end_pass(s);
    CHECK(std::count(s.live.begin(), s.live.end(), 1) == 9);
    CHECK(s.live[3 * 8 + 3] == 1);
}

TEST_CASE("adaptive: the passes are the lens cache's sample passes", "[render][adaptive]") {
    const auto passes = sampling_passes(1000, true);
    const std::vector<std::pair<std::uint32_t, std::uint32_t>> expected = {
        {0, 16}, {16, 64}, {64, 256}, {256, 1000}};
    REQUIRE(passes.size() == expected.size());
    for (std::size_t i = 0; i < passes.size(); ++i) {
        CHECK(passes[i].begin == expected[i].first);
        CHECK(passes[i].end == expected[i].second);
    }
    const auto cache_passes = cache::sample_passes(1000);
    REQUIRE(cache_passes.size() == passes.size());
    const auto uniform = sampling_passes(250, false);
    REQUIRE(uniform.size() == 1);
    CHECK((uniform[0].begin == 0 && uniform[0].end == 250));
    CHECK(sampling_passes(10, true).size() == 1);  // [0, 10)
}

TEST_CASE("adaptive: dilation marks the Chebyshev neighbourhood, clipped at the edges",
          "[render][adaptive]") {
    const int w = 7, h = 5;
    std::vector<std::uint8_t> mask(w * h, 0);
    mask[2 * w + 3] = 1;  // (3, 2)
    mask[0] = 1;          // (0, 0)
    const auto d1 = dilate(mask, w, h, 1);
    const auto d2 = dilate(mask, w, h, 2);
    CHECK(dilate(mask, w, h, 0) == mask);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const auto near = [&](int r) {
                return (std::abs(x - 3) <= r && std::abs(y - 2) <= r) || (x <= r && y <= r);
            };
            CAPTURE(x, y);
            CHECK(d1[y * w + x] == (near(1) ? 1 : 0));
            CHECK(d2[y * w + x] == (near(2) ? 1 : 0));
        }
}

TEST_CASE("adaptive: convergence, min spp, dilation and revival between passes",
          "[render][adaptive]") {
    // 40 x 20 pixels: tiles 0 1 2 in the top row, 3 4 5 below (16 x 16, clipped)
    AdaptiveOptions o = adaptive_at(0.05, 16);
    AdaptiveState s = make_adaptive_state(40, 20, 1024, 16, o, 0.0);
    REQUIRE(s.passes.size() == 4);
    CHECK(s.live_tiles == std::vector<int>{0, 1, 2, 3, 4, 5});
    const auto px = [&](int x, int y) -> PixelSums& { return s.pixels[y * 40 + x]; };
    // pass [0, 16): every pixel constant but (20, 5), with relative error
    // sqrt(1/15) / (1e-4 + 1) = 0.26 > 0.05
    for (PixelSums& p : s.pixels) p = grey_sums(std::vector<double>(16, 0.3));
    std::vector<double> noisy(16, 0.0);
    for (int i = 0; i < 8; ++i) noisy[i] = 2.0;  // mean 1, s^2 = 16/15, s^2/n = 1/15
    px(20, 5) = grey_sums(noisy);
    end_pass(s);
    CHECK(s.next_pass == 1);
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < 40; ++x) {
            CAPTURE(x, y);
            CHECK(s.live[y * 40 + x] == (std::abs(x - 20) <= 1 && std::abs(y - 5) <= 1 ? 1 : 0));
        }
    CHECK(s.live_tiles == std::vector<int>{1});
    const SamplingSummary summary = sampling_summary(s);
    CHECK(summary.converged_fraction == Approx(799.0 / 800.0));
    CHECK(summary.mean_spp == Approx(16.0));

    // pass [16, 64): the block took it; (20, 5) is now fine, (21, 6) (live by dilation) is noisy:
    // its neighbour (22, 7), which stopped at 16 samples, is revived
    for (int y = 4; y <= 6; ++y)
        for (int x = 19; x <= 21; ++x) px(x, y) = grey_sums(std::vector<double>(64, 0.3));
    std::vector<double> noisy64(64, 0.0);
    for (int i = 0; i < 32; ++i) noisy64[i] = 2.0;
    px(21, 6) = grey_sums(noisy64);
    end_pass(s);
    CHECK(s.next_pass == 2);
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < 40; ++x) {
            CAPTURE(x, y);
            CHECK(s.live[y * 40 + x] == (std::abs(x - 21) <= 1 && std::abs(y - 6) <= 1 ? 1 : 0));
        }

    // min_spp: constant pixels at 16 samples stay live while min_spp = 64
    AdaptiveState m = make_adaptive_state(40, 20, 1024, 16, adaptive_at(0.05, 64), 0.0);
    for (PixelSums& p : m.pixels) p = grey_sums(std::vector<double>(16, 0.3));
    end_pass(m);
    CHECK(std::count(m.live.begin(), m.live.end(), 1) == 800);
    CHECK(sampling_summary(m).converged_fraction == 0.0);

    // a pixel at max_spp never stays live; after the last pass nothing is
    AdaptiveState last = make_adaptive_state(8, 8, 64, 16, adaptive_at(0.0, 16), 0.0);
    REQUIRE(last.passes.size() == 2);
    for (PixelSums& p : last.pixels) p = grey_sums(noisy);
    end_pass(last);
    CHECK(!frame_done(last));
    for (PixelSums& p : last.pixels) p = grey_sums(noisy64);
    end_pass(last);
    CHECK(frame_done(last));
    CHECK(last.live_tiles.empty());
}

// --- rendered scenes --------------------------------------------------------------------------

TEST_CASE("adaptive: sample s is the uniform render's sample s", "[render][adaptive]") {
    // target 0: no pixel ever converges, so every pixel takes all 100 samples, in three passes
    // ([0,16) [16,64) [64,100)): bit for bit the uniform 100-spp image
    const RenderResult uniform = render_text(bokeh_scene(100, 1), AdaptiveOptions{}, 2);
    const RenderResult all = render_text(bokeh_scene(100, 1), adaptive_at(0.0), 2);
    CHECK(same_pixels(uniform.image, all.image));
    CHECK(all.stats.mean_spp == 100.0);
    CHECK(all.stats.converged_fraction == 0.0);
    // a target every pixel meets, with min_spp 16: every pixel stops after the first pass,
    // bit for bit the uniform 16-spp image
    const RenderResult u16 = render_text(bokeh_scene(16, 1), AdaptiveOptions{}, 2);
    const RenderResult first =
        render_text(bokeh_scene(100, 1), adaptive_at(std::numeric_limits<double>::max(), 16), 2);
    CHECK(same_pixels(u16.image, first.image));
    CHECK(first.stats.mean_spp == 16.0);
    CHECK(first.stats.converged_fraction == 1.0);
}

TEST_CASE("adaptive: 1 and 2 threads give identical images and sample counts",
          "[render][adaptive]") {
    const RenderResult one = render_text(mixed_scene(1024, 1), adaptive_at(0.03), 1);
    const RenderResult two = render_text(mixed_scene(1024, 1), adaptive_at(0.03), 2);
    CHECK(same_pixels(one.image, two.image));
    CHECK(one.aovs.samples.values == two.aovs.samples.values);
    CHECK(one.aovs.relative_error.values == two.aovs.relative_error.values);
    CHECK(one.stats.camera_rays == two.stats.camera_rays);
    // not trivially so: the sample counts differ between pixels
    const auto [lo, hi] =
        std::minmax_element(one.aovs.samples.values.begin(), one.aovs.samples.values.end());
    CHECK(*lo == 64.0f);
    CHECK(*hi == 1024.0f);
    // converged pixels cost nothing: the scene rays traced are the samples taken (a thin lens
    // blocks none)
    double taken = 0.0;
    for (float n : one.aovs.samples.values) taken += n;
    CHECK(static_cast<double>(one.stats.camera_rays) == taken);
    CHECK(one.stats.camera_samples == one.stats.camera_rays);
}

TEST_CASE("adaptive: samples concentrate in an out-of-focus highlight", "[render][adaptive]") {
    const RenderResult& ref = reference(false);
    const RenderResult a = render_text(bokeh_scene(1024, 1), adaptive_at(0.02), 2);
    // the disc: pixels within 8 px of the centre (its radius is ~11.5 px); the smooth wall:
    // pixels more than 20 px from it
    double disc_n = 0, disc_spp = 0, wall_n = 0, wall_spp = 0, disc_y = 0, wall_y = 0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            const double r = std::hypot(x + 0.5 - 32.0, y + 0.5 - 32.0);
            const double spp = a.aovs.samples.at(x, y);
            const double lum = image::luminance(ref.image.at(x, y));
            if (r < 8.0) disc_n += 1, disc_spp += spp, disc_y += lum;
            if (r > 20.0) wall_n += 1, wall_spp += spp, wall_y += lum;
        }
    disc_spp /= disc_n, wall_spp /= wall_n, disc_y /= disc_n, wall_y /= wall_n;
    CAPTURE(disc_spp, wall_spp, disc_y, wall_y, a.stats.mean_spp);
    REQUIRE(disc_y > 3.0 * wall_y);  // the disc is where the geometry says it is
    CHECK(disc_spp > 5.0 * wall_spp);
}

TEST_CASE("adaptive: region means agree with a uniform high-spp image within the noise",
          "[render][adaptive]") {
    // 8 x 8 regions of 8 x 8 pixels. The noise of a region mean of luminance is estimated from
    // the uniform image's per-pixel sample variance sigma^2 (its variance of the mean times its
    // n): var(adaptive mean - uniform mean) = sum over the region of sigma^2 (1/n_a + 1/n_u) / P^2
    const auto [mixed, target] =
        GENERATE(table<bool, double>({{false, 0.02}, {true, 0.1}, {true, 0.03}}));
    const RenderResult& u = reference(mixed);
    const double n_u = kReferenceSpp;
    const RenderResult a = render_text(test_scene(mixed, 1024, 1), adaptive_at(target), 2);
    double max_z = 0.0, chi2 = 0.0;
    int regions = 0;
    for (int ry = 0; ry < 8; ++ry)
        for (int rx = 0; rx < 8; ++rx) {
            double diff = 0.0, var = 0.0;
            for (int y = 8 * ry; y < 8 * ry + 8; ++y)
                for (int x = 8 * rx; x < 8 * rx + 8; ++x) {
                    diff += image::luminance(a.image.at(x, y)) - image::luminance(u.image.at(x, y));
                    const double sigma2 = u.aovs.variance_of_mean.at(x, y) * n_u;
                    var += sigma2 * (1.0 / a.aovs.samples.at(x, y) + 1.0 / n_u);
                }
            diff /= 64.0;
            var /= 64.0 * 64.0;
            const double z = var > 0.0 ? diff / std::sqrt(var) : (diff == 0.0 ? 0.0 : 1e9);
            max_z = std::max(max_z, std::abs(z));
            chi2 += z * z;
            ++regions;
        }
    CAPTURE(mixed, target, max_z, chi2, regions, a.stats.mean_spp);
    // 64 regions of independent noise: |z| < 4 each (p = 6e-5), chi^2 (64 dof) < 110 (p = 3e-4)
    CHECK(max_z < 4.0);
    CHECK(chi2 < 110.0);
}

TEST_CASE("adaptive: the error against a reference falls as the target tightens",
          "[render][adaptive]") {
    const RenderResult& ref = reference(true);
    double previous_rmse = std::numeric_limits<double>::infinity(), previous_spp = 0.0;
    for (const double target : {0.1, 0.03, 0.01}) {
        const RenderResult a = render_text(mixed_scene(1024, 1), adaptive_at(target), 2);
        const double e = *image::rmse(a.image, ref.image);
        CAPTURE(target, e, previous_rmse, a.stats.mean_spp);
        CHECK(e < 0.9 * previous_rmse);
        CHECK(a.stats.mean_spp > previous_spp);
        previous_rmse = e;
        previous_spp = a.stats.mean_spp;
    }
}

// A wall lit by two lights: a large blue-green one behind the camera (area-light sampling 11 m
// away: nearly noiseless) and a red one 2 m in front of the wall, to the side (per-sample noise
// about half its mean). Red is noisy, green and blue quiet: the image is about (5.7, 10, 10),
// at 64 samples red's e is 0.06 to 0.08 (10th to 90th percentile) and the luminance's, 72 %
// quiet green, below 0.02 almost everywhere.
std::string red_noise_scene(int spp, int seed) {
    return fmt::format(R"({{
        "camera": {{"type": "thinlens", "focal_length_mm": 50, "fstop": 1.4, "focus_m": 0.5,
                    "sensor_mm": [12, 12], "position": [0, 0, 0], "look_at": [0, 0, -1]}},
        "film": {{"width": 32, "height": 32, "spp": {}, "seed": {}}},
        "materials": {{"wall": {{"type": "diffuse", "albedo": 0.5}}}},
        "shapes": [{{"type": "quad", "corner": [-3, -3, -10], "edge_u": [6, 0, 0],
                     "edge_v": [0, 6, 0], "material": "wall"}}],
        "lights": [{{"type": "quad", "corner": [-1, -1, 1], "edge_u": [0, 2, 0],
                     "edge_v": [2, 0, 0], "radiance": [0, 2000, 2000]}},
                   {{"type": "quad", "corner": [1.5, -1, -8], "edge_u": [0, 2, 0],
                     "edge_v": [2, 0, 0], "radiance": [200, 0, 0]}}]}})",
                       spp, seed);
}

// The root mean square over the image of one channel's difference.
double channel_rmse(const image::Image& a, const image::Image& b, int channel) {
    double sum = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i) {
        const double d = a.pixels[i][channel] - b.pixels[i][channel];
        sum += d * d;
    }
    return std::sqrt(sum / static_cast<double>(a.pixels.size()));
}

TEST_CASE("adaptive: on a scene with noisy red, a tighter target lowers red's error",
          "[render][adaptive]") {
    // At 64 samples (min_spp) the luminance rule would call most pixels converged even at the
    // tighter target (its e from the luminance variance AOV), while red's own error is above the
    // looser one: the estimator before per-channel sums stopped both targets at 64 spp
    const RenderResult u64 = render_text(red_noise_scene(64, 1), AdaptiveOptions{}, 2);
    int luminance_done = 0, red_done = 0;
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x) {
            const double l = image::luminance(u64.image.at(x, y));
            const double e_y = std::sqrt(u64.aovs.variance_of_mean.at(x, y)) /
                               (1e-4 + (l >= 1.0 ? l : std::sqrt(std::max(l, 0.0))));
            luminance_done += e_y < 0.02 ? 1 : 0;
            red_done += u64.aovs.relative_error.at(x, y) < 0.05 ? 1 : 0;
        }
    CAPTURE(luminance_done, red_done);
    CHECK(luminance_done > 1024 * 9 / 10);
    CHECK(red_done < 1024 / 10);

    const RenderResult ref = render_text(red_noise_scene(4096, 2), AdaptiveOptions{}, 2);
    double previous_red = std::numeric_limits<double>::infinity(), previous_spp = 0.0;
    for (const double target : {0.05, 0.02}) {
        const RenderResult a = render_text(red_noise_scene(1024, 1), adaptive_at(target), 2);
        const double red = channel_rmse(a.image, ref.image, 0);
        CAPTURE(target, red, previous_red, a.stats.mean_spp, previous_spp);
        CHECK(a.stats.mean_spp > 2.0 * previous_spp);
        CHECK(red < 0.7 * previous_red);
        previous_red = red;
        previous_spp = a.stats.mean_spp;
    }
    CHECK(previous_spp > 256.0);
}

TEST_CASE("adaptive: --aov writes heat maps and float images beside the image",
          "[render][adaptive]") {
    const RenderResult a = render_text(bokeh_scene(256, 1), adaptive_at(0.02), 2);
    const TempDir dir;
    const std::string image_path = (dir.path / "frame.png").string();
    const AovScales scales = aov_scales(256, 0.02);
    CHECK(scales.spp_min == 16.0f);
    CHECK(scales.spp_max == 256.0f);
    CHECK(scales.error_min == Approx(0.002f));
    CHECK(scales.error_max == Approx(0.2f));
    auto written = write_sampling_aovs(image_path, a.aovs, scales);
    REQUIRE(written);
    CHECK(written->spp_png == (dir.path / "frame.spp.png").string());
    CHECK(written->spp_exr == (dir.path / "frame.spp.exr").string());
    CHECK(written->error_png == (dir.path / "frame.error.png").string());
    CHECK(written->error_exr == (dir.path / "frame.error.exr").string());

    // the float images hold the values
    auto spp = image::read_image(written->spp_exr);
    auto err = image::read_image(written->error_exr);
    REQUIRE(spp);
    REQUIRE(err);
    CHECK((spp->width == 64 && spp->height == 64 && err->width == 64 && err->height == 64));
    for (std::size_t i = 0; i < spp->pixels.size(); ++i) {
        CHECK(spp->pixels[i].g == a.aovs.samples.values[i]);
        CHECK(err->pixels[i].g == a.aovs.relative_error.values[i]);
    }
    // the heat maps: viridis on a log scale; 256 spp (the most) is the yellow end, the least
    // (64 = min_spp) is log(64/16) / log(256/16) = 1/2 along
    int w = 0, h = 0;
    const auto spp_rgb = read_png_rgb8(written->spp_png, w, h);
    CHECK((w == 64 && h == 64));
    const auto err_rgb = read_png_rgb8(written->error_png, w, h);
    CHECK((w == 64 && h == 64));
    const auto srgb8 = [](float t) {
        const glm::vec3 c = image::viridis_srgb(t);
        return glm::ivec3(glm::round(c * 255.0f));
    };
    bool saw_max = false, saw_min = false;
    for (std::size_t i = 0; i < a.aovs.samples.values.size(); ++i) {
        const float n = a.aovs.samples.values[i];
        const glm::ivec3 got(spp_rgb[3 * i], spp_rgb[3 * i + 1], spp_rgb[3 * i + 2]);
        if (n == 256.0f || n == 64.0f) {
            const glm::ivec3 want = srgb8(n == 256.0f ? 1.0f : 0.5f);
            CAPTURE(i, n, got.x, got.y, got.z, want.x, want.y, want.z);
            CHECK(glm::all(glm::lessThanEqual(glm::abs(got - want), glm::ivec3(1))));
            (n == 256.0f ? saw_max : saw_min) = true;
        }
        // the error map: the target (mid-scale) splits it into blue-ish and yellow-ish halves
        const float e = a.aovs.relative_error.values[i];
        const float t =
            std::clamp(static_cast<float>(std::log10(e / scales.error_min) / 2.0), 0.0f, 1.0f);
        const glm::ivec3 want = e > 0.0f ? srgb8(t) : srgb8(0.0f);
        const glm::ivec3 got_e(err_rgb[3 * i], err_rgb[3 * i + 1], err_rgb[3 * i + 2]);
        CAPTURE(i, e, t);
        CHECK(glm::all(glm::lessThanEqual(glm::abs(got_e - want), glm::ivec3(1))));
    }
    CHECK(saw_max);
    CHECK(saw_min);
}

TEST_CASE("adaptive: with a lens cache it reads only the sample passes it uses",
          "[render][adaptive]") {
    // the bokeh scene through a real lens: 48 x 40 px, 3 x 3 tiles (the last row clipped);
    // passes [0,16) [16,64) [64,256), one cache chunk each per tile
    const std::string text = R"({
        "camera": {"type": "realistic", "lens": "lenses/double-gauss-50mm.lens", "focus_m": 0.6,
                   "sensor_mm": [12, 10], "position": [0, 0, 0], "look_at": [0, 0, -1]},
        "film": {"width": 48, "height": 40, "spp": 256, "seed": 1},
        "materials": {"wall": {"type": "diffuse", "albedo": 0.5},
                      "glow": {"type": "emissive", "radiance": 20}},
        "shapes": [{"type": "quad", "corner": [-3, -3, -10], "edge_u": [6, 0, 0],
                    "edge_v": [0, 6, 0], "material": "wall"},
                   {"type": "sphere", "center": [0.3, 0.2, -8], "radius": 0.05, "material": "glow"}],
        "lights": [{"type": "quad", "corner": [-1, -1, 1], "edge_u": [0, 2, 0],
                    "edge_v": [2, 0, 0], "radiance": 20}]})";
    auto scene = parse_scene(text, "test.json");
    REQUIRE(scene);
    auto live = camera::make_live_lens(camera::lens_setup(scene->camera, scene->film));
    REQUIRE(live);
    const auto key =
        cache::make_cache_key(*live, scene->film.spp, scene->film.seed, camera::SamplePlan::pixel);
    REQUIRE(key);
    const TempDir dir;
    const std::string path = (dir.path / "scene.lbc").string();
    REQUIRE(cache::bake_cache(*live, *key, path));

    auto live_cam = make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(live_cam);
    const RenderResult traced = render_scene(*scene, *live_cam, adaptive_at(0.05), 2);

    LensSourceOptions cached_options;
    cached_options.cache = path;
    auto cached_cam = make_scene_camera(scene->camera, scene->film, scene->file, cached_options);
    REQUIRE(cached_cam);
    const LensSource& source = std::get<LensSource>(cached_cam->model);
    REQUIRE(source.cached);
    const RenderResult from_cache = render_scene(*scene, *cached_cam, adaptive_at(0.05), 2);
    CHECK(same_pixels(from_cache.image, traced.image));
    CHECK(from_cache.aovs.samples.values == traced.aovs.samples.values);

    // The renderer plans its passes, so the cache reads pixel by pixel: each pixel reads its own
    // records of each pass it takes, once, and no whole chunk is read. A tile's chunk of pass
    // [b, e) is opened (its frame table read) when one of its pixels took samples past b.
    int pixel_passes = 0;
    for (const float n : from_cache.aovs.samples.values)
        for (const float begin : {0.0f, 16.0f, 64.0f}) pixel_passes += n > begin ? 1 : 0;
    int needed = 0, all = 0;
    for (int ty = 0; ty < 3; ++ty)
        for (int tx = 0; tx < 3; ++tx) {
            float most = 0.0f;
            for (int y = 16 * ty; y < std::min(40, 16 * ty + 16); ++y)
                for (int x = 16 * tx; x < 16 * tx + 16; ++x)
                    most = std::max(most, from_cache.aovs.samples.at(x, y));
            for (const float begin : {0.0f, 16.0f, 64.0f}) needed += most > begin ? 1 : 0, ++all;
        }
    const camera::CachedLensStats stats = source.cached->stats();
    CAPTURE(needed, all, pixel_passes, stats.frame_tables_read, stats.pixels_read,
            from_cache.stats.mean_spp);
    CHECK(stats.chunks_loaded == 0);
    CHECK(stats.pixels_read == static_cast<std::uint64_t>(pixel_passes));
    CHECK(pixel_passes < 48 * 40 * 3);  // some pixels stopped before the last pass
    CHECK(stats.frame_tables_read >= static_cast<std::uint64_t>(needed));
    CHECK(needed < all);  // some tiles stopped before the last pass: their chunks stay unread
    CHECK(needed > 9);    // and some did not
    CHECK(stats.samples_traced_live == 0);
    CHECK(stats.chunks_traced_live == 0);
    CHECK(stats.pixels_traced_live == 0);
    CHECK(cache_summary(*cached_cam) ==
          fmt::format("pixel {}, {} pixel frames read", path, pixel_passes));
}

TEST_CASE("adaptive: tiles are taken from the image centre outward", "[render][adaptive]") {
    // 3 x 3 tiles of 16: the centre, then the edge midpoints (16 px away), then the corners
    // (22.6 px), ties in index order
    const AdaptiveState square = make_adaptive_state(48, 48, 64, 16, AdaptiveOptions{}, 0.0);
    CHECK(centre_out_order(square) == std::vector<int>{4, 1, 3, 5, 7, 0, 2, 6, 8});
    // 40 x 20: clipped tiles' centres are the centres of what is left of them, (8, 8) (24, 8)
    // (36, 8) / (8, 18) (24, 18) (36, 18), against the image centre (20, 10): distances
    // 12.2 4.5 16.1 / 14.4 8.9 17.9
    const AdaptiveState clipped = make_adaptive_state(40, 20, 64, 16, AdaptiveOptions{}, 0.0);
    CHECK(centre_out_order(clipped) == std::vector<int>{1, 4, 0, 3, 2, 5});
}
