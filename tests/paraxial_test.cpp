// Tests of common/optics/paraxial: hand-derived answers for simple lenses, and a cross-check of
// the pairwise Gaussian reduction against an independent ray-transfer (ABCD) matrix
// implementation, written here, over the five shipped designs (data: shared/LENSES.md).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "common/optics/prescription.h"

namespace {

using namespace lensbake::optics;

// One table row of LENSES.md: radius, thickness to the next vertex, n_d behind (0 = the
// diaphragm), aperture diameter.
struct Row {
    double radius_mm, thickness_mm, n_d, aperture_mm;
};

Prescription make_lens(const std::vector<Row>& rows, double scale = 1.0, double nominal = 0.0) {
    Prescription p;
    p.nominal_focal_length_mm = nominal;
    for (const Row& r : rows) {
        Surface s;
        s.radius_mm = r.radius_mm * scale;
        s.thickness_mm = r.thickness_mm * scale;
        s.aperture_diameter_mm = r.aperture_mm * scale;
        if (r.n_d == 0.0) {
            s.is_stop = true;
            s.n_d = 1.0;
            s.radius_mm = 0.0;
        } else {
            s.n_d = r.n_d;
        }
        p.surfaces.push_back(s);
    }
    return p;
}

const std::vector<Row> kDoubleGauss50 = {
    {29.475, 3.76, 1.67, 25.2}, {84.83, 0.12, 1, 25.2},    {19.275, 4.025, 1.67, 23},
    {40.77, 3.275, 1.699, 23},  {12.75, 5.705, 1, 18},     {0, 4.5, 0, 17.1},
    {-14.495, 1.18, 1.603, 17}, {40.77, 6.065, 1.658, 20}, {-20.385, 0.19, 1, 20},
    {437.065, 3.22, 1.717, 20}, {-39.73, 0, 1, 20},
};
const std::vector<Row> kWide22 = {
    {35.98738, 1.21638, 1.54, 23.716},   {11.69718, 9.9957, 1, 17.996},
    {13.08714, 5.12622, 1.772, 12.364},  {-22.63294, 1.76924, 1.617, 9.812},
    {71.05802, 0.8184, 1, 9.152},        {0, 2.27766, 0, 8.756},
    {-9.58584, 2.43254, 1.617, 8.184},   {-11.28864, 0.11506, 1, 9.152},
    {-166.7765, 3.09606, 1.713, 10.648}, {-7.5911, 1.32682, 1.805, 11.44},
    {-16.7662, 3.98068, 1, 12.276},      {-7.70286, 1.21638, 1.617, 13.42},
    {-11.97328, 0, 1, 17.996},
};
const std::vector<Row> kTele250 = {
    {54.6275, 12.52, 1.529, 47.5}, {-86.365, 3.755, 1.599, 44.5}, {271.7625, 2.8175, 1, 41.5},
    {0, 67.4125, 0, 40.5},         {-32.13, 3.755, 1.613, 31.5},  {49.5325, 12.52, 1.603, 33.5},
    {-50.945, 0, 1, 37},
};
const std::vector<Row> kFisheye10 = {
    {30.2249, 0.8335, 1.62, 30.34}, {11.3931, 7.4136, 1, 20.68},    {75.2019, 1.0654, 1.639, 17.8},
    {8.3349, 11.1549, 1, 13.42},    {9.5882, 2.0054, 1.654, 9.02},  {43.8677, 5.3895, 1, 8.14},
    {0, 1.4163, 0, 6.08},           {29.4541, 2.1934, 1.517, 5.96}, {-5.2265, 0.9714, 1.805, 5.84},
    {-14.2884, 0.0627, 1, 5.96},    {-22.3726, 0.94, 1.673, 5.96},  {-15.0404, 0, 1, 6.52},
};

struct ShippedLens {
    const char* name;  // lenses/<name>.lens
    const std::vector<Row>* rows;
    double scale;  // the 100 mm double Gauss is the 50 mm one with every length doubled
    double nominal_efl_mm;
};

const ShippedLens kShipped[] = {
    {"double-gauss-50mm", &kDoubleGauss50, 1.0, 50.0},
    {"double-gauss-100mm", &kDoubleGauss50, 2.0, 100.0},
    {"wide-angle-22mm", &kWide22, 1.0, 22.0},
    {"telephoto-250mm", &kTele250, 1.0, 250.0},
    {"fisheye-10mm", &kFisheye10, 1.0, 10.0},
};

Prescription shipped(const ShippedLens& l) {
    return make_lens(*l.rows, l.scale, l.nominal_efl_mm);
}

// |a - b| within 1e-9 of the larger magnitude (floor 1 mm, so values near 0 get 1e-9 mm).
bool close_rel(double a, double b, double rel = 1e-9) {
    return std::abs(a - b) <= rel * std::max({std::abs(a), std::abs(b), 1.0});
}

// --- independent ABCD implementation ----------------------------------------------------------
// State (y, w) with w = n u, the reduced angle. Refraction at a surface of power
// phi = (n' - n) / R: y unchanged, n'u' = nu - y phi, so R = [[1, 0], [-phi, 1]]. Translation by
// t in index n: y' = y + u t = y + (t / n) w, so T = [[1, t/n], [0, 1]]. Both have det 1.
struct Mat2 {
    double a = 1, b = 0, c = 0, d = 1;
};
Mat2 mul(const Mat2& l, const Mat2& r) {  // l * r: r applies first
    return {l.a * r.a + l.b * r.c, l.a * r.b + l.b * r.d, l.c * r.a + l.d * r.c,
            l.c * r.b + l.d * r.d};
}
double n_before_row(const Prescription& p, size_t i) {
    return i == 0 ? 1.0 : p.surfaces[i - 1].n_d;
}
Mat2 refraction(const Prescription& p, size_t i) {
    const Surface& s = p.surfaces[i];
    const double phi = s.radius_mm == 0.0 ? 0.0 : (s.n_d - n_before_row(p, i)) / s.radius_mm;
    return {1, 0, -phi, 1};
}
Mat2 translation_after(const Prescription& p, size_t i) {
    return {1, p.surfaces[i].thickness_mm / p.surfaces[i].n_d, 0, 1};
}

struct AbcdResult {
    double efl, bfd, ffd, front_principal_z, rear_principal_z, front_focal_z, rear_focal_z;
    size_t stop;
    double ep_z, ep_radius, xp_z, xp_radius;
    std::vector<double> ratios;  // |y| / a for y = 1, u = 0 at the first vertex
};

// Cardinal points, stop and pupils of a lens with air in front and behind, from matrices only.
AbcdResult abcd_analyze(const Prescription& p) {
    const size_t n = p.surfaces.size();
    double z_last = 0.0;
    for (size_t i = 0; i + 1 < n; ++i) z_last += p.surfaces[i].thickness_mm;
    const double n_img = p.surfaces.back().n_d;

    // system matrix, just in front of the first vertex to just behind the last one
    Mat2 m;
    for (size_t i = 0; i < n; ++i) {
        if (i > 0) m = mul(translation_after(p, i - 1), m);
        m = mul(refraction(p, i), m);
    }
    AbcdResult r{};
    // input (y, 0): output (A y, C y); the ray crosses the axis -y'/u' = -n' A / C behind
    r.efl = -1.0 / m.c;
    r.bfd = -n_img * m.a / m.c;
    r.rear_focal_z = z_last + r.bfd;
    r.rear_principal_z = r.rear_focal_z - n_img * r.efl;
    // output parallel (C y + D w = 0): w = -C y / D, the input crossed the axis at z = D / C
    r.front_focal_z = m.d / m.c;
    r.ffd = -r.front_focal_z;
    r.front_principal_z = r.front_focal_z + r.efl;

    // marginal ray from infinity: heights at each vertex
    double y = 1.0, w = 0.0;
    for (size_t i = 0; i < n; ++i) {
        if (i > 0) {
            const Mat2 t = translation_after(p, i - 1);
            y = t.a * y + t.b * w;
        }
        const Mat2 rf = refraction(p, i);
        w = rf.c * y + rf.d * w;
        r.ratios.push_back(std::abs(y) / (0.5 * p.surfaces[i].aperture_diameter_mm));
    }
    r.stop =
        static_cast<size_t>(std::max_element(r.ratios.begin(), r.ratios.end()) - r.ratios.begin());
    const size_t s = r.stop;
    double z_stop = 0.0;
    for (size_t i = 0; i < s; ++i) z_stop += p.surfaces[i].thickness_mm;
    const double a_stop = 0.5 * p.surfaces[s].aperture_diameter_mm;

    // entrance pupil: from the first vertex to the stop plane M_f; prepend air T(L), L = -z_ep;
    // imaging needs B = a L + b = 0, so z_ep = b / a, with magnification a (pupil -> stop)
    Mat2 mf;
    for (size_t i = 0; i < s; ++i) mf = mul(translation_after(p, i), mul(refraction(p, i), mf));
    r.ep_z = mf.b / mf.a;
    r.ep_radius = a_stop / std::abs(mf.a);

    // exit pupil: from the stop plane to behind the last vertex M_r, then T(L / n'): imaging needs
    // b + L d / n' = 0, magnification a + L c / n' = det / d
    Mat2 mr;
    for (size_t i = s + 1; i < n; ++i)
        mr = mul(refraction(p, i), mul(translation_after(p, i - 1), mr));
    const double l = -n_img * mr.b / mr.d;
    r.xp_z = z_last + l;
    r.xp_radius = a_stop * std::abs((mr.a * mr.d - mr.b * mr.c) / mr.d);
    return r;
}

bool all_finite(const GaussianOptics& g) {
    for (double v :
         {g.efl_mm, g.bfd_mm, g.ffd_mm, g.front_principal_z_mm, g.rear_principal_z_mm,
          g.front_focal_z_mm, g.rear_focal_z_mm, g.entrance_pupil_z_mm, g.entrance_pupil_radius_mm,
          g.exit_pupil_z_mm, g.exit_pupil_radius_mm, g.f_number, g.total_track_mm})
        if (!std::isfinite(v)) return false;
    return true;
}

bool contains(const std::string& s, const std::string& what) {
    return s.find(what) != std::string::npos;
}

// A thick singlet (R1, d, n) -> (R2) with a diaphragm `stop_gap` in front of it.
Prescription singlet(double r1, double r2, double d, double n, double stop_gap = 5.0) {
    return make_lens({{0, stop_gap, 0, 10}, {r1, d, n, 30}, {r2, 0, 1, 30}});
}

}  // namespace

TEST_CASE("paraxial: single refracting surface", "[optics][paraxial]") {
    // Diaphragm at z = 0, then one surface R = 50 into glass n' = 1.5 at z = 10.
    // Power phi = (n' - n) / R = 0.5 / 50 = 0.01/mm, f_E = 1 / phi = 100 mm = R / (n' - n).
    // Principal planes both at the vertex (z = 10). Front focal distance from the vertex
    // -n f_E = -100 -> F at z = -90 (ffd = 90 from the first vertex, the diaphragm); rear focal
    // distance n' f_E = 150 -> F' at z = 160, bfd = 150.
    const Prescription p = make_lens({{0, 10, 0, 10}, {50, 0, 1.5, 20}});
    auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->efl_mm == Approx(100.0).epsilon(1e-12));
    CHECK(g->front_principal_z_mm == Approx(10.0).epsilon(1e-12));
    CHECK(g->rear_principal_z_mm == Approx(10.0).epsilon(1e-12));
    CHECK(g->front_focal_z_mm == Approx(-90.0).epsilon(1e-12));
    CHECK(g->ffd_mm == Approx(90.0).epsilon(1e-12));
    CHECK(g->rear_focal_z_mm == Approx(160.0).epsilon(1e-12));
    CHECK(g->bfd_mm == Approx(150.0).epsilon(1e-12));
    CHECK(g->n_image == 1.5);
    // y = 1 everywhere in front of the surface: |y|/a = 1/5 at the diaphragm, 1/10 at the surface
    CHECK(g->stop_index == 0);
    CHECK(g->stop_is_diaphragm());
    // entrance pupil: nothing in front of the stop, so the stop itself
    CHECK(g->entrance_pupil_z_mm == Approx(0.0).margin(1e-12));
    CHECK(g->entrance_pupil_radius_mm == Approx(5.0).epsilon(1e-12));
    CHECK(g->f_number == Approx(10.0).epsilon(1e-12));
    // exit pupil: the stop 10 mm in front of the surface, s = -10: n'/s' = phi + n/s = -0.09,
    // s' = -50/3 (virtual, in front), m = n s' / (n' s) = 10/9
    CHECK(g->exit_pupil_z_mm == Approx(10.0 - 50.0 / 3.0).epsilon(1e-12));
    CHECK(g->exit_pupil_radius_mm == Approx(5.0 * 10.0 / 9.0).epsilon(1e-12));
    CHECK(g->total_track_mm == Approx(10.0).epsilon(1e-12));  // last thickness 0: last vertex
    // glass behind the lens: focusing (air on both sides) is refused
    auto f = focus(*g, 2.0);
    REQUIRE_FALSE(f);
    CHECK(contains(f.error(), "air"));
}

TEST_CASE("paraxial: thick biconvex singlet matches the thick-lens formulas",
          "[optics][paraxial]") {
    const double n = 1.5, d = 10.0;
    const double r1 = GENERATE(50.0, 80.0, 30.0);
    const double r2 = GENERATE(-50.0, -120.0, -40.0);
    const double gap = 5.0;  // diaphragm at z = 0, lens vertices at 5 and 15
    const Prescription p = singlet(r1, r2, d, n, gap);
    // 1/f = (n-1)(1/R1 - 1/R2 + (n-1) d / (n R1 R2)); h (from vertex 1 to P) = -f(n-1)d/(n R2),
    // h' (from vertex 2 to P') = -f(n-1)d/(n R1)
    const double f = 1.0 / ((n - 1) * (1 / r1 - 1 / r2 + (n - 1) * d / (n * r1 * r2)));
    const double h = -f * (n - 1) * d / (n * r2);
    const double h_prime = -f * (n - 1) * d / (n * r1);
    auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->efl_mm == Approx(f).epsilon(1e-12));
    CHECK(g->front_principal_z_mm == Approx(gap + h).epsilon(1e-12));
    CHECK(g->rear_principal_z_mm == Approx(gap + d + h_prime).epsilon(1e-12));
    CHECK(g->bfd_mm == Approx(f + h_prime).epsilon(1e-12));
    CHECK(g->ffd_mm == Approx(f - h - gap).epsilon(1e-12));
    CHECK(g->rear_focal_z_mm == Approx(gap + d + h_prime + f).epsilon(1e-12));
    CHECK(g->front_focal_z_mm == Approx(gap + h - f).epsilon(1e-12));
}

TEST_CASE("paraxial: plano-convex lens (a zero-power member in the reduction)",
          "[optics][paraxial]") {
    // R1 = 50, R2 = plane, d = 10, n = 1.5: f = R1 / (n-1) = 100, h = 0 (R2 infinite),
    // h' = -f (n-1) d / (n R1) = -20/3
    const Prescription p = singlet(50.0, 0.0, 10.0, 1.5, 5.0);
    auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->efl_mm == Approx(100.0).epsilon(1e-12));
    CHECK(g->front_principal_z_mm == Approx(5.0).epsilon(1e-12));
    CHECK(g->rear_principal_z_mm == Approx(15.0 - 20.0 / 3.0).epsilon(1e-12));
    CHECK(g->bfd_mm == Approx(100.0 - 20.0 / 3.0).epsilon(1e-12));
}

TEST_CASE("paraxial: a plane-parallel plate is afocal, a pure reduced translation",
          "[optics][paraxial]") {
    const double t = 10.0, n = 1.5;
    const Prescription plate = make_lens({{0, 5, 0, 10}, {0, t, n, 20}, {0, 0, 1, 20}});
    auto g = analyze(plate);
    REQUIRE_FALSE(g);
    CHECK(contains(g.error(), "afocal"));
    // the plate's group: power 0, P at its front face, P' = P + t (1 - 1/n)
    auto group = reduce(plate, 1, 3);
    REQUIRE(group);
    CHECK(group->power_per_mm == 0.0);
    CHECK(group->front_principal_z_mm == Approx(5.0).epsilon(1e-12));
    CHECK(group->rear_principal_z_mm - group->front_principal_z_mm ==
          Approx(t * (1 - 1 / n)).epsilon(1e-12));
    // the diaphragm plus the plate, all planar: still a translation
    auto all = reduce(plate, 0, 3);
    REQUIRE(all);
    CHECK(all->power_per_mm == 0.0);
    CHECK(std::isfinite(all->front_principal_z_mm));
    CHECK(std::isfinite(all->rear_principal_z_mm));
}

TEST_CASE("paraxial: a lens with no net power is reported afocal", "[optics][paraxial]") {
    // Thick meniscus R1 = 20, R2 = 10, n = 1.5: Phi = Phi1 + Phi2 - Phi1 Phi2 d/n vanishes for
    // d = n (R1 - R2) / (n - 1) = 30 (0.025 - 0.05 + 0.025 * 0.05 * 20 = 0).
    const Prescription p = singlet(20.0, 10.0, 30.0, 1.5);
    auto g = analyze(p);
    REQUIRE_FALSE(g);
    CHECK(contains(g.error(), "afocal"));
}

TEST_CASE("paraxial: a plate in the beam shifts the focal point by t (1 - 1/n)",
          "[optics][paraxial]") {
    const double t = 6.0, n = 1.5, shift = t * (1 - 1 / n);  // = 2 mm
    const double r1 = 50.0, r2 = -50.0, d = 10.0, ng = 1.5;
    // Plate in front: the collimated beam from infinity is unchanged, so EFL, F' and BFD are the
    // same as with air in its place; the front focal point moves away by t (1 - 1/n).
    const Prescription air_front = make_lens({{0, 15, 0, 10}, {r1, d, ng, 30}, {r2, 0, 1, 30}});
    const Prescription plate_front =
        make_lens({{0, 5, 0, 10}, {0, t, n, 30}, {0, 4, 1, 30}, {r1, d, ng, 30}, {r2, 0, 1, 30}});
    auto a = analyze(air_front);
    auto b = analyze(plate_front);
    REQUIRE(a);
    REQUIRE(b);
    CHECK(b->efl_mm == Approx(a->efl_mm).epsilon(1e-12));
    CHECK(b->bfd_mm == Approx(a->bfd_mm).epsilon(1e-12));
    CHECK(b->rear_focal_z_mm == Approx(a->rear_focal_z_mm).epsilon(1e-12));
    CHECK(b->front_focal_z_mm == Approx(a->front_focal_z_mm - shift).epsilon(1e-12));
    CHECK(b->ffd_mm == Approx(a->ffd_mm + shift).epsilon(1e-12));
    // Plate behind (in the converging beam): F' moves back by t (1 - 1/n), so the BFD measured
    // from the plate's rear face is the air BFD - t / n - the 5 mm air gap.
    const Prescription air_back = make_lens({{0, 5, 0, 10}, {r1, d, ng, 30}, {r2, 0, 1, 30}});
    const Prescription plate_back =
        make_lens({{0, 5, 0, 10}, {r1, d, ng, 30}, {r2, 5, 1, 30}, {0, t, n, 30}, {0, 0, 1, 30}});
    auto c = analyze(air_back);
    auto e = analyze(plate_back);
    REQUIRE(c);
    REQUIRE(e);
    CHECK(e->efl_mm == Approx(c->efl_mm).epsilon(1e-12));
    CHECK(e->rear_focal_z_mm == Approx(c->rear_focal_z_mm + shift).epsilon(1e-12));
    CHECK(e->bfd_mm == Approx(c->bfd_mm - 5.0 - t / n).epsilon(1e-12));
    CHECK(e->front_focal_z_mm == Approx(c->front_focal_z_mm).epsilon(1e-12));
}

TEST_CASE("paraxial: the aperture stop is the largest |y|/a, not always the diaphragm",
          "[optics][paraxial]") {
    // Singlet with a small front clear aperture (8 mm) and a wide diaphragm behind it: at the
    // front y = 1 of a = 4 (0.25); the converging ray is lower than 1 at the diaphragm (a = 10).
    const Prescription p = make_lens({{50, 10, 1.5, 8}, {-50, 5, 1, 30}, {0, 0, 0, 20}});
    auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->stop_index == 0);
    CHECK(g->diaphragm_index == 2);
    CHECK_FALSE(g->stop_is_diaphragm());
    CHECK(g->entrance_pupil_z_mm == Approx(0.0).margin(1e-12));
    CHECK(g->entrance_pupil_radius_mm == Approx(4.0).epsilon(1e-12));
    CHECK(g->f_number == Approx(g->efl_mm / 8.0).epsilon(1e-12));

    // The double Gauss with its diaphragm opened to 40 mm: some other surface takes over.
    const Prescription dg = make_lens(kDoubleGauss50);
    auto opened = with_diaphragm_diameter(dg, 40.0);
    REQUIRE(opened);
    auto go = analyze(*opened);
    REQUIRE(go);
    CHECK(go->stop_index != 5);
    CHECK(go->diaphragm_index == 5);
    const std::vector<double> ratios = marginal_ratios(*opened);
    CHECK(ratios[go->stop_index] == *std::max_element(ratios.begin(), ratios.end()));
}

TEST_CASE("paraxial: a stop at the rear group's front focal point: exit pupil at infinity",
          "[optics][paraxial]") {
    // Biconvex lens R = +-50, d = 5, n = 1.5 behind the diaphragm, which sits at the lens's front
    // focal point (f - h in front of its first vertex): image-space telecentric.
    const double r = 50.0, d = 5.0, n = 1.5;
    const double f = 1.0 / ((n - 1) * (2 / r - (n - 1) * d / (n * r * r)));
    const double h = f * (n - 1) * d / (n * r);
    const Prescription p = make_lens({{0, f - h, 0, 10}, {r, d, n, 30}, {-r, 0, 1, 30}});
    auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->stop_index == 0);
    CHECK(std::isinf(g->exit_pupil_z_mm));
    CHECK(std::isinf(g->exit_pupil_radius_mm));
    CHECK(g->entrance_pupil_radius_mm == Approx(5.0).epsilon(1e-12));
    CHECK(g->f_number == Approx(f / 10.0).epsilon(1e-12));
    CHECK(std::isfinite(g->efl_mm));
    // the front focal point is the first vertex; ffd is +0, not -0
    CHECK(g->ffd_mm == Approx(0.0).margin(1e-12));
}

TEST_CASE("paraxial: shipped lenses agree with an independent ABCD analysis",
          "[optics][paraxial]") {
    const ShippedLens lens =
        GENERATE(kShipped[0], kShipped[1], kShipped[2], kShipped[3], kShipped[4]);
    INFO(lens.name);
    const Prescription p = shipped(lens);
    auto g = analyze(p);
    REQUIRE(g);
    REQUIRE(all_finite(*g));
    const AbcdResult m = abcd_analyze(p);
    CHECK(close_rel(g->efl_mm, m.efl));
    CHECK(close_rel(g->bfd_mm, m.bfd));
    CHECK(close_rel(g->ffd_mm, m.ffd));
    CHECK(close_rel(g->front_principal_z_mm, m.front_principal_z));
    CHECK(close_rel(g->rear_principal_z_mm, m.rear_principal_z));
    CHECK(close_rel(g->front_focal_z_mm, m.front_focal_z));
    CHECK(close_rel(g->rear_focal_z_mm, m.rear_focal_z));
    CHECK(g->stop_index == m.stop);
    CHECK(close_rel(g->entrance_pupil_z_mm, m.ep_z));
    CHECK(close_rel(g->entrance_pupil_radius_mm, m.ep_radius));
    CHECK(close_rel(g->exit_pupil_z_mm, m.xp_z));
    CHECK(close_rel(g->exit_pupil_radius_mm, m.xp_radius));
    // the entrance pupil bounds the axial beam: its radius is 1 / max |y|/a for y = 1 in front
    CHECK(close_rel(g->entrance_pupil_radius_mm,
                    1.0 / *std::max_element(m.ratios.begin(), m.ratios.end())));
    CHECK(close_rel(g->f_number, m.efl / (2.0 * m.ep_radius)));
    // the designs' focal lengths
    CHECK(std::abs(g->efl_mm / lens.nominal_efl_mm - 1.0) < 0.01);
}

TEST_CASE("paraxial: an afocal pair inside a focal lens is reduced in another order",
          "[optics][paraxial]") {
    // Two identical biconvex lenses spaced so their principal planes are 2 f apart (a Kepler
    // telescope; the left fold meets it), then a third lens: the whole system has power.
    const double r = 50.0, d = 5.0, n = 1.5;
    const double f = 1.0 / ((n - 1) * (2 / r - (n - 1) * d / (n * r * r)));
    const double h = f * (n - 1) * d / (n * r);  // P inside by h from each vertex
    const double gap = 2 * f - 2 * h;
    const std::vector<Row> telescope = {
        {r, d, n, 30}, {-r, gap, 1, 30}, {r, d, n, 30}, {-r, 20, 1, 30}};
    const std::vector<Row> prime = {{80, d, n, 30}, {-80, 20, 1, 30}};
    const Row diaphragm{0, 10, 0, 8};
    // the telescope in front of the diaphragm (afocal front group) or behind it (afocal rear
    // group): the pupils then come from traces, the cardinal points from another pairing
    const int arrangement = GENERATE(0, 1);
    std::vector<Row> rows;
    if (arrangement == 0) {
        rows = telescope;
        rows.push_back(diaphragm);
        rows.insert(rows.end(), prime.begin(), prime.end());
    } else {
        rows = prime;
        rows.push_back(diaphragm);
        rows.insert(rows.end(), telescope.begin(), telescope.end());
    }
    rows.back().thickness_mm = 0.0;
    const Prescription p = make_lens(rows);
    const size_t t0 = arrangement == 0 ? 0 : 3;
    auto afocal = reduce(p, t0, t0 + 4);
    REQUIRE_FALSE(afocal);
    CHECK(contains(afocal.error(), "afocal"));
    auto g = analyze(p);
    REQUIRE(g);
    REQUIRE(all_finite(*g));
    const AbcdResult m = abcd_analyze(p);
    CHECK(g->stop_index == (arrangement == 0 ? 4u : 2u));
    CHECK(g->stop_index == m.stop);
    CHECK(close_rel(g->efl_mm, m.efl));
    CHECK(close_rel(g->rear_focal_z_mm, m.rear_focal_z));
    CHECK(close_rel(g->front_focal_z_mm, m.front_focal_z));
    CHECK(close_rel(g->entrance_pupil_z_mm, m.ep_z));
    CHECK(close_rel(g->entrance_pupil_radius_mm, m.ep_radius));
    CHECK(close_rel(g->exit_pupil_z_mm, m.xp_z));
    CHECK(close_rel(g->exit_pupil_radius_mm, m.xp_radius));
}

TEST_CASE("paraxial: the focused object is imaged onto the sensor", "[optics][paraxial]") {
    const ShippedLens lens =
        GENERATE(kShipped[0], kShipped[1], kShipped[2], kShipped[3], kShipped[4]);
    const double focus_m = GENERATE(1.5, 3.0, 10.0, 1000.0);
    INFO(lens.name << " at " << focus_m << " m");
    const Prescription p = shipped(lens);
    auto g = analyze(p);
    REQUIRE(g);
    auto fc = focus(*g, focus_m);
    REQUIRE(fc);
    CHECK(fc->sensor_distance_mm > 0.0);
    CHECK(fc->sensor_z_mm == Approx(g->last_vertex_z_mm + fc->sensor_distance_mm).epsilon(1e-12));
    const double z_object = fc->sensor_z_mm - 1000.0 * focus_m;
    CHECK(fc->object_z_mm == Approx(z_object).epsilon(1e-12));

    // y-nu trace of a ray from the axial object point: it must cross the axis on the sensor
    const double u0 = 1e-3;
    auto hits = trace_paraxial(p, {u0 * (0.0 - z_object), u0});
    REQUIRE(hits.size() == p.surfaces.size());
    const double z_cross = g->last_vertex_z_mm - hits.back().y_mm / hits.back().u_after;
    CHECK(close_rel(z_cross, fc->sensor_z_mm));
    CHECK(close_rel(paraxial_image_z_mm(*g, z_object), fc->sensor_z_mm));

    // an off-axis object point at height h (ray parallel to the axis) lands at m h on the sensor
    const double h = 1.0;
    auto off = trace_paraxial(p, {h, 0.0});
    const double y_sensor =
        off.back().y_mm + off.back().u_after * (fc->sensor_z_mm - g->last_vertex_z_mm);
    CHECK(close_rel(y_sensor, fc->magnification * h, 1e-9));
    CHECK(close_rel(lateral_magnification(*g, z_object), fc->magnification));
    CHECK(fc->magnification < 0.0);  // a real, inverted image
}

TEST_CASE("paraxial: focus at infinity puts the sensor at the rear focal point",
          "[optics][paraxial]") {
    const Prescription p = make_lens(kDoubleGauss50);
    auto g = analyze(p);
    REQUIRE(g);
    auto fc = focus(*g, std::numeric_limits<double>::infinity());
    REQUIRE(fc);
    CHECK(fc->sensor_z_mm == Approx(g->rear_focal_z_mm).epsilon(1e-12));
    CHECK(fc->sensor_distance_mm == Approx(g->bfd_mm).epsilon(1e-12));
    CHECK(fc->magnification == 0.0);
}

TEST_CASE("paraxial: closest focus is 4 f between the principal planes", "[optics][paraxial]") {
    const Prescription p = make_lens(kTele250);
    auto g = analyze(p);
    REQUIRE(g);
    // at object-to-image 4 f (plus the hiatus P' - P) the imaging is symmetric, m = -1
    const double closest_m =
        (4 * g->efl_mm + g->rear_principal_z_mm - g->front_principal_z_mm) / 1000.0;
    auto at = focus(*g, closest_m * (1 + 1e-12));
    REQUIRE(at);
    CHECK(at->magnification == Approx(-1.0).epsilon(1e-4));
    auto too_close = focus(*g, closest_m * 0.99);
    REQUIRE_FALSE(too_close);
    CHECK(contains(too_close.error(), "cannot focus closer than"));
    for (double bad : {0.0, -1.0, std::nan("")}) {
        auto e = focus(*g, bad);
        CHECK_FALSE(e);
    }
}

TEST_CASE("paraxial: focus refuses a sensor inside the lens", "[optics][paraxial]") {
    // A ball-like thick lens R = +-10, d = 20, n = 2.5: f = n R / (2 (n - 1)) = 25/3 from the
    // centre, so F' lies 5/3 mm inside the rear surface (bfd < 0).
    const Prescription p = make_lens({{0, 1, 0, 5}, {10, 20, 2.5, 10}, {-10, 0, 1, 10}});
    auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->bfd_mm == Approx(25.0 / 3.0 - 10.0).epsilon(1e-12));
    auto fc = focus(*g, std::numeric_limits<double>::infinity());
    REQUIRE_FALSE(fc);
    CHECK(contains(fc.error(), "inside the lens"));
}

TEST_CASE("paraxial: f-stop round trip and the widest aperture", "[optics][paraxial]") {
    const ShippedLens lens =
        GENERATE(kShipped[0], kShipped[1], kShipped[2], kShipped[3], kShipped[4]);
    INFO(lens.name);
    const Prescription p = shipped(lens);
    const size_t diaphragm = *diaphragm_index(p);
    // widest f-number, independently: the strongest non-diaphragm |y|/a sets the largest
    // entrance pupil 1 / ratio, so F_min = efl * ratio / 2
    const AbcdResult m = abcd_analyze(p);
    size_t limiting = diaphragm == 0 ? 1 : 0;
    for (size_t i = 0; i < m.ratios.size(); ++i)
        if (i != diaphragm && m.ratios[i] > m.ratios[limiting]) limiting = i;
    const double widest = m.efl * m.ratios[limiting] / 2.0;

    const double k = GENERATE(1.0 + 1e-9, 1.3, 2.0, 4.0, 16.0);
    const double f_number = widest * k;
    auto diameter = diaphragm_for_fstop(p, f_number);
    REQUIRE(diameter);
    auto q = with_diaphragm_diameter(p, *diameter);
    REQUIRE(q);
    auto g = analyze(*q);
    REQUIRE(g);
    CHECK(g->stop_index == diaphragm);
    CHECK(std::abs(g->f_number / f_number - 1.0) < 1e-9);

    auto too_fast = diaphragm_for_fstop(p, widest * 0.98);
    REQUIRE_FALSE(too_fast);
    CHECK(contains(too_fast.error(), "is faster than this lens allows: its widest is f/"));
    CHECK(contains(too_fast.error(), "(surface " + std::to_string(limiting) + " limits the beam)"));
}

TEST_CASE("paraxial: aperture arguments are checked", "[optics][paraxial]") {
    const Prescription p = make_lens(kDoubleGauss50);
    for (double bad : {0.0, -2.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
        CHECK_FALSE(with_diaphragm_diameter(p, bad));
        CHECK_FALSE(diaphragm_for_fstop(p, bad));
    }
    auto q = with_diaphragm_diameter(p, 8.0);
    REQUIRE(q);
    CHECK(q->surfaces[5].aperture_diameter_mm == 8.0);
    CHECK(p.surfaces[5].aperture_diameter_mm == 17.1);  // the original is untouched
    Prescription no_diaphragm = p;
    no_diaphragm.surfaces[5].is_stop = false;
    CHECK_FALSE(with_diaphragm_diameter(no_diaphragm, 8.0));
    CHECK_FALSE(diaphragm_for_fstop(no_diaphragm, 4.0));
}

TEST_CASE("paraxial: the shipped lens files analyse like the LENSES.md tables",
          "[optics][paraxial]") {
    const ShippedLens lens =
        GENERATE(kShipped[0], kShipped[1], kShipped[2], kShipped[3], kShipped[4]);
    const std::string path = std::string(LENSBAKE_SOURCE_DIR) + "/lenses/" + lens.name + ".lens";
    INFO(path);
    auto loaded = load_lens(path);
    REQUIRE(loaded);
    auto from_file = analyze(*loaded);
    auto from_table = analyze(shipped(lens));
    REQUIRE(from_file);
    REQUIRE(from_table);
    CHECK(close_rel(from_file->efl_mm, from_table->efl_mm));
    CHECK(close_rel(from_file->bfd_mm, from_table->bfd_mm));
    CHECK(close_rel(from_file->ffd_mm, from_table->ffd_mm));
    CHECK(from_file->stop_index == from_table->stop_index);
    CHECK(from_file->diaphragm_index == from_table->diaphragm_index);
    CHECK(close_rel(from_file->entrance_pupil_z_mm, from_table->entrance_pupil_z_mm));
    CHECK(close_rel(from_file->exit_pupil_z_mm, from_table->exit_pupil_z_mm));
    CHECK(close_rel(from_file->f_number, from_table->f_number));
    CHECK(close_rel(from_file->total_track_mm, from_table->total_track_mm));
}
