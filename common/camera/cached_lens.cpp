#include "common/camera/cached_lens.h"

#include <algorithm>
#include <cassert>
#include <filesystem>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "common/cache/chunk_rays.h"
#include "common/config/cli.h"
#include "common/config/search_path.h"

namespace lensbake::camera {

namespace {

std::string absolute_path(const std::string& path) {
    std::error_code ec;
    const std::filesystem::path absolute = std::filesystem::absolute(path, ec);
    return ec ? path : absolute.lexically_normal().string();
}

}  // namespace

CachedLensStats CachedLens::stats() const {
    std::lock_guard lock(mutex_);
    CachedLensStats s = stats_;
    s.pixels_read = pixels_read_.load();
    s.frame_tables_read = frame_tables_read_.load();
    s.pixels_traced_live = pixels_traced_live_.load();
    s.compressed_bytes_read += pixel_bytes_read_.load();
    return s;
}

void CachedLens::chunk_failed(std::uint32_t index, const std::string& problem) {
    if (bad_[index].exchange(true)) return;
    {
        std::lock_guard lock(mutex_);
        ++stats_.bad_chunks;
    }
    report(fmt::format("{}; its rays are traced live instead (identical)", problem));
}

void CachedLens::plan_pass(const std::vector<std::uint8_t>& live) {
    const cache::CacheHeader& h = header();
    if (h.key.layout != SamplePlan::pixel) return;
    assert(live.size() == std::size_t{h.key.width} * h.key.height);
    const std::uint32_t t = h.tile_size, tiles_x = (h.key.width + t - 1) / t;
    std::vector<PassSpan> span(cache::tile_count(h));
    std::vector<std::uint8_t> seen(span.size(), 0);
    for (std::uint32_t y = 0; y < h.key.height; ++y)
        for (std::uint32_t x = 0; x < h.key.width; ++x) {
            if (!live[std::size_t{y} * h.key.width + x]) continue;
            const std::uint32_t tile = (y / t) * tiles_x + x / t;
            const cache::TileRect r = cache::tile_rect(h, tile);
            const auto p = static_cast<std::uint16_t>((y - static_cast<std::uint32_t>(r.y0)) *
                                                          static_cast<std::uint32_t>(r.x1 - r.x0) +
                                                      (x - static_cast<std::uint32_t>(r.x0)));
            if (!seen[tile]) span[tile].first = p, seen[tile] = 1;
            span[tile].last = p;  // pixels come in row-major order: the last one seen
        }
    span_ = std::move(span);
}

const CameraRay* CachedLens::pixel_records(std::uint32_t chunk, std::uint32_t pixel, int x, int y) {
    std::vector<PixelAtHand>& slots = pixel_at_hand_.local();
    if (slots.size() < ranges_.size()) slots.resize(ranges_.size());
    PixelAtHand& h = slots[chunk % ranges_.size()];  // chunk = tile * ranges + range
    if (h.chunk == chunk && h.pixel == pixel) return h.rays.data();
    const cache::ChunkEntry& c = chunks_[chunk];
    const std::uint32_t samples = c.sample_end - c.sample_begin;
    if (h.rays.size() < samples) h.rays.resize(samples);
    h.chunk = chunk;
    h.pixel = pixel;
    bool live = bad_[chunk].load();
    if (!live && h.table_chunk != chunk) {
        // the table, then the frames of the tile's pixels in the pass: one read for them all
        auto table = reader_->read_frame_table(chunk);
        h.table_chunk = ~0u;
        if (table) {
            h.table = std::move(*table);
            ++frame_tables_read_;
            const PassSpan span = span_[c.first];
            const cache::PixelFrame& a = h.table[std::min<std::size_t>(span.first, pixel)];
            const cache::PixelFrame& b = h.table[std::max<std::size_t>(span.last, pixel)];
            h.span_offset = a.offset;
            h.span.resize(std::size_t{b.offset} + b.bytes - a.offset);
            if (auto ok =
                    reader_->read_chunk_bytes(chunk, h.span_offset, h.span.size(), h.span.data());
                ok) {
                h.table_chunk = chunk;
                pixel_bytes_read_ += h.span.size();
            } else {
                chunk_failed(chunk, ok.error());
                live = true;
            }
        } else {
            chunk_failed(chunk, table.error());
            live = true;
        }
    }
    if (!live) {
        const cache::PixelFrame& f = h.table[pixel];
        const bool in_span = f.offset >= h.span_offset &&
                             std::uint64_t{f.offset} + f.bytes <= h.span_offset + h.span.size();
        auto ok = in_span ? reader_->decode_pixel(chunk, h.table, pixel,
                                                  h.span.data() + (f.offset - h.span_offset),
                                                  h.rays.data())
                          : reader_->read_pixel(chunk, h.table, pixel, h.rays.data());
        if (ok) {
            ++pixels_read_;
            if (!in_span) pixel_bytes_read_ += f.bytes;
        } else {
            chunk_failed(chunk, ok.error());
            live = true;
        }
    }
    if (live) {  // the writer's own function: the same rays
        live_lens_rays(*live_, header().key.seed, x, y, c.sample_begin, static_cast<int>(samples),
                       h.rays.data());
        ++pixels_traced_live_;
    }
    return h.rays.data();
}

void CachedLens::report(const std::string& problem) {
    {
        std::lock_guard lock(mutex_);
        if (stats_.first_problem.empty()) stats_.first_problem = problem;
    }
    if (!reported_.exchange(true) && options_.on_problem) options_.on_problem(problem);
}

CachedLens::RayBuffer CachedLens::take_buffer(std::size_t records) {
    {
        std::lock_guard lock(pool_mutex_);
        auto best = pool_.end();  // the smallest that is large enough
        for (auto it = pool_.begin(); it != pool_.end(); ++it)
            if (it->capacity >= records && (best == pool_.end() || it->capacity < best->capacity))
                best = it;
        if (best != pool_.end()) {
            RayBuffer buffer = std::move(*best);
            pool_.erase(best);
            return buffer;
        }
    }
    static_assert(alignof(CameraRay) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__);
    return RayBuffer{std::unique_ptr<std::byte[]>(new std::byte[records * sizeof(CameraRay)]),
                     records};
}

std::shared_ptr<const CachedLens::Loaded> CachedLens::load(std::uint32_t index) {
    // The buffer returns to the pool when the last holder (the LRU, a thread's chunks at hand)
    // lets go of the chunk; the pool keeps the largest buffers, a small one cannot serve a
    // large chunk.
    std::shared_ptr<Loaded> loaded(new Loaded, [this](Loaded* done) {
        {
            std::lock_guard lock(pool_mutex_);
            if (pool_.size() < kPooledBuffers) {
                pool_.push_back(std::move(done->buffer));
            } else {
                const auto smallest = std::min_element(
                    pool_.begin(), pool_.end(),
                    [](const RayBuffer& a, const RayBuffer& b) { return a.capacity < b.capacity; });
                if (smallest->capacity < done->buffer.capacity) *smallest = std::move(done->buffer);
            }
        }
        delete done;
    });
    const cache::ChunkEntry& c = chunks_[index];
    // records of the layout (radial: RadialEntry, 40 bytes) in a buffer of whole CameraRays
    loaded->count = c.raw_bytes / reader_->header().record_bytes;
    loaded->buffer = take_buffer((c.raw_bytes + sizeof(CameraRay) - 1) / sizeof(CameraRay));
    bool live = bad_[index].load();
    if (!live) {
        const auto ok = reader_->read_chunk(index, loaded->rays());
        if (!ok) {
            chunk_failed(index, ok.error());
            live = true;
        }
    }
    {
        std::lock_guard lock(mutex_);
        if (live)
            ++stats_.chunks_traced_live;
        else
            ++stats_.chunks_loaded, stats_.compressed_bytes_read += c.compressed_bytes;
    }
    if (live) cache::trace_chunk_rays(*live_, reader_->header(), c, loaded->rays());
    return loaded;
}

const std::shared_ptr<const CachedLens::Loaded>& CachedLens::chunk_at_hand(std::uint32_t index) {
    AtHand& h = at_hand_.local();
    int k = 0;
    while (k < kThreadChunks && h.index[static_cast<size_t>(k)] != index) ++k;
    if (k == kThreadChunks) {  // not at hand: from the LRU, in place of the oldest
        k = kThreadChunks - 1;
        h.data[static_cast<size_t>(k)] = chunk(index);
        h.index[static_cast<size_t>(k)] = index;
    }
    // a chunk in use stays recent for the LRU too
    h.data[static_cast<size_t>(k)]->last_use_at_hand.store(clock_.load(std::memory_order_relaxed),
                                                           std::memory_order_relaxed);
    // most recent first
    std::rotate(h.index.begin(), h.index.begin() + k, h.index.begin() + k + 1);
    std::rotate(h.data.begin(), h.data.begin() + k, h.data.begin() + k + 1);
    return h.data[0];
}

std::shared_ptr<const CachedLens::Loaded> CachedLens::chunk(std::uint32_t index) {
    std::unique_lock lock(mutex_);
    if (auto it = slots_.find(index); it != slots_.end()) {
        it->second.last_use = ++clock_;
        const auto data = it->second.data;
        lock.unlock();
        return data.get();
    }
    std::promise<std::shared_ptr<const Loaded>> promise;
    slots_[index] = Slot{promise.get_future().share(), ++clock_, 0};
    lock.unlock();

    std::shared_ptr<const Loaded> data;
    try {
        data = load(index);
    } catch (...) {
        promise.set_exception(std::current_exception());
        lock.lock();
        slots_.erase(index);
        throw;
    }
    promise.set_value(data);

    // account for it, then evict the least recently used loaded chunks over the budget
    lock.lock();
    const std::size_t bytes = data->buffer.capacity * sizeof(CameraRay);
    if (auto it = slots_.find(index); it != slots_.end()) it->second.bytes = bytes;
    resident_bytes_ += bytes;
    const auto recency = [](const Slot& slot) {  // loaded slots only (bytes > 0)
        return std::max(slot.last_use,
                        slot.data.get()->last_use_at_hand.load(std::memory_order_relaxed));
    };
    while (resident_bytes_ > options_.memory_budget_bytes) {
        auto victim = slots_.end();
        for (auto it = slots_.begin(); it != slots_.end(); ++it)
            if (it->first != index && it->second.bytes > 0 &&
                (victim == slots_.end() || recency(it->second) < recency(victim->second)))
                victim = it;
        if (victim == slots_.end()) break;
        resident_bytes_ -= victim->second.bytes;
        slots_.erase(victim);
    }
    stats_.resident_bytes_peak =
        std::max<std::uint64_t>(stats_.resident_bytes_peak, resident_bytes_);
    return data;
}

tl::expected<std::unique_ptr<CachedLens>, std::string> open_cached_lens(const std::string& path,
                                                                        const LiveLens& live,
                                                                        int spp, std::uint64_t seed,
                                                                        SamplePlan plan,
                                                                        CachedLensOptions options) {
    auto reader = cache::CacheReader::open(path);
    if (!reader) return tl::unexpected(reader.error());
    const auto wanted = cache::make_cache_key(live, spp, seed, plan);
    if (!wanted) return tl::unexpected(wanted.error());
    if (const auto why = cache::key_mismatch((*reader)->header().key, *wanted))
        return tl::unexpected(fmt::format("{}: {}", path, *why));

    std::unique_ptr<CachedLens> lens(new CachedLens);
    lens->reader_ = std::move(*reader);
    lens->live_ = &live;
    lens->options_ = std::move(options);
    const cache::CacheHeader& h = lens->reader_->header();
    lens->chunks_ = lens->reader_->chunks();
    lens->bad_.reset(new std::atomic<bool>[lens->chunks_.size()]);
    for (std::size_t i = 0; i < lens->chunks_.size(); ++i) lens->bad_[i] = false;
    switch (plan) {
        case SamplePlan::pixel: {
            // every tile has the same sample ranges; tile 0's chunks list them
            for (const cache::ChunkEntry& c : lens->chunks_) {
                if (c.first != 0) break;
                lens->ranges_.push_back({c.sample_begin, c.sample_end});
            }
            break;
        }
        case SamplePlan::radial:
            lens->radial_ = cache::radial_plan_of(h.key);
            break;
    }

    // small files: verify every chunk now, so that a corrupt chunk is known before rendering
    if (h.file_bytes <= lens->options_.verify_at_open_max_bytes) {
        std::vector<std::string> problems(lens->chunks_.size());
        tbb::parallel_for(std::size_t{0}, lens->chunks_.size(), [&](std::size_t i) {
            if (auto ok = lens->reader_->verify_chunk(i); !ok) problems[i] = ok.error();
        });
        std::size_t bad = 0;
        std::string first;
        for (std::size_t i = 0; i < problems.size(); ++i) {
            if (problems[i].empty()) continue;
            lens->bad_[i] = true;
            if (bad++ == 0) first = problems[i];
        }
        if (bad > 0) {
            lens->stats_.bad_chunks = bad;
            lens->report(
                fmt::format("{} ({} of {} chunks fail); their rays are traced live "
                            "instead (identical)",
                            first, bad, lens->chunks_.size()));
        }
    }
    return lens;
}

void cached_lens_rays(CachedLens& lens, int x, int y, std::uint32_t sample_begin, int count,
                      CameraRay* out) {
    const cache::CacheHeader& h = lens.reader_->header();
    const LensSetup& setup = lens.live_->setup;
    assert(x >= 0 && y >= 0 && x < setup.width && y < setup.height);
    switch (h.key.layout) {
        case SamplePlan::pixel: {
            const std::uint32_t t = h.tile_size;
            const std::uint32_t tiles_x = (h.key.width + t - 1) / t;
            const std::uint32_t tile =
                (static_cast<std::uint32_t>(y) / t) * tiles_x + static_cast<std::uint32_t>(x) / t;
            const cache::TileRect r = cache::tile_rect(h, tile);
            const std::size_t pixel = static_cast<std::size_t>(y - r.y0) * (r.x1 - r.x0) +
                                      static_cast<std::size_t>(x - r.x0);
            const std::uint32_t end = sample_begin + static_cast<std::uint32_t>(count);
            std::uint32_t s = sample_begin;
            std::size_t range = static_cast<std::size_t>(
                std::upper_bound(
                    lens.ranges_.begin(), lens.ranges_.end(), s,
                    [](std::uint32_t v, const cache::SampleRange& q) { return v < q.begin; }) -
                lens.ranges_.begin());
            range = range > 0 ? range - 1 : 0;
            const bool alone = !lens.span_.empty();  // a planned pass: pixel by pixel
            while (s < end && s < h.key.spp) {
                const cache::SampleRange q = lens.ranges_[range];
                const auto chunk = static_cast<std::uint32_t>(tile * lens.ranges_.size() + range);
                const std::uint32_t n = std::min(end, q.end) - s;
                if (alone) {
                    const CameraRay* rays =
                        lens.pixel_records(chunk, static_cast<std::uint32_t>(pixel), x, y);
                    std::copy_n(rays + (s - q.begin), n, out + (s - sample_begin));
                } else {
                    const CachedLens::Loaded& data = *lens.chunk_at_hand(chunk);
                    const std::size_t first = pixel * (q.end - q.begin) + (s - q.begin);
                    std::copy_n(data.rays() + first, n, out + (s - sample_begin));
                }
                s += n;
                ++range;
            }
            if (s < end) {  // past the cache's samples
                live_lens_rays(*lens.live_, h.key.seed, x, y, s, static_cast<int>(end - s),
                               out + (s - sample_begin));
                std::lock_guard lock(lens.mutex_);
                lens.stats_.samples_traced_live += end - s;
            }
            break;
        }
        case SamplePlan::radial: {
            const std::uint32_t per = h.bins_per_chunk;
            const std::uint32_t m = lens.radial_.bundle_size;
            // radial_plan_rays_prefetched's loop (the same samples, entries and rotation, so the
            // rays are the live radial plan's bit for bit), with each group's chunks held until
            // the group is done: the entries are looked up and fetched ahead first, used after.
            // A group that switches chunks at most kThreadChunks times finds them all still at
            // hand when its rays are made (the thread's last kThreadChunks chunks): it needs no
            // reference counts of its own, whose atomic updates on a chunk that both threads use
            // cost more than the lookups. A group that switches more often holds its chunks.
            constexpr int kGroup = 16;
            RadialSample smp[kGroup];
            const RadialEntry* e[kGroup];
            std::shared_ptr<const CachedLens::Loaded> held[kGroup];
            for (int k0 = 0; k0 < count; k0 += kGroup) {
                const int n = std::min(kGroup, count - k0);
                for (int i = 0; i < n; ++i)
                    smp[i] = radial_sample(setup, lens.radial_, h.key.seed, x, y,
                                           sample_begin + static_cast<std::uint32_t>(k0 + i));
                const auto entry = [&](const CachedLens::Loaded& chunk, std::uint32_t first_bin,
                                       const RadialSample& q) {
                    const RadialEntry* p =
                        &chunk.entries()[static_cast<std::size_t>(q.bin - first_bin) * m + q.entry];
                    __builtin_prefetch(p);
                    __builtin_prefetch(reinterpret_cast<const char*>(p) + sizeof(RadialEntry) - 1);
                    return p;
                };
                int holding = 0, switches = 0;
                std::uint32_t current = ~0u, first_bin = 0;
                const CachedLens::Loaded* at = nullptr;
                for (int i = 0; i < n && switches <= CachedLens::kThreadChunks; ++i) {
                    const std::uint32_t c = smp[i].bin / per;
                    if (c != current) {
                        if (++switches > CachedLens::kThreadChunks) break;
                        at = lens.chunk_at_hand(c).get();
                        current = c;
                        first_bin = lens.chunks_[c].first;
                    }
                    e[i] = entry(*at, first_bin, smp[i]);
                }
                if (switches > CachedLens::kThreadChunks) {  // hold this group's chunks
                    current = ~0u;
                    for (int i = 0; i < n; ++i) {
                        const std::uint32_t c = smp[i].bin / per;
                        if (c != current) {
                            held[holding++] = lens.chunk_at_hand(c);
                            current = c;
                            first_bin = lens.chunks_[c].first;
                        }
                        e[i] = entry(*held[holding - 1], first_bin, smp[i]);
                    }
                }
                for (int i = 0; i < n; ++i)
                    out[k0 + i] = radial_entry_ray(*e[i], smp[i].cos_phi, smp[i].sin_phi,
                                                   lens.live_->aperture);
                for (int i = 0; i < holding; ++i) held[i].reset();
            }
            break;
        }
    }
}

// --- choosing the source ------------------------------------------------------------------------

std::string bake_cache_command(const LiveLens& live, int spp, std::uint64_t seed, SamplePlan plan,
                               const std::string& out) {
    const LensSetup& s = live.setup;
    const auto quote = config::shell_quote;
    std::string cmd =
        fmt::format("{} cache --lens {} --width {} --height {} --spp {} --focus {} --sensor {}x{}",
                    quote(config::sibling_program("bake")), quote(absolute_path(s.lens_path)),
                    s.width, s.height, spp, s.focus_m, s.sensor_width_mm, s.sensor_height_mm);
    if (s.fstop) cmd += fmt::format(" --fstop {}", *s.fstop);
    if (live.spectral) cmd += " --spectral";  // the lens disperses and the camera is spectral
    if (s.aperture_mm) cmd += fmt::format(" --aperture-mm {}", *s.aperture_mm);
    if (plan == SamplePlan::pixel) {  // the stop's shape: a radial cache serves every shape
        const optics::ApertureOverrides& a = s.aperture;
        if (a.blades) cmd += fmt::format(" --blades {}", *a.blades);
        if (a.rotation_deg) cmd += fmt::format(" --aperture-rotation {}", *a.rotation_deg);
        if (a.roundness) cmd += fmt::format(" --aperture-roundness {}", *a.roundness);
        if (!a.mask_path.empty())
            cmd += fmt::format(" --aperture-mask {}", quote(absolute_path(a.mask_path)));
    }
    cmd += fmt::format(" --seed {} --layout {}", seed, to_string(plan));
    if (!out.empty()) cmd += fmt::format(" --out {}", quote(absolute_path(out)));
    return cmd;
}

std::string suggested_bake_command(const CachedLensOptions& options, const LiveLens& live, int spp,
                                   std::uint64_t seed, SamplePlan plan, const std::string& out) {
    if (options.bake_command.empty()) return bake_cache_command(live, spp, seed, plan, out);
    if (out.empty()) return options.bake_command;
    return fmt::format("{} --out {}", options.bake_command,
                       config::shell_quote(absolute_path(out)));
}

LensCacheChoice choose_lens_cache(std::string_view cache_arg, const LiveLens& live, int spp,
                                  std::uint64_t seed, SamplePlan plan, CachedLensOptions options,
                                  const std::string& cache_dir) {
    LensCacheChoice choice;
    if (cache_arg == "off") {
        choice.summary = "off (live)";
        return choice;
    }
    const bool automatic = cache_arg == "auto";
    if (automatic) {
        const auto key = cache::make_cache_key(live, spp, seed, plan);
        if (!key) {
            choice.message = fmt::format("lens cache: {}: tracing the lens live", key.error());
            choice.summary = "none (live)";
            return choice;
        }
        choice.path = (std::filesystem::path(cache_dir) / cache::cache_file_name(*key)).string();
        choice.bake_command = suggested_bake_command(options, live, spp, seed, plan);
        std::error_code ec;
        if (!std::filesystem::exists(choice.path, ec)) {
            choice.message = fmt::format(
                "lens cache: none baked for this camera: tracing the lens live. To bake it: {}",
                choice.bake_command);
            choice.summary = "none (live)";
            return choice;
        }
    } else {
        choice.path = std::string(cache_arg);
        // Never suggest baking over a file the user has: it may be a good cache for another
        // camera. A file that is not there yet may be baked under that name.
        std::error_code ec;
        choice.bake_command =
            std::filesystem::exists(choice.path, ec)
                ? suggested_bake_command(options, live, spp, seed, plan)
                : suggested_bake_command(options, live, spp, seed, plan, choice.path);
    }
    auto opened = open_cached_lens(choice.path, live, spp, seed, plan, std::move(options));
    if (!opened) {
        choice.message = fmt::format(
            "lens cache: {}: tracing the lens live. To bake the cache "
            "this camera needs: {}",
            opened.error(), choice.bake_command);
        choice.summary = "rejected (live)";
        return choice;
    }
    choice.cache = std::move(*opened);
    choice.bake_command.clear();
    choice.summary = fmt::format("{} cache {}", to_string(plan), choice.path);
    return choice;
}

}  // namespace lensbake::camera
