#pragma once
// Phase functions of participating media: isotropic, and Henyey-Greenstein with mean cosine g
// (g > 0 scatters forward: the halo around a light seen through haze).
//
// cos_theta is the cosine between the direction light travelled before and after scattering.
// For a camera ray travelling along d that scatters light arriving from direction wi (wi points
// from the scattering point toward the light), light travelled along -wi and leaves along -d:
// cos_theta = dot(wi, d).

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "render/scene/scene.h"

namespace lensbake::render {

// p(cos_theta), per steradian; integrates to 1 over the sphere.
inline float phase_value(PhaseKind kind, float g, float cos_theta) {
    constexpr float k_inv_4pi = 0.25f * std::numbers::inv_pi_v<float>;
    if (kind == PhaseKind::isotropic) return k_inv_4pi;
    // Henyey-Greenstein: (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^(3/2))
    const float denom = 1.0f + g * g - 2.0f * g * cos_theta;
    return k_inv_4pi * (1.0f - g * g) / (denom * std::sqrt(denom));
}

// The cosine of a scattering angle sampled from p (u uniform in [0, 1)): inverting the HG
// cumulative distribution, cos = (1 + g^2 - ((1 - g^2) / (1 - g + 2 g u))^2) / (2 g).
inline float sample_phase_cos(PhaseKind kind, float g, float u) {
    if (kind == PhaseKind::isotropic || std::abs(g) < 1e-3f) return 1.0f - 2.0f * u;
    const float s = (1.0f - g * g) / (1.0f - g + 2.0f * g * u);
    return std::clamp((1.0f + g * g - s * s) / (2.0f * g), -1.0f, 1.0f);
}

// A unit direction w whose cosine with `forward` (unit) is distributed as p's cos_theta, its
// azimuth uniform: with forward = the camera ray's d, w is a light direction wi sampled with
// pdf p(dot(wi, d)).
inline glm::vec3 sample_phase_direction(PhaseKind kind, float g, const glm::vec3& forward, float u1,
                                        float u2) {
    const float cos_t = sample_phase_cos(kind, g, u1);
    const float sin_t = std::sqrt(std::max(0.0f, 1.0f - cos_t * cos_t));
    const float phi = 2.0f * std::numbers::pi_v<float> * u2;
    // an orthonormal basis around forward (Duff et al. 2017)
    const float sign = std::copysign(1.0f, forward.z);
    const float a = -1.0f / (sign + forward.z);
    const float b = forward.x * forward.y * a;
    const glm::vec3 t(1.0f + sign * forward.x * forward.x * a, sign * b, -sign * forward.x);
    const glm::vec3 s(b, sign + forward.y * forward.y * a, -forward.y);
    return (std::cos(phi) * sin_t) * t + (std::sin(phi) * sin_t) * s + cos_t * forward;
}

}  // namespace lensbake::render
