#include "common/camera/live_lens.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <glm/vec2.hpp>
#include <tbb/parallel_for.h>

#include "common/optics/lens_file.h"
#include "common/sampling/random.h"

namespace lensbake::camera {

namespace {

constexpr int kRadialBands = 64;   // bands of sensor radius over half the sensor diagonal
constexpr int kSub = 2;            // lattice points per cell side (plus the far corner)
constexpr int kRadiiPerBand = 3;   // sensor radii probed per band, both ends included
constexpr int kCoarsePoints = 65;  // lattice points per side of the coarse probe

// Points of an axis-aligned lattice on the sampling plane.
struct Lattice {
    double x0_mm = 0.0, y0_mm = 0.0, x1_mm = 0.0, y1_mm = 0.0;
    int nx = 2, ny = 2;
    double x(int i) const { return x0_mm + (x1_mm - x0_mm) * i / (nx - 1); }
    double y(int j) const { return y0_mm + (y1_mm - y0_mm) * j / (ny - 1); }
};

// Traces lattice row j from the sensor point (r, 0); passed[i] = 1 for rays that get through.
void trace_lattice_row(const LiveLens& lens, const Lattice& lattice, double r_mm, int j,
                       std::vector<std::uint8_t>& passed) {
    passed.assign(static_cast<size_t>(lattice.nx), 0);
    const double qy = lattice.y(j);
    optics::RayBatch batch;
    for (int begin = 0; begin < lattice.nx; begin += optics::kTraceBatch) {
        const int count = std::min(optics::kTraceBatch, lattice.nx - begin);
        for (int k = 0; k < count; ++k) {
            batch.ox[k] = r_mm;
            batch.oy[k] = 0.0;
            batch.oz[k] = lens.sensor_z_mm;
            batch.dx[k] = lattice.x(begin + k) - r_mm;
            batch.dy[k] = qy;
            batch.dz[k] = lens.sampling_plane_z_mm - lens.sensor_z_mm;
        }
        optics::trace_batch_to_object(lens.trace_lens, batch, count);
        for (int k = 0; k < count; ++k)
            passed[begin + k] = batch.reason[k] == optics::Blocked::none ? 1 : 0;
    }
}

// Which points of a lattice symmetric in y let rays through from any of the sensor radii
// [r0, r1]. The region of a sensor point on the +x axis is symmetric in y, so only rows with
// y >= 0 are traced and mirrored.
std::vector<std::uint8_t> open_points(const LiveLens& lens, const Lattice& lattice, double r0_mm,
                                      double r1_mm) {
    std::vector<std::uint8_t> open(static_cast<size_t>(lattice.nx) * lattice.ny, 0);
    std::vector<std::uint8_t> row;
    for (int k = 0; k < kRadiiPerBand; ++k) {
        const double r = r0_mm + (r1_mm - r0_mm) * k / (kRadiiPerBand - 1);
        for (int j = lattice.ny / 2; j < lattice.ny; ++j) {
            trace_lattice_row(lens, lattice, r, j, row);
            for (int i = 0; i < lattice.nx; ++i) {
                if (!row[i]) continue;
                open[static_cast<size_t>(j) * lattice.nx + i] = 1;
                open[static_cast<size_t>(lattice.ny - 1 - j) * lattice.nx + i] = 1;
            }
        }
    }
    return open;
}

// The pupil grid of the band of sensor radii [r0, r1]: a coarse probe over the whole square
// finds the box where rays get through, a fine lattice over that box finds the open cells.
PupilGrid make_pupil_grid(const LiveLens& lens, double r0_mm, double r1_mm) {
    const double e = lens.probe_extent_mm;
    Lattice coarse{-e, -e, e, e, kCoarsePoints, kCoarsePoints};
    const auto coarse_open = open_points(lens, coarse, r0_mm, r1_mm);
    double x_min = e, x_max = -e, y_max = -1.0;
    for (int j = 0; j < coarse.ny; ++j)
        for (int i = 0; i < coarse.nx; ++i)
            if (coarse_open[static_cast<size_t>(j) * coarse.nx + i]) {
                x_min = std::min(x_min, coarse.x(i));
                x_max = std::max(x_max, coarse.x(i));
                y_max = std::max(y_max, coarse.y(j));
            }
    PupilGrid grid;
    if (y_max < 0.0) return grid;  // nothing gets through: every sample here is blocked
    // one coarse step of margin: the probe may fall just inside the region's rim
    const double step = 2.0 * e / (kCoarsePoints - 1);
    Lattice fine{std::max(-e, x_min - step), -std::min(e, y_max + step), std::min(e, x_max + step),
                 std::min(e, y_max + step), kPupilGridCells * kSub + 1, kPupilGridCells * kSub + 1};
    const auto fine_open = open_points(lens, fine, r0_mm, r1_mm);
    grid.x0_mm = fine.x0_mm;
    grid.y0_mm = fine.y0_mm;
    grid.cell_w_mm = (fine.x1_mm - fine.x0_mm) / kPupilGridCells;
    grid.cell_h_mm = (fine.y1_mm - fine.y0_mm) / kPupilGridCells;
    for (int cy = 0; cy < kPupilGridCells; ++cy)
        for (int cx = 0; cx < kPupilGridCells; ++cx) {
            bool open = false;
            for (int sy = 0; sy <= kSub && !open; ++sy)
                for (int sx = 0; sx <= kSub && !open; ++sx)
                    open = fine_open[static_cast<size_t>(cy * kSub + sy) * fine.nx + cx * kSub + sx];
            if (open) grid.open_cells.push_back(static_cast<std::uint32_t>(cy * kPupilGridCells + cx));
        }
    grid.open_area_mm2 = static_cast<double>(grid.open_cells.size()) * grid.cell_w_mm * grid.cell_h_mm;
    return grid;
}

// On-axis sensor irradiance for radiance 1: the midpoint rule over a fine lattice of the
// centre band's box, sum of cos^4(theta) / dz^2 dA over the points whose rays get through.
double on_axis_irradiance(const LiveLens& lens, const PupilGrid& centre) {
    constexpr int n = 512;
    const double w = centre.cell_w_mm * kPupilGridCells / n;
    const double h = centre.cell_h_mm * kPupilGridCells / n;
    Lattice mid{centre.x0_mm + 0.5 * w, centre.y0_mm + 0.5 * h,
                centre.x0_mm + (n - 0.5) * w, centre.y0_mm + (n - 0.5) * h, n, n};
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;
    double sum = 0.0;
    std::vector<std::uint8_t> row;
    for (int j = 0; j < n; ++j) {
        trace_lattice_row(lens, mid, 0.0, j, row);
        for (int i = 0; i < n; ++i) {
            if (!row[i]) continue;
            const double cos2 = dz * dz / (mid.x(i) * mid.x(i) + mid.y(j) * mid.y(j) + dz * dz);
            sum += cos2 * cos2;
        }
    }
    return sum * w * h / (dz * dz);
}

// The sensor point of a film position (u, v) in [0,1]^2, u to the right, v down the image.
glm::dvec2 sensor_point(const LensSetup& s, double u, double v) {
    return {-(u - 0.5) * s.sensor_width_mm, (v - 0.5) * s.sensor_height_mm};
}

}  // namespace

tl::expected<LiveLens, std::string> make_lens_optics(const LensSetup& setup) {
    LiveLens lens;
    lens.setup = setup;
    if (!(setup.sensor_width_mm > 0.0) || !(setup.sensor_height_mm > 0.0))
        return tl::unexpected(std::string("sensor size must be positive"));
    if (setup.width <= 0 || setup.height <= 0)
        return tl::unexpected(std::string("film resolution must be positive"));
    if (!(setup.focus_m > 0.0) || !std::isfinite(setup.focus_m))
        return tl::unexpected(fmt::format("focus distance must be a positive number of metres, got {}",
                                          setup.focus_m));

    auto loaded = optics::load_lens(setup.lens_path);
    if (!loaded) return tl::unexpected(loaded.error());
    lens.prescription = std::move(*loaded);

    // Aperture: a diaphragm diameter, or the diameter that reaches an f-number.
    if (setup.aperture_mm && setup.fstop)
        return tl::unexpected(std::string("give the aperture as a diameter or as an f-number, not both"));
    if (setup.fstop) {
        auto diameter = optics::diaphragm_for_fstop(lens.prescription, *setup.fstop);
        if (!diameter) return tl::unexpected(diameter.error());
        auto stopped = optics::with_diaphragm_diameter(lens.prescription, *diameter);
        if (!stopped) return tl::unexpected(stopped.error());
        lens.prescription = std::move(*stopped);
    } else if (setup.aperture_mm) {
        auto stopped = optics::with_diaphragm_diameter(lens.prescription, *setup.aperture_mm);
        if (!stopped) return tl::unexpected(stopped.error());
        lens.prescription = std::move(*stopped);
    }

    auto analysed = optics::analyze(lens.prescription);
    if (!analysed) return tl::unexpected(analysed.error());
    lens.optics = *analysed;
    auto focus = optics::focus(lens.optics, setup.focus_m);
    if (!focus) return tl::unexpected(focus.error());
    lens.sensor_z_mm = focus->sensor_z_mm;

    lens.trace_lens = optics::make_trace_lens<double>(lens.prescription);
    lens.sampling_plane_z_mm = optics::last_vertex_z_mm(lens.prescription);
    lens.field_radius_mm = 0.5 * std::hypot(setup.sensor_width_mm, setup.sensor_height_mm);
    // Rays through the rear element cross its vertex plane well inside twice its semi-aperture.
    lens.probe_extent_mm = lens.prescription.surfaces.back().aperture_diameter_mm;
    lens.bands.assign(kRadialBands, PupilGrid{});  // no open cells yet: every sample blocked
    lens.weight_scale = 0.0;
    return lens;
}

tl::expected<void, std::string> add_pupil_grids(LiveLens& lens) {
    tbb::parallel_for(0, kRadialBands, [&](int b) {
        lens.bands[b] = make_pupil_grid(lens, lens.field_radius_mm * b / kRadialBands,
                                        lens.field_radius_mm * (b + 1) / kRadialBands);
    });
    if (lens.bands[0].open_cells.empty())
        return tl::unexpected(std::string("no ray from the sensor centre gets through the lens"));
    const double e0 = on_axis_irradiance(lens, lens.bands[0]);
    if (!(e0 > 0.0)) return tl::unexpected(std::string("no light reaches the sensor centre"));
    lens.weight_scale = 1.0 / e0;
    return {};
}

tl::expected<LiveLens, std::string> make_live_lens(const LensSetup& setup) {
    auto lens = make_lens_optics(setup);
    if (!lens) return lens;
    if (auto grids = add_pupil_grids(*lens); !grids) return tl::unexpected(grids.error());
    return lens;
}

void live_lens_rays(const LiveLens& lens, std::uint64_t seed, int x, int y,
                    std::uint32_t sample_begin, int count, CameraRay* out) {
    const LensSetup& s = lens.setup;
    const std::uint32_t pixel = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(s.width) +
                                static_cast<std::uint32_t>(x);
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;  // < 0

    optics::RayBatch batch;
    double weight[optics::kTraceBatch];
    for (int begin = 0; begin < count; begin += optics::kTraceBatch) {
        const int n = std::min(optics::kTraceBatch, count - begin);
        for (int k = 0; k < n; ++k) {
            const sampling::SampleHasher rng(
                {seed, pixel, sample_begin + static_cast<std::uint32_t>(begin + k)});
            // sensor point: uniform in the pixel
            const double u = (x + rng.uniform(sampling::dim::film_x)) / s.width;
            const double v = (y + rng.uniform(sampling::dim::film_y)) / s.height;
            const glm::dvec2 p = sensor_point(s, u, v);
            const double r = std::hypot(p.x, p.y);
            const int band = std::min(kRadialBands - 1,
                                      static_cast<int>(r / lens.field_radius_mm * kRadialBands));
            const PupilGrid& grid = lens.bands[band];
            if (grid.open_cells.empty()) {  // no ray gets through from here
                weight[k] = 0.0;
                batch.ox[k] = p.x, batch.oy[k] = p.y, batch.oz[k] = lens.sensor_z_mm;
                batch.dx[k] = 0.0, batch.dy[k] = 0.0, batch.dz[k] = dz;
                continue;
            }
            // pupil point: uniform over the band's open cells, then rotated to p's azimuth
            const double pick = rng.uniform(sampling::dim::lens_u) *
                                static_cast<double>(grid.open_cells.size());
            const size_t index = std::min(grid.open_cells.size() - 1, static_cast<size_t>(pick));
            const double fx = pick - static_cast<double>(index);
            const double fy = rng.uniform(sampling::dim::lens_v);
            const int cx = static_cast<int>(grid.open_cells[index] % kPupilGridCells);
            const int cy = static_cast<int>(grid.open_cells[index] / kPupilGridCells);
            const double qx = grid.x0_mm + (cx + fx) * grid.cell_w_mm;
            const double qy = grid.y0_mm + (cy + fy) * grid.cell_h_mm;
            const double cos_phi = r > 0.0 ? p.x / r : 1.0;
            const double sin_phi = r > 0.0 ? p.y / r : 0.0;
            const double q_x = cos_phi * qx - sin_phi * qy;
            const double q_y = sin_phi * qx + cos_phi * qy;

            batch.ox[k] = p.x;
            batch.oy[k] = p.y;
            batch.oz[k] = lens.sensor_z_mm;
            batch.dx[k] = q_x - p.x;
            batch.dy[k] = q_y - p.y;
            batch.dz[k] = dz;
            // irradiance estimator: cos^4(theta) * area / dz^2, theta against the axis
            const double len2 = batch.dx[k] * batch.dx[k] + batch.dy[k] * batch.dy[k] + dz * dz;
            const double cos2 = dz * dz / len2;
            weight[k] = cos2 * cos2 * grid.open_area_mm2 / (dz * dz) * lens.weight_scale;
        }
        optics::trace_batch_to_object(lens.trace_lens, batch, n);
        for (int k = 0; k < n; ++k) {
            CameraRay& ray = out[begin + k];
            ray.wavelength_nm = 0.0f;
            if (batch.reason[k] != optics::Blocked::none || weight[k] == 0.0) {
                ray = CameraRay{};
                continue;
            }
            ray.o_mm = glm::vec3(static_cast<float>(batch.ox[k]), static_cast<float>(batch.oy[k]),
                                 static_cast<float>(batch.oz[k]));
            ray.d = glm::vec3(static_cast<float>(batch.dx[k]), static_cast<float>(batch.dy[k]),
                              static_cast<float>(batch.dz[k]));
            ray.weight = static_cast<float>(weight[k]);
        }
    }
}

double wasted_fraction(const LiveLens& lens, std::uint64_t seed, int samples_per_pixel_probe) {
    const int step = 4;
    std::vector<CameraRay> rays(static_cast<size_t>(samples_per_pixel_probe));
    size_t blocked = 0, total = 0;
    for (int y = step / 2; y < lens.setup.height; y += step)
        for (int x = step / 2; x < lens.setup.width; x += step) {
            live_lens_rays(lens, seed, x, y, 0, samples_per_pixel_probe, rays.data());
            for (const CameraRay& r : rays) blocked += r.weight == 0.0f ? 1 : 0;
            total += rays.size();
        }
    return total ? static_cast<double>(blocked) / static_cast<double>(total) : 0.0;
}

}  // namespace lensbake::camera
