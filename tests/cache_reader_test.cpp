// Bad lens cache files are each detected with their own message, never a crash; the writer
// writes to a temporary name and renames only a complete file.
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "tests/test_helpers.h"
#include "common/cache/format.h"
#include "common/cache/key.h"
#include "common/cache/reader.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"

using namespace lensbake;
namespace fs = std::filesystem;

namespace {

std::string lens_path(const char* name) {
    return std::string(LENSBAKE_SOURCE_DIR) + "/lenses/" + name;
}

fs::path temp_dir() { return testing::temp_dir_named("cache-reader"); }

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

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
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
