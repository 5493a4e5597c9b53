#include "common/optics/trace.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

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
    }
    return "unknown";
}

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
        lens.surfaces.push_back(t);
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
    Real px, py, pz;  // intersection, lens space
    Real dx, dy, dz;  // refracted direction (unit up to rounding)
    bool hit;         // the surface's vertex hemisphere is met at a finite t > 0
    bool inside;      // ... within the clear aperture
    bool refracted;   // ... and no total internal reflection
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

enum class Direction { to_object, to_image };

template <class Real>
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
        const SurfaceHit<Real> h =
            to_object
                ? hit_and_refract(s, s.eta_to_object, s.eta_to_object_sq, ox, oy, oz, dx, dy, dz)
                : hit_and_refract(s, s.eta_to_image, s.eta_to_image_sq, ox, oy, oz, dx, dy, dz);
        Blocked reason = Blocked::none;
        if (!h.hit) {
            reason = Blocked::miss;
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
    return trace(lens, ray, path, Direction::to_object);
}

template <class Real>
TraceResult<Real> trace_to_image(const TraceLens<Real>& lens, LensRay<Real> ray,
                                 std::vector<glm::dvec3>* path) {
    return trace(lens, ray, path, Direction::to_image);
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
// forwarding from a masked store), which cost a fifth of the throughput (measured: 34 vs 44 M
// rays/s on the 50 mm double Gauss). With store data races allowed GCC stores a blend
// unconditionally instead. That is safe by construction: the arrays are locals of this call,
// no other thread can see them. (Building this file with -fallow-store-data-races would do the
// same; the attribute keeps the choice next to its reason.)
#if defined(__GNUC__) && !defined(__clang__)
#define LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES __attribute__((optimize("allow-store-data-races")))
#else
#define LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES
#endif

namespace {

// The batch tracer for N lanes (N <= kTraceBatch). Every lane does the same arithmetic whatever
// N is, so results do not depend on how many rays share a batch.
template <int N>
LENSBAKE_ALLOW_LOCAL_STORE_DATA_RACES void trace_lanes_to_object(const TraceLens<double>& lens,
                                                                 RayBatch& batch, int count) {
    constexpr std::int64_t kPassing = 0;
    alignas(64) double ox[N], oy[N], oz[N], dx[N], dy[N], dz[N];
    alignas(64) std::int64_t status[N];  // 0 = still passing, else the Blocked reason
    alignas(64) std::int64_t stopped_at[N];
    // one surface's results for every lane, before they are kept or dropped
    alignas(64) double px[N], py[N], pz[N], qx[N], qy[N], qz[N];
    alignas(64) std::int64_t reason[N];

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
    }
    for (int l = 0; l < N; ++l) normalise(dx[l], dy[l], dz[l]);

    constexpr auto miss = static_cast<std::int64_t>(Blocked::miss);
    constexpr auto aperture = static_cast<std::int64_t>(Blocked::aperture);
    constexpr auto tir = static_cast<std::int64_t>(Blocked::tir);
    for (int i = static_cast<int>(lens.surfaces.size()) - 1; i >= 0; --i) {
        const TraceSurface<double>& s = lens.surfaces[i];
        const double eta = s.eta_to_object;
        const double eta_sq = s.eta_to_object_sq;
        for (int l = 0; l < N; ++l) {
            const SurfaceHit<double> h =
                hit_and_refract(s, eta, eta_sq, ox[l], oy[l], oz[l], dx[l], dy[l], dz[l]);
            px[l] = h.px, py[l] = h.py, pz[l] = h.pz;
            qx[l] = h.dx, qy[l] = h.dy, qz[l] = h.dz;
            reason[l] = !h.hit ? miss : !h.inside ? aperture : !h.refracted ? tir : kPassing;
        }
        for (int l = 0; l < N; ++l) {
            const bool passing = status[l] == kPassing;
            const bool goes_on = passing & (reason[l] == kPassing);
            stopped_at[l] = passing & (reason[l] != kPassing) ? i : stopped_at[l];
            status[l] = passing ? reason[l] : status[l];
            ox[l] = goes_on ? px[l] : ox[l];
            oy[l] = goes_on ? py[l] : oy[l];
            oz[l] = goes_on ? pz[l] : oz[l];
            dx[l] = goes_on ? qx[l] : dx[l];
            dy[l] = goes_on ? qy[l] : dy[l];
            dz[l] = goes_on ? qz[l] : dz[l];
        }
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
    }
}

}  // namespace

void trace_batch_to_object(const TraceLens<double>& lens, RayBatch& batch, int count) {
    assert(count >= 0 && count <= kTraceBatch);
    count = std::clamp(count, 0, kTraceBatch);  // never write past the batch, even for a bug
    // Partly filled batches (the renderer asks for 16 samples at a time) trace only the lanes
    // they need, rounded up to a vector's worth.
    if (count <= 8) return trace_lanes_to_object<8>(lens, batch, count);
    if (count <= 16) return trace_lanes_to_object<16>(lens, batch, count);
    trace_lanes_to_object<kTraceBatch>(lens, batch, count);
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
