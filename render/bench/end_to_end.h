#pragma once
// `render bench --regimes preview,final,workflow`: what a user's `time` sees (docs/BENCHMARKS.md,
// "End to end"). Every render and bake runs as its own process -- `render` and `bake` from this
// build -- so that its time holds everything a user waits for: process start, scene load and
// Embree build, the camera's set-up (the live lens's pupil grids; opening a cache), tracing,
// writing the image. Per process: wall time, CPU time (user + sys, wait4), peak RSS, and from its
// summary line the tracing time and the camera set-up.
//
// | regime   | what                                                                          |
// |----------|-------------------------------------------------------------------------------|
// | preview  | each scene at 320 x 180, 16 spp (--quick: 160 x 90)                           |
// | final    | each scene at 1920 x 1080, 16 spp                                             |
// | workflow | one lens set-up, six scenes: bake once, render all six with the cache, against |
// |          | six live renders (the Figure 10 to 12 scenes at one camera: kWorkflowCamera)  |
//
// Per scene and regime: the pixel and the radial cache are baked (timed apart), then, repeats
// times in turn (every configuration once, then again in reverse order ...), the configurations
// below; medians are reported.
//
// | config         | command                                          |
// |----------------|--------------------------------------------------|
// | thinlens       | render S --camera thinlens                       |
// | live-cold      | render S --cache off, pupil grids not remembered |
// | live-pixel     | render S --cache off (the grids remembered)      |
// | cached-pixel   | render S --cache PIXEL.lbc                       |
// | live-radial    | render S --cache off --plan radial               |
// | cached-radial  | render S --cache RADIAL.lbc                      |
// A cached render and its live twin make the same image bit for bit (tests), so at equal spp
// they are at equal error: their speedup is the speedup at equal error.
//
// Scenes (kEndToEndScenes): Figure 12, the Figure 11 bunnies, the spectral chromatic-aberration
// scene, Figure 12 through the aspheric Canon RF 50 mm, the hexagonal-aperture bokeh scene.

#include <functional>
#include <string>
#include <vector>

#include <tl/expected.hpp>

namespace lensbake::render {

struct EndToEndScene {
    std::string name;               // "fig12", "canon-fig12" ...
    std::string file;               // scene file
    std::vector<std::string> args;  // extra render / bake cache arguments (e.g. --lens)
};

std::vector<EndToEndScene> end_to_end_scenes();  // the five above, files resolved

struct EndToEndRegime {
    std::string name;
    int width = 0, height = 0, spp = 0;
};

struct EndToEndSettings {
    std::vector<EndToEndScene> scenes;
    std::vector<EndToEndRegime> regimes;  // preview, final
    bool workflow = false;
    int repeats = 3;
    int threads = 0;  // 0: every core
    std::string out_dir = "out/bench";
    std::function<void(const std::string&)> on_message;
};

// One process: wall and CPU seconds, peak RSS, exit status, and what its summary line says.
struct ProcessTimes {
    double wall_s = 0.0, cpu_s = 0.0, rss_mb = 0.0;
    double camera_s = -1.0, tracing_s = -1.0;  // -1: not in the output
    std::string cache;                         // the summary's cache field
    int status = 0;
};

struct EndToEndRow {
    std::string scene, regime, config;
    int width = 0, height = 0, spp = 0;
    std::vector<ProcessTimes> runs;
    ProcessTimes median;   // field by field
    double file_mb = 0.0;  // bakes: the cache's size
    std::string failure;   // an optional configuration that failed: its first line of output
};

struct EndToEndReport {
    std::vector<EndToEndRow> rows;  // bakes ("bake-pixel", "bake-radial") and renders
    std::string csv_path, summary_path, summary_markdown;
};

tl::expected<EndToEndReport, std::string> run_end_to_end(const EndToEndSettings& settings);

// Runs argv (argv[0] a path) with `env` added, stdout and stderr to `log`; waits.
tl::expected<ProcessTimes, std::string> run_timed(const std::vector<std::string>& argv,
                                                  const std::vector<std::string>& env,
                                                  const std::string& log);

}  // namespace lensbake::render
