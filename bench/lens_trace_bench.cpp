// Throughput of the exact lens tracer on one core: scalar double, scalar float and the batched
// (SoA, vectorised) double tracer, for each reference lens. items_per_second counts every ray
// traced, blocked ones included. Rays: sensor points over the lens's image circle aimed over its
// rear aperture (bench/lens_rays.h), a realistic mix of passing and vignetted rays; the
// `passed` counter says which share got through.
//
//   build/bin/lens_trace_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "bench/lens_rays.h"
#include "common/optics/trace.h"

using namespace lensbake;

namespace {

constexpr std::size_t kRays = std::size_t{1} << 16;  // per iteration; 6 MB of rays, in L2/L3

struct BenchLens {
    std::string name;
    optics::TraceLens<double> lens_d;
    optics::TraceLens<float> lens_f;
    std::vector<optics::LensRay<double>> rays_d;
    std::vector<optics::LensRay<float>> rays_f;
    std::vector<optics::RayBatch> batches;  // the same rays, kTraceBatch per batch
    double passed_fraction = 0.0;
};

std::unique_ptr<BenchLens> make_bench_lens(const std::string& file) {
    const auto loaded = bench::load_with_setup(bench::reference_lens_path(file));
    if (!loaded) {
        fmt::print(stderr, "lens_trace_bench: {}\n", loaded.error());
        return nullptr;
    }
    auto b = std::make_unique<BenchLens>();
    b->name = file.substr(0, file.rfind('.'));
    b->lens_d = optics::make_trace_lens<double>(loaded->prescription);
    b->lens_f = optics::make_trace_lens<float>(loaded->prescription);
    b->rays_d = bench::sensor_rays(loaded->setup, kRays, 2024);
    std::size_t passed = 0;
    for (const auto& r : b->rays_d) {
        optics::LensRay<float> f;
        f.o = glm::vec3(r.o);
        f.d = glm::vec3(r.d);
        b->rays_f.push_back(f);
        passed += optics::trace_to_object(b->lens_d, r).passed();
    }
    b->passed_fraction = static_cast<double>(passed) / kRays;
    b->batches.resize(kRays / optics::kTraceBatch);
    for (std::size_t i = 0; i < kRays; ++i)
        optics::set_lane(b->batches[i / optics::kTraceBatch],
                         static_cast<int>(i % optics::kTraceBatch), b->rays_d[i]);
    return b;
}

void finish(benchmark::State& state, const BenchLens& b) {
    state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * kRays));
    state.counters["passed"] = b.passed_fraction;
}

void scalar_double(benchmark::State& state, const BenchLens* b) {
    for (auto _ : state) {
        for (const auto& r : b->rays_d) {
            auto result = optics::trace_to_object(b->lens_d, r);
            benchmark::DoNotOptimize(result);
        }
    }
    finish(state, *b);
}

void scalar_float(benchmark::State& state, const BenchLens* b) {
    for (auto _ : state) {
        for (const auto& r : b->rays_f) {
            auto result = optics::trace_to_object(b->lens_f, r);
            benchmark::DoNotOptimize(result);
        }
    }
    finish(state, *b);
}

void batched_double(benchmark::State& state, const BenchLens* b) {
    // the batch is traced in place: each one is copied into a work batch first, as a renderer
    // fills a batch from its samples
    optics::RayBatch work;
    for (auto _ : state) {
        for (const auto& batch : b->batches) {
            work = batch;
            optics::trace_batch_to_object(b->lens_d, work);
            benchmark::DoNotOptimize(work);
            benchmark::ClobberMemory();
        }
    }
    finish(state, *b);
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::unique_ptr<BenchLens>> lenses;
    for (const char* file : bench::kReferenceLenses) {
        auto b = make_bench_lens(file);
        if (!b) return 1;
        lenses.push_back(std::move(b));
    }
    for (const auto& b : lenses) {
        benchmark::RegisterBenchmark(("scalar_double/" + b->name).c_str(), scalar_double, b.get())
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("scalar_float/" + b->name).c_str(), scalar_float, b.get())
            ->Unit(benchmark::kMillisecond);
        benchmark::RegisterBenchmark(("batched_double/" + b->name).c_str(), batched_double, b.get())
            ->Unit(benchmark::kMillisecond);
    }
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
