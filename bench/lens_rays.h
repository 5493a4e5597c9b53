#pragma once
// Camera-like rays for exercising the exact lens tracer (tests, stress run, benchmark): points
// over the lens's image circle on a sensor focused at infinity, aimed at points over the rear
// element's clear aperture (a little past its rim, so that a realistic share is clipped).
//
// | SensorSetup field      | unit | meaning                                                   |
// |------------------------|------|-----------------------------------------------------------|
// | sensor_z_mm            | mm   | last vertex + paraxial back focal distance (infinity)     |
// | image_radius_mm        | mm   | the image circle: the largest sensor radius (0.25 mm      |
// |                        |      | steps) from which a ray aimed at the rear aperture passes |
// | rear_vertex_z_mm       | mm   | the last surface's vertex                                 |
// | rear_semi_aperture_mm  | mm   | the last surface's clear semi-aperture                    |

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "common/optics/prescription.h"
#include "common/optics/trace.h"
#include "common/sampling/random.h"

namespace lensbake::bench {

// The reference lenses shipped in lenses/ (published designs, shared/LENSES.md).
inline constexpr std::array<const char*, 5> kReferenceLenses = {
    "double-gauss-50mm.lens", "wide-angle-22mm.lens", "telephoto-250mm.lens", "fisheye-10mm.lens",
    "double-gauss-100mm.lens"};

inline std::string reference_lens_path(const std::string& file_name) {
    return std::string(LENSBAKE_SOURCE_DIR) + "/lenses/" + file_name;
}

struct SensorSetup {
    double sensor_z_mm = 0.0;
    double image_radius_mm = 0.0;
    double rear_vertex_z_mm = 0.0;
    double rear_semi_aperture_mm = 0.0;
};

// A point uniformly distributed over the disk of radius r, from two uniforms in [0, 1).
inline glm::dvec2 disk_point(double r, double u1, double u2) {
    const double rho = r * std::sqrt(u1);
    const double phi = 2.0 * std::numbers::pi * u2;
    return {rho * std::cos(phi), rho * std::sin(phi)};
}

// The lens's image circle, measured: the largest sensor radius (in steps of 0.25 mm) from which
// at least one of a 24 x 24 grid of rays aimed over the rear aperture gets through. The focal
// length alone says little about it (the reference designs cover half fields from 22 degrees,
// the double Gauss, to 78, the fisheye), so it is traced rather than assumed.
inline double image_circle_radius_mm(const optics::TraceLens<double>& lens, double sensor_z_mm,
                                     double rear_vertex_z_mm, double rear_semi_mm) {
    constexpr double kStepMm = 0.25;
    constexpr int kGrid = 24;
    constexpr int kEmptyStepsToStop = 40;  // 10 mm without a passing ray: the field has ended
    double last_passing_mm = 0.0;
    for (int k = 0; k - static_cast<int>(last_passing_mm / kStepMm) <= kEmptyStepsToStop; ++k) {
        const double r_mm = k * kStepMm;
        bool passes = false;
        for (int a = 0; a < kGrid && !passes; ++a) {
            for (int b = 0; b < kGrid && !passes; ++b) {
                const double ax = rear_semi_mm * (2.0 * (a + 0.5) / kGrid - 1.0);
                const double ay = rear_semi_mm * (2.0 * (b + 0.5) / kGrid - 1.0);
                if (ax * ax + ay * ay > rear_semi_mm * rear_semi_mm) continue;
                optics::LensRay<double> ray;
                ray.o = {r_mm, 0.0, sensor_z_mm};
                ray.d = {ax - r_mm, ay, rear_vertex_z_mm - sensor_z_mm};
                passes = optics::trace_to_object(lens, ray).passed();
            }
        }
        if (passes) last_passing_mm = r_mm;
    }
    return last_passing_mm;
}

inline tl::expected<SensorSetup, std::string> sensor_setup(const optics::Prescription& p) {
    const auto g = optics::analyze(p);
    if (!g) return tl::unexpected(g.error());
    if (!(g->bfd_mm > 0.0))
        return tl::unexpected(
            fmt::format("{}: no real image behind the lens (BFD {} mm)", p.path, g->bfd_mm));
    SensorSetup s;
    s.rear_vertex_z_mm = optics::last_vertex_z_mm(p);
    s.sensor_z_mm = s.rear_vertex_z_mm + g->bfd_mm;
    s.rear_semi_aperture_mm = 0.5 * p.surfaces.back().aperture_diameter_mm;
    s.image_radius_mm = image_circle_radius_mm(optics::make_trace_lens<double>(p), s.sensor_z_mm,
                                               s.rear_vertex_z_mm, s.rear_semi_aperture_mm);
    return s;
}

// A ray from a sensor point (uniform over the image circle) toward a point on the rear vertex
// plane (uniform over aim_scale times the rear semi-aperture). The direction is not normalised
// (the tracer does that), as a caller would hand it over.
inline optics::LensRay<double> sensor_ray(const SensorSetup& s, double u0, double u1, double u2,
                                          double u3, double aim_scale = 1.05) {
    const glm::dvec2 film = disk_point(s.image_radius_mm, u0, u1);
    const glm::dvec2 aim = disk_point(aim_scale * s.rear_semi_aperture_mm, u2, u3);
    optics::LensRay<double> ray;
    ray.o = {film.x, film.y, s.sensor_z_mm};
    ray.d = {aim.x - film.x, aim.y - film.y, s.rear_vertex_z_mm - s.sensor_z_mm};
    return ray;
}

// Ray `index` of a deterministic stream (counter-based: the same index gives the same ray).
inline optics::LensRay<double> sensor_ray(const SensorSetup& s, std::uint64_t seed,
                                          std::uint32_t index, double aim_scale = 1.05) {
    const sampling::SampleKey key{seed, index, 0};
    return sensor_ray(s, sampling::uniform(key, 0), sampling::uniform(key, 1),
                      sampling::uniform(key, 2), sampling::uniform(key, 3), aim_scale);
}

inline std::vector<optics::LensRay<double>> sensor_rays(const SensorSetup& s, std::size_t count,
                                                        std::uint64_t seed,
                                                        double aim_scale = 1.05) {
    std::vector<optics::LensRay<double>> rays(count);
    for (std::size_t i = 0; i < count; ++i)
        rays[i] = sensor_ray(s, seed, static_cast<std::uint32_t>(i), aim_scale);
    return rays;
}

// A reference lens with its sensor setup, or the reason it could not be had.
struct LoadedLens {
    optics::Prescription prescription;
    SensorSetup setup;
};

inline tl::expected<LoadedLens, std::string> load_with_setup(const std::string& path) {
    auto p = optics::load_lens(path);
    if (!p) return tl::unexpected(p.error());
    const auto s = sensor_setup(*p);
    if (!s) return tl::unexpected(s.error());
    return LoadedLens{std::move(*p), *s};
}

}  // namespace lensbake::bench
