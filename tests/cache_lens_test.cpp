// Cached camera rays are the live ones bit for bit (pixel plan: live_lens_rays; radial plan:
// live_radial_rays), read from several threads, through a small memory budget, with corrupt
// chunks; the radial plan is the lens's own rays, rotated; choosing a cache for a render.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <catch2/catch.hpp>

#include "common/cache/chunk_rays.h"
#include "common/cache/key.h"
#include "common/cache/reader.h"
#include "common/cache/writer.h"
#include "common/camera/cached_lens.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"
#include "common/optics/trace.h"
#include "tests/test_helpers.h"

using namespace lensbake;
namespace fs = std::filesystem;

namespace {

using testing::read_bytes;
using testing::write_bytes;

std::string lens_path(const char* name) {
    return std::string(LENSBAKE_SOURCE_DIR) + "/lenses/" + name;
}

fs::path temp_dir() {
    return testing::temp_dir_named("cache-lens");
}

// 40 x 24 px (not a multiple of the tile size in x) on a 20 x 12 mm sensor: 3 x 2 tiles.
camera::LensSetup small_setup(double focus_m = 2.0) {
    camera::LensSetup s;
    s.lens_path = lens_path("double-gauss-50mm.lens");
    s.focus_m = focus_m;
    s.sensor_width_mm = 20.0;
    s.sensor_height_mm = 12.0;
    s.width = 40;
    s.height = 24;
    return s;
}

const camera::LiveLens& live_lens() {
    static const camera::LiveLens lens = *camera::make_live_lens(small_setup());
    return lens;
}

constexpr int kSpp = 80;  // passes [0,16) [16,64) [64,80)
constexpr std::uint64_t kSeed = 11;

fs::path bake(camera::SamplePlan plan, const std::string& name) {
    const fs::path p = temp_dir() / name;
    const auto key = cache::make_cache_key(live_lens(), kSpp, kSeed, plan);
    REQUIRE(key);
    const auto baked = cache::bake_cache(live_lens(), *key, p.string());
    REQUIRE(baked);
    return p;
}

const fs::path& pixel_cache() {
    static const fs::path p = bake(camera::SamplePlan::pixel, "pixel.lbc");
    return p;
}
const fs::path& radial_cache() {
    static const fs::path p = bake(camera::SamplePlan::radial, "radial.lbc");
    return p;
}

bool same_bits(const std::vector<camera::CameraRay>& a, const std::vector<camera::CameraRay>& b) {
    return a.size() == b.size() &&
           std::memcmp(a.data(), b.data(), a.size() * sizeof(camera::CameraRay)) == 0;
}

// Reads every pixel through `cached` and `live` from several threads, in sample ranges that
// cross the pass boundaries and run past spp; counts the pixels that differ in any bit.
template <class Cached, class Live>
int count_differences(Cached&& cached, Live&& live) {
    struct Range {
        std::uint32_t begin;
        int count;
    };
    const Range ranges[] = {{0, kSpp}, {0, 16}, {10, 60}, {63, 2}, {70, 30}, {79, 1}};
    std::atomic<int> differ{0};
    tbb::parallel_for(0, 40 * 24, [&](int i) {
        const int x = i % 40, y = i / 40;
        for (const Range& r : ranges) {
            std::vector<camera::CameraRay> a(static_cast<size_t>(r.count)), b(a.size());
            cached(x, y, r.begin, r.count, a.data());
            live(x, y, r.begin, r.count, b.data());
            if (!same_bits(a, b)) ++differ;
        }
    });
    return differ.load();
}

}  // namespace

TEST_CASE("cached lens: pixel cache rays are live_lens_rays, bit for bit", "[cache]") {
    const int threads = GENERATE(1, 2, 4);
    const std::size_t budget = GENERATE(std::size_t{64} << 20, std::size_t{48} << 10);
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(threads));
    auto lens = camera::open_cached_lens(pixel_cache().string(), live_lens(), kSpp, kSeed,
                                         camera::SamplePlan::pixel, {budget, 256u << 20, {}, {}});
    REQUIRE(lens);
    CHECK((*lens)->header().tile_size == 16);
    const int differ = count_differences(
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::cached_lens_rays(**lens, x, y, b, n, out);
        },
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::live_lens_rays(live_lens(), kSeed, x, y, b, n, out);
        });
    INFO(threads << " threads, budget " << budget);
    CHECK(differ == 0);
    const camera::CachedLensStats stats = (*lens)->stats();
    CHECK(stats.bad_chunks == 0);
    CHECK(stats.chunks_loaded >= (*lens)->header().chunk_count);
    // the LRU holds at most the budget, or the one chunk just loaded if that is larger
    CHECK(stats.resident_bytes_peak <= std::max<std::size_t>(budget, 256u * 48 * 32));
    CHECK(stats.samples_traced_live > 0);  // ranges past spp
    // at least one blocked sample is in there, and it reads as blocked
    std::vector<camera::CameraRay> corner(kSpp);
    camera::cached_lens_rays(**lens, 0, 0, 0, kSpp, corner.data());
    for (const auto& r : corner)
        if (r.weight != 0.0f) CHECK(r.d.z < 0.0f);
}

TEST_CASE("cached lens: radial cache rays are live_radial_rays, bit for bit", "[cache]") {
    const int threads = GENERATE(1, 2, 4);
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(threads));
    const camera::LiveRadialLens radial(live_lens(), kSpp, kSeed);
    auto lens = camera::open_cached_lens(radial_cache().string(), live_lens(), kSpp, kSeed,
                                         camera::SamplePlan::radial);
    REQUIRE(lens);
    const int differ = count_differences(
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::cached_lens_rays(**lens, x, y, b, n, out);
        },
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::live_radial_rays(radial, x, y, b, n, out);
        });
    CHECK(differ == 0);
    // the radial plan is not the pixel plan: same sensor points, other pupil points
    std::vector<camera::CameraRay> a(16), b(16);
    camera::cached_lens_rays(**lens, 20, 12, 0, 16, a.data());
    camera::live_lens_rays(live_lens(), kSeed, 20, 12, 0, 16, b.data());
    CHECK_FALSE(same_bits(a, b));
}

TEST_CASE("radial plan: bin width, bundle size and bins as documented", "[cache]") {
    camera::LensSetup s = small_setup();
    camera::RadialPlan plan = camera::make_radial_plan(s, 80);
    CHECK(plan.bin_width_mm == 0.002);  // pitch 0.5 mm: the 2 um cap
    CHECK(plan.bundle_size == 80);      // spp, within [64, 1024]
    // 36 x 24 mm at 8192 px across: pitch 4.39 um, a quarter of it
    s.sensor_width_mm = 36.0;
    s.sensor_height_mm = 24.0;
    s.width = 8192;
    s.height = 5461;
    plan = camera::make_radial_plan(s, 4096);
    CHECK(plan.bin_width_mm == Approx(36.0 / 8192 / 4));
    CHECK(plan.bundle_size == 1024);
    CHECK(camera::make_radial_plan(s, 8).bundle_size == 64);
    CHECK(camera::make_radial_plan(s, 256).bundle_size == 256);
}

TEST_CASE("radial plan: a bundle entry is a pure function of seed, bin and entry", "[cache]") {
    const camera::RadialPlan plan = camera::make_radial_plan(live_lens().setup, kSpp);
    std::vector<camera::CameraRay> all(plan.bundle_size), one(1), other(plan.bundle_size);
    camera::radial_bundle_entries(live_lens(), plan, kSeed, 1000, 0, static_cast<int>(all.size()),
                                  all.data());
    for (std::uint32_t j = 0; j < plan.bundle_size; j += 7) {
        camera::radial_bundle_entries(live_lens(), plan, kSeed, 1000, j, 1, one.data());
        CHECK(std::memcmp(&one[0], &all[j], sizeof(camera::CameraRay)) == 0);
    }
    camera::radial_bundle_entries(live_lens(), plan, kSeed + 1, 1000, 0,
                                  static_cast<int>(other.size()), other.data());
    CHECK_FALSE(same_bits(all, other));
    // entries start on the front element's side, heading for the object, from sensor (r_b, 0)
    for (const auto& r : all)
        if (r.weight > 0.0f) CHECK(r.d.z < 0.0f);
}

TEST_CASE("radial plan: a rotated entry is the lens's ray from the rotated sensor point",
          "[cache]") {
    // Trace each radial ray back through the lens (object -> sensor): it must land on the
    // sensor plane at radius r_b and at the azimuth of the jittered sensor point.
    const camera::LiveLens& lens = live_lens();
    const camera::LiveRadialLens radial(lens, kSpp, kSeed);
    const camera::RadialPlan& plan = radial.plan();
    int checked = 0;
    for (int y : {0, 5, 12, 23})
        for (int x : {0, 13, 20, 39}) {
            std::vector<camera::CameraRay> rays(32);
            camera::live_radial_rays(radial, x, y, 0, 32, rays.data());
            for (std::uint32_t k = 0; k < 32; ++k) {
                if (rays[k].weight == 0.0f) continue;
                const camera::RadialSample s =
                    camera::radial_sample(lens.setup, plan, kSeed, x, y, k);
                const glm::dvec3 o(rays[k].o_mm), d(rays[k].d);
                optics::LensRay<double> back{o + 10.0 * d, -d};
                const auto hit = optics::trace_to_image(lens.trace_lens, back);
                REQUIRE(hit.passed());
                const double t = (lens.sensor_z_mm - hit.ray.o.z) / hit.ray.d.z;
                const glm::dvec3 p = hit.ray.o + t * hit.ray.d;
                const double r_b = camera::radial_bin_centre_mm(plan, s.bin);
                CHECK(p.x == Approx(r_b * s.cos_phi).margin(2e-4));
                CHECK(p.y == Approx(r_b * s.sin_phi).margin(2e-4));
                ++checked;
            }
        }
    CHECK(checked > 300);
}

TEST_CASE("radial plan: its sensor points are live_lens_rays's, snapped to the bin", "[cache]") {
    // Trace live pixel-plan rays back to the sensor: the point they start from is the jittered
    // sensor point of (pixel, sample); the radial plan's sample must have that point's azimuth
    // and a bin whose centre is within half a bin width of its radius.
    const camera::LiveLens& lens = live_lens();
    const camera::RadialPlan plan = camera::make_radial_plan(lens.setup, kSpp);
    int checked = 0;
    for (int y : {1, 11, 22})
        for (int x : {3, 19, 36}) {
            std::vector<camera::CameraRay> rays(32);
            camera::live_lens_rays(lens, kSeed, x, y, 0, 32, rays.data());
            for (std::uint32_t k = 0; k < 32; ++k) {
                if (rays[k].weight == 0.0f) continue;
                const glm::dvec3 o(rays[k].o_mm), d(rays[k].d);
                const auto hit = optics::trace_to_image(lens.trace_lens, {o + 10.0 * d, -d});
                REQUIRE(hit.passed());
                const double t = (lens.sensor_z_mm - hit.ray.o.z) / hit.ray.d.z;
                const glm::dvec3 p = hit.ray.o + t * hit.ray.d;
                const double r = std::hypot(p.x, p.y);
                const camera::RadialSample s =
                    camera::radial_sample(lens.setup, plan, kSeed, x, y, k);
                CHECK(std::abs(r - camera::radial_bin_centre_mm(plan, s.bin)) <
                      0.5 * plan.bin_width_mm + 2e-4);
                CHECK(p.x == Approx(r * s.cos_phi).margin(2e-4));
                CHECK(p.y == Approx(r * s.sin_phi).margin(2e-4));
                ++checked;
            }
        }
    CHECK(checked > 200);
}

TEST_CASE("radial plan: exposure matches the pixel plan", "[cache]") {
    // mean weight = image of a uniform radiance 1: the same expectation under both plans
    const camera::LiveLens& lens = live_lens();
    const camera::LiveRadialLens radial(lens, 1024, kSeed);
    const int n = 16384;
    for (auto [x, y] : {std::pair{20, 12}, std::pair{2, 1}, std::pair{38, 20}}) {
        std::vector<camera::CameraRay> a(n), b(n);
        camera::live_radial_rays(radial, x, y, 0, n, a.data());
        camera::live_lens_rays(lens, kSeed, x, y, 0, n, b.data());
        double wa = 0.0, wb = 0.0;
        for (int i = 0; i < n; ++i) wa += a[i].weight, wb += b[i].weight;
        INFO("pixel " << x << "," << y << ": radial " << wa / n << " pixel " << wb / n);
        CHECK(wa / n == Approx(wb / n).epsilon(0.02));
    }
}

TEST_CASE("cached lens: a corrupt chunk is traced live, reported once", "[cache]") {
    const auto good = read_bytes(pixel_cache());
    const auto r = cache::CacheReader::open(pixel_cache().string());
    REQUIRE(r);
    auto bad = good;
    for (std::size_t i : {std::size_t{2}, std::size_t{7}}) {  // two chunks
        const cache::ChunkEntry& c = (*r)->chunks()[i];
        bad[c.offset + c.compressed_bytes / 3] ^= 0x20;
    }
    const fs::path p = temp_dir() / "corrupt.lbc";
    write_bytes(p, bad);
    // verified at open (small file), or only when read (a large one)
    const std::uint64_t verify_limit = GENERATE(std::uint64_t{256} << 20, std::uint64_t{0});
    std::mutex mutex;
    std::vector<std::string> problems;
    camera::CachedLensOptions options;
    options.verify_at_open_max_bytes = verify_limit;
    options.on_problem = [&](const std::string& m) {
        std::lock_guard lock(mutex);
        problems.push_back(m);
    };
    auto lens = camera::open_cached_lens(p.string(), live_lens(), kSpp, kSeed,
                                         camera::SamplePlan::pixel, options);
    REQUIRE(lens);
    const int differ = count_differences(
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::cached_lens_rays(**lens, x, y, b, n, out);
        },
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::live_lens_rays(live_lens(), kSeed, x, y, b, n, out);
        });
    CHECK(differ == 0);
    REQUIRE(problems.size() == 1);
    INFO(problems[0]);
    CHECK(problems[0].find("checksum mismatch") != std::string::npos);
    CHECK(problems[0].find("traced live") != std::string::npos);
    const auto stats = (*lens)->stats();
    CHECK(stats.bad_chunks == 2);
    CHECK(stats.chunks_traced_live >= 2);
}

TEST_CASE("cached lens: choosing the source for a render", "[cache]") {
    const fs::path dir = temp_dir() / "choose";
    fs::create_directories(dir);
    const auto plan = camera::SamplePlan::radial;

    SECTION("off") {
        const auto c =
            camera::choose_lens_cache("off", live_lens(), kSpp, kSeed, plan, {}, dir.string());
        CHECK_FALSE(c.cache);
        CHECK(c.message.empty());
        CHECK(c.summary == "off (live)");
    }
    SECTION("auto without a cache: one line with the bake command, absolute paths") {
        fs::remove_all(dir);
        fs::create_directories(dir);
        const auto c =
            camera::choose_lens_cache("auto", live_lens(), kSpp, kSeed, plan, {}, dir.string());
        CHECK_FALSE(c.cache);
        CHECK(c.summary == "none (live)");
        const auto key = cache::make_cache_key(live_lens(), kSpp, kSeed, plan);
        CHECK(c.path == (dir / cache::cache_file_name(*key)).string());
        CHECK(c.message.find('\n') == std::string::npos);
        CHECK(c.message.find(c.bake_command) != std::string::npos);
        CHECK(c.bake_command ==
              fmt::format("{}/bake cache --lens {} --width 40 --height 24 --spp 80 "
                          "--focus 2 --sensor 20x12 --seed 11 --layout radial",
                          LENSBAKE_BIN_DIR, lens_path("double-gauss-50mm.lens")));
    }
    SECTION("auto with the cache in place uses it") {
        const auto key = cache::make_cache_key(live_lens(), kSpp, kSeed, plan);
        fs::copy_file(radial_cache(), dir / cache::cache_file_name(*key),
                      fs::copy_options::overwrite_existing);
        const auto c =
            camera::choose_lens_cache("auto", live_lens(), kSpp, kSeed, plan, {}, dir.string());
        REQUIRE(c.cache);
        CHECK(c.message.empty());
        CHECK(c.summary == "radial cache " + (dir / cache::cache_file_name(*key)).string());
    }
    SECTION("a file for another camera is rejected with the reason") {
        auto other = camera::make_live_lens(small_setup(3.0));
        REQUIRE(other);
        const auto c = camera::choose_lens_cache(radial_cache().string(), *other, kSpp, kSeed, plan,
                                                 {}, dir.string());
        CHECK_FALSE(c.cache);
        CHECK(c.summary == "rejected (live)");
        CHECK(c.message.find("cache is for focus 2 m, the camera wants 3 m") != std::string::npos);
        CHECK(c.message.find("--focus 3") != std::string::npos);
        // the hint bakes to the default location, never over the user's cache for 2 m
        CHECK(c.message.find("bake cache ") != std::string::npos);
        CHECK(c.message.find("--out") == std::string::npos);
    }
    SECTION("a broken file is rejected with the reader's message") {
        const fs::path empty = dir / "empty.lbc";
        write_bytes(empty, {});
        const auto c = camera::choose_lens_cache(empty.string(), live_lens(), kSpp, kSeed, plan, {},
                                                 dir.string());
        CHECK_FALSE(c.cache);
        CHECK(c.message.find("empty file") != std::string::npos);
    }
}

TEST_CASE("cached lens: a chunk of forged records is traced live, reported once", "[cache]") {
    // every checksum right, one record wrong: as a forger or a buggy build would write it
    const camera::SamplePlan plan = GENERATE(camera::SamplePlan::pixel, camera::SamplePlan::radial);
    CAPTURE(camera::to_string(plan));
    const auto key = cache::make_cache_key(live_lens(), kSpp, kSeed, plan);
    REQUIRE(key);
    const cache::CacheHeader header =
        cache::make_header(*key, cache::RecordFilter::shuffle32, 3, live_lens().sensor_z_mm);
    const fs::path p = temp_dir() / fmt::format("forged-{}.lbc", camera::to_string(plan));
    const auto written = cache::write_cache_file(
        header,
        [&](const cache::ChunkEntry& c, void* out) {
            cache::trace_chunk_rays(live_lens(), header, c, out);
            // one chunk: tile 1's first pass, or the radial cache's first bins
            if (c.first != (plan == camera::SamplePlan::pixel ? 1u : 0u) || c.sample_begin != 0)
                return;
            // the first open ray of the chunk turns round: d.z > 0
            const std::size_t stride = header.record_bytes;
            for (std::size_t i = 0; i < c.raw_bytes / stride; ++i) {
                auto* ray =
                    reinterpret_cast<camera::CameraRay*>(static_cast<char*>(out) + i * stride);
                if (ray->weight > 0.0f) {
                    ray->d.z = -ray->d.z;
                    break;
                }
            }
        },
        p.string());
    REQUIRE(written);
    std::mutex mutex;
    std::vector<std::string> problems;
    camera::CachedLensOptions options;
    options.on_problem = [&](const std::string& m) {
        std::lock_guard lock(mutex);
        problems.push_back(m);
    };
    auto lens = camera::open_cached_lens(p.string(), live_lens(), kSpp, kSeed, plan, options);
    REQUIRE(lens);
    const camera::LiveRadialLens radial(live_lens(), kSpp, kSeed);
    const int differ = count_differences(
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            camera::cached_lens_rays(**lens, x, y, b, n, out);
        },
        [&](int x, int y, std::uint32_t b, int n, camera::CameraRay* out) {
            if (plan == camera::SamplePlan::pixel)
                camera::live_lens_rays(live_lens(), kSeed, x, y, b, n, out);
            else
                camera::live_radial_rays(radial, x, y, b, n, out);
        });
    CHECK(differ == 0);  // the forged chunk's rays are the live ones
    REQUIRE(problems.size() == 1);
    INFO(problems[0]);
    CHECK_THAT(problems[0], Catch::Matchers::Contains("direction points away from the object"));
    CHECK_THAT(problems[0], Catch::Matchers::Contains("not a ray a bake writes"));
    CHECK_THAT(problems[0], Catch::Matchers::Contains("traced live instead"));
    CHECK((*lens)->stats().bad_chunks == 1);
}
