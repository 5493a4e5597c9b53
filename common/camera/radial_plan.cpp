#include "common/camera/radial_plan.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "common/color/wavelength_sampling.h"
#include "common/optics/trace.h"
#include "common/sampling/random.h"

namespace lensbake::camera {

RadialPlan make_radial_plan(const LensSetup& s, int spp) {
    RadialPlan plan;
    const double pitch_mm = std::min(s.sensor_width_mm / s.width, s.sensor_height_mm / s.height);
    plan.bin_width_mm = std::min(kRadialBinMaxWidthMm, 0.25 * pitch_mm);
    const double corner_mm = 0.5 * std::hypot(s.sensor_width_mm, s.sensor_height_mm);
    plan.bin_count = static_cast<std::uint32_t>(std::ceil(corner_mm / plan.bin_width_mm));
    plan.bundle_size =
        static_cast<std::uint32_t>(std::clamp(spp, kRadialBundleMin, kRadialBundleMax));
    return plan;
}

// The pupil pick is live_lens_rays's, for a sensor point on the +x axis (no rotation), with the
// bundle entry's own sample key.
void radial_bundle_entries(const LiveLens& lens, const RadialPlan& plan, std::uint64_t seed,
                           std::uint32_t bin, std::uint32_t entry_begin, int count,
                           RadialEntry* out) {
    const double r = radial_bin_centre_mm(plan, bin);
    const int band_count = static_cast<int>(lens.bands.size());
    const int band =
        std::min(band_count - 1, static_cast<int>(r / lens.field_radius_mm * band_count));
    const PupilGrid& grid = lens.bands[static_cast<size_t>(band)];
    if (grid.open_cells.empty()) {  // no ray gets through from this radius
        std::fill(out, out + count, RadialEntry{});
        return;
    }
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;  // < 0
    optics::RayBatch batch;
    double weight[optics::kTraceBatch];
    for (int begin = 0; begin < count; begin += optics::kTraceBatch) {
        const int n = std::min(optics::kTraceBatch, count - begin);
        for (int k = 0; k < n; ++k) {
            const sampling::SampleKey key{seed, bin,
                                          entry_begin + static_cast<std::uint32_t>(begin + k)};
            const double pick =
                sampling::uniform(key, kBundleDimU) * static_cast<double>(grid.open_cells.size());
            const size_t index = std::min(grid.open_cells.size() - 1, static_cast<size_t>(pick));
            const double fx = pick - static_cast<double>(index);
            const double fy = sampling::uniform(key, kBundleDimV);
            const int cx = static_cast<int>(grid.open_cells[index] % kPupilGridCells);
            const int cy = static_cast<int>(grid.open_cells[index] / kPupilGridCells);
            const double qx = grid.x0_mm + (cx + fx) * grid.cell_w_mm;
            const double qy = grid.y0_mm + (cy + fy) * grid.cell_h_mm;
            batch.ox[k] = r;
            batch.oy[k] = 0.0;
            batch.oz[k] = lens.sensor_z_mm;
            batch.dx[k] = qx - r;
            batch.dy[k] = qy;
            batch.dz[k] = dz;
            // spectral: the entry's wavelength, stratified over the bundle's entries
            if (lens.spectral)
                batch.bin[k] = static_cast<std::int16_t>(
                    color::sample_wavelength(color::stratified_wavelength_u(key)).bin);
            // irradiance estimator, as live_lens_rays: cos^4(theta) * area / dz^2
            const double len2 = batch.dx[k] * batch.dx[k] + batch.dy[k] * batch.dy[k] + dz * dz;
            const double cos2 = dz * dz / len2;
            weight[k] = cos2 * cos2 * grid.open_area_mm2 / (dz * dz) * lens.weight_scale;
        }
        optics::trace_batch_to_object(lens.trace_lens, batch, n, optics::StopCrossing::report,
                                      lens.spectral.get());
        for (int k = 0; k < n; ++k) {
            RadialEntry& entry = out[begin + k];
            CameraRay& ray = entry.ray;
            // a ray leaving the front element with dz >= 0 turns back past the lens: blocked
            // (camera_ray.h: every camera ray travels toward the object, d.z < 0)
            if (batch.reason[k] != optics::Blocked::none || weight[k] == 0.0 ||
                !(static_cast<float>(batch.dz[k]) < 0.0f)) {
                entry = RadialEntry{};
                continue;
            }
            entry.stop_x_mm = static_cast<float>(batch.stop_x[k]);
            entry.stop_y_mm = static_cast<float>(batch.stop_y[k]);
            ray.o_mm = glm::vec3(static_cast<float>(batch.ox[k]), static_cast<float>(batch.oy[k]),
                                 static_cast<float>(batch.oz[k]));
            ray.d = glm::vec3(static_cast<float>(batch.dx[k]), static_cast<float>(batch.dy[k]),
                              static_cast<float>(batch.dz[k]));
            ray.weight = static_cast<float>(weight[k]);
            ray.wavelength_nm =
                lens.spectral ? static_cast<float>(color::wavelength_nm(batch.bin[k])) : 0.0f;
        }
    }
}

void radial_bundle_entries(const LiveLens& lens, const RadialPlan& plan, std::uint64_t seed,
                           std::uint32_t bin, std::uint32_t entry_begin, int count,
                           CameraRay* out) {
    std::vector<RadialEntry> entries(static_cast<size_t>(std::max(count, 0)));
    radial_bundle_entries(lens, plan, seed, bin, entry_begin, count, entries.data());
    for (int k = 0; k < count; ++k) out[k] = entries[static_cast<size_t>(k)].ray;
}

LiveRadialLens::LiveRadialLens(const LiveLens& lens, int spp, std::uint64_t seed)
    : lens_(&lens),
      plan_(make_radial_plan(lens.setup, spp)),
      seed_(seed),
      once_(new std::once_flag[plan_.bin_count]),
      ready_(new std::atomic<bool>[plan_.bin_count]),
      bundles_(plan_.bin_count) {
    for (std::uint32_t b = 0; b < plan_.bin_count; ++b)
        ready_[b].store(false, std::memory_order_relaxed);
}

const RadialEntry* LiveRadialLens::bundle(std::uint32_t bin) const {
    assert(bin < plan_.bin_count);
    if (!ready_[bin].load(std::memory_order_acquire)) {  // first use: compute, once
        std::call_once(once_[bin], [&] {
            std::vector<RadialEntry> entries(plan_.bundle_size);
            radial_bundle_entries(*lens_, plan_, seed_, bin, 0, static_cast<int>(plan_.bundle_size),
                                  entries.data());
            bundles_[bin] = std::move(entries);
            ready_[bin].store(true, std::memory_order_release);
        });
    }
    return bundles_[bin].data();
}

void live_radial_rays(const LiveRadialLens& lens, int x, int y, std::uint32_t sample_begin,
                      int count, CameraRay* out) {
    radial_plan_rays_prefetched(lens.lens().setup, lens.plan(), lens.lens().aperture, lens.seed(),
                                x, y, sample_begin, count, out,
                                [&](std::uint32_t bin, std::uint32_t entry) -> const RadialEntry& {
                                    return lens.bundle(bin)[entry];
                                });
}

}  // namespace lensbake::camera
