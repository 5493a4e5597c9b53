// render: ray traces a scene file (docs/scene-format.md) through a pinhole, a thin lens or a
// real lens prescription traced live, and writes an EXR, PFM or PNG image.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/image/image_io.h"
#include "render/progress.h"
#include "render/renderer.h"
#include "render/scene_camera.h"
#include "render/scene_file.h"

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
    if (seed) film.seed = *seed;
    if (exposure) film.exposure_stops = *exposure;
    if (!camera_type.empty()) cam.type = *camera::camera_type_from_string(camera_type);
    if (!lens_path.empty()) {
        cam.lens_path = camera::resolve_scene_path(lens_path, ".");
        if (cam.lens_path.empty())
            return fail(fmt::format("--lens: file not found: \"{}\"", lens_path));
    }
    if (focus_m) cam.focus_m = *focus_m;
    if (aperture_mm) cam.aperture_mm = *aperture_mm, cam.fstop.reset();
    if (fstop) cam.fstop = *fstop, cam.aperture_mm.reset();
    // a lens from the command line, or a realistic camera, fixes the focal length
    if (!lens_path.empty() || cam.type == camera::CameraType::realistic)
        cam.focal_length_mm.reset();

    if (out_path.empty()) out_path = fmt::format("out/{}.png", scene.name);
    const std::string ext = lowercase_extension(out_path);
    if (ext != ".exr" && ext != ".pfm" && ext != ".png")
        return fail(fmt::format("--out: {}: expected a .exr, .pfm or .png file name", out_path));

    const auto camera_start = std::chrono::steady_clock::now();
    auto camera = render::make_scene_camera(cam, film, scene.file);
    if (!camera) return fail(camera.error());
    const double camera_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - camera_start).count();

    // --- render -------------------------------------------------------------------------------
    render::ProgressBar progress;
    render::RenderOptions options;
    options.threads = threads.value_or(0);
    if (progress.enabled())
        options.on_progress = [&](int done, int total, std::uint64_t rays) {
            progress.update(done, total, rays);
        };
    auto rendered = render::render(scene, *camera, options);
    progress.finish();
    if (!rendered) return fail(rendered.error());

    const std::filesystem::path parent = std::filesystem::path(out_path).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec)
        return fail(fmt::format("{}: cannot create the folder: {}", parent.string(), ec.message()));
    image::WriteOptions write_options;
    write_options.exposure_stops = static_cast<float>(film.exposure_stops);
    if (auto written = image::write_image(out_path, rendered->image, write_options); !written)
        return fail(written.error());

    const render::RenderStats& s = rendered->stats;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::string blocked =
        camera->realistic()
            ? fmt::format("{:.1f} %", 100.0 * static_cast<double>(s.blocked_samples) /
                                          static_cast<double>(s.camera_samples))
            : std::string("n/a");
    fmt::print("render: wrote {}\n", out_path);
    fmt::print(
        "render: {} {}x{} {} spp | {} ({}) | cache: none | threads {} | {:.2f} s "
        "(camera {:.2f} s, scene {:.2f} s, tracing {:.2f} s) | {} camera rays, {} rays, "
        "{:.2f} M rays/s | lens blocked {}\n",
        scene.name, film.width, film.height, film.spp, camera->mode, camera->description, s.threads,
        wall, camera_seconds, s.build_seconds, s.render_seconds, millions(s.camera_rays),
        millions(s.rays),
        s.render_seconds > 0.0 ? static_cast<double>(s.rays) / s.render_seconds * 1e-6 : 0.0,
        blocked);
    return 0;
}

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {  // out of memory and the like: a message, not a crash
        fmt::print(stderr, "render: internal error: {}\n", e.what());
        return 1;
    }
}
