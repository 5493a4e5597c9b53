// Shaped apertures (optics/aperture_shape.h): polygons and masks as transmission functions,
// their exact areas, N -> infinity blades converging to the circle, the lens format's stop
// extras and the scene's overrides with their errors, the tracer's stop crossing, the camera:
// a defocused point's disc is the polygon (vertex directions and area), exposure follows the
// open area, the polygon's pupil grids waste few samples and stay unbiased, cached rays equal
// live ones in both layouts, one radial cache serves every shape, a circular stop skips it all.
#include <png.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "common/cache/format.h"
#include "common/cache/key.h"
#include "common/cache/reader.h"
#include "common/cache/writer.h"
#include "common/camera/cached_lens.h"
#include "common/camera/camera_config.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"
#include "common/optics/aperture_shape.h"
#include "common/optics/lens_file.h"
#include "common/optics/trace.h"
#include "common/sampling/random.h"
#include "tests/test_helpers.h"

using namespace lensbake;
namespace fs = std::filesystem;
using optics::StopShape;
using optics::StopShapeKind;

namespace {

constexpr double kPi = std::numbers::pi;

fs::path temp_dir() {
    return testing::temp_dir_named("aperture-shape");
}

std::string lens_path(const char* name) {
    return std::string(LENSBAKE_SOURCE_DIR) + "/lenses/" + name;
}

StopShape polygon(int blades, double rotation_deg = 0.0, double roundness = 0.0) {
    StopShape s;
    s.kind = StopShapeKind::polygon;
    s.blades = blades;
    s.rotation_deg = rotation_deg;
    s.roundness = roundness;
    return s;
}

optics::ApertureShape compiled(const StopShape& s, double diameter_mm = 10.0) {
    auto a = optics::make_aperture_shape(s, diameter_mm);
    REQUIRE(a);
    return *a;
}

// The integral of t over the stop by the midpoint rule, over the circle's area.
double integrated_fraction(const optics::ApertureShape& a, int n = 1500) {
    const double r = a.radius_mm, step = 2.0 * r / n;
    double sum = 0.0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const double x = -r + (i + 0.5) * step, y = -r + (j + 0.5) * step;
            if (x * x + y * y <= r * r) sum += optics::aperture_transmission(a, x, y);
        }
    return sum * step * step / (kPi * r * r);
}

// An 8- or 16-bit greyscale PNG (libpng's simplified writer), value(i, j) in [0, 1] at column i,
// row j (row 0 at the top).
template <class F>
fs::path write_png(const std::string& name, int width, int height, F value, bool wide = false) {
    const fs::path p = temp_dir() / name;
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    png.width = static_cast<png_uint_32>(width);
    png.height = static_cast<png_uint_32>(height);
    png.format = wide ? PNG_FORMAT_LINEAR_Y : PNG_FORMAT_GRAY;
    std::vector<std::uint16_t> wide_pixels(static_cast<size_t>(width) * height);
    std::vector<std::uint8_t> pixels(static_cast<size_t>(width) * height);
    for (int j = 0; j < height; ++j)
        for (int i = 0; i < width; ++i) {
            const double v = std::clamp(static_cast<double>(value(i, j)), 0.0, 1.0);
            wide_pixels[static_cast<size_t>(j) * width + i] =
                static_cast<std::uint16_t>(std::lround(v * 65535.0));
            pixels[static_cast<size_t>(j) * width + i] =
                static_cast<std::uint8_t>(std::lround(v * 255.0));
        }
    const void* data = wide ? static_cast<const void*>(wide_pixels.data()) : pixels.data();
    REQUIRE(png_image_write_to_file(&png, p.c_str(), 0, data, 0, nullptr));
    png_image_free(&png);
    return p;
}

void write_text(const fs::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << text;
}

// The native lens text of the 50 mm double Gauss with `stop_extras` on its stop row.
std::string double_gauss_text(const std::string& stop_extras) {
    return fmt::format(R"(lensbake-lens 1
surface   29.475     3.76        1.67    -      25.2
surface   84.83      0.12        1       -      25.2
surface   19.275     4.025       1.67    -      23
surface   40.77      3.275       1.699   -      23
surface   12.75      5.705       1       -      18
stop                 4.5                        17.1   {}
surface   -14.495    1.18        1.603   -      17
surface   40.77      6.065       1.658   -      20
surface   -20.385    0.19        1       -      20
surface   437.065    3.22        1.717   -      20
surface   -39.73     0           1       -      20
)",
                       stop_extras);
}

tl::expected<optics::Prescription, std::string> parse_with_stop(const std::string& extras) {
    return optics::parse_lens(double_gauss_text(extras), optics::LensFormat::native,
                              (temp_dir() / "test.lens").string());
}

camera::LensSetup setup_for(double fstop, const optics::ApertureOverrides& aperture = {},
                            double focus_m = 2.0, double sensor_w_mm = 20.0,
                            double sensor_h_mm = 15.0, int width = 40, int height = 30) {
    camera::LensSetup s;
    s.lens_path = lens_path("double-gauss-50mm.lens");
    s.focus_m = focus_m;
    s.fstop = fstop;
    s.sensor_width_mm = sensor_w_mm;
    s.sensor_height_mm = sensor_h_mm;
    s.width = width;
    s.height = height;
    s.aperture = aperture;
    return s;
}

optics::ApertureOverrides blades(int n, double rotation_deg = 0.0, double roundness = 0.0) {
    optics::ApertureOverrides o;
    o.blades = n;
    o.rotation_deg = rotation_deg;
    if (roundness > 0.0) o.roundness = roundness;
    return o;
}

camera::LiveLens live(const camera::LensSetup& s) {
    auto lens = camera::make_live_lens(s);
    REQUIRE(lens);
    return std::move(*lens);
}

// make_live_lens's lens for `s`, made once per set-up for the whole test run (the pupil grids
// take a few tenths of a second).
const camera::LiveLens& shared(const camera::LensSetup& s) {
    static std::mutex mutex;
    static std::map<std::string, std::unique_ptr<camera::LiveLens>> lenses;
    const optics::ApertureOverrides& a = s.aperture;
    const std::string id = fmt::format(
        "{} {} {} {} {} {} {} {} {} {} {} {}", s.lens_path, s.focus_m, s.fstop.value_or(0),
        s.sensor_width_mm, s.sensor_height_mm, s.width, s.height, a.blades.value_or(0),
        a.rotation_deg.value_or(0), a.roundness.value_or(0), a.mask_path, a.any());
    std::lock_guard lock(mutex);
    auto& lens = lenses[id];
    if (!lens) lens = std::make_unique<camera::LiveLens>(live(s));
    return *lens;
}

// The lens's optics and stop without pupil grids (enough for cache keys).
camera::LiveLens optics_only(const camera::LensSetup& s) {
    auto lens = camera::make_lens_optics(s);
    REQUIRE(lens);
    return std::move(*lens);
}

double mean_weight(const std::vector<camera::CameraRay>& rays) {
    double sum = 0.0;
    for (const auto& r : rays) sum += r.weight;
    return sum / static_cast<double>(rays.size());
}

bool same_bits(const std::vector<camera::CameraRay>& a, const std::vector<camera::CameraRay>& b) {
    return a.size() == b.size() &&
           std::memcmp(a.data(), b.data(), a.size() * sizeof(camera::CameraRay)) == 0;
}

}  // namespace

// --- the shape ----------------------------------------------------------------------------------

TEST_CASE("aperture shape: a polygon's vertices lie on the circle at the rotation", "[aperture]") {
    const int n = GENERATE(3, 5, 6, 9);
    const double rotation = GENERATE(0.0, 17.0, -40.0);
    CAPTURE(n, rotation);
    const auto a = compiled(polygon(n, rotation), 10.0);  // R = 5
    const double r = 5.0, apothem = r * std::cos(kPi / n);
    for (int k = 0; k < n; ++k) {
        const double vertex = (rotation + 360.0 * k / n) * kPi / 180.0;
        const double edge = vertex + kPi / n;  // the middle of the edge after vertex k
        const auto t = [&](double rho, double angle) {
            return optics::aperture_transmission(a, rho * std::cos(angle), rho * std::sin(angle));
        };
        CHECK(t(r * (1.0 - 1e-9), vertex) == 1.0);  // just inside the vertex
        CHECK(t(r * (1.0 + 1e-9), vertex) == 0.0);
        CHECK(t(apothem * (1.0 - 1e-9), edge) == 1.0);  // the straight edge, at the apothem
        CHECK(t(apothem * (1.0 + 1e-9), edge) == 0.0);
    }
    CHECK(optics::aperture_transmission(a, 0.0, 0.0) == 1.0);
}

TEST_CASE("aperture shape: exact areas, by hand and by integrating t", "[aperture]") {
    // by hand: an N-gon inscribed in a unit circle has area (N / 2) sin(2 pi / N)
    CHECK(optics::open_area_fraction(compiled(polygon(3))) ==
          Approx(3.0 * std::sqrt(3.0) / (4.0 * kPi)).epsilon(1e-12));
    CHECK(optics::open_area_fraction(compiled(polygon(4))) == Approx(2.0 / kPi).epsilon(1e-12));
    CHECK(optics::open_area_fraction(compiled(polygon(6))) ==
          Approx(3.0 * std::sqrt(3.0) / (2.0 * kPi)).epsilon(1e-12));
    CHECK(optics::open_area_fraction(compiled(polygon(6, 0.0, 1.0))) == 1.0);
    // curved blades: the polygon plus N circular segments; against the integral of t
    const int n = GENERATE(3, 5, 8, 11);
    const double roundness = GENERATE(0.0, 0.25, 0.7, 0.999);
    CAPTURE(n, roundness);
    const auto a = compiled(polygon(n, 10.0, roundness));
    const double exact = optics::open_area_fraction(a);
    CHECK(integrated_fraction(a) == Approx(exact).margin(2e-3));
    // more roundness: more area, never past the circle
    if (roundness > 0.0)
        CHECK(exact > optics::open_area_fraction(compiled(polygon(n, 10.0, roundness * 0.5))));
    CHECK(exact <= 1.0);
    CHECK(optics::effective_f_number(4.0, exact) == Approx(4.0 / std::sqrt(exact)));
}

TEST_CASE("aperture shape: N -> infinity blades converges to the circle", "[aperture]") {
    // the area missing from the circle is 1 - N sin(2 pi / N) / (2 pi) ~ (2 pi^2 / 3) / N^2, and
    // so is the circle's area outside the polygon (the polygon lies inside the circle)
    double previous_missing = 1.0;
    for (int n : {3, 4, 6, 8, 12, 16, 24, 32, 48, 64}) {
        CAPTURE(n);
        const auto a = compiled(polygon(n, 7.0));
        const double missing = 1.0 - optics::open_area_fraction(a);
        CHECK(missing < previous_missing);
        CHECK(missing == Approx(1.0 - n * std::sin(2.0 * kPi / n) / (2.0 * kPi)).epsilon(1e-9));
        CHECK(missing <= 2.0 * kPi * kPi / 3.0 / (n * n));
        previous_missing = missing;
    }
    CHECK(previous_missing < 0.0017);  // 64 blades
    // pointwise: 64 blades differ from the circle only within R (1 - cos(pi / 64)) of its rim
    const auto a = compiled(polygon(64, 3.0), 10.0);
    const double ring = 5.0 * (1.0 - std::cos(kPi / 64));
    int differ = 0;
    for (int j = 0; j < 400; ++j)
        for (int i = 0; i < 400; ++i) {
            const double x = -5.0 + (i + 0.5) / 40.0, y = -5.0 + (j + 0.5) / 40.0;
            const double rho = std::hypot(x, y);
            if (rho > 5.0) continue;
            const bool inside = optics::aperture_transmission(a, x, y) == 1.0;
            if (!inside) {
                ++differ;
                CHECK(rho > 5.0 - ring);
            }
        }
    CHECK(differ > 0);
}

TEST_CASE("aperture shape: the polar half angle is the blade test", "[aperture]") {
    const int n = GENERATE(3, 6, 7);
    const double roundness = GENERATE(0.0, 0.5);
    const auto a = compiled(polygon(n, 12.0, roundness), 10.0);
    int checked = 0;
    for (std::uint32_t k = 0; k < 20000; ++k) {
        const sampling::SampleKey key{5, 0, k};
        const double rho = 5.2 * std::sqrt(sampling::uniform(key, 0));
        const double theta = 2.0 * kPi * sampling::uniform(key, 1);
        const double half = optics::polygon_half_angle_rad(a, rho);
        // angle from the nearest vertex
        const double period = 2.0 * kPi / n;
        double off = std::fmod(theta - a.rotation_rad, period);
        if (off < 0) off += period;
        off = std::min(off, period - off);
        if (std::abs(off - half) < 1e-9) continue;  // on the rim
        const bool inside =
            optics::aperture_transmission(a, rho * std::cos(theta), rho * std::sin(theta)) == 1.0;
        CHECK(inside == (off <= half));
        ++checked;
    }
    CHECK(checked > 19000);
}

TEST_CASE("aperture shape: one period of rotation is the same shape, compiled the same",
          "[aperture]") {
    const auto a = compiled(polygon(6, 10.0));
    const auto b = compiled(polygon(6, 70.0));
    const auto c = compiled(polygon(6, -50.0));
    CHECK(a.shape.rotation_deg == b.shape.rotation_deg);
    CHECK(a.shape.rotation_deg == c.shape.rotation_deg);
    CHECK(a.shape.rotation_deg == Approx(10.0));
    CHECK(a.normal_x == b.normal_x);
    CHECK(a.normal_y == c.normal_y);
    // roundness 1 is the circle: nothing to test
    CHECK(compiled(polygon(6, 10.0, 1.0)).circle);
    CHECK_FALSE(compiled(polygon(6, 10.0, 0.99)).circle);
    CHECK(compiled(StopShape{}).circle);
}

TEST_CASE("aperture shape: a mask reads as drawn from the sensor side, grey = transmission",
          "[aperture]") {
    // left half (columns 0..31) open, right half dark: open at -x
    const auto left = optics::load_aperture_mask(
        write_png("left.png", 64, 64, [](int i, int) { return i < 32 ? 1.0 : 0.0; }).string());
    REQUIRE(left);
    StopShape s;
    s.kind = StopShapeKind::mask;
    s.mask = *left;
    auto a = compiled(s, 10.0);
    CHECK(optics::aperture_transmission(a, -2.5, 0.0) == 1.0);
    CHECK(optics::aperture_transmission(a, 2.5, 0.0) == 0.0);
    CHECK(optics::aperture_transmission(a, -4.0, 4.0) == 0.0);  // outside the circle
    CHECK(optics::open_area_fraction(a) == Approx(0.5).margin(2e-3));
    // top half (rows 0..31) open: open at +y; turned by 90 degrees its top points to -x
    const auto top = optics::load_aperture_mask(
        write_png("top.png", 64, 64, [](int, int j) { return j < 32 ? 1.0 : 0.0; }).string());
    REQUIRE(top);
    s.mask = *top;
    a = compiled(s, 10.0);
    CHECK(optics::aperture_transmission(a, 0.0, 2.5) == 1.0);
    CHECK(optics::aperture_transmission(a, 0.0, -2.5) == 0.0);
    s.rotation_deg = 90.0;
    a = compiled(s, 10.0);
    CHECK(optics::aperture_transmission(a, -2.5, 0.0) == Approx(1.0));
    CHECK(optics::aperture_transmission(a, 2.5, 0.0) == Approx(0.0).margin(1e-12));
    // grey: the stored value over its maximum, 8 and 16 bits
    for (const bool wide : {false, true}) {
        const auto grey = optics::load_aperture_mask(
            write_png(
                wide ? "grey16.png" : "grey8.png", 16, 16, [](int, int) { return 0.25; }, wide)
                .string());
        REQUIRE(grey);
        s.mask = *grey;
        s.rotation_deg = 0.0;
        a = compiled(s, 10.0);
        const double stored = wide ? std::lround(0.25 * 65535) / 65535.0 : 64.0 / 255.0;
        CHECK(optics::aperture_transmission(a, 1.0, -2.0) == Approx(stored).epsilon(1e-6));
        CHECK(optics::open_area_fraction(a) == Approx(stored).epsilon(3e-3));
    }
}

TEST_CASE("aperture shape: bad masks are reported with the file", "[aperture]") {
    const fs::path text = temp_dir() / "not-a-png.png";
    write_text(text, "hello");
    const fs::path wide = write_png("wide.png", 10, 8, [](int, int) { return 1.0; });
    std::vector<char> bytes;
    {
        const fs::path good = write_png("good.png", 32, 32, [](int i, int) { return i / 31.0; });
        std::ifstream in(good, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    const fs::path truncated = temp_dir() / "truncated.png";
    write_text(truncated, std::string(bytes.data(), bytes.size() / 2));
    const fs::path missing = temp_dir() / "missing.png";
    struct Case {
        fs::path path;
        std::string message;
    };
    for (const Case& c : {Case{missing, "cannot open the mask file"}, Case{text, "not a PNG file"},
                          Case{wide, "is 10 x 8 px: a mask must be square"},
                          Case{truncated, "cannot decode the PNG"}}) {
        const auto m = optics::load_aperture_mask(c.path.string());
        REQUIRE_FALSE(m);
        INFO(m.error());
        CHECK(m.error().starts_with(c.path.string() + ": "));
        CHECK(m.error().find(c.message) != std::string::npos);
    }
}

// --- the lens format and the scene ----------------------------------------------------------

TEST_CASE("lens format: the stop row's shape", "[aperture]") {
    auto p = parse_with_stop("blades=6 rotation_deg=15");
    REQUIRE(p);
    CHECK(p->stop_shape.kind == StopShapeKind::polygon);
    CHECK(p->stop_shape.blades == 6);
    CHECK(p->stop_shape.rotation_deg == 15.0);
    CHECK(p->stop_shape.roundness == 0.0);
    p = parse_with_stop("roundness=0.4 blades=9");
    REQUIRE(p);
    CHECK(p->stop_shape.blades == 9);
    CHECK(p->stop_shape.roundness == 0.4);
    // a mask, relative to the lens file's folder
    write_png("star.png", 32, 32, [](int i, int j) { return (i + j) % 2; });
    p = parse_with_stop("mask=star.png rotation_deg=-30");
    REQUIRE(p);
    CHECK(p->stop_shape.kind == StopShapeKind::mask);
    REQUIRE(p->stop_shape.mask);
    CHECK(p->stop_shape.mask->size_px == 32);
    CHECK(p->stop_shape.mask->path == (temp_dir() / "star.png").string());
    CHECK(p->stop_shape.rotation_deg == -30.0);
    p = parse_with_stop("");
    REQUIRE(p);
    CHECK(p->stop_shape.kind == StopShapeKind::circle);
}

TEST_CASE("lens format: bad stop extras name the line and the key", "[aperture]") {
    write_png("oblong.png", 20, 10, [](int, int) { return 1.0; });
    struct Case {
        std::string extras, message;
    };
    const auto c = GENERATE(
        Case{"blades=2", "blades=2: expected an integer from 3 to 64"},
        Case{"blades=65", "blades=65: expected an integer from 3 to 64"},
        Case{"blades=6.5", "blades=6.5: expected an integer from 3 to 64"},
        Case{"blades=six", "blades=: expected a number, found 'six'"},
        Case{"blades=6 rotation_deg=nan", "rotation_deg=: 'nan' is not a finite number"},
        Case{"blades=6 rotation_deg=inf", "rotation_deg=: 'inf' is not a finite number"},
        Case{"blades=6 roundness=1.5", "roundness=1.5: expected a number from 0"},
        Case{"blades=6 roundness=-0.1", "roundness=-0.1: expected a number from 0"},
        Case{"roundness=0.5", "roundness= rounds the blades: it needs blades="},
        Case{"rotation_deg=10", "rotation_deg= needs blades= or mask="},
        Case{"mask=missing.png", "mask=missing.png: "},
        Case{"mask=oblong.png", "a mask must be square"},
        Case{"blades=6 mask=oblong.png", "blades= and mask= exclude each other"},
        Case{"blades=6 blades=7", "'blades' given twice"}, Case{"blades=", "blades= needs a value"},
        Case{"bladez=6",
             "unknown key 'bladez' (known on a stop row: blades, rotation_deg, "
             "roundness, mask)"});
    CAPTURE(c.extras);
    const auto p = parse_with_stop(c.extras);
    REQUIRE_FALSE(p);
    INFO(p.error());
    CHECK(p.error().starts_with((temp_dir() / "test.lens").string() + ":7: "));
    CHECK(p.error().find(c.message) != std::string::npos);
    if (c.extras == "mask=missing.png")
        CHECK(p.error().find("cannot open the mask file") != std::string::npos);
}

TEST_CASE("scene: aperture keys override the lens file's stop", "[aperture]") {
    const auto camera_film = [](const std::string& camera_keys) {
        const std::string text = fmt::format(
            R"({{"camera": {{"type": "realistic", "lens": "lenses/double-gauss-50mm.lens",
                             "fstop": 2.8 {}}}, "film": {{"width": 40, "height": 30}}}})",
            camera_keys);
        auto json = config::parse_json(text, "scene.json");
        REQUIRE(json);
        return camera::read_camera_film(*json, (temp_dir() / "scene.json").string());
    };
    auto ok = camera_film(R"(, "aperture_blades": 7, "aperture_rotation_deg": 12,
                             "aperture_roundness": 0.3)");
    REQUIRE(ok);
    CHECK(ok->camera.aperture.blades == 7);
    CHECK(ok->camera.aperture.rotation_deg == 12.0);
    CHECK(ok->camera.aperture.roundness == 0.3);
    const camera::LiveLens lens =
        optics_only(camera::lens_setup(ok->camera, ok->film));  // the overrides reach the camera
    CHECK(lens.aperture.shape.kind == StopShapeKind::polygon);
    CHECK(lens.aperture.shape.blades == 7);
    CHECK(lens.aperture.shape.rotation_deg == 12.0);
    CHECK(lens.aperture.shape.roundness == 0.3);

    write_png("scene-mask.png", 16, 16, [](int, int) { return 1.0; });
    ok = camera_film(R"(, "aperture_mask": "scene-mask.png")");
    REQUIRE(ok);
    CHECK(ok->camera.aperture.mask_path == (temp_dir() / "scene-mask.png").string());
}

TEST_CASE("scene: bad aperture keys name the key", "[aperture]") {
    const auto camera_film = [](const std::string& camera_keys) {
        const std::string text = fmt::format(
            R"({{"camera": {{"type": "realistic", "lens": "lenses/double-gauss-50mm.lens",
                             "fstop": 2.8 {}}}, "film": {{"width": 40, "height": 30}}}})",
            camera_keys);
        auto json = config::parse_json(text, "scene.json");
        REQUIRE(json);
        return camera::read_camera_film(*json, (temp_dir() / "scene.json").string());
    };
    write_png("scene-mask.png", 16, 16, [](int, int) { return 1.0; });
    struct Case {
        std::string keys, message;
    };
    const auto c = GENERATE(
        Case{R"(, "aperture_blades": 2)",
             "scene.json: camera.aperture_blades: expected an integer in [3, 64], got 2"},
        Case{R"(, "aperture_blades": 6.5)", "camera.aperture_blades: expected an integer"},
        Case{R"(, "aperture_roundness": 2)",
             "camera.aperture_roundness: expected a number in [0, 1], got 2"},
        Case{R"(, "aperture_rotation_deg": "left")",
             "camera.aperture_rotation_deg: expected a number"},
        Case{R"(, "aperture_mask": "nowhere.png")", "camera.aperture_mask: file not found"},
        Case{R"(, "aperture_blades": 6, "aperture_mask": "scene-mask.png")",
             "camera.aperture_mask: give aperture_blades or aperture_mask, not both"},
        Case{R"(, "aperture_roundness": 0.5, "aperture_mask": "scene-mask.png")",
             "camera.aperture_roundness: a mask has no blades to round"},
        Case{R"(, "aperture_blade": 6)", "camera.aperture_blade: unknown key (did you mean"});
    CAPTURE(c.keys);
    const auto bad = camera_film(c.keys);
    REQUIRE_FALSE(bad);
    INFO(bad.error());
    CHECK(bad.error().find(c.message) != std::string::npos);
}

TEST_CASE("scene: aperture overrides that contradict the lens's stop are errors", "[aperture]") {
    optics::ApertureOverrides o;
    o.roundness = 0.5;  // the double Gauss's stop is a circle
    auto lens = camera::make_live_lens(setup_for(2.8, o));
    REQUIRE_FALSE(lens);
    CHECK(lens.error().find("aperture_roundness: the stop has no blades") != std::string::npos);
    o = {};
    o.rotation_deg = 10.0;
    lens = camera::make_live_lens(setup_for(2.8, o));
    REQUIRE_FALSE(lens);
    CHECK(lens.error().find("aperture_rotation_deg: the stop is a circle") != std::string::npos);
    o = {};
    o.mask_path = (temp_dir() / "missing.png").string();
    lens = camera::make_live_lens(setup_for(2.8, o));
    REQUIRE_FALSE(lens);
    CHECK(lens.error().find("aperture_mask: ") != std::string::npos);
    CHECK(lens.error().find("cannot open the mask file") != std::string::npos);
    // a thin lens has no diaphragm to shape
    camera::CameraConfig c;
    c.type = camera::CameraType::thin_lens;
    c.fstop = 2.8;
    c.aperture.blades = 6;
    const auto checked = camera::check_camera_film(c, camera::FilmConfig{300, 200}, "s.json");
    REQUIRE_FALSE(checked);
    CHECK(checked.error() ==
          "s.json: camera.aperture_blades: only the realistic camera has a diaphragm to shape "
          "(this camera is thinlens)");
}

// --- the tracer ---------------------------------------------------------------------------------

TEST_CASE("trace: the stop crossing, scalar and batched alike", "[aperture]") {
    auto p = optics::load_lens(lens_path("double-gauss-50mm.lens"));
    REQUIRE(p);
    const auto lens = optics::make_trace_lens<double>(*p);
    REQUIRE(lens.stop_index == 5);
    const double stop_z = optics::vertex_z_mm(*p, 5);
    const double sensor_z = 72.0;
    optics::RayBatch batch;
    int through = 0, short_of_it = 0;
    for (int b = 0; b < 64; ++b) {
        std::vector<optics::LensRay<double>> rays;
        for (int l = 0; l < optics::kTraceBatch; ++l) {
            const sampling::SampleKey key{3, static_cast<std::uint32_t>(b),
                                          static_cast<std::uint32_t>(l)};
            const glm::dvec3 o(20.0 * sampling::uniform(key, 0) - 10.0,
                               20.0 * sampling::uniform(key, 1) - 10.0, sensor_z);
            const glm::dvec3 q(30.0 * sampling::uniform(key, 2) - 15.0,
                               30.0 * sampling::uniform(key, 3) - 15.0, 32.04);
            rays.push_back({o, q - o});
            optics::set_lane(batch, l, rays.back());
        }
        optics::trace_batch_to_object(lens, batch, optics::kTraceBatch,
                                      optics::StopCrossing::report);
        for (int l = 0; l < optics::kTraceBatch; ++l) {
            std::vector<glm::dvec3> path;
            const auto scalar = optics::trace_to_object(lens, rays[l], &path);
            const auto batched = optics::lane_result(batch, l);
            CHECK(std::memcmp(&scalar.stop_mm, &batched.stop_mm, sizeof scalar.stop_mm) == 0);
            // the stop is the 6th surface from the sensor side (index 5 of 11)
            const bool reached = scalar.passed() || scalar.blocked_at < 5;
            if (reached) {
                REQUIRE(path.size() >= 6);
                CHECK(path[5].z == Approx(stop_z));  // the point the tracer found there
                CHECK(scalar.stop_mm.x == path[5].x);
                CHECK(scalar.stop_mm.y == path[5].y);
                ++through;
            } else {
                CHECK(scalar.stop_mm == glm::dvec2(0.0));
                ++short_of_it;
            }
        }
    }
    CHECK(through > 100);
    CHECK(short_of_it > 100);
}

// --- the camera ---------------------------------------------------------------------------------

namespace {

// A point source's image, rendered from live camera rays: a small emitting sphere of radiance 1
// at (0, 0, sensor - distance) in lens space, every ray that hits it adds its weight.
struct PointImage {
    int size = 0;
    std::vector<double> pixels;
    double at(int x, int y) const { return pixels[static_cast<size_t>(y) * size + x]; }
};

PointImage point_image(const camera::LiveLens& lens, double distance_m, double source_mm, int spp) {
    const int n = lens.setup.width;
    PointImage im;
    im.size = n;
    im.pixels.assign(static_cast<size_t>(n) * n, 0.0);
    const glm::dvec3 centre(0.0, 0.0, lens.sensor_z_mm - distance_m * 1000.0);
    tbb::parallel_for(0, n, [&](int y) {
        std::vector<camera::CameraRay> rays(static_cast<size_t>(spp));
        for (int x = 0; x < n; ++x) {
            camera::live_lens_rays(lens, 17, x, y, 0, spp, rays.data());
            double sum = 0.0;
            for (const auto& r : rays) {
                if (r.weight == 0.0f) continue;
                const glm::dvec3 o(r.o_mm), d = glm::normalize(glm::dvec3(r.d));
                const glm::dvec3 oc = o - centre;
                const double b = glm::dot(oc, d);
                const double c = glm::dot(oc, oc) - source_mm * source_mm;
                if (b * b - c >= 0.0 && -b > 0.0) sum += r.weight;
            }
            im.pixels[static_cast<size_t>(y) * n + x] = sum / spp;
        }
    });
    return im;
}

// What the disc says about its shape: the plateau (mean over the inner part), the area (flux /
// plateau, px^2), and r(theta)^2 from the flux in angular wedges around the centre (image
// coordinates: x right, y up), whose N-th harmonic peaks at the vertex directions.
struct DiscShape {
    double plateau = 0.0;
    double flux = 0.0;
    double area_px2 = 0.0;
    double vertex_deg = 0.0;  // phase of the N-th harmonic: a vertex direction, mod 360 / N
    double harmonic = 0.0;    // its amplitude over the mean of r^2
};

DiscShape disc_shape(const PointImage& im, int blades, double inner_px) {
    const double c = 0.5 * im.size;
    double inner_sum = 0.0, flux = 0.0;
    int inner_count = 0;
    constexpr int kWedges = 360;
    std::vector<double> wedge(kWedges, 0.0);
    for (int y = 0; y < im.size; ++y)
        for (int x = 0; x < im.size; ++x) {
            const double dx = x + 0.5 - c, dy = c - (y + 0.5);  // y up
            const double v = im.at(x, y);
            flux += v;
            if (std::hypot(dx, dy) < inner_px) inner_sum += v, ++inner_count;
            double theta = std::atan2(dy, dx);
            if (theta < 0) theta += 2.0 * kPi;
            wedge[std::min(kWedges - 1, static_cast<int>(theta / (2.0 * kPi) * kWedges))] += v;
        }
    DiscShape s;
    s.plateau = inner_sum / inner_count;
    s.flux = flux;
    s.area_px2 = flux / s.plateau;
    std::complex<double> h(0.0), mean(0.0);
    for (int k = 0; k < kWedges; ++k) {
        const double theta = (k + 0.5) * 2.0 * kPi / kWedges;
        h += wedge[k] * std::exp(std::complex<double>(0.0, -blades * theta));
        mean += wedge[k];
    }
    // sum of cos(N (theta - v)) e^(-i N theta) ~ e^(-i N v): the phase is -N v
    s.vertex_deg = -std::arg(h) / blades * 180.0 / kPi;
    s.harmonic = std::abs(h) / std::abs(mean);
    return s;
}

// Angle difference modulo `period` degrees, in [0, period / 2].
double angle_apart(double a, double b, double period) {
    double d = std::fmod(a - b, period);
    if (d < 0) d += period;
    return std::min(d, period - d);
}

}  // namespace

TEST_CASE("camera: a defocused point's disc is the polygon, turned as the stop is",
          "[aperture][camera]") {
    struct Case {
        int blades;
        double rotation_deg;
        bool behind_focus;  // the point behind the plane of focus: bokeh shows the stop as is
    };
    const Case c = GENERATE(Case{5, 0.0, true}, Case{5, 20.0, false}, Case{6, 15.0, true},
                            Case{6, -25.0, false});
    CAPTURE(c.blades, c.rotation_deg, c.behind_focus);
    // 50 mm at f/2.8 (the diaphragm is the aperture stop), a 2 mm sensor of 120 x 120 px
    const double focus_m = c.behind_focus ? 0.6 : 3.0, point_m = c.behind_focus ? 3.0 : 0.6;
    const int px = 120;
    const double sensor_mm = 2.0;
    const auto shaped = live(
        setup_for(2.8, blades(c.blades, c.rotation_deg), focus_m, sensor_mm, sensor_mm, px, px));
    const auto& round = shared(setup_for(2.8, {}, focus_m, sensor_mm, sensor_mm, px, px));
    // a source whose sharp image is about 14 px in radius (magnification ~ f / distance): it
    // blurs the disc's rim, not its area, and lets enough samples hit it
    const double source_mm = point_m * 1000.0 * 0.233 / 50.0;
    const int spp = 160;
    const PointImage im = point_image(shaped, point_m, source_mm, spp);
    static std::map<bool, PointImage> references;  // the circle's disc, once per focus set-up
    if (!references.count(c.behind_focus))
        references[c.behind_focus] = point_image(round, point_m, source_mm, spp);
    const PointImage& ref = references[c.behind_focus];
    const DiscShape s = disc_shape(im, c.blades, 15.0);
    const DiscShape r = disc_shape(ref, c.blades, 15.0);
    const double fraction = optics::open_area_fraction(shaped.aperture);
    const double radius_px = std::sqrt(r.area_px2 / kPi);
    // the polygon's disc area: its flux over the plateau that every point of a disc has
    const double area_px2 = s.flux / r.plateau;
    CAPTURE(s.plateau, r.plateau, area_px2, r.area_px2, fraction, radius_px, s.vertex_deg,
            s.harmonic, r.harmonic);
    REQUIRE(radius_px > 30.0);  // a disc large against the pixels,
    REQUIRE(radius_px < 50.0);  // inside the image
    // every point of the disc sees the whole source: the same plateau as the circle's disc
    // (within the noise of ~10^4 hits each)
    CHECK(s.plateau == Approx(r.plateau).epsilon(0.04));
    // the area: the circle's disc times the polygon's share of the circle
    CHECK(area_px2 == Approx(fraction * r.area_px2).epsilon(0.03));
    // vertex directions: as the stop is for a point behind focus, turned 180 deg in front of it
    const double expected = c.rotation_deg + (c.behind_focus ? 0.0 : 180.0);
    CHECK(angle_apart(s.vertex_deg, expected, 360.0 / c.blades) < 2.5);
    CHECK(s.harmonic > 3.0 * r.harmonic);  // the polygon's corners, not noise
}

TEST_CASE("camera: exposure follows the open area, in both sample plans", "[aperture][camera]") {
    const double fstop = GENERATE(2.8, 5.6);
    CAPTURE(fstop);
    const auto& round = shared(setup_for(fstop));
    const auto& hexagon = shared(setup_for(fstop, blades(6, 10.0)));
    const camera::LiveRadialLens round_radial(round, 1024, 3);
    const camera::LiveRadialLens hexagon_radial(hexagon, 1024, 3);
    const double fraction = optics::open_area_fraction(hexagon.aperture);
    REQUIRE(fraction == Approx(0.8270).epsilon(1e-4));
    const int n = 20000;
    std::vector<camera::CameraRay> a(n), b(n);
    for (auto [x, y] : {std::pair{20, 15}, std::pair{19, 14}}) {  // around the centre
        camera::live_lens_rays(hexagon, 3, x, y, 0, n, a.data());
        camera::live_lens_rays(round, 3, x, y, 0, n, b.data());
        CHECK(mean_weight(a) == Approx(fraction * mean_weight(b)).epsilon(0.01));
        camera::live_radial_rays(hexagon_radial, x, y, 0, n, a.data());
        camera::live_radial_rays(round_radial, x, y, 0, n, b.data());
        CHECK(mean_weight(a) == Approx(fraction * mean_weight(b)).epsilon(0.01));
    }
}

TEST_CASE("camera: a polygon's pupil grids waste few samples and stay unbiased",
          "[aperture][camera]") {
    const int n_blades = GENERATE(5, 6, 9);
    CAPTURE(n_blades);
    const auto polygon_lens =
        live(setup_for(2.8, blades(n_blades, 23.0, n_blades == 9 ? 0.4 : 0.0)));
    // the same lens sampling the circle's grids and rejecting by the shape (as a mask does)
    camera::LiveLens rejecting = polygon_lens;
    rejecting.shaped_bands.clear();
    const double waste = camera::wasted_fraction(polygon_lens, 1, 64);
    const double waste_rejecting = camera::wasted_fraction(rejecting, 1, 64);
    CAPTURE(waste, waste_rejecting);
    CHECK(waste < 0.08);
    CHECK(waste < 0.6 * waste_rejecting);
    // the same expectation, at the centre, across the field and in the corners (cat's eyes),
    // at azimuths over every sector and its mirror
    const int n = 50000;
    std::vector<camera::CameraRay> a(n), b(n);
    for (auto [x, y] : {std::pair{20, 15}, std::pair{30, 15}, std::pair{27, 22}, std::pair{13, 4},
                        std::pair{1, 1}, std::pair{38, 28}, std::pair{2, 27}}) {
        camera::live_lens_rays(polygon_lens, 9, x, y, 0, n, a.data());
        camera::live_lens_rays(rejecting, 9, x, y, 0, n, b.data());
        INFO("pixel " << x << "," << y);
        CHECK(mean_weight(a) == Approx(mean_weight(b)).epsilon(0.012));
    }
}

TEST_CASE("camera: a circular stop skips the shape; round blades are the circle bit for bit",
          "[aperture][camera]") {
    const auto& round = shared(setup_for(2.8));
    CHECK(round.aperture.circle);
    CHECK(round.shaped_bands.empty());
    // blades of roundness 1 are the circle: the same rays, bit for bit, in both plans
    const auto rounded = live(setup_for(2.8, blades(6, 0.0, 1.0)));
    CHECK(rounded.aperture.circle);
    CHECK(rounded.shaped_bands.empty());
    std::vector<camera::CameraRay> a(64), b(64);
    const camera::LiveRadialLens ra(round, 64, 1), rb(rounded, 64, 1);
    for (auto [x, y] : {std::pair{20, 15}, std::pair{3, 28}}) {
        camera::live_lens_rays(round, 1, x, y, 0, 64, a.data());
        camera::live_lens_rays(rounded, 1, x, y, 0, 64, b.data());
        CHECK(same_bits(a, b));
        camera::live_radial_rays(ra, x, y, 0, 64, a.data());
        camera::live_radial_rays(rb, x, y, 0, 64, b.data());
        CHECK(same_bits(a, b));
    }
    // and the key of the circle: no shape fields
    const auto key = cache::make_cache_key(rounded, 16, 1, camera::SamplePlan::pixel);
    REQUIRE(key);
    CHECK(key->stop_kind == 0);
    CHECK(key->stop_blades == 0);
}

TEST_CASE("camera: a radial ray passes the polygon exactly where its stop crossing says",
          "[aperture][camera]") {
    const auto& lens = shared(setup_for(2.8, blades(5, 40.0, 0.2)));
    const camera::LiveRadialLens radial(lens, 64, 4);
    int kept = 0, dropped = 0;
    for (auto [x, y] : {std::pair{20, 15}, std::pair{35, 5}, std::pair{4, 26}}) {
        std::vector<camera::CameraRay> rays(64);
        camera::live_radial_rays(radial, x, y, 0, 64, rays.data());
        for (std::uint32_t k = 0; k < 64; ++k) {
            const camera::RadialSample s =
                camera::radial_sample(lens.setup, radial.plan(), 4, x, y, k);
            const camera::RadialEntry& e = radial.bundle(s.bin)[s.entry];
            if (e.ray.weight == 0.0f) continue;  // the circle blocks it
            // the rotated entry traced back from the object side: where it crosses the stop
            const camera::CameraRay turned = camera::rotate_about_axis(e.ray, s.cos_phi, s.sin_phi);
            const glm::dvec3 o(turned.o_mm), d(turned.d);
            const auto back = optics::trace_to_image(lens.trace_lens, {o + 10.0 * d, -d});
            REQUIRE(back.passed());
            const double sx = back.stop_mm.x, sy = back.stop_mm.y;
            const auto t = [&](double ex, double ey) {
                return optics::aperture_transmission(lens.aperture, sx + ex, sy + ey);
            };
            const bool clear =
                t(-1e-3, 0) == t(1e-3, 0) && t(0, -1e-3) == t(0, 1e-3) && t(1e-3, 0) == t(0, 1e-3);
            if (!clear) continue;  // within a micron of an edge: float32 rounding decides
            const bool inside = t(0, 0) == 1.0;
            CHECK((rays[k].weight > 0.0f) == inside);
            inside ? ++kept : ++dropped;
        }
    }
    CHECK(kept > 50);
    CHECK(dropped > 5);
}

// --- the caches ---------------------------------------------------------------------------------

namespace {

constexpr int kSpp = 20;
constexpr std::uint64_t kSeed = 5;

fs::path bake(const camera::LiveLens& lens, camera::SamplePlan plan, const std::string& name) {
    const fs::path p = temp_dir() / name;
    const auto key = cache::make_cache_key(lens, kSpp, kSeed, plan);
    REQUIRE(key);
    REQUIRE(cache::bake_cache(lens, *key, p.string()));
    return p;
}

const camera::LiveLens& hexagon_lens() {
    return shared(setup_for(2.8, blades(6, 15.0)));
}

// Every pixel's rays from `a` and `b` agree bit for bit.
template <class A, class B>
int count_differences(const camera::LiveLens& lens, A&& a, B&& b) {
    int differ = 0;
    std::vector<camera::CameraRay> ra(kSpp), rb(kSpp);
    for (int y = 0; y < lens.setup.height; ++y)
        for (int x = 0; x < lens.setup.width; ++x) {
            a(x, y, ra.data());
            b(x, y, rb.data());
            differ += same_bits(ra, rb) ? 0 : 1;
        }
    return differ;
}

}  // namespace

TEST_CASE("cache: a hexagonal stop's cached rays are the live ones, both layouts",
          "[aperture][cache]") {
    const camera::LiveLens& lens = hexagon_lens();
    const fs::path pixel = bake(lens, camera::SamplePlan::pixel, "hexagon-pixel.lbc");
    const fs::path radial = bake(lens, camera::SamplePlan::radial, "hexagon-radial.lbc");
    auto pixel_cache =
        camera::open_cached_lens(pixel.string(), lens, kSpp, kSeed, camera::SamplePlan::pixel);
    REQUIRE(pixel_cache);
    auto radial_cache =
        camera::open_cached_lens(radial.string(), lens, kSpp, kSeed, camera::SamplePlan::radial);
    REQUIRE(radial_cache);
    CHECK((*radial_cache)->header().record_bytes == 40);
    CHECK((*radial_cache)->header().record_format == cache::RecordFormat::ray40);
    CHECK((*pixel_cache)->header().record_bytes == 32);
    const camera::LiveRadialLens live_radial(lens, kSpp, kSeed);
    CHECK(count_differences(
              lens,
              [&](int x, int y, camera::CameraRay* out) {
                  camera::cached_lens_rays(**pixel_cache, x, y, 0, kSpp, out);
              },
              [&](int x, int y, camera::CameraRay* out) {
                  camera::live_lens_rays(lens, kSeed, x, y, 0, kSpp, out);
              }) == 0);
    CHECK(count_differences(
              lens,
              [&](int x, int y, camera::CameraRay* out) {
                  camera::cached_lens_rays(**radial_cache, x, y, 0, kSpp, out);
              },
              [&](int x, int y, camera::CameraRay* out) {
                  camera::live_radial_rays(live_radial, x, y, 0, kSpp, out);
              }) == 0);
    // the hexagon is in them: some rays the circle lets through are blocked
    const auto& round = shared(setup_for(2.8));
    std::vector<camera::CameraRay> a(256), b(256);
    const camera::LiveRadialLens round_radial(round, kSpp, kSeed);
    camera::live_radial_rays(live_radial, 20, 15, 0, 256, a.data());
    camera::live_radial_rays(round_radial, 20, 15, 0, 256, b.data());
    int blocked_by_shape = 0;
    for (int k = 0; k < 256; ++k) {
        if (a[k].weight != 0.0f) CHECK(std::memcmp(&a[k], &b[k], sizeof a[k]) == 0);
        blocked_by_shape += a[k].weight == 0.0f && b[k].weight != 0.0f;
    }
    CHECK(blocked_by_shape > 10);
}

TEST_CASE("cache: one radial cache serves every shape; a pixel cache only its own",
          "[aperture][cache]") {
    const camera::LiveLens& hexagon = hexagon_lens();
    const fs::path radial = bake(hexagon, camera::SamplePlan::radial, "shared-radial.lbc");
    const fs::path pixel = bake(hexagon, camera::SamplePlan::pixel, "own-pixel.lbc");
    const auto& pentagon = shared(setup_for(2.8, blades(5, 40.0, 0.2)));
    const auto& round = shared(setup_for(2.8));
    for (const camera::LiveLens* other : {&pentagon, &round}) {
        auto cache = camera::open_cached_lens(radial.string(), *other, kSpp, kSeed,
                                              camera::SamplePlan::radial);
        REQUIRE(cache);
        const camera::LiveRadialLens live_radial(*other, kSpp, kSeed);
        CHECK(count_differences(
                  *other,
                  [&](int x, int y, camera::CameraRay* out) {
                      camera::cached_lens_rays(**cache, x, y, 0, kSpp, out);
                  },
                  [&](int x, int y, camera::CameraRay* out) {
                      camera::live_radial_rays(live_radial, x, y, 0, kSpp, out);
                  }) == 0);
    }
    // the pixel cache is for its hexagon only, and says so
    auto wrong =
        camera::open_cached_lens(pixel.string(), pentagon, kSpp, kSeed, camera::SamplePlan::pixel);
    REQUIRE_FALSE(wrong);
    CHECK(wrong.error() ==
          fmt::format("{}: cache is for a stop of 6 straight blades rotated 15 deg, the camera "
                      "wants a stop of 5 curved (roundness 0.2) blades rotated 40 deg",
                      pixel.string()));
    wrong = camera::open_cached_lens(pixel.string(), round, kSpp, kSeed, camera::SamplePlan::pixel);
    REQUIRE_FALSE(wrong);
    CHECK(wrong.error().ends_with("the camera wants a circular stop"));
    // one period of rotation is the same hexagon, the same cache
    const auto turned = optics_only(setup_for(2.8, blades(6, 75.0)));
    CHECK(camera::open_cached_lens(pixel.string(), turned, kSpp, kSeed, camera::SamplePlan::pixel));
}

TEST_CASE("cache: a mask's pixel key hashes the mask file", "[aperture][cache]") {
    const fs::path mask = write_png("key-mask.png", 32, 32, [](int i, int j) {
        return std::hypot(i - 15.5, j - 15.5) < 12 ? 1.0 : 0.2;
    });
    optics::ApertureOverrides o;
    o.mask_path = mask.string();
    const auto lens = live(setup_for(2.8, o));
    const fs::path pixel = bake(lens, camera::SamplePlan::pixel, "mask-pixel.lbc");
    auto cache =
        camera::open_cached_lens(pixel.string(), lens, kSpp, kSeed, camera::SamplePlan::pixel);
    REQUIRE(cache);
    CHECK(count_differences(
              lens,
              [&](int x, int y, camera::CameraRay* out) {
                  camera::cached_lens_rays(**cache, x, y, 0, kSpp, out);
              },
              [&](int x, int y, camera::CameraRay* out) {
                  camera::live_lens_rays(lens, kSeed, x, y, 0, kSpp, out);
              }) == 0);
    // the same file name with other pixels: another key, and the message says why
    write_png("key-mask.png", 32, 32,
              [](int i, int j) { return std::hypot(i - 15.5, j - 15.5) < 12 ? 1.0 : 0.3; });
    const auto changed = optics_only(setup_for(2.8, o));
    const auto reopened =
        camera::open_cached_lens(pixel.string(), changed, kSpp, kSeed, camera::SamplePlan::pixel);
    REQUIRE_FALSE(reopened);
    CHECK(reopened.error().find("cache is for another stop mask") != std::string::npos);
}

TEST_CASE("cache: a cache of the previous format version is rejected", "[aperture][cache]") {
    const fs::path good = bake(hexagon_lens(), camera::SamplePlan::radial, "v2.lbc");
    std::vector<char> bytes;
    {
        std::ifstream in(good, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    REQUIRE(bytes.size() > 512);
    REQUIRE(bytes[8] == static_cast<char>(cache::kCacheFormatVersion));
    bytes[8] = 1;  // what caches of 32-byte radial records without stop crossings say
    const fs::path old = temp_dir() / "v1.lbc";
    write_text(old, std::string(bytes.data(), bytes.size()));
    const auto r = cache::CacheReader::open(old.string());
    REQUIRE_FALSE(r);
    CHECK(r.error() == fmt::format("{}: format version 1, this build reads version {}: bake the "
                                   "cache again",
                                   old.string(), cache::kCacheFormatVersion));
}
