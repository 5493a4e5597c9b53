#pragma once
// Light sampling that the surface and the volume integrators share: the same directions for
// the same random numbers, whichever integrator asks (render/integrator/integrator.cpp,
// render/volume/volume_integrator.cpp).

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "render/scene/orthonormal_basis.h"

namespace lensbake::render {

struct SphereLightSample {
    glm::vec3 wi;             // unit direction toward the sphere
    float t_hit;              // distance along wi to the sphere's near side
    float one_minus_cos_max;  // the cone's solid angle is 2 pi (1 - cos_max)
};

// A direction uniform in the cone that a sphere light subtends from a point outside it:
// pdf = 1 / (2 pi (1 - cos_max)). dc = centre - point, dist2 = |dc|^2 > r2 = radius^2.
inline SphereLightSample sample_sphere_light(const glm::vec3& dc, float dist2, float r2, float u0,
                                             float u1) {
    constexpr float kPi = std::numbers::pi_v<float>;
    const float dist = std::sqrt(dist2);
    const glm::vec3 w = dc / dist;
    const float sin2_max = r2 / dist2;
    const float cos_max = std::sqrt(std::max(0.0f, 1.0f - sin2_max));
    SphereLightSample s;
    s.one_minus_cos_max = sin2_max / (1.0f + cos_max);  // 1 - cos_max without cancellation
    const float cos_t = 1.0f - u0 * s.one_minus_cos_max;
    const float sin_t = std::sqrt(std::max(0.0f, 1.0f - cos_t * cos_t));
    const float phi = 2.0f * kPi * u1;
    glm::vec3 t, b;
    basis(w, t, b);
    s.wi = (std::cos(phi) * sin_t) * t + (std::sin(phi) * sin_t) * b + cos_t * w;
    const float along = glm::dot(dc, s.wi);
    const float off2 = std::max(0.0f, dist2 - along * along);
    s.t_hit = along - std::sqrt(std::max(0.0f, r2 - off2));
    return s;
}

// The pdf per steradian of sample_sphere_light from a point at squared distance dist2 from the
// centre of a sphere of squared radius r2: 1 / (2 pi (1 - cos_max)); 0 from inside.
inline float sphere_light_pdf(float dist2, float r2) {
    constexpr float kPi = std::numbers::pi_v<float>;
    if (dist2 <= r2) return 0.0f;
    const float sin2_max = r2 / dist2;
    const float cos_max = std::sqrt(std::max(0.0f, 1.0f - sin2_max));
    return 1.0f / (2.0f * kPi * (sin2_max / (1.0f + cos_max)));
}

// A direction from the cosine-weighted hemisphere about unit n (pdf cos / pi): Malley's method,
// a uniform point on the disc lifted onto the hemisphere. `cos_theta` is the direction's cosine
// with n.
inline glm::vec3 sample_cosine_hemisphere(const glm::vec3& n, float u0, float u1,
                                          float& cos_theta) {
    constexpr float kPi = std::numbers::pi_v<float>;
    const float r = std::sqrt(u0);
    const float phi = 2.0f * kPi * u1;
    glm::vec3 t, b;
    basis(n, t, b);
    cos_theta = std::sqrt(std::max(0.0f, 1.0f - r * r));
    return (r * std::cos(phi)) * t + (r * std::sin(phi)) * b + cos_theta * n;
}

// A direction uniform in the cone of unit axis w whose half-angle has 1 - cos = one_minus_cos
// (> 0): pdf = 1 / (2 pi one_minus_cos).
inline glm::vec3 sample_cone(const glm::vec3& w, float one_minus_cos, float u0, float u1) {
    constexpr float kPi = std::numbers::pi_v<float>;
    const float x = u0 * one_minus_cos;  // 1 - cos_t
    const float cos_t = 1.0f - x;
    const float sin_t = std::sqrt(std::max(0.0f, x * (2.0f - x)));  // no cancellation near 1
    const float phi = 2.0f * kPi * u1;
    glm::vec3 t, b;
    basis(w, t, b);
    return (std::cos(phi) * sin_t) * t + (std::sin(phi) * sin_t) * b + cos_t * w;
}

}  // namespace lensbake::render
