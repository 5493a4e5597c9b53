// Bad lens cache files are each detected with their own message, never a crash; the writer
// writes to a temporary name and renames only a complete file.
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "common/cache/chunk_rays.h"
#include "common/cache/format.h"
#include "common/cache/key.h"
#include "common/cache/reader.h"
#include "common/cache/record_check.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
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
    return testing::temp_dir_named("cache-reader");
}

camera::LensSetup small_setup(double focus_m = 2.0, const char* lens = "double-gauss-50mm.lens") {
    camera::LensSetup s;
    s.lens_path = lens_path(lens);
    s.focus_m = focus_m;
    s.width = 48;
    s.height = 32;
    return s;
}

const camera::LiveLens& live_lens() {
    static const camera::LiveLens lens = *camera::make_live_lens(small_setup());
    return lens;
}

// A good small pixel cache (48 x 32 px, 20 spp: 6 tiles x 2 passes = 12 chunks), baked once.
const fs::path& good_cache() {
    static const fs::path path = [] {
        const fs::path p = temp_dir() / "good.lbc";
        const auto key = cache::make_cache_key(live_lens(), 20, 3, camera::SamplePlan::pixel);
        REQUIRE(key);
        const auto baked = cache::bake_cache(live_lens(), *key, p.string());
        REQUIRE(baked);
        return p;
    }();
    return path;
}

// The reader's error for a file made from the good cache by `edit`.
std::string open_error(const std::string& name, std::vector<std::uint8_t> bytes) {
    const fs::path p = temp_dir() / name;
    write_bytes(p, bytes);
    const auto r = cache::CacheReader::open(p.string());
    if (r) return "(opened)";
    const std::string prefix = p.string() + ": ";
    REQUIRE(r.error().rfind(prefix, 0) == 0);  // every message names the file first
    return r.error().substr(prefix.size());
}

}  // namespace

TEST_CASE("cache reader: a good cache opens and every chunk verifies", "[cache]") {
    const auto r = cache::CacheReader::open(good_cache().string());
    REQUIRE(r);
    const cache::CacheHeader& h = (*r)->header();
    CHECK(h.chunk_count == 12);
    CHECK(h.record_count == 48ull * 32 * 20);
    CHECK(h.file_bytes == fs::file_size(good_cache()));
    for (size_t i = 0; i < (*r)->chunks().size(); ++i) CHECK((*r)->verify_chunk(i));
}

TEST_CASE("cache reader: a pixel chunk is read whole or pixel by pixel, the same records",
          "[cache]") {
    const auto r = cache::CacheReader::open(good_cache().string());
    REQUIRE(r);
    const cache::CacheHeader& h = (*r)->header();
    for (const std::size_t i : {std::size_t{0}, std::size_t{5}, std::size_t{11}}) {
        const cache::ChunkEntry& c = (*r)->chunks()[i];
        CAPTURE(i);
        std::vector<camera::CameraRay> whole(c.raw_bytes / sizeof(camera::CameraRay));
        REQUIRE((*r)->read_chunk(i, whole.data()));
        const auto table = (*r)->read_frame_table(i);
        REQUIRE(table);
        REQUIRE(table->size() == cache::chunk_pixels(h, c));
        CHECK(table->size() == 16u * 16u);  // 48 x 32 px: whole tiles
        const std::size_t samples = c.sample_end - c.sample_begin;
        std::vector<camera::CameraRay> one(samples);
        for (std::size_t p = 0; p < table->size(); ++p) {
            REQUIRE((*r)->read_pixel(i, *table, p, one.data()));
            REQUIRE(std::memcmp(one.data(), whole.data() + p * samples,
                                samples * sizeof(camera::CameraRay)) == 0);
        }
        // the live tracer's rays for the tile's last pixel, samples of the chunk
        const cache::TileRect rect = cache::tile_rect(h, c.first);
        std::vector<camera::CameraRay> live(samples);
        camera::live_lens_rays(live_lens(), 3, rect.x1 - 1, rect.y1 - 1, c.sample_begin,
                               static_cast<int>(samples), live.data());
        CHECK(std::memcmp(live.data(), one.data(), samples * sizeof(camera::CameraRay)) == 0);
    }
}

TEST_CASE("cache reader: a pixel read checks its frame and the frame table", "[cache]") {
    const std::vector<std::uint8_t> good = read_bytes(good_cache());
    const auto r = cache::CacheReader::open(good_cache().string());
    REQUIRE(r);
    const cache::ChunkEntry c = (*r)->chunks()[5];
    const auto table = (*r)->read_frame_table(5);
    REQUIRE(table);
    std::vector<camera::CameraRay> rays(c.sample_end - c.sample_begin);
    {
        // a flipped byte in pixel 7's frame: that pixel fails, its neighbours read
        auto bytes = good;
        bytes[c.offset + (*table)[7].offset + (*table)[7].bytes / 2] ^= 0x20;
        const fs::path p = temp_dir() / "frame-flip.lbc";
        write_bytes(p, bytes);
        const auto bad = cache::CacheReader::open(p.string());
        REQUIRE(bad);
        const auto t = (*bad)->read_frame_table(5);
        REQUIRE(t);
        CHECK((*bad)->read_pixel(5, *t, 6, rays.data()));
        CHECK((*bad)->read_pixel(5, *t, 8, rays.data()));
        const auto read = (*bad)->read_pixel(5, *t, 7, rays.data());
        REQUIRE_FALSE(read);
        CHECK(read.error() ==
              fmt::format("{}: chunk 5 (tile 2, samples 16-20): checksum mismatch: the chunk is "
                          "corrupt",
                          p.string()));
        CHECK_FALSE((*bad)->verify_chunk(5));  // the whole chunk's check finds it too
    }
    {
        // a flipped byte in the table: the table's checksum (in the index) fails
        auto bytes = good;
        bytes[c.offset + 3 * cache::kFrameEntryBytes + 1] ^= 0x01;
        const fs::path p = temp_dir() / "table-flip.lbc";
        write_bytes(p, bytes);
        const auto bad = cache::CacheReader::open(p.string());
        REQUIRE(bad);
        const auto t = (*bad)->read_frame_table(5);
        REQUIRE_FALSE(t);
        CHECK(
            t.error().ends_with("chunk 5 (tile 2, samples 16-20): checksum mismatch: the chunk "
                                "is corrupt"));
    }
    {
        // a table that passes its checksum but does not fit its chunk (a forged file): frames
        // 2 and 3 swapped in the table, the index's checksum of the table recomputed
        std::vector<cache::PixelFrame> forged = *table;
        std::swap(forged[2], forged[3]);
        auto bytes = good;
        cache::encode_frame_table(forged, bytes.data() + c.offset);
        const std::uint64_t sum = cache::checksum(std::span<const std::uint8_t>(
            bytes.data() + c.offset, forged.size() * cache::kFrameEntryBytes));
        std::vector<cache::ChunkEntry> index = (*r)->chunks();
        index[5].checksum = sum;
        const std::vector<std::uint8_t> encoded = cache::encode_index(index);
        std::copy(encoded.begin(), encoded.end(), bytes.begin() + cache::kHeaderBytes);
        cache::CacheHeader h = (*r)->header();
        h.index_checksum = cache::checksum(encoded);
        const std::vector<std::uint8_t> head = cache::encode_header(h);
        std::copy(head.begin(), head.end(), bytes.begin());
        const fs::path p = temp_dir() / "table-forged.lbc";
        write_bytes(p, bytes);
        const auto bad = cache::CacheReader::open(p.string());
        REQUIRE(bad);
        const auto t = (*bad)->read_frame_table(5);
        REQUIRE_FALSE(t);
        CHECK(t.error() == fmt::format("{}: chunk 5 (tile 2, samples 16-20): inconsistent frame "
                                       "table: pixel 2's frame is not where it belongs",
                                       p.string()));
        CHECK((*bad)->verify_chunk(5).error() == t.error());
    }
}

TEST_CASE("cache reader: each kind of bad file has its own message", "[cache]") {
    const std::vector<std::uint8_t> good = read_bytes(good_cache());
    REQUIRE(good.size() > 2000);
    const auto r = cache::CacheReader::open(good_cache().string());
    REQUIRE(r);
    const cache::ChunkEntry chunk5 = (*r)->chunks()[5];

    std::vector<std::string> messages;
    const auto expect = [&](const std::string& name, std::vector<std::uint8_t> bytes,
                            const std::string& start) {
        const std::string message = open_error(name, std::move(bytes));
        INFO(name << ": " << message);
        CHECK(message.rfind(start, 0) == 0);
        messages.push_back(message);
    };

    expect("empty.lbc", {}, "empty file (0 bytes)");
    {
        const std::string text = "# lensbake native lens file\nsurface 1 2 3\n";
        expect("text.lbc", std::vector<std::uint8_t>(text.begin(), text.end()),
               "not a lens cache (it does not start with the LBCACHE magic)");
    }
    expect("magic-only.lbc", std::vector<std::uint8_t>(good.begin(), good.begin() + 5),
           "truncated: the file ends inside the header (5 of 512 bytes)");
    expect("header-cut.lbc", std::vector<std::uint8_t>(good.begin(), good.begin() + 300),
           "truncated: the file ends inside the header (300 of 512 bytes)");
    {
        auto cut = std::vector<std::uint8_t>(good.begin(), good.end() - 100);
        expect("cut.lbc", cut,
               fmt::format("truncated: {} of {} bytes", good.size() - 100, good.size()));
    }
    {
        auto longer = good;
        longer.insert(longer.end(), 7, 0);
        expect("longer.lbc", longer, "7 bytes after the end of the cache");
    }
    {
        auto v2 = good;
        v2[8] = static_cast<std::uint8_t>(cache::kCacheFormatVersion + 1);  // a later format
        expect("version.lbc", v2,
               fmt::format("format version {}, this build reads version {}",
                           cache::kCacheFormatVersion + 1, cache::kCacheFormatVersion));
    }
    {
        auto flipped = good;
        flipped[144 + 3] ^= 0x10;  // a byte of focus_m
        expect("header-flip.lbc", flipped, "header checksum mismatch: the header is corrupt");
    }
    {
        auto flipped = good;
        flipped[504] ^= 0x01;  // the stored checksum itself: the same kind, the same message
        CHECK(open_error("header-sum-flip.lbc", flipped) ==
              "header checksum mismatch: the header is corrupt");
    }
    {
        auto flipped = good;
        flipped[cache::kHeaderBytes + 5 * cache::kIndexEntryBytes + 1] ^= 0x40;  // chunk 5's offset
        expect("index-flip.lbc", flipped, "chunk index checksum mismatch: the index is corrupt");
    }
    {
        // a flipped chunk byte passes open (chunks are verified when read) ...
        auto flipped = good;
        flipped[chunk5.offset + chunk5.compressed_bytes / 2] ^= 0x08;
        const fs::path p = temp_dir() / "chunk-flip.lbc";
        write_bytes(p, flipped);
        const auto bad = cache::CacheReader::open(p.string());
        REQUIRE(bad);
        for (size_t i = 0; i < (*bad)->chunks().size(); ++i)
            if (i != 5) CHECK((*bad)->verify_chunk(i));
        // ... and fails its checksum, with where it is
        const auto verified = (*bad)->verify_chunk(5);
        REQUIRE_FALSE(verified);
        CHECK(verified.error() ==
              fmt::format("{}: chunk 5 (tile 2, samples 16-20): checksum mismatch: the chunk is "
                          "corrupt",
                          p.string()));
        std::vector<camera::CameraRay> rays(chunk5.raw_bytes / 32);
        const auto read = (*bad)->read_chunk(5, rays.data());
        REQUIRE_FALSE(read);
        CHECK(read.error() == verified.error());
        messages.push_back(read.error().substr(p.string().size() + 2));
    }

    // no two cases share a message
    const std::set<std::string> distinct(messages.begin(), messages.end());
    CHECK(distinct.size() == messages.size());
}

TEST_CASE("cache reader: a file that cannot be opened says so", "[cache]") {
    const auto r = cache::CacheReader::open((temp_dir() / "no-such.lbc").string());
    REQUIRE_FALSE(r);
    CHECK(r.error().find("cannot open the lens cache: No such file or directory") !=
          std::string::npos);
}

TEST_CASE("cache reader: a cache for another lens or focus is a key mismatch", "[cache]") {
    const auto r = cache::CacheReader::open(good_cache().string());
    REQUIRE(r);
    const cache::CacheKey& k = (*r)->header().key;
    {
        auto other = camera::make_live_lens(small_setup(3.0));
        REQUIRE(other);
        const auto w = cache::make_cache_key(*other, 20, 3, camera::SamplePlan::pixel);
        REQUIRE(w);
        const auto why = cache::key_mismatch(k, *w);
        REQUIRE(why);
        CHECK(*why == "cache is for focus 2 m, the camera wants 3 m");
    }
    {
        auto other = camera::make_live_lens(small_setup(2.0, "double-gauss-100mm.lens"));
        REQUIRE(other);
        const auto w = cache::make_cache_key(*other, 20, 3, camera::SamplePlan::pixel);
        REQUIRE(w);
        const auto why = cache::key_mismatch(k, *w);
        REQUIRE(why);
        CHECK(*why ==
              "cache is for lens double-gauss-50mm, the camera wants lens double-gauss-100mm");
    }
    {
        const auto w = cache::make_cache_key(live_lens(), 20, 4, camera::SamplePlan::pixel);
        REQUIRE(w);
        CHECK(*cache::key_mismatch(k, *w) == "cache is for seed 3, the camera wants 4");
        const auto same = cache::make_cache_key(live_lens(), 20, 3, camera::SamplePlan::pixel);
        CHECK_FALSE(cache::key_mismatch(k, *same));
    }
}

TEST_CASE("cache writer: writes to <path>.tmp-<pid>, renames only when complete", "[cache]") {
    const fs::path path = temp_dir() / "renamed.lbc";
    const std::string temp = cache::temp_path_for(path.string());
    CHECK(temp == path.string() + ".tmp-" + std::to_string(::getpid()));
    fs::remove(path);
    const auto key = cache::make_cache_key(live_lens(), 20, 3, camera::SamplePlan::pixel);
    REQUIRE(key);
    // leftovers: of a killed bake (no such process: removed) and of a running one (pid 1: kept)
    const fs::path stale = path.string() + ".tmp-999999999";
    const fs::path running = path.string() + ".tmp-1";
    write_bytes(stale, {1, 2, 3});
    write_bytes(running, {1, 2, 3});

    // while baking: no file at the path; the temporary one does not read as a cache
    int calls = 0;
    std::string mid_bake_error;
    cache::BakeOptions options;
    options.on_progress = [&](std::uint64_t done, std::uint64_t total) {
        ++calls;
        CHECK(total == 12);
        CHECK_FALSE(fs::exists(path));
        CHECK(fs::exists(temp));
        if (done == 6) {
            const auto r = cache::CacheReader::open(temp);
            CHECK_FALSE(r);
            if (!r) mid_bake_error = r.error();
        }
        return true;
    };
    const auto baked = cache::bake_cache(live_lens(), *key, path.string(), options);
    REQUIRE(baked);
    CHECK(calls == 12);
    CHECK(mid_bake_error.find("not a lens cache") != std::string::npos);
    CHECK(fs::exists(path));
    CHECK_FALSE(fs::exists(temp));
    CHECK_FALSE(fs::exists(stale));
    CHECK(fs::exists(running));
    fs::remove(running);
    CHECK(baked->file_bytes == fs::file_size(path));
    // the same content as any other bake of this key: the file is deterministic
    CHECK(read_bytes(path) == read_bytes(good_cache()));

    // a bake that stops half way (cancelled here; killed is the same minus the clean-up) leaves
    // the older cache at the path untouched and no temporary file behind
    const auto before = read_bytes(path);
    auto other = cache::make_cache_key(live_lens(), 20, 9, camera::SamplePlan::pixel);
    REQUIRE(other);
    cache::BakeOptions cancel;
    cancel.on_progress = [](std::uint64_t done, std::uint64_t) { return done < 4; };
    const auto cancelled = cache::bake_cache(live_lens(), *other, path.string(), cancel);
    REQUIRE_FALSE(cancelled);
    CHECK(cancelled.error() == "cancelled");
    CHECK_FALSE(fs::exists(temp));
    CHECK(read_bytes(path) == before);
    const auto still = cache::CacheReader::open(path.string());
    REQUIRE(still);
    CHECK((*still)->header().key.seed == 3);
}

TEST_CASE("cache writer: an unwritable place is an error, not a crash", "[cache]") {
    const auto key = cache::make_cache_key(live_lens(), 20, 3, camera::SamplePlan::pixel);
    REQUIRE(key);
    const auto baked =
        cache::bake_cache(live_lens(), *key, (temp_dir() / "no-such-dir" / "x.lbc").string());
    REQUIRE_FALSE(baked);
    CHECK(baked.error().find("cannot create") != std::string::npos);
}

TEST_CASE("cache writer: never replaces what is not a regular file", "[cache]") {
    // a directory and a FIFO stand in for devices such as /dev/null: the bake's final rename
    // would replace them
    const auto key = cache::make_cache_key(live_lens(), 20, 3, camera::SamplePlan::pixel);
    REQUIRE(key);
    const fs::path dir = temp_dir() / "a-directory.lbc";
    const fs::path fifo = temp_dir() / "a-fifo.lbc";
    fs::create_directories(dir);
    fs::remove(fifo);
    REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
    for (const fs::path& target : {dir, fifo}) {
        const auto baked = cache::bake_cache(live_lens(), *key, target.string());
        CAPTURE(target.string());
        REQUIRE_FALSE(baked);
        CHECK(baked.error().find("not a regular file") != std::string::npos);
    }
    CHECK(fs::is_directory(dir));
    CHECK(fs::is_fifo(fifo));
}

namespace {

// A pixel cache like good_cache() whose chunk 5 (tile 2, samples 16-20) has `edit` applied to
// its record `record` before it is compressed: every checksum is right, the record is not.
fs::path forged_cache(const std::string& name, std::size_t record,
                      const std::function<void(camera::CameraRay&)>& edit) {
    const fs::path p = temp_dir() / name;
    const auto key = cache::make_cache_key(live_lens(), 20, 3, camera::SamplePlan::pixel);
    REQUIRE(key);
    const cache::CacheHeader header =
        cache::make_header(*key, cache::RecordFilter::shuffle32, 3, live_lens().sensor_z_mm);
    const auto written = cache::write_cache_file(
        header,
        [&](const cache::ChunkEntry& c, void* out) {
            cache::trace_chunk_rays(live_lens(), header, c, out);
            if (c.first == 2 && c.sample_begin == 16)
                edit(static_cast<camera::CameraRay*>(out)[record]);
        },
        p.string());
    REQUIRE(written);
    return p;
}

// The first record of chunk 5 that the lens lets through.
std::size_t open_record() {
    const auto r = cache::CacheReader::open(good_cache().string());
    REQUIRE(r);
    std::vector<camera::CameraRay> rays((*r)->chunks()[5].raw_bytes / sizeof(camera::CameraRay));
    REQUIRE((*r)->read_chunk(5, rays.data()));
    for (std::size_t i = 0; i < rays.size(); ++i)
        if (rays[i].weight > 0.0f) return i;
    FAIL("chunk 5 has no open ray");
    return 0;
}

void set_header_checksum(std::vector<std::uint8_t>& bytes) {
    const std::span<const std::uint8_t, cache::kHeaderBytes> head(bytes.data(),
                                                                  cache::kHeaderBytes);
    const std::uint64_t sum = cache::computed_header_checksum(head);
    for (int i = 0; i < 8; ++i) bytes[504 + i] = static_cast<std::uint8_t>(sum >> (8 * i));
}

}  // namespace

TEST_CASE("cache reader: records a bake never writes are rejected though their checksums pass",
          "[cache]") {
    using Edit = void (*)(camera::CameraRay&);
    struct Case {
        const char* name;
        Edit edit;
        const char* why;
    };
    const Case c = GENERATE(
        Case{"origin-nan",
             [](camera::CameraRay& r) { r.o_mm.y = std::numeric_limits<float>::quiet_NaN(); },
             "origin y = nan mm is not a finite coordinate on a lens"},
        Case{"origin-inf", [](camera::CameraRay& r) { r.o_mm.x = INFINITY; },
             "origin x = inf mm is not a finite coordinate"},
        Case{"origin-far", [](camera::CameraRay& r) { r.o_mm.z = -1e7f; },
             "origin z = -1e7 mm is not a finite coordinate on a lens (|x| <= 1e6)"},
        Case{"direction-nan",
             [](camera::CameraRay& r) { r.d.x = std::numeric_limits<float>::quiet_NaN(); },
             "direction (nan, "},
        Case{"direction-long", [](camera::CameraRay& r) { r.d *= 2.0f; },
             "direction is not unit length (|d|^2 = "},
        Case{"direction-back", [](camera::CameraRay& r) { r.d.z = -r.d.z; },
             "direction points away from the object (d.z = "},
        Case{"weight-inf", [](camera::CameraRay& r) { r.weight = INFINITY; },
             "weight inf is not in (0, 1e6]"},
        Case{"weight-negative", [](camera::CameraRay& r) { r.weight = -1.0f; },
             "weight -1 is not in (0, 1e6]"},
        Case{"blocked-garbage", [](camera::CameraRay& r) { r.weight = 0.0f; },
             "a blocked ray (weight 0) whose other fields are not 0"},
        Case{"wavelength", [](camera::CameraRay& r) { r.wavelength_nm = 550.0f; },
             "wavelength 550 nm in an RGB cache (must be 0)"});
    CAPTURE(c.name);
    const std::size_t record = open_record();
    const fs::path p = forged_cache(std::string("forged-") + c.name + ".lbc", record, c.edit);
    const auto r = cache::CacheReader::open(p.string());
    REQUIRE(r);  // the header and index are sound
    std::vector<camera::CameraRay> rays((*r)->chunks()[5].raw_bytes / sizeof(camera::CameraRay));
    CHECK((*r)->verify_chunk(5));  // so is the checksum
    const auto read = (*r)->read_chunk(5, rays.data());
    REQUIRE_FALSE(read);
    CHECK_THAT(read.error(),
               Catch::Matchers::StartsWith(fmt::format(
                   "{}: chunk 5 (tile 2, samples 16-20): record {}: ", p.string(), record)));
    CHECK_THAT(read.error(), Catch::Matchers::Contains(c.why));
    CHECK_THAT(read.error(), Catch::Matchers::EndsWith("not a ray a bake writes"));
    for (std::size_t i : {std::size_t{0}, std::size_t{4}, std::size_t{11}}) {  // the others read
        std::vector<camera::CameraRay> other((*r)->chunks()[i].raw_bytes /
                                             sizeof(camera::CameraRay));
        CHECK((*r)->read_chunk(i, other.data()));
    }
}

TEST_CASE("cache reader: a spectral cache's records carry integer wavelengths", "[cache]") {
    camera::CameraRay ray{{0, 0, 0}, {0, 0, -1}, 1.0f, 550.0f};
    CHECK_FALSE(cache::ray_problem(ray, true));
    ray.wavelength_nm = 550.5f;
    CHECK(*cache::ray_problem(ray, true) ==
          "wavelength 550.5 nm is not an integer in [360, 830] nm");
    ray.wavelength_nm = 900.0f;
    CHECK(cache::ray_problem(ray, true));
    ray.wavelength_nm = 0.0f;
    CHECK(cache::ray_problem(ray, true));
    CHECK_FALSE(cache::ray_problem(ray, false));
    CHECK_FALSE(cache::ray_problem(camera::CameraRay{}, false));  // blocked: all zero
}

TEST_CASE("cache reader: header fields outside the key are checked too", "[cache]") {
    struct Case {
        const char* name;
        std::size_t offset;
        std::vector<std::uint8_t> bytes;
        const char* error;
    };
    const Case c = GENERATE(
        Case{"header-bytes", 12, {0, 4, 0, 0}, "inconsistent header: header_bytes 1024"},
        Case{"reserved-164", 164, {1}, "inconsistent header: reserved fields are not 0"},
        Case{"reserved-212", 213, {7}, "inconsistent header: reserved fields are not 0"},
        Case{"reserved-400", 400, {0xff}, "inconsistent header: reserved fields are not 0"},
        Case{"name-padding", 56 + 62, {'x'}, "inconsistent header: the lens name is not NUL"},
        Case{"codec-level", 36, {0xe8, 0x03, 0, 0}, "inconsistent header: zstd level 1000 out"},
        Case{"tile-size", 192, {8, 0, 0, 0}, "inconsistent header: the chunking (tile_size"},
        Case{"pass-growth", 200, {2, 0, 0, 0}, "inconsistent header: the chunking"},
        Case{"max-chunk", 204, {0, 2, 0, 0}, "inconsistent header: the chunking"},
        Case{"bins-per-chunk", 208, {1, 0, 0, 0}, "inconsistent header: the chunking"},
        Case{
            "record-count", 224, {1, 0, 0, 0}, "inconsistent header: 1 records, the key has 30720"},
        Case{"sensor-z",
             216,
             {0, 0, 0, 0, 0, 0, 0xf8, 0x7f},
             "inconsistent header: a length or "
             "angle is not a finite number"});
    CAPTURE(c.name);
    auto bytes = read_bytes(good_cache());
    std::copy(c.bytes.begin(), c.bytes.end(),
              bytes.begin() + static_cast<std::ptrdiff_t>(c.offset));
    set_header_checksum(bytes);  // a forger's checksum is right
    CHECK_THAT(open_error(std::string("field-") + c.name + ".lbc", bytes),
               Catch::Matchers::StartsWith(c.error));
}

TEST_CASE("bake info: a lens name from the file reaches the terminal escaped", "[cache]") {
    auto bytes = read_bytes(good_cache());
    const char name[] = "\x1b]0;owned\x07\x1b[2Jlens";
    std::fill(bytes.begin() + 56, bytes.begin() + 120, std::uint8_t{0});
    std::copy(std::begin(name), std::end(name) - 1, bytes.begin() + 56);
    set_header_checksum(bytes);
    const fs::path p = temp_dir() / "escape-name.lbc";
    write_bytes(p, bytes);
    const std::string cmd = fmt::format("{}/bake info {} 2>&1", LENSBAKE_BIN_DIR, p.string());
    std::string out;
    if (FILE* pipe = ::popen(cmd.c_str(), "r")) {
        char buffer[4096];
        std::size_t n;
        while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
        ::pclose(pipe);
    }
    INFO(out);
    CHECK_THAT(out, Catch::Matchers::Contains(
                        fmt::format("{:<20} {}", "lens", "\\x1b]0;owned\\x07\\x1b[2Jlens (")));
    CHECK(out.find('\x1b') == std::string::npos);
    CHECK(out.find('\x07') == std::string::npos);
}
