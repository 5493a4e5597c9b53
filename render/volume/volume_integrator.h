#pragma once
// The integrator's participating media (render/volume/medium.h): what radiance<true>
// (integrator.cpp) calls where a scene has volumes. radiance<false>, for scenes without, calls none
// of it.
//
// Light transport, per ray segment (camera or reflection ray, to its first hit or to infinity):
// delta tracking samples a collision with density sigma_t T; a collision ends the path with the
// collision estimator albedo * (single scattering of direct light) + (1 - albedo) * L_e, so
//     L = integral T (sigma_s L_scattered + sigma_a L_e) dt + T(hit) L_surface,
// unbiased; without a collision the path goes on to the surface as before. Single scattering:
// one sample per light, as at a surface, with the phase function in place of the BRDF and
// cosine (the environment: a direction sampled from the phase function). Every shadow ray, from
// a surface or from a medium, is weighted by the media's transmittance along it (exact in
// homogeneous fog, ratio tracking in grids).
//
// Random numbers: a collision's light samples reuse the dimensions the surface at that bounce
// would have used (first_integrator + bounce * stride + 2 + 2 i, 3 + 2 i; a path either
// collides or reaches the surface). Tracking streams (medium.h): bounce b uses streams
// b (1 + lights) (the segment) and b (1 + lights) + 1 + i (shadow rays to light i); under the
// path integrator b (2 + lights) and b (2 + lights) + 1 + i, i = lights for the emissive surface.

#include <cstdint>

#include <glm/vec3.hpp>

#include "render/frame/sample_stream.h"
#include "render/integrator/integrator.h"
#include "render/volume/medium.h"

namespace lensbake::render {

// (The path integrator has one shadow ray more per bounce, to an emissive surface: its stream is
// light index lights.size().)
inline std::uint32_t segment_stream(const Integrator& in, int bounce) {
    return static_cast<std::uint32_t>(bounce) *
           ((in.path ? 2u : 1u) + static_cast<std::uint32_t>(in.lights.size()));
}

inline std::uint32_t shadow_stream(const Integrator& in, int bounce, std::size_t light) {
    return segment_stream(in, bounce) + 1u + static_cast<std::uint32_t>(light);
}

// The segment o + t d up to `hit` (or infinity for a miss): true when the path ends in a medium
// (a collision, or absorbed), with the radiance it sends back along -d in `radiance`; false
// when it reaches the hit (or leaves the scene) with weight 1.
bool medium_interaction(const Integrator& in, const glm::vec3& o, const glm::vec3& d,
                        const RayHit& hit, const SampleStream& samples, int bounce,
                        std::uint64_t& rays, glm::vec3& radiance);

// Transmittance of a surface's shadow ray toward light `light` at `bounce`: the segment from
// origin to target that segment_occluded tests (it stops a light-side offset short of the
// target), or the ray from origin along unit d to infinity (the environment).
float shadow_transmittance(const Integrator& in, const glm::vec3& origin, const glm::vec3& target,
                           const SampleStream& samples, int bounce, std::size_t light);
float shadow_transmittance_to_infinity(const Integrator& in, const glm::vec3& origin,
                                       const glm::vec3& d, const SampleStream& samples, int bounce,
                                       std::size_t light);

}  // namespace lensbake::render
