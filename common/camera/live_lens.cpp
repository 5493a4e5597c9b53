#include "common/camera/live_lens.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <glm/vec2.hpp>

#include "common/color/wavelength_sampling.h"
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

// Traces the points (columns[c], j), c < count, of the lattice from the sensor point (r, 0);
// passed[c] = 1 for rays that get through (the circular stop), stop[c] where they cross the
// stop's plane. bin >= 0 (a spectral lens): at that wavelength bin; else at the d line. Each
// lane of the batched tracer is traced on its own (optics/trace.h), so a point's result does not
// depend on which points share its batch.
void trace_lattice_points(const LiveLens& lens, const Lattice& lattice, double r_mm, int j,
                          const int* columns, int count, std::uint8_t* passed,
                          glm::dvec2* stop = nullptr, int bin = -1) {
    const double qy = lattice.y(j);
    optics::RayBatch batch;
    for (int begin = 0; begin < count; begin += optics::kTraceBatch) {
        const int n = std::min(optics::kTraceBatch, count - begin);
        for (int k = 0; k < n; ++k) {
            batch.ox[k] = r_mm;
            batch.oy[k] = 0.0;
            batch.oz[k] = lens.sensor_z_mm;
            batch.dx[k] = lattice.x(columns[begin + k]) - r_mm;
            batch.dy[k] = qy;
            batch.dz[k] = lens.sampling_plane_z_mm - lens.sensor_z_mm;
            batch.bin[k] = static_cast<std::int16_t>(bin);
        }
        optics::trace_batch_to_object(
            lens.trace_lens, batch, n,
            stop ? optics::StopCrossing::report : optics::StopCrossing::skip,
            bin >= 0 && lens.spectral ? lens.spectral.get() : nullptr);
        for (int k = 0; k < n; ++k) {
            passed[begin + k] = batch.reason[k] == optics::Blocked::none ? 1 : 0;
            if (stop) stop[begin + k] = {batch.stop_x[k], batch.stop_y[k]};
        }
    }
}

// The polygon stop's sectors (see live_lens.h): the polygon's angle alpha against the sensor
// point's azimuth, reduced by its period P = 2 pi / N and its mirror symmetry to [0, P / 2], in
// kShapeSectors sectors of width P / (2 kShapeSectors).
struct PolygonSectors {
    double period_rad = 0.0;
    double width_rad = 0.0;
};

PolygonSectors polygon_sectors(const LiveLens& lens) {
    const double period = 2.0 * std::numbers::pi / lens.aperture.shape.blades;
    return {period, 0.5 * period / kShapeSectors};
}

// The sectors (bit s: sector s) whose polygon, at some angle alpha of the sector, holds a stop
// crossing at angle theta that is inside within half_angle of a vertex direction alpha + k P:
// those the interval [theta - half_angle, theta + half_angle] meets, modulo P.
std::uint8_t sector_bits(const PolygonSectors& sectors, double theta, double half_angle) {
    static_assert(kShapeSectors <= 8, "sector bits fit a byte");
    constexpr std::uint8_t all = static_cast<std::uint8_t>((1u << kShapeSectors) - 1u);
    const double period = sectors.period_rad, w = sectors.width_rad;
    if (half_angle >= 0.5 * period) return all;
    const double t = theta - period * std::floor(theta / period);  // [0, P)
    constexpr double slack = 1e-9;  // rounding: keep a sector whose edge the interval touches
    unsigned bits = 0;
    for (const double shift : {-period, 0.0, period}) {
        const double lo = std::max(t - half_angle + shift - slack, 0.0);
        const double hi = std::min(t + half_angle + shift + slack, 0.5 * period);
        if (lo > hi) continue;
        const int s0 = std::min(kShapeSectors - 1, static_cast<int>(lo / w));
        const int s1 = std::min(kShapeSectors - 1, static_cast<int>(hi / w));
        bits |= (2u << s1) - (1u << s0);
    }
    return static_cast<std::uint8_t>(bits & all);
}

// What open_points may leave untraced: a point's only use is what it adds to the result, so a
// point that cannot add anything is skipped (the results are exactly those of tracing every
// point at every radius and wavelength).
//   box:   the coarse probe, whose result is the bounding box of the open points (x range, top
//          y): a point inside the box of the points already found open adds nothing.
//   cells: the fine lattice, whose result is the grid cells with an open point (grids_of): a
//          point whose every cell is already open (for a polygon stop: in every sector) adds
//          nothing.
// In both, a point already open (a polygon stop: in every sector) is not traced again.
enum class Probe { box, cells };

// Which lattice points let rays through from any of the sensor radii [r0, r1]: `open` for the
// circular stop and, when `sector_open` is given (polygon stops), per point the sector bits of
// the polygon sectors its stop crossing is inside of -- up to the points `probe` skips. The
// circle's region of a sensor point on the +x axis is symmetric in y, and so are the stop
// crossings (mirrored), so only rows with y >= 0 are traced. Rows in parallel, the radii and
// wavelengths one after the other (each skips what the earlier ones opened).
void open_points(const LiveLens& lens, const Lattice& lattice, double r0_mm, double r1_mm,
                 Probe probe, std::vector<std::uint8_t>& open,
                 std::vector<std::uint8_t>* sector_open) {
    const size_t points = static_cast<size_t>(lattice.nx) * lattice.ny;
    open.assign(points, 0);
    if (sector_open) sector_open->assign(points, 0);
    const PolygonSectors sectors = sector_open ? polygon_sectors(lens) : PolygonSectors{};
    // inside the polygon's inscribed circle a point is inside at every angle: no trigonometry
    const double inscribed_sq = lens.aperture.edge_mm * lens.aperture.edge_mm;
    constexpr std::uint8_t all = static_cast<std::uint8_t>((1u << kShapeSectors) - 1u);
    // a point is done when nothing traced at it could add to it
    const auto done = [&](size_t p) {
        return open[p] && (!sector_open || (*sector_open)[p] == all);
    };
    // cells: which cells are done, as of the start of each radius and wavelength
    const int cells_x = (lattice.nx - 1) / kSub, cells_y = (lattice.ny - 1) / kSub;
    std::vector<std::uint8_t> cell_done;
    // a spectral lens: the union over the probe wavelengths (live_lens.h), else the d line
    std::vector<int> bins{-1};
    if (lens.spectral) {
        bins.clear();
        for (const double lambda_nm : kPupilWavelengthsNm)
            bins.push_back(color::nearest_bin(lambda_nm));
    }
    for (size_t q = 0; q < bins.size() * kRadiiPerBand; ++q) {
        const int bin = bins[q / kRadiiPerBand];
        const int k = static_cast<int>(q % kRadiiPerBand);
        const double r = r0_mm + (r1_mm - r0_mm) * k / (kRadiiPerBand - 1);
        // what the earlier radii and wavelengths found: the box of open points, the done cells
        double x_min = 0.0, x_max = -1.0, y_max = -1.0;  // empty
        if (probe == Probe::box) {
            for (int j = lattice.ny / 2; j < lattice.ny; ++j)
                for (int i = 0; i < lattice.nx; ++i)
                    if (open[static_cast<size_t>(j) * lattice.nx + i]) {
                        const double x = lattice.x(i), y = lattice.y(j);
                        if (x_max < x_min) x_min = x_max = x;
                        x_min = std::min(x_min, x);
                        x_max = std::max(x_max, x);
                        y_max = std::max(y_max, y);
                    }
        } else if (q > 0) {
            cell_done.assign(static_cast<size_t>(cells_x) * cells_y, 0);
            tbb::parallel_for(0, cells_y, [&](int cy) {
                for (int cx = 0; cx < cells_x; ++cx) {
                    bool any = false;
                    unsigned bits = 0;
                    for (int sy = 0; sy <= kSub; ++sy)
                        for (int sx = 0; sx <= kSub; ++sx) {
                            const size_t p =
                                static_cast<size_t>(cy * kSub + sy) * lattice.nx + cx * kSub + sx;
                            any = any || open[p];
                            if (sector_open) bits |= (*sector_open)[p];
                        }
                    cell_done[static_cast<size_t>(cy) * cells_x + cx] =
                        any && (!sector_open || bits == all);
                }
            });
        }
        // cells: point (i, j) lies in the cells (i - 1) / kSub .. i / kSub (clamped) of each axis
        const auto cells_done = [&](int i, int j) {
            if (cell_done.empty()) return false;
            const int cx0 = std::max(0, (i - 1) / kSub), cx1 = std::min(cells_x - 1, i / kSub);
            const int cy0 = std::max(0, (j - 1) / kSub), cy1 = std::min(cells_y - 1, j / kSub);
            for (int cy = cy0; cy <= cy1; ++cy)
                for (int cx = cx0; cx <= cx1; ++cx)
                    if (!cell_done[static_cast<size_t>(cy) * cells_x + cx]) return false;
            return true;
        };
        const auto trace_row = [&](int j) {
            const size_t up = static_cast<size_t>(j) * lattice.nx;
            const size_t down = static_cast<size_t>(lattice.ny - 1 - j) * lattice.nx;
            const double y = lattice.y(j);
            int columns[kPupilGridCells * kSub + 1];
            std::uint8_t passed[kPupilGridCells * kSub + 1];
            glm::dvec2 stop[kPupilGridCells * kSub + 1];
            static_assert(kPupilGridCells * kSub + 1 >= kCoarsePoints);
            int count = 0;
            for (int i = 0; i < lattice.nx; ++i) {
                if (done(up + i) && done(down + i)) continue;
                if (probe == Probe::box && !sector_open && x_min <= lattice.x(i) &&
                    lattice.x(i) <= x_max && y <= y_max)
                    continue;
                // the mirrored point's cells too: a polygon's sector bits are mirrored there
                if (probe == Probe::cells && cells_done(i, j) && cells_done(i, lattice.ny - 1 - j))
                    continue;
                columns[count++] = i;
            }
            trace_lattice_points(lens, lattice, r, j, columns, count, passed,
                                 sector_open ? stop : nullptr, bin);
            for (int c = 0; c < count; ++c) {
                if (!passed[c]) continue;
                const int i = columns[c];
                open[up + i] = 1;
                open[down + i] = 1;
                if (!sector_open) continue;
                std::uint8_t* bits = sector_open->data();
                const double rho_sq = stop[c].x * stop[c].x + stop[c].y * stop[c].y;
                if (rho_sq <= inscribed_sq) {
                    bits[up + i] = bits[down + i] = all;
                    continue;
                }
                const double half_angle =
                    optics::polygon_half_angle_rad(lens.aperture, std::sqrt(rho_sq));
                if (half_angle < -1e-9) continue;
                const double theta = std::atan2(stop[c].y, stop[c].x);
                bits[up + i] |= sector_bits(sectors, theta, half_angle);
                bits[down + i] |= sector_bits(sectors, -theta, half_angle);  // the mirror
            }
        };
        // rows in parallel: row j writes only rows j and ny - 1 - j
        tbb::parallel_for(tbb::blocked_range<int>(lattice.ny / 2, lattice.ny, 8),
                          [&](const tbb::blocked_range<int>& rows) {
                              for (int j = rows.begin(); j < rows.end(); ++j) trace_row(j);
                          });
    }
}

// The grids of a fine lattice's open points: grid b holds the cells of which any lattice point
// in the cell or on its border has bit b set in `open` (the circle: bit 0 of a 0/1 array).
void grids_of(const Lattice& fine, const std::uint8_t* open, PupilGrid* grids, int count) {
    for (int b = 0; b < count; ++b) {
        PupilGrid& grid = grids[b];
        grid.open_cells.reserve(kPupilGridCells * kPupilGridCells);
        grid.x0_mm = fine.x0_mm;
        grid.y0_mm = fine.y0_mm;
        grid.cell_w_mm = (fine.x1_mm - fine.x0_mm) / kPupilGridCells;
        grid.cell_h_mm = (fine.y1_mm - fine.y0_mm) / kPupilGridCells;
    }
    for (int cy = 0; cy < kPupilGridCells; ++cy)
        for (int cx = 0; cx < kPupilGridCells; ++cx) {
            unsigned bits = 0;
            for (int sy = 0; sy <= kSub; ++sy)
                for (int sx = 0; sx <= kSub; ++sx)
                    bits |= open[static_cast<size_t>(cy * kSub + sy) * fine.nx + cx * kSub + sx];
            for (int b = 0; b < count; ++b)
                if (bits & (1u << b))
                    grids[b].open_cells.push_back(
                        static_cast<std::uint16_t>(cy * kPupilGridCells + cx));
        }
    for (int b = 0; b < count; ++b) {
        grids[b].open_cells.shrink_to_fit();
        grids[b].open_area_mm2 = static_cast<double>(grids[b].open_cells.size()) *
                                 grids[b].cell_w_mm * grids[b].cell_h_mm;
    }
}

// The pupil grids of the band of sensor radii [r0, r1]: a coarse probe over the whole square
// finds the box where rays get through, a fine lattice over that box finds the open cells of
// the circular stop, and (`sectors` given: a polygon stop) of each polygon sector.
PupilGrid make_pupil_grid(const LiveLens& lens, double r0_mm, double r1_mm,
                          PupilGrid* sectors = nullptr) {
    const double e = lens.probe_extent_mm;
    Lattice coarse{-e, -e, e, e, kCoarsePoints, kCoarsePoints};
    std::vector<std::uint8_t> coarse_open;
    open_points(lens, coarse, r0_mm, r1_mm, Probe::box, coarse_open, nullptr);
    double x_min = e, x_max = -e, y_max = -1.0;
    for (int j = 0; j < coarse.ny; ++j)
        for (int i = 0; i < coarse.nx; ++i)
            if (coarse_open[static_cast<size_t>(j) * coarse.nx + i]) {
                x_min = std::min(x_min, coarse.x(i));
                x_max = std::max(x_max, coarse.x(i));
                y_max = std::max(y_max, coarse.y(j));
            }
    if (y_max < 0.0) return PupilGrid{};  // nothing gets through: every sample here is blocked
    // one coarse step of margin: the probe may fall just inside the region's rim
    const double step = 2.0 * e / (kCoarsePoints - 1);
    Lattice fine{std::max(-e, x_min - step), -std::min(e, y_max + step),
                 std::min(e, x_max + step),  std::min(e, y_max + step),
                 kPupilGridCells * kSub + 1, kPupilGridCells * kSub + 1};
    std::vector<std::uint8_t> fine_open, sector_open;
    open_points(lens, fine, r0_mm, r1_mm, Probe::cells, fine_open,
                sectors ? &sector_open : nullptr);
    if (sectors) grids_of(fine, sector_open.data(), sectors, kShapeSectors);
    PupilGrid circle;
    grids_of(fine, fine_open.data(), &circle, 1);
    return circle;
}

// On-axis sensor irradiance for radiance 1: the midpoint rule over a fine lattice of the
// centre band's box, sum of cos^4(theta) / dz^2 dA over the points whose rays get through.
double on_axis_irradiance(const LiveLens& lens, const PupilGrid& centre) {
    constexpr int n = 512;
    const double w = centre.cell_w_mm * kPupilGridCells / n;
    const double h = centre.cell_h_mm * kPupilGridCells / n;
    Lattice mid{centre.x0_mm + 0.5 * w,
                centre.y0_mm + 0.5 * h,
                centre.x0_mm + (n - 0.5) * w,
                centre.y0_mm + (n - 0.5) * h,
                n,
                n};
    // rows traced in parallel, then summed in order (the same sum, bit for bit, for any threads)
    std::vector<std::uint8_t> passed(static_cast<size_t>(n) * n);
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 8), [&](const tbb::blocked_range<int>& rows) {
        int columns[n];
        for (int i = 0; i < n; ++i) columns[i] = i;
        for (int j = rows.begin(); j < rows.end(); ++j)
            trace_lattice_points(lens, mid, 0.0, j, columns, n,
                                 passed.data() + static_cast<size_t>(j) * n);
    });
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;
    double sum = 0.0;
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            if (!passed[static_cast<size_t>(j) * n + i]) continue;
            const double cos2 = dz * dz / (mid.x(i) * mid.x(i) + mid.y(j) * mid.y(j) + dz * dz);
            sum += cos2 * cos2;
        }
    return sum * w * h / (dz * dz);
}

// The polygon sector of a sensor point at azimuth phi (live_lens.h), without trigonometry (it
// runs per camera sample): with z = e^(i (phi - rotation)), z^N = e^(i N (phi - rotation)) has
// the angle N phi' with phi' = phi - rotation reduced to [-P / 2, P / 2); alpha = -phi', so
// `mirror` (alpha < 0) is sin(N phi') > 0 and the sector is where |N phi'| = acos(cos(N phi'))
// falls among the sectors' edges k pi / kShapeSectors (cosines compared: no acos either). The
// grids' sectors overlap by 1e-9 rad (sector_bits), far more than this rounds.
int polygon_sector(const LiveLens& lens, double cos_phi, double sin_phi, bool& mirror) {
    static const auto edges = [] {  // cos(k pi / K), k = 1 .. K - 1, decreasing
        std::array<double, kShapeSectors - 1> c{};
        for (int k = 1; k < kShapeSectors; ++k)
            c[k - 1] = std::cos(k * std::numbers::pi / kShapeSectors);
        return c;
    }();
    const double cr = lens.aperture.cos_rotation, sr = lens.aperture.sin_rotation;
    double zx = cos_phi * cr + sin_phi * sr, zy = sin_phi * cr - cos_phi * sr;  // e^(i phi')
    double wx = 1.0, wy = 0.0;                                                  // z^N by squaring
    for (int n = lens.aperture.shape.blades; n > 0; n >>= 1) {
        if (n & 1) {
            const double x = wx * zx - wy * zy;
            wy = wx * zy + wy * zx;
            wx = x;
        }
        const double x = zx * zx - zy * zy;
        zy = 2.0 * zx * zy;
        zx = x;
    }
    mirror = wy > 0.0;
    int sector = 0;
    for (const double edge : edges) sector += wx < edge ? 1 : 0;
    return sector;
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
        return tl::unexpected(fmt::format(
            "focus distance must be a positive number of metres, got {}", setup.focus_m));

    auto loaded = optics::load_lens(setup.lens_path);
    if (!loaded) return tl::unexpected(loaded.error());
    lens.prescription = std::move(*loaded);

    // Aperture: a diaphragm diameter, or the diameter that reaches an f-number.
    if (setup.aperture_mm && setup.fstop)
        return tl::unexpected(
            std::string("give the aperture as a diameter or as an f-number, not both"));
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

    // The stop's shape: the lens file's, with the scene's / command line's overrides.
    auto shape = optics::apply_aperture_overrides(lens.prescription.stop_shape, setup.aperture);
    if (!shape) return tl::unexpected(shape.error());
    lens.prescription.stop_shape = std::move(*shape);
    if (const auto d = optics::diaphragm_index(lens.prescription)) {
        auto compiled = optics::make_aperture_shape(
            lens.prescription.stop_shape, lens.prescription.surfaces[*d].aperture_diameter_mm);
        if (!compiled) return tl::unexpected(compiled.error());
        lens.aperture = std::move(*compiled);
    }

    auto analysed = optics::analyze(lens.prescription);
    if (!analysed) return tl::unexpected(analysed.error());
    lens.optics = *analysed;
    auto focus = optics::focus(lens.optics, setup.focus_m);
    if (!focus) return tl::unexpected(focus.error());
    lens.sensor_z_mm = focus->sensor_z_mm;

    lens.trace_lens = optics::make_trace_lens<double>(lens.prescription);
    // spectral: only a lens that disperses (else the note is the caller's: it renders RGB)
    if (setup.spectral && optics::is_dispersive(lens.prescription))
        lens.spectral = std::make_shared<const optics::SpectralIndexTable>(
            optics::make_spectral_index_table(lens.prescription));
    lens.sampling_plane_z_mm = optics::last_vertex_z_mm(lens.prescription);
    lens.field_radius_mm = 0.5 * std::hypot(setup.sensor_width_mm, setup.sensor_height_mm);
    // Rays through the rear element cross its vertex plane well inside twice its semi-aperture.
    lens.probe_extent_mm = lens.prescription.surfaces.back().aperture_diameter_mm;
    lens.bands.assign(kRadialBands, PupilGrid{});  // no open cells yet: every sample blocked
    lens.weight_scale = 0.0;
    return lens;
}

std::size_t shaped_band_count(const LiveLens& lens) {
    const bool polygon =
        lens.aperture.shape.kind == optics::StopShapeKind::polygon && !lens.aperture.circle;
    return polygon ? lens.bands.size() * kShapeSectors : 0;
}

tl::expected<void, std::string> add_pupil_grids(LiveLens& lens) {
    lens.bands.assign(kRadialBands, PupilGrid{});
    lens.shaped_bands.assign(shaped_band_count(lens), PupilGrid{});
    const bool polygon = !lens.shaped_bands.empty();
    tbb::parallel_for(0, kRadialBands, [&](int b) {
        lens.bands[b] = make_pupil_grid(
            lens, lens.field_radius_mm * b / kRadialBands,
            lens.field_radius_mm * (b + 1) / kRadialBands,
            polygon ? &lens.shaped_bands[static_cast<size_t>(b) * kShapeSectors] : nullptr);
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
    const std::uint32_t pixel =
        static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(s.width) +
        static_cast<std::uint32_t>(x);
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;  // < 0

    optics::RayBatch batch;
    double weight[optics::kTraceBatch];
    const optics::SpectralIndexTable* spectral = lens.spectral.get();
    for (int begin = 0; begin < count; begin += optics::kTraceBatch) {
        const int n = std::min(optics::kTraceBatch, count - begin);
        if (spectral)  // each sample's wavelength: stratified over the pixel's samples
            for (int k = 0; k < n; ++k)
                batch.bin[k] = static_cast<std::int16_t>(
                    color::sample_wavelength(
                        color::stratified_wavelength_u(
                            {seed, pixel, sample_begin + static_cast<std::uint32_t>(begin + k)}))
                        .bin);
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
            const PupilGrid* sampled = &lens.bands[band];
            bool mirror = false;
            if (!lens.shaped_bands.empty()) {  // a polygon stop: the grid of its angle's sector
                const int sector =
                    polygon_sector(lens, r > 0.0 ? p.x / r : 1.0, r > 0.0 ? p.y / r : 0.0, mirror);
                sampled = &lens.shaped_bands[static_cast<size_t>(band) * kShapeSectors + sector];
            }
            const PupilGrid& grid = *sampled;
            if (grid.open_cells.empty()) {  // no ray gets through from here
                weight[k] = 0.0;
                batch.ox[k] = p.x, batch.oy[k] = p.y, batch.oz[k] = lens.sensor_z_mm;
                batch.dx[k] = 0.0, batch.dy[k] = 0.0, batch.dz[k] = dz;
                continue;
            }
            // pupil point: uniform over the band's open cells, then rotated to p's azimuth
            const double pick =
                rng.uniform(sampling::dim::lens_u) * static_cast<double>(grid.open_cells.size());
            const size_t index = std::min(grid.open_cells.size() - 1, static_cast<size_t>(pick));
            const double fx = pick - static_cast<double>(index);
            const double fy = rng.uniform(sampling::dim::lens_v);
            const int cx = static_cast<int>(grid.open_cells[index] % kPupilGridCells);
            const int cy = static_cast<int>(grid.open_cells[index] / kPupilGridCells);
            const double qx = grid.x0_mm + (cx + fx) * grid.cell_w_mm;
            double qy = grid.y0_mm + (cy + fy) * grid.cell_h_mm;
            if (mirror) qy = -qy;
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
        // the stop crossings only for a shaped stop: a circle's rays are traced as without them
        optics::trace_batch_to_object(
            lens.trace_lens, batch, n,
            lens.aperture.circle ? optics::StopCrossing::skip : optics::StopCrossing::report,
            spectral);
        for (int k = 0; k < n; ++k) {
            CameraRay& ray = out[begin + k];
            ray.wavelength_nm = 0.0f;
            double w = weight[k];
            // the stop's shape where the ray crossed it (a circle: nothing to test)
            if (!lens.aperture.circle && batch.reason[k] == optics::Blocked::none)
                w *= optics::aperture_transmission(lens.aperture, batch.stop_x[k], batch.stop_y[k]);
            // a ray leaving the front element with dz >= 0 (a grazing exit, trace.h) turns back
            // past the lens: blocked (camera_ray.h: every camera ray has d.z < 0)
            if (batch.reason[k] != optics::Blocked::none || w == 0.0 ||
                !(static_cast<float>(batch.dz[k]) < 0.0f)) {
                ray = CameraRay{};
                continue;
            }
            ray.o_mm = glm::vec3(static_cast<float>(batch.ox[k]), static_cast<float>(batch.oy[k]),
                                 static_cast<float>(batch.oz[k]));
            ray.d = glm::vec3(static_cast<float>(batch.dx[k]), static_cast<float>(batch.dy[k]),
                              static_cast<float>(batch.dz[k]));
            ray.weight = static_cast<float>(w);
            // the bin's wavelength (an integer nm: exact in float32)
            if (spectral)
                ray.wavelength_nm = static_cast<float>(color::wavelength_nm(batch.bin[k]));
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
