#include "common/optics/trace.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "common/optics/dispersion.h"

namespace lensbake::optics {

const char* to_string(Blocked reason) {
    switch (reason) {
        case Blocked::none:
            return "none";
        case Blocked::aperture:
            return "aperture";
        case Blocked::tir:
            return "tir";
        case Blocked::miss:
            return "miss";
        case Blocked::not_converged:
            return "not_converged";
    }
    return "unknown";
}

namespace {

// The asphere's constants, and the slab of z its profile spans over the clear aperture (sampled
// densely, then widened by far more than the sampling and rounding errors: the bracket only needs
// it to contain the profile; a wider slab costs nothing but a wider first bracket).
template <class Real>
void set_asphere(const Surface& s, double semi_mm, TraceSurface<Real>& t) {
    constexpr int kSlabSamples = 4096;
    const double c = s.radius_mm == 0.0 ? 0.0 : 1.0 / s.radius_mm;
    t.aspheric = true;
    t.conic_c_sq_per_mm2 = static_cast<Real>((1.0 + s.conic) * c * c);
    for (int j = 0; j < kAsphereTerms; ++j) {
        t.asphere_a[j] = static_cast<Real>(s.asphere_a[j]);
        t.asphere_da[j] = static_cast<Real>((j + 2) * s.asphere_a[j]);
    }
    t.profile_rim_sq_mm2 = static_cast<Real>(semi_mm * semi_mm);
    double z_min = 0.0, z_max = 0.0;
    for (int k = 1; k <= kSlabSamples; ++k) {
        const double z = sag_mm(s, semi_mm * k / kSlabSamples);
        z_min = std::min(z_min, z);
        z_max = std::max(z_max, z);
    }
    const double margin_mm = 0.01 * (z_max - z_min) + 1e-4 * (1.0 + semi_mm);
    t.slab_min_mm = static_cast<Real>(z_min - margin_mm);
    t.slab_max_mm = static_cast<Real>(z_max + margin_mm);
}

}  // namespace

template <class Real>
TraceLens<Real> make_trace_lens(const Prescription& p) {
    TraceLens<Real> lens;
    lens.surfaces.reserve(p.surfaces.size());
    for (size_t i = 0; i < p.surfaces.size(); ++i) {
        const Surface& s = p.surfaces[i];
        const double radius_mm = s.is_stop ? 0.0 : s.radius_mm;  // the diaphragm is planar
        const double semi_mm = 0.5 * s.aperture_diameter_mm;
        const double n_front = n_in_front(p, i);
        const double n_back = n_behind(p, i);
        TraceSurface<Real> t;
        t.z_vertex_mm = static_cast<Real>(vertex_z_mm(p, i));
        t.radius_mm = static_cast<Real>(radius_mm);
        t.semi_aperture_sq_mm2 = static_cast<Real>(semi_mm * semi_mm);
        t.n_front = static_cast<Real>(n_front);
        t.n_behind = static_cast<Real>(n_back);
        t.curvature_per_mm = static_cast<Real>(radius_mm == 0.0 ? 0.0 : 1.0 / radius_mm);
        t.eta_to_object = static_cast<Real>(n_back / n_front);
        t.eta_to_object_sq = static_cast<Real>((n_back / n_front) * (n_back / n_front));
        t.eta_to_image = static_cast<Real>(n_front / n_back);
        t.eta_to_image_sq = static_cast<Real>((n_front / n_back) * (n_front / n_back));
        if (!s.is_stop && is_aspheric(s)) set_asphere(s, semi_mm, t);
        lens.surfaces.push_back(t);
        if (s.is_stop) lens.stop_index = static_cast<int>(i);
        lens.aspheric = lens.aspheric || t.aspheric;
    }
    return lens;
}

namespace {

// What happens to one ray at one surface. Computed without branches, so that the batched
// tracer runs exactly this code per lane (same operations in the same order: bit-identical
// results under -ffp-contract=off); the flags say which of the values are meaningful.
// Comparisons are the quiet ones (std::isless ...): they give the same answers as < and >=,
// but an ordinary FP comparison "could trap" on NaN, and GCC then refuses to if-convert the
// lane loop once it has sunk a comparison into a branch, leaving the batch tracer scalar.
template <class Real>
struct SurfaceHit {
    Real px, py, pz;        // intersection, lens space
    Real dx, dy, dz;        // refracted direction (unit up to rounding)
    bool hit;               // the surface's vertex hemisphere is met at a finite t > 0
    bool inside;            // ... within the clear aperture
    bool refracted;         // ... and no total internal reflection
    bool converged = true;  // an asphere's root was found (spheres and planes: always)
};

// `d` must be a unit vector. eta = n_from / n_to.
template <class Real>
[[gnu::always_inline]] inline SurfaceHit<Real> hit_and_refract(const TraceSurface<Real>& s,
                                                               Real eta, Real eta_sq, Real ox,
                                                               Real oy, Real oz, Real dx, Real dy,
                                                               Real dz) {
    // Sphere through the vertex, in vertex-relative coordinates: c (x^2 + y^2 + z^2) - 2 z = 0
    // with c = 1/R (c = 0 is the plane z = 0, no special case). With p = o + t d and |d| = 1:
    // c t^2 + 2 b t + cc = 0. Nothing here subtracts R^2-sized terms, so R = 1e9 is harmless.
    const Real c = s.curvature_per_mm;
    const Real ozv = oz - s.z_vertex_mm;
    const Real b = c * ((ox * dx + oy * dy) + ozv * dz) - dz;
    const Real cc = c * ((ox * ox + oy * oy) + ozv * ozv) - Real(2) * ozv;
    const Real disc = b * b - c * cc;
    const Real root = std::sqrt(disc);  // NaN when disc < 0; `hit` is false then
    // The root on the hemisphere next to the vertex (for dz < 0: the far one when R > 0, the
    // near one when R < 0) is the one with c t + b = -sign(dz) root. Its two exact forms are
    // (-b - sign(dz) root) / c and cc / (-b + sign(dz) root); with q = -(b + sign(b) root) one
    // of them is q / c, the other cc / q, and whichever is picked adds like signs only.
    const Real q = -(b + std::copysign(root, b));
    // (for a plane b = -dz, so it is always cc / q)
    const bool dz_negative = std::isless(dz, Real(0));  // sign(dz) = -1, else +1 (dz = 0 too)
    const bool cc_over_q = std::isless(b, Real(0)) != dz_negative;
    const Real t = (cc_over_q ? cc : q) / (cc_over_q ? q : c);

    SurfaceHit<Real> h;
    h.hit = std::isgreaterequal(disc, Real(0)) & std::isgreater(t, Real(0)) &
            std::isless(t, std::numeric_limits<Real>::infinity());
    const Real px = ox + t * dx;
    const Real py = oy + t * dy;
    const Real pzv = ozv + t * dz;
    h.inside = std::islessequal(px * px + py * py, s.semi_aperture_sq_mm2);

    // The unit normal (p - centre) / R = (c x, c y, c z - 1) = n. On the chosen root,
    // d . n = c (d . o + t) - dz = c t + b = -sign(dz) root, so the normal facing the incoming
    // ray is sign(dz) n and cos(theta_i) = root, cos^2(theta_i) = disc: no dot product, and
    // Snell need not wait for t (the second square root runs beside the division).
    const Real cos_i = root;
    // vector Snell: cos^2(theta_t) = 1 - eta^2 (1 - cos^2(theta_i)); d' = eta d + (eta cos_i -
    // cos_t) n_facing; a negative cos^2(theta_t) is total internal reflection
    const Real cos_t_sq = Real(1) - eta_sq * (Real(1) - disc);
    h.refracted = std::isgreaterequal(cos_t_sq, Real(0));
    const Real g = eta * cos_i - std::sqrt(cos_t_sq);
    const Real g_facing = dz_negative ? -g : g;  // sign(dz) folded into g (exact)
    h.dx = eta * dx + g_facing * (c * px);
    h.dy = eta * dy + g_facing * (c * py);
    h.dz = eta * dz + g_facing * (c * pzv - Real(1));
    h.px = px;
    h.py = py;
    h.pz = pzv + s.z_vertex_mm;
    return h;
}

template <class Real>
[[gnu::always_inline]] inline void normalise(Real& x, Real& y, Real& z) {
    const Real inv_len = Real(1) / std::sqrt(x * x + y * y + z * z);
    x *= inv_len;
    y *= inv_len;
    z *= inv_len;
}

// --- aspheric surfaces ------------------------------------------------------------------------
// The same rules as hit_and_refract: straight-line code with quiet comparisons, one function per
// stage so that the batched tracer runs exactly these operations per lane. Lengths are vertex-
// relative (ozv = oz - z_vertex).

// Newton stops when its step is below this many ulps of t (the next step would be ~eps^2).
template <class Real>
constexpr Real kAsphereTolerance = Real(8) * std::numeric_limits<Real>::epsilon();

// sigma (z - sag(r)) at ray parameter t and its derivative in t. sigma = +1 when the ray travels
// toward -z, so the root sought is where f falls through zero. Past the rim the profile is the
// flat ring at sag(rim): f is defined for every t, continuous, and kinks at the rim. `noise`
// bounds f's rounding error (and that of t itself, times the slope): |f| below it is a root.
template <class Real>
struct AsphereSample {
    Real f, df_dt, noise;
};

template <class Real>
[[gnu::always_inline]] inline void asphere_sag(const TraceSurface<Real>& s, Real u, Real& sag_mm,
                                               Real& dsag_du) {
    // conic c u / (1 + w), w = sqrt(1 - (1 + k) c^2 u); d/du = c / (2 w). Polynomial (Horner in
    // u = r^2): u^2 (A4 + A6 u + ...), d/du = u (2 A4 + 3 A6 u + ...).
    const Real c = s.curvature_per_mm;
    const Real w = std::sqrt(Real(1) - s.conic_c_sq_per_mm2 * u);
    const Real inv = Real(1) / ((Real(1) + w) * (Real(2) * w));  // one division for both terms
    Real p = s.asphere_a[kAsphereTerms - 1];
    Real dp = s.asphere_da[kAsphereTerms - 1];
    for (int j = kAsphereTerms - 2; j >= 0; --j) {
        p = p * u + s.asphere_a[j];
        dp = dp * u + s.asphere_da[j];
    }
    sag_mm = (c * u) * ((Real(2) * w) * inv) + p * (u * u);
    dsag_du = c * ((Real(1) + w) * inv) + dp * u;
}

template <class Real>
[[gnu::always_inline]] inline AsphereSample<Real> asphere_sample(const TraceSurface<Real>& s,
                                                                 Real sigma, Real ox, Real oy,
                                                                 Real ozv, Real dx, Real dy,
                                                                 Real dz, Real t) {
    const Real x = ox + t * dx;
    const Real y = oy + t * dy;
    const Real z = ozv + t * dz;
    const Real u = x * x + y * y;
    const bool on_profile = std::islessequal(u, s.profile_rim_sq_mm2);
    Real sag_mm, dsag_du;
    asphere_sag(s, on_profile ? u : s.profile_rim_sq_mm2, sag_mm, dsag_du);
    // d/dt (z - sag(u)) = dz - sag'(u) du/dt, du/dt = 2 (x dx + y dy)
    const Real slope = on_profile ? dsag_du : Real(0);
    const Real f = sigma * (z - sag_mm);
    const Real df_dt = sigma * (dz - slope * (Real(2) * (x * dx + y * dy)));
    const Real noise =
        Real(4) * std::numeric_limits<Real>::epsilon() *
        ((std::abs(ozv) + std::abs(t) * (std::abs(dz) + std::abs(df_dt))) + std::abs(sag_mm));
    return {f, df_dt, noise};
}

// The root finder's state. Invariant while searching: f(lo) > 0 >= f(hi), lo < t < hi. It stops
// when the step falls below kAsphereTolerance (relative to t), when two Newton steps in a row
// predict that the error left after the second is below it (quadratic convergence: e' = K e^2
// with K ~ step / step_before^2, so e' ~ |step|^3 / step_before^2; it saves the confirming
// step), or when |f| falls below its rounding noise (a ray grazing the profile, whose double
// root Newton approaches only linearly, ends there).
template <class Real>
struct AsphereRoot {
    Real sigma;
    Real t, lo, hi;
    Real step, step_before;  // the last two steps taken (for the bisection safeguard)
    bool bracketed;          // the ray crosses the slab, entering it above the profile
    bool searching;          // bracketed and not yet converged
    bool newton;             // the last step was a Newton step
};

template <class Real>
[[gnu::always_inline]] inline AsphereRoot<Real> asphere_begin(const TraceSurface<Real>& s, Real ox,
                                                              Real oy, Real ozv, Real dx, Real dy,
                                                              Real dz) {
    AsphereRoot<Real> r;
    const bool dz_negative = std::isless(dz, Real(0));
    r.sigma = dz_negative ? Real(1) : Real(-1);
    // the bracket: where the ray runs through the slab holding the profile (from t = 0 when it
    // starts inside it); f > 0 where it enters (the profile is ahead), f < 0 where it leaves
    const Real t_enter = ((dz_negative ? s.slab_max_mm : s.slab_min_mm) - ozv) / dz;
    const Real t_leave = ((dz_negative ? s.slab_min_mm : s.slab_max_mm) - ozv) / dz;
    r.lo = std::isgreater(t_enter, Real(0)) ? t_enter : Real(0);
    r.hi = t_leave;
    const AsphereSample<Real> at_lo = asphere_sample(s, r.sigma, ox, oy, ozv, dx, dy, dz, r.lo);
    r.bracketed = std::isgreater(r.hi, r.lo) &
                  std::isless(r.hi, std::numeric_limits<Real>::infinity()) &
                  std::isgreater(at_lo.f, at_lo.noise);  // (a ray starting on it: no root ahead)
    // the start: the osculating sphere's hit, chosen as hit_and_refract chooses it
    const Real c = s.curvature_per_mm;
    const Real b = c * ((ox * dx + oy * dy) + ozv * dz) - dz;
    const Real cc = c * ((ox * ox + oy * oy) + ozv * ozv) - Real(2) * ozv;
    const Real q = -(b + std::copysign(std::sqrt(b * b - c * cc), b));
    const bool cc_over_q = std::isless(b, Real(0)) != dz_negative;
    const Real t_sphere = (cc_over_q ? cc : q) / (cc_over_q ? q : c);
    const bool sphere_inside = std::isgreater(t_sphere, r.lo) & std::isless(t_sphere, r.hi);
    r.t = sphere_inside ? t_sphere : r.lo + Real(0.5) * (r.hi - r.lo);
    r.step = r.hi - r.lo;
    r.step_before = r.step;
    r.searching = r.bracketed;
    r.newton = false;
    return r;
}

// One safeguarded Newton step (Numerical Recipes' rtsafe): Newton, unless it would leave the
// bracket or its step is not under half the step before last; then bisection.
template <class Real>
[[gnu::always_inline]] inline AsphereRoot<Real> asphere_step(const TraceSurface<Real>& s,
                                                             const AsphereRoot<Real>& r, Real ox,
                                                             Real oy, Real ozv, Real dx, Real dy,
                                                             Real dz) {
    const AsphereSample<Real> g = asphere_sample(s, r.sigma, ox, oy, ozv, dx, dy, dz, r.t);
    AsphereRoot<Real> n = r;
    const bool above = std::isgreater(g.f, Real(0));
    n.lo = above ? r.t : r.lo;
    n.hi = above ? r.hi : r.t;
    const Real newton_step = g.f / g.df_dt;
    const Real t_newton = r.t - newton_step;
    const bool newton =
        std::isgreater(t_newton, n.lo) & std::isless(t_newton, n.hi) &
        std::islessequal(std::abs(Real(2) * g.f), std::abs(r.step_before * g.df_dt));
    const Real half_mm = Real(0.5) * (n.hi - n.lo);
    const Real t_next = newton ? t_newton : n.lo + half_mm;
    n.step_before = r.step;
    n.step = newton ? newton_step : half_mm;
    n.newton = newton;
    const bool exact = std::islessequal(std::abs(g.f), g.noise);  // a root, to rounding
    const Real tolerance = kAsphereTolerance<Real> * (std::abs(t_next) + Real(1));
    const Real step_mm = std::abs(n.step);
    const bool predicted =
        newton & r.newton &
        std::islessequal(step_mm * (step_mm * step_mm), tolerance * (r.step * r.step));
    const bool converged =
        exact | std::islessequal(step_mm, tolerance) | predicted | (t_next == r.t);
    n.t = exact ? r.t : t_next;
    n.searching = !converged;
    return n;
}

// The hit at the root, the normal from the sag's derivative, vector Snell as in hit_and_refract.
template <class Real>
[[gnu::always_inline]] inline SurfaceHit<Real> asphere_finish(const TraceSurface<Real>& s, Real eta,
                                                              Real eta_sq,
                                                              const AsphereRoot<Real>& r, Real ox,
                                                              Real oy, Real ozv, Real dx, Real dy,
                                                              Real dz) {
    SurfaceHit<Real> h;
    h.hit = r.bracketed;
    h.converged = !r.searching;
    const Real px = ox + r.t * dx;
    const Real py = oy + r.t * dy;
    const Real pzv = ozv + r.t * dz;
    const Real u = px * px + py * py;
    h.inside = std::islessequal(u, s.semi_aperture_sq_mm2);
    const bool on_profile = std::islessequal(u, s.profile_rim_sq_mm2);
    Real sag_mm, dsag_du;
    asphere_sag(s, on_profile ? u : s.profile_rim_sq_mm2, sag_mm, dsag_du);
    // grad (z - sag) = (-m x, -m y, 1) with m = (dz/dr) / r = 2 sag'(u); the unit normal
    // n = (m x, m y, -1) / |.| faces -z like the sphere's (c x, c y, c z - 1)
    const Real m = on_profile ? Real(2) * dsag_du : Real(0);
    const Real inv_len = Real(1) / std::sqrt(Real(1) + (m * m) * u);
    const Real d_dot_n = (m * (px * dx + py * dy) - dz) * inv_len;
    // vector Snell with the normal facing the incoming ray, n_f = -sign(d . n) n
    const Real cos_i = std::abs(d_dot_n);
    const Real cos_t_sq = Real(1) - eta_sq * (Real(1) - d_dot_n * d_dot_n);
    h.refracted = std::isgreaterequal(cos_t_sq, Real(0));
    const Real g = eta * cos_i - std::sqrt(cos_t_sq);
    const Real g_n = (std::isgreater(d_dot_n, Real(0)) ? -g : g) * inv_len;
    h.dx = eta * dx + g_n * (m * px);
    h.dy = eta * dy + g_n * (m * py);
    h.dz = eta * dz - g_n;
    h.px = px;
    h.py = py;
    h.pz = pzv + s.z_vertex_mm;
    return h;
}

// The scalar tracers' aspheric surface, out of line and without SLP vectorization: GCC 12's SLP
// vectorizer pairs h.dy = eta dy + a with h.dz = eta dz - b into one vfmsubadd (fused, despite
// -ffp-contract=off), and the scalar results would then round unlike the batched tracer's.
#if defined(__GNUC__) && !defined(__clang__)
#define LENSBAKE_NO_SLP_VECTORIZE __attribute__((optimize("no-tree-slp-vectorize")))
#else
#define LENSBAKE_NO_SLP_VECTORIZE
#endif

template <class Real>
[[gnu::noinline]] LENSBAKE_NO_SLP_VECTORIZE SurfaceHit<Real> hit_and_refract_asphere(
    const TraceSurface<Real>& s, Real eta, Real eta_sq, Real ox, Real oy, Real oz, Real dx, Real dy,
    Real dz) {
    const Real ozv = oz - s.z_vertex_mm;
    AsphereRoot<Real> r = asphere_begin(s, ox, oy, ozv, dx, dy, dz);
    for (int k = 0; k < kAsphereMaxIterations && r.searching; ++k)
        r = asphere_step(s, r, ox, oy, ozv, dx, dy, dz);
    return asphere_finish(s, eta, eta_sq, r, ox, oy, ozv, dx, dy, dz);
}

enum class Direction { to_object, to_image };

// The lens-level flag (one load per ray or batch), checked against the surfaces in debug builds.
template <class Real>
bool has_aspheres(const TraceLens<Real>& lens) {
    assert(lens.aspheric || std::none_of(lens.surfaces.begin(), lens.surfaces.end(),
                                         [](const TraceSurface<Real>& s) { return s.aspheric; }));
    return lens.aspheric;
}

// kAspheres: the lens has aspheric surfaces (see trace_lanes_to_object); without, the spherical
// tracer exactly as it was.
template <class Real, bool kAspheres>
TraceResult<Real> trace(const TraceLens<Real>& lens, LensRay<Real> ray,
                        std::vector<glm::dvec3>* path, Direction direction) {
    TraceResult<Real> result;
    Real ox = ray.o.x, oy = ray.o.y, oz = ray.o.z;
    Real dx = ray.d.x, dy = ray.d.y, dz = ray.d.z;
    normalise(dx, dy, dz);
    const int n = static_cast<int>(lens.surfaces.size());
    const bool to_object = direction == Direction::to_object;
    for (int k = 0; k < n; ++k) {
        const int i = to_object ? n - 1 - k : k;
        const TraceSurface<Real>& s = lens.surfaces[i];
        const Real eta = to_object ? s.eta_to_object : s.eta_to_image;
        const Real eta_sq = to_object ? s.eta_to_object_sq : s.eta_to_image_sq;
        const SurfaceHit<Real> h =
            kAspheres && s.aspheric
                ? hit_and_refract_asphere(s, eta, eta_sq, ox, oy, oz, dx, dy, dz)
                : hit_and_refract(s, eta, eta_sq, ox, oy, oz, dx, dy, dz);
        Blocked reason = Blocked::none;
        if (!h.hit) {
            reason = Blocked::miss;
        } else if (kAspheres && !h.converged) {
            reason = Blocked::not_converged;  // no point: the iterate is not on the surface
        } else {
            if (path) path->emplace_back(h.px, h.py, h.pz);
            if (!h.inside) {
                reason = Blocked::aperture;
            } else if (!h.refracted) {
                reason = Blocked::tir;
            }
        }
        if (reason != Blocked::none) {
            result.reason = reason;
            result.blocked_at = i;
            break;
        }
        if (i == lens.stop_index) result.stop_mm = {h.px, h.py};
        ox = h.px, oy = h.py, oz = h.pz;
        dx = h.dx, dy = h.dy, dz = h.dz;
    }
    // Snell keeps |d| = 1 only up to rounding: renormalise once, at the end
    normalise(dx, dy, dz);
    result.ray.o = {ox, oy, oz};
    result.ray.d = {dx, dy, dz};
    return result;
}

}  // namespace

template <class Real>
TraceResult<Real> trace_to_object(const TraceLens<Real>& lens, LensRay<Real> ray,
                                  std::vector<glm::dvec3>* path) {
    return has_aspheres(lens) ? trace<Real, true>(lens, ray, path, Direction::to_object)
                              : trace<Real, false>(lens, ray, path, Direction::to_object);
}

template <class Real>
TraceResult<Real> trace_to_image(const TraceLens<Real>& lens, LensRay<Real> ray,
                                 std::vector<glm::dvec3>* path) {
    return has_aspheres(lens) ? trace<Real, true>(lens, ray, path, Direction::to_image)
                              : trace<Real, false>(lens, ray, path, Direction::to_image);
}

// The batched tracer keeps its rays in local SoA arrays; all kTraceBatch lanes always run
// (fixed trip count, no remainder loop), lanes past `count` carry a harmless axial ray and are
// not written back. Per surface, one loop runs hit_and_refract on every lane (straight-line
// code), a second keeps the results of the lanes still passing: a lane's status freezes at the
// first surface that blocks it; it keeps computing, but its ray no longer changes.
//
// How it vectorises (GCC 12, -O3 -march=native; check with -fopt-info-vec): both lane loops
// become 512-bit code. The comparisons in hit_and_refract are the quiet ones (see there). The
// "keep" loop is "x[l] = passing ? new : x[l]", which GCC turns into masked stores to the
// stack; each masked store then stalls the next surface's loads of x (no store-to-load
// forwarding from a masked store), which cost much of the throughput (docs/BENCHMARKS.md, the
// batched tracer's table). With store data races allowed GCC stores a blend
// unconditionally instead. That is safe by construction: the arrays are locals of this call,
// no other thread can see them. (Building this file with -fallow-store-data-races would do the
// same; the attribute keeps the choice next to its reason.)
#if defined(__GNUC__) && !defined(__clang__)
#define LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES __attribute__((optimize("allow-store-data-races")))
#else
#define LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES
#endif

namespace {

// One aspheric surface for N lanes: asphere_begin for every lane, then Newton steps for every lane
// until no lane is still searching (a lane that has converged keeps computing, but its state no
// longer changes, so it ends exactly where the scalar tracer's loop stops), then asphere_finish.
// Kept out of line so that the spherical path of trace_lanes_to_object compiles as it did. The
// arrays are the caller's distinct locals: __restrict says so, and lets the last loop vectorise.
// kSpectral: lane l refracts with eta_lane[l], eta_sq_lane[l] (its wavelength's) instead of eta.
template <int N, bool kSpectral>
[[gnu::noinline]] LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES void asphere_lanes(
    const TraceSurface<double>& s, double eta, double eta_sq, const double* __restrict eta_lane,
    const double* __restrict eta_sq_lane, const double* __restrict ox, const double* __restrict oy,
    const double* __restrict oz, const double* __restrict dx, const double* __restrict dy,
    const double* __restrict dz, double* __restrict px, double* __restrict py,
    double* __restrict pz, double* __restrict qx, double* __restrict qy, double* __restrict qz,
    std::int64_t* __restrict reason) {
    alignas(64) double ozv[N], sigma[N], t[N], lo[N], hi[N], step[N], step_before[N];
    alignas(64) std::int64_t bracketed[N], searching[N], newton[N];
    for (int l = 0; l < N; ++l) {
        ozv[l] = oz[l] - s.z_vertex_mm;
        const AsphereRoot<double> r = asphere_begin(s, ox[l], oy[l], ozv[l], dx[l], dy[l], dz[l]);
        sigma[l] = r.sigma, t[l] = r.t, lo[l] = r.lo, hi[l] = r.hi;
        step[l] = r.step, step_before[l] = r.step_before;
        bracketed[l] = r.bracketed, searching[l] = r.searching, newton[l] = r.newton;
    }
    const auto root_of = [&](int l, bool still_searching) {
        AsphereRoot<double> r;
        r.sigma = sigma[l], r.t = t[l], r.lo = lo[l], r.hi = hi[l];
        r.step = step[l], r.step_before = step_before[l];
        r.bracketed = bracketed[l] != 0, r.searching = still_searching, r.newton = newton[l] != 0;
        return r;
    };
    for (int k = 0; k < kAsphereMaxIterations; ++k) {
        std::int64_t any = 0;
        for (int l = 0; l < N; ++l) any |= searching[l];
        if (!any) break;
        for (int l = 0; l < N; ++l) {
            const AsphereRoot<double> r = root_of(l, true);
            const AsphereRoot<double> n =
                asphere_step(s, r, ox[l], oy[l], ozv[l], dx[l], dy[l], dz[l]);
            const bool go = searching[l] != 0;
            t[l] = go ? n.t : t[l];
            lo[l] = go ? n.lo : lo[l];
            hi[l] = go ? n.hi : hi[l];
            step[l] = go ? n.step : step[l];
            step_before[l] = go ? n.step_before : step_before[l];
            newton[l] = go ? n.newton : newton[l];
            searching[l] = go & n.searching;
        }
    }
    constexpr auto miss = static_cast<std::int64_t>(Blocked::miss);
    constexpr auto not_converged = static_cast<std::int64_t>(Blocked::not_converged);
    constexpr auto aperture = static_cast<std::int64_t>(Blocked::aperture);
    constexpr auto tir = static_cast<std::int64_t>(Blocked::tir);
    for (int l = 0; l < N; ++l) {
        const AsphereRoot<double> r = root_of(l, searching[l] != 0);
        const SurfaceHit<double> h =
            asphere_finish(s, kSpectral ? eta_lane[l] : eta, kSpectral ? eta_sq_lane[l] : eta_sq, r,
                           ox[l], oy[l], ozv[l], dx[l], dy[l], dz[l]);
        px[l] = h.px, py[l] = h.py, pz[l] = h.pz;
        qx[l] = h.dx, qy[l] = h.dy, qz[l] = h.dz;
        reason[l] = !h.hit         ? miss
                    : !h.converged ? not_converged
                    : !h.inside    ? aperture
                    : !h.refracted ? tir
                                   : 0;
    }
}

// The batch tracer for N lanes (N <= kTraceBatch). Every lane does the same arithmetic whatever
// N is, so results do not depend on how many rays share a batch. kStop: report the stop
// crossings (a compile-time choice, so that a lens with a circular stop runs exactly the tracer
// without them; reporting them costs 0.3 %, docs/BENCHMARKS.md "Shaped apertures"). kAspheres:
// the lens has aspheric surfaces (chosen per surface inside; without any, the loop is the plain
// spherical one: a per-surface test and a call in it cost ~1 % even when never taken).
// kSpectral: each lane's refraction constants are gathered from `table` at its bin, per surface
// (without, the loop is the one without wavelengths).
template <int N, bool kStop, bool kAspheres, bool kSpectral>
LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES void trace_lanes_to_object(const TraceLens<double>& lens,
                                                                 RayBatch& batch, int count,
                                                                 const SpectralIndexTable* table) {
    constexpr std::int64_t kPassing = 0;
    alignas(64) double ox[N], oy[N], oz[N], dx[N], dy[N], dz[N];
    alignas(64) std::int64_t status[N];  // 0 = still passing, else the Blocked reason
    alignas(64) std::int64_t stopped_at[N];
    // one surface's results for every lane, before they are kept or dropped
    alignas(64) double px[N], py[N], pz[N], qx[N], qy[N], qz[N];
    alignas(64) std::int64_t reason[N];
    alignas(64) double stop_x[N], stop_y[N];  // where lanes crossed the diaphragm
    alignas(64) std::int32_t bin[N];          // kSpectral: the lanes' wavelength bins
    alignas(64) double eta_lane[N], eta_sq_lane[N];
    if constexpr (kSpectral)
        for (int l = 0; l < N; ++l) bin[l] = l < count ? batch.bin[l] : 0;

    for (int l = 0; l < N; ++l) {
        const bool real_lane = l < count;
        ox[l] = real_lane ? batch.ox[l] : 0.0;
        oy[l] = real_lane ? batch.oy[l] : 0.0;
        oz[l] = real_lane ? batch.oz[l] : 0.0;
        dx[l] = real_lane ? batch.dx[l] : 0.0;
        dy[l] = real_lane ? batch.dy[l] : 0.0;
        dz[l] = real_lane ? batch.dz[l] : -1.0;
        status[l] = kPassing;
        stopped_at[l] = -1;
        if constexpr (kStop) stop_x[l] = 0.0, stop_y[l] = 0.0;
    }
    for (int l = 0; l < N; ++l) normalise(dx[l], dy[l], dz[l]);

    constexpr auto miss = static_cast<std::int64_t>(Blocked::miss);
    constexpr auto aperture = static_cast<std::int64_t>(Blocked::aperture);
    constexpr auto tir = static_cast<std::int64_t>(Blocked::tir);
    for (int i = static_cast<int>(lens.surfaces.size()) - 1; i >= 0; --i) {
        const TraceSurface<double>& s = lens.surfaces[i];
        const double eta = s.eta_to_object;
        const double eta_sq = s.eta_to_object_sq;
        if constexpr (kSpectral) {  // the gather: one row of the table per constant
            const std::size_t row = SpectralIndexTable::index(static_cast<std::size_t>(i), 0);
            const double* eta_row = table->eta_to_object.data() + row;
            const double* eta_sq_row = table->eta_to_object_sq.data() + row;
            for (int l = 0; l < N; ++l) {
                eta_lane[l] = eta_row[bin[l]];
                eta_sq_lane[l] = eta_sq_row[bin[l]];
            }
        }
        if (kAspheres && s.aspheric) {  // per surface, the same for every lane
            asphere_lanes<N, kSpectral>(s, eta, eta_sq, eta_lane, eta_sq_lane, ox, oy, oz, dx, dy,
                                        dz, px, py, pz, qx, qy, qz, reason);
        } else {
            for (int l = 0; l < N; ++l) {
                const SurfaceHit<double> h = hit_and_refract(
                    s, kSpectral ? eta_lane[l] : eta, kSpectral ? eta_sq_lane[l] : eta_sq, ox[l],
                    oy[l], oz[l], dx[l], dy[l], dz[l]);
                px[l] = h.px, py[l] = h.py, pz[l] = h.pz;
                qx[l] = h.dx, qy[l] = h.dy, qz[l] = h.dz;
                reason[l] = !h.hit ? miss : !h.inside ? aperture : !h.refracted ? tir : kPassing;
            }
        }
        for (int l = 0; l < N; ++l) {
            const bool passing = status[l] == kPassing;
            const bool goes_on = passing & (reason[l] == kPassing);
            stopped_at[l] = (passing & (reason[l] != kPassing)) ? i : stopped_at[l];
            status[l] = passing ? reason[l] : status[l];
            ox[l] = goes_on ? px[l] : ox[l];
            oy[l] = goes_on ? py[l] : oy[l];
            oz[l] = goes_on ? pz[l] : oz[l];
            dx[l] = goes_on ? qx[l] : dx[l];
            dy[l] = goes_on ? qy[l] : dy[l];
            dz[l] = goes_on ? qz[l] : dz[l];
        }
        if (kStop && i == lens.stop_index) {  // lanes through the diaphragm sit on it now
            for (int l = 0; l < N; ++l) {
                stop_x[l] = status[l] == kPassing ? ox[l] : stop_x[l];
                stop_y[l] = status[l] == kPassing ? oy[l] : stop_y[l];
            }
        }
        // every lane blocked: the surfaces left change nothing (a blocked lane keeps its state)
        std::int64_t passing_lanes = 0;
        for (int l = 0; l < N; ++l) passing_lanes += status[l] == kPassing ? 1 : 0;
        if (passing_lanes == 0) break;
    }
    for (int l = 0; l < N; ++l) normalise(dx[l], dy[l], dz[l]);

    for (int l = 0; l < count; ++l) {
        batch.ox[l] = ox[l];
        batch.oy[l] = oy[l];
        batch.oz[l] = oz[l];
        batch.dx[l] = dx[l];
        batch.dy[l] = dy[l];
        batch.dz[l] = dz[l];
        batch.blocked_at[l] = static_cast<std::int32_t>(stopped_at[l]);
        batch.reason[l] = static_cast<Blocked>(status[l]);
        if constexpr (kStop) batch.stop_x[l] = stop_x[l], batch.stop_y[l] = stop_y[l];
    }
}

template <bool kStop, bool kAspheres, bool kSpectral>
void trace_lanes(const TraceLens<double>& lens, RayBatch& batch, int count,
                 const SpectralIndexTable* table) {
    if (count <= 8)
        return trace_lanes_to_object<8, kStop, kAspheres, kSpectral>(lens, batch, count, table);
    if (count <= 16)
        return trace_lanes_to_object<16, kStop, kAspheres, kSpectral>(lens, batch, count, table);
    trace_lanes_to_object<kTraceBatch, kStop, kAspheres, kSpectral>(lens, batch, count, table);
}

template <bool kSpectral>
void trace_batch(const TraceLens<double>& lens, RayBatch& batch, int count, StopCrossing stop,
                 const SpectralIndexTable* table) {
    const bool aspheres = has_aspheres(lens);
    if (stop == StopCrossing::report)
        return aspheres ? trace_lanes<true, true, kSpectral>(lens, batch, count, table)
                        : trace_lanes<true, false, kSpectral>(lens, batch, count, table);
    aspheres ? trace_lanes<false, true, kSpectral>(lens, batch, count, table)
             : trace_lanes<false, false, kSpectral>(lens, batch, count, table);
}

}  // namespace

void trace_batch_to_object(const TraceLens<double>& lens, RayBatch& batch, int count,
                           StopCrossing stop, const SpectralIndexTable* spectral) {
    assert(count >= 0 && count <= kTraceBatch);
    count = std::clamp(count, 0, kTraceBatch);  // never write past the batch, even for a bug
    // Partly filled batches (the renderer asks for 16 samples at a time) trace only the lanes
    // they need, rounded up to a vector's worth.
    assert(!spectral || spectral->surface_count == lens.surfaces.size());
    if (spectral) return trace_batch<true>(lens, batch, count, stop, spectral);
    trace_batch<false>(lens, batch, count, stop, nullptr);
}

template TraceLens<float> make_trace_lens<float>(const Prescription&);
template TraceLens<double> make_trace_lens<double>(const Prescription&);
template TraceResult<float> trace_to_object<float>(const TraceLens<float>&, LensRay<float>,
                                                   std::vector<glm::dvec3>*);
template TraceResult<double> trace_to_object<double>(const TraceLens<double>&, LensRay<double>,
                                                     std::vector<glm::dvec3>*);
template TraceResult<float> trace_to_image<float>(const TraceLens<float>&, LensRay<float>,
                                                  std::vector<glm::dvec3>*);
template TraceResult<double> trace_to_image<double>(const TraceLens<double>&, LensRay<double>,
                                                    std::vector<glm::dvec3>*);

}  // namespace lensbake::optics
