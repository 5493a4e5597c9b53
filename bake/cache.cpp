// `bake cache (--scene SCENE.json | --lens LENS --width W --height H --spp N) [camera and film
//  options] [--layout pixel|radial] [-o FILE]`: traces the camera rays of a realistic camera once
// and stores them in a lens cache (docs/cache-format.md) that `render --cache auto` finds again.
//
// The camera: the scene's camera and film blocks (or, without --scene, the lens and film
// options alone), then the camera and film options (common/camera/camera_options.h: --lens
// --focus --aperture-mm --fstop --sensor --blades --aperture-rotation --aperture-roundness
// --aperture-mask --spectral --width --height --spp --seed), applied as `render` applies them
// (common/camera/camera_overrides.h), so that `render SCENE [options]` finds the cache that
// `bake cache --scene SCENE [the same options]` bakes. The stop's shape is part of a pixel
// cache's key only; a radial cache serves every shape.
//
// | option        | default                          | meaning                                |
// |---------------|----------------------------------|----------------------------------------|
// | --layout      | pixel                            | sample plan: pixel or radial           |
// | -o, --out     | <cache folder>/<lens>-<layout>-<key>.lbc | where to write                 |
// | --cache-dir   | LENSBAKE_CACHE_DIR, else caches/ | the cache folder (docs/search-path.md) |
// | --lens-path   |                                  | more folders to find lens files in     |
// | --level       | 3                                | zstd level (1-19)                      |
// | --no-shuffle  |                                  | store records without the byte shuffle |
// | --threads     | every core                       | threads                                |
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
#include "common/cache/pupil_grid_file.h"
#include "common/cache/reader.h"
#include "common/cache/writer.h"
#include "common/camera/camera_config.h"
#include "common/camera/camera_options.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"
#include "common/config/cli.h"
#include "common/config/search_path.h"

namespace lensbake::bake {

namespace {

struct CacheArgs {
    std::string scene_path;
    camera::CameraOverrides camera;
    camera::FilmOverrides film;
    std::string layout = "pixel";
    std::string out_path;
    std::string lens_path_folders;
    std::string cache_dir;
    int level = cache::kDefaultZstdLevel;
    bool no_shuffle = false;
    bool if_missing = false;
    int threads = 0;
};

struct Camera {
    camera::LensSetup setup;
    int spp = 0;
    std::uint64_t seed = 0;
};

// The camera to bake: a scene's camera and film blocks, or the lens options alone, then the
// command line's overrides (camera_overrides.h), exactly as `render` applies them, so that
// `render SCENE [overrides] --cache auto` finds what `bake cache --scene SCENE [overrides]` bakes.
tl::expected<Camera, std::string> camera_to_bake(const CacheArgs& a) {
    camera::CameraConfig cam;
    camera::FilmConfig film;
    std::string file = "the command line";
    if (!a.scene_path.empty()) {
        auto loaded = camera::load_camera_film(a.scene_path);
        if (!loaded) return tl::unexpected(loaded.error());
        cam = loaded->camera;
        film = loaded->film;
        file = a.scene_path;
    } else {
        if (a.camera.lens.empty() || !a.film.width || !a.film.height || !a.film.spp)
            return tl::unexpected(
                std::string("give --scene SCENE.json, or --lens, --width, --height and --spp"));
        cam.type = camera::CameraType::realistic;
        // the film's size first, so that the default sensor (36 mm wide) takes its aspect
        film.width = *a.film.width;
        film.height = *a.film.height;
        camera::sensor_follows_film(cam, film);
    }
    auto notes = camera::apply_overrides(cam, film, a.camera, a.film, file);
    if (!notes) return tl::unexpected(notes.error());
    for (const std::string& note : *notes) fmt::print(stderr, "bake cache: {}\n", note);
    if (cam.type != camera::CameraType::realistic)
        return tl::unexpected(
            fmt::format("{}: camera.type: a {} camera has no lens to cache (only "
                        "realistic cameras trace a lens)",
                        file, camera::to_string(cam.type)));
    return Camera{camera::lens_setup(cam, film), film.spp, film.seed};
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
    if (!args.lens_path_folders.empty()) config::set_lens_path_option(args.lens_path_folders);
    if (!args.cache_dir.empty()) config::set_cache_dir_option(args.cache_dir);
    const auto layout = config::from_name(camera::kSamplePlanNames, args.layout);
    auto cam = camera_to_bake(args);
    if (!cam) {
        fmt::print(stderr, "bake cache: {}\n", cam.error());
        return 1;
    }

    const auto t0 = std::chrono::steady_clock::now();
    // the live lens, its pupil grids remembered in the cache folder as render's are
    auto lens = camera::make_lens_optics(cam->setup);
    if (lens) {
        auto grids = cache::add_pupil_grids_remembered(
            *lens, cache::pupil_grid_folder(cache::default_cache_dir()));
        if (!grids) lens = tl::unexpected(grids.error());
    }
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

    if (args.if_missing) {  // a valid cache for this camera already there: nothing to do
        std::error_code ec;
        if (std::filesystem::exists(path, ec)) {
            const auto reader = cache::CacheReader::open(path);
            if (reader && !cache::key_mismatch((*reader)->header().key, *key)) {
                fmt::print("bake cache: {} is already baked for this camera (--if-missing)\n",
                           path);
                return 0;
            }
            fmt::print(stderr, "bake cache: {}: {}: baking it again\n", path,
                       reader ? std::string("a cache for another camera")
                              : reader.error().substr(path.size() + 2));
        }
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

    // the threads TBB ran the bake on: the arena's, at most the global limit (--threads)
    const std::size_t threads_used = std::min<std::size_t>(
        static_cast<std::size_t>(tbb::this_task_arena::max_concurrency()),
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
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
               baked->seconds, threads_used, setup_s);
    return 0;
}

}  // namespace

void add_cache_command(CLI::App& app, int& exit_code) {
    auto args = std::make_shared<CacheArgs>();
    CLI::App* cmd = app.add_subcommand(
        "cache", "Bake a lens cache: trace a camera's lens rays once, store them compressed");
    cmd->add_option("--scene", args->scene_path,
                    "Scene file: its camera and film blocks (the options below override them)");
    camera::add_film_options(*cmd, args->film, camera::kOptionsFilm);
    camera::add_camera_options(*cmd, args->camera, camera::kOptionsLensSetup);
    cmd->add_option("--lens-path", args->lens_path_folders,
                    "Folders to look for lens and mask files in, colon-separated");
    cmd->add_option("--layout", args->layout, "Sample plan: pixel or radial")
        ->check(CLI::IsMember(config::names(camera::kSamplePlanNames)))
        ->capture_default_str();
    cmd->add_option("-o,--out", args->out_path,
                    "Output file (default <cache folder>/<lens>-<layout>-<key>.lbc)");
    cmd->add_option("--cache-dir", args->cache_dir,
                    "Cache folder (default: LENSBAKE_CACHE_DIR, else caches/)");
    cmd->add_option("--level", args->level, "zstd level (default 1)")->check(CLI::Range(1, 19));
    cmd->add_flag("--no-shuffle", args->no_shuffle, "Do not byte-shuffle records before zstd");
    cmd->add_flag("--if-missing", args->if_missing,
                  "Bake only if the output is not already a valid cache for this camera");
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
