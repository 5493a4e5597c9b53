#pragma once
// The realistic camera's rays read from a baked lens cache (common/cache): the same CameraRays,
// bit for bit, as the live source of the same sample plan (live_lens_rays for the pixel plan,
// live_radial_rays for the radial plan), because the cache stores exactly what those compute.
//
// Memory: chunks are read with pread() when first needed, checked, decompressed and kept in a
// small LRU of at most memory_budget_bytes of decompressed records (plus the chunks threads are
// using or loading at that moment: each thread keeps its last kThreadChunks chunks at hand, so
// that a render's calls for the chunk it is on take no lock), whatever the file's size. Buffers
// of evicted chunks are reused for the next loads (kPooledBuffers of them), so that streaming
// through a file does not page in fresh memory for every chunk.
// The pixel layout needs a tile's chunks of every pass while the renderer is on that tile, about
// 8 KiB * spp per thread: 16 threads at 256 spp use 32 MiB; budgets below that re-read chunks.
//
// Corruption: a file up to verify_at_open_max_bytes has every chunk's checksum verified at open;
// larger files verify each chunk when it is read. A chunk that fails (checksum, decompression,
// I/O) is traced live instead -- the writer's own function, so the rays are identical -- and the
// first failure is reported once through on_problem; stats() counts them all.
//
// Samples past the cache's spp (pixel layout) are traced live, also identical.
//
// Passes (pixel layout): before each pass the renderer says which pixels take it (plan_pass).
// Then a thread reads, per chunk it needs, the chunk's frame table and the frames of the tile's
// pixels in the pass, in one read from the first such pixel to the last, and decompresses each
// pixel's own zstd frame (format.h) when the pixel asks for it, into a per-thread buffer outside
// the LRU: a pass that samples a few pixels of a tile reads and decompresses about theirs. Chosen
// by measurement (docs/BENCHMARKS.md, "Reading pixel by pixel"): it was as fast as whole chunks
// or faster in every render measured, uniform or adaptive, and holds less memory. Callers that
// do not plan passes (bake, the benchmark tools) read whole chunks through the LRU.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <tbb/enumerable_thread_specific.h>
#include <tl/expected.hpp>

#include "common/cache/format.h"
#include "common/cache/key.h"
#include "common/cache/reader.h"
#include "common/camera/camera_ray.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"

namespace lensbake::camera {

struct CachedLensOptions {
    std::size_t memory_budget_bytes = std::size_t{16} << 20;  // decompressed chunks kept
    std::uint64_t verify_at_open_max_bytes = std::uint64_t{32} << 20;
    // Called once, with the first problem found in a chunk (from whichever thread found it).
    std::function<void(const std::string&)> on_problem;
    // The command to suggest for baking the missing cache (`render` passes "bake cache --scene
    // S" with its overrides); empty: bake_cache_command's, from the lens set-up.
    std::string bake_command;
};

struct CachedLensStats {
    std::uint64_t chunks_loaded = 0;       // read + decompressed (again after an eviction)
    std::uint64_t chunks_traced_live = 0;  // loads of bad chunks, served by live tracing
    std::uint64_t bad_chunks = 0;          // distinct chunks that failed
    std::uint64_t compressed_bytes_read = 0;
    std::uint64_t resident_bytes_peak = 0;  // decompressed bytes held by the LRU, at most
    std::uint64_t samples_traced_live = 0;  // pixel layout: samples past the cache's spp
    std::uint64_t pixels_read = 0;          // pixel layout: pixel frames read (plan_pass)
    std::uint64_t frame_tables_read = 0;    // ... and the chunk frame tables read for them
    std::uint64_t pixels_traced_live = 0;   // ... of those, in bad chunks: traced live
    std::string first_problem;
};

class CachedLens {
public:
    CachedLens(const CachedLens&) = delete;
    CachedLens& operator=(const CachedLens&) = delete;

    const cache::CacheHeader& header() const { return reader_->header(); }
    const std::string& path() const { return reader_->path(); }
    SamplePlan plan() const { return header().key.layout; }
    CachedLensStats stats() const;

    // Pixel layout, between passes (while no thread reads rays): the next pass samples the
    // pixels set in `live` (width x height, row-major, 0 / 1); from now on chunks are read pixel
    // by pixel.
    void plan_pass(const std::vector<std::uint8_t>& live);

    static constexpr int kThreadChunks = 4;   // chunks each thread keeps at hand
    static constexpr int kPooledBuffers = 8;  // buffers of evicted chunks kept for reuse

private:
    // Records of one chunk in storage that is not cleared first (the load overwrites it all).
    struct RayBuffer {
        std::unique_ptr<std::byte[]> storage;
        std::size_t capacity = 0;  // records
    };
    struct Loaded {
        RayBuffer buffer;
        std::size_t count = 0;  // records
        // the LRU clock when a thread last took it from its chunks at hand (no lock taken)
        mutable std::atomic<std::uint64_t> last_use_at_hand{0};
        CameraRay* rays() const { return reinterpret_cast<CameraRay*>(buffer.storage.get()); }
        // the radial layout's records (count of them)
        const RadialEntry* entries() const {
            return reinterpret_cast<const RadialEntry*>(buffer.storage.get());
        }
    };
    // The chunks a thread used last (most recent first), held outside the LRU's lock.
    struct AtHand {
        std::array<std::uint32_t, kThreadChunks> index;
        std::array<std::shared_ptr<const Loaded>, kThreadChunks> data;
        AtHand() { index.fill(~0u); }
    };
    struct Slot {
        std::shared_future<std::shared_ptr<const Loaded>> data;
        std::uint64_t last_use = 0;
        std::size_t bytes = 0;  // 0 while loading
    };

    // The pixel read alone last by a thread, and the frame table of its chunk.
    // A thread's chunk of one sample range, read pixel by pixel: its frames of the pass's pixels
    // are read at once, from the first to the last pixel of the tile that takes the pass
    // (PassSpan), frames in between included. A thread keeps one per sample range (a pixel that
    // takes several ranges in a pass goes through them all before the next pixel).
    struct PixelAtHand {
        std::uint32_t table_chunk = ~0u;
        std::vector<cache::PixelFrame> table;
        std::vector<std::uint8_t> span;  // the chunk's bytes [span_offset, + span.size())
        std::uint64_t span_offset = 0;
        std::uint32_t chunk = ~0u, pixel = ~0u;
        std::vector<CameraRay> rays;  // the chunk's samples of that pixel
    };
    // plan_pass: per tile, its first and last pixel (row-major in the tile) that take the pass
    struct PassSpan {
        std::uint16_t first = 0, last = 0;
    };

    CachedLens() = default;
    // Chunk `chunk`'s records of the pixel `pixel` of its tile (image pixel x, y), read alone;
    // valid until this thread's next call.
    const CameraRay* pixel_records(std::uint32_t chunk, std::uint32_t pixel, int x, int y);
    // A chunk found bad: counted and reported the first time.
    void chunk_failed(std::uint32_t index, const std::string& problem);
    // Chunk `index`, from this thread's chunks at hand, else from the LRU (loading it).
    // The reference is valid until this thread's next call.
    const std::shared_ptr<const Loaded>& chunk_at_hand(std::uint32_t index);
    std::shared_ptr<const Loaded> chunk(std::uint32_t index);
    RayBuffer take_buffer(std::size_t records);
    std::shared_ptr<const Loaded> load(std::uint32_t index);
    void report(const std::string& problem);

    std::unique_ptr<cache::CacheReader> reader_;
    const LiveLens* live_ = nullptr;
    std::vector<cache::ChunkEntry> chunks_;
    std::vector<cache::SampleRange> ranges_;  // pixel layout: each tile's chunks' sample ranges
    RadialPlan radial_;
    std::unique_ptr<std::atomic<bool>[]> bad_;
    CachedLensOptions options_;

    // Declared before everything that holds chunks, so that it outlives them: a chunk's buffer
    // goes back to the pool when its last holder lets go.
    std::mutex pool_mutex_;
    std::vector<RayBuffer> pool_;

    mutable std::mutex mutex_;
    std::unordered_map<std::uint32_t, Slot> slots_;
    std::atomic<std::uint64_t> clock_{0};  // advanced under mutex_, read without it
    std::size_t resident_bytes_ = 0;
    CachedLensStats stats_;
    std::atomic<bool> reported_{false};
    tbb::enumerable_thread_specific<AtHand> at_hand_;

    // plan_pass: per tile, the span of pixels in the planned pass (empty: no pass planned)
    std::vector<PassSpan> span_;
    tbb::enumerable_thread_specific<std::vector<PixelAtHand>> pixel_at_hand_;  // per range
    std::atomic<std::uint64_t> pixels_read_{0}, frame_tables_read_{0}, pixels_traced_live_{0},
        pixel_bytes_read_{0};

    friend tl::expected<std::unique_ptr<CachedLens>, std::string> open_cached_lens(
        const std::string&, const LiveLens&, int, std::uint64_t, SamplePlan, CachedLensOptions);
    friend void cached_lens_rays(CachedLens&, int, int, std::uint32_t, int, CameraRay*);
};

// Opens the cache at `path` for the camera `live` rendering spp samples per pixel with `seed` in
// sample plan `plan`. Errors: the reader's (reader.h), and "<path>: cache is for focus 2 m, the
// camera wants 3 m" (key.h key_mismatch) when the cache is for other rays. `live` must outlive
// the CachedLens (bad chunks and samples past spp are traced with it).
tl::expected<std::unique_ptr<CachedLens>, std::string> open_cached_lens(
    const std::string& path, const LiveLens& live, int spp, std::uint64_t seed, SamplePlan plan,
    CachedLensOptions options = {});

// Camera rays for samples [sample_begin, sample_begin + count) of pixel (x, y): equal to
// live_lens_rays / live_radial_rays. Thread-safe.
void cached_lens_rays(CachedLens& lens, int x, int y, std::uint32_t sample_begin, int count,
                      CameraRay* out);

// --- choosing the source for a render (render --cache auto|off|FILE) --------------------------

struct LensCacheChoice {
    std::unique_ptr<CachedLens> cache;  // null: trace the lens live
    std::string path;                   // the cache used or looked for; empty with "off"
    std::string message;                // print once before rendering; empty = nothing to say
    std::string bake_command;           // the command that bakes the wanted cache; empty when used
    std::string summary;                // the summary line's cache field, e.g. "radial cache
                                        // caches/x.lbc", "none (live)", "off (live)",
                                        // "rejected (live)"
};

// `cache_arg`: "auto" (look for cache_dir/<cache_file_name(key)>), "off", or a file name.
LensCacheChoice choose_lens_cache(std::string_view cache_arg, const LiveLens& live, int spp,
                                  std::uint64_t seed, SamplePlan plan,
                                  CachedLensOptions options = {},
                                  const std::string& cache_dir = cache::default_cache_dir());

// "/path/to/bake cache --lens ... --layout radial [--out FILE]": bakes the cache that `live`
// with spp / seed / plan wants; absolute paths, so that it works from any folder.
std::string bake_cache_command(const LiveLens& live, int spp, std::uint64_t seed, SamplePlan plan,
                               const std::string& out = "");

// options.bake_command (with --out FILE when `out` is given), or bake_cache_command's.
std::string suggested_bake_command(const CachedLensOptions& options, const LiveLens& live, int spp,
                                   std::uint64_t seed, SamplePlan plan,
                                   const std::string& out = "");

}  // namespace lensbake::camera
