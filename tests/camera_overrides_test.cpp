// The one override path (common/camera/camera_overrides.h) and the command-line conventions
// (common/config/cli.h) as the bake and render executables show them.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "common/cache/reader.h"
#include "common/camera/camera_overrides.h"
#include "common/config/names.h"
#include "common/config/search_path.h"
#include "common/config/suggest.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::camera;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("camera-overrides");
}

struct Set {
    CameraConfig camera;
    FilmConfig film;
};

// A 300 x 200 film on a 36 x 24 sensor, a realistic camera with the 50 mm double Gauss.
Set realistic() {
    Set s;
    s.camera.type = CameraType::realistic;
    s.camera.lens_path = std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens";
    s.film.width = 300;
    s.film.height = 200;
    return s;
}

testing::CommandResult run(const std::string& program, const std::string& args) {
    return testing::run_command(fmt::format("{}/{} {}", LENSBAKE_BIN_DIR, program, args));
}

}  // namespace

TEST_CASE("camera overrides: one side of the film keeps its aspect", "[camera][config]") {
    Set s = realistic();
    FilmOverrides f;
    f.width = 150;
    const auto notes = apply_overrides(s.camera, s.film, {}, f, "t.json");
    REQUIRE(notes);
    CHECK(s.film.width == 150);
    CHECK(s.film.height == 100);
    CHECK(s.camera.sensor_height_mm == 24.0);  // the aspect did not change: nor did the sensor
    REQUIRE(notes->size() == 1);
    CHECK_THAT(notes->front(), Contains("height 100"));

    Set h = realistic();
    FilmOverrides g;
    g.height = 50;
    REQUIRE(apply_overrides(h.camera, h.film, {}, g, "t.json"));
    CHECK(h.film.width == 75);
}

TEST_CASE("camera overrides: a new aspect takes the sensor's height along, and says so",
          "[camera][config]") {
    Set s = realistic();
    FilmOverrides f;
    f.width = 200;
    f.height = 200;
    const auto notes = apply_overrides(s.camera, s.film, {}, f, "t.json");
    REQUIRE(notes);
    CHECK(s.camera.sensor_width_mm == 36.0);
    CHECK(s.camera.sensor_height_mm == 36.0);
    REQUIRE(notes->size() == 1);
    CHECK_THAT(notes->front(), Contains("36 x 36 mm"));

    // an explicit sensor must match the new film, as a scene's sensor_mm must
    Set t = realistic();
    CameraOverrides c;
    c.sensor_width_mm = 36.0;
    c.sensor_height_mm = 24.0;
    const auto refused = apply_overrides(t.camera, t.film, c, f, "t.json");
    REQUIRE_FALSE(refused);
    CHECK_THAT(refused.error(), Contains("sensor_mm"));
}

TEST_CASE("camera overrides: exclusive options clear each other", "[camera][config]") {
    Set s = realistic();
    s.camera.aperture_mm = 10.0;
    s.camera.aperture.mask_path = "mask.png";
    s.camera.focal_length_mm = 35.0;
    CameraOverrides c;
    c.fstop = 4.0;
    c.blades = 6;
    const auto notes = apply_overrides(s.camera, s.film, c, {}, "t.json");
    REQUIRE(notes);
    CHECK(s.camera.fstop == 4.0);
    CHECK_FALSE(s.camera.aperture_mm);
    CHECK(s.camera.aperture.blades == 6);
    CHECK(s.camera.aperture.mask_path.empty());
    CHECK_FALSE(s.camera.focal_length_mm);  // the realistic camera's lens fixes it
}

TEST_CASE(
    "camera overrides: --camera thinlens on a lens with a shaped stop drops the shape, "
    "with a note",
    "[camera][config]") {
    Set s = realistic();
    s.camera.aperture.blades = 6;
    s.camera.aperture.rotation_deg = 15.0;
    CameraOverrides c;
    c.type = CameraType::thin_lens;
    const auto notes = apply_overrides(s.camera, s.film, c, {}, "t.json");
    REQUIRE(notes);
    CHECK(s.camera.type == CameraType::thin_lens);
    CHECK_FALSE(s.camera.aperture.any());
    REQUIRE(notes->size() == 1);
    CHECK(notes->front() ==
          "--camera thinlens: the scene's aperture shape ignored (only the "
          "realistic camera has a diaphragm to shape)");
    // a shape asked for on the same command line contradicts the camera: still an error
    Set t = realistic();
    c.blades = 5;
    const auto refused = apply_overrides(t.camera, t.film, c, {}, "t.json");
    REQUIRE_FALSE(refused);
    CHECK_THAT(refused.error(), Contains("camera.aperture_blades: only the realistic camera"));
}

TEST_CASE("camera overrides: a lens named on the command line is looked for on the search path",
          "[camera][config]") {
    Set s = realistic();
    CameraOverrides c;
    c.lens = "lenses/telephoto-250mm.lens";  // not in the working folder: the data folder's
    REQUIRE(apply_overrides(s.camera, s.film, c, {}, "t.json"));
    CHECK(fs::equivalent(s.camera.lens_path,
                         std::string(LENSBAKE_SOURCE_DIR) + "/lenses/telephoto-250mm.lens"));

    c.lens = "no-such-lens.lens";
    const auto missing = apply_overrides(s.camera, s.film, c, {}, "t.json");
    REQUIRE_FALSE(missing);
    CHECK_THAT(missing.error(), Contains("--lens: file not found: \"no-such-lens.lens\""));
    CHECK_THAT(missing.error(), Contains(config::data_folder()));
}

TEST_CASE("names: one table gives to_string, parsing and the choices", "[config]") {
    for (const CameraType t : {CameraType::realistic, CameraType::thin_lens, CameraType::pinhole})
        CHECK(config::from_name(kCameraTypeNames, to_string(t)) == t);
    CHECK_FALSE(config::from_name(kCameraTypeNames, "thin_lens"));
    CHECK(config::names(kCameraTypeNames) ==
          std::vector<std::string_view>{"realistic", "thinlens", "pinhole"});
    CHECK(config::names_text(kCameraTypeNames) == "realistic, thinlens or pinhole");
}

TEST_CASE("suggest: the closest name to a misspelling, nothing for a stranger", "[config]") {
    const std::vector<std::string> options{"--focus", "--fstop", "--aperture-mm"};
    CHECK(config::closest_name("--foccus", options) == "--focus");
    CHECK(config::closest_name("--aperture", options) == "--aperture-mm");  // a prefix
    CHECK(config::closest_name("--xyzzy", options).empty());
}

TEST_CASE("command line: usage errors exit with 1 and suggest the option", "[config][cli]") {
    struct Case {
        std::string program, args, expected;
    };
    const std::string scene = std::string(LENSBAKE_SOURCE_DIR) + "/scenes/default.json";
    const auto c = GENERATE_COPY(
        Case{"render", scene + " --foccus 3", "did you mean --focus?"},
        Case{"render", scene + " --focus -1", "expected a positive number, got \"-1\""},
        Case{"render", scene + " --focus inf", "expected a positive number, got \"inf\""},
        Case{"render", scene + " --fstop 1e999", "expected a positive number, got \"1e999\""},
        Case{"render", scene + " --seed -1", "expected an integer from 0 to"},
        Case{"render", scene + " --cache aoto", "neither auto, off nor an existing cache file"},
        Case{"render", scene + " -o out.jpg", "expected a .exr, .pfm or .png file name"},
        Case{"render", scene + " -o /proc/lensbake/x.png", "--out"},
        Case{"bake", "cach", "did you mean cache?"},
        Case{"bake", "cache --lens x --widht 3", "did you mean --width?"},
        Case{"bake", "cache --level 99 --scene " + scene, "--level"},
        Case{"bake", "inspect lenses/double-gauss-50mm.lens --fstop 2 --aperture-mm 3", "excludes"},
        Case{"bake", "diagram lenses/double-gauss-50mm.lens -o x.png", "the diagram is SVG"});
    CAPTURE(c.program, c.args);
    const auto r = run(c.program, c.args);
    CAPTURE(r.output);
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Contains(c.expected));
}

TEST_CASE("command line: --version and --help exit with 0", "[config][cli]") {
    for (const char* program : {"render", "bake"}) {
        const auto v = run(program, "--version");
        CHECK(v.exit_code == 0);
        CHECK_THAT(v.output, Contains("lensbake "));
    }
    const auto help = run("render", "--help");
    CHECK(help.exit_code == 0);
    CHECK_THAT(help.output, Contains("render bench"));
}

TEST_CASE("command line: bake cache --scene takes render's overrides, and render finds the cache",
          "[config][cli]") {
    // a scene without sensor_mm: the sensor takes the film's aspect, in bake as in render
    const fs::path scene = temp_dir() / "no-sensor.json";
    std::ofstream(scene) << fmt::format(
        R"({{"camera": {{"type": "realistic", "lens": "{}"}},
        "film": {{"width": 60, "height": 40, "spp": 4}},
        "materials": {{"grey": {{"type": "diffuse", "albedo": 0.5}}}},
        "lights": [{{"type": "point", "position": [0, 1, -2], "intensity": 1}}],
        "shapes": [{{"type": "sphere", "center": [0, 0, -3], "radius": 0.5,
                     "material": "grey"}}]}})",
        std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens");
    const fs::path caches = temp_dir() / "caches";
    const std::string overrides = "--width 30 --fstop 4";
    const auto baked = run("bake", fmt::format("cache --scene {} {} --cache-dir {}", scene.string(),
                                               overrides, caches.string()));
    CAPTURE(baked.output);
    REQUIRE(baked.exit_code == 0);
    const auto rendered =
        run("render", fmt::format("{} {} --cache-dir {} -o {}", scene.string(), overrides,
                                  caches.string(), (temp_dir() / "r.png").string()));
    CAPTURE(rendered.output);
    REQUIRE(rendered.exit_code == 0);
    CHECK_THAT(rendered.output, Contains("realistic cached"));
    CHECK_THAT(rendered.output, Contains("30x20"));

    // --if-missing: the cache is there and fits, nothing is baked (the file is not rewritten)
    fs::path cache_file;
    for (const auto& e : fs::directory_iterator(caches))
        if (e.path().extension() == ".lbc") cache_file = e.path();
    REQUIRE_FALSE(cache_file.empty());
    const auto written = fs::last_write_time(cache_file);
    const auto again = run("bake", fmt::format("cache --scene {} {} --cache-dir {} --if-missing",
                                               scene.string(), overrides, caches.string()));
    CAPTURE(again.output);
    CHECK(again.exit_code == 0);
    CHECK_THAT(again.output, Contains("is already baked for this camera (--if-missing)"));
    CHECK(fs::last_write_time(cache_file) == written);
    // ... and a file that is not this camera's cache is baked over, with a note
    std::ofstream(temp_dir() / "junk.lbc") << "not a cache";
    const auto over =
        run("bake", fmt::format("cache --scene {} {} -o {} --if-missing", scene.string(), overrides,
                                (temp_dir() / "junk.lbc").string()));
    CAPTURE(over.output);
    CHECK(over.exit_code == 0);
    CHECK_THAT(over.output, Contains("not a lens cache"));
    CHECK_THAT(over.output, Contains("baking it again"));
    CHECK(cache::CacheReader::open((temp_dir() / "junk.lbc").string()));

    // without the cache: the hint is the bake command with the same overrides, one line
    const auto live =
        run("render", fmt::format("{} --width 24 --cache-dir {} -o {}", scene.string(),
                                  caches.string(), (temp_dir() / "l.png").string()));
    CAPTURE(live.output);
    REQUIRE(live.exit_code == 0);
    CHECK_THAT(live.output,
               Contains(fmt::format("To bake it: {}/bake cache --scene {} --width 24\n",
                                    LENSBAKE_BIN_DIR, scene.string())));
}

TEST_CASE("search path: LENSBAKE_LENS_PATH finds a lens by its bare name", "[config]") {
    const fs::path folder = temp_dir() / "lens-folder";
    fs::create_directories(folder);
    fs::copy_file(std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens",
                  folder / "mine.lens", fs::copy_options::overwrite_existing);
    const auto without = run("bake", "inspect mine.lens");
    CHECK(without.exit_code == 1);
    const auto with =
        testing::run_command(fmt::format("LENSBAKE_LENS_PATH=/nonexistent:{} {}/bake inspect "
                                         "mine.lens",
                                         folder.string(), LENSBAKE_BIN_DIR));
    CAPTURE(with.output);
    CHECK(with.exit_code == 0);
    CHECK_THAT(with.output, Contains((folder / "mine.lens").string()));
}

TEST_CASE("search path: bake's lens arguments resolve from any folder", "[config][cli]") {
    // from a folder without lenses/: the data folder's lens, for every command that takes one
    const fs::path svg = temp_dir() / "tele.svg";
    const auto diagram = testing::run_command(
        fmt::format("cd {} && {}/bake diagram lenses/telephoto-250mm.lens -o {}",
                    temp_dir().string(), LENSBAKE_BIN_DIR, svg.string()));
    CAPTURE(diagram.output);
    CHECK(diagram.exit_code == 0);
    CHECK(fs::exists(svg));
    const auto trace = testing::run_command(
        fmt::format("cd {} && echo '0 0 60 0 0 -1' | {}/bake trace lenses/telephoto-250mm.lens",
                    temp_dir().string(), LENSBAKE_BIN_DIR));
    CAPTURE(trace.output);
    CHECK_THAT(trace.output, !Contains("cannot open"));
    // inspect's own focus may be at infinity (paraxial), which no camera set-up takes
    const auto inspect = testing::run_command(
        fmt::format("cd {} && {}/bake inspect lenses/telephoto-250mm.lens --focus inf",
                    temp_dir().string(), LENSBAKE_BIN_DIR));
    CAPTURE(inspect.output);
    CHECK(inspect.exit_code == 0);
    CHECK_THAT(inspect.output, Contains("infinity"));
}
