#include "render/camera/lens_source.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "common/cache/pupil_grid_file.h"
#include "common/cache/reader.h"
#include "common/camera/tiles.h"
#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "common/optics/trace.h"

namespace lensbake::render {

namespace {

// More than make_live_lens's radial bands (64, live_lens.cpp), so that live_lens_rays on a lens
// without pupil grids finds an empty grid for every sensor radius and blocks the ray.

// The short reason in "rejected (<reason>), live": the cache's problem up to its first ':', ','
// or " (": "truncated", "format version 2", "cache is for focus 2 m".
std::string short_reason(const std::string& problem) {
    std::size_t end = problem.size();
    for (const char* stop : {":", ",", " ("}) end = std::min(end, problem.find(stop));
    return problem.substr(0, end);
}

// A cache error without its "<path>: " prefix.
std::string without_path(const std::string& error, const std::string& path) {
    const std::string prefix = path + ": ";
    return error.starts_with(prefix) ? error.substr(prefix.size()) : error;
}

// Builds the pupil grids: `s.live` becomes make_live_lens's lens, in place (the cached and live
// radial sources point at it). Only while no render runs.
tl::expected<void, std::string> complete_lens(LensSource& s) {
    if (s.pupil_grids) return {};
    auto grids = cache::add_pupil_grids_remembered(*s.live, s.pupil_grid_folder);
    if (!grids) return tl::unexpected(grids.error());
    s.pupil_grids = true;
    return {};
}

// The cache's options with on_problem forwarding to options.on_problem only once `opened` is
// set: what the open-time check finds is read back from the stats instead (a note).
camera::CachedLensOptions forward_after_open(camera::CachedLensOptions options,
                                             const std::shared_ptr<std::atomic<bool>>& opened) {
    options.on_problem = [opened, forward = options.on_problem](const std::string& m) {
        if (opened->load() && forward) forward(fmt::format("lens cache: {}", m));
    };
    return options;
}

// The sample plan: a cache file's own layout (`--plan` chooses only for auto and live
// rendering); a file that is not a readable cache leaves options.plan, and make_lens_source
// says why it is not used.
camera::SamplePlan plan_for(const LensSourceOptions& options, std::vector<std::string>& notes) {
    if (options.cache == "off" || options.cache == "auto") return options.plan;
    std::error_code ec;
    if (!std::filesystem::exists(options.cache, ec)) return options.plan;
    const auto reader = cache::CacheReader::open(options.cache);
    if (!reader) return options.plan;
    const camera::SamplePlan layout = (*reader)->header().key.layout;
    if (options.plan_given && layout != options.plan)
        notes.push_back(fmt::format("--plan {} ignored: {} is a {} cache, which sets the plan",
                                    camera::to_string(options.plan), options.cache,
                                    camera::to_string(layout)));
    return layout;
}

}  // namespace

tl::expected<camera::LiveLens, std::string> lens_without_pupil_grids(
    const camera::LensSetup& setup) {
    return camera::make_lens_optics(setup);
}

tl::expected<LensSource, std::string> make_lens_source(const camera::LensSetup& setup, int spp,
                                                       std::uint64_t seed,
                                                       const LensSourceOptions& options) {
    LensSource s;
    s.plan = plan_for(options, s.notes);
    s.seed = seed;
    s.spp = spp;
    s.live = std::make_unique<camera::LiveLens>();
    if (options.remember_pupil_grids)
        s.pupil_grid_folder = cache::pupil_grid_folder(options.cache_dir);
    const bool want_cache = options.cache != "off";

    // --- the lens: without pupil grids while a cache may make them unnecessary -----------------
    bool have_lens = false;
    if (want_cache) {
        auto optics_only = lens_without_pupil_grids(setup);
        if (optics_only) *s.live = std::move(*optics_only), have_lens = true;
    }
    if (!have_lens) {  // no cache wanted, or a broken set-up: make_live_lens says what is wrong
        auto optics_only = camera::make_lens_optics(setup);
        if (!optics_only) return tl::unexpected(optics_only.error());
        *s.live = std::move(*optics_only);
        if (auto done = complete_lens(s); !done) return tl::unexpected(done.error());
    }

    // --- the cache -------------------------------------------------------------------------------
    if (!want_cache) {
        s.cache_summary = "off (live)";
    } else {
        namespace fs = std::filesystem;
        std::error_code ec;
        const bool automatic = options.cache == "auto";
        camera::CachedLensOptions cached = options.cached;
        // the command that bakes this camera's cache, in the plan the render uses
        if (!cached.bake_command.empty() && s.plan == camera::SamplePlan::radial)
            cached.bake_command += " --layout radial";
        if (s.plan == camera::SamplePlan::radial) {
            // The renderer takes tiles from the image centre outward (centre_out_order), so the
            // tiles in flight cover a band of sensor radii about a tile's diagonal wide: keep the
            // bins of twice that band (at least), whatever the cache's size.
            const camera::RadialPlan p = camera::make_radial_plan(setup, spp);
            const double pitch_mm = std::max(setup.sensor_width_mm / setup.width,
                                             setup.sensor_height_mm / setup.height);
            const double band_mm = 2.0 * std::sqrt(2.0) * camera::kTileSize * pitch_mm;
            const auto bins = static_cast<std::size_t>(std::ceil(band_mm / p.bin_width_mm));
            cached.memory_budget_bytes = std::max<std::size_t>(
                cached.memory_budget_bytes, std::min<std::size_t>(bins, p.bin_count) *
                                                p.bundle_size * sizeof(camera::RadialEntry));
        }
        s.cached_options = cached;
        const auto opened = std::make_shared<std::atomic<bool>>(false);
        if (!automatic && !fs::exists(options.cache, ec)) {
            s.cache_path = options.cache;
            s.cache_summary = "missing (live)";
            s.notes.push_back(fmt::format(
                "lens cache: {} does not exist: tracing the lens live. To bake it: {}",
                options.cache,
                camera::suggested_bake_command(cached, *s.live, spp, seed, s.plan, options.cache)));
        } else {
            camera::LensCacheChoice choice =
                camera::choose_lens_cache(options.cache, *s.live, spp, seed, s.plan,
                                          forward_after_open(cached, opened), options.cache_dir);
            opened->store(true);
            s.cache_path = choice.path;
            if (choice.cache) {
                s.cached = std::move(choice.cache);
                s.source = LensRaySource::cached;
                const camera::CachedLensStats stats = s.cached->stats();
                if (stats.bad_chunks > 0)
                    s.notes.push_back(fmt::format("lens cache: {}", stats.first_problem));
            } else {
                s.notes.push_back(choice.message);
                if (choice.summary == "rejected (live)") {
                    // choice.message: "lens cache: <path>: <problem>: tracing the lens live..."
                    const std::string problem = without_path(
                        choice.message.substr(std::string("lens cache: ").size()), choice.path);
                    s.cache_summary = fmt::format("rejected ({}), live", short_reason(problem));
                } else {
                    s.cache_summary = choice.summary;
                }
            }
        }
    }

    // --- live sources need the pupil grids; so does a cache that may still trace rays live -------
    if (s.source == LensRaySource::cached) {
        // A chunk found bad at open is traced live: the grids now. One that fails later (a file
        // too large to verify at open, or changed since) makes the render run again, with them
        // (complete_lens_for_rerender): rare, and cheaper than building them for every render.
        if (s.cached->stats().bad_chunks > 0)
            if (auto done = complete_lens(s); !done) return tl::unexpected(done.error());
    } else {
        if (auto done = complete_lens(s); !done) return tl::unexpected(done.error());
        if (s.plan == camera::SamplePlan::radial) {
            s.source = LensRaySource::live_radial;
            s.live_radial = std::make_unique<camera::LiveRadialLens>(*s.live, spp, seed);
        }
    }
    return s;
}

std::string lens_cache_summary(const LensSource& s) {
    if (s.source != LensRaySource::cached) return s.cache_summary;
    std::string summary = fmt::format("{} {}", camera::to_string(s.plan), s.cache_path);
    const camera::CachedLensStats stats = s.cached->stats();
    if (stats.pixels_read > 0)
        summary += fmt::format(", {} pixel frame{} read", stats.pixels_read,
                               stats.pixels_read == 1 ? "" : "s");
    if (stats.bad_chunks > 0)
        summary += fmt::format(", {} bad chunk{} traced live", stats.bad_chunks,
                               stats.bad_chunks == 1 ? "" : "s");
    return summary;
}

tl::expected<bool, std::string> complete_lens_for_rerender(LensSource& s) {
    if (s.source != LensRaySource::cached || s.pupil_grids) return false;
    const camera::CachedLensStats stats = s.cached->stats();
    if (stats.chunks_traced_live == 0 && stats.samples_traced_live == 0 &&
        stats.pixels_traced_live == 0)
        return false;
    if (auto done = complete_lens(s); !done) return tl::unexpected(done.error());
    // The open cache keeps the blocked rays it traced in its chunk memory: open the file again
    // (its check at open now finds the bad chunks, already reported once).
    s.cached.reset();
    const auto opened = std::make_shared<std::atomic<bool>>(false);
    auto reopened = camera::open_cached_lens(s.cache_path, *s.live, s.spp, s.seed, s.plan,
                                             forward_after_open(s.cached_options, opened));
    opened->store(true);
    if (reopened) {
        s.cached = std::move(*reopened);
    } else {  // the file changed beyond use: trace live
        s.cache_summary = fmt::format("rejected ({}) mid-render, live",
                                      short_reason(without_path(reopened.error(), s.cache_path)));
        s.source = s.plan == camera::SamplePlan::pixel ? LensRaySource::live_pixel
                                                       : LensRaySource::live_radial;
        if (s.plan == camera::SamplePlan::radial)
            s.live_radial = std::make_unique<camera::LiveRadialLens>(*s.live, s.spp, s.seed);
    }
    return true;
}

}  // namespace lensbake::render
