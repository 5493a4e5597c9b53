#include "common/optics/lens_diagram.h"
#include "common/image/xml_escape.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "common/optics/paraxial.h"

namespace lensbake::optics {

namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

double semi_aperture_mm(const Surface& s) {
    return 0.5 * s.aperture_diameter_mm;
}

// z of surface i's profile at height y.
double profile_z_mm(const Prescription& p, size_t i, double y_mm) {
    return vertex_z_mm(p, i) + sag_mm(p.surfaces[i], std::abs(y_mm));
}

void push_point(std::vector<SectionPoint>& pts, double z_mm, double y_mm) {
    // skip zero-length segments (equal semi-apertures need no ring)
    if (!pts.empty() && std::abs(pts.back().z_mm - z_mm) < 1e-12 &&
        std::abs(pts.back().y_mm - y_mm) < 1e-12)
        return;
    pts.push_back({z_mm, y_mm});
}

// A cap from height y_from to y_to (sign included), sampled uniformly in y.
void push_cap(std::vector<SectionPoint>& pts, const Prescription& p, size_t i, double y_from,
              double y_to, int segments) {
    for (int k = 0; k <= segments; ++k) {
        const double y = y_from + (y_to - y_from) * k / segments;
        push_point(pts, profile_z_mm(p, i, y), y);
    }
}

}  // namespace

std::vector<ElementOutline> element_outlines(const Prescription& p, int segments_per_cap) {
    std::vector<ElementOutline> out;
    const int segments = std::max(segments_per_cap, 2);
    for (size_t i = 0; i + 1 < p.surfaces.size(); ++i) {
        if (p.surfaces[i].is_stop || p.surfaces[i].n_d <= 1.0) continue;
        const size_t front = i, rear = i + 1;
        const double a_front = semi_aperture_mm(p.surfaces[front]);
        const double a_rear = semi_aperture_mm(p.surfaces[rear]);
        const double a_outer = std::max(a_front, a_rear);  // the element's ground diameter
        const double z_front_edge = profile_z_mm(p, front, a_front);
        const double z_rear_edge = profile_z_mm(p, rear, a_rear);

        ElementOutline e;
        e.front_surface = front;
        e.n_d = p.surfaces[front].n_d;
        auto& pts = e.outline;
        push_cap(pts, p, front, -a_front, a_front, segments);
        // upper edge: flat ring from the smaller cap out to the outer radius, cylinder across
        push_point(pts, z_front_edge, a_outer);
        push_point(pts, z_rear_edge, a_outer);
        push_cap(pts, p, rear, a_rear, -a_rear, segments);
        // lower edge, mirrored; the last corner is the first point when there is no ring
        push_point(pts, z_rear_edge, -a_outer);
        if (a_front < a_outer) push_point(pts, z_front_edge, -a_outer);
        out.push_back(std::move(e));
    }
    return out;
}

namespace {

// --- ray aiming -------------------------------------------------------------------------------
// A fan ray is named by u, the height at which it crosses the plane z = 0 (the first vertex):
// from infinity all rays of a field share the direction; from a finite object they share the
// object point. The ray through the diaphragm at height h is found by bracketing and bisecting
// u with a copy of the lens up to the diaphragm whose apertures are opened (aiming must not be
// disturbed by the vignetting it is there to show).

struct FieldSource {
    bool at_infinity = true;
    glm::dvec3 d_infinity{0.0, 0.0, 1.0};  // collimated: common direction
    glm::dvec3 p_object{0.0};              // finite: common origin
};

struct Aimer {
    TraceLens<double> lens_to_stop;  // surfaces [0, diaphragm], apertures opened
    double z_start_mm = 0.0;         // rays are drawn from this plane
    double u_range_mm = 0.0;         // search u in [-u_range, u_range]
};

LensRay<double> source_ray(const FieldSource& src, double u_mm, double z_start_mm) {
    const glm::dvec3 p0{0.0, u_mm, 0.0};
    LensRay<double> ray;
    if (src.at_infinity) {
        ray.d = src.d_infinity;
    } else {
        ray.d = glm::normalize(p0 - src.p_object);
    }
    if (!src.at_infinity && src.p_object.z >= z_start_mm) {
        ray.o = src.p_object;  // the object lies inside the drawing: start there
    } else {
        ray.o = p0 + ray.d * (z_start_mm / ray.d.z);
    }
    return ray;
}

// Height at which the ray u crosses the diaphragm; empty when it misses a surface or reflects.
std::optional<double> stop_height_mm(const Aimer& aim, const FieldSource& src, double u_mm) {
    const auto r = trace_to_image(aim.lens_to_stop, source_ray(src, u_mm, aim.z_start_mm));
    if (!r.passed()) return std::nullopt;
    return r.ray.o.y;
}

// u of the ray that crosses the diaphragm at height h_mm, nearest to u_hint when several do.
std::optional<double> aim_at(const Aimer& aim, const FieldSource& src, double h_mm,
                             double u_hint_mm) {
    constexpr int kScan = 400;
    std::optional<double> best_lo, best_hi;
    double best_dist = std::numeric_limits<double>::infinity();
    double prev_u = 0.0;
    std::optional<double> prev_f;
    for (int k = 0; k <= kScan; ++k) {
        const double u = -aim.u_range_mm + 2.0 * aim.u_range_mm * k / kScan;
        const auto h = stop_height_mm(aim, src, u);
        std::optional<double> f;
        if (h) f = *h - h_mm;
        if (f && *f == 0.0) return u;
        if (f && prev_f && (*f > 0.0) != (*prev_f > 0.0)) {
            const double dist = std::abs(0.5 * (u + prev_u) - u_hint_mm);
            if (dist < best_dist) best_dist = dist, best_lo = prev_u, best_hi = u;
        }
        prev_u = u;
        prev_f = f;
    }
    if (!best_lo) return std::nullopt;
    double lo = *best_lo, hi = *best_hi;
    const double f_lo = *stop_height_mm(aim, src, lo) - h_mm;
    for (int it = 0; it < 80 && hi - lo > 1e-13 * std::max(1.0, aim.u_range_mm); ++it) {
        const double mid = 0.5 * (lo + hi);
        const auto h = stop_height_mm(aim, src, mid);
        if (!h) return std::nullopt;  // not continuous here: give up rather than guess
        if ((*h - h_mm > 0.0) == (f_lo > 0.0)) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return 0.5 * (lo + hi);
}

FieldSource field_source(double field_deg, std::optional<double> object_z_mm,
                         double entrance_pupil_z_mm) {
    FieldSource src;
    // off-axis beams come from above the axis, travelling down toward the lens
    const double theta = field_deg * kDegree;
    if (!object_z_mm) {
        src.at_infinity = true;
        src.d_infinity = {0.0, -std::sin(theta), std::cos(theta)};
    } else {
        src.at_infinity = false;
        src.p_object = {0.0, (entrance_pupil_z_mm - *object_z_mm) * std::tan(theta), *object_z_mm};
    }
    return src;
}

// Where the paraxial chief ray of the source crosses z = 0 (aiming starts near it).
double paraxial_u_hint_mm(const FieldSource& src, double entrance_pupil_z_mm, double h_frac,
                          double entrance_pupil_radius_mm) {
    const double y_ep = h_frac * entrance_pupil_radius_mm;
    glm::dvec3 d = src.d_infinity;
    if (!src.at_infinity)
        d = glm::normalize(glm::dvec3{0.0, y_ep, entrance_pupil_z_mm} - src.p_object);
    return y_ep - entrance_pupil_z_mm * d.y / d.z;
}

// Traces one aimed ray through the whole lens to the sensor plane, recording its polyline.
DiagramRay trace_diagram_ray(const TraceLens<double>& lens, const Prescription& p,
                             const LensRay<double>& start, double sensor_z_mm) {
    DiagramRay out;
    std::vector<glm::dvec3> path;
    const auto r = trace_to_image(lens, start, &path);
    out.points.push_back({start.o.z, start.o.y});
    for (const auto& q : path) out.points.push_back({q.z, q.y});
    out.blocked_at = r.blocked_at;
    out.reason = r.reason;
    if (r.passed()) {
        const double t = (sensor_z_mm - r.ray.o.z) / r.ray.d.z;
        out.points.push_back({sensor_z_mm, r.ray.o.y + t * r.ray.d.y});
        return out;
    }
    // blocked: the path ends with the hit on the blocking surface (aperture, TIR); a ray that
    // misses the surface's sphere has no hit there and is continued to its vertex plane
    const size_t b = static_cast<size_t>(r.blocked_at);
    if (path.size() != b + 1) {
        const glm::dvec3 last = path.empty() ? start.o : path.back();
        const double zv = vertex_z_mm(p, b);
        const double t = std::max(0.0, (zv - last.z) / r.ray.d.z);
        out.points.push_back({last.z + t * r.ray.d.z, last.y + t * r.ray.d.y});
    }
    return out;
}

double nice_length(double max_mm) {
    // largest 1, 2 or 5 x 10^k not above max_mm
    const double decade = std::pow(10.0, std::floor(std::log10(max_mm)));
    for (double m : {5.0, 2.0, 1.0})
        if (m * decade <= max_mm) return m * decade;
    return decade;
}

}  // namespace

tl::expected<LensLayout, std::string> layout_lens(const Prescription& p,
                                                  const DiagramOptions& options) {
    const std::string where = p.path.empty() ? std::string("lens") : p.path;
    if (p.surfaces.empty()) return tl::unexpected(fmt::format("{}: lens has no surfaces", where));
    if (options.rays_per_fan < 1)
        return tl::unexpected(
            fmt::format("rays per fan must be >= 1 (got {})", options.rays_per_fan));
    if (!(options.off_axis_field_fraction > 0.0 && options.off_axis_field_fraction <= 1.0))
        return tl::unexpected(fmt::format("off-axis field fraction must be in (0, 1] (got {})",
                                          options.off_axis_field_fraction));
    if (options.focus_m && !(std::isfinite(*options.focus_m) && *options.focus_m > 0.0))
        return tl::unexpected(
            fmt::format("focus distance must be > 0 m (got {})", *options.focus_m));

    LensLayout L;
    L.name = p.name;
    L.surface_count = p.surfaces.size();
    L.focus_m = options.focus_m;
    L.elements = element_outlines(p);

    // --- paraxial data: EFL, f-number, pupils, sensor plane -----------------------------------
    // paraxial errors name no file: say which lens they are about
    auto about_lens = [&](const std::string& message) {
        return message.rfind(where, 0) == 0 ? message : fmt::format("{}: {}", where, message);
    };
    const auto g = analyze(p);
    if (!g) return tl::unexpected(about_lens(g.error()));
    L.efl_mm = g->efl_mm;
    L.f_number = g->f_number;
    std::optional<double> object_z_mm;
    if (options.focus_m) {
        const auto f = focus(*g, *options.focus_m);
        if (!f) return tl::unexpected(about_lens(f.error()));
        L.sensor_z_mm = f->sensor_z_mm;
        object_z_mm = f->object_z_mm;
    } else if (p.surfaces.back().thickness_mm == 0.0) {
        L.sensor_z_mm = g->rear_focal_z_mm;  // focused at infinity: the paraxial focal plane
    } else {
        L.sensor_z_mm = g->total_track_mm;  // the file places the sensor
    }
    if (!std::isfinite(L.sensor_z_mm) || L.sensor_z_mm <= g->last_vertex_z_mm)
        return tl::unexpected(
            fmt::format("{}: the image plane (z = {:.3f} mm) does not lie behind the last surface "
                        "(z = {:.3f} mm)",
                        where, L.sensor_z_mm, g->last_vertex_z_mm));
    // aiming hints only; an entrance pupil at infinity (telecentric) gives none
    const bool pupil_finite =
        std::isfinite(g->entrance_pupil_z_mm) && std::isfinite(g->entrance_pupil_radius_mm);
    const double ep_z_mm = pupil_finite ? g->entrance_pupil_z_mm : 0.0;
    const double ep_radius_mm = pupil_finite ? g->entrance_pupil_radius_mm : 0.0;

    // --- diaphragm ----------------------------------------------------------------------------
    const auto diaphragm = diaphragm_index(p);
    L.diaphragm = diaphragm.value_or(g->stop_index);
    L.diaphragm_z_mm = vertex_z_mm(p, L.diaphragm);
    L.diaphragm_semi_aperture_mm = semi_aperture_mm(p.surfaces[L.diaphragm]);
    {
        double neighbour_mm = 0.0;
        if (L.diaphragm > 0)
            neighbour_mm = std::max(neighbour_mm, semi_aperture_mm(p.surfaces[L.diaphragm - 1]));
        if (L.diaphragm + 1 < p.surfaces.size())
            neighbour_mm = std::max(neighbour_mm, semi_aperture_mm(p.surfaces[L.diaphragm + 1]));
        L.diaphragm_bar_outer_mm =
            std::max(1.25 * L.diaphragm_semi_aperture_mm, 1.08 * neighbour_mm);
    }
    L.aperture_stop = g->stop_index;
    // rays are aimed across the diaphragm, as a designer's layout does: chief rays through its
    // centre. (Every ray that passes crosses it inside its opening, so the fans still show all
    // the vignetting, also when another surface limits the axial beam.)
    const size_t aim_surface = L.diaphragm;

    // --- the drawing's z range and the plane rays start from ---------------------------------
    double max_semi_mm = 0.0, z_front_mm = 0.0;
    for (size_t i = 0; i < p.surfaces.size(); ++i) {
        const double a = semi_aperture_mm(p.surfaces[i]);
        max_semi_mm = std::max(max_semi_mm, a);
        z_front_mm = std::min(z_front_mm, profile_z_mm(p, i, a));  // a concave front dips < 0
    }
    const double lead_mm = std::max(0.15 * (L.sensor_z_mm - z_front_mm), 0.5 * max_semi_mm);
    const double z_start_mm = z_front_mm - lead_mm;

    const TraceLens<double> lens = make_trace_lens<double>(p);
    Aimer aim;
    aim.lens_to_stop = lens;
    aim.lens_to_stop.surfaces.resize(aim_surface + 1);
    for (auto& s : aim.lens_to_stop.surfaces)
        s.semi_aperture_sq_mm2 = std::numeric_limits<double>::max();
    aim.z_start_mm = z_start_mm;
    const double stop_semi_mm = semi_aperture_mm(p.surfaces[aim_surface]);
    const double stop_z_mm = vertex_z_mm(p, aim_surface);
    auto set_range = [&](double field_deg) {
        aim.u_range_mm =
            4.0 * max_semi_mm + 1.5 * stop_z_mm * std::tan(std::min(field_deg, 85.0) * kDegree);
    };

    // --- half field: the largest angle whose chief ray (diaphragm centre) passes -----------
    // (always found at infinity: the lens's own field, whatever the focus)
    auto chief_passes = [&](double field_deg, double* y_sensor_mm) {
        set_range(field_deg);
        const FieldSource src = field_source(field_deg, std::nullopt, ep_z_mm);
        const auto u = aim_at(aim, src, 0.0, paraxial_u_hint_mm(src, ep_z_mm, 0.0, 0.0));
        if (!u) return false;
        const auto r = trace_diagram_ray(lens, p, source_ray(src, *u, z_start_mm), L.sensor_z_mm);
        if (!r.passed()) return false;
        if (y_sensor_mm) *y_sensor_mm = r.points.back().y_mm;
        return true;
    };
    if (!chief_passes(0.0, nullptr))
        return tl::unexpected(fmt::format("{}: the axial ray does not pass the lens", where));
    {
        constexpr double kStepDeg = 0.5, kMaxDeg = 89.5;
        double pass_deg = 0.0, fail_deg = kMaxDeg;
        for (double a = kStepDeg; a <= kMaxDeg; a += kStepDeg) {
            if (!chief_passes(a, nullptr)) {
                fail_deg = a;
                break;
            }
            pass_deg = a;
        }
        for (int it = 0; it < 30 && fail_deg > pass_deg; ++it) {
            const double mid = 0.5 * (pass_deg + fail_deg);
            (chief_passes(mid, nullptr) ? pass_deg : fail_deg) = mid;
        }
        L.half_field_deg = pass_deg;
        double y_mm = 0.0;
        chief_passes(pass_deg, &y_mm);
        L.image_circle_radius_mm = std::abs(y_mm);
    }

    // --- the fans -----------------------------------------------------------------------------
    const int n = options.rays_per_fan;
    for (double field_deg : {0.0, options.off_axis_field_fraction * L.half_field_deg}) {
        RayFan fan;
        fan.field_deg = field_deg;
        const FieldSource src = field_source(field_deg, object_z_mm, ep_z_mm);
        if (object_z_mm) fan.object_height_mm = src.p_object.y;
        set_range(field_deg);
        // pupil coordinates in [-1, 1]; the edge rays are aimed a hair inside the opening
        std::vector<double> pcs(static_cast<size_t>(n), 0.0);
        for (int k = 0; k < n && n > 1; ++k) pcs[k] = -1.0 + 2.0 * k / (n - 1);
        // aim from the centre outward, each ray starting from its inner neighbour's solution
        std::vector<size_t> order(pcs.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = k;
        std::stable_sort(order.begin(), order.end(),
                         [&](size_t a, size_t b) { return std::abs(pcs[a]) < std::abs(pcs[b]); });
        std::vector<std::optional<double>> us(pcs.size());
        auto inner_neighbour = [&](size_t k, size_t step) -> std::optional<size_t> {
            // the index `step` places from k toward the centre, if it exists and is aimed
            const double centre = 0.5 * (static_cast<double>(pcs.size()) - 1.0);
            const double kd = static_cast<double>(k);
            if (kd == centre || static_cast<double>(step) > std::abs(kd - centre) + 0.5)
                return std::nullopt;
            const size_t j = kd < centre ? k + step : k - step;
            return us[j] ? std::optional<size_t>(j) : std::nullopt;
        };
        for (size_t k : order) {
            const double h_mm = pcs[k] * stop_semi_mm * (1.0 - 1e-9);
            const auto j = inner_neighbour(k, 1);
            const double hint_mm =
                j ? *us[*j] : paraxial_u_hint_mm(src, ep_z_mm, pcs[k], ep_radius_mm);
            us[k] = aim_at(aim, src, h_mm, hint_mm);
        }
        // A ray no real ray path can aim (it would miss a surface's sphere on the way, even
        // with the apertures opened) is aimed by extrapolating its two inner neighbours' aims
        // linearly; the real lens then blocks or passes it like any other ray.
        std::vector<bool> aimed(pcs.size());
        for (size_t k = 0; k < pcs.size(); ++k) aimed[k] = us[k].has_value();
        for (size_t k : order) {
            if (us[k]) continue;
            const auto j1 = inner_neighbour(k, 1), j2 = inner_neighbour(k, 2);
            if (!j1 || !j2)
                return tl::unexpected(fmt::format(
                    "{}: cannot aim the {:.2f} deg ray at height {:.3f} mm of the diaphragm "
                    "(surface {})",
                    where, field_deg, pcs[k] * stop_semi_mm, aim_surface));
            const double slope = (*us[*j1] - *us[*j2]) / (pcs[*j1] - pcs[*j2]);
            us[k] = *us[*j1] + slope * (pcs[k] - pcs[*j1]);
        }
        for (size_t k = 0; k < pcs.size(); ++k) {
            DiagramRay ray =
                trace_diagram_ray(lens, p, source_ray(src, *us[k], z_start_mm), L.sensor_z_mm);
            ray.pupil_coordinate = pcs[k];
            ray.aimed = aimed[k];
            fan.rays.push_back(std::move(ray));
        }
        L.fans.push_back(std::move(fan));
    }

    // --- bounding box -------------------------------------------------------------------------
    double z0 = z_start_mm, z1 = L.sensor_z_mm;
    double y0 = -std::max(L.image_circle_radius_mm, L.diaphragm_bar_outer_mm);
    double y1 = -y0;
    auto grow = [&](const SectionPoint& q) {
        z0 = std::min(z0, q.z_mm), z1 = std::max(z1, q.z_mm);
        y0 = std::min(y0, q.y_mm), y1 = std::max(y1, q.y_mm);
    };
    for (const auto& e : L.elements)
        for (const auto& q : e.outline) grow(q);
    for (const auto& fan : L.fans)
        for (const auto& r : fan.rays)
            for (const auto& q : r.points) grow(q);
    const double pad_mm = 0.02 * (z1 - z0);
    L.z_min_mm = z0 - pad_mm;
    L.z_max_mm = z1 + pad_mm;
    L.y_min_mm = y0 - pad_mm;
    L.y_max_mm = y1 + pad_mm;
    return L;
}

SvgFrame svg_frame(const LensLayout& layout, double width_px) {
    constexpr double kMarginX = 40.0, kTop = 92.0, kBottom = 100.0;
    SvgFrame f;
    f.width_px = width_px;
    const double span_z = std::max(layout.z_max_mm - layout.z_min_mm, 1e-6);
    f.px_per_mm = (width_px - 2.0 * kMarginX) / span_z;
    f.x0_px = kMarginX - layout.z_min_mm * f.px_per_mm;
    f.y0_px = kTop + layout.y_max_mm * f.px_per_mm;
    f.height_px = kTop + (layout.y_max_mm - layout.y_min_mm) * f.px_per_mm + kBottom;
    return f;
}

namespace {

using image::xml_escape;

template <class... Args>
void append(std::string& s, fmt::format_string<Args...> format, Args&&... args) {
    fmt::format_to(std::back_inserter(s), format, std::forward<Args>(args)...);
}

constexpr const char* kFanColours[] = {"#1f5fbf", "#d03a1a", "#1a9a3a", "#8a2fb0"};

}  // namespace

std::string render_svg(const LensLayout& L, const SvgFrame& f) {
    auto X = [&](double z_mm) { return f.x0_px + z_mm * f.px_per_mm; };
    auto Y = [&](double y_mm) { return f.y0_px - y_mm * f.px_per_mm; };
    std::string s;

    append(s,
           "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" "
           "viewBox=\"0 0 {0:.0f} {1:.0f}\">\n",
           f.width_px, f.height_px);
    append(s, "<title>{}</title>\n", xml_escape(L.name.empty() ? "lens" : L.name));
    append(s,
           "<style>\n"
           "  text {{ font-family: Helvetica, Arial, sans-serif; fill: #222; }}\n"
           "  .title {{ font-size: 20px; font-weight: bold; }}\n"
           "  .subtitle {{ font-size: 13px; fill: #555; }}\n"
           "  .label {{ font-size: 13px; }}\n"
           "  .axis {{ stroke: #666; stroke-width: 0.8; stroke-dasharray: 12 4 2 4; }}\n"
           "  .element, .swatch {{ fill: #cfe5f5; fill-opacity: 0.75; stroke: #16324f; "
           "stroke-width: 1.2; "
           "stroke-linejoin: round; }}\n"
           "  .stop {{ stroke: #111; stroke-width: 3.5; stroke-linecap: butt; }}\n"
           "  .sensor {{ stroke: #111; stroke-width: 3; }}\n"
           "  .ray {{ fill: none; stroke-width: 0.9; stroke-linejoin: round; }}\n"
           "  .ray.blocked {{ stroke-opacity: 0.55; stroke-dasharray: 4 2; }}\n"
           "  .mark {{ fill: none; stroke-width: 1.6; }}\n"
           "  .scalebar {{ stroke: #222; stroke-width: 2; fill: none; }}\n");
    for (size_t k = 0; k < L.fans.size(); ++k)
        append(s, "  .fan{0} {{ stroke: {1}; }}\n", k, kFanColours[k % std::size(kFanColours)]);
    append(s, "</style>\n");
    append(s, "<rect x=\"0\" y=\"0\" width=\"{:.0f}\" height=\"{:.0f}\" fill=\"white\"/>\n",
           f.width_px, f.height_px);

    // --- title -----------------------------------------------------------------------------
    const std::string focus =
        L.focus_m ? fmt::format("focus {:.3g} m", *L.focus_m) : std::string("focus \u221e");
    append(s,
           "<text class=\"title\" x=\"40\" y=\"30\">{} \u2014 EFL {:.2f} mm, f/{:.2f}, {}</text>\n",
           xml_escape(L.name.empty() ? "lens" : L.name), L.efl_mm, L.f_number, focus);
    append(
        s,
        "<text class=\"subtitle\" x=\"40\" y=\"52\">{} surfaces, {} elements; sensor at z "
        "= {:.2f} mm; image circle \u2300 {:.1f} mm (chief ray cut off at {:.1f}\u00b0)</text>\n",
        L.surface_count, L.elements.size(), L.sensor_z_mm, 2.0 * L.image_circle_radius_mm,
        L.half_field_deg);
    std::string sub =
        fmt::format("rays traced exactly, aimed across the diaphragm (surface {})", L.diaphragm);
    if (L.aperture_stop != L.diaphragm)
        sub += fmt::format("; the paraxial aperture stop is surface {}", L.aperture_stop);
    append(s, "<text class=\"subtitle\" x=\"40\" y=\"70\">{}</text>\n", sub);

    // --- optical axis ----------------------------------------------------------------------
    append(s, "<line class=\"axis\" x1=\"{:.2f}\" y1=\"{:.2f}\" x2=\"{:.2f}\" y2=\"{:.2f}\"/>\n",
           X(L.z_min_mm) - 10.0, Y(0.0), X(L.z_max_mm) + 10.0, Y(0.0));

    // --- elements --------------------------------------------------------------------------
    append(s, "<g id=\"elements\">\n");
    for (const auto& e : L.elements) {
        append(s, "<path class=\"element\" data-surface=\"{}\" data-nd=\"{}\" d=\"",
               e.front_surface, e.n_d);
        for (size_t k = 0; k < e.outline.size(); ++k)
            append(s, "{}{:.2f},{:.2f}", k == 0 ? "M" : " L", X(e.outline[k].z_mm),
                   Y(e.outline[k].y_mm));
        append(s, " Z\"/>\n");
    }
    append(s, "</g>\n");

    // --- diaphragm and sensor --------------------------------------------------------------
    append(s, "<g id=\"stop\">\n");
    for (double sign : {1.0, -1.0})
        append(
            s,
            "<line class=\"stop\" x1=\"{0:.2f}\" y1=\"{1:.2f}\" x2=\"{0:.2f}\" y2=\"{2:.2f}\"/>\n",
            X(L.diaphragm_z_mm), Y(sign * L.diaphragm_semi_aperture_mm),
            Y(sign * L.diaphragm_bar_outer_mm));
    append(s, "</g>\n");
    append(s,
           "<line id=\"sensor\" class=\"sensor\" x1=\"{0:.2f}\" y1=\"{1:.2f}\" x2=\"{0:.2f}\" "
           "y2=\"{2:.2f}\"/>\n",
           X(L.sensor_z_mm), Y(L.image_circle_radius_mm), Y(-L.image_circle_radius_mm));

    // --- rays ------------------------------------------------------------------------------
    append(s, "<g id=\"rays\">\n");
    for (size_t k = 0; k < L.fans.size(); ++k) {
        for (const auto& r : L.fans[k].rays) {
            append(s, "<polyline class=\"ray fan{}{}\" data-blocked-at=\"{}\" points=\"", k,
                   r.passed() ? "" : " blocked", r.blocked_at);
            for (size_t i = 0; i < r.points.size(); ++i)
                append(s, "{}{:.2f},{:.2f}", i == 0 ? "" : " ", X(r.points[i].z_mm),
                       Y(r.points[i].y_mm));
            append(s, "\"/>\n");
        }
    }
    for (size_t k = 0; k < L.fans.size(); ++k) {
        for (const auto& r : L.fans[k].rays) {
            if (r.passed() || r.points.empty()) continue;
            const double x = X(r.points.back().z_mm), y = Y(r.points.back().y_mm);
            constexpr double m = 4.0;
            append(s,
                   "<path class=\"mark fan{}\" d=\"M{:.2f},{:.2f} L{:.2f},{:.2f} M{:.2f},{:.2f} "
                   "L{:.2f},{:.2f}\"/>\n",
                   k, x - m, y - m, x + m, y + m, x - m, y + m, x + m, y - m);
        }
    }
    append(s, "</g>\n");

    // --- legend and scale bar --------------------------------------------------------------
    // text widths are estimated (13 px sans-serif: about 7 px a character)
    auto text_px = [](std::string_view t) {
        size_t chars = 0;
        for (char c : t) chars += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
        return 7.0 * static_cast<double>(chars);
    };
    const double row1 = f.height_px - 62.0, row2 = row1 + 26.0;
    append(s, "<g id=\"legend\">\n");
    double lx = 40.0;
    auto label = [&](double y, const std::string& text) {
        append(s, "<text class=\"label\" x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n", lx, y + 4.5,
               xml_escape(text));
        lx += text_px(text) + 30.0;
    };
    const std::string from =
        L.focus_m ? fmt::format("from {:.3g} m", *L.focus_m) : std::string("from infinity");
    for (size_t k = 0; k < L.fans.size(); ++k) {
        const auto& fan = L.fans[k];
        size_t blocked = 0;
        for (const auto& r : fan.rays) blocked += r.passed() ? 0 : 1;
        const std::string what = fan.field_deg == 0.0
                                     ? fmt::format("on axis {}", from)
                                     : fmt::format("{:.1f}\u00b0 off axis {}", fan.field_deg, from);
        append(s,
               "<line class=\"ray fan{0}\" x1=\"{1:.1f}\" y1=\"{2:.1f}\" x2=\"{3:.1f}\" "
               "y2=\"{2:.1f}\" style=\"stroke-width: 2.5\"/>\n",
               k, lx, row1, lx + 28.0);
        lx += 36.0;
        label(row1, fmt::format("{}: {} rays, {} blocked", what, fan.rays.size(), blocked));
    }
    {
        constexpr double m = 4.0;
        const double cx = lx + 6.0;
        append(s,
               "<path class=\"mark\" style=\"stroke: #444\" d=\"M{:.1f},{:.1f} L{:.1f},{:.1f} "
               "M{:.1f},{:.1f} L{:.1f},{:.1f}\"/>\n",
               cx - m, row1 - m, cx + m, row1 + m, cx - m, row1 + m, cx + m, row1 - m);
        lx += 22.0;
        label(row1, "blocked ray, where it stops");
    }
    lx = 40.0;
    append(s,
           "<line class=\"stop\" x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\"/>\n",
           lx + 6.0, row2 - 8.0, row2 + 8.0);
    lx += 22.0;
    label(row2, fmt::format("aperture stop (diaphragm, \u2300 {:.2f} mm)",
                            2.0 * L.diaphragm_semi_aperture_mm));
    append(s,
           "<line class=\"sensor\" x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\"/>\n",
           lx + 6.0, row2 - 8.0, row2 + 8.0);
    lx += 22.0;
    label(row2, "sensor plane (as tall as the image circle)");
    append(s,
           "<path class=\"swatch\" d=\"M{0:.1f},{1:.1f} L{2:.1f},{1:.1f} L{2:.1f},{3:.1f} "
           "L{0:.1f},{3:.1f} Z\"/>\n",
           lx, row2 - 8.0, lx + 16.0, row2 + 8.0);
    lx += 26.0;
    label(row2, "glass element");
    append(s, "</g>\n");

    const double drawn_mm = (f.width_px - 80.0) / f.px_per_mm;
    const double bar_mm = nice_length(0.2 * drawn_mm);
    const double bar_px = bar_mm * f.px_per_mm;
    const double bx = f.width_px - 40.0 - bar_px, by = row2 + 4.0;
    append(s, "<g id=\"scalebar\">\n");
    append(s,
           "<path class=\"scalebar\" d=\"M{0:.2f},{1:.1f} L{0:.2f},{2:.1f} L{3:.2f},{2:.1f} "
           "L{3:.2f},{1:.1f}\"/>\n",
           bx, by - 7.0, by, bx + bar_px);
    append(s,
           "<text class=\"label\" x=\"{:.2f}\" y=\"{:.1f}\" text-anchor=\"end\">{:g} mm</text>\n",
           bx - 8.0, by, bar_mm);
    append(s, "</g>\n");
    append(s, "</svg>\n");
    return s;
}

tl::expected<std::string, std::string> lens_diagram_svg(const Prescription& p,
                                                        const DiagramOptions& options) {
    auto layout = layout_lens(p, options);
    if (!layout) return tl::unexpected(layout.error());
    return render_svg(*layout, svg_frame(*layout, options.width_px));
}

}  // namespace lensbake::optics
