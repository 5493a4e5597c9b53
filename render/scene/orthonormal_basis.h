#pragma once
// An orthonormal basis around a unit vector (Duff et al. 2017, "Building an orthonormal basis,
// revisited"): the frame that light sampling, BSDF sampling and surface tangents share.

#include <cmath>

#include <glm/vec3.hpp>

namespace lensbake::render {

// t, b with (t, b, n) right-handed and orthonormal, for a unit n.
inline void basis(const glm::vec3& n, glm::vec3& t, glm::vec3& b) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float c = n.x * n.y * a;
    t = glm::vec3(1.0f + sign * n.x * n.x * a, sign * c, -sign * n.x);
    b = glm::vec3(c, sign + n.y * n.y * a, -n.y);
}

}  // namespace lensbake::render
