// Exact sequential lens trace (common/optics/trace.h). The expected values of the single-
// surface cases are worked out by hand (Snell's law in angle form, with the normal known from
// the geometry), independently of the tracer's vector formulation.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "bench/lens_rays.h"
#include "bench/lens_stress.h"
#include "common/optics/lens_file.h"
#include "common/optics/prescription.h"
#include "common/optics/trace.h"

using namespace lensbake;
using optics::Blocked;
using optics::LensRay;

namespace {

optics::Surface surface(double radius_mm, double thickness_mm, double n_d, double aperture_mm) {
    optics::Surface s;
    s.radius_mm = radius_mm;
    s.thickness_mm = thickness_mm;
    s.n_d = n_d;
    s.aperture_diameter_mm = aperture_mm;
    return s;
}

optics::Prescription lens_of(std::vector<optics::Surface> surfaces) {
    optics::Prescription p;
    p.surfaces = std::move(surfaces);
    return p;
}

LensRay<double> ray(glm::dvec3 o, glm::dvec3 d) {
    LensRay<double> r;
    r.o = o;
    r.d = d;
    return r;
}

bench::LoadedLens reference_lens(const std::string& file) {
    auto lens = bench::load_with_setup(bench::reference_lens_path(file));
    if (!lens) FAIL(lens.error());
    return *lens;
}

// Where the line through `r` crosses the plane z = z_mm.
glm::dvec3 at_plane(const LensRay<double>& r, double z_mm) {
    return r.o + ((z_mm - r.o.z) / r.d.z) * r.d;
}

// The ray that retraces `out` (a ray leaving the first surface toward the object) backward:
// started 1 mm out along it so that it meets the first surface again, travelling to +z.
LensRay<double> reversed(const LensRay<double>& out) {
    return ray(out.o + out.d, -out.d);
}

// Catch prints doubles with 10 fixed decimals; errors of 1e-13 need exponents.
std::string sci(double x) {
    return fmt::format("{:.3e}", x);
}

using bench::same_bits;

}  // namespace

TEST_CASE("trace: blocked reasons have names", "[optics][trace]") {
    CHECK(std::string(optics::to_string(Blocked::none)) == "none");
    CHECK(std::string(optics::to_string(Blocked::aperture)) == "aperture");
    CHECK(std::string(optics::to_string(Blocked::tir)) == "tir");
    CHECK(std::string(optics::to_string(Blocked::miss)) == "miss");
}

TEST_CASE("trace: an axial ray passes every reference lens undeviated", "[optics][trace]") {
    const std::string file = GENERATE(from_range(bench::kReferenceLenses));
    CAPTURE(file);
    const auto lens = reference_lens(file);
    const auto tl = optics::make_trace_lens<double>(lens.prescription);
    std::vector<glm::dvec3> path;
    // the direction need not be normalised
    const auto r =
        optics::trace_to_object(tl, ray({0, 0, lens.setup.sensor_z_mm}, {0, 0, -7.5}), &path);
    REQUIRE(r.passed());
    CHECK(r.blocked_at == -1);
    // x and y stay exactly 0: every term that could move them is a product with x or y
    CHECK(r.ray.o.x == 0.0);
    CHECK(r.ray.o.y == 0.0);
    CHECK(r.ray.d.x == 0.0);
    CHECK(r.ray.d.y == 0.0);
    CHECK(r.ray.o.z == Approx(0.0).margin(1e-12));
    CHECK(r.ray.d.z == Approx(-1.0).margin(1e-15));
    // one point per surface, at each vertex, last surface first
    REQUIRE(path.size() == tl.surfaces.size());
    for (size_t k = 0; k < path.size(); ++k) {
        const auto& s = tl.surfaces[tl.surfaces.size() - 1 - k];
        CHECK(path[k].x == 0.0);
        CHECK(path[k].y == 0.0);
        CHECK(path[k].z == Approx(s.z_vertex_mm).margin(1e-12));
    }
}

TEST_CASE("trace: refraction at one sphere matches Snell's law worked by hand", "[optics][trace]") {
    // Glass (n = 1.5) behind a convex surface R = +20 mm at z = 0 (centre at z = 20).
    const auto tl = optics::make_trace_lens<double>(lens_of({surface(20, 0, 1.5, 20)}));
    const double h = 5.0;
    // The ray parallel to the axis at height h meets the sphere at z = R - sqrt(R^2 - h^2);
    // there the normal makes the angle theta_i with the axis, sin(theta_i) = h / R.
    const double z_hit = 20.0 - std::sqrt(400.0 - h * h);
    const double theta_i = std::asin(h / 20.0);

    SECTION("toward the object: glass -> air bends away from the normal, toward the axis") {
        // n sin: 1.5 sin(theta_i) = sin(theta_t); the ray turns by theta_t - theta_i
        const double theta_t = std::asin(1.5 * h / 20.0);
        const auto r = optics::trace_to_object(tl, ray({0, h, 10}, {0, 0, -2}));
        REQUIRE(r.passed());
        CHECK(r.ray.o.x == 0.0);
        CHECK(r.ray.o.y == Approx(h).margin(1e-14));
        CHECK(r.ray.o.z == Approx(z_hit).margin(1e-14));
        CHECK(r.ray.d.x == 0.0);
        CHECK(r.ray.d.y == Approx(-std::sin(theta_t - theta_i)).margin(1e-15));
        CHECK(r.ray.d.z == Approx(-std::cos(theta_t - theta_i)).margin(1e-15));
    }
    SECTION("toward the image: air -> glass bends toward the normal, toward the axis") {
        // sin(theta_i) = 1.5 sin(theta_t); the ray turns by theta_i - theta_t
        const double theta_t = std::asin(h / 20.0 / 1.5);
        std::vector<glm::dvec3> path;
        const auto r = optics::trace_to_image(tl, ray({0, h, -10}, {0, 0, 1}), &path);
        REQUIRE(r.passed());
        REQUIRE(path.size() == 1);
        CHECK(path[0].z == Approx(z_hit).margin(1e-14));
        CHECK(r.ray.o.y == Approx(h).margin(1e-14));
        CHECK(r.ray.d.y == Approx(-std::sin(theta_i - theta_t)).margin(1e-15));
        CHECK(r.ray.d.z == Approx(std::cos(theta_i - theta_t)).margin(1e-15));
    }
}

TEST_CASE("trace: total internal reflection at a glass-air surface", "[optics][trace]") {
    SECTION("plane: beyond the critical angle asin(1/n)") {
        // one plane with glass (n = 1.5) behind it, toward the sensor: going toward the object
        // a ray crosses it from glass into air
        const auto single = optics::make_trace_lens<double>(lens_of({surface(0, 0, 1.5, 100)}));
        // the same behind a plain window in air (row 0), so that the index is 1
        const auto windowed = optics::make_trace_lens<double>(
            lens_of({surface(0, 10, 1.0, 1000), surface(0, 0, 1.5, 100)}));
        const auto at_angle = [](const optics::TraceLens<double>& tl, double theta) {
            return optics::trace_to_object(tl,
                                           ray({0, 0, 20}, {std::sin(theta), 0, -std::cos(theta)}));
        };
        const double critical = std::asin(1.0 / 1.5);
        CHECK(at_angle(single, critical * (1 + 1e-9)).reason == Blocked::tir);
        CHECK(at_angle(single, critical * (1 - 1e-9)).passed());  // leaves nearly grazing
        const auto beyond = at_angle(windowed, std::numbers::pi / 4);
        CHECK(beyond.reason == Blocked::tir);
        CHECK(beyond.blocked_at == 1);
        // 30 degrees in glass: sin(theta_out) = 1.5 sin(30 deg) = 0.75
        const auto thirty = at_angle(windowed, std::numbers::pi / 6);
        REQUIRE(thirty.passed());
        CHECK(thirty.ray.d.x == Approx(0.75).margin(1e-15));
        CHECK(thirty.ray.d.z == Approx(-std::sqrt(1 - 0.75 * 0.75)).margin(1e-15));
    }
    SECTION("sphere: sin(theta_i) = h / R beyond 1 / n") {
        // row 1: R = +20 at z = 5 (centre z = 25), glass behind. A ray parallel to the axis at
        // height h meets it at incidence sin(theta_i) = h / 20; 1 / 1.5 = 0.667.
        const auto tl = optics::make_trace_lens<double>(
            lens_of({surface(0, 5, 1.0, 100), surface(20, 0, 1.5, 30)}));
        const auto at_14 = optics::trace_to_object(tl, ray({0, 14, 30}, {0, 0, -1}));  // 0.70
        CHECK(at_14.reason == Blocked::tir);
        CHECK(at_14.blocked_at == 1);
        const auto at_13 = optics::trace_to_object(tl, ray({0, 13, 30}, {0, 0, -1}));  // 0.65
        CHECK(at_13.passed());
    }
}

TEST_CASE("trace: a ray outside a clear aperture is clipped there", "[optics][trace]") {
    // three planes in air at z = 0, 5, 10 with apertures 10, 4, 10 mm
    const auto tl = optics::make_trace_lens<double>(
        lens_of({surface(0, 5, 1, 10), surface(0, 5, 1, 4), surface(0, 0, 1, 10)}));
    const auto parallel_at = [&](double h) {
        return optics::trace_to_object(tl, ray({0, h, 20}, {0, 0, -1}));
    };
    const auto at_3 = parallel_at(3);
    CHECK(at_3.reason == Blocked::aperture);
    CHECK(at_3.blocked_at == 1);
    const auto at_6 = parallel_at(6);
    CHECK(at_6.reason == Blocked::aperture);
    CHECK(at_6.blocked_at == 2);
    // the rim belongs to the clear aperture; one ulp beyond does not
    CHECK(parallel_at(2.0).passed());
    const auto past_rim = parallel_at(std::nextafter(2.0, 3.0));
    CHECK(past_rim.reason == Blocked::aperture);
    CHECK(past_rim.blocked_at == 1);
    // the blocking point is reported in the path; the ray comes back as it arrived
    std::vector<glm::dvec3> path;
    const auto r = optics::trace_to_object(tl, ray({0, 3, 20}, {0, 0, -1}), &path);
    REQUIRE(path.size() == 2);
    CHECK(path[1].z == Approx(5.0).margin(1e-14));
    CHECK(r.ray.o.z == Approx(10.0).margin(1e-14));
}

TEST_CASE("trace: a ray that never meets a surface is a miss", "[optics][trace]") {
    SECTION("passing beside a sphere") {
        // |R| = 5: a ray at height 6 has no intersection (negative discriminant)
        const auto tl = optics::make_trace_lens<double>(lens_of({surface(5, 0, 1.5, 10)}));
        const auto r = optics::trace_to_image(tl, ray({0, 6, -10}, {0, 0, 1}));
        CHECK(r.reason == Blocked::miss);
        CHECK(r.blocked_at == 0);
    }
    SECTION("the surface lies behind the ray (t <= 0)") {
        const auto tl = optics::make_trace_lens<double>(
            lens_of({surface(0, 5, 1.5, 10), surface(0, 0, 1, 10)}));
        const auto r = optics::trace_to_object(tl, ray({0, 0, -5}, {0, 0.1, -1}));
        CHECK(r.reason == Blocked::miss);
        CHECK(r.blocked_at == 1);  // the first surface it tried: the last row
    }
    SECTION("a ray parallel to a plane") {
        const auto tl = optics::make_trace_lens<double>(lens_of({surface(0, 0, 1.5, 10)}));
        CHECK(optics::trace_to_object(tl, ray({0, 0, 1}, {1, 0, -0.0})).reason == Blocked::miss);
    }
}

TEST_CASE("trace: a plane-parallel plate displaces a ray by the textbook amount",
          "[optics][trace]") {
    // D = T sin(theta) (1 - cos(theta) / sqrt(n^2 - sin^2(theta))); the ray leaves parallel.
    const double T = 10.0, n = 1.5;
    const double theta = GENERATE(0.1, 0.4, 0.7, 1.2);
    const double radius_mm = GENERATE(0.0, 1e9);  // 1e9: nearly flat, must agree closely
    CAPTURE(theta, radius_mm);
    const auto tl = optics::make_trace_lens<double>(
        lens_of({surface(radius_mm, T, n, 400), surface(radius_mm, 0, 1, 400)}));
    const glm::dvec3 d{std::sin(theta), 0, -std::cos(theta)};
    const glm::dvec3 o{-30, 0, 30};
    const auto r = optics::trace_to_object(tl, ray(o, d));
    REQUIRE(r.passed());
    const double expected =
        T * std::sin(theta) *
        (1 - std::cos(theta) / std::sqrt(n * n - std::sin(theta) * std::sin(theta)));
    const double displacement = glm::length(glm::cross(r.ray.o - o, d));
    // a curved plate (R = 1e9) differs from the plane one by ~ the sag (h^2 / 2R ~ 5e-7 mm at
    // h = 30 mm) in position and ~ the normals' tilt (h / R = 3e-8) in angle; a formulation that
    // subtracted R^2-sized terms would lose everything (R^2 eps ~ 100 mm^2)
    const double tol_mm = radius_mm == 0 ? 1e-12 : 1e-6;
    const double tol_rad = radius_mm == 0 ? 1e-15 : 1e-7;
    CHECK(displacement == Approx(expected).margin(tol_mm));
    CHECK(glm::length(r.ray.d - d) < tol_rad);
    CHECK(r.ray.d.y == 0.0);
}

TEST_CASE("trace: tracing back the ray that left recovers the sensor point", "[optics][trace]") {
    const std::string file = GENERATE(from_range(bench::kReferenceLenses));
    CAPTURE(file);
    const auto lens = reference_lens(file);
    const auto tl = optics::make_trace_lens<double>(lens.prescription);
    int passed = 0, checked = 0;
    double worst_mm = 0.0, worst_rad = 0.0;
    for (std::uint32_t i = 0; i < 40000; ++i) {
        const auto start = bench::sensor_ray(lens.setup, 7, i);
        const auto out = optics::trace_to_object(tl, start);
        if (!out.passed()) continue;
        ++passed;
        const auto back = optics::trace_to_image(tl, reversed(out.ray));
        if (!back.passed()) continue;  // grazed a rim within rounding; counted below
        ++checked;
        const glm::dvec3 p = at_plane(back.ray, start.o.z);
        worst_mm = std::max(worst_mm, glm::length(glm::dvec2(p) - glm::dvec2(start.o)));
        // and the direction is the reverse of the starting one
        worst_rad = std::max(worst_rad, glm::length(back.ray.d + glm::normalize(start.d)));
    }
    CAPTURE(passed, checked, sci(worst_mm), sci(worst_rad));
    CHECK(passed > 1000);
    CHECK(checked >= passed - 2);
    CHECK(worst_mm < 1e-9);
    CHECK(worst_rad < 1e-12);
}

TEST_CASE("trace: n sin(theta) is conserved at every surface", "[optics][trace]") {
    // vector form of Snell's law: n1 (d1 x N) = n2 (d2 x N), which also says d1, d2, N are
    // coplanar; directions between surfaces are taken from the path's points
    const std::string file = GENERATE(from_range(bench::kReferenceLenses));
    CAPTURE(file);
    const auto lens = reference_lens(file);
    const auto tl = optics::make_trace_lens<double>(lens.prescription);
    const size_t n = tl.surfaces.size();
    int rays_checked = 0;
    double worst = 0.0;
    for (std::uint32_t i = 0; i < 4000; ++i) {
        const auto start = bench::sensor_ray(lens.setup, 11, i);
        std::vector<glm::dvec3> path;
        const auto r = optics::trace_to_object(tl, start, &path);
        if (!r.passed()) continue;
        REQUIRE(path.size() == n);
        ++rays_checked;
        for (size_t k = 0; k < n; ++k) {
            const auto& s = tl.surfaces[n - 1 - k];
            const glm::dvec3 d_in = glm::normalize(k == 0 ? start.d : path[k] - path[k - 1]);
            const glm::dvec3 d_out = k + 1 < n ? glm::normalize(path[k + 1] - path[k]) : r.ray.d;
            const glm::dvec3 p_rel = path[k] - glm::dvec3(0, 0, s.z_vertex_mm);
            const glm::dvec3 normal = s.radius_mm == 0
                                          ? glm::dvec3(0, 0, 1)
                                          : glm::normalize(p_rel - glm::dvec3(0, 0, s.radius_mm));
            const glm::dvec3 lhs = s.n_behind * glm::cross(d_in, normal);
            const glm::dvec3 rhs = s.n_front * glm::cross(d_out, normal);
            worst = std::max(worst, glm::length(lhs - rhs));
            // the scalar statement, n sin(theta)
            const double n_sin_in = s.n_behind * glm::length(glm::cross(d_in, normal));
            const double n_sin_out = s.n_front * glm::length(glm::cross(d_out, normal));
            worst = std::max(worst, std::abs(n_sin_in - n_sin_out));
        }
    }
    CAPTURE(rays_checked, sci(worst));
    CHECK(rays_checked > 100);
    CHECK(worst < 1e-11);
}

TEST_CASE("trace: the batched tracer equals the scalar one bit for bit", "[optics][trace]") {
    const std::string file = GENERATE(from_range(bench::kReferenceLenses));
    CAPTURE(file);
    const auto lens = reference_lens(file);
    const auto tl = optics::make_trace_lens<double>(lens.prescription);
    // aimed well past the rear rim, and one ray in eight in a random direction from a random
    // point, so that every kind of outcome occurs
    const std::uint32_t count = 1'000'000;
    std::uint64_t mismatches = 0;
    std::uint64_t by_reason[4] = {0, 0, 0, 0};
    std::uint32_t i = 0;
    int lanes = optics::kTraceBatch;
    while (i < count) {
        // every ninth batch is partial, to exercise lanes past `count`
        lanes = (i / optics::kTraceBatch) % 9 == 8
                    ? 1 + static_cast<int>(i % (optics::kTraceBatch - 1))
                    : optics::kTraceBatch;
        optics::RayBatch batch;
        LensRay<double> rays[optics::kTraceBatch];
        for (int l = 0; l < lanes; ++l, ++i) {
            if (i % 8 == 7) {
                const sampling::SampleKey key{99, i, 0};
                const auto u = [&](std::uint32_t dim) { return sampling::uniform(key, dim); };
                rays[l] = ray({60 * u(0) - 30, 60 * u(1) - 30, lens.setup.sensor_z_mm * 2 * u(2)},
                              {2 * u(3) - 1, 2 * u(4) - 1, -u(5)});
            } else {
                rays[l] = bench::sensor_ray(lens.setup, 5, i, 1.3);
            }
            optics::set_lane(batch, l, rays[l]);
        }
        optics::trace_batch_to_object(tl, batch, lanes);
        for (int l = 0; l < lanes; ++l) {
            const auto r = optics::trace_to_object(tl, rays[l]);
            ++by_reason[static_cast<int>(r.reason)];
            if (!same_bits(optics::lane_result(batch, l), r)) ++mismatches;
        }
    }
    CAPTURE(by_reason[0], by_reason[1], by_reason[2], by_reason[3]);
    CHECK(mismatches == 0);
    CHECK(by_reason[static_cast<int>(Blocked::none)] > count / 50);
    CHECK(by_reason[static_cast<int>(Blocked::aperture)] > count / 20);
    CHECK(by_reason[static_cast<int>(Blocked::miss)] > 0);
}

TEST_CASE("trace: float drifts little from double", "[optics][trace]") {
    const std::string file = GENERATE(from_range(bench::kReferenceLenses));
    CAPTURE(file);
    const auto lens = reference_lens(file);
    const auto td = optics::make_trace_lens<double>(lens.prescription);
    const auto tf = optics::make_trace_lens<float>(lens.prescription);
    std::vector<double> position_mm, angle_rad;
    int status_differs = 0;
    const std::uint32_t count = 100'000;
    for (std::uint32_t i = 0; i < count; ++i) {
        const auto rd = bench::sensor_ray(lens.setup, 3, i);
        LensRay<float> rf;
        rf.o = glm::vec3(rd.o);
        rf.d = glm::vec3(rd.d);
        const auto a = optics::trace_to_object(td, rd);
        const auto b = optics::trace_to_object(tf, rf);
        if (a.passed() != b.passed()) ++status_differs;
        if (!a.passed() || !b.passed()) continue;
        position_mm.push_back(glm::length(glm::dvec3(b.ray.o) - a.ray.o));
        angle_rad.push_back(
            2 * std::asin(std::min(1.0, glm::length(glm::dvec3(b.ray.d) - a.ray.d) / 2)));
    }
    REQUIRE(position_mm.size() > count / 50);
    std::sort(position_mm.begin(), position_mm.end());
    std::sort(angle_rad.begin(), angle_rad.end());
    const double median_mm = position_mm[position_mm.size() / 2];
    const double median_rad = angle_rad[angle_rad.size() / 2];
    CAPTURE(sci(median_mm), sci(position_mm.back()), sci(median_rad), sci(angle_rad.back()),
            status_differs);
    // float keeps ~7 digits (eps 6e-8): over ~100 mm of lens the rounding level is a few 1e-6
    // mm; measured medians 2e-6 to 4e-6 mm and 1e-7 to 4e-7 rad, maxima 3e-5 mm and 4e-6 rad
    CHECK(median_mm < 2e-5);
    CHECK(position_mm.back() < 2e-4);
    CHECK(median_rad < 2e-6);
    CHECK(angle_rad.back() < 4e-5);
    // only rays within float rounding of a rim may change fate
    CHECK(status_differs < static_cast<int>(count / 1000));
}

TEST_CASE("trace: bake trace prints what the tracer computes", "[optics][trace][bake]") {
    const std::filesystem::path bake = std::filesystem::path(LENSBAKE_BIN_DIR) / "bake";
    if (!std::filesystem::exists(bake)) {
        WARN("bake is not built (" << bake.string() << "): build the bake target to run this");
        return;
    }
    const std::string lens_file = bench::reference_lens_path("double-gauss-50mm.lens");
    const auto lens = reference_lens("double-gauss-50mm.lens");
    const auto tl = optics::make_trace_lens<double>(lens.prescription);
    // 40 rays (more than a batch), with a comment, a blank line and two bad lines among them
    std::vector<LensRay<double>> rays;
    std::string input = "# ox oy oz dx dy dz\n\n";
    for (std::uint32_t i = 0; i < 40; ++i) {
        rays.push_back(bench::sensor_ray(lens.setup, 21, i));
        const auto& r = rays.back();
        input += fmt::format("{:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", r.o.x, r.o.y,
                             r.o.z, r.d.x, r.d.y, r.d.z);
        if (i == 4) input += "1 2 3\n";            // line 8
        if (i == 30) input += "0 0 60 0 0 0.5\n";  // line 35
    }
    const auto dir = std::filesystem::temp_directory_path() /
                     fmt::format("lensbake_trace_test_{}", static_cast<long>(::getpid()));
    std::filesystem::create_directories(dir);
    { std::ofstream(dir / "in.txt") << input; }
    const std::string command = fmt::format("'{}' trace '{}' < '{}' > '{}' 2> '{}'", bake.string(),
                                            lens_file, (dir / "in.txt").string(),
                                            (dir / "out.txt").string(), (dir / "err.txt").string());
    const int status = std::system(command.c_str());
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 1);  // bad lines make the exit code 1

    std::ifstream out(dir / "out.txt");
    std::vector<std::string> lines;
    for (std::string line; std::getline(out, line);) lines.push_back(line);
    std::ifstream err_file(dir / "err.txt");
    const std::string err((std::istreambuf_iterator<char>(err_file)), {});
    std::filesystem::remove_all(dir);

    REQUIRE(lines.size() == 42);
    CHECK(lines[5] == "error");
    CHECK(lines[32] == "error");
    CHECK(err.find("bake trace: stdin:8: expected 6 numbers") != std::string::npos);
    CHECK(err.find("bake trace: stdin:35: dz must be < 0") != std::string::npos);
    int k = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
        if (i == 5 || i == 32) continue;
        const auto r = optics::trace_to_object(tl, rays[k++]);
        CAPTURE(i, lines[i]);
        if (r.passed()) {
            // 17 significant digits read back give the very same doubles
            double v[6];
            REQUIRE(std::sscanf(lines[i].c_str(), "%lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2],
                                &v[3], &v[4], &v[5]) == 6);
            CHECK(same_bits(v[0], r.ray.o.x));
            CHECK(same_bits(v[1], r.ray.o.y));
            CHECK(same_bits(v[2], r.ray.o.z));
            CHECK(same_bits(v[3], r.ray.d.x));
            CHECK(same_bits(v[4], r.ray.d.y));
            CHECK(same_bits(v[5], r.ray.d.z));
        } else {
            CHECK(lines[i] ==
                  fmt::format("blocked {} {}", r.blocked_at, optics::to_string(r.reason)));
        }
    }
}
