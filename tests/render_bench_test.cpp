// The bench (render/bench/bench.h, render/bench/plot_svg.h): equal-error interpolation against
// hand-worked power laws, the plot's axes, and a smoke run of `render bench` on a tiny scene: its
// CSV has the documented columns and one row per run, cached and live modes of one plan measure the
// same error (their images are bit-identical), the SVG is well-formed with a polyline per mode, and
// the reference is reused while its inputs are unchanged.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "render/bench/bench.h"
#include "render/bench/end_to_end.h"
#include "render/bench/plot_svg.h"

using namespace lensbake;
using namespace lensbake::render;
namespace fs = std::filesystem;

namespace {

struct TempDir {
    fs::path path;
    TempDir() : path(fs::temp_directory_path() / fmt::format("lensbake-bench-{}", ::getpid())) {
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
};

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string field;
    std::istringstream in(s);
    while (std::getline(in, field, sep)) out.push_back(field);
    if (!s.empty() && s.back() == sep) out.emplace_back();
    return out;
}

// Well-formedness of the SVG's XML, enough for this writer: every element closed in order,
// attribute values quoted, '&' only in the four entities the writer uses. Returns the problem.
std::string xml_problem(const std::string& text) {
    std::vector<std::string> open;
    std::size_t i = 0;
    while (i < text.size()) {
        if (text[i] == '&') {
            bool ok = false;
            for (const char* e : {"&amp;", "&lt;", "&gt;", "&quot;"})
                if (text.compare(i, std::strlen(e), e) == 0) ok = true;
            if (!ok) return fmt::format("bare & at {}", i);
            ++i;
            continue;
        }
        if (text[i] == '>') return fmt::format("stray > at {}", i);
        if (text[i] != '<') {
            ++i;
            continue;
        }
        const std::size_t end = text.find('>', i);
        if (end == std::string::npos) return "unterminated tag";
        const std::string tag = text.substr(i + 1, end - i - 1);
        i = end + 1;
        if (tag.starts_with("?")) continue;  // the XML declaration
        if (tag.starts_with("/")) {
            if (open.empty() || open.back() != tag.substr(1))
                return fmt::format("</{}> closes <{}>", tag.substr(1),
                                   open.empty() ? "nothing" : open.back());
            open.pop_back();
            continue;
        }
        // attributes: name="value", every = followed by a quote
        bool in_quote = false;
        for (std::size_t k = 0; k < tag.size(); ++k) {
            if (tag[k] == '"') in_quote = !in_quote;
            if (!in_quote && tag[k] == '=' && (k + 1 >= tag.size() || tag[k + 1] != '"'))
                return fmt::format("unquoted attribute in <{}>", tag);
            if (in_quote && tag[k] == '<') return fmt::format("< in an attribute of <{}>", tag);
        }
        if (in_quote) return fmt::format("unbalanced quote in <{}>", tag);
        const std::string name = tag.substr(0, tag.find_first_of(" \n/"));
        if (!tag.ends_with("/")) open.push_back(name);
    }
    if (!open.empty()) return fmt::format("<{}> never closed", open.back());
    return {};
}

std::size_t count(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
        ++n;
    return n;
}

}  // namespace

TEST_CASE("bench: equal-error speedup on power laws is their ratio", "[render][bench]") {
    // baseline t = 1 / e^2 (uniform sampling), faster t = 0.25 / e^2: 4x at every error, and the
    // log-log interpolation is exact on a power law: t(0.08) = 1 / 0.0064 = 156.25
    const std::vector<ErrorTime> baseline = {{0.1, 100.0}, {0.05, 400.0}, {0.01, 10000.0}};
    const std::vector<ErrorTime> faster = {{0.2, 6.25}, {0.08, 39.0625}, {0.02, 625.0}};
    CHECK(time_at_error(baseline, 0.08).value() == Approx(156.25).epsilon(1e-12));
    const auto s = equal_error_speedup(baseline, faster);
    REQUIRE(s);
    // 0.2 lies outside the baseline's RMSE range [0.01, 0.1]: not compared (no extrapolation)
    REQUIRE(s->speedup.size() == 2);
    CHECK(s->errors[0] == 0.02);
    CHECK(s->errors[1] == 0.08);
    CHECK(s->geo_mean == Approx(4.0).epsilon(1e-12));
    CHECK(s->min == Approx(4.0).epsilon(1e-12));
    CHECK(s->max == Approx(4.0).epsilon(1e-12));
}

TEST_CASE("bench: time at RMSE interpolates in log-log and never extrapolates", "[render][bench]") {
    // (0.1, 10) and (0.01, 1000): halfway in log e (e = 10^-1.5) is halfway in log t (t = 100)
    const std::vector<ErrorTime> curve = {{0.01, 1000.0}, {1.0, 1.0}, {0.1, 10.0}};
    CHECK(time_at_error(curve, std::pow(10.0, -1.5)).value() == Approx(100.0).epsilon(1e-12));
    // (1, 1) to (0.1, 10): e = 0.5 -> log t = log10(1/0.5) = 0.30103: t = 2
    CHECK(time_at_error(curve, 0.5).value() == Approx(2.0).epsilon(1e-12));
    CHECK(time_at_error(curve, 0.1).value() == 10.0);  // a point itself
    CHECK_FALSE(time_at_error(curve, 0.005));
    CHECK_FALSE(time_at_error(curve, 2.0));
    CHECK_FALSE(time_at_error(std::vector<ErrorTime>{}, 0.1));
    // speedups at given errors only: one of them is outside the faster curve
    const std::vector<ErrorTime> faster = {{0.1, 5.0}, {0.01, 250.0}};
    const std::vector<double> at = {0.1, 0.5};
    const auto s = equal_error_speedup(curve, faster, at);
    REQUIRE(s);
    REQUIRE(s->speedup.size() == 1);
    CHECK(s->geo_mean == Approx(2.0));
    // no overlap at all
    const std::vector<ErrorTime> far = {{10.0, 1.0}, {5.0, 4.0}};
    CHECK_FALSE(equal_error_speedup(curve, far));
}

TEST_CASE("plot: axes span whole decades and bad points are rejected", "[render][bench]") {
    CHECK(decade_range(0.03, 0.7).lo == -2);
    CHECK(decade_range(0.03, 0.7).hi == 0);
    CHECK(decade_range(1.0, 10.0).lo == 0);
    CHECK(decade_range(1.0, 10.0).hi == 1);
    CHECK(decade_range(0.1, 0.1).lo == -1);  // one value: one decade
    CHECK(decade_range(0.1, 0.1).hi == 0);
    CHECK(decade_range(0.002, 300.0).lo == -3);
    CHECK(decade_range(0.002, 300.0).hi == 3);
    CHECK(tick_label(0.01) == "0.01");
    CHECK(tick_label(100.0) == "100");
    CHECK(tick_label(1e6) == "1e+06");
    CHECK(xml_escape("a<b & \"c\">") == "a&lt;b &amp; &quot;c&quot;&gt;");

    LogLogPlot plot;
    plot.title = "t";
    CHECK_FALSE(loglog_svg(plot));  // no points
    plot.series.push_back({"zero", {{1.0, 0.0}}, false});
    CHECK_FALSE(loglog_svg(plot));  // log axes cannot show 0
    plot.series[0].points[0].y = 0.5;
    plot.series.push_back({"a <b>", {{0.5, 0.2}, {2.0, 0.05}}, true});
    const auto svg = loglog_svg(plot);
    REQUIRE(svg);
    CHECK(xml_problem(*svg).empty());
    CHECK(count(*svg, "<polyline") == 1);         // a one-point series has a marker only
    CHECK(count(*svg, "stroke-dasharray") == 2);  // the dashed series: its line and legend line
    CHECK(svg->find("a &lt;b&gt;") != std::string::npos);
}

TEST_CASE("bench: a tiny run writes the CSV and a valid SVG and reuses its reference",
          "[render][bench]") {
    const TempDir dir;
    const fs::path scene_path = dir.path / "tiny.json";
    {
        // 50 mm double Gauss at f/2 focused at 2 m: a floor, a chrome sphere in focus, an emitter
        // far out of focus (bokeh), a quad light
        std::ofstream(scene_path) << R"({
            "camera": {"type": "realistic", "lens": "lenses/double-gauss-50mm.lens",
                       "focus_m": 2.0, "sensor_mm": [24, 18],
                       "position": [0, 0.3, 2], "look_at": [0, 0.15, 0]},
            "film": {"width": 32, "height": 24, "spp": 16, "seed": 3},
            "render": {"max_depth": 2},
            "materials": {"floor": {"type": "diffuse", "albedo": 0.4},
                          "chrome": {"type": "mirror", "tint": 0.8},
                          "glow": {"type": "emissive", "radiance": [8, 6, 4]}},
            "shapes": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0],
                        "material": "floor"},
                       {"type": "sphere", "center": [0, 0.15, 0], "radius": 0.15,
                        "material": "chrome"},
                       {"type": "sphere", "center": [-0.3, 0.35, -2.5], "radius": 0.03,
                        "material": "glow"}],
            "lights": [{"type": "quad", "corner": [-0.3, 2, -0.5], "edge_u": [0.6, 0, 0],
                        "edge_v": [0, 0, 0.6], "radiance": [20, 20, 20]}]})";
    }
    const fs::path out = dir.path / "out";
    const std::vector<std::string> args = {"bench",           scene_path.string(),
                                           "--width",         "16",
                                           "--spp",           "16,32",
                                           "--targets",       "0.3,0.1",
                                           "--max-spp",       "32",
                                           "--min-spp",       "16",
                                           "--reference-spp", "128",
                                           "--repeats",       "2",
                                           "--regimes",       "curve",
                                           "--out",           out.string()};
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    REQUIRE(run_bench(static_cast<int>(argv.size()), argv.data()) == 0);

    // --- the CSV: the documented columns, one row per (mode, point) ----------------------------
    const std::string csv = slurp(out / "bench.csv");
    std::vector<std::string> lines = split(csv, '\n');
    if (!lines.empty() && lines.back().empty()) lines.pop_back();
    REQUIRE(!lines.empty());
    CHECK(lines[0] == kBenchCsvColumns);
    const std::vector<std::string> columns = split(std::string(kBenchCsvColumns), ',');
    // 6 uniform modes x 2 sample counts + 3 adaptive modes x 2 targets
    REQUIRE(lines.size() == 1 + 6 * 2 + 3 * 2);
    const auto col = [&](const std::string& name) {
        const auto it = std::find(columns.begin(), columns.end(), name);
        REQUIRE(it != columns.end());
        return static_cast<std::size_t>(it - columns.begin());
    };
    std::map<std::string, double> rmse_of;  // "mode spp target" -> RMSE
    std::map<std::string, int> rows_per_mode;
    for (std::size_t i = 1; i < lines.size(); ++i) {
        const std::vector<std::string> f = split(lines[i], ',');
        REQUIRE(f.size() == columns.size());
        CHECK(f[col("scene")] == "tiny");
        CHECK(f[col("width")] == "16");
        CHECK(f[col("height")] == "12");  // the scene's 4:3 aspect
        CHECK(f[col("repeats")] == "2");
        CHECK(split(f[col("times_s")], ' ').size() == 2);
        const double t = std::stod(f[col("time_s")]);
        CHECK(t > 0.0);
        CHECK(std::stod(f[col("time_min_s")]) <= t);
        CHECK(std::stod(f[col("time_max_s")]) >= t);
        const double rmse = std::stod(f[col("rmse")]);
        CHECK(rmse > 0.0);
        CHECK(std::stod(f[col("relmse")]) > 0.0);
        CHECK(std::stod(f[col("relmse_eps")]) == 0.01);
        CHECK(std::stoull(f[col("rays")]) >= std::stoull(f[col("camera_rays")]));
        const std::string mode = f[col("mode")];
        REQUIRE(bench_mode_from_string(mode));
        ++rows_per_mode[mode];
        if (is_adaptive(*bench_mode_from_string(mode))) {
            CHECK(f[col("sampling")] == "adaptive");
            CHECK(f[col("spp")] == "32");
            CHECK(std::stod(f[col("mean_spp")]) >= 16.0);
            CHECK(std::stod(f[col("mean_spp")]) <= 32.0);
        } else {
            CHECK(f[col("sampling")] == "uniform");
            CHECK(std::stod(f[col("mean_spp")]) == std::stod(f[col("spp")]));
        }
        rmse_of[mode + " " + f[col("spp")] + " " + f[col("target_error")]] = rmse;
    }
    CHECK(rows_per_mode.size() == kAllBenchModes.size());
    // a cache gives the live rays of its plan bit for bit: the same image, the same error
    for (const char* spp : {"16", "32"}) {
        CHECK(rmse_of.at(fmt::format("cached-pixel {} ", spp)) ==
              rmse_of.at(fmt::format("live-pixel {} ", spp)));
        CHECK(rmse_of.at(fmt::format("cached-radial {} ", spp)) ==
              rmse_of.at(fmt::format("live-radial {} ", spp)));
    }
    for (const char* target : {"0.3", "0.1"})
        CHECK(rmse_of.at(fmt::format("adaptive-cached-pixel 32 {}", target)) ==
              rmse_of.at(fmt::format("adaptive-live-pixel 32 {}", target)));
    // more samples, less error (the live camera against its own kind of reference)
    CHECK(rmse_of.at("live-pixel 32 ") < rmse_of.at("live-pixel 16 "));

    // --- the plot: well-formed SVG, one polyline and one legend entry per mode ------------------
    const std::string svg = slurp(out / "tiny.svg");
    CHECK(svg.starts_with("<?xml"));
    CHECK(svg.find(R"(<svg xmlns="http://www.w3.org/2000/svg")") != std::string::npos);
    CHECK(xml_problem(svg).empty());
    CHECK(count(svg, "<polyline") == kAllBenchModes.size());
    for (BenchMode m : kAllBenchModes) CHECK(svg.find(to_string(m)) != std::string::npos);

    // --- the summary, the caches' record; the caches themselves are removed ----------------------
    const std::string summary = slurp(out / "summary.md");
    CHECK(summary.find("| cached vs live, uniform, pixel plan | cached-pixel | live-pixel |") !=
          std::string::npos);
    CHECK(summary.find("### tiny (16 x 12 px") != std::string::npos);
    const std::vector<std::string> caches = split(slurp(out / "caches.csv"), '\n');
    CHECK(caches[0] == "scene,layout,spp,rays,file_bytes,lens_setup_s,bake_s,path");
    CHECK(caches.size() == 1 + 2 * 2 + 1);  // (pixel, radial) x (16, 32 spp), and the trailing ""
    CHECK(fs::is_empty(out / "caches"));

    // --- the reference is reused while its inputs are unchanged; other settings make another ---
    BenchSettings again;
    again.scenes = {scene_path.string()};
    again.out_dir = out.string();
    again.width = 16;
    again.uniform_spp = {16};
    again.adaptive_targets = {0.3};
    again.adaptive_max_spp = 16;
    again.reference_spp = 128;
    again.repeats = 1;
    again.modes = {BenchMode::pinhole};
    auto reused = run_benchmark(again);
    REQUIRE(reused);
    REQUIRE(reused->references.size() == 1);
    CHECK(reused->references[0].reused);
    again.reference_spp = 64;
    auto fresh = run_benchmark(again);
    REQUIRE(fresh);
    CHECK_FALSE(fresh->references[0].reused);
    CHECK(fresh->references[0].path != reused->references[0].path);
}

TEST_CASE("bench: end to end, each render a process of its own, timed and compared with its twin",
          "[render][bench]") {
    const TempDir dir;
    EndToEndSettings s;
    s.scenes = {{"fig12", std::string(LENSBAKE_SOURCE_DIR) + "/scenes/fig12-spheres.json", {}}};
    s.regimes = {{"tiny", 24, 24, 4}};
    s.repeats = 1;
    s.out_dir = dir.path.string();
    auto report = run_end_to_end(s);
    REQUIRE(report);
    // two bakes and six renders, each with its times and its summary line's fields
    REQUIRE(report->rows.size() == 2 + 6);
    std::map<std::string, const EndToEndRow*> by;
    for (const EndToEndRow& r : report->rows) {
        CAPTURE(r.config);
        REQUIRE(r.failure.empty());
        REQUIRE(r.runs.size() == 1);
        CHECK(r.median.status == 0);
        CHECK(r.median.wall_s > 0.0);
        CHECK(r.median.cpu_s > 0.0);
        CHECK(r.median.rss_mb > 1.0);
        by[r.config] = &r;
        if (r.config.starts_with("bake")) {
            CHECK(r.file_mb > 0.0);
        } else {
            CHECK(r.median.tracing_s >= 0.0);
            CHECK(r.median.camera_s >= 0.0);
        }
    }
    CHECK(by.at("cached-pixel")->median.cache.starts_with("pixel "));
    CHECK(by.at("cached-radial")->median.cache.starts_with("radial "));
    CHECK(by.at("live-pixel")->median.cache == "off (live)");
    const std::string csv = slurp(report->csv_path);
    CHECK(csv.starts_with("scene,regime,config,width,height,spp,repeats,wall_s,cpu_s,"));
    CHECK(std::count(csv.begin(), csv.end(), '\n') == 1 + 8);
    CHECK(report->summary_markdown.find("| fig12 | cached-pixel |") != std::string::npos);
    CHECK(report->summary_markdown.find("### tiny: 24 x 24, 4 spp") != std::string::npos);
}
