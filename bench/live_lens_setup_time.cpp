// live_lens_setup_time: what the live realistic camera's set-up costs, and what it computes. For
// a scene's lens set-up, make_lens_optics once, then add_pupil_grids R times (each on a fresh
// copy), printing each run's wall and CPU time, their medians, and a fingerprint of the result
// (XXH64 over every pupil grid and weight_scale, bit for bit) so that a change to the set-up can
// show that it computes exactly what it did. For docs/BENCHMARKS.md, "Live camera set-up":
//   build/bin/live_lens_setup_time SCENE.json [--repeat R] [--threads N]
#include <algorithm>
#include <bit>
#include <chrono>
#include <ctime>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <tbb/task_arena.h>
#include <xxhash.h>
#include <CLI/CLI.hpp>

#include "common/camera/camera_config.h"
#include "common/camera/live_lens.h"
#include "common/config/cli.h"
#include "render/scene/scene_file.h"

namespace {

// XXH64 of every field add_pupil_grids fills.
std::uint64_t fingerprint(const lensbake::camera::LiveLens& lens) {
    std::vector<std::uint64_t> words{std::bit_cast<std::uint64_t>(lens.weight_scale),
                                     lens.bands.size(), lens.shaped_bands.size()};
    for (const auto* bands : {&lens.bands, &lens.shaped_bands})
        for (const lensbake::camera::PupilGrid& g : *bands) {
            for (const double v : {g.x0_mm, g.y0_mm, g.cell_w_mm, g.cell_h_mm, g.open_area_mm2})
                words.push_back(std::bit_cast<std::uint64_t>(v));
            words.push_back(g.open_cells.size());
            for (const std::uint16_t c : g.open_cells) words.push_back(c);
        }
    return XXH64(words.data(), words.size() * sizeof(std::uint64_t), 0);
}

double cpu_seconds() {
    timespec t{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    using namespace lensbake;
    using Clock = std::chrono::steady_clock;
    CLI::App app{"live_lens_setup_time: the live realistic camera's set-up (pupil grids)"};
    std::string scene_path;
    int threads = 0, repeat = 5;
    app.add_option("scene", scene_path, "scene file (a realistic camera)")->required();
    app.add_option("--threads", threads, "threads (default: every core)");
    app.add_option("--repeat", repeat, "runs")->capture_default_str()->check(CLI::PositiveNumber);
    if (const auto done = config::parse_command_line(app, argc, argv, "live_lens_setup_time"))
        return *done;

    auto scene = render::load_scene(scene_path);
    if (!scene) {
        fmt::print(stderr, "live_lens_setup_time: {}\n", scene.error());
        return 1;
    }
    const camera::LensSetup setup = camera::lens_setup(scene->camera, scene->film);
    const auto t0 = Clock::now();
    auto optics = camera::make_lens_optics(setup);
    if (!optics) {
        fmt::print(stderr, "live_lens_setup_time: {}\n", optics.error());
        return 1;
    }
    const double optics_s = std::chrono::duration<double>(Clock::now() - t0).count();

    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    std::vector<double> wall, cpu;
    std::uint64_t print = 0;
    for (int run = 0; run < repeat; ++run) {
        camera::LiveLens lens = *optics;
        const double c0 = cpu_seconds();
        const auto w0 = Clock::now();
        tl::expected<void, std::string> done;
        arena.execute([&] { done = camera::add_pupil_grids(lens); });
        wall.push_back(std::chrono::duration<double>(Clock::now() - w0).count());
        cpu.push_back(cpu_seconds() - c0);
        if (!done) {
            fmt::print(stderr, "live_lens_setup_time: {}\n", done.error());
            return 1;
        }
        print = fingerprint(lens);
        fmt::print("run {}: add_pupil_grids {:.3f} s wall, {:.3f} s CPU\n", run, wall.back(),
                   cpu.back());
    }
    fmt::print(
        "{} | threads {} | make_lens_optics {:.3f} s | add_pupil_grids median {:.3f} s wall, "
        "{:.3f} s CPU ({} runs) | grids {:016x}\n",
        scene->name, arena.max_concurrency(), optics_s, median(wall), median(cpu), repeat, print);
    return 0;
}
