#include "render/bench/end_to_end.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>

#include <fmt/format.h>

#include "common/config/json_fields.h"
#include "common/config/search_path.h"
#include "render/bench/bench.h"

extern char** environ;

namespace lensbake::render {

namespace fs = std::filesystem;

namespace {

ProcessTimes median_of(const std::vector<ProcessTimes>& runs) {
    ProcessTimes m;
    const auto of = [&](auto field) {
        std::vector<double> v;
        for (const ProcessTimes& r : runs) v.push_back(field(r));
        return median(v);
    };
    m.wall_s = of([](const ProcessTimes& r) { return r.wall_s; });
    m.cpu_s = of([](const ProcessTimes& r) { return r.cpu_s; });
    m.rss_mb = of([](const ProcessTimes& r) { return r.rss_mb; });
    m.camera_s = of([](const ProcessTimes& r) { return r.camera_s; });
    m.tracing_s = of([](const ProcessTimes& r) { return r.tracing_s; });
    if (!runs.empty()) m.cache = runs.front().cache, m.status = runs.front().status;
    return m;
}

// A process's log (stdout and stderr); "" when it cannot be read.
std::string read_text(const std::string& path) {
    return read_file(path).value_or(std::string());
}

// The render summary line's camera and tracing times and cache field.
void parse_summary(const std::string& out, ProcessTimes& t) {
    // "... (camera 0.05 s, scene 0.00 s, tracing 1.23 s) ..." and "... | cache: FIELD | ..."
    const auto number_after = [&](const char* label, std::size_t from) {
        const std::size_t at = out.find(label, from);
        if (at == std::string::npos) return -1.0;
        char* end = nullptr;
        const double v = std::strtod(out.c_str() + at + std::strlen(label), &end);
        return end != out.c_str() + at + std::strlen(label) ? v : -1.0;
    };
    if (const std::size_t at = out.find("(camera "); at != std::string::npos) {
        t.camera_s = number_after("(camera ", at);
        t.tracing_s = number_after(", tracing ", at);
    }
    const std::string label = "| cache: ";
    if (const std::size_t at = out.find(label); at != std::string::npos) {
        const std::size_t begin = at + label.size();
        const std::size_t end = out.find(" |", begin);
        if (end != std::string::npos) t.cache = out.substr(begin, end - begin);
    }
}

EndToEndRow make_row(std::string scene, std::string regime, std::string config, int width,
                     int height, int spp) {
    EndToEndRow row;
    row.scene = std::move(scene);
    row.regime = std::move(regime);
    row.config = std::move(config);
    row.width = width, row.height = height, row.spp = spp;
    return row;
}

std::string ratio(double base, double x) {
    return base > 0.0 && x > 0.0 ? fmt::format("{:.2f}x", base / x) : std::string("-");
}

// The six scenes of the workflow, one camera for all: one cache serves them.
const std::vector<std::string> kWorkflowScenes = {
    "scenes/fig12-spheres.json",   "scenes/fig11-bunnies.json",   "scenes/fig10-defocus-0.json",
    "scenes/fig10-defocus-1.json", "scenes/fig10-defocus-2.json", "scenes/fig10-defocus-3.json"};
const std::vector<std::string> kWorkflowCamera = {
    "--sensor", "36x24", "--focus", "3.5", "--width", "480", "--height", "320", "--spp", "32"};

}  // namespace

std::vector<EndToEndScene> end_to_end_scenes() {
    const auto scene = [](const char* name, const char* file, std::vector<std::string> args = {}) {
        return EndToEndScene{name, config::resolve_scene_path(file, "."), std::move(args)};
    };
    return {scene("fig12", "scenes/fig12-spheres.json"),
            scene("bunny", "scenes/fig11-bunnies.json"),
            scene("spectral", "scenes/chromatic-aberration.json"),
            scene("canon-fig12", "scenes/fig12-spheres-canon.json"),
            scene("hexagon", "scenes/bokeh-hexagon.json")};
}

tl::expected<ProcessTimes, std::string> run_timed(const std::vector<std::string>& argv,
                                                  const std::vector<std::string>& env,
                                                  const std::string& log) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    // this environment, less the variables `env` sets (getenv would find the first of two)
    const auto key_of = [](const std::string& e) { return e.substr(0, e.find('=') + 1); };
    std::vector<std::string> env_text;
    for (char** e = environ; *e; ++e) {
        const std::string var(*e);
        if (std::none_of(env.begin(), env.end(),
                         [&](const std::string& set) { return key_of(set) == key_of(var); }))
            env_text.push_back(var);
    }
    for (const std::string& e : env) env_text.push_back(e);
    std::vector<char*> envp;
    for (const std::string& e : env_text) envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    const auto t0 = std::chrono::steady_clock::now();
    pid_t pid = 0;
    const int spawned = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (spawned != 0)
        return tl::unexpected(fmt::format("cannot run {}: {}", argv[0], std::strerror(spawned)));
    int status = 0;
    struct rusage usage {};
    while (::wait4(pid, &status, 0, &usage) < 0)
        if (errno != EINTR) return tl::unexpected(fmt::format("wait4: {}", std::strerror(errno)));
    ProcessTimes t;
    t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto seconds = [](const timeval& v) {
        return static_cast<double>(v.tv_sec) + 1e-6 * static_cast<double>(v.tv_usec);
    };
    t.cpu_s = seconds(usage.ru_utime) + seconds(usage.ru_stime);
    t.rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // KiB
    t.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    parse_summary(read_text(log), t);
    return t;
}

tl::expected<EndToEndReport, std::string> run_end_to_end(const EndToEndSettings& s) {
    EndToEndReport report;
    const fs::path dir = fs::path(s.out_dir) / "end-to-end";
    const fs::path caches = dir / "caches";
    std::error_code ec;
    fs::create_directories(caches, ec);
    if (ec)
        return tl::unexpected(fmt::format("{}: cannot create: {}", caches.string(), ec.message()));
    const std::string render = config::sibling_program("render");
    const std::string bake = config::sibling_program("bake");
    const auto say = [&](const std::string& m) {
        if (s.on_message) s.on_message(m);
    };
    std::vector<std::string> threads;
    if (s.threads > 0) threads = {"--threads", std::to_string(s.threads)};
    const std::string image = (dir / "image.exr").string();
    const std::string log = (dir / "last.log").string();
    const std::vector<std::string> grids_off = {"LENSBAKE_SETUP_CACHE=off"};

    // a command, its environment and the row it adds to
    struct Job {
        std::vector<std::string> argv, env;
        std::size_t row = 0;
        bool optional = false;  // may fail (the thin lens of a scene with a shaped stop): noted
    };
    const auto run_jobs = [&](std::vector<Job>& jobs) -> tl::expected<void, std::string> {
        for (int r = 0; r < s.repeats; ++r)
            for (std::size_t k = 0; k < jobs.size(); ++k) {
                const Job& j = jobs[r % 2 == 0 ? k : jobs.size() - 1 - k];
                EndToEndRow& row = report.rows[j.row];
                if (!row.failure.empty()) continue;
                auto t = run_timed(j.argv, j.env, log);
                if (!t) return tl::unexpected(t.error());
                if (t->status != 0) {
                    const std::string out = read_text(log);
                    if (!j.optional)
                        return tl::unexpected(
                            fmt::format("{} failed (exit {}):\n{}", j.argv[0], t->status, out));
                    row.failure = out.substr(0, out.find('\n'));
                    say(fmt::format("  {}: {}", row.config, row.failure));
                    continue;
                }
                row.runs.push_back(*t);
            }
        return {};
    };
    const auto bake_cache = [&](const std::string& scene_name, const std::string& regime,
                                const std::vector<std::string>& camera, const std::string& layout,
                                int w, int h, int spp) -> tl::expected<std::string, std::string> {
        const std::string file =
            (caches / fmt::format("{}-{}-{}.lbc", scene_name, regime, layout)).string();
        std::vector<std::string> argv = {bake, "cache"};
        argv.insert(argv.end(), camera.begin(), camera.end());
        argv.insert(argv.end(),
                    {"--layout", layout, "--out", file, "--cache-dir", caches.string()});
        EndToEndRow row = make_row(scene_name, regime, "bake-" + layout, w, h, spp);
        auto t = run_timed(argv, {}, log);
        if (!t) return tl::unexpected(t.error());
        if (t->status != 0)
            return tl::unexpected(fmt::format("bake cache failed:\n{}", read_text(log)));
        row.runs.push_back(*t);
        row.file_mb = static_cast<double>(fs::file_size(file, ec)) / 1e6;
        report.rows.push_back(std::move(row));
        return file;
    };

    // --- preview and final: per scene, the six configurations ----------------------------------
    for (const EndToEndRegime& regime : s.regimes)
        for (const EndToEndScene& scene : s.scenes) {
            say(fmt::format("end to end: {} {} ({}x{}, {} spp)", regime.name, scene.name,
                            regime.width, regime.height, regime.spp));
            std::vector<std::string> camera = {"--scene", scene.file};
            camera.insert(camera.end(), scene.args.begin(), scene.args.end());
            const std::vector<std::string> film = {"--width",  std::to_string(regime.width),
                                                   "--height", std::to_string(regime.height),
                                                   "--spp",    std::to_string(regime.spp)};
            camera.insert(camera.end(), film.begin(), film.end());
            auto pixel = bake_cache(scene.name, regime.name, camera, "pixel", regime.width,
                                    regime.height, regime.spp);
            if (!pixel) return tl::unexpected(pixel.error());
            auto radial = bake_cache(scene.name, regime.name, camera, "radial", regime.width,
                                     regime.height, regime.spp);
            if (!radial) return tl::unexpected(radial.error());
            std::vector<std::string> base = {render, scene.file};
            base.insert(base.end(), scene.args.begin(), scene.args.end());
            base.insert(base.end(), film.begin(), film.end());
            base.insert(base.end(), threads.begin(), threads.end());
            base.insert(base.end(), {"--cache-dir", caches.string(), "--out", image});
            struct Config {
                const char* name;
                std::vector<std::string> args, env;
            };
            const std::vector<Config> configs = {
                {"thinlens", {"--camera", "thinlens"}, {}},
                {"live-cold", {"--cache", "off"}, grids_off},
                {"live-pixel", {"--cache", "off"}, {}},
                {"cached-pixel", {"--cache", *pixel}, {}},
                {"live-radial", {"--cache", "off", "--plan", "radial"}, {}},
                {"cached-radial", {"--cache", *radial}, {}}};
            std::vector<Job> jobs;
            for (const Config& c : configs) {
                Job j{base, c.env, report.rows.size(), std::string(c.name) == "thinlens"};
                j.argv.insert(j.argv.end(), c.args.begin(), c.args.end());
                report.rows.push_back(make_row(scene.name, regime.name, c.name, regime.width,
                                               regime.height, regime.spp));
                jobs.push_back(std::move(j));
            }
            if (auto ok = run_jobs(jobs); !ok) return tl::unexpected(ok.error());
        }

    // --- the workflow: one camera, six scenes, one bake
    // --------------------------------------------
    if (s.workflow) {
        say("end to end: workflow (one lens, six scenes)");
        std::vector<std::string> camera = {"--scene",
                                           config::resolve_scene_path(kWorkflowScenes[0], ".")};
        camera.insert(camera.end(), kWorkflowCamera.begin(), kWorkflowCamera.end());
        auto pixel = bake_cache("workflow", "workflow", camera, "pixel", 480, 320, 32);
        if (!pixel) return tl::unexpected(pixel.error());
        auto radial = bake_cache("workflow", "workflow", camera, "radial", 480, 320, 32);
        if (!radial) return tl::unexpected(radial.error());
        std::vector<Job> jobs;
        for (const std::string& file : kWorkflowScenes) {
            const std::string path = config::resolve_scene_path(file, ".");
            const std::string name = fs::path(path).stem().string();
            for (const auto& [config, args] :
                 std::vector<std::pair<std::string, std::vector<std::string>>>{
                     {"live-pixel", {"--cache", "off"}},
                     {"cached-pixel", {"--cache", *pixel}},
                     {"cached-radial", {"--cache", *radial}}}) {
                Job j{{render, path}, {}, report.rows.size(), false};
                j.argv.insert(j.argv.end(), kWorkflowCamera.begin(), kWorkflowCamera.end());
                j.argv.insert(j.argv.end(), threads.begin(), threads.end());
                j.argv.insert(j.argv.end(), {"--cache-dir", caches.string(), "--out", image});
                j.argv.insert(j.argv.end(), args.begin(), args.end());
                report.rows.push_back(make_row(name, "workflow", config, 480, 320, 32));
                jobs.push_back(std::move(j));
            }
        }
        if (auto ok = run_jobs(jobs); !ok) return tl::unexpected(ok.error());
    }
    for (EndToEndRow& row : report.rows) row.median = median_of(row.runs);

    // --- CSV
    // ----------------------------------------------------------------------------------------
    std::string csv =
        "scene,regime,config,width,height,spp,repeats,wall_s,cpu_s,camera_s,tracing_s,rss_mb,"
        "cache_mb,cache\n";
    for (const EndToEndRow& r : report.rows) {
        const ProcessTimes& m = r.median;
        csv +=
            fmt::format("{},{},{},{},{},{},{},{:.4f},{:.4f},{:.4f},{:.4f},{:.1f},{:.2f},\"{}\"\n",
                        r.scene, r.regime, r.config, r.width, r.height, r.spp, r.runs.size(),
                        m.wall_s, m.cpu_s, m.camera_s, m.tracing_s, m.rss_mb, r.file_mb, m.cache);
    }
    report.csv_path = (dir / "end-to-end.csv").string();
    if (auto w = write_file(report.csv_path, csv); !w) return tl::unexpected(w.error());

    // --- summary
    // ------------------------------------------------------------------------------------
    const auto find = [&](const std::string& scene, const std::string& regime,
                          const std::string& config) -> const EndToEndRow* {
        for (const EndToEndRow& r : report.rows)
            if (r.scene == scene && r.regime == regime && r.config == config) return &r;
        return nullptr;
    };
    std::string md;
    for (const EndToEndRegime& regime : s.regimes) {
        md += fmt::format(
            "### {}: {} x {}, {} spp (medians of {})\n\n"
            "| scene | config | wall s | CPU s | camera s | tracing s | peak RSS MB | "
            "against its live twin: wall | CPU | tracing "
            "|\n|---|---|---|---|---|---|---|---|---|---|\n",
            regime.name, regime.width, regime.height, regime.spp, s.repeats);
        for (const EndToEndScene& scene : s.scenes) {
            for (const char* config :
                 {"bake-pixel", "bake-radial", "thinlens", "live-cold", "live-pixel",
                  "cached-pixel", "live-radial", "cached-radial"}) {
                const EndToEndRow* r = find(scene.name, regime.name, config);
                if (!r) continue;
                if (!r->failure.empty()) {
                    md += fmt::format("| {} | {} | fails: {} | | | | | | | |\n", scene.name, config,
                                      r->failure);
                    continue;
                }
                const ProcessTimes& m = r->median;
                std::string versus = "| | |";
                const std::string c = config;
                const EndToEndRow* twin =
                    c == "cached-pixel"    ? find(scene.name, regime.name, "live-pixel")
                    : c == "cached-radial" ? find(scene.name, regime.name, "live-radial")
                                           : nullptr;
                if (twin)
                    versus = fmt::format("{} | {} | {} |", ratio(twin->median.wall_s, m.wall_s),
                                         ratio(twin->median.cpu_s, m.cpu_s),
                                         ratio(twin->median.tracing_s, m.tracing_s));
                const std::string label =
                    c.starts_with("bake") ? fmt::format("{} ({:.1f} MB)", c, r->file_mb) : c;
                md += fmt::format(
                    "| {} | {} | {:.3f} | {:.3f} | {} | {} | {:.0f} | {}\n", scene.name, label,
                    m.wall_s, m.cpu_s, m.camera_s >= 0 ? fmt::format("{:.3f}", m.camera_s) : "-",
                    m.tracing_s >= 0 ? fmt::format("{:.3f}", m.tracing_s) : "-", m.rss_mb, versus);
            }
        }
        md += "\n";
    }
    if (s.workflow) {
        double live_wall = 0, live_cpu = 0;
        std::map<std::string, std::pair<double, double>> cached;
        for (const EndToEndRow& r : report.rows) {
            if (r.regime != "workflow") continue;
            if (r.config == "live-pixel")
                live_wall += r.median.wall_s, live_cpu += r.median.cpu_s;
            else {
                cached[r.config].first += r.median.wall_s;
                cached[r.config].second += r.median.cpu_s;
            }
        }
        md += fmt::format(
            "### workflow: one lens, six scenes (480 x 320, 32 spp; medians of {}, summed)\n\n"
            "| | wall s | CPU s | against live: wall | CPU |\n|---|---|---|---|---|\n"
            "| six live renders | {:.3f} | {:.3f} | | |\n",
            s.repeats, live_wall, live_cpu);
        for (const char* layout : {"pixel", "radial"}) {
            const std::string c = fmt::format("cached-{}", layout);
            const EndToEndRow* b = find("workflow", "workflow", fmt::format("bake-{}", layout));
            const double bw = b ? b->median.wall_s : 0, bc = b ? b->median.cpu_s : 0;
            const auto [w, cpu] = cached[c];
            md += fmt::format("| bake once ({} layout, {:.1f} MB) | {:.3f} | {:.3f} | | |\n",
                              layout, b ? b->file_mb : 0.0, bw, bc);
            md += fmt::format("| six renders with it | {:.3f} | {:.3f} | {} | {} |\n", w, cpu,
                              ratio(live_wall, w), ratio(live_cpu, cpu));
            md += fmt::format("| bake + six renders | {:.3f} | {:.3f} | {} | {} |\n", bw + w,
                              bc + cpu, ratio(live_wall, bw + w), ratio(live_cpu, bc + cpu));
        }
        md += "\n";
    }
    report.summary_markdown = md;
    report.summary_path = (dir / "summary.md").string();
    if (auto w = write_file(report.summary_path, md); !w) return tl::unexpected(w.error());
    return report;
}

}  // namespace lensbake::render
