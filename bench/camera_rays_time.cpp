// camera_rays_time: what the camera alone costs in a render -- set-up (make_scene_camera: the
// lens, its pupil grids or the cache's open and check) and every camera ray of the film, made
// tile by tile in chunks of kChunk samples on a TBB arena, as render/frame/renderer.cpp asks for
// them, but not traced into the scene. For the lens cache figures of docs/BENCHMARKS.md:
//   build/bin/camera_rays_time SCENE.json [--camera pinhole] [--cache off|auto|FILE]
//       [--plan pixel|radial] [--threads N] [--repeat R]
// Each repeat makes the camera afresh (the live radial plan computes its bundles again). Tiles go
// in the renderer's order (render/frame/adaptive.h centre_out_order); with a cache, the line ends
// with its chunk loads and the peak of decompressed records it held.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>
#include <CLI/CLI.hpp>

#include "common/camera/camera_options.h"
#include "common/config/cli.h"
#include "render/camera/scene_camera.h"
#include "render/frame/adaptive.h"
#include "render/frame/renderer.h"
#include "render/scene/scene_file.h"

int main(int argc, char** argv) {
    using namespace lensbake;
    using Clock = std::chrono::steady_clock;
    CLI::App app{"camera_rays_time: the camera's share of a render, without the scene"};
    std::string scene_path, plan_name = "pixel";
    render::LensSourceOptions lens_options;
    lens_options.cache = "off";
    int threads = 0, repeat = 3;
    app.add_option("scene", scene_path, "scene file")->required();
    camera::CameraOverrides overrides;
    camera::add_camera_options(app, overrides, camera::kOptionCamera);
    app.add_option("--cache", lens_options.cache, "auto, off or a cache file")
        ->capture_default_str();
    app.add_option("--plan", plan_name, "sample plan")
        ->check(CLI::IsMember(config::names(camera::kSamplePlanNames)))
        ->capture_default_str();
    app.add_option("--threads", threads, "threads (default: every core)");
    app.add_option("--repeat", repeat, "runs")->capture_default_str();
    if (const auto done = lensbake::config::parse_command_line(app, argc, argv, "camera_rays_time"))
        return *done;
    lens_options.plan = *config::from_name(camera::kSamplePlanNames, plan_name);

    auto scene = render::load_scene(scene_path);
    if (!scene) {
        fmt::print(stderr, "camera_rays_time: {}\n", scene.error());
        return 1;
    }
    camera::CameraConfig& cam = scene->camera;
    const camera::FilmConfig& film = scene->film;
    if (auto applied = camera::apply_overrides(cam, scene->film, overrides, {}, scene_path);
        !applied) {
        fmt::print(stderr, "camera_rays_time: {}\n", applied.error());
        return 1;
    }
    if (cam.type != camera::CameraType::realistic) cam.focal_length_mm.reset();

    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    const int tiles_x = (film.width + render::kTileSize - 1) / render::kTileSize;
    const std::vector<int> order = render::centre_out_order(
        render::make_adaptive_state(film.width, film.height, film.spp, render::kTileSize, {}, 0.0));
    const int tiles = static_cast<int>(order.size());
    for (int run = 0; run < repeat; ++run) {
        const auto t0 = Clock::now();
        auto camera = render::make_scene_camera(cam, film, scene->file, lens_options);
        if (!camera) {
            fmt::print(stderr, "camera_rays_time: {}\n", camera.error());
            return 1;
        }
        const auto t1 = Clock::now();
        std::atomic<std::uint64_t> passed{0};
        arena.execute([&] {
            std::atomic<int> next{0};  // tiles in order, as the renderer takes them
            tbb::parallel_for(0, arena.max_concurrency(), [&](int) {
                camera::CameraRay rays[render::kChunk];
                std::uint64_t n_passed = 0;
                for (int i; (i = next.fetch_add(1)) < tiles;) {
                    const int tile = order[static_cast<std::size_t>(i)];
                    const int x0 = (tile % tiles_x) * render::kTileSize;
                    const int y0 = (tile / tiles_x) * render::kTileSize;
                    for (int y = y0; y < std::min(film.height, y0 + render::kTileSize); ++y)
                        for (int x = x0; x < std::min(film.width, x0 + render::kTileSize); ++x)
                            for (int b = 0; b < film.spp; b += render::kChunk) {
                                const int n = std::min(render::kChunk, film.spp - b);
                                render::camera_rays(*camera, film.seed, x, y,
                                                    static_cast<std::uint32_t>(b), n, rays);
                                for (int k = 0; k < n; ++k) n_passed += rays[k].weight != 0.0f;
                            }
                }
                passed += n_passed;
            });
        });
        const auto t2 = Clock::now();
        const double setup_s = std::chrono::duration<double>(t1 - t0).count();
        const double rays_s = std::chrono::duration<double>(t2 - t1).count();
        const double total = static_cast<double>(film.width) * film.height * film.spp;
        fmt::print(
            "{} | {} | cache: {} | threads {} | set-up {:.3f} s | rays {:.3f} s "
            "({:.1f} M rays/s, {:.1f} % passed) | total {:.3f} s\n",
            scene->name, camera->mode, render::cache_summary(*camera), arena.max_concurrency(),
            setup_s, rays_s, total / rays_s * 1e-6,
            100.0 * static_cast<double>(passed.load()) / total, setup_s + rays_s);
        if (const auto* source = std::get_if<render::LensSource>(&camera->model);
            source && source->cached) {
            const camera::CachedLensStats stats = source->cached->stats();
            fmt::print("  cache: {} chunk loads for {} chunks, {:.1f} MB of records held at most\n",
                       stats.chunks_loaded, source->cached->header().chunk_count,
                       static_cast<double>(stats.resident_bytes_peak) * 1e-6);
        }
    }
    return 0;
}
