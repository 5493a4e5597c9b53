// `bake cache (--scene SCENE.json | --lens LENS --width W --height H --spp N [--focus M]
//  [--aperture-mm D | --fstop F] [--sensor WxH]) [--seed S] [--layout pixel|radial] [--out FILE]`:
// traces the camera rays of a realistic camera once and stores them in a lens cache
// (docs/cache-format.md) that `render --cache auto` finds again.
//
// | option        | unit | default                  | meaning                                    |
// |---------------|------|--------------------------|--------------------------------------------|
// | --scene       |      |                          | take lens, focus, aperture, sensor, film   |
// |               |      |                          | size, spp and seed from a scene's camera   |
// |               |      |                          | and film blocks (excludes the five below)  |
// | --lens        |      |                          | lens file (.lens or pbrt .dat)             |
// | --width       | px   |                          | image width                                |
// | --height      | px   |                          | image height                               |
// | --spp         |      |                          | samples per pixel                          |
// | --focus       | m    | 2                        | object distance from the sensor plane      |
// | --aperture-mm | mm   | as in the lens file      | diaphragm diameter (excludes --fstop)      |
// | --fstop       |      |                          | f-number                                   |
// | --sensor      | mm   | 36x24                    | sensor size WxH                            |
// | --blades      |      | the lens's stop          | a polygonal stop of N blades (3-64)        |
// | --aperture-rotation | deg | the lens's / 0      | turns the blades or the mask               |
// | --aperture-roundness | | the lens's / 0         | blade curvature, 0 straight .. 1 circle    |
// | --aperture-mask |    | none                     | PNG stop mask (grey = transmission)        |
// |               |      |                          | (the four: pixel layout keys; a radial     |
// |               |      |                          | cache serves every shape)                  |
// | --spectral    |      | off (or the scene's)     | each ray at its own wavelength (a lens     |
// |               |      |                          | with dispersion; docs/spectral.md)         |
// | --seed        |      | 0 (or the scene's)       | seed of every random decision              |
// | --layout      |      | pixel                    | sample plan: pixel or radial               |
// | --out         |      | caches/<lens>-<layout>-<key>.lbc | where to write                     |
// | --level       |      | 3                        | zstd level (1-19)                          |
// | --no-shuffle  |      |                          | store records without the byte shuffle     |
// | --threads     |      | every core               | threads                                    |
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include "bake/commands.h"
#include "common/cache/key.h"
#include "common/cache/writer.h"
#include "common/camera/camera_config.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"

namespace lensbake::bake {

namespace {

struct CacheArgs {
    std::string scene_path;
    std::string lens_path;
    std::optional<int> width, height, spp;
    std::optional<double> focus_m;
    std::optional<double> aperture_mm;
    std::optional<double> fstop;
    std::string sensor;  // "WxH"
    optics::ApertureOverrides aperture;
    bool spectral = false;
    std::optional<std::uint64_t> seed;
    std::string layout = "pixel";
    std::string out_path;
    int level = cache::kDefaultZstdLevel;
    bool no_shuffle = false;
    int threads = 0;
};

struct Camera {
    camera::LensSetup setup;
    int spp = 0;
    std::uint64_t seed = 0;
};

tl::expected<Camera, std::string> camera_from_scene(const std::string& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return tl::unexpected(fmt::format("{}: cannot open the scene file", file));
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto parsed = config::parse_json(text, file);
    if (!parsed) return tl::unexpected(parsed.error());
    std::string dir = std::filesystem::path(file).parent_path().string();
    if (dir.empty()) dir = ".";
    config::JsonFields top(*parsed, file, "");
    if (!top.valid()) return tl::unexpected(top.finish().error());
    if (!top.has("camera")) return tl::unexpected(fmt::format("{}: camera: missing", file));
    config::JsonFields camera_fields = top.object("camera");
    const camera::CameraConfig config = camera::read_camera_config(camera_fields, dir);
    if (auto ok = camera_fields.finish(); !ok) return tl::unexpected(ok.error());
    config::JsonFields film_fields = top.object("film");
    const camera::FilmConfig film = camera::read_film_config(film_fields);
    if (auto ok = film_fields.finish(); !ok) return tl::unexpected(ok.error());
    if (auto ok = camera::check_camera_film(config, film, file); !ok)
        return tl::unexpected(ok.error());
    if (config.type != camera::CameraType::realistic)
        return tl::unexpected(
            fmt::format("{}: camera.type: a {} camera has no lens to cache (only "
                        "realistic cameras trace a lens)",
                        file, camera::to_string(config.type)));
    return Camera{camera::lens_setup(config, film), film.spp, film.seed};
}

tl::expected<Camera, std::string> camera_from_args(const CacheArgs& a) {
    if (a.lens_path.empty() || !a.width || !a.height || !a.spp)
        return tl::unexpected(
            std::string("give --scene SCENE.json, or --lens, --width, --height and --spp"));
    Camera c;
    c.setup.lens_path = a.lens_path;
    c.setup.width = *a.width;
    c.setup.height = *a.height;
    c.spp = *a.spp;
    if (a.focus_m) c.setup.focus_m = *a.focus_m;
    c.setup.aperture_mm = a.aperture_mm;
    c.setup.fstop = a.fstop;
    c.setup.aperture = a.aperture;
    if (c.setup.aperture.rotation_deg && !std::isfinite(*c.setup.aperture.rotation_deg))
        return tl::unexpected(std::string("--aperture-rotation: expected a finite number"));
    if (!a.sensor.empty()) {
        double w = 0.0, h = 0.0;
        char x = 0, extra = 0;
        if (std::sscanf(a.sensor.c_str(), "%lf%c%lf%c", &w, &x, &h, &extra) != 3 ||
            (x != 'x' && x != 'X') || !(w > 0.0) || !(h > 0.0))
            return tl::unexpected(
                fmt::format("--sensor: expected WIDTHxHEIGHT in mm (36x24), got "
                            "\"{}\"",
                            a.sensor));
        c.setup.sensor_width_mm = w;
        c.setup.sensor_height_mm = h;
    }
    return c;
}

std::string human_bytes(double bytes) {
    if (bytes >= 1e9) return fmt::format("{:.2f} GB", bytes / 1e9);
    if (bytes >= 1e6) return fmt::format("{:.2f} MB", bytes / 1e6);
    if (bytes >= 1e3) return fmt::format("{:.1f} kB", bytes / 1e3);
    return fmt::format("{} B", bytes);
}

int run_cache(const CacheArgs& args) {
    std::optional<tbb::global_control> threads;
    if (args.threads > 0)
        threads.emplace(tbb::global_control::max_allowed_parallelism,
                        static_cast<std::size_t>(args.threads));
    const auto layout = camera::sample_plan_from_string(args.layout);
    if (!layout) {
        fmt::print(stderr, "bake cache: --layout: expected pixel or radial, got \"{}\"\n",
                   args.layout);
        return 1;
    }
    auto cam =
        args.scene_path.empty() ? camera_from_args(args) : camera_from_scene(args.scene_path);
    if (!cam) {
        fmt::print(stderr, "bake cache: {}\n", cam.error());
        return 1;
    }
    if (args.seed) cam->seed = *args.seed;
    if (args.spectral) cam->setup.spectral = true;

    const auto t0 = std::chrono::steady_clock::now();
    auto lens = camera::make_live_lens(cam->setup);
    if (!lens) {
        fmt::print(stderr, "bake cache: {}\n", lens.error());
        return 1;
    }
    const double setup_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (cam->setup.spectral && !lens->spectral)
        fmt::print(stderr,
                   "bake cache: note: spectral: {} has no dispersion data (no V_d or glass=): "
                   "baking RGB rays\n",
                   cam->setup.lens_path);
    auto key = cache::make_cache_key(*lens, cam->spp, cam->seed, *layout);
    if (!key) {
        fmt::print(stderr, "bake cache: {}\n", key.error());
        return 1;
    }
    std::string path = args.out_path;
    if (path.empty()) {
        const std::string dir = cache::default_cache_dir();
        std::error_code ec;
        std::filesystem::create_directories(dir, ec);
        path = (std::filesystem::path(dir) / cache::cache_file_name(*key)).string();
    }

    cache::BakeOptions options;
    options.zstd_level = args.level;
    options.filter = args.no_shuffle ? cache::RecordFilter::none : cache::RecordFilter::shuffle32;
    const bool tty = ::isatty(2) != 0;
    auto last = std::chrono::steady_clock::now();
    if (tty) {
        options.on_progress = [&](std::uint64_t done, std::uint64_t total) {
            const auto now = std::chrono::steady_clock::now();
            if (done != total && now - last < std::chrono::milliseconds(100)) return true;
            last = now;
            constexpr int width = 40;
            const int filled = static_cast<int>(width * done / total);
            fmt::print(stderr, "\r[{}{}] {:3d}% {}/{} chunks", std::string(filled, '='),
                       std::string(width - filled, ' '), static_cast<int>(100 * done / total), done,
                       total);
            if (done == total) fmt::print(stderr, "\n");
            return true;
        };
    }
    const auto baked = cache::bake_cache(*lens, *key, path, options);
    if (!baked) {
        if (tty) fmt::print(stderr, "\n");
        fmt::print(stderr, "bake cache: {}\n", baked.error());
        return 1;
    }

    const cache::CacheHeader& h = baked->header;
    std::string layout_text;
    switch (*layout) {
        case camera::SamplePlan::pixel:
            layout_text =
                fmt::format("pixel ({} x {} px, {} spp, {}x{} tiles, {} chunks)", h.key.width,
                            h.key.height, h.key.spp, h.tile_size, h.tile_size, h.chunk_count);
            break;
        case camera::SamplePlan::radial:
            layout_text = fmt::format("radial ({} bins of {:g} um, {} rays each, {} chunks)",
                                      h.key.radial_bin_count, h.key.radial_bin_width_mm * 1000.0,
                                      h.key.radial_bundle_size, h.chunk_count);
            break;
    }
    const double rays = static_cast<double>(h.record_count);
    fmt::print("bake cache: {}\n", baked->path);
    fmt::print("  layout           {}\n", layout_text);
    const std::string shape = optics::describe(lens->aperture.shape);
    fmt::print(
        "  stop shape       {}\n",
        *layout == camera::SamplePlan::radial
            ? fmt::format("any: records carry their stop crossings (this camera's: {})", shape)
            : shape);
    fmt::print("  wavelengths      {}\n",
               lens->spectral ? "spectral (one per ray, stored in its record)" : "none (RGB)");
    fmt::print("  rays stored      {}\n", h.record_count);
    fmt::print("  bytes on disk    {} ({} bytes)\n",
               human_bytes(static_cast<double>(baked->file_bytes)), baked->file_bytes);
    fmt::print("  bytes per ray    {:.2f} (raw {})\n",
               static_cast<double>(baked->file_bytes) / rays, h.record_bytes);
    fmt::print("  compression      {:.3f}x (raw / compressed; zstd {}, {})\n",
               static_cast<double>(baked->raw_bytes) / static_cast<double>(baked->file_bytes),
               h.codec_level, cache::to_string(h.filter));
    fmt::print("  bake time        {:.3f} s ({} threads; lens set-up {:.3f} s before it)\n",
               baked->seconds, tbb::this_task_arena::max_concurrency(), setup_s);
    return 0;
}

}  // namespace

void add_cache_command(CLI::App& app, int& exit_code) {
    auto args = std::make_shared<CacheArgs>();
    CLI::App* cmd = app.add_subcommand(
        "cache", "Bake a lens cache: trace a camera's lens rays once, store them compressed");
    CLI::Option* scene =
        cmd->add_option("--scene", args->scene_path, "Scene file: its camera and film blocks");
    CLI::Option* lens = cmd->add_option("--lens", args->lens_path, "Lens file (.lens or .dat)");
    CLI::Option* width =
        cmd->add_option("--width", args->width, "Image width, px")->check(CLI::Range(1, 16384));
    CLI::Option* height =
        cmd->add_option("--height", args->height, "Image height, px")->check(CLI::Range(1, 16384));
    CLI::Option* spp =
        cmd->add_option("--spp", args->spp, "Samples per pixel")->check(CLI::Range(1, 1000000));
    CLI::Option* focus =
        cmd->add_option("--focus", args->focus_m, "Focus distance from the sensor plane, m");
    CLI::Option* aperture =
        cmd->add_option("--aperture-mm", args->aperture_mm, "Diaphragm diameter, mm");
    CLI::Option* fstop = cmd->add_option("--fstop", args->fstop, "f-number");
    CLI::Option* sensor = cmd->add_option("--sensor", args->sensor, "Sensor size WxH, mm (36x24)");
    aperture->excludes(fstop);
    CLI::Option* blades = cmd->add_option("--blades", args->aperture.blades,
                                          "Diaphragm blades: a polygonal stop (3-64)")
                              ->check(CLI::Range(3, 64));
    CLI::Option* rotation = cmd->add_option("--aperture-rotation", args->aperture.rotation_deg,
                                            "Rotation of the blades or the mask, degrees");
    CLI::Option* roundness =
        cmd->add_option("--aperture-roundness", args->aperture.roundness,
                        "Blade curvature: 0 straight, 1 the circle")
            ->check(CLI::Range(0.0, 1.0));
    CLI::Option* mask = cmd->add_option("--aperture-mask", args->aperture.mask_path,
                                        "PNG mask of the stop, grey = transmission");
    mask->excludes(blades);
    for (CLI::Option* o : {lens, width, height, spp, focus, aperture, fstop, sensor, blades,
                           rotation, roundness, mask})
        scene->excludes(o);
    cmd->add_flag("--spectral", args->spectral,
                  "Each ray at its own wavelength (a lens with dispersion; docs/spectral.md)");
    cmd->add_option("--seed", args->seed, "Seed (default: the scene's, or 0)");
    cmd->add_option("--layout", args->layout, "Sample plan: pixel or radial (default pixel)");
    cmd->add_option("--out", args->out_path,
                    "Output file (default caches/<lens>-<layout>-<key>.lbc)");
    cmd->add_option("--level", args->level, "zstd level (default 3)")->check(CLI::Range(1, 19));
    cmd->add_flag("--no-shuffle", args->no_shuffle, "Do not byte-shuffle records before zstd");
    cmd->add_option("--threads", args->threads, "Threads (default: every core)")
        ->check(CLI::Range(1, 4096));
    cmd->callback([args, &exit_code] {
        try {
            exit_code = run_cache(*args);
        } catch (const std::exception& e) {
            fmt::print(stderr, "bake cache: internal error: {}\n", e.what());
            exit_code = 1;
        }
    });
}

}  // namespace lensbake::bake
