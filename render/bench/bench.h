#pragma once
// `render bench [SCENES...] [--quick] [--out DIR] [--regimes ...]`: run time against error for
// every way the renderer can make an image of a scene (docs/BENCHMARKS.md, "Run time against
// error"), and (--regimes) the end-to-end runs of end_to_end.h.
//
// Per scene: a reference image (the realistic camera traced live, uniform, reference_spp samples,
// another seed than the runs', so that its noise is independent of theirs), then every mode at
// several sample counts (uniform) or error targets (adaptive). Each run is rendered `repeats`
// times in this process with the renderer's threads = all cores (or --threads); a run's time is
// the median. Its error is measured against the reference:
//   RMSE   = sqrt(mean over pixels and R, G, B of (x - ref)^2)
//   relMSE = mean((x - ref)^2 / (ref^2 + eps)),  eps = relmse_eps (1e-2, linear radiance^2)
// Pinhole and thin lens are measured against the realistic reference too: they are fast, but
// they do not make the lens's image, and their error stops falling where their bias begins.
//
// | mode                   | camera                   | rays from              | sampling       |
// |------------------------|--------------------------|------------------------|----------------|
// | pinhole                | pinhole, focal = EFL     | -                      | uniform, spp   |
// | thinlens               | thin lens: EFL, f-number | -                      | uniform, spp   |
// | live-pixel             | realistic                | lens traced live       | uniform, spp   |
// | live-radial            | realistic, radial plan   | lens traced live       | uniform, spp   |
// | cached-pixel           | realistic                | pixel cache (baked)    | uniform, spp   |
// | cached-radial          | realistic, radial plan   | radial cache (baked)   | uniform, spp   |
// | adaptive-live-pixel    | realistic                | lens traced live       | adaptive       |
// | adaptive-cached-pixel  | realistic                | pixel cache (baked)    | adaptive       |
// | adaptive-cached-radial | realistic, radial plan   | radial cache (baked)   | adaptive       |
// Adaptive runs take at most adaptive_max_spp samples (the cache is baked for it), at least
// adaptive_min_spp, and stop each pixel at the target (render/frame/adaptive.h).
//
// Time. `time_s` is the render's tracing time (RenderStats::render_seconds: every pass over the
// tiles, camera rays, scene rays and shading, and the adaptive bookkeeping), median of repeats.
// What a frame costs once whatever its size -- the camera's set-up (the live lens's pupil grids
// and exposure calibration; opening and verifying a cache) and the Embree scene build -- is
// measured too (setup_s, build_s) but kept out of time_s: at the bench's reduced resolution it
// would dominate the low-sample runs and make a per-ray technique look better or worse than it
// is at full size. cpu_s is the CPU time of all of render() (every thread, the scene build
// included): other users of shared cores disturb it much less than wall time, so the summary
// gives speedups on both. Caches are baked before the runs, into DIR/caches, and their bake time is
// reported apart (caches.csv).
//
// Reference. DIR/references/<scene>-<key>.exr, reused while its key is unchanged: XXH3-64 of the
// scene file, the lens file and every mesh file the scene loads (contents), the settings (width,
// height, reference spp and seed) and the build id of the running binary (XXH3-64 of
// /proc/self/exe).
//
// Outputs in DIR: bench.csv (one row per run, kBenchCsvColumns), caches.csv (one row per cache
// baked), <scene>.svg (time against RMSE, log-log, one polyline per mode), summary.md (the
// equal-error speedups, see equal_error_speedup).
//
// | option          | default                   | --quick        | meaning                      |
// |-----------------|---------------------------|----------------|------------------------------|
// | SCENES          | default_bench_scenes()    | same           | scene files                  |
// | --out           | out/bench                 | out/bench-quick| output folder                |
// | --width         | 128                       | 48             | image width, px (height: the |
// |                 |                           |                | scene's aspect)              |
// | --spp           | 16,32,64,128,256,512      | 16,32,64       | uniform sample counts        |
// | --targets       | 0.4,0.2,0.1,0.05,0.025    | 0.3,0.1        | adaptive error targets       |
// | --max-spp       | 512                       | 64             | adaptive: most spp           |
// | --min-spp       | 16                        | 16             | adaptive: fewest spp         |
// | --reference-spp | 8192                      | 1024           | reference samples per pixel  |
// | --repeats       | 3                         | 3              | renders per run (median)     |
// | --modes         | all                       | all            | modes to run (names above)   |
// | --threads       | every core                | every core     | renderer threads             |
// | --keep-caches   | off                       | off            | keep DIR/caches after a scene|
// | --regimes       | curve,preview,final,      | curve,preview  | curve: this file's time      |
// |                 | workflow                  | (160 x 90)     | against error; the others end|
// |                 |                           |                | to end, in processes         |
// |                 |                           |                | (end_to_end.h)               |
// Repetitions are interleaved: every run renders once, then every run again (in reverse order),
// so that a burst of load on shared cores falls on all modes alike rather than on one.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <tl/expected.hpp>

#include "common/camera/radial_plan.h"
#include "common/config/names.h"

namespace lensbake::render {

enum class BenchMode {
    pinhole,
    thin_lens,
    live_pixel,
    live_radial,
    cached_pixel,
    cached_radial,
    adaptive_live_pixel,
    adaptive_cached_pixel,
    adaptive_cached_radial,
};

// Each mode's name (the CSV's, the plots' and --modes'), in the order the bench runs them.
inline constexpr config::NameTable<BenchMode, 9> kBenchModeNames{{
    {BenchMode::pinhole, "pinhole"},
    {BenchMode::thin_lens, "thinlens"},
    {BenchMode::live_pixel, "live-pixel"},
    {BenchMode::live_radial, "live-radial"},
    {BenchMode::cached_pixel, "cached-pixel"},
    {BenchMode::cached_radial, "cached-radial"},
    {BenchMode::adaptive_live_pixel, "adaptive-live-pixel"},
    {BenchMode::adaptive_cached_pixel, "adaptive-cached-pixel"},
    {BenchMode::adaptive_cached_radial, "adaptive-cached-radial"},
}};

inline constexpr std::array<BenchMode, kBenchModeNames.size()> kAllBenchModes = [] {
    std::array<BenchMode, kBenchModeNames.size()> all{};
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = kBenchModeNames[i].value;
    return all;
}();

inline const char* to_string(BenchMode mode) {
    return config::name_of(kBenchModeNames, mode).data();  // the table's literals end in NUL
}
inline std::optional<BenchMode> bench_mode_from_string(std::string_view name) {
    return config::from_name(kBenchModeNames, name);
}
bool is_adaptive(BenchMode mode);
bool is_realistic(BenchMode mode);
std::optional<camera::SamplePlan> cache_layout(BenchMode mode);  // the cache it reads, if any
camera::SamplePlan sample_plan(BenchMode mode);                  // pixel unless radial

struct BenchSettings {
    std::vector<std::string> scenes;
    std::string out_dir = "out/bench";
    int width = 128;
    std::vector<int> uniform_spp = {16, 32, 64, 128, 256, 512};
    std::vector<double> adaptive_targets = {0.4, 0.2, 0.1, 0.05, 0.025};
    int adaptive_max_spp = 512;
    int adaptive_min_spp = 16;
    int reference_spp = 8192;
    int repeats = 3;
    int threads = 0;  // 0 = every core
    double relmse_eps = 1e-2;
    std::vector<BenchMode> modes{kAllBenchModes.begin(), kAllBenchModes.end()};
    bool keep_caches = false;
    // Progress lines (one per run, cache and reference), from the calling thread.
    std::function<void(const std::string&)> on_message;
};

// Figure 12 spheres, Figure 11 bunnies, the spectral chromatic-aberration scene, Figure 12
// through the aspheric Canon RF 50 mm, the hexagonal-stop bokeh scene.
std::vector<std::string> default_bench_scenes();

// --quick (the table above): under two minutes on two cores, a CI smoke test (no figures
// asserted).
BenchSettings quick_bench_settings();

struct BenchRun {
    std::string scene;
    BenchMode mode = BenchMode::live_pixel;
    int spp = 0;                // uniform: the spp; adaptive: the most per pixel
    double target_error = 0.0;  // adaptive only (0 otherwise)
    int min_spp = 0;            // adaptive only
    double mean_spp = 0.0;
    double converged_fraction = 0.0;
    int width = 0, height = 0;
    int threads = 0;
    std::vector<double> times_s;  // tracing time of each repetition
    double time_s = 0.0;          // median of times_s
    double setup_s = 0.0;         // camera set-up, median
    double build_s = 0.0;         // Embree scene build, median
    double cpu_s = 0.0;           // CPU time of the whole render() (all threads), median
    double load_average = 0.0;    // 1-minute load average before each repetition, median
    std::uint64_t rays = 0;       // every ray traced (camera, shadow, reflection)
    std::uint64_t camera_rays = 0;
    double rmse = 0.0;
    double relmse = 0.0;
};

struct BakeRecord {
    std::string scene;
    camera::SamplePlan layout = camera::SamplePlan::pixel;
    int spp = 0;
    std::string path;
    std::uint64_t rays = 0;
    std::uint64_t file_bytes = 0;
    double lens_setup_s = 0.0;  // make_live_lens
    double bake_s = 0.0;        // tracing + compression + writing (cache::BakeResult::seconds)
};

struct ReferenceRecord {
    std::string scene;
    std::string path;
    std::string key;  // 16 hex digits
    int spp = 0;
    std::uint64_t seed = 0;
    bool reused = false;
    double seconds = 0.0;  // render time when made now
};

// --- equal-error speedups ----------------------------------------------------------------------

struct ErrorTime {
    double error = 0.0;  // RMSE (or relMSE) against the reference
    double time_s = 0.0;
};

// The time a mode needs for `error`: its points sorted by error, interpolated linearly in
// (log error, log time) between the two that bracket it (exact for power laws t ~ e^-k, as
// uniform sampling's t ~ RMSE^-2). nullopt outside the points' error range (no extrapolation).
std::optional<double> time_at_error(std::span<const ErrorTime> curve, double error);

struct EqualErrorSpeedup {
    double geo_mean = 0.0;  // geometric mean of the ratios
    double min = 0.0, max = 0.0;
    std::vector<double> errors;   // where compared, ascending
    std::vector<double> speedup;  // baseline time / faster time there
};

// time_at_error(baseline, e) / time_at_error(faster, e) at every e of `at_errors` inside both
// curves' ranges; at_errors empty: at the faster mode's own points. nullopt when no e is inside.
std::optional<EqualErrorSpeedup> equal_error_speedup(std::span<const ErrorTime> baseline,
                                                     std::span<const ErrorTime> faster,
                                                     std::span<const double> at_errors = {});

// --- outputs -----------------------------------------------------------------------------------

inline constexpr std::string_view kBenchCsvColumns =
    "scene,mode,camera,plan,rays_from,sampling,spp,target_error,min_spp,mean_spp,"
    "converged_fraction,width,height,threads,repeats,time_s,time_min_s,time_max_s,times_s,"
    "setup_s,build_s,cpu_s,load_average,rays,camera_rays,rmse,relmse,relmse_eps";

std::string bench_csv(std::span<const BenchRun> runs, double relmse_eps);

struct BenchReport {
    std::vector<BenchRun> runs;
    std::vector<BakeRecord> bakes;
    std::vector<ReferenceRecord> references;
    std::string csv_path, caches_csv_path, summary_path;
    std::vector<std::string> plot_paths;  // one per scene
    std::string summary_markdown;
};

// Runs the bench and writes its outputs. Errors: "file: message" for scenes that cannot be
// loaded or have no lens, render and I/O failures, a cache that cannot be used.
tl::expected<BenchReport, std::string> run_benchmark(const BenchSettings& settings);

// The `render bench` command line (argv[0] is "bench"); prints progress and the summary.
int run_bench(int argc, char** argv);

// Helpers the bench's parts share (bench.cpp, end_to_end.cpp).
double median(std::vector<double> values);  // 0 for none; the mean of the middle two when even
tl::expected<std::string, std::string> read_file(const std::string& path);
// Written to a temporary file beside it, then renamed over `path`: never half a file
// (cache::write_file_atomically).
tl::expected<void, std::string> write_file(const std::filesystem::path& path,
                                           const std::string& text);

}  // namespace lensbake::render
