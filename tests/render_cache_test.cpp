// The renderer with a lens cache (render/camera/lens_source.h): a lossless cache renders the live
// image bit for bit (pixel and radial plans, 1 and 2 threads); every broken or foreign cache is
// detected with its own message and the render traces live and gives the live image; a cache
// that fails mid-render is rendered again correctly; the cached camera skips the pupil grids.
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "common/cache/key.h"
#include "common/cache/reader.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "render/camera/lens_source.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/scene/scene_file.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
namespace fs = std::filesystem;

namespace {

using testing::read_bytes;
using testing::write_bytes;

fs::path temp_dir() {
    return testing::temp_dir_named("render-cache");
}

constexpr int kSpp = 40;  // the pixel layout's passes [0,16) [16,40): a render crosses chunks
constexpr std::uint64_t kSeed = 7;

// 32 x 24 px through the 50 mm double Gauss at f/2, focused at 2 m: a floor, a mirror sphere in
// focus, a small emitter far out of focus (bokeh), a quad light.
std::string scene_text(const std::string& type = "realistic", double focus_m = 2.0,
                       const std::string& lens = "lenses/double-gauss-50mm.lens") {
    return fmt::format(R"({{
        "camera": {{"type": "{}", "lens": "{}", "focus_m": {}, "sensor_mm": [24, 18],
                    "position": [0, 0.3, 2], "look_at": [0, 0.15, 0]}},
        "film": {{"width": 32, "height": 24, "spp": {}, "seed": {}}},
        "render": {{"max_depth": 3}},
        "materials": {{"floor": {{"type": "diffuse", "albedo": 0.4}},
                      "chrome": {{"type": "mirror", "tint": 0.8}},
                      "glow": {{"type": "emissive", "radiance": [8, 6, 4]}}}},
        "shapes": [{{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "floor"}},
                   {{"type": "sphere", "center": [0, 0.15, 0], "radius": 0.15, "material": "chrome"}},
                   {{"type": "sphere", "center": [-0.3, 0.35, -2.5], "radius": 0.03,
                     "material": "glow"}}],
        "lights": [{{"type": "quad", "corner": [-0.3, 2, -0.5], "edge_u": [0.6, 0, 0],
                     "edge_v": [0, 0, 0.6], "radiance": [20, 20, 20]}}]}})",
                       type, lens, focus_m, kSpp, kSeed);
}

const Scene& scene() {
    static const Scene s = [] {
        auto parsed = parse_scene(scene_text(), "test.json");
        REQUIRE(parsed);
        return std::move(*parsed);
    }();
    return s;
}

SceneCamera make_camera(const LensSourceOptions& options, const Scene& sc = scene()) {
    auto cam = make_scene_camera(sc.camera, sc.film, sc.file, options);
    REQUIRE(cam);
    return std::move(*cam);
}

image::Image render_image(const SceneCamera& cam, int threads, const Scene& sc = scene()) {
    RenderOptions options;
    options.threads = threads;
    auto result = render::render(sc, cam, options);
    REQUIRE(result);
    return std::move(result->image);
}

LensSourceOptions with_cache(const std::string& cache, camera::SamplePlan plan) {
    LensSourceOptions o;
    o.cache = cache;
    o.plan = plan;
    o.cache_dir = (temp_dir() / "no-auto-caches").string();
    return o;
}

const LensSource& source_of(const SceneCamera& cam) {
    REQUIRE(cam.realistic());
    return std::get<LensSource>(cam.model);
}

// The live render of the plan (cache off), made once per plan and thread count.
const image::Image& live_image(camera::SamplePlan plan, int threads = 1) {
    static std::mutex mutex;
    static std::map<std::pair<int, int>, image::Image> images;
    std::lock_guard lock(mutex);
    auto& im = images[{static_cast<int>(plan), threads}];
    if (im.pixels.empty()) {
        const SceneCamera cam = make_camera(with_cache("off", plan));
        REQUIRE(source_of(cam).pupil_grids);
        im = render_image(cam, threads);
    }
    return im;
}

// Bakes the cache the scene's camera wants (or, with another scene text, another camera's).
fs::path bake(camera::SamplePlan plan, const std::string& name,
              const std::string& text = scene_text()) {
    const fs::path p = temp_dir() / name;
    auto sc = parse_scene(text, "test.json");
    REQUIRE(sc);
    const auto lens = camera::make_live_lens(camera::lens_setup(sc->camera, sc->film));
    REQUIRE(lens);
    const auto key = cache::make_cache_key(*lens, kSpp, kSeed, plan);
    REQUIRE(key);
    REQUIRE(cache::bake_cache(*lens, *key, p.string()));
    return p;
}

const fs::path& good_cache(camera::SamplePlan plan) {
    static const fs::path pixel = bake(camera::SamplePlan::pixel, "pixel.lbc");
    static const fs::path radial = bake(camera::SamplePlan::radial, "radial.lbc");
    return plan == camera::SamplePlan::pixel ? pixel : radial;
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

std::string joined(const std::vector<std::string>& notes) {
    std::string all;
    for (const std::string& n : notes) all += n + "\n";
    return all;
}

}  // namespace

TEST_CASE("render cache: a lossless cache renders the live image bit for bit", "[render][cache]") {
    const auto plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    const int threads = GENERATE(1, 2);
    CAPTURE(camera::to_string(plan), threads);
    const image::Image& live = live_image(plan, threads);
    REQUIRE(total(live) > 0.0);

    const fs::path& path = good_cache(plan);
    const SceneCamera cam = make_camera(with_cache(path.string(), plan));
    const LensSource& source = source_of(cam);
    REQUIRE(source.source == LensRaySource::cached);
    CHECK(cam.notes.empty());
    CHECK(cam.mode.starts_with("realistic cached"));
    CHECK(cache_summary(cam) == fmt::format("{} {}", camera::to_string(plan), path.string()));
    CHECK_FALSE(source.pupil_grids);  // a verified cache: the lens set-up skipped them

    const image::Image cached = render_image(cam, threads);
    CHECK(same_bits(cached, live));
    const auto stats = source.cached->stats();
    // the renderer plans its passes: pixel caches are read pixel by pixel, radial ones by chunk
    if (plan == camera::SamplePlan::pixel) {
        CHECK(stats.pixels_read ==
              std::uint64_t{32} * 24 * cache::sample_passes(kSpp).size());  // 32 x 24 px
        CHECK(stats.chunks_loaded == 0);
    } else {
        CHECK(stats.chunks_loaded > 0);
    }
    CHECK(stats.chunks_traced_live == 0);
    CHECK(stats.pixels_traced_live == 0);
    CHECK(stats.samples_traced_live == 0);
    SceneCamera mutable_cam = make_camera(with_cache(path.string(), plan));
    render_image(mutable_cam, threads);
    const auto again = prepare_rerender(mutable_cam);
    REQUIRE(again);
    CHECK_FALSE(*again);  // nothing was traced live: no second render
}

TEST_CASE("render cache: the two plans are different images of the same scene", "[render][cache]") {
    // so that "cached == live" above compares the right plan (and would catch a mix-up)
    const image::Image& pixel = live_image(camera::SamplePlan::pixel);
    const image::Image& radial = live_image(camera::SamplePlan::radial);
    CHECK_FALSE(same_bits(pixel, radial));
    // ... of the same exposure: mean over the image within the noise of 32 x 24 x 40 samples
    CHECK(total(radial) == Approx(total(pixel)).epsilon(0.05));
}

TEST_CASE("render cache: auto finds the camera's cache by its key, or says how to bake it",
          "[render][cache]") {
    const auto plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    CAPTURE(camera::to_string(plan));
    const fs::path dir = temp_dir() / fmt::format("auto-{}", camera::to_string(plan));
    fs::remove_all(dir);
    fs::create_directories(dir);
    LensSourceOptions options = with_cache("auto", plan);
    options.cache_dir = dir.string();

    const SceneCamera none = make_camera(options);
    REQUIRE(none.notes.size() == 1);
    INFO(none.notes[0]);
    CHECK(none.notes[0].find("none baked for this camera") != std::string::npos);
    CHECK(none.notes[0].find(fmt::format(
              "{}/bake cache --lens {} --width 32 --height 24 --spp 40 --focus 2 "
              "--sensor 24x18 --seed 7 --layout {}",
              LENSBAKE_BIN_DIR, fs::absolute(scene().camera.lens_path).lexically_normal().string(),
              camera::to_string(plan))) != std::string::npos);
    CHECK(cache_summary(none) == "none (live)");
    CHECK(source_of(none).pupil_grids);
    CHECK(same_bits(render_image(none, 2), live_image(plan)));

    const auto key = cache::make_cache_key(*source_of(none).live, kSpp, kSeed, plan);
    REQUIRE(key);
    const fs::path found = dir / cache::cache_file_name(*key);
    fs::copy_file(good_cache(plan), found);
    const SceneCamera cached = make_camera(options);
    CHECK(cached.notes.empty());
    CHECK(source_of(cached).source == LensRaySource::cached);
    CHECK(cache_summary(cached) == fmt::format("{} {}", camera::to_string(plan), found.string()));
    CHECK(same_bits(render_image(cached, 2), live_image(plan)));
}

TEST_CASE("render cache: a cache file sets the sample plan; --plan chooses only for auto and live",
          "[render][cache]") {
    const auto layout = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    const bool plan_given = GENERATE(false, true);
    const auto other = layout == camera::SamplePlan::pixel ? camera::SamplePlan::radial
                                                           : camera::SamplePlan::pixel;
    CAPTURE(camera::to_string(layout), plan_given);
    const fs::path& path = good_cache(layout);
    LensSourceOptions options = with_cache(path.string(), other);  // --plan says the other plan
    options.plan_given = plan_given;
    const SceneCamera cam = make_camera(options);
    const LensSource& source = source_of(cam);
    REQUIRE(source.source == LensRaySource::cached);
    CHECK(source.plan == layout);
    CHECK(cache_summary(cam) == fmt::format("{} {}", camera::to_string(layout), path.string()));
    if (plan_given) {  // the user asked for the other plan: say it was overruled
        REQUIRE(cam.notes.size() == 1);
        CHECK(cam.notes[0] ==
              fmt::format("--plan {} ignored: {} is a {} cache, which sets the plan",
                          camera::to_string(other), path.string(), camera::to_string(layout)));
    } else {
        CHECK(cam.notes.empty());
    }
    CHECK(same_bits(render_image(cam, 2), live_image(layout, 2)));
}

TEST_CASE("render cache: off, and --plan radial with the cache off, trace live",
          "[render][cache]") {
    const SceneCamera pixel = make_camera(with_cache("off", camera::SamplePlan::pixel));
    CHECK(source_of(pixel).source == LensRaySource::live_pixel);
    CHECK(pixel.mode == "realistic live");
    CHECK(cache_summary(pixel) == "off (live)");
    CHECK(pixel.notes.empty());
    const SceneCamera radial = make_camera(with_cache("off", camera::SamplePlan::radial));
    CHECK(source_of(radial).source == LensRaySource::live_radial);
    CHECK(radial.mode == "realistic live, radial plan");
    CHECK(radial.notes.empty());
}

TEST_CASE("render cache: broken and foreign caches are detected, and the image is the live one",
          "[render][cache]") {
    const auto plan = camera::SamplePlan::pixel;
    const std::vector<std::uint8_t> good = read_bytes(good_cache(plan));

    struct Case {
        const char* name;
        std::string message;  // the note names the problem so
        std::string summary;  // the summary's cache field (after "<path>"-free reasons)
    };
    const Case c = GENERATE(
        Case{"truncated", "truncated: ", "rejected (truncated), live"},
        Case{"header byte", "header checksum mismatch",
             "rejected (header checksum mismatch), live"},
        Case{"index byte", "chunk index checksum mismatch",
             "rejected (chunk index checksum mismatch), live"},
        Case{"version", "format version 4, this build reads version 3",
             "rejected (format version 4), live"},
        Case{"other lens",
             "cache is for lens double-gauss-100mm, the camera wants lens "
             "double-gauss-50mm",
             "rejected (cache is for lens double-gauss-100mm), live"},
        Case{"other focus", "cache is for focus 3 m, the camera wants 2 m",
             "rejected (cache is for focus 3 m), live"},
        Case{"empty", "empty file (0 bytes)", "rejected (empty file), live"},
        Case{"not a cache", "not a lens cache", "rejected (not a lens cache), live"},
        Case{"missing",
             "does not exist: tracing the lens live. To bake it: " LENSBAKE_BIN_DIR "/bake cache",
             "missing (live)"});
    CAPTURE(c.name);

    const std::string name = c.name;
    std::string file_name = fmt::format("broken-{}.lbc", name);
    std::replace(file_name.begin(), file_name.end(), ' ', '-');
    const fs::path p = temp_dir() / file_name;
    std::vector<std::uint8_t> bytes = good;
    fs::remove(p);
    if (name == "truncated") {
        REQUIRE(bytes.size() > cache::kHeaderBytes + 100);
        bytes.erase(bytes.end() - 100, bytes.end());
    } else if (name == "header byte") {
        bytes[144] ^= 0x01;  // focus_m's lowest mantissa bit
    } else if (name == "index byte") {
        bytes[cache::kHeaderBytes + 48 + 10] ^= 0x01;  // chunk 1's compressed size
    } else if (name == "version") {
        bytes[8] = cache::kCacheFormatVersion + 1;  // a later format
    } else if (name == "other lens") {
        bytes = read_bytes(bake(plan, "other-lens.lbc",
                                scene_text("realistic", 2.0, "lenses/double-gauss-100mm.lens")));
    } else if (name == "other focus") {
        bytes = read_bytes(bake(plan, "other-focus.lbc", scene_text("realistic", 3.0)));
    } else if (name == "empty") {
        bytes.clear();
    } else if (name == "not a cache") {
        const std::string text = scene_text();
        bytes.assign(text.begin(), text.end());
    }
    if (name != "missing") write_bytes(p, bytes);

    const SceneCamera cam = make_camera(with_cache(p.string(), plan));
    REQUIRE(cam.notes.size() == 1);
    INFO(cam.notes[0]);
    CHECK(cam.notes[0].starts_with("lens cache: " + p.string()));
    CHECK(cam.notes[0].find(c.message) != std::string::npos);
    CHECK(cam.notes[0].find("tracing the lens live") != std::string::npos);
    // the bake command: into the file named only when it is not there yet, never over a file
    // the user has (it may be a good cache for another camera)
    CHECK(cam.notes[0].find(LENSBAKE_BIN_DIR "/bake cache ") != std::string::npos);
    CHECK((cam.notes[0].find("--out " + p.string()) != std::string::npos) == (name == "missing"));
    CHECK(cache_summary(cam) == c.summary);
    CHECK(source_of(cam).source == LensRaySource::live_pixel);
    CHECK(source_of(cam).pupil_grids);
    CHECK(same_bits(render_image(cam, 2), live_image(plan)));
}

TEST_CASE("render cache: a corrupt chunk is traced live, said once, and the image is the live one",
          "[render][cache]") {
    const auto plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    CAPTURE(camera::to_string(plan));
    std::vector<std::uint8_t> bytes = read_bytes(good_cache(plan));
    const auto reader = cache::CacheReader::open(good_cache(plan).string());
    REQUIRE(reader);
    const cache::ChunkEntry& chunk = (*reader)->chunks().at(0);
    bytes[chunk.offset + chunk.compressed_bytes / 2] ^= 0x10;
    const fs::path p = temp_dir() / fmt::format("bad-chunk-{}.lbc", camera::to_string(plan));
    write_bytes(p, bytes);

    const SceneCamera cam = make_camera(with_cache(p.string(), plan));
    REQUIRE(cam.notes.size() == 1);
    INFO(cam.notes[0]);
    CHECK(cam.notes[0].find("chunk 0 (") != std::string::npos);
    CHECK(cam.notes[0].find("checksum mismatch: the chunk is corrupt") != std::string::npos);
    CHECK(cam.notes[0].find("traced live instead") != std::string::npos);
    const LensSource& source = source_of(cam);
    REQUIRE(source.source == LensRaySource::cached);
    CHECK(source.pupil_grids);  // known bad before rendering: the live fallback is ready
    CHECK(cache_summary(cam) ==
          fmt::format("{} {}, 1 bad chunk traced live", camera::to_string(plan), p.string()));
    CHECK(same_bits(render_image(cam, 2), live_image(plan)));
    const camera::CachedLensStats stats = source.cached->stats();
    CHECK(stats.chunks_traced_live + stats.pixels_traced_live >= 1);
}

TEST_CASE("render cache: a cache that fails mid-render is rendered again, correctly",
          "[render][cache]") {
    // The cache is verified at open, so the lens skips its pupil grids; then the file is
    // rewritten in place with a corrupt chunk before the render reads it.
    const auto plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    CAPTURE(camera::to_string(plan));
    const fs::path p = temp_dir() / fmt::format("mid-render-{}.lbc", camera::to_string(plan));
    std::vector<std::uint8_t> bytes = read_bytes(good_cache(plan));
    write_bytes(p, bytes);

    std::mutex mutex;
    std::vector<std::string> problems;
    LensSourceOptions options = with_cache(p.string(), plan);
    options.cached.on_problem = [&](const std::string& m) {
        std::lock_guard lock(mutex);
        problems.push_back(m);
    };
    SceneCamera cam = make_camera(options);
    REQUIRE(cam.notes.empty());
    REQUIRE(source_of(cam).source == LensRaySource::cached);
    REQUIRE_FALSE(source_of(cam).pupil_grids);

    const auto reader = cache::CacheReader::open(p.string());
    REQUIRE(reader);
    const cache::ChunkEntry& chunk = (*reader)->chunks().at(0);
    bytes[chunk.offset + chunk.compressed_bytes / 2] ^= 0x10;
    write_bytes(p, bytes);

    const image::Image first = render_image(cam, 2);
    REQUIRE(problems.size() == 1);
    INFO(problems[0]);
    CHECK(problems[0].find("checksum mismatch: the chunk is corrupt") != std::string::npos);
    // without pupil grids the chunk's rays came out blocked: this image is wrong (darker) ...
    CHECK(total(first) < total(live_image(plan)));
    const auto again = prepare_rerender(cam);
    REQUIRE(again);
    REQUIRE(*again);
    CHECK(source_of(cam).pupil_grids);
    // ... and the second render is the live one
    CHECK(same_bits(render_image(cam, 2), live_image(plan)));
    CHECK(cache_summary(cam).find("1 bad chunk traced live") != std::string::npos);
    const auto twice = prepare_rerender(cam);
    REQUIRE(twice);
    CHECK_FALSE(*twice);
}

TEST_CASE("render cache: a pinhole or thin lens ignores --cache and --plan, with a note",
          "[render][cache]") {
    const std::string type = GENERATE(std::string("pinhole"), std::string("thinlens"));
    CAPTURE(type);
    auto sc = parse_scene(scene_text(type), "test.json");
    REQUIRE(sc);
    LensSourceOptions options =
        with_cache(good_cache(camera::SamplePlan::pixel).string(), camera::SamplePlan::radial);
    options.cache_given = options.plan_given = true;
    const SceneCamera cam = make_camera(options, *sc);
    CHECK_FALSE(cam.realistic());
    INFO(joined(cam.notes));
    REQUIRE(cam.notes.size() == 2);
    CHECK(cam.notes[0].find("--cache " + options.cache + " ignored") != std::string::npos);
    CHECK(cam.notes[1].find("--plan radial ignored") != std::string::npos);
    CHECK(cache_summary(cam) == "n/a");
    // not given (the command line's defaults): nothing to say
    const SceneCamera quiet = make_camera(with_cache("auto", camera::SamplePlan::pixel), *sc);
    CHECK(quiet.notes.empty());
}

TEST_CASE("render cache: the lens without pupil grids is make_live_lens's lens otherwise",
          "[render][cache]") {
    const std::string lens_file =
        GENERATE(as<std::string>{}, "double-gauss-50mm.lens", "double-gauss-100mm.lens",
                 "fisheye-10mm.lens", "telephoto-250mm.lens", "wide-angle-22mm.lens");
    const int stop = GENERATE(0, 1, 2);  // as in the file / a smaller diaphragm / an f-number
    CAPTURE(lens_file, stop);
    camera::LensSetup setup;
    setup.lens_path = (fs::path(LENSBAKE_SOURCE_DIR) / "lenses" / lens_file).string();
    setup.sensor_width_mm = 36.0;
    setup.sensor_height_mm = 24.0;
    setup.width = 36;
    setup.height = 24;
    setup.focus_m = stop == 0 ? 2.0 : stop == 1 ? 5.0 : 1.5;
    const auto prescription = optics::load_lens(setup.lens_path);
    REQUIRE(prescription);
    const auto optics = optics::analyze(*prescription);
    REQUIRE(optics);
    if (stop == 1) {
        const auto d = optics::diaphragm_index(*prescription);
        REQUIRE(d);
        setup.aperture_mm = 0.6 * prescription->surfaces[*d].aperture_diameter_mm;
    } else if (stop == 2) {
        setup.fstop = 1.4 * optics->f_number;
    }

    const auto full = camera::make_live_lens(setup);
    REQUIRE(full);
    auto bare = lens_without_pupil_grids(setup);
    REQUIRE(bare);
    CHECK(bare->sensor_z_mm == full->sensor_z_mm);  // the camera frame
    CHECK(bare->optics.efl_mm == full->optics.efl_mm);
    CHECK(bare->optics.f_number == full->optics.f_number);
    for (const auto layout : {camera::SamplePlan::pixel, camera::SamplePlan::radial}) {
        const auto a = cache::make_cache_key(*bare, kSpp, kSeed, layout);
        const auto b = cache::make_cache_key(*full, kSpp, kSeed, layout);
        REQUIRE(a);
        REQUIRE(b);
        CHECK(cache::cache_key_hash(*a) == cache::cache_key_hash(*b));
    }

    // its live rays are blocked, never plausible-but-wrong ...
    std::vector<camera::CameraRay> rays(64), want(64);
    camera::live_lens_rays(*bare, kSeed, 18, 12, 0, 64, rays.data());
    for (const camera::CameraRay& r : rays) CHECK(r.weight == 0.0f);
    // ... and with make_live_lens's grids and calibration it traces make_live_lens's rays:
    // prescription, trace lens, planes and radii are the same
    bare->bands = full->bands;
    bare->weight_scale = full->weight_scale;
    for (const auto& [x, y] :
         {std::pair{0, 0}, std::pair{18, 12}, std::pair{35, 23}, std::pair{5, 20}}) {
        camera::live_lens_rays(*bare, kSeed, x, y, 0, 64, rays.data());
        camera::live_lens_rays(*full, kSeed, x, y, 0, 64, want.data());
        CAPTURE(x, y);
        CHECK(std::memcmp(rays.data(), want.data(), rays.size() * sizeof(camera::CameraRay)) == 0);
    }
}

TEST_CASE("render cache: a broken lens set-up is make_live_lens's error, cache or not",
          "[render][cache]") {
    auto sc = parse_scene(scene_text("realistic", 0.03), "test.json");  // focus inside the lens
    REQUIRE(sc);
    const auto off = make_scene_camera(sc->camera, sc->film, sc->file,
                                       with_cache("off", camera::SamplePlan::pixel));
    const auto with = make_scene_camera(sc->camera, sc->film, sc->file,
                                        with_cache("auto", camera::SamplePlan::pixel));
    REQUIRE_FALSE(off);
    REQUIRE_FALSE(with);
    CHECK(with.error() == off.error());
}
