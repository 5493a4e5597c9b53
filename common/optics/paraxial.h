#pragma once
// Paraxial (Gaussian, first-order) optics of a prescription, as in Andrews & Lubitz 2019,
// sections 3-4 (after Greivenkamp, "Field Guide to Geometrical Optics"):
//  - y-nu trace: refraction n'u' = nu - y*phi with phi = (n' - n) / R (0 for a plane),
//    transfer y' = y + u' t;
//  - the aperture stop: the surface with the largest |y| / a for a ray from an axial object at
//    infinity (y = 1, u = 0 at the first vertex); not always the diaphragm row;
//  - Gaussian reduction of surface groups, pairwise: tau = t / n2, Phi = Phi1 + Phi2 -
//    Phi1 Phi2 tau, d = n Phi2 / Phi tau, d' = -n' Phi1 / Phi tau, to the cardinal points;
//  - entrance and exit pupils (the stop's images through the surfaces in front of and behind
//    it), f-number, focusing and magnification.
//
// Everything is in lens space (docs/design.md): mm, first vertex at z = 0, +z toward the image.
// Angles u are paraxial slopes dy/dz (radians). Powers are in 1/mm.
//
// GaussianOptics fields (all z in lens space):
// | field                    | unit | meaning                                                  |
// |--------------------------|------|----------------------------------------------------------|
// | power_per_mm             | 1/mm | system power Phi (object side n = 1)                     |
// | efl_mm                   | mm   | effective focal length 1 / Phi                           |
// | bfd_mm                   | mm   | back focal distance: rear focal z - last vertex z        |
// | ffd_mm                   | mm   | front focal distance: first vertex to front focal point, |
// |                          |      | > 0 when that point lies in front of the lens (= -F z)   |
// | front/rear_principal_z_mm| mm   | principal planes P, P'                                   |
// | front/rear_focal_z_mm    | mm   | focal points F = P - n/Phi, F' = P' + n'/Phi             |
// | stop_index               |      | 0-based row of the aperture stop (largest |y|/a)         |
// | diaphragm_index          |      | 0-based diaphragm row (is_stop), -1 if there is none     |
// | entrance_pupil_z_mm      | mm   | the stop imaged into object space; +inf when at infinity |
// | entrance_pupil_radius_mm | mm   | its radius; +inf when at infinity (telecentric)          |
// | exit_pupil_z_mm          | mm   | the stop imaged into image space (may be virtual, in     |
// |                          |      | front of the lens); +inf when at infinity                |
// | exit_pupil_radius_mm     | mm   | its radius; +inf when at infinity                        |
// | f_number                 |      | efl / (2 entrance_pupil_radius)                          |
// | total_track_mm           | mm   | last vertex z + last row's thickness: first vertex to the|
// |                          |      | sensor as the file stores it; when that thickness is 0   |
// |                          |      | (sensor set by focusing) it is just the last vertex z    |
// | n_object, n_image        |      | indices in front of the first and behind the last surface|

#include <cstddef>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/optics/prescription.h"

namespace lensbake::optics {

// --- y-nu trace -------------------------------------------------------------------------------

// Power of surface i, 1/mm: phi = (n' - n) / R; 0 for a plane (and for the diaphragm).
double surface_power_per_mm(const Prescription& p, size_t i);

// A paraxial ray at a surface's vertex plane: height y and slope u in the medium it is in.
struct ParaxialRay {
    double y_mm = 0.0;
    double u = 0.0;
};

// The ray at each surface: its height there and its slope after refraction (in the medium
// behind that surface).
struct ParaxialHit {
    double y_mm = 0.0;
    double u_after = 0.0;
};

// Traces `ray`, given at surface `first`'s vertex plane in the medium in front of it, through
// surfaces [first, end) (end clamped to the surface count). hits[k] belongs to surface first+k.
std::vector<ParaxialHit> trace_paraxial(const Prescription& p, ParaxialRay ray, size_t first = 0,
                                        size_t end = static_cast<size_t>(-1));

// --- aperture stop ----------------------------------------------------------------------------

// |y| / a at every surface (a = semi-aperture) for the axial ray from infinity, y = 1, u = 0
// at the first vertex. 1 / max of these is the entrance pupil radius.
std::vector<double> marginal_ratios(const Prescription& p);

// The surface with the largest |y| / a. Ties (within 1e-12 relative) go to the diaphragm row,
// then to the earlier surface.
size_t aperture_stop_index(const Prescription& p);

// --- Gaussian reduction -----------------------------------------------------------------------

// A group of surfaces reduced to its power and principal planes. When power_per_mm == 0 the
// group is a pure (reduced-thickness) translation: it images its front "principal" plane onto
// its rear one at unit magnification with unchanged reduced angles n*u, so the pairwise
// formulas still apply (a plane-parallel plate of thickness t, index n, in air: P at its front
// face, P' = P + t (1 - 1/n)). Afocal groups with angular magnification != 1 (telescopes)
// cannot be represented and are reported as errors.
struct GaussianGroup {
    double power_per_mm = 0.0;
    double front_principal_z_mm = 0.0;
    double rear_principal_z_mm = 0.0;
    double n_front = 1.0;   // index in front of the group
    double n_behind = 1.0;  // index behind the group
    size_t first = 0;       // surfaces [first, end) of the prescription
    size_t end = 0;
    bool empty() const { return end <= first; }
};

// Surface i as a group: power phi, both principal planes at its vertex.
GaussianGroup surface_group(const Prescription& p, size_t i);

// Two adjacent groups (a in front of b, a.n_behind == b.n_front) reduced to one. Error when
// the pair is afocal (no net power and not a pure translation).
tl::expected<GaussianGroup, std::string> combine(const GaussianGroup& a, const GaussianGroup& b);

// Reduction of surfaces [first, end). An empty range gives an empty group (power 0, planes at
// the vertex of `first`, or of the last surface's image-side when first == size). Error when the
// range is afocal as a whole, or contains an afocal part that no pairing order avoids.
tl::expected<GaussianGroup, std::string> reduce(const Prescription& p, size_t first, size_t end);

// --- cardinal points, pupils, f-number --------------------------------------------------------

struct GaussianOptics {
    double power_per_mm = 0.0;
    double efl_mm = 0.0;
    double bfd_mm = 0.0;
    double ffd_mm = 0.0;
    double front_principal_z_mm = 0.0;
    double rear_principal_z_mm = 0.0;
    double front_focal_z_mm = 0.0;
    double rear_focal_z_mm = 0.0;
    size_t stop_index = 0;
    int diaphragm_index = -1;
    double entrance_pupil_z_mm = 0.0;
    double entrance_pupil_radius_mm = 0.0;
    double exit_pupil_z_mm = 0.0;
    double exit_pupil_radius_mm = 0.0;
    double f_number = 0.0;
    double total_track_mm = 0.0;
    double last_vertex_z_mm = 0.0;
    double n_object = 1.0;
    double n_image = 1.0;
    bool stop_is_diaphragm() const {
        return diaphragm_index >= 0 && static_cast<size_t>(diaphragm_index) == stop_index;
    }
};

// Paraxial analysis of a lens: cardinal points by Gaussian reduction of the whole lens, the stop
// by |y|/a, pupils by reducing the surfaces in front of / behind the stop (where that part is
// afocal, e.g. an afocal converter, its conjugates come from two y-nu traces instead). Errors:
// no surfaces, a non-positive or non-finite aperture, an afocal lens (no net power: "afocal" is
// in the message).
tl::expected<GaussianOptics, std::string> analyze(const Prescription& p);

// Paraxial image of an on-axis object at z (lens space) through the whole lens: its z; +inf
// when the object is at the front focal point; an infinite object_z gives the rear focal point.
double paraxial_image_z_mm(const GaussianOptics& g, double object_z_mm);

// Lateral magnification y_image / y_object for an object plane at object_z (0 at -inf).
double lateral_magnification(const GaussianOptics& g, double object_z_mm);

// --- focusing ---------------------------------------------------------------------------------

struct Focus {
    double focus_m = 0.0;             // requested: sensor plane to object, metres (inf allowed)
    double sensor_distance_mm = 0.0;  // sensor z - last vertex z
    double sensor_z_mm = 0.0;
    double object_z_mm = 0.0;    // sensor_z - 1000 focus_m (-inf for focus at infinity)
    double magnification = 0.0;  // lateral, object plane onto the sensor (< 0: inverted)
};

// The sensor position that images an object focus_m metres in front of the SENSOR (a camera's
// distance scale) sharply, paraxially, with air on both sides. With L = 1000 focus_m - (P' - P)
// the object and image distances from the principal planes are the roots of q^2 - L q + f L = 0;
// the image side takes the small root (the object far away), which needs L >= 4 f. Errors:
// focus_m not > 0, a lens that does not form real images (f <= 0) or has glass on either side,
// "cannot focus closer than X m", and a sensor (or object) that would lie inside the lens.
tl::expected<Focus, std::string> focus(const GaussianOptics& g, double focus_m);

// --- aperture ---------------------------------------------------------------------------------

// A copy of `p` whose diaphragm row (is_stop) has diameter diameter_mm. Errors: no diaphragm
// row, diameter not finite or <= 0.
tl::expected<Prescription, std::string> with_diaphragm_diameter(const Prescription& p,
                                                                double diameter_mm);

// The diaphragm diameter that gives f-number `f_number`. While the diaphragm is the stop the
// entrance pupil radius is its semi-aperture divided by |m|, the magnification of the surfaces
// in front of it (linear), so D = |m| efl / F. Errors: F not finite or <= 0, no diaphragm, an
// afocal or negative lens, and "f/F is faster than this lens allows: its widest is f/X
// (surface k limits the beam)" when at that diameter another surface k (0-based row) has the
// larger |y| / a.
tl::expected<double, std::string> diaphragm_for_fstop(const Prescription& p, double f_number);

}  // namespace lensbake::optics
