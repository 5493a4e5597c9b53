#pragma once
// Exact sequential ray trace through a lens prescription (docs/design.md, "The lens model").
//
// Rays are in lens space (mm). trace_to_object() takes a ray that starts on the sensor side
// and travels toward the object (dz < 0) and refracts it through every surface from the last
// to the first; trace_to_image() goes the other way. Both intersect each surface on the
// hemisphere next to its vertex, apply vector Snell's law (normals may face either way),
// detect total internal reflection and clip against every surface's clear aperture (the rim
// included). Which of a sphere's two intersections is "next to the vertex" follows the sign of
// dz, as in pbrt: for dz < 0 the far one when R > 0, the near one when R < 0, and the other
// way round for dz > 0; so a ray must travel the way it is traced (a ray leaving the first
// surface with dz >= 0, which can happen at grazing exits, cannot be traced back).
//
// The direction given need not be normalised; results carry a unit direction. Ray-surface
// intersection uses the sphere through the vertex in vertex-relative form,
// c (x^2 + y^2 + z^2) - 2 z = 0 (c = 1/R), and the cancellation-free root, so planes (c = 0)
// and nearly flat surfaces (R = 1e9 mm) take the same path without loss.
//
// Aspheric surfaces (conic constant, A4 ... A16; prescription.h) are intersected by safeguarded
// Newton iteration on g(t) = z(t) - sag(r(t)) along the ray, started from the hit on the
// osculating sphere (the vertex radius) and kept inside a bracket: the ray's segment through the
// slab of z between the profile's lowest and highest point, where g has opposite signs at the two
// ends (a step that would leave the bracket, or shrink too slowly, bisects it instead). Beyond
// the clear aperture the profile is continued by the flat ring at the rim's height, so g is
// defined everywhere and a ray that crosses the slab always has a root; the usual clip then
// blocks it there. Of a sphere's two crossings the tracer picks the one next to the vertex; of
// an asphere's (a graph over r, which a line can cross more than once) the one where g changes
// sign the way the ray travels (image side to object side for dz < 0), the one nearest the
// sphere's hit in practice. The normal comes from the sag's derivative. A ray whose root is not
// within tolerance after kAsphereMaxIterations steps is blocked (Blocked::not_converged). The
// tracers choose per lens between an instantiation without any of this code (a lens with no
// aspheric surface runs the spherical tracer unchanged) and one that chooses per surface (a flag
// in TraceSurface, the same for every lane of a batch).
//
// The scalar tracer is templated on the precision (double is the reference, float exists to
// measure drift). The batched tracer (trace_batch_to_object) runs kTraceBatch rays at a time
// in structure-of-arrays form with masked lanes so that the compiler vectorises it; it does
// exactly the same arithmetic as the scalar double tracer, so the two agree bit for bit
// (positions, directions, blocked_at and reason; -ffp-contract=off keeps FMAs out of both).

#include <cstdint>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "common/optics/prescription.h"

namespace lensbake::optics {

// not_converged: an aspheric surface's root was not found within kAsphereMaxIterations steps
enum class Blocked : std::uint8_t { none = 0, aperture, tir, miss, not_converged };
const char* to_string(Blocked reason);  // "none", "aperture", "tir", "miss", "not_converged"

// Newton/bisection steps allowed per aspheric intersection; bisection alone shrinks the bracket
// by 2^-64, far below double rounding, so a ray that reaches the cap is a bug or a pathology.
inline constexpr int kAsphereMaxIterations = 64;

// One surface, reduced to what the tracer needs, in the precision it runs at. The derived
// members (curvature, index ratios) are computed once in double by make_trace_lens and rounded
// to Real, so that the scalar and batched tracers read the very same constants.
template <class Real>
struct TraceSurface {
    Real z_vertex_mm = 0;
    Real radius_mm = 0;             // 0 = planar
    Real semi_aperture_sq_mm2 = 0;  // (aperture / 2)^2
    Real n_front = 1;               // index in front of (object side of) the surface
    Real n_behind = 1;              // index behind (image side of) the surface
    // derived
    Real curvature_per_mm = 0;  // 1 / radius; 0 = planar
    Real eta_to_object = 1;     // n_behind / n_front: refraction toward the object
    Real eta_to_object_sq = 1;
    Real eta_to_image = 1;  // n_front / n_behind: refraction toward the sensor
    Real eta_to_image_sq = 1;
    // asphere (all unused when `aspheric` is false: the sphere/plane path above runs)
    bool aspheric = false;
    Real conic_c_sq_per_mm2 = 0;          // (1 + k) c^2
    Real asphere_a[kAsphereTerms] = {};   // A4 ... A16: sag += u^2 (A4 + A6 u + ...), u = r^2
    Real asphere_da[kAsphereTerms] = {};  // (i + 2) A_(2i + 4): d/du of the polynomial / u
    Real profile_rim_sq_mm2 = 0;  // (semi-aperture)^2 at make_trace_lens; beyond it the profile
                                  // is the flat ring at sag(rim) (kept when the clip is opened)
    Real slab_min_mm = 0, slab_max_mm = 0;  // vertex-relative bounds of the profile, widened
};

template <class Real>
struct TraceLens {
    std::vector<TraceSurface<Real>> surfaces;  // prescription order: object side first
    int stop_index = -1;  // the diaphragm row: where rays cross it is reported (shaped stops)
    // some surface is aspheric (set by make_trace_lens; code that edits `surfaces` may leave it
    // true, never false while a surface's `aspheric` is): false selects the spherical tracer
    bool aspheric = false;
};

template <class Real>
TraceLens<Real> make_trace_lens(const Prescription& p);

template <class Real>
struct LensRay {
    glm::vec<3, Real> o{0};  // origin, mm
    glm::vec<3, Real> d{0};  // direction (normalised by the tracer)
};

// A ray that passes leaves the last surface traced: origin on it, unit direction. A blocked
// ray is returned as it arrived at the surface that stopped it (origin on the previous surface,
// or the start), with its direction normalised.
template <class Real>
struct TraceResult {
    LensRay<Real> ray;    // after the last surface traced: origin on it, unit d
    int blocked_at = -1;  // 0-based surface row that stopped the ray, -1 = passed
    Blocked reason = Blocked::none;
    // where the ray crossed the diaphragm's plane (x, y), for the stop's shape test; (0, 0)
    // unless it got through the diaphragm row (a ray blocked later keeps its crossing)
    glm::vec<2, Real> stop_mm{0};
    bool passed() const { return reason == Blocked::none; }
};

// Sensor side -> object side. When `path` is given, the intersection point at each surface
// reached is appended (for diagrams), in the order reached; that includes the point where a ray
// is stopped by an aperture or by total internal reflection (a miss has no point).
template <class Real>
TraceResult<Real> trace_to_object(const TraceLens<Real>& lens, LensRay<Real> ray,
                                  std::vector<glm::dvec3>* path = nullptr);

// Object side -> sensor side (dz > 0): from the first surface to the last.
template <class Real>
TraceResult<Real> trace_to_image(const TraceLens<Real>& lens, LensRay<Real> ray,
                                 std::vector<glm::dvec3>* path = nullptr);

// --- batched tracer ---------------------------------------------------------------------------
// 32 lanes: four 512-bit vectors in flight hide the latency of each lane's chain of divisions
// and square roots (16 and 64 lanes measured slower: docs/BENCHMARKS.md).
inline constexpr int kTraceBatch = 32;

struct RayBatch {
    alignas(64) double ox[kTraceBatch], oy[kTraceBatch], oz[kTraceBatch];
    alignas(64) double dx[kTraceBatch], dy[kTraceBatch], dz[kTraceBatch];
    alignas(64) std::int32_t blocked_at[kTraceBatch];  // -1 = passed
    alignas(64) Blocked reason[kTraceBatch];
    alignas(64) double stop_x[kTraceBatch], stop_y[kTraceBatch];  // TraceResult::stop_mm
    // the lane's wavelength bin (color/spectral_grid.h); read only when a SpectralIndexTable is
    // given to trace_batch_to_object
    alignas(64) std::int16_t bin[kTraceBatch];
};

struct SpectralIndexTable;  // optics/dispersion.h

// Traces lanes [0, count) of `batch` sensor side -> object side, in place. Results are
// identical to trace_to_object<double> for each lane; the stop crossings (stop_x, stop_y) only
// with StopCrossing::report (else those lanes are left as they were: the tracer without them).
// With `spectral` (a table of `lens`'s prescription; bins in [0, kWavelengthBins)), lane l is
// refracted with the constants of its bin, batch.bin[l], gathered from the table: identical to
// trace_to_object<double>(make_trace_lens<double>(at_wavelength(p, wavelength_nm(bin[l])))).
// Without (nullptr), the tracer is exactly the one without wavelengths.
enum class StopCrossing : bool { skip, report };
void trace_batch_to_object(const TraceLens<double>& lens, RayBatch& batch, int count = kTraceBatch,
                           StopCrossing stop = StopCrossing::skip,
                           const SpectralIndexTable* spectral = nullptr);

// Lane access for code that fills a batch from rays and reads the results back.
inline void set_lane(RayBatch& batch, int lane, const LensRay<double>& ray) {
    batch.ox[lane] = ray.o.x, batch.oy[lane] = ray.o.y, batch.oz[lane] = ray.o.z;
    batch.dx[lane] = ray.d.x, batch.dy[lane] = ray.d.y, batch.dz[lane] = ray.d.z;
}
inline TraceResult<double> lane_result(const RayBatch& batch, int lane) {
    TraceResult<double> r;
    r.ray.o = {batch.ox[lane], batch.oy[lane], batch.oz[lane]};
    r.ray.d = {batch.dx[lane], batch.dy[lane], batch.dz[lane]};
    r.blocked_at = batch.blocked_at[lane];
    r.reason = batch.reason[lane];
    r.stop_mm = {batch.stop_x[lane], batch.stop_y[lane]};
    return r;
}

}  // namespace lensbake::optics
