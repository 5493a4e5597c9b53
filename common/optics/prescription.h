#pragma once
// A lens prescription: the surfaces of a sequential, rotationally symmetric lens.
//
// Lens space (fixed by DESIGN.md): optical axis z, units mm, surfaces listed object side ->
// image side, the FIRST surface's vertex at z = 0, later vertices at increasing z, object
// space toward -z, sensor at +z. A radius > 0 puts the centre of curvature at +z of the
// vertex; radius 0 is a plane.
//
// Every Prescription handed out by the parsers (optics/lens_file.h) has been validated:
// finite numbers, positive apertures, |radius| >= semi-aperture, positive glass thickness,
// neighbouring profiles that do not cross, exactly one diaphragm row. Code downstream relies
// on that and does not check again.

#include <optional>
#include <string>
#include <vector>

namespace lensbake::optics {

struct Surface {
    double radius_mm = 0.0;     // signed radius of curvature; 0 = planar
    double thickness_mm = 0.0;  // axial distance to the next vertex; last row: to the sensor
                                // (0 = chosen by focusing)
    double n_d = 1.0;           // refractive index (d line) of the medium BEHIND the surface
    double abbe_v_d = 0.0;      // Abbe number of that medium; 0 = not given
    double aperture_diameter_mm = 0.0;  // clear aperture
    bool is_stop = false;       // the diaphragm row: planar, air behind (n_d == 1)
    int line = 0;               // 1-based line in the lens file, for messages; 0 = built in code
};

struct Prescription {
    std::string name;         // human-readable design name (may be empty)
    std::string source;       // where the data comes from (patent, book), as the file says
    std::string path;         // the file it was read from; empty when built in code
    double nominal_focal_length_mm = 0.0;  // as the file states it; 0 = not stated
    std::vector<Surface> surfaces;
};

// Index of refraction of the medium in front of (object side of) surface i.
inline double n_in_front(const Prescription& p, size_t i) {
    return i == 0 ? 1.0 : p.surfaces[i - 1].n_d;
}

// Index of refraction of the medium behind (image side of) surface i.
inline double n_behind(const Prescription& p, size_t i) { return p.surfaces[i].n_d; }

// z of surface i's vertex in lens space (first vertex at 0).
double vertex_z_mm(const Prescription& p, size_t i);

// z of the last vertex (the lens's length from first to last vertex).
double last_vertex_z_mm(const Prescription& p);

// The diaphragm row (the row marked as stop in the file), if there is one.
std::optional<size_t> diaphragm_index(const Prescription& p);

// Surface sag z(r) - z_vertex of a spherical or planar surface at height r (r <= |R|).
double sag_mm(const Surface& s, double r_mm);

}  // namespace lensbake::optics
