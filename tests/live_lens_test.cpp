// The live realistic camera: pupil sampling wastes few samples, weights are physical and do not
// depend on the sampling scheme, rays are a pure function of (seed, pixel, sample).
#include <cmath>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "common/camera/live_lens.h"
#include "common/sampling/random.h"

using namespace lensbake;

namespace {

std::string lens_path(const char* name) { return std::string(LENSBAKE_SOURCE_DIR) + "/lenses/" + name; }

camera::LensSetup setup_for(const char* lens, double focus_m, int width = 96, int height = 64) {
    camera::LensSetup s;
    s.lens_path = lens_path(lens);
    s.focus_m = focus_m;
    s.sensor_width_mm = 36.0;
    s.sensor_height_mm = 24.0;
    s.width = width;
    s.height = height;
    return s;
}

// Mean camera weight of pixel (x, y) over n samples: the image of a uniform radiance 1.
double mean_weight(const camera::LiveLens& lens, int x, int y, int n) {
    std::vector<camera::CameraRay> rays(static_cast<size_t>(n));
    camera::live_lens_rays(lens, 7, x, y, 0, n, rays.data());
    double sum = 0.0;
    for (const auto& r : rays) sum += r.weight;
    return sum / n;
}

// The same irradiance estimated by the crudest scheme there is: points uniform over the whole
// square [-e, e]^2 of the sampling plane, each ray traced, cos^4 / dz^2 weighting.
double mean_weight_naive(const camera::LiveLens& lens, double px_mm, double py_mm, int n) {
    const double e = lens.probe_extent_mm;
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
        const sampling::SampleKey key{99, 0, static_cast<std::uint32_t>(i)};
        const double qx = -e + 2.0 * e * sampling::uniform(key, 0);
        const double qy = -e + 2.0 * e * sampling::uniform(key, 1);
        optics::LensRay<double> ray{{px_mm, py_mm, lens.sensor_z_mm}, {qx - px_mm, qy - py_mm, dz}};
        const auto hit = optics::trace_to_object(lens.trace_lens, ray);
        if (!hit.passed()) continue;
        const double len2 = (qx - px_mm) * (qx - px_mm) + (qy - py_mm) * (qy - py_mm) + dz * dz;
        const double cos2 = dz * dz / len2;
        sum += cos2 * cos2 * (4.0 * e * e) / (dz * dz);
    }
    return sum / n * lens.weight_scale;
}

}  // namespace

// The target is the double Gauss wide open; the wide angle's beam changes shape fastest
// with field radius and wastes more (docs/BENCHMARKS.md has every lens's figure).
TEST_CASE("live_lens: wastes under 5 % of camera samples", "[camera]") {
    const char* lens_name = GENERATE("double-gauss-50mm.lens", "double-gauss-100mm.lens",
                                     "telephoto-250mm.lens");
    auto lens = camera::make_live_lens(setup_for(lens_name, 3.0));
    REQUIRE(lens);
    const double wasted = camera::wasted_fraction(*lens, 1, 16);
    INFO(lens_name << ": wasted " << wasted);
    CHECK(wasted < 0.05);
}

TEST_CASE("live_lens: uniform radiance images to 1 at the centre", "[camera]") {
    const char* lens_name = GENERATE("double-gauss-50mm.lens", "double-gauss-100mm.lens",
                                     "telephoto-250mm.lens");
    const double focus_m = GENERATE(1.5, 10.0);
    // even width and height: take the four pixels around the centre
    auto lens = camera::make_live_lens(setup_for(lens_name, focus_m, 64, 64));
    REQUIRE(lens);
    const int n = 20000;
    const double centre = 0.25 * (mean_weight(*lens, 31, 31, n) + mean_weight(*lens, 32, 31, n) +
                                  mean_weight(*lens, 31, 32, n) + mean_weight(*lens, 32, 32, n));
    INFO(lens_name << " focus " << focus_m << " m: centre " << centre);
    CHECK(centre == Approx(1.0).epsilon(0.02));
}

TEST_CASE("live_lens: exposure does not depend on the pupil sampling scheme", "[camera]") {
    auto lens = camera::make_live_lens(setup_for("double-gauss-50mm.lens", 2.0, 64, 64));
    REQUIRE(lens);
    // A point in the image corner, where the beam is vignetted to a cat's eye, and the centre.
    const int n = 400000;
    struct Probe { int x, y; };
    for (Probe probe : {Probe{32, 32}, Probe{60, 4}}) {
        std::vector<camera::CameraRay> rays(static_cast<size_t>(n));
        // a sensor point fixed at the pixel's area: average the camera over the pixel, the naive
        // estimator at the pixel centre; the pixel is small enough that this does not matter
        const double px = -((probe.x + 0.5) / 64.0 - 0.5) * 36.0;
        const double py = ((probe.y + 0.5) / 64.0 - 0.5) * 24.0;
        const double ours = mean_weight(*lens, probe.x, probe.y, n);
        const double naive = mean_weight_naive(*lens, px, py, n);
        INFO("pixel " << probe.x << "," << probe.y << ": grid " << ours << " naive " << naive);
        CHECK(ours == Approx(naive).epsilon(0.02));
    }
}

TEST_CASE("live_lens: vignetting falls off toward the corners", "[camera]") {
    auto lens = camera::make_live_lens(setup_for("double-gauss-50mm.lens", 5.0, 64, 64));
    REQUIRE(lens);
    const double centre = mean_weight(*lens, 32, 32, 20000);
    const double corner = mean_weight(*lens, 0, 0, 20000);
    CHECK(corner < centre);
    CHECK(corner > 0.0);
}

TEST_CASE("live_lens: rays are a pure function of seed, pixel and sample", "[camera]") {
    auto lens = camera::make_live_lens(setup_for("double-gauss-50mm.lens", 2.0));
    REQUIRE(lens);
    std::vector<camera::CameraRay> all(64), tail(32);
    camera::live_lens_rays(*lens, 5, 10, 20, 0, 64, all.data());
    camera::live_lens_rays(*lens, 5, 10, 20, 32, 32, tail.data());
    for (int i = 0; i < 32; ++i) {
        CHECK(all[32 + i].o_mm == tail[i].o_mm);
        CHECK(all[32 + i].d == tail[i].d);
        CHECK(all[32 + i].weight == tail[i].weight);
    }
    // exiting rays leave the front element toward the object
    for (const auto& r : all)
        if (r.weight > 0.0f) CHECK(r.d.z < 0.0f);
}

TEST_CASE("live_lens: bad set-ups are errors", "[camera]") {
    auto s = setup_for("double-gauss-50mm.lens", 2.0);
    SECTION("missing lens file") {
        s.lens_path = lens_path("no-such-lens.lens");
        CHECK_FALSE(camera::make_live_lens(s));
    }
    SECTION("focus closer than the lens can") {
        s.focus_m = 0.05;
        auto lens = camera::make_live_lens(s);
        REQUIRE_FALSE(lens);
        CHECK(lens.error().find("closer") != std::string::npos);
    }
    SECTION("f-number faster than the lens") {
        s.fstop = 0.7;
        CHECK_FALSE(camera::make_live_lens(s));
    }
    SECTION("both aperture forms") {
        s.fstop = 4.0;
        s.aperture_mm = 10.0;
        CHECK_FALSE(camera::make_live_lens(s));
    }
}
