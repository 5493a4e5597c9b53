#pragma once
// Baking a lens cache: the chunks of the format (format.h) are traced and compressed in parallel
// (TBB) and written in index order to <path>.tmp-<pid>; the index and then the header (its
// file_bytes and checksums) are written last, the file is flushed to disk and renamed to <path>.
// A bake that is killed or fails leaves no file at <path> (an older cache there stays until the
// rename replaces it), and its temporary file's header is still all zeros, so that nothing
// mistakes it for a cache ("not a lens cache"); the next bake of the same path removes such
// leftovers of processes that no longer run. Memory: at most 2 chunks per thread in flight.

#include <cstdint>
#include <functional>
#include <string>

#include <tl/expected.hpp>

#include "common/cache/format.h"
#include "common/cache/key.h"
#include "common/camera/camera_ray.h"
#include "common/camera/live_lens.h"

namespace lensbake::cache {

// zstd level 1: with one frame per pixel (format 3) it bakes the 1080p 16-spp fig12 cache in
// 7.65 s against level 3's 9.04 s, 0.35 % larger (docs/BENCHMARKS.md, "Reading pixel by
// pixel"); levels 1 / 3 / 9 gave about the same size in format 2 too ("Lens cache").
inline constexpr int kDefaultZstdLevel = 1;

struct BakeOptions {
    int zstd_level = kDefaultZstdLevel;
    RecordFilter filter = RecordFilter::shuffle32;
    // Called from one thread at a time after each chunk is written; returning false cancels the
    // bake (the temporary file is removed and bake_cache returns an error).
    std::function<bool(std::uint64_t chunks_done, std::uint64_t chunks_total)> on_progress;
};

struct BakeResult {
    std::string path;
    CacheHeader header;           // as written
    std::uint64_t raw_bytes = 0;  // records * record bytes
    std::uint64_t file_bytes = 0;
    double seconds = 0.0;  // tracing + compression + writing
};

// Bakes the cache of `key` (made by make_cache_key from `lens`) to `path`.
tl::expected<BakeResult, std::string> bake_cache(const camera::LiveLens& lens, const CacheKey& key,
                                                 const std::string& path,
                                                 const BakeOptions& options = {});

// The writer underneath: `header` from make_header, `produce(chunk, out)` fills a chunk's records
// (chunk.raw_bytes bytes: camera::CameraRay records, or camera::RadialEntry in the radial layout).
using ChunkProducer = std::function<void(const ChunkEntry& chunk, void* out)>;
tl::expected<BakeResult, std::string> write_cache_file(CacheHeader header,
                                                       const ChunkProducer& produce,
                                                       const std::string& path,
                                                       const BakeOptions& options = {});

// "<path>.tmp-<pid>": where a bake writes before the rename.
std::string temp_path_for(const std::string& path);

}  // namespace lensbake::cache
