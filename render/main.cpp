// render: ray traces a scene file (docs/scene-format.md) through a pinhole, a thin lens or a
// real lens prescription traced live, and writes an EXR, PFM or PNG image.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/cache/key.h"
#include "common/camera/camera_options.h"
#include "common/config/cli.h"
#include "common/config/search_path.h"
#include "common/config/suggest.h"
#include "common/image/image_io.h"
#include "render/bench/bench.h"
#include "render/camera/scene_camera.h"
#include "render/frame/progress.h"
#include "render/frame/renderer.h"
#include "render/import/import.h"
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

// The command's own check of --out before any work: a known extension, a folder that exists or
// can be made, and a file that can be written there (not a folder or a device).
tl::expected<void, std::string> check_output_path(const std::string& out_path) {
    namespace fs = std::filesystem;
    const std::string ext = lowercase_extension(out_path);
    if (ext != ".exr" && ext != ".pfm" && ext != ".png")
        return tl::unexpected(
            fmt::format("--out: {}: expected a .exr, .pfm or .png file name", out_path));
    std::error_code ec;
    const fs::path parent = fs::path(out_path).parent_path();
    if (!parent.empty()) fs::create_directories(parent, ec);
    if (ec)
        return tl::unexpected(
            fmt::format("--out: {}: cannot create the folder: {}", parent.string(), ec.message()));
    if (fs::exists(out_path, ec) && !fs::is_regular_file(out_path, ec))
        return tl::unexpected(fmt::format("--out: {}: exists and is not a regular file", out_path));
    // a file beside it, written and removed: the folder is writable (the image itself is written
    // to a temporary name and renamed, so nothing the user had is lost half-way)
    const fs::path folder = parent.empty() ? fs::path(".") : parent;
    std::string probe = (folder / ".render-write-check-XXXXXX").string();
    const int fd = ::mkstemp(probe.data());
    if (fd < 0)
        return tl::unexpected(fmt::format("--out: {}: cannot write in {}: {}", out_path,
                                          folder.string(), std::strerror(errno)));
    ::close(fd);
    ::unlink(probe.c_str());
    return {};
}

// Anything in the scene that emits light: lights, emissive materials, emitting volumes.
bool scene_has_light(const render::Scene& scene) {
    if (!scene.lights.empty()) return true;
    for (const render::Material& m : scene.materials)
        if (m.kind == render::MaterialKind::emissive &&
            (m.radiance.x > 0.0f || m.radiance.y > 0.0f || m.radiance.z > 0.0f))
            return true;
    for (const render::Volume& v : scene.volumes)
        if (const auto* vdb = std::get_if<render::VdbVolume>(&v);
            vdb && vdb->emission != render::VolumeEmission::none)
            return true;
    return false;
}

bool image_is_black(const image::Image& im) {
    for (const glm::vec3& p : im.pixels)
        if (p.x != 0.0f || p.y != 0.0f || p.z != 0.0f) return false;
    return true;
}

// The overrides as `bake cache` options: the same camera from any folder (absolute paths).
std::string override_arguments(const camera::CameraOverrides& c, const camera::FilmOverrides& f,
                               const camera::CameraConfig& cam) {
    const auto quote = config::shell_quote;
    std::string args;
    if (f.width) args += fmt::format(" --width {}", *f.width);
    if (f.height) args += fmt::format(" --height {}", *f.height);
    if (f.spp) args += fmt::format(" --spp {}", *f.spp);
    if (f.seed) args += fmt::format(" --seed {}", *f.seed);
    if (!c.lens.empty())
        args += fmt::format(" --lens {}", quote(std::filesystem::absolute(cam.lens_path).string()));
    if (c.focus_m) args += fmt::format(" --focus {}", *c.focus_m);
    if (c.aperture_mm) args += fmt::format(" --aperture-mm {}", *c.aperture_mm);
    if (c.fstop) args += fmt::format(" --fstop {}", *c.fstop);
    if (c.sensor_width_mm)
        args += fmt::format(" --sensor {}x{}", *c.sensor_width_mm, *c.sensor_height_mm);
    if (c.blades) args += fmt::format(" --blades {}", *c.blades);
    if (c.aperture_rotation_deg)
        args += fmt::format(" --aperture-rotation {}", *c.aperture_rotation_deg);
    if (c.aperture_roundness)
        args += fmt::format(" --aperture-roundness {}", *c.aperture_roundness);
    if (!c.aperture_mask.empty())
        args += fmt::format(" --aperture-mask {}",
                            quote(std::filesystem::absolute(cam.aperture.mask_path).string()));
    if (c.spectral) args += " --spectral";
    return args;
}

// The import options `render` and `render convert` pass: --strict, and --lens (relative to the
// current folder; the import's file names are relative to the imported file's).
render::ImportOptions import_options(bool strict, const std::string& lens) {
    render::ImportOptions options;
    options.strict = strict;
    if (!lens.empty()) {
        const std::string found = config::resolve_data_path(lens, ".");
        options.lens = std::filesystem::absolute(found.empty() ? lens : found).string();
    }
    return options;
}

// `render convert SCENE --out OUT.json`: the native scene of an imported one (docs/import.md).
int run_convert(int argc, char** argv) {
    CLI::App app{
        "render convert: writes the native scene (JSON, docs/scene-format.md) of a pbrt-v4 "
        "(.pbrt) or glTF 2.0 (.gltf, .glb) scene, to edit or to render",
        "render convert"};
    config::add_version_flag(app);
    std::string in, out, lens;
    bool strict = false;
    app.add_option("scene", in, "the scene to convert: .pbrt, .gltf or .glb")->required();
    app.add_option("-o,--out", out, "the native scene to write, a .json file")->required();
    app.add_option("--lens", lens,
                   "glTF: a lens file for the camera (a realistic camera framed as the glTF "
                   "camera's field of view)");
    app.add_flag("--strict", strict,
                 "every unsupported directive, parameter or extension is an error, not a note");
    if (const auto done = config::parse_command_line(app, argc, argv, "render convert"))
        return *done;
    auto notes = render::convert_scene(in, out, import_options(strict, lens));
    if (!notes) {
        fmt::print(stderr, "render convert: {}\n", notes.error());
        return 1;
    }
    for (const std::string& note : *notes) fmt::print(stderr, "render convert: note: {}\n", note);
    fmt::print(stderr, "render convert: wrote {} ({} note{})\n", out, notes->size(),
               notes->size() == 1 ? "" : "s");
    return 0;
}

}  // namespace

int run(int argc, char** argv) {
    const auto start = std::chrono::steady_clock::now();
    CLI::App app{"render: ray traces a scene through a pinhole, a thin lens or a real lens"};
    app.footer(
        "Benchmark: render bench [SCENES...] [--quick] [--out DIR]  (render bench --help)\n"
        "Import: render convert SCENE.pbrt|.gltf|.glb --out SCENE.json  (render convert --help)\n"
        "Formats: docs/scene-format.md; lens and cache search: docs/search-path.md");
    config::add_version_flag(app);
    std::string scene_path, out_path, lens_path_folders, cache_dir;
    std::optional<int> threads;
    camera::CameraOverrides camera_overrides;
    camera::FilmOverrides film_overrides;
    app.add_option("scene", scene_path,
                   "scene file: native JSON (docs/scene-format.md), or pbrt-v4 .pbrt, glTF 2.0 "
                   ".gltf / .glb (imported: docs/import.md)")
        ->required();
    app.add_option("-o,--out", out_path,
                   "output image: .exr, .pfm or .png (default out/<scene>.png)");
    camera::add_film_options(app, film_overrides, camera::kOptionsFilm | camera::kOptionExposure);
    std::string integrator_name;
    std::optional<int> max_depth;
    app.add_option("--integrator", integrator_name,
                   "light transport: whitted (the paper's) or path (path tracing); default: the "
                   "scene's render.integrator, else whitted")
        ->check(CLI::IsMember(config::names(render::kIntegratorKindNames)));
    app.add_option("--max-depth", max_depth,
                   "whitted: specular bounces per camera ray; path: scattering events per path "
                   "(default: the scene's render.max_depth, else 5)")
        ->check(CLI::Range(0, 64));
    app.add_option("--threads", threads, "threads (default: every core)")
        ->check(CLI::Range(1, 4096));
    camera::add_camera_options(app, camera_overrides,
                               camera::kOptionCamera | camera::kOptionsLensSetup);
    app.add_option("--lens-path", lens_path_folders,
                   "folders to look for lens and mask files in, colon-separated (after "
                   "LENSBAKE_LENS_PATH)");
    // the realistic camera's rays: a lens cache or live tracing (render/camera/lens_source.h)
    std::string cache_arg = "auto";
    std::string plan_name = "pixel";
    auto* cache_option =
        app.add_option("--cache", cache_arg,
                       "lens cache: auto (the camera's, if baked), off, or a cache file")
            ->capture_default_str();
    app.add_option("--cache-dir", cache_dir,
                   "where --cache auto looks (default: LENSBAKE_CACHE_DIR, else caches/)");
    auto* plan_option = app.add_option("--plan", plan_name,
                                       "realistic camera's sample plan (a --cache FILE has its "
                                       "own)")
                            ->check(CLI::IsMember(config::names(camera::kSamplePlanNames)))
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
        ->check(config::non_negative_number())
        ->needs(adaptive_flag);
    app.add_option("--min-spp", min_spp,
                   "adaptive: no pixel stops before this many samples (default 64)")
        ->check(CLI::Range(1, camera::kMaxSpp))
        ->needs(adaptive_flag);
    app.add_option("--max-spp", max_spp,
                   "adaptive: most samples per pixel (default: the scene's spp)")
        ->check(CLI::Range(1, camera::kMaxSpp))
        ->needs(adaptive_flag)
        ->excludes(app.get_option("--spp"));
    bool strict_import = false;
    app.add_flag("--strict", strict_import,
                 "an imported scene (.pbrt, .gltf, .glb): every unsupported directive, parameter "
                 "or extension is an error, not a note");
    app.add_flag("--aov", aov,
                 "also write NAME.spp.png/.exr (samples per pixel) and NAME.error.png/.exr "
                 "(error estimate) beside the image");
    if (const auto done = config::parse_command_line(app, argc, argv, "render")) return *done;
    if (!lens_path_folders.empty()) config::set_lens_path_option(lens_path_folders);
    if (!cache_dir.empty()) config::set_cache_dir_option(cache_dir);

    const auto fail = [](const std::string& message) {
        fmt::print(stderr, "render: {}\n", message);
        return 1;
    };

    auto loaded =
        render::load_any_scene(scene_path, import_options(strict_import, camera_overrides.lens));
    if (!loaded) return fail(loaded.error());
    render::Scene& scene = *loaded;
    for (const std::string& note : scene.notes) fmt::print(stderr, "render: note: {}\n", note);

    // --- the command line overrides the scene file -------------------------------------------
    camera::CameraConfig& cam = scene.camera;
    camera::FilmConfig& film = scene.film;
    if (max_spp) film_overrides.spp = *max_spp;  // adaptive: the passes and the cache key follow it
    auto notes = camera::apply_overrides(cam, film, camera_overrides, film_overrides, scene.file);
    if (!notes) return fail(notes.error());
    for (const std::string& note : *notes) fmt::print(stderr, "render: {}\n", note);
    if (!integrator_name.empty())
        scene.render.integrator = *config::from_name(render::kIntegratorKindNames, integrator_name);
    if (max_depth) scene.render.max_depth = *max_depth;
    if (!scene_has_light(scene))
        fmt::print(stderr,
                   "render: warning: {} has no lights and nothing emissive: the image will "
                   "be black\n",
                   scene.file);

    if (out_path.empty()) out_path = fmt::format("out/{}.png", scene.name);
    if (auto ok = check_output_path(out_path); !ok) return fail(ok.error());

    render::LensSourceOptions lens_options;
    lens_options.cache = cache_arg;
    lens_options.cache_dir = cache::default_cache_dir();
    if (cache_arg != "auto" && cache_arg != "off" && !std::filesystem::exists(cache_arg)) {
        // a word, not a path: a misspelt auto or off is not silently a file name
        const bool looks_like_path = cache_arg.find('/') != std::string::npos ||
                                     std::filesystem::path(cache_arg).has_extension();
        if (!looks_like_path) {
            const std::string best = config::closest_name(cache_arg, {"auto", "off"});
            return fail(fmt::format(
                "--cache: \"{}\" is neither auto, off nor an existing cache "
                "file{}",
                cache_arg, best.empty() ? "" : fmt::format(" (did you mean {}?)", best)));
        }
    }
    const auto camera_start = std::chrono::steady_clock::now();
    lens_options.cache_given = cache_option->count() > 0;
    lens_options.plan_given = plan_option->count() > 0;
    lens_options.plan = *config::from_name(camera::kSamplePlanNames, plan_name);
    // `bake cache --scene` reads native scenes; for an imported one the suggestion spells the
    // camera out (--lens, --focus, ...: camera::bake_cache_command)
    if (render::scene_format(scene.file) == render::SceneFormat::native)
        lens_options.cached.bake_command = fmt::format(
            "{} cache --scene {}{}", config::shell_quote(config::sibling_program("bake")),
            config::shell_quote(std::filesystem::absolute(scene.file).lexically_normal().string()),
            override_arguments(camera_overrides, film_overrides, cam));  // the layout: lens_source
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
    if (adaptive && options.adaptive.min_spp > film.spp) {
        if (min_spp)
            return fail(fmt::format("--min-spp {} is more than the most samples per pixel, {}",
                                    options.adaptive.min_spp, film.spp));
        fmt::print(stderr,
                   "render: --adaptive: --min-spp is {} (the default, {}, is more than the {} "
                   "samples per pixel at most; --max-spp N allows more)\n",
                   film.spp, options.adaptive.min_spp, film.spp);
        options.adaptive.min_spp = film.spp;
    }
    if (progress.enabled())
        options.on_progress = [&](int done, int total, std::uint64_t rays) {
            progress.update(done, total, rays);
        };
    auto rendered = render::render(scene, *camera, options);
    progress.finish();
    if (!rendered) return fail(rendered.error());
    if (auto again = render::prepare_rerender(*camera); !again)
        return fail(again.error());
    else if (*again) {  // the cache failed mid-render: its live fallback is ready now
        fmt::print(stderr, "render: rendering again, the cache's failed rays traced live\n");
        rendered = render::render(scene, *camera, options);
        if (!rendered) return fail(rendered.error());
    }

    if (image_is_black(rendered->image))
        fmt::print(stderr, "render: warning: the image is black (every pixel is zero)\n");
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
        "render: {} {}x{} {} | {} depth {} | {} ({}) | cache: {} | threads {} | {:.2f} s "
        "(camera {:.2f} s, scene {:.2f} s, tracing {:.2f} s) | {} camera rays, {} rays, "
        "{:.2f} M rays/s | lens blocked {}\n",
        scene.name, film.width, film.height, spp_text,
        config::name_of(render::kIntegratorKindNames, scene.render.integrator),
        scene.render.max_depth, camera->mode, camera->description, render::cache_summary(*camera),
        s.threads, wall, camera_seconds, s.build_seconds, s.render_seconds, millions(s.camera_rays),
        millions(s.rays),
        s.render_seconds > 0.0 ? static_cast<double>(s.rays) / s.render_seconds * 1e-6 : 0.0,
        blocked);
    return 0;
}

int main(int argc, char** argv) {
    if (argc > 1 && std::string_view(argv[1]) == "bench")
        return lensbake::render::run_bench(argc - 1, argv + 1);
    try {
        if (argc > 1 && std::string_view(argv[1]) == "convert")
            return run_convert(argc - 1, argv + 1);
        return run(argc, argv);
    } catch (const std::exception& e) {  // out of memory and the like: a message, not a crash
        fmt::print(stderr, "render: internal error: {}\n", e.what());
        return 1;
    }
}
