#include "render/bench/bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numeric>
#include <thread>
#include <utility>

#include <sys/resource.h>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <xxhash.h>  // libxxhash: lensbake_common links it

#include "common/cache/key.h"
#include "common/cache/pupil_grid_file.h"
#include "common/cache/writer.h"
#include "common/camera/camera_config.h"
#include "common/camera/camera_overrides.h"
#include "common/camera/live_lens.h"
#include "common/config/cli.h"
#include "common/image/image_io.h"
#include "common/image/metrics.h"
#include "render/bench/end_to_end.h"
#include "render/bench/plot_svg.h"
#include "render/camera/lens_source.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/scene/scene_file.h"

namespace lensbake::render {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// ===== modes ====================================================================================

bool is_adaptive(BenchMode mode) {
    return mode == BenchMode::adaptive_live_pixel || mode == BenchMode::adaptive_cached_pixel ||
           mode == BenchMode::adaptive_cached_radial;
}

bool is_realistic(BenchMode mode) {
    return mode != BenchMode::pinhole && mode != BenchMode::thin_lens;
}

std::optional<camera::SamplePlan> cache_layout(BenchMode mode) {
    switch (mode) {
        case BenchMode::cached_pixel:
        case BenchMode::adaptive_cached_pixel:
            return camera::SamplePlan::pixel;
        case BenchMode::cached_radial:
        case BenchMode::adaptive_cached_radial:
            return camera::SamplePlan::radial;
        default:
            return std::nullopt;
    }
}

camera::SamplePlan sample_plan(BenchMode mode) {
    return mode == BenchMode::live_radial || mode == BenchMode::cached_radial ||
                   mode == BenchMode::adaptive_cached_radial
               ? camera::SamplePlan::radial
               : camera::SamplePlan::pixel;
}

std::vector<std::string> default_bench_scenes() {
    return {"scenes/fig12-spheres.json", "scenes/fig11-bunnies.json",
            "scenes/chromatic-aberration.json", "scenes/fig12-spheres-canon.json",
            "scenes/bokeh-hexagon.json"};
}

BenchSettings quick_bench_settings() {
    BenchSettings s;
    s.out_dir = "out/bench-quick";
    s.width = 48;
    s.uniform_spp = {16, 32, 64};
    s.adaptive_targets = {0.3, 0.1};
    s.adaptive_max_spp = 64;
    s.adaptive_min_spp = 16;
    s.reference_spp = 1024;
    return s;
}

// ===== equal-error speedups =====================================================================

std::optional<double> time_at_error(std::span<const ErrorTime> curve, double error) {
    std::vector<ErrorTime> c;
    for (const ErrorTime& p : curve)
        if (p.error > 0.0 && p.time_s > 0.0 && std::isfinite(p.error) && std::isfinite(p.time_s))
            c.push_back(p);
    if (c.empty() || !(error > 0.0)) return std::nullopt;
    std::sort(c.begin(), c.end(),
              [](const ErrorTime& a, const ErrorTime& b) { return a.error < b.error; });
    if (error < c.front().error || error > c.back().error) return std::nullopt;
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (c[i].error == error) return c[i].time_s;
        if (i + 1 < c.size() && c[i].error < error && error < c[i + 1].error) {
            // straight line between the two points in (log error, log time)
            const double u = (std::log(error) - std::log(c[i].error)) /
                             (std::log(c[i + 1].error) - std::log(c[i].error));
            return std::exp(std::log(c[i].time_s) +
                            u * (std::log(c[i + 1].time_s) - std::log(c[i].time_s)));
        }
    }
    return std::nullopt;
}

std::optional<EqualErrorSpeedup> equal_error_speedup(std::span<const ErrorTime> baseline,
                                                     std::span<const ErrorTime> faster,
                                                     std::span<const double> at_errors) {
    std::vector<double> where(at_errors.begin(), at_errors.end());
    if (where.empty())
        for (const ErrorTime& p : faster) where.push_back(p.error);
    std::sort(where.begin(), where.end());
    EqualErrorSpeedup s;
    double log_sum = 0.0;
    for (double e : where) {
        const auto tb = time_at_error(baseline, e);
        const auto tf = time_at_error(faster, e);
        if (!tb || !tf) continue;
        s.errors.push_back(e);
        s.speedup.push_back(*tb / *tf);
        log_sum += std::log(*tb / *tf);
    }
    if (s.speedup.empty()) return std::nullopt;
    s.geo_mean = std::exp(log_sum / static_cast<double>(s.speedup.size()));
    s.min = *std::min_element(s.speedup.begin(), s.speedup.end());
    s.max = *std::max_element(s.speedup.begin(), s.speedup.end());
    return s;
}

// ===== outputs ==================================================================================

namespace {

const char* camera_name(BenchMode m) {
    switch (m) {
        case BenchMode::pinhole:
            return "pinhole";
        case BenchMode::thin_lens:
            return "thinlens";
        default:
            return "realistic";
    }
}

const char* rays_from(BenchMode m) {
    if (!is_realistic(m)) return "none";
    return cache_layout(m) ? "cache" : "live";
}

}  // namespace

std::string bench_csv(std::span<const BenchRun> runs, double relmse_eps) {
    std::string out(kBenchCsvColumns);
    out += '\n';
    for (const BenchRun& r : runs) {
        std::string times;
        for (double t : r.times_s) times += fmt::format("{}{:.6f}", times.empty() ? "" : " ", t);
        const auto [tmin, tmax] = std::minmax_element(r.times_s.begin(), r.times_s.end());
        out += fmt::format(
            "{},{},{},{},{},{},{},{},{},{:.3f},{:.4f},{},{},{},{},{:.6f},{:.6f},{:.6f},{},{:.6f},"
            "{:.6f},{:.6f},{:.2f},{},{},{:.6e},{:.6e},{:g}\n",
            r.scene, to_string(r.mode), camera_name(r.mode),
            is_realistic(r.mode) ? camera::to_string(sample_plan(r.mode)) : "none",
            rays_from(r.mode), is_adaptive(r.mode) ? "adaptive" : "uniform", r.spp,
            is_adaptive(r.mode) ? fmt::format("{:g}", r.target_error) : std::string(),
            is_adaptive(r.mode) ? fmt::to_string(r.min_spp) : std::string(), r.mean_spp,
            r.converged_fraction, r.width, r.height, r.threads, r.times_s.size(), r.time_s,
            r.times_s.empty() ? 0.0 : *tmin, r.times_s.empty() ? 0.0 : *tmax, times, r.setup_s,
            r.build_s, r.cpu_s, r.load_average, r.rays, r.camera_rays, r.rmse, r.relmse,
            relmse_eps);
    }
    return out;
}

namespace {

// ===== small helpers ============================================================================

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

tl::expected<std::string, std::string> read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return tl::unexpected(fmt::format("{}: cannot open", path));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) return tl::unexpected(fmt::format("{}: read error", path));
    return text;
}

tl::expected<void, std::string> write_file(const fs::path& path, const std::string& text) {
    return cache::write_file_atomically(
        path.string(), std::span<const std::uint8_t>(
                           reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

namespace {

std::uint64_t hash_bytes(std::string_view bytes) {
    return XXH3_64bits(bytes.data(), bytes.size());
}

tl::expected<std::uint64_t, std::string> hash_file(const std::string& path) {
    auto text = read_file(path);
    if (!text) return tl::unexpected(text.error());
    return hash_bytes(*text);
}

// The running binary's build id: XXH3-64 of its own executable file.
tl::expected<std::uint64_t, std::string> build_id() {
    static const tl::expected<std::uint64_t, std::string> id = hash_file("/proc/self/exe");
    return id;
}

// ===== the modes: each a camera and render options ==============================================

// The scene's camera as `render --camera TYPE` makes it (camera_overrides.h: a pinhole or a
// thin lens drops the lens's stop shape; its note is not printed here).
tl::expected<SceneCamera, std::string> camera_of_type(const Scene& s, camera::CameraType type,
                                                      const LensSourceOptions& options = {}) {
    camera::CameraConfig c = s.camera;
    camera::FilmConfig film = s.film;
    camera::CameraOverrides o;
    o.type = type;
    if (auto notes = camera::apply_overrides(c, film, o, {}, s.file); !notes)
        return tl::unexpected(notes.error());
    return make_scene_camera(c, film, s.file, options);
}

tl::expected<SceneCamera, std::string> pinhole_camera(const Scene& s) {
    return camera_of_type(s, camera::CameraType::pinhole);
}

tl::expected<SceneCamera, std::string> thin_lens_camera(const Scene& s) {
    return camera_of_type(s, camera::CameraType::thin_lens);
}

tl::expected<SceneCamera, std::string> live_camera(const Scene& s, camera::SamplePlan plan) {
    LensSourceOptions options;
    options.cache = "off";
    options.plan = plan;
    return camera_of_type(s, camera::CameraType::realistic, options);
}

tl::expected<SceneCamera, std::string> cached_camera(const Scene& s, camera::SamplePlan plan,
                                                     const std::string& cache_file) {
    LensSourceOptions options;
    options.cache = cache_file;
    options.plan = plan;
    auto cam = camera_of_type(s, camera::CameraType::realistic, options);
    if (!cam) return cam;
    const auto* source = std::get_if<LensSource>(&cam->model);
    if (source == nullptr || source->source != LensRaySource::cached) {
        std::string why;
        for (const std::string& n : cam->notes) why += (why.empty() ? "" : "; ") + n;
        return tl::unexpected(
            fmt::format("{}: the cache {} was not used ({}): a cached mode must not fall back to "
                        "live tracing",
                        s.file, cache_file, why));
    }
    return cam;
}

tl::expected<SceneCamera, std::string> mode_camera(BenchMode mode, const Scene& s,
                                                   const std::string& cache_file) {
    switch (mode) {
        case BenchMode::pinhole:
            return pinhole_camera(s);
        case BenchMode::thin_lens:
            return thin_lens_camera(s);
        case BenchMode::live_pixel:
        case BenchMode::adaptive_live_pixel:
            return live_camera(s, camera::SamplePlan::pixel);
        case BenchMode::live_radial:
            return live_camera(s, camera::SamplePlan::radial);
        case BenchMode::cached_pixel:
        case BenchMode::adaptive_cached_pixel:
        case BenchMode::cached_radial:
        case BenchMode::adaptive_cached_radial:
            return cached_camera(s, sample_plan(mode), cache_file);
    }
    return tl::unexpected(std::string("unknown bench mode"));
}

RenderOptions uniform_options(int threads) {
    RenderOptions o;
    o.threads = threads;
    return o;
}

RenderOptions adaptive_options(int threads, double target_error, int min_spp) {
    RenderOptions o;
    o.threads = threads;
    o.adaptive.enabled = true;
    o.adaptive.target_error = target_error;
    o.adaptive.min_spp = min_spp;
    return o;
}

// One point of a mode's curve.
struct RunPoint {
    int spp = 0;  // film spp: uniform spp, or adaptive max
    std::optional<double> target_error;
};

std::vector<RunPoint> run_points(BenchMode mode, const BenchSettings& s) {
    std::vector<RunPoint> points;
    if (is_adaptive(mode))
        for (double t : s.adaptive_targets) points.push_back({s.adaptive_max_spp, t});
    else
        for (int spp : s.uniform_spp) points.push_back({spp, std::nullopt});
    return points;
}

// ===== scenes, caches, references ===============================================================

struct BenchScene {
    std::string path;
    Scene scene;              // film at the bench's resolution
    camera::FilmConfig film;  // that film, as loaded (spp and seed of the scene)
};

tl::expected<BenchScene, std::string> load_bench_scene(const std::string& path, int width) {
    auto loaded = load_scene(path);
    if (!loaded) return tl::unexpected(loaded.error());
    BenchScene b{path, std::move(*loaded), {}};
    Scene& s = b.scene;
    if (s.camera.lens_path.empty())
        return tl::unexpected(fmt::format(
            "{}: camera.lens: the bench compares cameras against the lens's image; this scene "
            "names no lens",
            path));
    // --width as render applies it: the film keeps its aspect (camera/camera_overrides.h)
    camera::FilmOverrides film;
    film.width = width;
    if (auto applied = camera::apply_overrides(s.camera, s.film, {}, film, path); !applied)
        return tl::unexpected(applied.error());
    s.camera.focal_length_mm.reset();  // pinhole / thin lens take the lens's EFL
    b.film = s.film;
    return b;
}

tl::expected<BakeRecord, std::string> bake_for(const BenchScene& b, const BenchSettings& settings,
                                               camera::SamplePlan layout, int spp) {
    camera::FilmConfig film = b.film;
    film.spp = spp;
    const auto t0 = Clock::now();
    auto lens = camera::make_live_lens(camera::lens_setup(b.scene.camera, film));
    if (!lens) return tl::unexpected(fmt::format("{}: {}", b.path, lens.error()));
    const double setup_s = seconds_since(t0);
    auto key = cache::make_cache_key(*lens, spp, film.seed, layout);
    if (!key) return tl::unexpected(key.error());
    const std::string path =
        (fs::path(settings.out_dir) / "caches" / cache::cache_file_name(*key)).string();
    std::error_code ec;
    fs::create_directories(fs::path(path).parent_path(), ec);
    auto baked = cache::bake_cache(*lens, *key, path);
    if (!baked) return tl::unexpected(baked.error());
    BakeRecord r;
    r.scene = b.scene.name;
    r.layout = layout;
    r.spp = spp;
    r.path = baked->path;
    r.rays = baked->header.record_count;
    r.file_bytes = baked->file_bytes;
    r.lens_setup_s = setup_s;
    r.bake_s = baked->seconds;
    return r;
}

// The reference's seed: another stream than the runs' (the scene's seed), so that the error of a
// run is not lowered by sharing its first samples with the reference.
constexpr std::uint64_t kReferenceSeedOffset = 1000003;

tl::expected<ReferenceRecord, std::string> reference_for(BenchScene& b,
                                                         const BenchSettings& settings,
                                                         image::Image& out) {
    Scene& s = b.scene;
    ReferenceRecord r;
    r.scene = s.name;
    r.spp = settings.reference_spp;
    r.seed = b.film.seed + kReferenceSeedOffset;

    // --- the key: every input of the image, and the binary that renders it ----------------------
    auto scene_hash = hash_file(b.path);
    if (!scene_hash) return tl::unexpected(scene_hash.error());
    auto lens_hash = hash_file(s.camera.lens_path);
    if (!lens_hash) return tl::unexpected(lens_hash.error());
    std::string meshes;
    for (const TriangleMesh& m : s.meshes) {
        auto h = hash_file(m.path);
        if (!h) return tl::unexpected(h.error());
        meshes += fmt::format(" {:016x}", *h);
    }
    auto build = build_id();
    if (!build) return tl::unexpected(build.error());
    // contents, not paths: the same scene named another way keeps its reference
    const std::string key_text = fmt::format(
        "lensbake bench reference 1\nscene {:016x}\nlens {:016x}\nmeshes{}\n"
        "camera realistic, live, pixel plan, uniform\nwidth {}\nheight {}\nspp {}\nseed {}\n"
        "build {:016x}\n",
        *scene_hash, *lens_hash, meshes, s.film.width, s.film.height, r.spp, r.seed, *build);
    r.key = fmt::format("{:016x}", hash_bytes(key_text));
    const fs::path dir = fs::path(settings.out_dir) / "references";
    const fs::path path = dir / fmt::format("{}-{}.exr", s.name, r.key);
    r.path = path.string();

    // --- reuse it when the key matches
    // ------------------------------------------------------------
    std::error_code ec;
    if (fs::exists(path, ec)) {
        auto image = image::read_image(r.path);
        if (image && image->width == s.film.width && image->height == s.film.height) {
            out = std::move(*image);
            r.reused = true;
            return r;
        }
    }

    // --- or render it
    // -----------------------------------------------------------------------------
    fs::create_directories(dir, ec);
    if (ec) return tl::unexpected(fmt::format("{}: cannot create: {}", dir.string(), ec.message()));
    s.film = b.film;
    s.film.spp = r.spp;
    s.film.seed = r.seed;
    const auto t0 = Clock::now();
    auto cam = live_camera(s, camera::SamplePlan::pixel);
    if (!cam) return tl::unexpected(cam.error());
    auto rendered = render(s, *cam, uniform_options(settings.threads));
    s.film = b.film;
    if (!rendered) return tl::unexpected(rendered.error());
    r.seconds = seconds_since(t0);
    if (auto w = image::write_image(r.path, rendered->image); !w) return tl::unexpected(w.error());
    std::string mesh_paths;
    for (const TriangleMesh& m : s.meshes) mesh_paths += " " + m.path;
    const std::string sidecar = fmt::format(
        "{}# hashed above; the files were:\n# scene {}\n"
        "# lens {}\n# meshes{}\n",
        key_text, b.path, s.camera.lens_path, mesh_paths);
    if (auto w = write_file(dir / fmt::format("{}-{}.key.txt", s.name, r.key), sidecar); !w)
        return tl::unexpected(w.error());
    out = std::move(rendered->image);
    return r;
}

// ===== one run: a mode at one point, rendered `repeats` times ===================================

// CPU time of this process (every thread), user + system.
double process_cpu_seconds() {
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    const auto sec = [](const timeval& t) {
        return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
    };
    return sec(u.ru_utime) + sec(u.ru_stime);
}

// /proc/cpuinfo's "model name" (what lscpu prints as Model name).
std::string cpu_model_name() {
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);)
        if (line.starts_with("model name")) {
            const std::size_t colon = line.find(':');
            if (colon != std::string::npos) {
                std::string name = line.substr(colon + 1);
                name.erase(0, name.find_first_not_of(' '));
                return name;
            }
        }
    return "unknown CPU";
}

// The 1-minute load average (the cores are shared: it says how much the wall times suffer).
double load_average() {
    double load = 0.0;
    std::ifstream in("/proc/loadavg");
    in >> load;
    return load;
}

// A run in progress: its settings, and what its repetitions have measured so far.
struct RunJob {
    BenchMode mode = BenchMode::live_pixel;
    RunPoint point;
    std::string cache_file;
    BenchRun run;
    std::vector<double> setups, builds, cpus, loads;
    std::uint64_t image_hash = 0;
};

// One repetition of a job: the camera (timed), the render, its stats; the first repetition also
// measures the error, later ones check that they made the same image.
tl::expected<void, std::string> render_once(BenchScene& b, RunJob& job,
                                            const image::Image& reference,
                                            const BenchSettings& settings) {
    Scene& s = b.scene;
    s.film = b.film;
    s.film.spp = job.point.spp;
    const RenderOptions options =
        job.point.target_error
            ? adaptive_options(settings.threads, *job.point.target_error, settings.adaptive_min_spp)
            : uniform_options(settings.threads);
    BenchRun& run = job.run;
    const bool first = run.times_s.empty();
    job.loads.push_back(load_average());
    const auto t0 = Clock::now();
    auto cam = mode_camera(job.mode, s, job.cache_file);
    if (!cam) return tl::unexpected(cam.error());
    job.setups.push_back(seconds_since(t0));
    const double cpu0 = process_cpu_seconds();
    auto rendered = render(s, *cam, options);
    job.cpus.push_back(process_cpu_seconds() - cpu0);
    s.film = b.film;
    if (!rendered) return tl::unexpected(rendered.error());
    auto again = prepare_rerender(*cam);
    if (!again) return tl::unexpected(again.error());
    if (*again)
        return tl::unexpected(fmt::format("{}: {}: the cache {} failed while rendering ({})",
                                          b.path, to_string(job.mode), job.cache_file,
                                          cache_summary(*cam)));
    const RenderStats& st = rendered->stats;
    run.times_s.push_back(st.render_seconds);
    job.builds.push_back(st.build_seconds);
    const image::Image& im = rendered->image;
    const std::uint64_t hash = XXH3_64bits(im.pixels.data(), im.pixels.size() * sizeof(glm::vec3));
    if (first) {
        run.scene = s.name;
        run.mode = job.mode;
        run.spp = job.point.spp;
        run.target_error = job.point.target_error.value_or(0.0);
        run.min_spp = job.point.target_error ? settings.adaptive_min_spp : 0;
        run.width = im.width;
        run.height = im.height;
        run.rays = st.rays;
        run.camera_rays = st.camera_rays;
        run.mean_spp = st.mean_spp;
        run.converged_fraction = st.converged_fraction;
        run.threads = st.threads;
        job.image_hash = hash;
        auto rmse = image::rmse(im, reference);
        if (!rmse) return tl::unexpected(rmse.error());
        auto relmse = image::relmse(im, reference, settings.relmse_eps);
        if (!relmse) return tl::unexpected(relmse.error());
        run.rmse = *rmse;
        run.relmse = *relmse;
    } else if (hash != job.image_hash || st.rays != run.rays) {
        return tl::unexpected(fmt::format(
            "{}: {}: repetition {} made another image than the first: the renderer is not "
            "deterministic, and the time would not belong to one image",
            b.path, to_string(job.mode), run.times_s.size()));
    }
    return {};
}

void finish_job(RunJob& job) {
    BenchRun& run = job.run;
    run.time_s = median(run.times_s);
    run.setup_s = median(job.setups);
    run.build_s = median(job.builds);
    run.cpu_s = median(job.cpus);
    run.load_average = median(job.loads);
}

// ===== the summary ==============================================================================

// What a curve's points measure: time on the wall (the measure) or in CPU (all threads
// of the process, which the other users of shared cores disturb much less); error as RMSE or
// relMSE.
enum class TimeAxis { wall, cpu };
enum class ErrorAxis { rmse, relmse };

std::vector<ErrorTime> curve_of(std::span<const BenchRun> runs, const std::string& scene,
                                BenchMode mode, TimeAxis time = TimeAxis::wall,
                                ErrorAxis error = ErrorAxis::rmse) {
    std::vector<ErrorTime> c;
    for (const BenchRun& r : runs)
        if (r.scene == scene && r.mode == mode)
            c.push_back({error == ErrorAxis::rmse ? r.rmse : r.relmse,
                         time == TimeAxis::wall ? r.time_s : r.cpu_s});
    return c;
}

struct Comparison {
    const char* what;
    BenchMode faster;
    BenchMode baseline;
};

constexpr Comparison kComparisons[] = {
    {"cached vs live, uniform, pixel plan", BenchMode::cached_pixel, BenchMode::live_pixel},
    {"cached vs live, uniform, radial plan", BenchMode::cached_radial, BenchMode::live_radial},
    {"cached vs live, adaptive, pixel plan", BenchMode::adaptive_cached_pixel,
     BenchMode::adaptive_live_pixel},
    {"radial vs pixel plan, live, uniform", BenchMode::live_radial, BenchMode::live_pixel},
    {"adaptive vs uniform, live, pixel plan", BenchMode::adaptive_live_pixel,
     BenchMode::live_pixel},
    {"adaptive vs uniform, pixel cache", BenchMode::adaptive_cached_pixel, BenchMode::cached_pixel},
    {"both: cached adaptive (pixel) vs live uniform", BenchMode::adaptive_cached_pixel,
     BenchMode::live_pixel},
    {"both: cached adaptive (radial) vs live uniform", BenchMode::adaptive_cached_radial,
     BenchMode::live_pixel},
};

// Issue 5's target for both techniques together on Figure 12 (reported for every scene).
constexpr double kTargetSpeedup = 3.0;

// Below this an equal-error speedup is within the timing noise of shared cores: "does not pay".
constexpr double kPaysAbove = 1.1;

bool has_mode(const BenchSettings& s, BenchMode m) {
    return std::find(s.modes.begin(), s.modes.end(), m) != s.modes.end();
}

std::optional<EqualErrorSpeedup> compare(std::span<const BenchRun> runs, const std::string& scene,
                                         const Comparison& c, TimeAxis time, ErrorAxis error) {
    return equal_error_speedup(curve_of(runs, scene, c.baseline, time, error),
                               curve_of(runs, scene, c.faster, time, error));
}

std::string speedup_cell(const std::optional<EqualErrorSpeedup>& s) {
    if (!s) return "no overlap";
    if (s->speedup.size() == 1) return fmt::format("{:.2f}x", s->geo_mean);
    return fmt::format("{:.2f}x ({:.2f} - {:.2f})", s->geo_mean, s->min, s->max);
}

// Pays when wall and CPU time both say so; does not when neither does; else the noise decides.
std::string verdict(const std::optional<EqualErrorSpeedup>& wall,
                    const std::optional<EqualErrorSpeedup>& cpu) {
    if (!wall || !cpu) return "-";
    const bool w = wall->geo_mean >= kPaysAbove, c = cpu->geo_mean >= kPaysAbove;
    if (w && c) return "pays";
    if (!w && !c) return "**does not pay**";
    return "unclear (wall and CPU time disagree)";
}

std::string scene_summary(const std::string& scene, std::span<const BenchRun> all_runs,
                          const ReferenceRecord& ref, const BenchSettings& settings) {
    std::vector<BenchRun> runs;
    for (const BenchRun& r : all_runs)
        if (r.scene == scene) runs.push_back(r);
    if (runs.empty()) return {};
    std::vector<double> loads;
    for (const BenchRun& r : runs) loads.push_back(r.load_average);
    std::string md = fmt::format("### {} ({} x {} px, {} threads)\n\n", scene, runs[0].width,
                                 runs[0].height, runs[0].threads);
    md += fmt::format(
        "Reference: realistic camera traced live, pixel plan, {} spp, seed {} ({}). Load "
        "average during the runs: median {:.1f}, {:.1f} - {:.1f}.\n\n",
        ref.spp, ref.seed, ref.reused ? "reused" : fmt::format("rendered in {:.1f} s", ref.seconds),
        median(loads), *std::min_element(loads.begin(), loads.end()),
        *std::max_element(loads.begin(), loads.end()));

    md +=
        "| comparison | faster | baseline | wall time at equal RMSE | CPU time at equal RMSE | "
        "wall time at equal relMSE | RMSE compared (points) | verdict |\n"
        "|---|---|---|---|---|---|---|---|\n";
    for (const Comparison& c : kComparisons) {
        if (!has_mode(settings, c.faster) || !has_mode(settings, c.baseline)) continue;
        const auto wall = compare(runs, scene, c, TimeAxis::wall, ErrorAxis::rmse);
        const auto cpu = compare(runs, scene, c, TimeAxis::cpu, ErrorAxis::rmse);
        const auto rel = compare(runs, scene, c, TimeAxis::wall, ErrorAxis::relmse);
        md += fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", c.what,
                          to_string(c.faster), to_string(c.baseline), speedup_cell(wall),
                          speedup_cell(cpu), speedup_cell(rel),
                          wall ? fmt::format("{:.3g} - {:.3g} ({})", wall->errors.front(),
                                             wall->errors.back(), wall->errors.size())
                               : std::string("-"),
                          verdict(wall, cpu));
    }

    // --- both techniques together, split into their parts at the same errors -------------------
    for (BenchMode both : {BenchMode::adaptive_cached_pixel, BenchMode::adaptive_cached_radial}) {
        if (!has_mode(settings, both) || !has_mode(settings, BenchMode::live_pixel) ||
            !has_mode(settings, BenchMode::adaptive_live_pixel))
            continue;
        for (TimeAxis axis : {TimeAxis::wall, TimeAxis::cpu}) {
            const auto lu = curve_of(runs, scene, BenchMode::live_pixel, axis);
            const auto la = curve_of(runs, scene, BenchMode::adaptive_live_pixel, axis);
            const auto ca = curve_of(runs, scene, both, axis);
            // at the cached adaptive runs whose RMSE all three curves reach
            std::vector<double> at;
            for (const ErrorTime& p : ca)
                if (time_at_error(lu, p.error) && time_at_error(la, p.error)) at.push_back(p.error);
            const auto total = equal_error_speedup(lu, ca, at);
            const auto adaptive = equal_error_speedup(lu, la, at);
            const auto cached = equal_error_speedup(la, ca, at);
            const char* axis_name = axis == TimeAxis::wall ? "wall" : "CPU";
            if (!total || !adaptive || !cached) {
                md += fmt::format(
                    "\n{} vs live-pixel ({} time): the curves do not overlap in "
                    "RMSE.\n",
                    to_string(both), axis_name);
                continue;
            }
            const double lt = std::log(total->geo_mean);
            const auto share = [&](double part) {
                return lt != 0.0
                           ? fmt::format("{:.0f} % of the log speedup", 100.0 * std::log(part) / lt)
                           : std::string("-");
            };
            md += fmt::format(
                "\n{} vs live-pixel, {} time, at the {} RMSE values {:.3g} - {:.3g}: **{:.2f}x** "
                "= adaptive sampling {:.2f}x (live-pixel -> adaptive-live-pixel; {}) x the cache "
                "{:.2f}x (adaptive-live-pixel -> {}; {}). The issue's target, at least {:g}x: "
                "{}.\n",
                to_string(both), axis_name, at.size(), at.front(), at.back(), total->geo_mean,
                adaptive->geo_mean, share(adaptive->geo_mean), cached->geo_mean, to_string(both),
                share(cached->geo_mean), kTargetSpeedup,
                total->geo_mean >= kTargetSpeedup ? "met" : "**not met**");
        }
    }

    // --- the wrong cameras: fast, but their error stops falling ---------------------------------
    const auto extreme = [&](BenchMode m, bool most) -> const BenchRun* {
        const BenchRun* best = nullptr;
        for (const BenchRun& r : runs)
            if (r.mode == m && (!best || (most ? r.spp > best->spp : r.spp < best->spp))) best = &r;
        return best;
    };
    const BenchRun* live_low = extreme(BenchMode::live_pixel, false);
    const BenchRun* live_high = extreme(BenchMode::live_pixel, true);
    // the samples live-pixel needs for an RMSE: its (RMSE, spp) points interpolated in log-log
    std::vector<ErrorTime> live_spp;
    for (const BenchRun& r : runs)
        if (r.mode == BenchMode::live_pixel)
            live_spp.push_back({r.rmse, static_cast<double>(r.spp)});
    bool header = false;
    for (BenchMode m : {BenchMode::pinhole, BenchMode::thin_lens}) {
        const BenchRun* r0 = extreme(m, false);
        const BenchRun* r = extreme(m, true);
        if (!r || !r0 || !live_low || !live_high) continue;
        if (!header) {
            md +=
                "\n| camera (no lens: the wrong image) | RMSE at fewest / most spp | relMSE at "
                "most | wall time at most | live-pixel RMSE at fewest / most spp | live-pixel "
                "reaches the camera's RMSE at most spp at |\n"
                "|---|---|---|---|---|---|\n";
            header = true;
        }
        std::string reach;
        if (const auto spp = time_at_error(live_spp, r->rmse))
            reach = fmt::format("{:.0f} spp", *spp);
        else if (r->rmse > live_low->rmse)
            reach = fmt::format("fewer than {} spp (its fewest)", live_low->spp);
        else
            reach = fmt::format("more than {} spp (its most)", live_high->spp);
        md += fmt::format(
            "| {} | {:.4g} ({} spp) / {:.4g} ({} spp) | {:.4g} | {:.3f} s | {:.4g} ({} spp) / "
            "{:.4g} ({} spp) | {} |\n",
            to_string(m), r0->rmse, r0->spp, r->rmse, r->spp, r->relmse, r->time_s, live_low->rmse,
            live_low->spp, live_high->rmse, live_high->spp, reach);
    }
    return md + "\n";
}

std::string cross_scene_table(std::span<const BenchRun> runs, std::span<const std::string> scenes,
                              const BenchSettings& settings, TimeAxis axis) {
    const Comparison cols[] = {
        {"cached / live, pixel", BenchMode::cached_pixel, BenchMode::live_pixel},
        {"cached / live, radial", BenchMode::cached_radial, BenchMode::live_radial},
        {"cached / live, adaptive", BenchMode::adaptive_cached_pixel,
         BenchMode::adaptive_live_pixel},
        {"adaptive / uniform, live", BenchMode::adaptive_live_pixel, BenchMode::live_pixel},
        {"cached adaptive pixel / live uniform", BenchMode::adaptive_cached_pixel,
         BenchMode::live_pixel},
        {"cached adaptive radial / live uniform", BenchMode::adaptive_cached_radial,
         BenchMode::live_pixel},
    };
    std::string md = "| scene |";
    std::string rule = "|---|";
    for (const Comparison& c : cols) {
        if (!has_mode(settings, c.faster) || !has_mode(settings, c.baseline)) continue;
        md += fmt::format(" {} |", c.what);
        rule += "---|";
    }
    md += "\n" + rule + "\n";
    for (const std::string& scene : scenes) {
        md += fmt::format("| {} |", scene);
        for (const Comparison& c : cols) {
            if (!has_mode(settings, c.faster) || !has_mode(settings, c.baseline)) continue;
            md +=
                fmt::format(" {} |", speedup_cell(compare(runs, scene, c, axis, ErrorAxis::rmse)));
        }
        md += "\n";
    }
    return md;
}

tl::expected<std::string, std::string> scene_plot(const std::string& scene,
                                                  std::span<const BenchRun> runs,
                                                  const ReferenceRecord& ref,
                                                  const BenchSettings& settings) {
    LogLogPlot plot;
    int w = 0, h = 0, threads = 0;
    for (BenchMode m : settings.modes) {
        PlotSeries s;
        s.name = to_string(m);
        if (!is_realistic(m)) s.name += " (no lens)", s.dashed = true;
        for (const BenchRun& r : runs)
            if (r.scene == scene && r.mode == m) {
                s.points.push_back({r.time_s, r.rmse});
                w = r.width, h = r.height, threads = r.threads;
            }
        if (!s.points.empty()) plot.series.push_back(std::move(s));
    }
    plot.title = fmt::format("{}: time against error", scene);
    plot.subtitle = fmt::format(
        "{} x {} px, {} threads; time: tracing, median of {} (camera set-up, scene build and "
        "cache bake apart)\nRMSE against a live realistic reference at {} spp; pinhole and "
        "thin lens (dashed) against it too: fast but wrong",
        w, h, threads, settings.repeats, ref.spp);
    plot.x_label = "time (s), log";
    plot.y_label = "RMSE against the reference, log";
    return loglog_svg(plot);
}

std::string caches_csv(std::span<const BakeRecord> bakes) {
    std::string out = "scene,layout,spp,rays,file_bytes,lens_setup_s,bake_s,path\n";
    for (const BakeRecord& b : bakes)
        out +=
            fmt::format("{},{},{},{},{},{:.6f},{:.6f},{}\n", b.scene, camera::to_string(b.layout),
                        b.spp, b.rays, b.file_bytes, b.lens_setup_s, b.bake_s, b.path);
    return out;
}

tl::expected<void, std::string> check_settings(const BenchSettings& s) {
    const auto bad = [](const std::string& m) { return tl::unexpected(m); };
    if (s.scenes.empty()) return bad("no scenes");
    if (s.width < 1 || s.width > 16384) return bad(fmt::format("--width {}: 1 to 16384", s.width));
    if (s.uniform_spp.empty()) return bad("--spp: no sample counts");
    for (int spp : s.uniform_spp)
        if (spp < 1) return bad(fmt::format("--spp: {} is not a positive sample count", spp));
    if (s.adaptive_targets.empty()) return bad("--targets: no error targets");
    for (double t : s.adaptive_targets)
        if (!(t > 0.0)) return bad(fmt::format("--targets: {} is not a positive target", t));
    if (s.adaptive_min_spp < 1 || s.adaptive_min_spp > s.adaptive_max_spp)
        return bad(fmt::format("--min-spp {} must lie in [1, --max-spp {}]", s.adaptive_min_spp,
                               s.adaptive_max_spp));
    if (s.reference_spp < 1) return bad("--reference-spp must be positive");
    if (s.modes.empty()) return bad("--modes: no modes");
    if (!(s.relmse_eps > 0.0)) return bad("relMSE eps must be positive");
    return {};
}

}  // namespace

// ===== the bench ================================================================================

tl::expected<BenchReport, std::string> run_benchmark(const BenchSettings& settings) {
    if (auto ok = check_settings(settings); !ok) return tl::unexpected(ok.error());
    const auto say = [&](const std::string& m) {
        if (settings.on_message) settings.on_message(m);
    };
    BenchReport report;
    std::error_code ec;
    fs::create_directories(settings.out_dir, ec);
    if (ec)
        return tl::unexpected(
            fmt::format("{}: cannot create the folder: {}", settings.out_dir, ec.message()));
    std::vector<std::string> scene_names;
    std::string per_scene;

    for (const std::string& path : settings.scenes) {
        auto loaded = load_bench_scene(path, settings.width);
        if (!loaded) return tl::unexpected(loaded.error());
        BenchScene& b = *loaded;
        const std::string& name = b.scene.name;
        if (std::find(scene_names.begin(), scene_names.end(), name) != scene_names.end())
            return tl::unexpected(
                fmt::format("{}: a scene named {} is in the bench twice", path, name));
        scene_names.push_back(name);

        // --- reference -----------------------------------------------------------------------
        image::Image reference;
        auto ref = reference_for(b, settings, reference);
        if (!ref) return tl::unexpected(ref.error());
        say(fmt::format("{}: reference {} ({})", name, ref->path,
                        ref->reused ? "reused: its inputs have not changed"
                                    : fmt::format("rendered in {:.1f} s", ref->seconds)));
        report.references.push_back(*ref);

        // --- caches: one per layout and sample count a cached mode renders -------------------
        std::map<std::pair<camera::SamplePlan, int>, std::string> caches;
        for (BenchMode m : settings.modes) {
            const auto layout = cache_layout(m);
            if (!layout) continue;
            for (const RunPoint& p : run_points(m, settings)) {
                const auto key = std::make_pair(*layout, p.spp);
                if (caches.count(key)) continue;
                auto baked = bake_for(b, settings, *layout, p.spp);
                if (!baked) return tl::unexpected(baked.error());
                say(
                    fmt::format("{}: baked {} cache, {} spp: {} rays, {:.1f} MB, {:.2f} s "
                                "(lens set-up {:.2f} s before it)",
                                name, camera::to_string(*layout), p.spp, baked->rays,
                                static_cast<double>(baked->file_bytes) * 1e-6, baked->bake_s,
                                baked->lens_setup_s));
                caches[key] = baked->path;
                report.bakes.push_back(*baked);
            }
        }

        // --- runs: repetition by repetition, every job once in each (forward, then backward),
        // so that a burst of load from the shared cores falls on all modes alike ------------------
        std::vector<RunJob> jobs;
        for (BenchMode m : settings.modes)
            for (const RunPoint& p : run_points(m, settings)) {
                RunJob job;
                job.mode = m;
                job.point = p;
                if (const auto layout = cache_layout(m))
                    job.cache_file = caches.at({*layout, p.spp});
                jobs.push_back(std::move(job));
            }
        const int repeats = std::max(1, settings.repeats);
        for (int rep = 0; rep < repeats; ++rep) {
            say(fmt::format("{}: repetition {} of {}: {} runs", name, rep + 1, repeats,
                            jobs.size()));
            for (std::size_t k = 0; k < jobs.size(); ++k) {
                RunJob& job = jobs[rep % 2 == 0 ? k : jobs.size() - 1 - k];
                if (auto done = render_once(b, job, reference, settings); !done)
                    return tl::unexpected(done.error());
            }
        }
        for (RunJob& job : jobs) {
            finish_job(job);
            const BenchRun& run = job.run;
            say(fmt::format(
                "{}: {:<22} {} | {:.3f} s (median of {}; cpu {:.3f} s; set-up {:.3f} s) | "
                "{:.2f} M rays | RMSE {:.4g} | relMSE {:.4g}",
                name, to_string(job.mode),
                job.point.target_error ? fmt::format("target {:<5g} mean {:6.1f} spp",
                                                     *job.point.target_error, run.mean_spp)
                                       : fmt::format("{:<4} spp{:18}", job.point.spp, ""),
                run.time_s, run.times_s.size(), run.cpu_s, run.setup_s,
                static_cast<double>(run.rays) * 1e-6, run.rmse, run.relmse));
            report.runs.push_back(run);
        }

        // --- plot, summary -------------------------------------------------------------------
        auto svg = scene_plot(name, report.runs, *ref, settings);
        if (!svg) return tl::unexpected(svg.error());
        const fs::path plot_path = fs::path(settings.out_dir) / (name + ".svg");
        if (auto w = write_file(plot_path, *svg); !w) return tl::unexpected(w.error());
        report.plot_paths.push_back(plot_path.string());
        per_scene += scene_summary(name, report.runs, *ref, settings);

        if (!settings.keep_caches)
            for (const auto& [key, file] : caches) fs::remove(file, ec);
    }

    // --- files ----------------------------------------------------------------------------------
    const fs::path dir(settings.out_dir);
    report.csv_path = (dir / "bench.csv").string();
    if (auto w = write_file(report.csv_path, bench_csv(report.runs, settings.relmse_eps)); !w)
        return tl::unexpected(w.error());
    report.caches_csv_path = (dir / "caches.csv").string();
    if (auto w = write_file(report.caches_csv_path, caches_csv(report.bakes)); !w)
        return tl::unexpected(w.error());
    report.summary_markdown = fmt::format(
        "Machine: {}, {} hardware threads; renderer threads: {}.\n\n"
        "Speedups at equal error: the baseline's time at the faster mode's error, interpolated "
        "linearly in (log error, log time) between the baseline's two runs that bracket it, over "
        "the faster mode's runs inside the baseline's error range (no extrapolation); geometric "
        "mean, min - max in brackets. Time: tracing time, median of {} renders (wall), or the "
        "CPU time of render() (all threads), median. \"does not pay\": below {:.1f}x.\n\n"
        "Wall time at equal RMSE:\n\n{}\nCPU time at equal RMSE:\n\n{}\n{}",
        cpu_model_name(), std::thread::hardware_concurrency(),
        settings.threads > 0 ? fmt::to_string(settings.threads) : std::string("every core"),
        settings.repeats, kPaysAbove,
        cross_scene_table(report.runs, scene_names, settings, TimeAxis::wall),
        cross_scene_table(report.runs, scene_names, settings, TimeAxis::cpu), per_scene);
    report.summary_path = (dir / "summary.md").string();
    if (auto w = write_file(report.summary_path, report.summary_markdown); !w)
        return tl::unexpected(w.error());
    return report;
}

// ===== the command line =========================================================================

namespace {

int bench_command(int argc, char** argv) {
    CLI::App app{
        "render bench: run time against error of every camera mode, against a "
        "high-sample live reference (docs/BENCHMARKS.md)"};
    app.name("render bench");
    std::vector<std::string> scenes, mode_names;
    bool quick = false;
    std::optional<std::string> out;
    std::optional<int> width, max_spp, min_spp, reference_spp, repeats, threads;
    std::optional<std::vector<int>> spp;
    std::optional<std::vector<double>> targets;
    bool keep_caches = false;
    app.add_option("scenes", scenes,
                   "scene files (default: Figure 12, the bunnies, the spectral, aspheric and "
                   "hexagonal-stop scenes)");
    app.add_flag("--quick", quick,
                 "small settings: under two minutes on two cores (CI smoke test)");
    app.add_option("--out", out, "output folder (default out/bench, --quick: out/bench-quick)");
    app.add_option("--width", width, "image width, px (default 128; --quick 48)")
        ->check(CLI::Range(1, 16384));
    app.add_option("--spp", spp, "uniform sample counts, comma separated")->delimiter(',');
    app.add_option("--targets", targets, "adaptive error targets, comma separated")->delimiter(',');
    app.add_option("--max-spp", max_spp, "adaptive: most samples per pixel")
        ->check(CLI::Range(1, 1000000));
    app.add_option("--min-spp", min_spp, "adaptive: fewest samples per pixel")
        ->check(CLI::Range(1, 1000000));
    app.add_option("--reference-spp", reference_spp, "reference samples per pixel")
        ->check(CLI::Range(1, 10000000));
    app.add_option("--repeats", repeats, "renders per run; the median time is kept (default 3)")
        ->check(CLI::Range(1, 1000));
    app.add_option("--modes", mode_names, "modes, comma separated (default all)")->delimiter(',');
    app.add_option("--threads", threads, "renderer threads (default: every core)")
        ->check(CLI::Range(1, 4096));
    app.add_flag("--keep-caches", keep_caches, "keep the baked caches in OUT/caches");
    std::vector<std::string> regimes;
    app.add_option("--regimes", regimes,
                   "what to run, comma separated: curve (time against error), preview (320x180, "
                   "16 spp), final (1920x1080, 16 spp), workflow (one lens, six scenes); default "
                   "all, --quick: curve,preview")
        ->delimiter(',')
        ->check(CLI::IsMember({"curve", "preview", "final", "workflow"}));
    if (const auto done = config::parse_command_line(app, argc, argv, "render bench")) return *done;
    const auto fail = [](const std::string& m) {
        fmt::print(stderr, "render bench: {}\n", m);
        return 1;
    };

    BenchSettings s = quick ? quick_bench_settings() : BenchSettings{};
    if (regimes.empty())
        regimes = quick ? std::vector<std::string>{"curve", "preview"}
                        : std::vector<std::string>{"curve", "preview", "final", "workflow"};
    const auto wants = [&](const char* r) {
        return std::find(regimes.begin(), regimes.end(), r) != regimes.end();
    };
    EndToEndSettings e2e;
    if (scenes.empty()) {
        e2e.scenes =
            quick ? std::vector<EndToEndScene>{end_to_end_scenes().front()} : end_to_end_scenes();
        scenes = default_bench_scenes();
    } else {
        for (const std::string& p : scenes) {
            const std::string found = config::resolve_scene_path(p, ".");
            if (!found.empty())
                e2e.scenes.push_back({std::filesystem::path(found).stem().string(), found, {}});
        }
    }
    for (const std::string& p : scenes) {
        const std::string found = config::resolve_scene_path(p, ".");
        if (found.empty()) return fail(fmt::format("{}: scene file not found", p));
        s.scenes.push_back(found);
    }
    if (out) s.out_dir = *out;
    if (width) s.width = *width;
    if (spp) s.uniform_spp = *spp;
    if (targets) s.adaptive_targets = *targets;
    if (max_spp) s.adaptive_max_spp = *max_spp;
    if (min_spp) s.adaptive_min_spp = *min_spp;
    if (reference_spp) s.reference_spp = *reference_spp;
    if (repeats) s.repeats = *repeats;
    if (threads) s.threads = *threads;
    s.keep_caches = keep_caches;
    if (!mode_names.empty()) {
        s.modes.clear();
        for (const std::string& n : mode_names) {
            const auto m = bench_mode_from_string(n);
            if (!m) {
                std::string valid;
                for (std::string_view v : config::names(kBenchModeNames))
                    valid += fmt::format(" {}", v);
                return fail(fmt::format("--modes: unknown mode \"{}\" (valid:{})", n, valid));
            }
            s.modes.push_back(*m);
        }
    }
    s.on_message = [](const std::string& m) {
        fmt::print("{}\n", m);
        std::fflush(stdout);
    };

    const auto t0 = Clock::now();
    if (wants("curve")) {
        auto report = run_benchmark(s);
        if (!report) return fail(report.error());
        fmt::print("\n{}\n", report->summary_markdown);
        fmt::print("render bench: wrote {}, {}, {}", report->csv_path, report->caches_csv_path,
                   report->summary_path);
        for (const std::string& p : report->plot_paths) fmt::print(", {}", p);
        fmt::print(" in {:.1f} s\n", seconds_since(t0));
    }
    if (wants("preview"))
        e2e.regimes.push_back(quick ? EndToEndRegime{"preview", 160, 90, 16}
                                    : EndToEndRegime{"preview", 320, 180, 16});
    if (wants("final")) e2e.regimes.push_back({"final", 1920, 1080, 16});
    e2e.workflow = wants("workflow");
    if (!e2e.regimes.empty() || e2e.workflow) {
        const auto t1 = Clock::now();
        e2e.repeats = quick ? 1 : repeats.value_or(3);
        e2e.threads = s.threads;
        e2e.out_dir = s.out_dir;
        e2e.on_message = s.on_message;
        auto report = run_end_to_end(e2e);
        if (!report) return fail(report.error());
        fmt::print("\n{}\n", report->summary_markdown);
        fmt::print("render bench: wrote {}, {} in {:.1f} s\n", report->csv_path,
                   report->summary_path, seconds_since(t1));
    }
    return 0;
}

}  // namespace

int run_bench(int argc, char** argv) {
    try {
        return bench_command(argc, argv);
    } catch (const std::exception& e) {  // out of memory and the like: a message, not a crash
        fmt::print(stderr, "render bench: internal error: {}\n", e.what());
        return 1;
    }
}

}  // namespace lensbake::render
