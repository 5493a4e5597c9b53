#pragma once
// Shaped apertures: the diaphragm's transmission t(x, y) in [0, 1] on the (planar) stop, lens
// space mm, origin on the axis (docs/design.md). The shape lies inside the stop row's circle of
// radius R = aperture / 2, which the tracer clips at as at every surface; t is the rest of the
// story.
//
// | shape   | t(x, y)                                                                        |
// |---------|--------------------------------------------------------------------------------|
// | circle  | 1: the tracer's clip is the whole test, and the camera skips the shape entirely |
// | polygon | 1 inside, 0 outside N blades (3..64). Vertices on the circle at the angles      |
// |         | rotation + 360 k / N (degrees, x toward y: counterclockwise seen from the      |
// |         | sensor side, rotation 0 = a vertex on +x); each blade's edge is the chord      |
// |         | between two vertices (roundness 0) or an arc through them that bulges outward   |
// |         | by roundness * (R - R cos(pi / N)) at its middle (roundness 1: the circle)      |
// | mask    | a square greyscale PNG, grey = transmission (the stored value over its maximum, |
// |         | no transfer function; colour: the mean of R, G, B; alpha multiplies), spanning |
// |         | the circle's bounding square [-R, R]^2 turned by rotation: column 0 at -x, row  |
// |         | 0 at +y, so that it reads as drawn when seen from the sensor side; bilinear    |
// |         | between pixel centres; 0 outside the circle                                     |
//
// Where the shape shows (docs/camera.md): a highlight behind the plane of focus images through
// the exit pupil crossed over, so its bokeh is the stop as seen from the sensor side, in image
// coordinates (x right, y up): the polygon with vertex 0 at `rotation` counterclockwise from the
// image's right, the mask as drawn. A highlight in front of the plane of focus shows it turned
// by 180 degrees.
//
// Exposure follows the open area A = integral of t dA (physics: the camera is calibrated on the
// circle of the same diameter and never normalised back); the effective f-number is that of the
// circle with the same open area, N / sqrt(A / (pi R^2)).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/optics/prescription.h"

namespace lensbake::optics {

inline constexpr int kMinBlades = 3;
inline constexpr int kMaxBlades = 64;
inline constexpr int kMaxMaskPixels = 4096;                  // per side
inline constexpr std::size_t kMaxMaskFileBytes = 64u << 20;  // 64 MiB

// A decoded mask image.
struct ApertureMask {
    int size_px = 0;                  // width = height
    std::vector<float> transmission;  // size_px^2 values in [0, 1], row-major, row 0 at the top
    std::uint64_t content_hash = 0;   // XXH64 (seed 0) of the PNG file's bytes (pixel cache key)
    std::string path;                 // as it was read
};

// Reads a PNG mask. Errors, "path: message": cannot open / read, not a PNG file, cannot decode,
// not square ("is 300 x 200 px: a mask must be square"), larger than kMaxMaskPixels.
tl::expected<std::shared_ptr<const ApertureMask>, std::string> load_aperture_mask(
    const std::string& path);

// What is wrong with a shape's values (blades out of range, a non-finite rotation, roundness
// outside [0, 1], a mask kind without a mask, ...), as "blades=2: ..." naming the lens-file key;
// nullopt when it is valid.
std::optional<std::string> stop_shape_problem(const StopShape& shape);

// The shape compiled for a stop of diameter_mm, for aperture_transmission.
struct ApertureShape {
    StopShape shape;  // rotation_deg reduced to [0, 360 / N) (polygon) or [0, 360) (mask)
    double radius_mm = 0.0;
    bool circle = true;  // nothing to test: a circle, or a polygon of roundness 1
    // polygon: blade k's outward normal u_k = (cos, sin)(rotation + (k + 1/2) 360 / N); a point p
    // is inside blade k when p.u_k + kappa |p - e u_k|^2 <= e, e the edge's outermost distance
    // from the axis and kappa = 1 / (2 x the arc's radius) (0: a straight edge).
    std::vector<double> normal_x, normal_y;
    double edge_mm = 0.0;
    double kappa_per_mm = 0.0;
    double rotation_rad = 0.0;                      // shape.rotation_deg in radians
    double cos_rotation = 1.0, sin_rotation = 0.0;  // of rotation_rad (a mask's frame is the
                                                    // lens's turned by it)
};

// Errors: stop_shape_problem's, or a diameter that is not positive.
tl::expected<ApertureShape, std::string> make_aperture_shape(const StopShape& shape,
                                                             double diameter_mm);

double mask_transmission(const ApertureShape& a, double x_mm, double y_mm);

// t(x, y) at a point of the stop plane (lens space mm). 1 for a circle (everywhere: the tracer
// clips at the circle); polygons 0 or 1. Inline: it runs once per camera ray.
inline double aperture_transmission(const ApertureShape& a, double x_mm, double y_mm) {
    switch (a.shape.kind) {
        case StopShapeKind::circle:
            return 1.0;
        case StopShapeKind::polygon: {
            if (a.circle) return 1.0;
            const double p2 = x_mm * x_mm + y_mm * y_mm;
            const double e = a.edge_mm, kappa = a.kappa_per_mm;
            const std::size_t n = a.normal_x.size();
            // every blade, no early exit: the same work for every ray, no branch on its data
            double outside = 0.0;
            for (std::size_t k = 0; k < n; ++k) {
                const double d = x_mm * a.normal_x[k] + y_mm * a.normal_y[k];
                // |p - e u|^2 = |p|^2 - 2 e (p.u) + e^2
                outside = std::max(outside, d + kappa * (p2 - 2.0 * e * d + e * e) - e);
            }
            return outside > 0.0 ? 0.0 : 1.0;
        }
        case StopShapeKind::mask:
            return mask_transmission(a, x_mm, y_mm);
    }
    return 1.0;
}

// Polygons in polar coordinates (the pupil grids of camera/live_lens.cpp): a point at distance
// rho from the axis is inside the polygon exactly when its angle lies within this many radians
// of a vertex's direction. pi / N: at every angle; negative: at none (rho > R).
double polygon_half_angle_rad(const ApertureShape& a, double rho_mm);

// The open area over the circle's, integral of t dA / (pi R^2): exact for circles and polygons,
// the midpoint rule on a lattice of at least 1024^2 points for masks.
double open_area_fraction(const ApertureShape& a);

// The f-number of the circle with the same open area.
inline double effective_f_number(double f_number, double open_fraction) {
    return f_number / std::sqrt(open_fraction);
}

// "circle", "hexagon: 6 straight blades, rotated 15 deg", "9 curved blades (roundness 0.4),
// rotated 0 deg", "mask masks/star.png (256 x 256 px), rotated 0 deg".
std::string describe(const StopShape& shape);

// A stop shape set over the lens file's (scene keys aperture_*, render / bake options). Unset
// fields keep the file's.
struct ApertureOverrides {
    std::optional<int> blades;           // a polygon of this many blades (replaces a mask)
    std::optional<double> rotation_deg;  // polygon or mask
    std::optional<double> roundness;     // polygon
    std::string mask_path;               // a mask (replaces blades); empty = none
    bool any() const { return blades || rotation_deg || roundness || !mask_path.empty(); }
};

// `file_shape` with `o` applied. Errors name the scene key: "aperture_roundness: ..." (blades and
// a mask together, roundness on a stop without blades, rotation on a circular stop, values out
// of range, an unreadable mask).
tl::expected<StopShape, std::string> apply_aperture_overrides(const StopShape& file_shape,
                                                              const ApertureOverrides& o);

}  // namespace lensbake::optics
