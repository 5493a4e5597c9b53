// The scene file's camera and film blocks (common/camera/camera_config.h), the camera frame and
// the pinhole and thin-lens cameras.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "common/camera/camera_config.h"
#include "common/camera/camera_frame.h"
#include "common/camera/pinhole_camera.h"
#include "common/camera/thin_lens_camera.h"

using namespace lensbake::camera;
using namespace lensbake::config;
using Catch::Matchers::Contains;

namespace {

nlohmann::json parse(const std::string& text) {
    auto j = parse_json(text, "t.json");
    REQUIRE(j);
    return *j;
}

// Reads a camera block; returns the error ("" when none).
std::string camera_error(const std::string& block, CameraConfig* out = nullptr) {
    const nlohmann::json j = parse(block);
    JsonFields f(j, "t.json", "camera");
    CameraConfig c = read_camera_config(f, ".");
    if (out) *out = c;
    auto done = f.finish();
    return done ? std::string() : done.error();
}

}  // namespace

TEST_CASE("camera_config: JSON syntax errors give file:line:col", "[camera]") {
    auto j = parse_json("{\n  \"a\": 1,\n  \"b\": ]\n}", "x.json");
    REQUIRE_FALSE(j);
    CHECK_THAT(j.error(), Contains("x.json:3:"));
}

TEST_CASE("camera_config: duplicate keys are errors", "[camera]") {
    auto j = parse_json(R"({"film": {"width": 10, "width": 20}})", "x.json");
    REQUIRE_FALSE(j);
    CHECK_THAT(j.error(), Contains("duplicate key \"width\""));
    // the same key in two different objects is fine
    CHECK(parse_json(R"({"a": {"k": 1}, "b": {"k": 2}})", "x.json"));
}

TEST_CASE("camera_config: a misspelt key names the closest valid one", "[camera]") {
    const std::string e = camera_error(R"({"type": "pinhole", "focus_mm": 3})");
    CHECK_THAT(e, Contains("t.json: camera.focus_mm: unknown key"));
    CHECK_THAT(e, Contains("did you mean \"focus_m\"?"));
    // nothing close: the valid keys are listed
    CHECK_THAT(camera_error(R"({"type": "pinhole", "zzzzzzzzzzzz": 3})"),
               Contains("valid keys: type, lens, focus_m"));
}

TEST_CASE("camera_config: wrong types and values name the key path", "[camera]") {
    using Case = std::pair<std::string, std::string>;
    const Case c = GENERATE(
        Case{R"({"type": "fisheye"})",
             "camera.type: expected realistic, thinlens or pinhole, got \"fisheye\""},
        Case{R"({})", "camera.type: missing"},
        Case{R"({"type": "pinhole", "focus_m": -1})",
             "camera.focus_m: expected a positive number, got -1"},
        Case{R"({"type": "pinhole", "focus_m": "far"})",
             "camera.focus_m: expected a positive number, got \"far\""},
        Case{R"({"type": "pinhole", "position": [1, 2]})", "camera.position: expected [x, y, z]"},
        Case{R"({"type": "pinhole", "sensor_mm": [36, 0]})",
             "camera.sensor_mm: expected [width, height]"},
        Case{R"({"type": "pinhole", "lens": "no/such.lens"})",
             "camera.lens: file not found: \"no/such.lens\""},
        Case{R"({"type": "pinhole", "fstop": 0})",
             "camera.fstop: expected a positive number, got 0"});
    CAPTURE(c.first);
    CHECK_THAT(camera_error(c.first), Contains("t.json: " + c.second));
}

TEST_CASE("camera_config: values and defaults", "[camera]") {
    CameraConfig c;
    REQUIRE(camera_error(R"({"type": "thinlens", "focus_m": 3.5, "fstop": 4,
                             "sensor_mm": [24, 24], "position": [1, 2, 3]})",
                         &c) == "");
    CHECK(c.type == CameraType::thin_lens);
    CHECK(c.focus_m == 3.5);
    CHECK(c.fstop == 4.0);
    CHECK_FALSE(c.aperture_mm);
    CHECK(c.sensor_width_mm == 24.0);
    CHECK(c.position_m == glm::dvec3(1, 2, 3));
    CHECK(c.look_at_m == glm::dvec3(0, 0, -1));  // default
    CHECK(c.up == glm::dvec3(0, 1, 0));

    // a lens path relative to the project root resolves to an existing file
    REQUIRE(camera_error(R"({"type": "realistic", "lens": "lenses/double-gauss-50mm.lens"})", &c) ==
            "");
    CHECK_THAT(c.lens_path, Contains("lenses/double-gauss-50mm.lens"));

    const nlohmann::json j =
        parse(R"({"width": 64, "height": 32, "spp": 8, "seed": 7, "exposure": -1.5})");
    JsonFields f(j, "t.json", "film");
    const FilmConfig film = read_film_config(f);
    REQUIRE(f.finish());
    CHECK(film.width == 64);
    CHECK(film.height == 32);
    CHECK(film.spp == 8);
    CHECK(film.seed == 7);
    CHECK(film.exposure_stops == -1.5);

    const nlohmann::json bad = parse(R"({"width": 12.5})");
    JsonFields g(bad, "t.json", "film");
    read_film_config(g);
    CHECK_THAT(g.finish().error(),
               Contains("film.width: expected an integer in [1, 16384], got 12.5"));
}

TEST_CASE("camera_config: checks across the blocks", "[camera]") {
    FilmConfig film;  // 200 x 200
    CameraConfig c;
    c.sensor_width_mm = c.sensor_height_mm = 36.0;
    CHECK(check_camera_film(c, film, "s.json"));

    CameraConfig realistic = c;
    realistic.type = CameraType::realistic;
    CHECK_THAT(check_camera_film(realistic, film, "s.json").error(),
               Contains("s.json: camera.lens: a realistic camera needs a lens file"));

    CameraConfig both = c;
    both.aperture_mm = 10.0;
    both.fstop = 2.0;
    CHECK_THAT(check_camera_film(both, film, "s.json").error(), Contains("not both"));

    CameraConfig parallel = c;
    parallel.up = glm::dvec3(0, 0, 1);  // the default view looks along -z
    CHECK_THAT(check_camera_film(parallel, film, "s.json").error(), Contains("camera.up"));

    CameraConfig same = c;
    same.look_at_m = same.position_m;
    CHECK_THAT(check_camera_film(same, film, "s.json").error(), Contains("camera.look_at"));

    CameraConfig wide = c;
    wide.sensor_height_mm = 24.0;  // 3:2 sensor, square film
    CHECK_THAT(check_camera_film(wide, film, "s.json").error(),
               Contains("camera.sensor_mm: a 36 x 24 mm sensor does not match the 200 x 200 film"));
}

TEST_CASE("camera_frame: maps camera axes to right, up and forward", "[camera]") {
    // looking along +x from (1, 2, 3) with y up: right = cross(+x, +y) = +z
    const CameraFrame f = make_camera_frame({1, 2, 3}, {4, 2, 3}, {0, 0.5, 0}, 50.0);
    const auto near = [](glm::dvec3 a, glm::dvec3 b) { return glm::length(a - b) < 1e-12; };
    CHECK(near(direction_to_scene(f, {1, 0, 0}), {0, 0, 1}));
    CHECK(near(direction_to_scene(f, {0, 1, 0}), {0, 1, 0}));
    CHECK(near(direction_to_scene(f, {0, 0, -1}), {1, 0, 0}));
    // the sensor centre is the camera's position; 1000 mm toward the object is 1 m forward
    CHECK(near(point_to_scene(f, {0, 0, 50}), {1, 2, 3}));
    CHECK(near(point_to_scene(f, {0, 0, -950}), {2, 2, 3}));
    CHECK(near(point_to_scene(f, {10, 0, 50}), {1, 2, 3.01}));
    // a rotation: determinant +1 (no mirror)
    CHECK(glm::determinant(f.scene_from_camera) == Approx(1.0));
}

TEST_CASE("pinhole_camera: pixel x goes right, y goes down, through the pinhole", "[camera]") {
    const PinholeCamera cam{50.0, 36.0, 24.0, 30, 20};
    CameraRay rays[16];
    const int x = GENERATE(0, 7, 29);
    const int y = GENERATE(0, 11, 19);
    pinhole_rays(cam, 3, x, y, 0, 16, rays);
    for (const CameraRay& r : rays) {
        CHECK(r.weight == 1.0f);
        CHECK(r.o_mm == glm::vec3(0.0f));
        CHECK(glm::length(r.d) == Approx(1.0f).epsilon(1e-6));
        // where the ray meets z = -f: the mirror image of the sensor point, inside the pixel
        const double t = -50.0 / r.d.z;
        const double u = r.d.x * t / 36.0 + 0.5;   // 0 at the left edge of the image
        const double v = -r.d.y * t / 24.0 + 0.5;  // 0 at the top
        CHECK(u * 30 >= x - 1e-4);
        CHECK(u * 30 <= x + 1 + 1e-4);
        CHECK(v * 20 >= y - 1e-4);
        CHECK(v * 20 <= y + 1 + 1e-4);
    }
}

TEST_CASE("thin_lens_camera: focusing and aperture", "[camera]") {
    const double f = GENERATE(35.0, 50.0, 100.0);
    const double focus_m = GENERATE(1.0, 2.5, 10.0);
    auto cam = make_thin_lens_camera(f, 2.8, focus_m, 36, 36, 40, 40);
    REQUIRE(cam);
    // 1/f = 1/s_o + 1/s_i and s_o + s_i = the focus distance
    CHECK(1.0 / cam->object_distance_mm + 1.0 / cam->image_distance_mm == Approx(1.0 / f));
    CHECK(cam->object_distance_mm + cam->image_distance_mm == Approx(1000.0 * focus_m));
    CHECK(cam->aperture_radius_mm == Approx(f / 5.6));
    CHECK(sensor_z_mm(*cam) == cam->image_distance_mm);

    // every ray leaves the aperture disc and crosses the focus plane where the lens centre
    // images the sample's sensor point: inside the pixel's image on that plane
    const int x = 5, y = 31;
    CameraRay rays[16];
    thin_lens_rays(*cam, 9, x, y, 0, 16, rays);
    const double scale = cam->object_distance_mm / cam->image_distance_mm;
    for (const CameraRay& r : rays) {
        CHECK(r.o_mm.z == 0.0f);
        CHECK(std::hypot(r.o_mm.x, r.o_mm.y) <= cam->aperture_radius_mm * (1 + 1e-6));
        const double t = -cam->object_distance_mm / r.d.z;
        const double qx = r.o_mm.x + t * r.d.x, qy = r.o_mm.y + t * r.d.y;
        const double u = qx / (36.0 * scale) + 0.5, v = -qy / (36.0 * scale) + 0.5;
        CHECK(u * 40 >= x - 1e-3);
        CHECK(u * 40 <= x + 1 + 1e-3);
        CHECK(v * 40 >= y - 1e-3);
        CHECK(v * 40 <= y + 1 + 1e-3);
    }
}

TEST_CASE("thin_lens_camera: rejects what cannot be focused", "[camera]") {
    CHECK_THAT(make_thin_lens_camera(50, 2, 0.19, 36, 24, 30, 20).error(), Contains("4f = 0.2 m"));
    CHECK(make_thin_lens_camera(50, 2, 0.2, 36, 24, 30, 20));  // exactly 4f: s_o = s_i = 2f
    CHECK_FALSE(make_thin_lens_camera(0, 2, 2, 36, 24, 30, 20));
    CHECK_FALSE(make_thin_lens_camera(50, -1, 2, 36, 24, 30, 20));
}

TEST_CASE("cameras: rays are a pure function of seed, pixel and sample", "[camera]") {
    const PinholeCamera pin{50.0, 36.0, 36.0, 16, 16};
    const auto thin = *make_thin_lens_camera(50, 2, 3, 36, 36, 16, 16);
    CameraRay a[8], b[8], c[8];
    pinhole_rays(pin, 1, 3, 4, 8, 8, a);
    pinhole_rays(pin, 1, 3, 4, 8, 8, b);
    pinhole_rays(pin, 2, 3, 4, 8, 8, c);
    for (int k = 0; k < 8; ++k) {
        CHECK(a[k].d == b[k].d);
        CHECK(a[k].d != c[k].d);
    }
    // samples [8, 16) asked for alone equal the same samples of a call for [0, 16)
    CameraRay all[16];
    thin_lens_rays(thin, 5, 2, 9, 0, 16, all);
    thin_lens_rays(thin, 5, 2, 9, 8, 8, a);
    for (int k = 0; k < 8; ++k) {
        CHECK(all[8 + k].o_mm == a[k].o_mm);
        CHECK(all[8 + k].d == a[k].d);
    }
}

TEST_CASE("camera_config: lens set-up from the blocks", "[camera]") {
    CameraConfig c;
    c.lens_path = "x.lens";
    c.focus_m = 4.0;
    c.fstop = 5.6;
    c.sensor_width_mm = 24;
    c.sensor_height_mm = 16;
    FilmConfig film;
    film.width = 300;
    film.height = 200;
    const LensSetup s = lens_setup(c, film);
    CHECK(s.lens_path == "x.lens");
    CHECK(s.focus_m == 4.0);
    CHECK(s.fstop == 5.6);
    CHECK_FALSE(s.aperture_mm);
    CHECK(s.sensor_width_mm == 24);
    CHECK(s.sensor_height_mm == 16);
    CHECK(s.width == 300);
    CHECK(s.height == 200);
}

TEST_CASE("camera_config: a scene file's camera and film blocks alone", "[camera]") {
    const auto path = std::filesystem::temp_directory_path() / "lensbake_camera_config_test.json";
    std::ofstream(path)
        << R"({"camera": {"type": "realistic", "lens": "lenses/double-gauss-50mm.lens",
                                           "sensor_mm": [36, 24], "focus_m": 3},
                               "film": {"width": 300, "height": 200, "spp": 32},
                               "shapes": "the renderer's business"})";
    auto cf = load_camera_film(path.string());
    REQUIRE(cf);
    CHECK(cf->camera.type == CameraType::realistic);
    CHECK(cf->film.spp == 32);
    const LensSetup s = lens_setup(cf->camera, cf->film);
    CHECK(s.focus_m == 3.0);
    CHECK(s.width == 300);

    auto missing = read_camera_film(parse(R"({"film": {}})"), "s.json");
    CHECK_THAT(missing.error(), Contains("s.json: camera: missing"));
    auto bad_film = read_camera_film(
        parse(R"({"camera": {"type": "pinhole"}, "film": {"spp": -1}})"), "s.json");
    CHECK_THAT(bad_film.error(), Contains("s.json: film.spp"));
    CHECK_THAT(load_camera_film("/nonexistent/scene.json").error(), Contains("cannot open"));
    // imported formats: the way to a native scene, before any file is read
    for (const char* f : {"kitchen.pbrt", "duck.GLB", "duck.gltf"})
        CHECK_THAT(load_camera_film(f).error(),
                   Contains("--scene takes a native scene (.json)") && Contains("render convert"));
    std::filesystem::remove(path);
}

TEST_CASE("camera_config: every camera number is bounded, from the file or the command line",
          "[camera]") {
    // check_camera_film sees the values after the command line's overrides: each at an extreme
    // that would make a camera ray non-finite (docs/scene-format.md, "Limits")
    using Edit = void (*)(CameraConfig&, FilmConfig&);
    struct Case {
        Edit edit;
        const char* error;
    };
    const Case c = GENERATE(
        Case{[](CameraConfig& k, FilmConfig&) {
                 k.position_m = {0, 1, 1e300};
             },
             "camera.position: [0, 1, 1e300] is out of range: expected |x|, |y|, |z| <= 1e6 m"},
        Case{[](CameraConfig& k, FilmConfig&) {
                 k.position_m = {0, 0, 1e7};
             },
             "camera.position: [0, 0, 1e7] is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) {
                 k.look_at_m = {0, -1e300, 0};
             },
             "camera.look_at: [0, -1e300, 0] is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) {
                 k.up = {0, 1e300, 0};
             },
             "camera.up: [0, 1e300, 0] is not a direction"},
        Case{[](CameraConfig& k, FilmConfig&) {
                 k.up = {0, 1e-300, 0};
             },
             "camera.up: [0, 1e-300, 0] is not a direction"},
        Case{[](CameraConfig& k, FilmConfig&) { k.focus_m = 1e300; },
             "camera.focus_m: 1e300 m is out of range: expected (0, 1e6] m"},
        Case{[](CameraConfig& k, FilmConfig&) { k.focus_m = std::nan(""); },
             "camera.focus_m: nan m is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) { k.aperture_mm = 1e300; },
             "camera.aperture_mm: 1e300 mm is out of range: expected [0.001, 1e6] mm"},
        Case{[](CameraConfig& k, FilmConfig&) { k.aperture_mm = 1e-300; },
             "camera.aperture_mm: 1e-300 mm is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) { k.fstop = 1e-300; },
             "camera.fstop: 1e-300 is out of range: expected [0.1, 1e6]"},
        Case{[](CameraConfig& k, FilmConfig&) { k.focal_length_mm = 1e300; },
             "camera.focal_length_mm: 1e300 mm is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) { k.sensor_width_mm = k.sensor_height_mm = 1e300; },
             "camera.sensor_mm: 1e300 mm is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) { k.sensor_width_mm = k.sensor_height_mm = 1e-300; },
             "camera.sensor_mm: 1e-300 mm is out of range"},
        Case{[](CameraConfig& k, FilmConfig&) { k.aperture.rotation_deg = INFINITY; },
             "camera.aperture_rotation_deg: must be a finite number"},
        Case{[](CameraConfig&, FilmConfig& f) { f.exposure_stops = 1e300; },
             "film.exposure: 1e300 stops is out of range: expected [-64, 64] stops"},
        Case{[](CameraConfig&, FilmConfig& f) { f.exposure_stops = -INFINITY; },
             "film.exposure: -inf stops is out of range"},
        Case{[](CameraConfig&, FilmConfig& f) { f.exposure_stops = std::nan(""); },
             "film.exposure: nan stops is out of range"});
    FilmConfig film;
    CameraConfig camera;
    camera.type = CameraType::thin_lens;
    camera.fstop = 2.0;
    camera.sensor_width_mm = camera.sensor_height_mm = 36.0;
    REQUIRE(check_camera_film(camera, film, "s.json"));
    c.edit(camera, film);
    const auto checked = check_camera_film(camera, film, "s.json");
    REQUIRE_FALSE(checked);
    CHECK_THAT(checked.error(), Contains(std::string("s.json: ") + c.error));
}

TEST_CASE("camera_config: the bounds themselves are accepted", "[camera]") {
    FilmConfig film;
    film.exposure_stops = GENERATE(-64.0, 64.0);
    CameraConfig c;
    c.type = CameraType::thin_lens;
    c.position_m = {1e6, -1e6, 1e6};
    c.look_at_m = {-1e6, 1e6, -1e6};
    c.up = {1e6, 0, 1e6};
    c.focus_m = 1e6;
    c.fstop = 0.1;
    c.focal_length_mm = 1e6;
    c.sensor_width_mm = c.sensor_height_mm = 1e-3;
    const auto checked = check_camera_film(c, film, "s.json");
    INFO((checked ? std::string() : checked.error()));
    CHECK(checked);
}

TEST_CASE("camera_config: film.exposure and film.seed out of range name the key", "[camera]") {
    using Case = std::pair<std::string, std::string>;
    const Case c = GENERATE(
        Case{R"({"exposure": 1e300})", "film.exposure: expected a number in [-64, 64] stops"},
        Case{R"({"exposure": -65})", "film.exposure: expected a number in [-64, 64] stops"},
        Case{R"({"seed": -1})", "film.seed: expected a non-negative integer, got -1"},
        Case{R"({"seed": 18446744073709551616})",
             "film.seed: expected a non-negative integer, got 1.8446744073709552e+19"},
        Case{R"({"seed": 1e30})", "film.seed: expected a non-negative integer"},
        Case{R"({"seed": 2.5})", "film.seed: expected a non-negative integer, got 2.5"});
    CAPTURE(c.first);
    const nlohmann::json j = parse(c.first);
    JsonFields f(j, "t.json", "film");
    read_film_config(f);
    const auto done = f.finish();
    REQUIRE_FALSE(done);
    CHECK_THAT(done.error(), Contains("t.json: " + c.second));
    // the largest seed is kept exactly, not wrapped
    const nlohmann::json top = parse(R"({"seed": 18446744073709551615})");
    JsonFields g(top, "t.json", "film");
    CHECK(read_film_config(g).seed == 18446744073709551615ull);
}
