#include "common/optics/paraxial.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace lensbake::optics {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Relative size below which a computed power is round-off of cancelling terms, i.e. zero.
constexpr double kAfocalTolerance = 1e-12;

// Relative margin within which two |y|/a ratios count as a tie.
constexpr double kStopTieTolerance = 1e-12;

// "path: " for messages about the lens as a whole ("" when it was built in code).
std::string where(const Prescription& p) {
    return p.path.empty() ? std::string{} : p.path + ": ";
}

// "path:line: " for messages about one row, falling back to where(p).
std::string where(const Prescription& p, size_t i) {
    const int line = p.surfaces[i].line;
    if (line > 0 && !p.path.empty()) return fmt::format("{}:{}: ", p.path, line);
    return where(p);
}

GaussianGroup empty_group(const Prescription& p, size_t first) {
    GaussianGroup g;
    const size_t n = p.surfaces.size();
    const size_t at = std::min(first, n);
    // a pure translation of length 0: any plane will do; take the vertex where the range starts
    const double z = n == 0 ? 0.0 : (at < n ? vertex_z_mm(p, at) : last_vertex_z_mm(p));
    const double n_here = n == 0 ? 1.0 : (at < n ? n_in_front(p, at) : p.surfaces[n - 1].n_d);
    g.front_principal_z_mm = z;
    g.rear_principal_z_mm = z;
    g.n_front = n_here;
    g.n_behind = n_here;
    g.first = at;
    g.end = at;
    return g;
}

// Image of an on-axis point at distance s_o from a group's front principal plane: its distance
// from the rear principal plane (Gaussian imaging n'/s' - n/s = Phi) and the lateral
// magnification m = n s' / (n' s). Written without dividing by s_o so that s_o = 0 works.
struct GroupImage {
    double s_image_mm = 0.0;
    double magnification = 0.0;
};

// True when a + b vanishes but for round-off (a point at a focal point: its image at infinity).
bool cancels(double a, double b) {
    return std::abs(a + b) <= kAfocalTolerance * (std::abs(a) + std::abs(b));
}

GroupImage image_through(const GaussianGroup& g, double s_object_mm) {
    const double n = g.n_front, n_prime = g.n_behind, phi = g.power_per_mm;
    if (cancels(n, phi * s_object_mm)) return {kInf, kInf};  // object at the front focal point
    const double denom = n + phi * s_object_mm;
    return {n_prime * s_object_mm / denom, n / denom};
}

// The inverse: the object distance (from P) whose image lies s_i behind P', and the lateral
// magnification from that object to the image.
GroupImage object_for(const GaussianGroup& g, double s_image_mm) {
    const double n = g.n_front, n_prime = g.n_behind, phi = g.power_per_mm;
    // image at the rear focal point: the object is at infinity
    if (cancels(n_prime, -phi * s_image_mm)) return {kInf, 0.0};
    const double denom = n_prime - phi * s_image_mm;
    return {n * s_image_mm / denom, denom / n_prime};
}

// The paraxial transfer through surfaces [first, end) from two y-nu traces: (y, u) at the
// first vertex (medium in front) -> (y, u) just behind the last vertex. It exists for any group,
// afocal ones too, and serves where the Gaussian reduction cannot represent a group.
struct Transfer {
    double a = 1.0, b = 0.0, c = 0.0, d = 1.0;  // y' = a y + b u, u' = c y + d u
};

Transfer transfer_by_trace(const Prescription& p, size_t first, size_t end);

}  // namespace

// --- y-nu trace -------------------------------------------------------------------------------

double surface_power_per_mm(const Prescription& p, size_t i) {
    const Surface& s = p.surfaces[i];
    if (s.radius_mm == 0.0) return 0.0;
    return (n_behind(p, i) - n_in_front(p, i)) / s.radius_mm;
}

std::vector<ParaxialHit> trace_paraxial(const Prescription& p, ParaxialRay ray, size_t first,
                                        size_t end) {
    end = std::min(end, p.surfaces.size());
    std::vector<ParaxialHit> hits;
    if (first >= end) return hits;
    hits.reserve(end - first);
    double y = ray.y_mm, u = ray.u;
    for (size_t i = first; i < end; ++i) {
        // paraxial refraction: n'u' = nu - y*phi
        const double n = n_in_front(p, i), n_prime = n_behind(p, i);
        u = (n * u - y * surface_power_per_mm(p, i)) / n_prime;
        hits.push_back({y, u});
        // transfer to the next vertex: y' = y + u' t
        if (i + 1 < end) y += u * p.surfaces[i].thickness_mm;
    }
    return hits;
}

namespace {

Transfer transfer_by_trace(const Prescription& p, size_t first, size_t end) {
    const std::vector<ParaxialHit> height = trace_paraxial(p, {1.0, 0.0}, first, end);
    const std::vector<ParaxialHit> slope = trace_paraxial(p, {0.0, 1.0}, first, end);
    if (height.empty()) return {};
    return {height.back().y_mm, slope.back().y_mm, height.back().u_after, slope.back().u_after};
}

}  // namespace

// --- aperture stop ----------------------------------------------------------------------------

std::vector<double> marginal_ratios(const Prescription& p) {
    const std::vector<ParaxialHit> hits = trace_paraxial(p, {1.0, 0.0});
    std::vector<double> ratios(hits.size());
    for (size_t i = 0; i < hits.size(); ++i)
        ratios[i] = std::abs(hits[i].y_mm) / (0.5 * p.surfaces[i].aperture_diameter_mm);
    return ratios;
}

size_t aperture_stop_index(const Prescription& p) {
    const std::vector<double> ratios = marginal_ratios(p);
    size_t best = 0;
    for (size_t i = 1; i < ratios.size(); ++i)
        if (ratios[i] > ratios[best] * (1.0 + kStopTieTolerance)) best = i;
    // the diaphragm wins a tie: it is the row meant to limit the beam
    if (const auto d = diaphragm_index(p); d && *d < ratios.size() && *d != best &&
                                           ratios[*d] >= ratios[best] * (1.0 - kStopTieTolerance))
        best = *d;
    return best;
}

// --- Gaussian reduction -----------------------------------------------------------------------

GaussianGroup surface_group(const Prescription& p, size_t i) {
    GaussianGroup g;
    g.power_per_mm = surface_power_per_mm(p, i);
    g.front_principal_z_mm = vertex_z_mm(p, i);
    g.rear_principal_z_mm = g.front_principal_z_mm;
    g.n_front = n_in_front(p, i);
    g.n_behind = n_behind(p, i);
    g.first = i;
    g.end = i + 1;
    return g;
}

tl::expected<GaussianGroup, std::string> combine(const GaussianGroup& a, const GaussianGroup& b) {
    GaussianGroup g;
    g.n_front = a.n_front;
    g.n_behind = b.n_behind;
    g.first = a.first;
    g.end = b.end;
    const double n = a.n_front, n_prime = b.n_behind;
    const double phi1 = a.power_per_mm, phi2 = b.power_per_mm;
    // reduced distance between the groups: tau = t / n2, t from P1' to P2
    const double tau = (b.front_principal_z_mm - a.rear_principal_z_mm) / a.n_behind;
    const double phi = phi1 + phi2 - phi1 * phi2 * tau;

    if (phi1 == 0.0 && phi2 == 0.0) {
        // two translations make one: keep P = P1 and move P' so the reduced length adds up
        g.power_per_mm = 0.0;
        g.front_principal_z_mm = a.front_principal_z_mm;
        g.rear_principal_z_mm = b.rear_principal_z_mm - n_prime * tau;
        return g;
    }
    const double scale = std::abs(phi1) + std::abs(phi2) + std::abs(phi1 * phi2 * tau);
    if (std::abs(phi) <= kAfocalTolerance * scale) {
        if (tau == 0.0) {
            // powers cancel in contact: the identity between P1 and P2'
            g.power_per_mm = 0.0;
            g.front_principal_z_mm = a.front_principal_z_mm;
            g.rear_principal_z_mm = b.rear_principal_z_mm;
            return g;
        }
        return tl::unexpected(fmt::format(
            "surfaces {}..{} form an afocal group (no net power, angular magnification {:.6g})",
            a.first, b.end - 1, 1.0 - phi2 * tau));
    }
    // joint principal planes: d = n Phi2/Phi tau from P1, d' = -n' Phi1/Phi tau from P2'
    g.power_per_mm = phi;
    g.front_principal_z_mm = a.front_principal_z_mm + n * phi2 / phi * tau;
    g.rear_principal_z_mm = b.rear_principal_z_mm - n_prime * phi1 / phi * tau;
    return g;
}

tl::expected<GaussianGroup, std::string> reduce(const Prescription& p, size_t first, size_t end) {
    end = std::min(end, p.surfaces.size());
    if (first >= end) return empty_group(p, first);
    std::vector<GaussianGroup> groups;
    groups.reserve(end - first);
    for (size_t i = first; i < end; ++i) groups.push_back(surface_group(p, i));
    // Reduce adjacent pairs, leftmost first (a plain left fold unless a pair is afocal, in which
    // case another pairing may still go through: the product is associative).
    std::string last_error;
    while (groups.size() > 1) {
        bool merged = false;
        for (size_t i = 0; i + 1 < groups.size(); ++i) {
            auto joint = combine(groups[i], groups[i + 1]);
            if (!joint) {
                last_error = joint.error();
                continue;
            }
            groups[i] = *joint;
            groups.erase(groups.begin() + static_cast<std::ptrdiff_t>(i) + 1);
            merged = true;
            break;
        }
        if (!merged) return tl::unexpected(where(p) + last_error);
    }
    return groups.front();
}

// --- cardinal points, pupils, f-number --------------------------------------------------------

namespace {

// The image of surface i's rim (its aperture, at its vertex) as a pupil.
struct PupilImage {
    double z_mm = 0.0;
    double radius_mm = 0.0;
    double magnification = 1.0;  // entrance: pupil -> rim; exit: rim -> pupil
};

// Surface i's rim seen from object space through surfaces [0, i).
PupilImage entrance_pupil_of(const Prescription& p, size_t i) {
    const double rim_z = vertex_z_mm(p, i);
    const double rim_radius = 0.5 * p.surfaces[i].aperture_diameter_mm;
    PupilImage out;
    if (auto front = reduce(p, 0, i)) {
        const GroupImage image = object_for(*front, rim_z - front->rear_principal_z_mm);
        out.z_mm = front->front_principal_z_mm + image.s_image_mm;
        out.magnification = image.magnification;
    } else {
        // an afocal front group (an afocal converter, say) has no principal planes: find the
        // conjugate by tracing. A ray leaving an object point L in front of the first vertex
        // meets the rim (s behind the group's last vertex) at height u [(a L + b) + (c L + d) s],
        // zero for L = -(b + d s) / (a + c s); magnification object -> rim m = a + c s.
        const Transfer t = transfer_by_trace(p, 0, i);
        const double s = rim_z - vertex_z_mm(p, i - 1);
        out.magnification = cancels(t.a, t.c * s) ? 0.0 : t.a + t.c * s;
        out.z_mm = out.magnification == 0.0 ? kInf : (t.b + t.d * s) / out.magnification;
    }
    out.radius_mm = out.magnification == 0.0 ? kInf : rim_radius / std::abs(out.magnification);
    return out;
}

// Surface i's rim seen from image space through surfaces [i + 1, end).
PupilImage exit_pupil_of(const Prescription& p, size_t i) {
    const size_t count = p.surfaces.size();
    const double rim_z = vertex_z_mm(p, i);
    const double rim_radius = 0.5 * p.surfaces[i].aperture_diameter_mm;
    PupilImage out;
    if (auto rear = reduce(p, i + 1, count)) {
        const GroupImage image = image_through(*rear, rim_z - rear->front_principal_z_mm);
        out.z_mm = rear->rear_principal_z_mm + image.s_image_mm;
        out.magnification = image.magnification;
    } else {
        // afocal rear group: a ray from the rim's centre (s in front of the group) leaves the
        // last vertex with (y, u) = u0 (a s + b, c s + d) and crosses the axis
        // L = -(a s + b) / (c s + d) behind it; the rim's magnification there is a + c L.
        const Transfer t = transfer_by_trace(p, i + 1, count);
        const double s = vertex_z_mm(p, i + 1) - rim_z;
        const double denom = t.c * s + t.d;
        if (cancels(t.c * s, t.d)) {
            out.z_mm = kInf;
            out.magnification = kInf;
        } else {
            const double l = -(t.a * s + t.b) / denom;
            out.z_mm = last_vertex_z_mm(p) + l;
            out.magnification = t.a + t.c * l;
        }
    }
    out.radius_mm = rim_radius * std::abs(out.magnification);
    return out;
}

}  // namespace

tl::expected<GaussianOptics, std::string> analyze(const Prescription& p) {
    const size_t count = p.surfaces.size();
    if (count == 0) return tl::unexpected(where(p) + "the lens has no surfaces");
    for (size_t i = 0; i < count; ++i) {
        const Surface& s = p.surfaces[i];
        if (!(s.aperture_diameter_mm > 0.0) || !std::isfinite(s.aperture_diameter_mm))
            return tl::unexpected(where(p, i) + fmt::format("surface {}: aperture diameter {} is "
                                                            "not a positive number",
                                                            i, s.aperture_diameter_mm));
        if (!(s.n_d > 0.0) || !std::isfinite(s.radius_mm) || !std::isfinite(s.thickness_mm))
            return tl::unexpected(where(p, i) +
                                  fmt::format("surface {}: radius, thickness or n_d invalid", i));
    }

    auto system = reduce(p, 0, count);
    if (!system) return tl::unexpected(system.error());
    if (system->power_per_mm == 0.0)
        return tl::unexpected(where(p) +
                              "the lens is afocal: it has no net power (infinite focal length)");

    GaussianOptics g;
    g.n_object = 1.0;
    g.n_image = p.surfaces.back().n_d;
    g.power_per_mm = system->power_per_mm;
    g.efl_mm = 1.0 / g.power_per_mm;
    g.front_principal_z_mm = system->front_principal_z_mm;
    g.rear_principal_z_mm = system->rear_principal_z_mm;
    // focal points: F = P - n f_E, F' = P' + n' f_E
    g.front_focal_z_mm = g.front_principal_z_mm - g.n_object * g.efl_mm;
    g.rear_focal_z_mm = g.rear_principal_z_mm + g.n_image * g.efl_mm;
    g.last_vertex_z_mm = last_vertex_z_mm(p);
    g.bfd_mm = g.rear_focal_z_mm - g.last_vertex_z_mm;
    g.ffd_mm = 0.0 - g.front_focal_z_mm;  // (not -z: no "-0" when F is at the first vertex)
    g.total_track_mm = g.last_vertex_z_mm + p.surfaces.back().thickness_mm;

    g.stop_index = aperture_stop_index(p);
    if (const auto d = diaphragm_index(p)) g.diaphragm_index = static_cast<int>(*d);
    const PupilImage ep = entrance_pupil_of(p, g.stop_index);
    g.entrance_pupil_z_mm = ep.z_mm;
    g.entrance_pupil_radius_mm = ep.radius_mm;
    const PupilImage xp = exit_pupil_of(p, g.stop_index);
    g.exit_pupil_z_mm = xp.z_mm;
    g.exit_pupil_radius_mm = xp.radius_mm;

    g.f_number = g.efl_mm / (2.0 * g.entrance_pupil_radius_mm);
    return g;
}

namespace {

GaussianGroup whole_lens(const GaussianOptics& g) {
    GaussianGroup system;
    system.power_per_mm = g.power_per_mm;
    system.front_principal_z_mm = g.front_principal_z_mm;
    system.rear_principal_z_mm = g.rear_principal_z_mm;
    system.n_front = g.n_object;
    system.n_behind = g.n_image;
    return system;
}

}  // namespace

double paraxial_image_z_mm(const GaussianOptics& g, double object_z_mm) {
    // a collimated beam (object at infinity) focuses at F'
    if (std::isinf(object_z_mm)) return g.rear_focal_z_mm;
    return g.rear_principal_z_mm +
           image_through(whole_lens(g), object_z_mm - g.front_principal_z_mm).s_image_mm;
}

double lateral_magnification(const GaussianOptics& g, double object_z_mm) {
    if (std::isinf(object_z_mm)) return 0.0;
    return image_through(whole_lens(g), object_z_mm - g.front_principal_z_mm).magnification;
}

// --- focusing ---------------------------------------------------------------------------------

tl::expected<Focus, std::string> focus(const GaussianOptics& g, double focus_m) {
    if (std::isnan(focus_m) || !(focus_m > 0.0))
        return tl::unexpected(fmt::format("focus distance {} m is not a positive number", focus_m));
    if (g.n_object != 1.0 || g.n_image != 1.0)
        return tl::unexpected(std::string{"focusing needs air in front of and behind the lens"});
    const double f = g.efl_mm;
    if (!(f > 0.0))
        return tl::unexpected(fmt::format(
            "the lens has a negative focal length ({:.6g} mm): it forms no real image", f));

    Focus out;
    out.focus_m = focus_m;
    double s_image = f;  // distance P' -> sensor
    if (std::isinf(focus_m)) {
        out.object_z_mm = -kInf;
        out.magnification = 0.0;
    } else {
        // object and image distances x = -s_o, s_i from P and P' add up to L; 1/s_i + 1/x = 1/f
        // makes them the roots of q^2 - L q + f L = 0
        const double distance_mm = 1000.0 * focus_m;
        const double hiatus_mm = g.rear_principal_z_mm - g.front_principal_z_mm;
        const double l_mm = distance_mm - hiatus_mm;
        if (!(l_mm >= 4.0 * f))
            return tl::unexpected(
                fmt::format("cannot focus closer than {:.4g} m", (4.0 * f + hiatus_mm) / 1000.0));
        // small root, without cancellation: s_i = 2 f / (1 + sqrt(1 - 4 f / L))
        s_image = 2.0 * f / (1.0 + std::sqrt(std::max(0.0, 1.0 - 4.0 * f / l_mm)));
        const double x_object = l_mm - s_image;
        out.magnification = -s_image / x_object;
        out.object_z_mm = g.front_principal_z_mm - x_object;
    }
    out.sensor_z_mm = g.rear_principal_z_mm + s_image;
    out.sensor_distance_mm = out.sensor_z_mm - g.last_vertex_z_mm;
    if (!(out.sensor_distance_mm > 0.0))
        return tl::unexpected(fmt::format(
            "focused at {} m the sensor would lie inside the lens ({:.4g} mm in front of the "
            "last vertex)",
            focus_m, -out.sensor_distance_mm));
    if (!(out.object_z_mm < 0.0))
        return tl::unexpected(
            fmt::format("focused at {} m the object would lie inside the lens (z = {:.4g} mm)",
                        focus_m, out.object_z_mm));
    return out;
}

// --- aperture ---------------------------------------------------------------------------------

tl::expected<Prescription, std::string> with_diaphragm_diameter(const Prescription& p,
                                                                double diameter_mm) {
    if (!std::isfinite(diameter_mm) || !(diameter_mm > 0.0))
        return tl::unexpected(
            fmt::format("diaphragm diameter {} mm is not a positive number", diameter_mm));
    const auto d = diaphragm_index(p);
    if (!d) return tl::unexpected(where(p) + "the lens has no diaphragm (stop) row");
    Prescription out = p;
    out.surfaces[*d].aperture_diameter_mm = diameter_mm;
    return out;
}

tl::expected<double, std::string> diaphragm_for_fstop(const Prescription& p, double f_number) {
    if (!std::isfinite(f_number) || !(f_number > 0.0))
        return tl::unexpected(fmt::format("f-number {} is not a positive number", f_number));
    const auto d = diaphragm_index(p);
    if (!d) return tl::unexpected(where(p) + "the lens has no diaphragm (stop) row");
    auto system = reduce(p, 0, p.surfaces.size());
    if (!system) return tl::unexpected(system.error());
    if (!(system->power_per_mm > 0.0))
        return tl::unexpected(where(p) + "the lens has no positive focal length: no f-number");
    const double efl = 1.0 / system->power_per_mm;

    // entrance pupil radius = diaphragm semi-aperture / |m| while the diaphragm is the stop
    const double m = entrance_pupil_of(p, *d).magnification;
    if (m == 0.0)
        return tl::unexpected(where(p) +
                              "the diaphragm lies at the focal point of the surfaces "
                              "in front of it: it does not set the f-number");
    const double diameter_mm = std::abs(m) * efl / f_number;

    auto opened = with_diaphragm_diameter(p, diameter_mm);
    if (!opened) return tl::unexpected(opened.error());
    const size_t stop = aperture_stop_index(*opened);
    if (stop != *d) {
        // the widest aperture: the diaphragm ties with the strongest other surface, whose |y|/a
        // (for y = 1 at the front) is then 1 / entrance pupil radius
        const std::vector<double> ratios = marginal_ratios(*opened);
        const double widest = efl * ratios[stop] / 2.0;
        const double widest_shown = std::ceil(widest * 1000.0 - 1e-6) / 1000.0;  // round up
        return tl::unexpected(where(p) + fmt::format("f/{:g} is faster than this lens allows: its "
                                                     "widest is f/{:g} (surface {} limits the "
                                                     "beam)",
                                                     f_number, widest_shown, stop));
    }
    return diameter_mm;
}

}  // namespace lensbake::optics
