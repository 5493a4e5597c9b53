#pragma once
// The realistic camera, traced live: for a pixel sample it picks a sensor point in the pixel
// and a point where rays get through the rear of the lens, traces the lens exactly (batched
// tracer) and returns the ray leaving the front element with its radiometric weight.
//
// Sensor geometry: pixel (x, y), x to the right and y down in the image, maps to the sensor
// point p = (-(u - 0.5) W, (v - 0.5) H, sensor_z) with u = (x + jx) / width, v = (y + jy) /
// height: the lens inverts the image, so this point sees the scene upright and unmirrored.
//
// Pupil sampling: per band of sensor radius, the box where rays get through (found by tracing,
// starting from the rear element's aperture) holds a grid of cells; a cell is open when any of
// its lattice points lets a ray through from some radius of the band. Samples are uniform over
// the open cells, rotated to the sensor point's azimuth (the lens is rotationally symmetric),
// so that few are wasted (wasted_fraction()).
//
// Shaped stops (optics/aperture_shape.h): the tracer reports where each ray crosses the stop and
// the ray's weight is multiplied by the stop's transmission there (0 = blocked). The grids above
// are for the circle of the diaphragm's diameter. A polygon is not rotationally symmetric: the
// region where rays get through from a sensor point at azimuth phi depends on the polygon's
// angle against phi, alpha = rotation - phi, which the polygon repeats every 360 / N degrees and
// mirrors about 0. So a polygon stop has, per band, kShapeSectors grids more, for alpha in the
// sectors of [0, 180 / N] degrees: a cell is open when a lattice point in it lets a ray through
// the circle whose stop crossing lies inside the polygon turned by some alpha of the sector (the
// test is exact over the sector: optics::polygon_half_angle_rad). A sample at azimuth phi uses
// its sector's grid, mirrored in y for alpha < 0. A mask has no symmetry to use: it samples the
// circle's grids, and the samples its dark parts block are wasted.
//
// Weight: the sensor measures irradiance E = integral of L cos^4(theta) / dz^2 over the
// sampling plane; each sample carries cos^4(theta) * area / dz^2 * weight_scale. Exposure is
// calibrated once per set-up: weight_scale is 1 / E_0, E_0 the on-axis irradiance for radiance
// 1, integrated by quadrature over the same plane, so that a uniform radiance L images to L at
// the centre, falls off toward the corners only as the lens vignettes (cos^4, pupil clipping),
// and does not change when the sampling scheme changes. A shaped stop keeps the circle's
// calibration: exposure follows its open area (a hexagon's is 83 % of its circle's).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/camera/camera_ray.h"
#include "common/optics/aperture_shape.h"
#include "common/optics/dispersion.h"
#include "common/optics/paraxial.h"
#include "common/optics/prescription.h"
#include "common/optics/trace.h"

namespace lensbake::camera {

// Everything that fixes the lens's camera rays (also the cache key's lens part).
struct LensSetup {
    std::string lens_path;              // lens file (.lens, pbrt .dat or Zemax .zmx)
    double focus_m = 2.0;               // object distance from the sensor plane, metres
    std::optional<double> aperture_mm;  // diaphragm diameter; unset = as in the file
    std::optional<double> fstop;        // or the f-number to reach (exclusive with aperture_mm)
    double sensor_width_mm = 36.0;
    double sensor_height_mm = 24.0;
    int width = 200;  // pixels
    int height = 200;
    optics::ApertureOverrides aperture;  // the stop's shape over the lens file's (scene, options)
    bool spectral = false;  // trace each sample at its own wavelength (a lens with dispersion)
};

// Where rays from one radial band of sensor points get through: a grid of cells over a box on
// the sampling plane (for a sensor point on the +x axis; rotated to the point's azimuth), of
// which only the open cells are sampled.
struct PupilGrid {
    double x0_mm = 0.0, y0_mm = 0.0;          // lower corner of the box
    double cell_w_mm = 0.0, cell_h_mm = 0.0;  // cell size
    std::vector<std::uint16_t> open_cells;    // cy * kPupilGridCells + cx (16 bits: fewer cache
                                              // misses per sample, the grids are read at random)
    double open_area_mm2 = 0.0;
};
inline constexpr int kPupilGridCells = 128;  // cells per side of each band's grid
static_assert(kPupilGridCells * kPupilGridCells <= 65536, "cell indices fit 16 bits");
inline constexpr int kShapeSectors = 8;  // polygon stops: grids per band (see the top)

struct LiveLens {
    LensSetup setup;
    optics::Prescription prescription;  // with the diaphragm as set up
    optics::GaussianOptics optics;      // paraxial analysis of that prescription
    optics::TraceLens<double> trace_lens;
    double sensor_z_mm = 0.0;             // sensor plane in camera (lens) space
    double sampling_plane_z_mm = 0.0;     // plane of the pupil grids (the rear vertex)
    double probe_extent_mm = 0.0;         // half-size of the square where any ray gets through
    double field_radius_mm = 0.0;         // half the sensor diagonal
    double weight_scale = 0.0;            // 1 / (on-axis sensor irradiance for radiance 1)
    std::vector<PupilGrid> bands;         // per radial band of sensor radius (the circular stop)
    optics::ApertureShape aperture;       // the stop's shape; circle: the camera skips it
    std::vector<PupilGrid> shaped_bands;  // polygon stops: band * kShapeSectors + sector
    // Spectral (setup.spectral and a lens that disperses, docs/spectral.md): the refraction
    // constants per wavelength bin. Each sample's bin comes from color/wavelength_sampling.h
    // (pixel plan: of (seed, pixel, sample); radial: of (seed, bin, entry)), its ray is traced at
    // that bin and carries wavelength_nm(bin). Focus, f-number and exposure stay at the d line;
    // the pupil grids are the union of the open cells at kPupilWavelengthsNm, so that no colour
    // is clipped. Null: RGB, the tracer without wavelengths (CameraRay::wavelength_nm 0).
    std::shared_ptr<const optics::SpectralIndexTable> spectral;
};

// Where the pupil grids of a spectral lens are probed (the ends of the grid and the F, d, C
// lines): the index of glass changes monotonically with the wavelength, so these bound the beam.
inline constexpr double kPupilWavelengthsNm[] = {360.0, 486.0, 588.0, 656.0, 830.0};

tl::expected<LiveLens, std::string> make_live_lens(const LensSetup& setup);

// make_live_lens in two steps. make_lens_optics: the prescription as set up, its paraxial
// optics, the sensor position and the tracer, without pupil grids (every band empty, so
// live_lens_rays blocks every sample) and without exposure calibration (weight_scale 0): enough
// for cache keys and for rays read from a cache. add_pupil_grids: the grids and the calibration,
// tracing for 0.05-0.5 s; make_lens_optics + add_pupil_grids == make_live_lens (and
// cache/pupil_grid_file.h remembers them between runs).
tl::expected<LiveLens, std::string> make_lens_optics(const LensSetup& setup);
tl::expected<void, std::string> add_pupil_grids(LiveLens& lens);

// Whether add_pupil_grids fills shaped_bands (a polygon stop that is not a circle), and how many.
std::size_t shaped_band_count(const LiveLens& lens);

// Camera rays for samples [sample_begin, sample_begin + count) of pixel (x, y). Blocked
// samples come back with weight 0. Pure function of (seed, pixel, sample index).
void live_lens_rays(const LiveLens& lens, std::uint64_t seed, int x, int y,
                    std::uint32_t sample_begin, int count, CameraRay* out);

// Fraction of camera samples the lens blocks, estimated over the image at set-up.
double wasted_fraction(const LiveLens& lens, std::uint64_t seed, int samples_per_pixel_probe = 4);

}  // namespace lensbake::camera
