// Spectral dispersion, phase 2 (docs/spectral.md): `glass=` rows, the batched tracer with a
// wavelength per lane, a singlet's colour by exact tracing, and the camera's wavelengths (live
// lens, radial bundles, pupil grids, cache key).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common/cache/key.h"
#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"
#include "common/color/spectral_grid.h"
#include "common/color/wavelength_sampling.h"
#include "common/optics/dispersion.h"
#include "common/optics/glass.h"
#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "common/optics/trace.h"
#include "common/sampling/random.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::optics;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const std::string source_dir = LENSBAKE_SOURCE_DIR;

Prescription parse_ok(const std::string& text) {
    auto p = parse_lens(text, LensFormat::native, "test.lens");
    if (!p) FAIL(p.error());
    return *p;
}

std::string parse_error(const std::string& text) {
    auto p = parse_lens(text, LensFormat::native, "test.lens");
    REQUIRE_FALSE(p);
    return p.error();
}

// A biconvex N-BK7 singlet (R = +-100 mm, 4 mm thick) behind a stop; `extras` on its glass row.
std::string singlet_text(const std::string& n_d = "1.5168", const std::string& v_d = "64.17",
                         const std::string& extras = "") {
    return fmt::format(
        "lensbake-lens 1\n"
        "stop 1 20\n"
        "surface 100 4 {} {} 20 {}\n"
        "surface -100 0 1 - 20\n",
        n_d, v_d, extras);
}

// A copy of a shipped lens with every V_d replaced by '-' (and no glass=): no dispersion data.
std::string without_dispersion(const std::string& lens_path) {
    std::ifstream in(lens_path);
    std::string out, line;
    const std::regex row(R"(^(surface\s+\S+\s+\S+\s+\S+\s+)(\S+)(.*)$)");
    while (std::getline(in, line)) out += std::regex_replace(line, row, "$1-$3") + "\n";
    return out;
}

bool same_result(const RayBatch& b, int lane, const TraceResult<double>& r) {
    return b.ox[lane] == r.ray.o.x && b.oy[lane] == r.ray.o.y && b.oz[lane] == r.ray.o.z &&
           b.dx[lane] == r.ray.d.x && b.dy[lane] == r.ray.d.y && b.dz[lane] == r.ray.d.z &&
           b.blocked_at[lane] == r.blocked_at && b.reason[lane] == r.reason &&
           b.stop_x[lane] == r.stop_mm.x && b.stop_y[lane] == r.stop_mm.y;
}

// The axial crossing (z, mm) of a ray parallel to the axis at height h, traced object -> image.
double axial_crossing_mm(const Prescription& p, double h_mm) {
    const TraceLens<double> lens = make_trace_lens<double>(p);
    const TraceResult<double> r =
        trace_to_image(lens, LensRay<double>{{h_mm, 0.0, -10.0}, {0.0, 0.0, 1.0}});
    REQUIRE(r.passed());
    return r.ray.o.z - r.ray.o.x / r.ray.d.x * r.ray.d.z;
}

}  // namespace

TEST_CASE("spectral: glass= names a catalogue glass that fits the row", "[optics][spectral]") {
    SECTION("accepted: the catalogue's spelling is stored, its Sellmeier curve shifted to n_d") {
        const Prescription p = parse_ok(singlet_text("1.5168", "-", "glass=n-bk7"));
        REQUIRE(p.surfaces[1].glass == "N-BK7");
        const Dispersion d = medium_dispersion(p.surfaces[1]);
        CHECK(d.model == DispersionModel::sellmeier);
        CHECK(index_at(d, lambda_d_nm) == Approx(1.5168).epsilon(1e-14));
        CHECK(abbe_number(d) == Approx((*find_glass("N-BK7"))->v_d).margin(0.05));
        CHECK(is_dispersive(p));
        // the at-wavelength lens has neither V_d nor the glass left: it no longer disperses
        const Prescription at = at_wavelength(p, 450.0);
        CHECK(at.surfaces[1].glass.empty());
        CHECK_FALSE(is_dispersive(at));
        CHECK(at.surfaces[1].n_d == index_at(d, 450.0));
    }
    SECTION("V_d may be given too, when it agrees within 0.5") {
        CHECK(parse_ok(singlet_text("1.517", "64.2", "glass=N-BK7")).surfaces[1].glass == "N-BK7");
    }
    SECTION("rejected, each with its reason and line") {
        CHECK_THAT(parse_error(singlet_text("1.5168", "-", "glass=BK7")),
                   Contains("test.lens:3:") && Contains("unknown glass 'BK7'") &&
                       Contains("N-BK7") && Contains("N-SF11"));
        CHECK_THAT(parse_error(singlet_text("1.52", "-", "glass=N-BK7")),
                   Contains("test.lens:3:") && Contains("differs from the row's 1.52"));
        CHECK_THAT(parse_error(singlet_text("1.5168", "60", "glass=N-BK7")),
                   Contains("V_d 64.17") && Contains("differs from the row's 60"));
        CHECK_THAT(parse_error("lensbake-lens 1\nstop 1 20\nsurface 100 4 1.5168 - 20\n"
                               "surface -100 0 1 - 20 glass=N-BK7\n"),
                   Contains("test.lens:4:") && Contains("air"));
        CHECK_THAT(parse_error(singlet_text("1.5168", "-", "glass=")), Contains("needs a"));
        CHECK_THAT(parse_error(singlet_text("1.5168", "-", "glass=N-BK7 glass=N-BK7")),
                   Contains("given twice"));
    }
}

TEST_CASE(
    "spectral: each batched lane at its own bin is the scalar trace of the lens at that "
    "wavelength, bit for bit",
    "[optics][spectral]") {
    // lenses with Cauchy (V_d) glass, one with aspheres, and a hexagonal stop (stop crossings)
    const std::string lens_file =
        GENERATE(std::string("wide-angle-22mm.lens"), std::string("canon-rf-50mm-f1.8.lens"),
                 std::string("double-gauss-50mm.lens"));
    const StopCrossing stop = GENERATE(StopCrossing::skip, StopCrossing::report);
    CAPTURE(lens_file, stop == StopCrossing::report);
    camera::LensSetup setup;
    setup.lens_path = source_dir + "/lenses/" + lens_file;
    setup.spectral = true;
    auto lens = camera::make_lens_optics(setup);
    REQUIRE(lens);
    REQUIRE(lens->spectral);
    const Prescription& p = lens->prescription;
    const double rear_mm = 0.5 * p.surfaces.back().aperture_diameter_mm;

    int passed = 0, lanes = 0;
    RayBatch batch{};
    std::vector<LensRay<double>> rays(kTraceBatch);
    for (int round = 0; round < 40; ++round) {
        const int count = round % 5 == 4 ? 13 : kTraceBatch;  // a partly filled batch too
        for (int l = 0; l < count; ++l) {
            const sampling::SampleHasher rng(
                {11, static_cast<std::uint32_t>(round), static_cast<std::uint32_t>(l)});
            // a sensor point within 18 mm of the axis, toward a point of the rear element
            const double r = 18.0 * std::sqrt(rng.uniform(0)), a = 6.283185307 * rng.uniform(1);
            const double q = 1.2 * rear_mm * std::sqrt(rng.uniform(2));
            const double b = 6.283185307 * rng.uniform(3);
            const glm::dvec3 o(r * std::cos(a), r * std::sin(a), lens->sensor_z_mm);
            const glm::dvec3 target(q * std::cos(b), q * std::sin(b), lens->sampling_plane_z_mm);
            rays[l] = {o, target - o};
            set_lane(batch, l, rays[l]);
            batch.bin[l] = static_cast<std::int16_t>(rng.hash(4) % color::kWavelengthBins);
        }
        RayBatch traced = batch;
        trace_batch_to_object(lens->trace_lens, traced, count, stop, lens->spectral.get());
        for (int l = 0; l < count; ++l) {
            const TraceLens<double> at =
                make_trace_lens<double>(at_wavelength(p, color::wavelength_nm(batch.bin[l])));
            TraceResult<double> scalar = trace_to_object(at, rays[l]);
            if (stop == StopCrossing::skip) scalar.stop_mm = {batch.stop_x[l], batch.stop_y[l]};
            INFO("round " << round << " lane " << l << " bin " << batch.bin[l]);
            CHECK(same_result(traced, l, scalar));
            passed += scalar.passed() ? 1 : 0;
            ++lanes;
        }
    }
    CHECK(passed >= 30);  // the comparison covers rays that pass, not only blocked ones
    // ... and the wavelength matters: the same rays at the d line differ from them
    RayBatch at_d = batch, at_bins = batch;
    for (int l = 0; l < kTraceBatch; ++l) at_d.bin[l] = color::nearest_bin(lambda_d_nm);
    trace_batch_to_object(lens->trace_lens, at_d, kTraceBatch, stop, lens->spectral.get());
    trace_batch_to_object(lens->trace_lens, at_bins, kTraceBatch, stop, lens->spectral.get());
    int differ = 0;
    for (int l = 0; l < kTraceBatch; ++l)
        differ += at_bins.reason[l] == Blocked::none && at_bins.dx[l] != at_d.dx[l] ? 1 : 0;
    CHECK(differ > 0);
}

TEST_CASE("spectral: without a table the batch is the tracer without wavelengths", "[optics]") {
    // a spectral lens's table is never consulted when not given: the bins are ignored
    const auto p = load_lens(source_dir + "/lenses/double-gauss-50mm.lens");
    REQUIRE(p);
    const TraceLens<double> lens = make_trace_lens<double>(*p);
    RayBatch batch{};
    for (int l = 0; l < kTraceBatch; ++l) {
        set_lane(batch, l, {{0.3 * l, 0.0, 80.0}, {-0.01 * l, 0.002 * l, -1.0}});
        batch.bin[l] = static_cast<std::int16_t>(l * 13);
    }
    RayBatch traced = batch;
    trace_batch_to_object(lens, traced);
    for (int l = 0; l < kTraceBatch; ++l) {
        TraceResult<double> scalar =
            trace_to_object(lens, {{0.3 * l, 0.0, 80.0}, {-0.01 * l, 0.002 * l, -1.0}});
        scalar.stop_mm = {batch.stop_x[l], batch.stop_y[l]};
        CHECK(same_result(traced, l, scalar));
    }
}

TEST_CASE(
    "spectral: a singlet's focal shift between F and C by exact tracing matches the "
    "paraxial prediction",
    "[optics][spectral]") {
    // Rays parallel to the axis at height h cross it at z(h) = z_paraxial + LSA(h), the
    // longitudinal spherical aberration, LSA = -a h^2 to third order. For this equi-convex
    // singlet (f = 97 mm) an independent trace gives a = 0.0163 / mm: LSA(0.05 mm) = -4.1e-5 mm,
    // LSA(8 mm) = -1.05 mm. LSA depends on n about as the power does, so its F-C difference is at
    // most ~ |LSA| (n_F - n_C) / (n - 1) = |LSA| / V_d: 6e-7 mm at h = 0.05 mm, against a colour
    // shift of ~f / V_d = 1.5 mm. So the exact F-C shift of near-axis rays must match the
    // paraxial rear-focal-point shift to 1e-6 mm, and at h = 8 mm (f/6) to 1 / V_d ~ 2 %.
    const std::string extras = GENERATE(std::string(""), std::string("glass=N-BK7"));
    CAPTURE(extras);
    const Prescription p = parse_ok(singlet_text("1.5168", extras.empty() ? "64.17" : "-", extras));
    const Prescription f = at_wavelength(p, lambda_F_nm), c = at_wavelength(p, lambda_C_nm);
    const auto gf = analyze(f), gc = analyze(c), gd = analyze(at_wavelength(p, lambda_d_nm));
    REQUIRE(gf);
    REQUIRE(gc);
    REQUIRE(gd);
    const double paraxial_shift = gc->rear_focal_z_mm - gf->rear_focal_z_mm;
    const double exact_shift = axial_crossing_mm(c, 0.05) - axial_crossing_mm(f, 0.05);
    CHECK(paraxial_shift > 1.0);  // blue focuses nearer: ~ f / V_d = 1.5 mm
    CHECK(paraxial_shift == Approx(gd->efl_mm / 64.17).epsilon(0.03));
    // the spherical aberration, and its third-order growth with h^2
    const double lsa_near = axial_crossing_mm(f, 0.05) - gf->rear_focal_z_mm;
    const double lsa_wide = axial_crossing_mm(f, 8.0) - gf->rear_focal_z_mm;
    CHECK(lsa_near == Approx(-4.07e-5).epsilon(0.02));
    CHECK(lsa_wide / lsa_near == Approx((8.0 / 0.05) * (8.0 / 0.05)).epsilon(0.05));
    CHECK(std::abs(exact_shift - paraxial_shift) < 1e-6);
    const double wide_shift = axial_crossing_mm(c, 8.0) - axial_crossing_mm(f, 8.0);
    CHECK(wide_shift == Approx(paraxial_shift).epsilon(0.02));
}

TEST_CASE(
    "spectral: live rays carry stratified wavelengths; off, or a lens without dispersion, "
    "gives the RGB rays",
    "[camera][spectral]") {
    const std::string dg = source_dir + "/lenses/double-gauss-50mm.lens";
    camera::LensSetup setup;
    setup.lens_path = dg;
    setup.width = 24;
    setup.height = 16;
    auto rgb = camera::make_live_lens(setup);
    REQUIRE(rgb);
    CHECK_FALSE(rgb->spectral);  // spectral is opt-in, V_d or not
    setup.spectral = true;
    auto spectral = camera::make_live_lens(setup);
    REQUIRE(spectral);
    REQUIRE(spectral->spectral);
    CHECK(spectral->weight_scale == rgb->weight_scale);  // exposure calibrated at the d line
    CHECK(spectral->sensor_z_mm == rgb->sensor_z_mm);    // focus at the d line

    // the same lens without V_d, spectral on: no table, and exactly the RGB rays
    const fs::path dir = testing::temp_dir_named("spectral");
    const fs::path plain = dir / "double-gauss-no-vd.lens";
    std::ofstream(plain) << without_dispersion(dg);
    camera::LensSetup plain_setup = setup;
    plain_setup.lens_path = plain.string();
    auto plain_lens = camera::make_live_lens(plain_setup);
    REQUIRE(plain_lens);
    CHECK_FALSE(plain_lens->spectral);

    constexpr int n = 256;
    std::vector<camera::CameraRay> a(n), b(n), s(n);
    camera::live_lens_rays(*rgb, 5, 12, 8, 0, n, a.data());
    camera::live_lens_rays(*plain_lens, 5, 12, 8, 0, n, b.data());
    camera::live_lens_rays(*spectral, 5, 12, 8, 0, n, s.data());
    CHECK(std::memcmp(a.data(), b.data(), n * sizeof(camera::CameraRay)) == 0);
    int with_wavelength = 0, differ = 0, stratified_ok = 0;
    for (int k = 0; k < n; ++k) {
        CHECK(a[k].wavelength_nm == 0.0f);
        if (s[k].weight == 0.0f) continue;
        const int bin =
            color::sample_wavelength(
                color::stratified_wavelength_u({5, 8 * 24 + 12, static_cast<std::uint32_t>(k)}))
                .bin;
        stratified_ok +=
            s[k].wavelength_nm == static_cast<float>(color::wavelength_nm(bin)) ? 1 : 0;
        ++with_wavelength;
        differ += s[k].d != a[k].d ? 1 : 0;
    }
    CHECK(with_wavelength > n / 2);
    CHECK(stratified_ok == with_wavelength);
    CHECK(differ > with_wavelength / 2);  // each wavelength bends its own way
}

TEST_CASE("spectral: the pupil grids cover every wavelength", "[camera][spectral]") {
    // The union over the probe wavelengths holds every cell the d line opens, and more.
    camera::LensSetup setup;
    setup.lens_path = source_dir + "/lenses/wide-angle-22mm.lens";
    auto rgb = camera::make_live_lens(setup);
    setup.spectral = true;
    auto spectral = camera::make_live_lens(setup);
    REQUIRE(rgb);
    REQUIRE(spectral);
    double rgb_area = 0.0, spectral_area = 0.0;
    for (size_t band = 0; band < rgb->bands.size(); ++band) {
        const camera::PupilGrid& g = rgb->bands[band];
        const camera::PupilGrid& s = spectral->bands[band];
        rgb_area += g.open_area_mm2;
        spectral_area += s.open_area_mm2;
        CHECK(s.open_area_mm2 >= g.open_area_mm2 * 0.999);
    }
    CHECK(spectral_area > rgb_area);
    // No colour clipped: rays at the ends of the spectrum get through where the pupil sampling
    // puts them; the fraction blocked is close to the RGB one
    const double wasted_rgb = camera::wasted_fraction(*rgb, 3);
    const double wasted_spectral = camera::wasted_fraction(*spectral, 3);
    CHECK(wasted_spectral < wasted_rgb + 0.1);
}

TEST_CASE(
    "spectral: radial bundle entries carry their wavelength, a function of (seed, bin, "
    "entry)",
    "[camera][spectral]") {
    camera::LensSetup setup;
    setup.lens_path = source_dir + "/lenses/double-gauss-50mm.lens";
    setup.width = 24;
    setup.height = 16;
    setup.spectral = true;
    auto lens = camera::make_live_lens(setup);
    REQUIRE(lens);
    const camera::RadialPlan plan = camera::make_radial_plan(setup, 64);
    std::vector<camera::RadialEntry> all(64), tail(16);
    camera::radial_bundle_entries(*lens, plan, 9, 500, 0, 64, all.data());
    camera::radial_bundle_entries(*lens, plan, 9, 500, 48, 16, tail.data());
    CHECK(std::memcmp(all.data() + 48, tail.data(), 16 * sizeof(camera::RadialEntry)) == 0);
    int kept = 0;
    for (std::uint32_t j = 0; j < 64; ++j) {
        const camera::RadialEntry& e = all[j];
        if (e.ray.weight == 0.0f) continue;
        ++kept;
        const int bin = color::sample_wavelength(color::stratified_wavelength_u({9, 500, j})).bin;
        CHECK(e.ray.wavelength_nm == static_cast<float>(color::wavelength_nm(bin)));
    }
    CHECK(kept > 32);
}

TEST_CASE("spectral: the cache key tells spectral from RGB rays and the glass catalogue's version",
          "[cache][spectral]") {
    camera::LensSetup setup;
    setup.lens_path = source_dir + "/lenses/double-gauss-50mm.lens";
    auto rgb = camera::make_lens_optics(setup);
    setup.spectral = true;
    auto spectral = camera::make_lens_optics(setup);
    REQUIRE(rgb);
    REQUIRE(spectral);
    for (const auto layout : {camera::SamplePlan::pixel, camera::SamplePlan::radial}) {
        const auto k_rgb = cache::make_cache_key(*rgb, 16, 1, layout);
        const auto k_spectral = cache::make_cache_key(*spectral, 16, 1, layout);
        REQUIRE(k_rgb);
        REQUIRE(k_spectral);
        CHECK(k_rgb->spectral == 0);
        CHECK(k_rgb->glass_catalogue_version == 0);
        CHECK(k_spectral->spectral == 1);
        CHECK(k_spectral->glass_catalogue_version == kGlassCatalogueVersion);
        CHECK(cache::cache_key_hash(*k_rgb) != cache::cache_key_hash(*k_spectral));
        const auto why = cache::key_mismatch(*k_rgb, *k_spectral);
        REQUIRE(why);
        CHECK_THAT(*why, Contains("RGB rays") && Contains("spectral rays"));
        cache::CacheKey other_catalogue = *k_spectral;
        other_catalogue.glass_catalogue_version += 1;
        CHECK(cache::cache_key_hash(other_catalogue) != cache::cache_key_hash(*k_spectral));
        CHECK_THAT(*cache::key_mismatch(other_catalogue, *k_spectral),
                   Contains("glass catalogue version"));
    }
}
