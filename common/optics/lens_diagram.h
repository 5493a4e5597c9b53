#pragma once
// Lens layout diagrams: the meridional (y-z) section of a lens as a lens-design program plots
// it, as SVG text (`bake diagram`).
//
// What is drawn, all in lens space (mm, docs/design.md) and mapped to SVG pixels at the end:
//  - every glass element (a surface with n_d > 1 behind it, and the next surface) with its two
//    true surface profiles (spherical, conic or aspheric: sag_mm) cut at their clear apertures;
//    when the two semi-apertures differ the smaller cap is continued by a flat ring out to the
//    larger one and a cylindrical edge joins them, as lenses are ground for their mounts;
//    cemented elements share their common cap;
//  - the diaphragm as two bars from its opening outward, the sensor plane (as tall as the image
//    circle) and the optical axis;
//  - fans of exactly traced rays (trace_to_image): one on axis, one off axis at a part of the
//    half field (the largest field whose chief ray passes), each across the diaphragm (real ray
//    aiming: fan ray k crosses it at height (2k/(N-1) - 1) * its semi-aperture; the chief ray
//    through its centre), from object space (a collimated beam from infinity or a point at the
//    focus distance) to the sensor; a blocked ray stops at the surface that blocked it.
//
// Parameters (DiagramOptions):
// | field                    | type   | unit | default | meaning                                  |
// |--------------------------|--------|------|---------|------------------------------------------|
// | focus_m                  | double | m    | unset   | object distance from the sensor; unset = |
// |                          |        |      |         | infinity                                 |
// | rays_per_fan             | int    |      | 11      | rays in each fan, >= 1                   |
// | off_axis_field_fraction  | double |      | 0.7     | off-axis fan at this part of the half    |
// |                          |        |      |         | field (0, 1]                             |
// | width_px                 | double | px   | 1200    | width of the SVG                         |

#include <optional>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/optics/prescription.h"
#include "common/optics/trace.h"

namespace lensbake::optics {

struct DiagramOptions {
    std::optional<double> focus_m;  // object distance from the sensor plane; unset = infinity
    int rays_per_fan = 11;
    double off_axis_field_fraction = 0.7;
    double width_px = 1200.0;
};

// A point of the meridional section: z along the axis, y up, both mm.
struct SectionPoint {
    double z_mm = 0.0;
    double y_mm = 0.0;
};

// One glass element: rows front_surface and front_surface + 1 of the prescription.
struct ElementOutline {
    size_t front_surface = 0;
    double n_d = 1.0;
    // Closed polygon: front cap from -y to +y, the upper edge, rear cap from +y to -y, the lower
    // edge (back to the start; the closing segment is implied).
    std::vector<SectionPoint> outline;
};

// The outlines of every glass element of `p`, caps sampled with `segments_per_cap` segments.
std::vector<ElementOutline> element_outlines(const Prescription& p, int segments_per_cap = 64);

struct DiagramRay {
    // Where the ray is drawn from (in front of the first surface), then its intersection with
    // each surface reached, then (if it passed) its point on the sensor plane. A blocked ray ends
    // on the surface that blocked it (for a miss: where it crosses that surface's vertex plane).
    std::vector<SectionPoint> points;
    double pupil_coordinate = 0.0;  // aimed diaphragm height / its semi-aperture, in [-1, 1]
    bool aimed = true;    // false: no ray reaches that height (it would miss a sphere on the
                          // way): its aim is extrapolated from its two inner neighbours
    int blocked_at = -1;  // surface row that blocked it, -1 = reached the sensor
    Blocked reason = Blocked::none;
    bool passed() const { return reason == Blocked::none; }
};

struct RayFan {
    double field_deg = 0.0;                  // chief-ray angle in object space (to the axis)
    std::optional<double> object_height_mm;  // finite focus: the object point's height,
                                             // (z_entrance_pupil - z_object) tan(field)
    std::vector<DiagramRay> rays;
};

// Everything a diagram shows, in lens space, before it is mapped to SVG.
struct LensLayout {
    std::string name;
    size_t surface_count = 0;
    double efl_mm = 0.0;
    double f_number = 0.0;
    std::optional<double> focus_m;
    std::vector<ElementOutline> elements;
    size_t diaphragm = 0;  // the diaphragm row; rays are aimed across it
    double diaphragm_z_mm = 0.0;
    double diaphragm_semi_aperture_mm = 0.0;
    double diaphragm_bar_outer_mm = 0.0;  // the bars reach from the opening to this height
    size_t aperture_stop = 0;             // the paraxial aperture stop (may not be the diaphragm)
    double sensor_z_mm = 0.0;
    double image_circle_radius_mm = 0.0;  // chief ray height on the sensor at the half field
    double half_field_deg = 0.0;          // largest field (at infinity) whose chief ray passes
    std::vector<RayFan> fans;             // [0] on axis, [1] off axis
    // Bounding box of everything drawn, mm.
    double z_min_mm = 0.0, z_max_mm = 0.0, y_min_mm = 0.0, y_max_mm = 0.0;
};

tl::expected<LensLayout, std::string> layout_lens(const Prescription& p,
                                                  const DiagramOptions& options = {});

// How lens space maps to SVG pixels: x = x0_px + z * px_per_mm, y = y0_px - y * px_per_mm.
struct SvgFrame {
    double px_per_mm = 1.0;
    double x0_px = 0.0;
    double y0_px = 0.0;
    double width_px = 0.0;
    double height_px = 0.0;
};

SvgFrame svg_frame(const LensLayout& layout, double width_px = 1200.0);

// The SVG document for a layout. Each element outline is one <path class="element">, each
// traced ray one <polyline class="ray fanK"> (K = fan index), points in the frame's pixels.
std::string render_svg(const LensLayout& layout, const SvgFrame& frame);

// layout_lens + render_svg.
tl::expected<std::string, std::string> lens_diagram_svg(const Prescription& p,
                                                        const DiagramOptions& options = {});

}  // namespace lensbake::optics
