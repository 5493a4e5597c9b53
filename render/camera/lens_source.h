#pragma once
// Where the realistic camera's rays come from in a render: the lens traced live, in the pixel or
// the radial sample plan (common/camera/radial_plan.h), or read from a baked lens cache
// (common/camera/cached_lens.h, docs/cache-format.md). Every source of one plan gives the same
// CameraRays bit for bit, so the choice changes the time a render takes, never its image.
//
// | options.cache | what happens                                                            |
// |---------------|-------------------------------------------------------------------------|
// | off           | trace live (summary "off (live)")                                       |
// | auto          | use options.cache_dir/<cache_file_name(key)> if it exists and is valid; |
// |               | none: trace live and note which cache would help and the `bake cache`   |
// |               | command that makes it ("none (live)")                                   |
// | FILE          | use FILE, in its own sample plan (--plan chooses only for auto and live |
// |               | tracing; a --plan it overrides is noted); missing: note it, trace live  |
// |               | ("missing (live)")                                                      |
// | (auto, FILE)  | a cache that fails validation or is for another camera: note why and    |
// |               | the bake command, trace live ("rejected (<reason>), live")              |
// A cache in use says "<plan> <path>"; chunks it finds corrupt are traced live (identical rays):
// found at open they are a note, found while rendering they go to options.on_problem.
//
// Set-up cost: make_live_lens's pupil grids and exposure calibration (0.05 to 0.5 s, about a
// millisecond when cache/pupil_grid_file.h has them from an earlier run) serve only live tracing.
// With a cache in which no chunk was found bad at open (small files are verified whole at open,
// larger ones chunk by chunk as they are read: camera::CachedLensOptions), the lens is set up
// without them (lens_without_pupil_grids). Should the cache still have to trace rays live during
// a render (a chunk of a large file that fails when read, an I/O error, the file rewritten in
// place; a sample past the cache's spp), those rays come out blocked, and
// complete_lens_for_rerender() reports it after the render, builds the grids, and the render is
// done again, now with exact live fallback.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/cache/key.h"
#include "common/camera/cached_lens.h"
#include "common/camera/camera_ray.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"

namespace lensbake::render {

enum class LensRaySource { live_pixel, live_radial, cached };

struct LensSourceOptions {
    std::string cache = "off";  // "auto", "off" or a cache file (the command line defaults to auto)
    camera::SamplePlan plan = camera::SamplePlan::pixel;  // for auto and live; a FILE has its own
    bool cache_given = false;  // given on the command line: a pinhole or thin lens notes it ignores
    bool plan_given = false;   // them
    std::string cache_dir = cache::default_cache_dir();  // where "auto" looks
    // The pupil grids of live tracing are remembered in cache_dir (cache/pupil_grid_file.h),
    // whatever `cache` says: they never change an image, only the set-up's time. Off here or
    // with LENSBAKE_SETUP_CACHE=off.
    bool remember_pupil_grids = true;
    // Memory budget and open-time verification of the cache; its bake_command, when given,
    // without --layout (make_lens_source adds the plan's). Its on_problem receives problems
    // found while rendering (from a worker thread, once); those found at open become a note.
    camera::CachedLensOptions cached;
};

struct LensSource {
    LensRaySource source = LensRaySource::live_pixel;
    camera::SamplePlan plan = camera::SamplePlan::pixel;
    std::uint64_t seed = 0;
    int spp = 0;
    // Heap-held: the cached and live radial sources keep pointers to it.
    std::unique_ptr<camera::LiveLens> live;
    bool pupil_grids = false;       // `live` is make_live_lens's (else: lens_without_pupil_grids's)
    std::string pupil_grid_folder;  // where its pupil grids are remembered ("" = nowhere)
    std::unique_ptr<camera::LiveRadialLens> live_radial;  // source live_radial
    std::unique_ptr<camera::CachedLens> cached;           // source cached
    camera::CachedLensOptions cached_options;             // what it was opened with
    std::string cache_path;          // the cache used or looked for ("" with off)
    std::string cache_summary;       // the summary's cache field unless a cache is used
    std::vector<std::string> notes;  // print once before rendering
};

// The source `options` ask for, for the lens set-up `setup`, spp samples per pixel and `seed`.
// Errors: make_live_lens's (only a broken lens or set-up is an error; cache problems are notes).
tl::expected<LensSource, std::string> make_lens_source(const camera::LensSetup& setup, int spp,
                                                       std::uint64_t seed,
                                                       const LensSourceOptions& options);

// Camera rays for samples [begin, begin + count) of pixel (x, y), in the source's plan.
inline void lens_source_rays(const LensSource& s, std::uint64_t seed, int x, int y,
                             std::uint32_t begin, int count, camera::CameraRay* out) {
    switch (s.source) {
        case LensRaySource::live_pixel:
            camera::live_lens_rays(*s.live, seed, x, y, begin, count, out);
            break;
        case LensRaySource::live_radial:  // the plan's seed is the film's (make_lens_source)
            camera::live_radial_rays(*s.live_radial, x, y, begin, count, out);
            break;
        case LensRaySource::cached:  // so is the cache's key's
            camera::cached_lens_rays(*s.cached, x, y, begin, count, out);
            break;
    }
}

// Before a pass (no thread rendering): a pixel cache learns which pixels it samples and reads
// just theirs (camera::CachedLens::plan_pass); else nothing.
inline void plan_lens_pass(const LensSource& s, const std::vector<std::uint8_t>& live) {
    if (s.source == LensRaySource::cached) s.cached->plan_pass(live);
}

// The summary line's cache field: "pixel caches/x.lbc" (", 2 bad chunks traced live" when some
// were; ", 1234 pixel frames read" when the renderer planned its passes: plan_lens_pass),
// "off (live)", "none (live)", "missing (live)", "rejected (<reason>), live".
std::string lens_cache_summary(const LensSource& s);

// After a render: when the cache had to trace rays live while the lens had no pupil grids (see
// the top), builds them (make_live_lens), opens the cache again (its chunk memory holds the
// blocked rays) and returns true: render again. False otherwise.
tl::expected<bool, std::string> complete_lens_for_rerender(LensSource& s);

// make_live_lens's set-up without the pupil grids and exposure calibration: prescription (with
// the diaphragm set up), paraxial optics, focus, trace lens, planes and radii -- everything that
// the cache key, the camera frame and cached rays need. Its live rays are all blocked (bands of
// empty grids, weight_scale 0), never wrong-but-plausible.
tl::expected<camera::LiveLens, std::string> lens_without_pupil_grids(
    const camera::LensSetup& setup);

}  // namespace lensbake::render
