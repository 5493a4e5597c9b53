#include "render/volume/volume_integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

#include "render/integrator/light_sampling.h"
#include "render/volume/phase_function.h"

namespace lensbake::render {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kInfinity = std::numeric_limits<float>::infinity();

// The visibility of target from a point p in a medium, times the media's transmittance along
// the way (0 when occluded). The segment stops a light-side offset short of the target.
inline float visible_transmittance(const Integrator& in, const glm::vec3& p,
                                   const glm::vec3& target, const SampleStream& samples, int bounce,
                                   std::size_t light, std::uint64_t& rays) {
    const glm::vec3 v = target - p;
    const float length = std::sqrt(glm::dot(v, v));
    const float t_far = length - ray_offset(target);
    if (!(t_far > 0.0f)) return 1.0f;
    const glm::vec3 d = v / length;
    ++rays;
    if (occluded(in, p, d, t_far)) return 0.0f;
    return transmittance(*in.media, p, d, t_far, samples, shadow_stream(in, bounce, light));
}

// Single scattering at p in a medium of the given optics, seen along d: sum over the lights of
// (one sample each) phase * L * transmittance / pdf, so that the scattered radiance is
// albedo times it.
glm::vec3 scattered_direct_light(const Integrator& in, const glm::vec3& p, const glm::vec3& d,
                                 const MediumOptics& optics, const SampleStream& samples,
                                 std::uint32_t dim, int bounce, std::uint64_t& rays) {
    glm::vec3 sum(0.0f);
    for (size_t i = 0; i < in.lights.size(); ++i) {
        const LightData& light = in.lights[i];
        const std::uint32_t dl = dim + 2 + 2 * static_cast<std::uint32_t>(i);
        switch (light.kind) {
            case LightKind::point: {
                const glm::vec3 v = light.position - p;
                const float dist2 = glm::dot(v, v);
                const glm::vec3 wi = v / std::sqrt(dist2);
                const float tr =
                    visible_transmittance(in, p, light.position, samples, bounce, i, rays);
                if (tr == 0.0f) break;
                // L = I / r^2, times the phase function
                sum += light.emission *
                       (tr * phase_value(optics.phase, optics.g, glm::dot(wi, d)) / dist2);
                break;
            }
            case LightKind::quad: {
                if (glm::dot(light.normal, p - light.position) <= 0.0f) break;  // behind it
                const glm::vec3 q = light.position - p + samples.uniform(dl) * light.edge_u +
                                    samples.uniform(dl + 1) * light.edge_v;
                const float dist2 = glm::dot(q, q);
                const glm::vec3 wi = q / std::sqrt(dist2);
                const float cos_l = -glm::dot(light.normal, wi);
                if (cos_l <= 0.0f) break;
                const float tr = visible_transmittance(in, p, p + q, samples, bounce, i, rays);
                if (tr == 0.0f) break;
                // area sampling: L cos_l / r^2 / (1 / A)
                sum += light.emission * (tr * phase_value(optics.phase, optics.g, glm::dot(wi, d)) *
                                         cos_l * light.area_m2 / dist2);
                break;
            }
            case LightKind::sphere: {
                const glm::vec3 dc = light.position - p;
                const float dist2 = glm::dot(dc, dc);
                const float r2 = light.radius_m * light.radius_m;
                if (dist2 <= r2) break;  // inside the light
                const SphereLightSample ls = sample_sphere_light(dc, dist2, r2, samples.uniform(dl),
                                                                 samples.uniform(dl + 1));
                const glm::vec3& wi = ls.wi;
                const float t_hit = ls.t_hit, one_minus_cos_max = ls.one_minus_cos_max;
                const float tr =
                    visible_transmittance(in, p, p + wi * t_hit, samples, bounce, i, rays);
                if (tr == 0.0f) break;
                sum += light.emission * (tr * phase_value(optics.phase, optics.g, glm::dot(wi, d)) *
                                         2.0f * kPi * one_minus_cos_max);
                break;
            }
            case LightKind::spot: {
                const glm::vec3 v = light.position - p;
                const float dist2 = glm::dot(v, v);
                const glm::vec3 wi = v / std::sqrt(dist2);
                const float falloff = spot_falloff(light, -glm::dot(wi, light.normal));
                if (falloff == 0.0f) break;
                const float tr =
                    visible_transmittance(in, p, light.position, samples, bounce, i, rays);
                if (tr == 0.0f) break;
                sum +=
                    light.emission *
                    (tr * falloff * phase_value(optics.phase, optics.g, glm::dot(wi, d)) / dist2);
                break;
            }
            case LightKind::distant: {
                const bool disc = light.one_minus_cos > 0.0f;
                const glm::vec3 wi = disc
                                         ? sample_cone(light.normal, light.one_minus_cos,
                                                       samples.uniform(dl), samples.uniform(dl + 1))
                                         : light.normal;
                ++rays;
                if (occluded(in, p, wi, kInfinity)) break;
                const float solid_angle = disc ? 2.0f * kPi * light.one_minus_cos : 1.0f;
                sum += light.emission *
                       (transmittance(*in.media, p, wi, kInfinity, samples,
                                      shadow_stream(in, bounce, i)) *
                        phase_value(optics.phase, optics.g, glm::dot(wi, d)) * solid_angle);
                break;
            }
            case LightKind::environment: {
                // a direction from the phase function: L p / p = L
                const glm::vec3 wi = sample_phase_direction(
                    optics.phase, optics.g, d, samples.uniform(dl), samples.uniform(dl + 1));
                ++rays;
                if (occluded(in, p, wi, kInfinity)) break;
                sum += environment_radiance(light, wi) *
                       transmittance(*in.media, p, wi, kInfinity, samples,
                                     shadow_stream(in, bounce, i));
                break;
            }
        }
    }
    return sum;
}

}  // namespace

bool medium_interaction(const Integrator& in, const glm::vec3& o, const glm::vec3& d,
                        const RayHit& hit, const SampleStream& samples, int bounce,
                        std::uint64_t& rays, glm::vec3& radiance) {
    const float t_max = hit.geom_id == RTC_INVALID_GEOMETRY_ID ? kInfinity : hit.t;
    const MediumCollision c =
        sample_collision(*in.media, o, d, t_max, samples, segment_stream(in, bounce));
    if (c.absorbed) {
        radiance = glm::vec3(0.0f);
        return true;
    }
    if (c.medium < 0) return false;
    const glm::vec3 p = o + c.t * d;
    const MediumOptics& optics = in.media->optics(c.medium);
    const std::uint32_t dim =
        sampling::dim::first_integrator + static_cast<std::uint32_t>(bounce) * in.stride;
    radiance = collision_emission(*in.media, c.medium, p);
    if (optics.albedo != glm::vec3(0.0f))
        radiance +=
            optics.albedo * scattered_direct_light(in, p, d, optics, samples, dim, bounce, rays);
    return true;
}

float shadow_transmittance(const Integrator& in, const glm::vec3& origin, const glm::vec3& target,
                           const SampleStream& samples, int bounce, std::size_t light) {
    const glm::vec3 v = target - origin;
    const float length = std::sqrt(glm::dot(v, v));
    const float t_far = length - ray_offset(target);
    if (!(t_far > 0.0f)) return 1.0f;
    return transmittance(*in.media, origin, v / length, t_far, samples,
                         shadow_stream(in, bounce, light));
}

float shadow_transmittance_to_infinity(const Integrator& in, const glm::vec3& origin,
                                       const glm::vec3& d, const SampleStream& samples, int bounce,
                                       std::size_t light) {
    return transmittance(*in.media, origin, d, kInfinity, samples,
                         shadow_stream(in, bounce, light));
}

}  // namespace lensbake::render
