#include "common/optics/prescription.h"

#include <cmath>

namespace lensbake::optics {

double vertex_z_mm(const Prescription& p, size_t i) {
    double z = 0.0;
    for (size_t k = 0; k < i; ++k) z += p.surfaces[k].thickness_mm;
    return z;
}

double last_vertex_z_mm(const Prescription& p) {
    return p.surfaces.empty() ? 0.0 : vertex_z_mm(p, p.surfaces.size() - 1);
}

std::optional<size_t> diaphragm_index(const Prescription& p) {
    for (size_t i = 0; i < p.surfaces.size(); ++i)
        if (p.surfaces[i].is_stop) return i;
    return std::nullopt;
}

double sag_mm(const Surface& s, double r_mm) {
    if (s.radius_mm == 0.0) return 0.0;
    // sphere through the vertex: z = R - sign(R) sqrt(R^2 - r^2), written to avoid cancellation
    const double c = 1.0 / s.radius_mm;
    const double r2 = r_mm * r_mm;
    return c * r2 / (1.0 + std::sqrt(std::max(0.0, 1.0 - c * c * r2)));
}

}  // namespace lensbake::optics
