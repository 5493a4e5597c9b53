// render: ray traces a scene file (docs/scene-format.md) through a pinhole, a thin lens or a
// real lens prescription traced live, and writes an EXR, PFM or PNG image.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/image/image_io.h"
#include "render/bench/bench.h"
#include "render/frame/progress.h"
#include "render/frame/renderer.h"
#include "render/camera/scene_camera.h"
#include "render/scene/scene_file.h"

namespace {

using namespace lensbake;

std::string lowercase_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return ext;
}

std::string millions(std::uint64_t n) {
    return fmt::format("{:.2f} M", static_cast<double>(n) * 1e-6);
}

}  // namespace

int run(int argc, char** argv) {
    const auto start = std::chrono::steady_clock::now();
    CLI::App app{"render: ray traces a scene through a pinhole, a thin lens or a real lens"};
    std::string scene_path, out_path, camera_type, lens_path;
    std::optional<int> width, height, spp, threads;
    std::optional<std::uint64_t> seed;
    std::optional<double> focus_m, aperture_mm, fstop, exposure;
    app.add_option("scene", scene_path, "scene file (JSON, docs/scene-format.md)")->required();
    app.add_option("--out", out_path, "output image: .exr, .pfm or .png (default out/<scene>.png)");
    app.add_option("--width", width, "image width in pixels")->check(CLI::Range(1, 16384));
    app.add_option("--height", height, "image height in pixels")->check(CLI::Range(1, 16384));
    auto* spp_option =
        app.add_option("--spp", spp, "camera samples per pixel")->check(CLI::Range(1, 1000000));
    app.add_option("--seed", seed, "seed of every random decision");
    app.add_option("--threads", threads, "threads (default: every core)")
        ->check(CLI::Range(1, 4096));
    app.add_option("--camera", camera_type, "camera model")
        ->check(CLI::IsMember({"realistic", "thinlens", "pinhole"}));
    app.add_option("--lens", lens_path, "lens file (.lens or pbrt .dat)");
    app.add_option("--focus", focus_m, "focus distance from the sensor, metres")
        ->check(CLI::PositiveNumber);
    auto* aperture_option = app.add_option("--aperture-mm", aperture_mm,
                                           "aperture diameter, mm (the diaphragm of a real lens)")
                                ->check(CLI::PositiveNumber);
    app.add_option("--fstop", fstop, "f-number")
        ->check(CLI::PositiveNumber)
        ->excludes(aperture_option);
    app.add_option("--exposure", exposure, "PNG exposure, stops");
    // the realistic camera's stop shape over the lens file's (optics/aperture_shape.h)
    std::optional<int> blades;
    std::optional<double> aperture_rotation, aperture_roundness;
    std::string aperture_mask;
    auto* blades_option =
        app.add_option("--blades", blades, "diaphragm blades: a polygonal stop (3-64)")
            ->check(CLI::Range(3, 64));
    app.add_option("--aperture-rotation", aperture_rotation,
                   "rotation of the blades or the mask, degrees");
    app.add_option("--aperture-roundness", aperture_roundness,
                   "blade curvature: 0 straight, 1 the circle")
        ->check(CLI::Range(0.0, 1.0));
    app.add_option("--aperture-mask", aperture_mask, "PNG mask of the stop, grey = transmission")
        ->excludes(blades_option);
    bool spectral = false;
    app.add_flag("--spectral", spectral,
                 "realistic camera: each sample at its own wavelength (chromatic aberration of a "
                 "lens with dispersion; docs/spectral.md)");
    // the realistic camera's rays: a lens cache or live tracing (render/camera/lens_source.h)
    render::LensSourceOptions lens_options;
    lens_options.cache = "auto";
    std::string plan_name = "pixel";
    auto* cache_option =
        app.add_option("--cache", lens_options.cache,
                       "lens cache: auto (the camera's in caches/, if baked), off, or a file")
            ->capture_default_str();
    auto* plan_option = app.add_option("--plan", plan_name, "realistic camera's sample plan")
                            ->check(CLI::IsMember({"pixel", "radial"}))
                            ->capture_default_str();
    // adaptive sampling (render/frame/adaptive.h, docs/adaptive-sampling.md)
    bool adaptive = false, aov = false;
    std::optional<double> target_error;
    std::optional<int> min_spp, max_spp;
    auto* adaptive_flag = app.add_flag(
        "--adaptive", adaptive,
        "adaptive sampling: each pixel stops when its relative error estimate is below "
        "--target-error");
    app.add_option("--target-error", target_error,
                   "adaptive: relative standard error at which a pixel stops (default 0.01)")
        ->check(CLI::NonNegativeNumber)
        ->needs(adaptive_flag);
    app.add_option("--min-spp", min_spp,
                   "adaptive: no pixel stops before this many samples (default 64)")
        ->check(CLI::Range(1, 1000000))
        ->needs(adaptive_flag);
    app.add_option("--max-spp", max_spp,
                   "adaptive: most samples per pixel (default: the scene's spp)")
        ->check(CLI::Range(1, 1000000))
        ->needs(adaptive_flag)
        ->excludes(spp_option);
    app.add_flag("--aov", aov,
                 "also write NAME.spp.png/.exr (samples per pixel) and NAME.error.png/.exr "
                 "(error estimate) beside the image");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 1;  // --help: 0; a bad command line: 1
    }

    const auto fail = [](const std::string& message) {
        fmt::print(stderr, "render: {}\n", message);
        return 1;
    };

    auto loaded = render::load_scene(scene_path);
    if (!loaded) return fail(loaded.error());
    render::Scene& scene = *loaded;

    // --- the command line overrides the scene file -------------------------------------------
    camera::CameraConfig& cam = scene.camera;
    camera::FilmConfig& film = scene.film;
    if (width || height) {
        // keep the sensor's width; its height follows the image (pixels are square)
        film.width = width.value_or(film.width);
        film.height = height.value_or(film.height);
        cam.sensor_height_mm = cam.sensor_width_mm * film.height / film.width;
    }
    if (spp) film.spp = *spp;
    if (max_spp) film.spp = *max_spp;  // adaptive: the passes and the cache key follow it
    if (seed) film.seed = *seed;
    if (exposure) film.exposure_stops = *exposure;
    if (!camera_type.empty()) cam.type = *config::from_name(camera::kCameraTypeNames, camera_type);
    if (!lens_path.empty()) {
        cam.lens_path = config::resolve_scene_path(lens_path, ".");
        if (cam.lens_path.empty())
            return fail(fmt::format("--lens: file not found: \"{}\"", lens_path));
    }
    if (focus_m) cam.focus_m = *focus_m;
    if (aperture_mm) cam.aperture_mm = *aperture_mm, cam.fstop.reset();
    if (fstop) cam.fstop = *fstop, cam.aperture_mm.reset();
    if (blades) cam.aperture.blades = *blades, cam.aperture.mask_path.clear();
    if (!aperture_mask.empty()) {
        cam.aperture.mask_path = config::resolve_scene_path(aperture_mask, ".");
        if (cam.aperture.mask_path.empty())
            return fail(fmt::format("--aperture-mask: file not found: \"{}\"", aperture_mask));
        cam.aperture.blades.reset(), cam.aperture.roundness.reset();
    }
    if (aperture_rotation) {
        if (!std::isfinite(*aperture_rotation))
            return fail(fmt::format("--aperture-rotation: expected a finite number of degrees, got "
                                    "{}",
                                    *aperture_rotation));
        cam.aperture.rotation_deg = *aperture_rotation;
    }
    if (aperture_roundness) cam.aperture.roundness = *aperture_roundness;
    if (spectral) cam.spectral = true;
    // a lens from the command line, or a realistic camera, fixes the focal length
    if (!lens_path.empty() || cam.type == camera::CameraType::realistic)
        cam.focal_length_mm.reset();

    if (out_path.empty()) out_path = fmt::format("out/{}.png", scene.name);
    const std::string ext = lowercase_extension(out_path);
    if (ext != ".exr" && ext != ".pfm" && ext != ".png")
        return fail(fmt::format("--out: {}: expected a .exr, .pfm or .png file name", out_path));

    const auto camera_start = std::chrono::steady_clock::now();
    lens_options.cache_given = cache_option->count() > 0;
    lens_options.plan_given = plan_option->count() > 0;
    lens_options.plan = *camera::sample_plan_from_string(plan_name);
    lens_options.cached.on_problem = [](const std::string& m) {
        fmt::print(stderr, "render: {}\n", m);
    };
    auto camera = render::make_scene_camera(cam, film, scene.file, lens_options);
    if (!camera) return fail(camera.error());
    for (const std::string& note : camera->notes) fmt::print(stderr, "render: {}\n", note);
    const double camera_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - camera_start).count();

    // --- render -------------------------------------------------------------------------------
    render::ProgressBar progress;
    render::RenderOptions options;
    options.threads = threads.value_or(0);
    options.adaptive.enabled = adaptive;
    if (target_error) options.adaptive.target_error = *target_error;
    if (min_spp) options.adaptive.min_spp = *min_spp;
    if (adaptive && options.adaptive.min_spp > film.spp)
        return fail(fmt::format("--min-spp {} is more than the most samples per pixel, {}",
                                options.adaptive.min_spp, film.spp));
    if (progress.enabled())
        options.on_progress = [&](int done, int total, std::uint64_t rays) {
            progress.update(done, total, rays);
        };
    auto rendered = render::render(scene, *camera, options);
    progress.finish();
    if (!rendered) return fail(rendered.error());
    if (auto again = render::prepare_rerender(*camera); !again) return fail(again.error());
    else if (*again) {  // the cache failed mid-render: its live fallback is ready now
        fmt::print(stderr, "render: rendering again, the cache's failed rays traced live\n");
        rendered = render::render(scene, *camera, options);
        if (!rendered) return fail(rendered.error());
    }

    const std::filesystem::path parent = std::filesystem::path(out_path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec)
        return fail(fmt::format("{}: cannot create the folder: {}", parent.string(), ec.message()));
    image::WriteOptions write_options;
    write_options.exposure_stops = static_cast<float>(film.exposure_stops);
    if (auto written = image::write_image(out_path, rendered->image, write_options); !written)
        return fail(written.error());
    std::string aov_note;
    if (aov) {
        const auto scales = render::aov_scales(film.spp, options.adaptive.target_error);
        auto aov_files = render::write_sampling_aovs(out_path, rendered->aovs, scales);
        if (!aov_files) return fail(aov_files.error());
        aov_note = fmt::format(
            "render: wrote {} and {} (samples per pixel, viridis, log {:g} .. {:g}), {} and {} "
            "(relative error, viridis, log {:g} .. {:g})\n",
            aov_files->spp_png, aov_files->spp_exr, scales.spp_min, scales.spp_max,
            aov_files->error_png, aov_files->error_exr, scales.error_min, scales.error_max);
    }

    const render::RenderStats& s = rendered->stats;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::string blocked =
        camera->realistic()
            ? fmt::format("{:.1f} %", 100.0 * static_cast<double>(s.blocked_samples) /
                                          static_cast<double>(s.camera_samples))
            : std::string("n/a");
    fmt::print("render: wrote {}\n", out_path);
    fmt::print("{}", aov_note);
    const std::string spp_text =
        adaptive ? fmt::format("adaptive {:.1f} spp mean (max {}, target {:g}, {:.1f} % converged)",
                               s.mean_spp, film.spp, options.adaptive.target_error,
                               100.0 * s.converged_fraction)
                 : fmt::format("{} spp", film.spp);
    fmt::print(
        "render: {} {}x{} {} | {} ({}) | cache: {} | threads {} | {:.2f} s "
        "(camera {:.2f} s, scene {:.2f} s, tracing {:.2f} s) | {} camera rays, {} rays, "
        "{:.2f} M rays/s | lens blocked {}\n",
        scene.name, film.width, film.height, spp_text, camera->mode, camera->description,
        render::cache_summary(*camera), s.threads,
        wall, camera_seconds, s.build_seconds, s.render_seconds, millions(s.camera_rays),
        millions(s.rays),
        s.render_seconds > 0.0 ? static_cast<double>(s.rays) / s.render_seconds * 1e-6 : 0.0,
        blocked);
    return 0;
}

int main(int argc, char** argv) {
    if (argc > 1 && std::string_view(argv[1]) == "bench")
        return lensbake::render::run_bench(argc - 1, argv + 1);
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {  // out of memory and the like: a message, not a crash
        fmt::print(stderr, "render: internal error: {}\n", e.what());
        return 1;
    }
}
