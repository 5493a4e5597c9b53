#pragma once
// A lens prescription: the surfaces of a sequential, rotationally symmetric lens.
//
// Lens space (fixed by docs/design.md): optical axis z, units mm, surfaces listed object side ->
// image side, the FIRST surface's vertex at z = 0, later vertices at increasing z, object
// space toward -z, sensor at +z. A radius > 0 puts the centre of curvature at +z of the
// vertex; radius 0 is a plane.
//
// Every Prescription handed out by the parsers (optics/lens_file.h) has been validated:
// finite numbers, positive apertures, |radius| >= semi-aperture (an asphere: a sag that is
// single-valued and finite over its aperture), positive glass thickness, neighbouring profiles
// that do not cross, exactly one diaphragm row. Code downstream relies on that and does not
// check again.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lensbake::optics {

struct ApertureMask;  // optics/aperture_shape.h

// The diaphragm's opening (docs/lens-format.md, `stop` row extras), inside the stop row's circle
// of its aperture diameter. optics/aperture_shape.h turns it into the transmission t(x, y).
enum class StopShapeKind : std::uint8_t { circle = 0, polygon = 1, mask = 2 };
struct StopShape {
    StopShapeKind kind = StopShapeKind::circle;
    int blades = 0;             // polygon: number of blades, vertices on the stop's circle
    double rotation_deg = 0.0;  // polygon: vertex 0's direction; mask: its up turned by this
                                // (lens space x toward y: counterclockwise seen from the sensor)
    double roundness = 0.0;     // polygon: 0 = straight blades, 1 = arcs of the stop's circle
    std::shared_ptr<const ApertureMask> mask;  // mask: the image, grey = transmission
};

// Even polynomial terms of an asphere's sag: A4 r^4 ... A16 r^16.
inline constexpr int kAsphereTerms = 7;

struct Surface {
    double radius_mm = 0.0;     // signed radius of curvature; 0 = planar
    double thickness_mm = 0.0;  // axial distance to the next vertex; last row: to the sensor
                                // (0 = chosen by focusing)
    double n_d = 1.0;           // refractive index (d line) of the medium BEHIND the surface
    double abbe_v_d = 0.0;      // Abbe number of that medium; 0 = not given
    double aperture_diameter_mm = 0.0;  // clear aperture
    bool is_stop = false;               // the diaphragm row: planar, air behind (n_d == 1)
    int line = 0;  // 1-based line in the lens file, for messages; 0 = built in code
    // Asphere (docs/lens-format.md, `conic=`, `a4=` ... `a16=`): the sag is
    // z(r) = c r^2 / (1 + sqrt(1 - (1 + k) c^2 r^2)) + sum_i A_2i r^2i, c = 1 / radius. All zero
    // = the sphere (or plane) of the radius; paraxial optics sees the vertex curvature only.
    // (Last, so that positional initialisers of the fields above keep their meaning.)
    double conic = 0.0;  // conic constant k: 0 sphere, -1 paraboloid, < -1 hyperboloid, (-1, 0)
                         // prolate and > 0 oblate ellipsoid
    std::array<double, kAsphereTerms> asphere_a{};  // A4, A6, ..., A16 (A_2i in mm^(1 - 2i))
    // The medium's catalogue glass (docs/lens-format.md, `glass=`; optics/glass.h), its name as
    // the catalogue spells it; empty = none (dispersion from V_d, if given: optics/dispersion.h).
    std::string glass;
};

struct Prescription {
    std::string name;    // human-readable design name (may be empty)
    std::string source;  // where the data comes from (patent, book), as the file says
    std::string path;    // the file it was read from; empty when built in code
    double nominal_focal_length_mm = 0.0;  // as the file states it; 0 = not stated
    std::vector<Surface> surfaces;
    StopShape stop_shape;  // the diaphragm row's opening (a circle unless the row says otherwise)
};

// Index of refraction of the medium in front of (object side of) surface i.
inline double n_in_front(const Prescription& p, size_t i) {
    return i == 0 ? 1.0 : p.surfaces[i - 1].n_d;
}

// Index of refraction of the medium behind (image side of) surface i.
inline double n_behind(const Prescription& p, size_t i) {
    return p.surfaces[i].n_d;
}

// z of surface i's vertex in lens space (first vertex at 0).
double vertex_z_mm(const Prescription& p, size_t i);

// z of the last vertex (the lens's length from first to last vertex).
double last_vertex_z_mm(const Prescription& p);

// The diaphragm row (the row marked as stop in the file), if there is one.
std::optional<size_t> diaphragm_index(const Prescription& p);

// True when the surface carries a conic constant or polynomial terms (not a sphere or plane).
bool is_aspheric(const Surface& s);

// Surface sag z(r) - z_vertex at height r: sphere, plane or asphere (the formula at Surface).
// Valid inside the clear aperture (validation guarantees it there); a conic's square root is
// clamped at 0 beyond the point where it folds back (a sphere: r > |R|).
double sag_mm(const Surface& s, double r_mm);

// The profile's slope dz/dr at height r (same domain as sag_mm).
double sag_slope(const Surface& s, double r_mm);

}  // namespace lensbake::optics
