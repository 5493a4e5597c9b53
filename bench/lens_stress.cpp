// lens_stress: stress run of the exact lens tracer (see bench/lens_stress.h for the ray
// families and what is measured).
//
//   build/bin/lens_stress [--rays N] [--seed S] [--lens FILE ...]
//
// Without --lens: the five reference lenses in lenses/, the shipped aspheric lens, two synthetic
// lenses with extreme spheres and two with strong aspheres. Exit code 1 when a hard check fails:
// a NaN/Inf output, a batched result that differs from the scalar one, an axial ray that is
// deviated, an aspheric intersection whose Newton iteration did not converge (double), or a
// reversibility error above 1e-9 mm for a ray that grazes no surface.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "bench/lens_rays.h"
#include "bench/lens_stress.h"
#include "common/config/cli.h"

using namespace lensbake;

namespace {

constexpr double kReversibilityLimitMm = 1e-9;

bool hard_failure(const bench::StressReport& r) {
    return r.non_finite > 0 || r.batch_mismatches > 0 || r.axial_deviated > 0 ||
           r.not_converged > 0 || r.worst_reversibility_mm() > kReversibilityLimitMm;
}

void print_report(const bench::StressReport& r, double seconds) {
    const auto& bulk = r.family[static_cast<int>(bench::Family::bulk)];
    fmt::print("\n== {} ({:.1f} s)\n", r.lens, seconds);
    fmt::print(
        "rays {}, passed {:.2f} %, NaN/Inf outputs {}, batched != scalar {}, axial rays "
        "deviated {}\n",
        r.rays(), 100.0 * static_cast<double>(r.passed()) / static_cast<double>(r.rays()),
        r.non_finite, r.batch_mismatches, r.axial_deviated);
    fmt::print("aspheric roots not converged: double {} (forward and back), float {}\n",
               r.not_converged, r.float_not_converged);
    fmt::print(
        "reversibility: worst {:.2e} mm; rays grazing a surface (|cos| < {:g}): {}, "
        "worst {:.2e} mm\n",
        r.worst_reversibility_mm(), bench::kGrazingCos, r.grazing(),
        r.worst_reversibility_grazing_mm());
    fmt::print(
        "float vs double, bulk rays passed in both: position median {:.2e} max {:.2e} mm, "
        "angle median {:.2e} max {:.2e} rad\n",
        bulk.float_position_mm.median, bulk.float_position_mm.max, bulk.float_angle_rad.median,
        bulk.float_angle_rad.max);
    fmt::print("rim pairs straddling a clip {}, near-TIR pairs {} (at {} surfaces)\n", r.rim_pairs,
               r.tir_pairs, r.tir_surfaces);
    if (r.flat_stop_rays > 0)
        fmt::print(
            "diaphragm as R = 1e9 sphere vs plane: {} rays, fate differs {}, max {:.2e} mm "
            "{:.2e} rad\n",
            r.flat_stop_rays, r.flat_stop_fate_differs, r.flat_stop_position_mm,
            r.flat_stop_angle_rad);
    fmt::print(
        "  {:<10} {:>9} {:>9} {:>6} {:>7} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} "
        "{:>7}\n",
        "family", "rays", "passed", "backw", "grazing", "r.blkd", "rev.mm", "rev.gr.mm",
        "f.pos.med", "f.pos.max", "f.ang.med", "f.ang.max", "f.fate");
    for (int k = 0; k < bench::kFamilies; ++k) {
        const auto& f = r.family[k];
        fmt::print(
            "  {:<10} {:>9} {:>9} {:>6} {:>7} {:>6} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} "
            "{:>9.2e} {:>9.2e} {:>7}\n",
            bench::to_string(static_cast<bench::Family>(k)), f.rays, f.passed, f.leaves_backward,
            f.grazing, f.reversed_blocked, f.worst_reversibility_mm,
            f.worst_reversibility_grazing_mm, f.float_position_mm.median, f.float_position_mm.max,
            f.float_angle_rad.median, f.float_angle_rad.max, f.float_fate_differs);
    }
    if (hard_failure(r)) fmt::print("FAILED\n");
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"lens_stress: stress run of the exact lens tracer"};
    bench::StressOptions options;
    std::vector<std::string> lens_files;
    app.add_option("--rays", options.rays, "Rays per lens, all families (default 1e7)")
        ->check(CLI::Range(std::uint64_t{1000}, std::uint64_t{4'000'000'000}));
    app.add_option("--seed", options.seed, "Seed of the ray streams (default 1)");
    app.add_option("--lens", lens_files,
                   "Lens files (default: the reference lenses in lenses/ and two synthetic ones)");
    if (const auto done = lensbake::config::parse_command_line(app, argc, argv, "lens_stress"))
        return *done;

    struct Job {
        std::string name;
        optics::Prescription prescription;
        bench::SensorSetup setup;
    };
    std::vector<Job> jobs;
    const bool defaults = lens_files.empty();
    if (defaults)
        for (const char* f : bench::kReferenceLenses)
            lens_files.push_back(bench::reference_lens_path(f));
    if (defaults) lens_files.push_back(bench::reference_lens_path("canon-rf-50mm-f1.8.lens"));
    for (const auto& file : lens_files) {
        auto lens = bench::load_with_setup(file);
        if (!lens) {
            fmt::print(stderr, "lens_stress: {}\n", lens.error());
            return 1;
        }
        jobs.push_back(
            {file.substr(file.rfind('/') + 1), std::move(lens->prescription), lens->setup});
    }
    if (defaults)
        for (auto& l : bench::synthetic_lenses()) jobs.push_back({l.name, l.prescription, l.setup});
    if (defaults)
        for (auto& l : bench::synthetic_aspheric_lenses())
            jobs.push_back({l.name, l.prescription, l.setup});

    fmt::print("lens_stress: {} rays per lens, seed {}\n", options.rays, options.seed);
    std::vector<bench::StressReport> reports;
    bool failed = false;
    for (const auto& job : jobs) {
        const auto t0 = std::chrono::steady_clock::now();
        reports.push_back(bench::run_stress(job.name, job.prescription, job.setup, options));
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        print_report(reports.back(), seconds);
        std::fflush(stdout);
        failed = failed || hard_failure(reports.back());
    }

    fmt::print(
        "\n| lens | rays | passed | NaN/Inf | batch != scalar | not converged | worst "
        "reversibility (mm) | float drift median / max (mm) | float drift median / max (rad) |\n");
    fmt::print("|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& r : reports) {
        const auto& bulk = r.family[static_cast<int>(bench::Family::bulk)];
        fmt::print(
            "| {} | {} | {:.1f} % | {} | {} | {} | {:.1e} | {:.1e} / {:.1e} | {:.1e} / {:.1e} |\n",
            r.lens, r.rays(),
            100.0 * static_cast<double>(r.passed()) / static_cast<double>(r.rays()), r.non_finite,
            r.batch_mismatches, r.not_converged, r.worst_reversibility_mm(),
            bulk.float_position_mm.median, bulk.float_position_mm.max, bulk.float_angle_rad.median,
            bulk.float_angle_rad.max);
    }
    return failed ? 1 : 0;
}
