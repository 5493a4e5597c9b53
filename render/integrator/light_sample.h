#pragma once
// One light sample (a direction toward a light, what arrives along it over its pdf) for any
// light kind, and the pdf of a direction found otherwise, for multiple importance sampling: the
// path integrator's next-event estimation (path.cpp), and the Whitted integrator's for the
// lights the paper did not have (spot, distant, an environment map).

#include <glm/vec3.hpp>

#include "render/integrator/integrator.h"

namespace lensbake::render {

// One sample of a light as seen from a point: the direction, the radiance that arrives along it
// divided by its pdf, and that pdf per steradian (0 for a point light: a delta).
struct LightSample {
    glm::vec3 wi{0.0f};
    glm::vec3 value{0.0f};  // L / pdf (a point light: I / r^2)
    float pdf = 0.0f;
    glm::vec3 target{0.0f};  // the point on the light (an environment: none)
    bool to_infinity = false;
    bool valid = false;
};

// The light sample of light `light` at p, u0 and u1 its random numbers. n: the shading normal
// used at p (an environment is sampled cosine-weighted about it), n_g: the geometric one on the
// same side; a sample below n_g is not valid.
LightSample sample_light(const LightData& light, const glm::vec3& p, const glm::vec3& n,
                         const glm::vec3& n_g, float u0, float u1);

// The pdf with which sample_light would have chosen direction d from `from` (normal n there),
// d meeting the light at distance t (an environment: t infinite).
float light_pdf(const LightData& light, const glm::vec3& from, const glm::vec3& n,
                const glm::vec3& d, float t);

}  // namespace lensbake::render
