// Quick stress run of the exact lens tracer (bench/lens_stress.h): ~10^5 rays per lens, among
// them rays 1 ulp from aperture rims and from the critical angle, axial rays, a nearly flat
// diaphragm, and two synthetic lenses with extreme surfaces. The full run is build/bin/lens_stress.
#include <string>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "bench/lens_rays.h"
#include "bench/lens_stress.h"

using namespace lensbake;

namespace {

constexpr std::uint64_t kRays = 100'000;

std::string sci(double x) {
    return fmt::format("{:.3e}", x);
}

void check_common(const bench::StressReport& r) {
    const auto& bulk = r.family[static_cast<int>(bench::Family::bulk)];
    CAPTURE(r.lens, r.rays(), r.passed(), sci(r.worst_reversibility_mm()), r.grazing(),
            sci(r.worst_reversibility_grazing_mm()));
    CHECK(r.rays() >= kRays);
    CHECK(r.passed() > 0);
    CHECK(r.non_finite == 0);
    CHECK(r.batch_mismatches == 0);
    CHECK(r.axial_deviated == 0);
    // every ray that grazes no surface retraces its path to 1e-9 mm
    CHECK(r.worst_reversibility_mm() < 1e-9);
    // ordinary rays all come back: none leaves backward, none is clipped on the way back
    CHECK(bulk.leaves_backward == 0);
    CHECK(bulk.reversed_blocked == 0);
    // the adversarial families found what they look for
    CHECK(r.rim_pairs > 0);
    if (r.tir_surfaces > 0) {
        CHECK(r.tir_pairs > 0);
    }
}

}  // namespace

TEST_CASE("trace stress: reference lenses", "[optics][trace][stress]") {
    const std::string file = GENERATE(from_range(bench::kReferenceLenses));
    const auto lens = bench::load_with_setup(bench::reference_lens_path(file));
    if (!lens) FAIL(lens.error());
    bench::StressOptions options;
    options.rays = kRays;
    options.flat_stop_rays = 20'000;
    const auto r = bench::run_stress(file, lens->prescription, lens->setup, options);
    check_common(r);
    const auto& bulk = r.family[static_cast<int>(bench::Family::bulk)];
    CAPTURE(file, sci(bulk.float_position_mm.median), sci(bulk.float_position_mm.max),
            sci(bulk.float_angle_rad.median), sci(bulk.float_angle_rad.max),
            sci(r.flat_stop_position_mm), sci(r.flat_stop_angle_rad));
    // float: measured medians 2e-6 to 5e-6 mm and 1e-7 to 7e-7 rad, maxima 4e-5 mm, 6e-6 rad
    CHECK(bulk.float_position_mm.median < 2e-5);
    CHECK(bulk.float_position_mm.max < 4e-4);
    CHECK(bulk.float_angle_rad.median < 5e-6);
    CHECK(bulk.float_angle_rad.max < 6e-5);
    CHECK(bulk.float_fate_differs < bulk.rays / 1000);
    // A diaphragm with R = 1e9 instead of a plane: it has air on both sides, so the rays keep
    // their lines and only the point on the diaphragm moves (by the sag, < 1e-7 mm); what leaves
    // the lens may differ by rounding only.
    CHECK(r.flat_stop_rays > 0);
    CHECK(r.flat_stop_fate_differs == 0);
    CHECK(r.flat_stop_position_mm < 1e-12);
    CHECK(r.flat_stop_angle_rad < 1e-13);
}

TEST_CASE("trace stress: synthetic lenses with extreme surfaces", "[optics][trace][stress]") {
    const auto lenses = bench::synthetic_lenses();
    REQUIRE(lenses.size() == 2);
    bench::StressOptions options;
    options.rays = kRays;
    options.flat_stop_rays = 20'000;
    SECTION("plate with R = +-1e9 mm faces") {
        const auto r =
            bench::run_stress(lenses[0].name, lenses[0].prescription, lenses[0].setup, options);
        check_common(r);
        // its diaphragm row 0 is the surface the rays leave by: curving it to R = 1e9 moves the
        // exit point along the ray by about the sag, (20 mm)^2 / 2e9 = 2e-7 mm
        CAPTURE(sci(r.flat_stop_position_mm), sci(r.flat_stop_angle_rad));
        CHECK(r.flat_stop_fate_differs == 0);
        CHECK(r.flat_stop_position_mm < 1e-6);
        CHECK(r.flat_stop_angle_rad < 1e-13);
    }
    SECTION("near-ball with |R| just above the semi-aperture") {
        const auto r =
            bench::run_stress(lenses[1].name, lenses[1].prescription, lenses[1].setup, options);
        check_common(r);
        // rays that meet its rims do so at grazing incidence: they are there, and reported
        CHECK(r.grazing() > 0);
    }
}
