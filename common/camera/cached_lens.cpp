#include "common/camera/cached_lens.h"

#include <algorithm>
#include <cassert>
#include <filesystem>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "common/cache/chunk_rays.h"

namespace lensbake::camera {

CachedLensStats CachedLens::stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
}

void CachedLens::report(const std::string& problem) {
    {
        std::lock_guard lock(mutex_);
        if (stats_.first_problem.empty()) stats_.first_problem = problem;
    }
    if (!reported_.exchange(true) && options_.on_problem) options_.on_problem(problem);
}

std::shared_ptr<const CachedLens::Loaded> CachedLens::load(std::uint32_t index) {
    auto loaded = std::make_shared<Loaded>();
    const cache::ChunkEntry& c = chunks_[index];
    loaded->rays.resize(c.raw_bytes / cache::kRecordBytes);
    bool live = bad_[index].load();
    if (!live) {
        const auto ok = reader_->read_chunk(index, loaded->rays.data());
        if (!ok) {
            const bool first = !bad_[index].exchange(true);
            if (first) {
                {
                    std::lock_guard lock(mutex_);
                    ++stats_.bad_chunks;
                }
                report(fmt::format("{}; its rays are traced live instead (identical)", ok.error()));
            }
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
    if (live) cache::trace_chunk_rays(*live_, reader_->header(), c, loaded->rays.data());
    return loaded;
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
    const std::size_t bytes = data->rays.size() * sizeof(CameraRay);
    if (auto it = slots_.find(index); it != slots_.end()) it->second.bytes = bytes;
    resident_bytes_ += bytes;
    while (resident_bytes_ > options_.memory_budget_bytes) {
        auto victim = slots_.end();
        for (auto it = slots_.begin(); it != slots_.end(); ++it)
            if (it->first != index && it->second.bytes > 0 &&
                (victim == slots_.end() || it->second.last_use < victim->second.last_use))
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
            while (s < end && s < h.key.spp) {
                const cache::SampleRange q = lens.ranges_[range];
                const auto data =
                    lens.chunk(static_cast<std::uint32_t>(tile * lens.ranges_.size() + range));
                const std::uint32_t n = std::min(end, q.end) - s;
                const std::size_t first = pixel * (q.end - q.begin) + (s - q.begin);
                std::copy_n(data->rays.begin() + static_cast<std::ptrdiff_t>(first), n,
                            out + (s - sample_begin));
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
            std::shared_ptr<const CachedLens::Loaded> data;
            std::uint32_t current = ~0u, first_bin = 0;
            radial_plan_rays(
                setup, lens.radial_, h.key.seed, x, y, sample_begin, count, out,
                [&](std::uint32_t bin, std::uint32_t entry) -> const CameraRay& {
                    const std::uint32_t c = bin / per;
                    if (c != current) {
                        data = lens.chunk(c);
                        current = c;
                        first_bin = lens.chunks_[c].first;
                    }
                    return data->rays[static_cast<std::size_t>(bin - first_bin) * m + entry];
                });
            break;
        }
    }
}

// --- choosing the source ------------------------------------------------------------------------

std::string bake_cache_command(const LiveLens& live, int spp, std::uint64_t seed, SamplePlan plan,
                               const std::string& out) {
    const LensSetup& s = live.setup;
    const auto quote = [](const std::string& text) {
        if (text.find_first_of(" \t'\"$\\") == std::string::npos) return text;
        std::string q = "'";
        for (char ch : text) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
        return q + "'";
    };
    std::string cmd = fmt::format(
        "build/bin/bake cache --lens {} --width {} --height {} --spp {} "
        "--focus {} --sensor {}x{}",
        quote(s.lens_path), s.width, s.height, spp, s.focus_m, s.sensor_width_mm,
        s.sensor_height_mm);
    if (s.fstop) cmd += fmt::format(" --fstop {}", *s.fstop);
    if (s.aperture_mm) cmd += fmt::format(" --aperture-mm {}", *s.aperture_mm);
    cmd += fmt::format(" --seed {} --layout {}", seed, to_string(plan));
    if (!out.empty()) cmd += fmt::format(" --out {}", quote(out));
    return cmd;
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
        choice.bake_command = bake_cache_command(live, spp, seed, plan);
        std::error_code ec;
        if (!std::filesystem::exists(choice.path, ec)) {
            choice.message = fmt::format(
                "lens cache: none for this camera ({} does not exist): "
                "tracing the lens live. To bake it: {}",
                choice.path, choice.bake_command);
            choice.summary = "none (live)";
            return choice;
        }
    } else {
        choice.path = std::string(cache_arg);
        // Never suggest baking over a file the user has: it may be a good cache for another
        // camera. A file that is not there yet may be baked under that name.
        std::error_code ec;
        choice.bake_command = std::filesystem::exists(choice.path, ec)
                                  ? bake_cache_command(live, spp, seed, plan)
                                  : bake_cache_command(live, spp, seed, plan, choice.path);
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
