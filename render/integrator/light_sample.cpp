#include "render/integrator/light_sample.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "render/integrator/light_sampling.h"

namespace lensbake::render {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

}  // namespace

LightSample sample_light(const LightData& light, const glm::vec3& p, const glm::vec3& n,
                         const glm::vec3& n_g, float u0, float u1) {
    LightSample s;
    switch (light.kind) {
        case LightKind::point: {
            glm::vec3 wi = light.position - p;
            const float dist2 = glm::dot(wi, wi);
            if (!(dist2 > 0.0f)) return s;
            s.wi = wi / std::sqrt(dist2);
            s.value = light.emission / dist2;
            s.target = light.position;
            break;
        }
        case LightKind::quad: {
            if (glm::dot(light.normal, p - light.position) <= 0.0f) return s;  // behind it
            const glm::vec3 q = light.position - p + u0 * light.edge_u + u1 * light.edge_v;
            const float dist2 = glm::dot(q, q);
            if (!(dist2 > 0.0f)) return s;
            const float dist = std::sqrt(dist2);
            s.wi = q / dist;
            const float cos_l = -glm::dot(light.normal, s.wi);
            if (cos_l <= 0.0f) return s;
            s.pdf = dist2 / (cos_l * light.area_m2);
            s.value = light.emission / s.pdf;
            s.target = p + q;
            break;
        }
        case LightKind::sphere: {
            const glm::vec3 dc = light.position - p;
            const float dist2 = glm::dot(dc, dc);
            const float r2 = light.radius_m * light.radius_m;
            if (dist2 <= r2) return s;  // inside the light
            const SphereLightSample ls = sample_sphere_light(dc, dist2, r2, u0, u1);
            s.wi = ls.wi;
            s.pdf = 1.0f / (2.0f * kPi * ls.one_minus_cos_max);
            s.value = light.emission * (2.0f * kPi * ls.one_minus_cos_max);
            s.target = p + ls.wi * ls.t_hit;
            break;
        }
        case LightKind::spot: {
            glm::vec3 wi = light.position - p;
            const float dist2 = glm::dot(wi, wi);
            if (!(dist2 > 0.0f)) return s;
            s.wi = wi / std::sqrt(dist2);
            const float falloff = spot_falloff(light, -glm::dot(s.wi, light.normal));
            if (falloff == 0.0f) return s;
            s.value = light.emission * (falloff / dist2);
            s.target = light.position;
            break;
        }
        case LightKind::distant: {
            s.to_infinity = true;
            if (light.one_minus_cos > 0.0f) {
                s.wi = sample_cone(light.normal, light.one_minus_cos, u0, u1);
                s.pdf = 1.0f / (2.0f * kPi * light.one_minus_cos);
                s.value = light.emission / s.pdf;
            } else {  // a delta: irradiance at normal incidence
                s.wi = light.normal;
                s.value = light.emission;
            }
            break;
        }
        case LightKind::environment: {
            if (light.map && light.sampling == EnvironmentSampling::uniform) {
                const float z = 1.0f - 2.0f * u0;
                const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
                const float phi = 2.0f * kPi * u1;
                s.wi = glm::vec3(r * std::cos(phi), z, r * std::sin(phi));
                s.pdf = 1.0f / (4.0f * kPi);
                s.value = environment_radiance(light, s.wi) / s.pdf;
                s.to_infinity = true;
                break;
            }
            if (light.map && light.sampling == EnvironmentSampling::luminance) {
                const EnvironmentSample es = sample_environment(*light.map, u0, u1);
                if (!(es.pdf > 0.0f)) return s;
                s.wi = light.from_map * es.wi;
                s.pdf = es.pdf;
                s.value = es.radiance / es.pdf;
                s.to_infinity = true;
                break;
            }
            float z;
            s.wi = sample_cosine_hemisphere(n, u0, u1, z);
            if (!(z > 0.0f)) return s;
            s.pdf = z / kPi;
            s.value = environment_radiance(light, s.wi) / s.pdf;
            s.to_infinity = true;
            break;
        }
    }
    s.valid = glm::dot(n_g, s.wi) > 0.0f;
    return s;
}

float light_pdf(const LightData& light, const glm::vec3& from, const glm::vec3& n,
                const glm::vec3& d, float t) {
    switch (light.kind) {
        case LightKind::point:
        case LightKind::spot:
            return 0.0f;
        case LightKind::distant:
            return light.one_minus_cos > 0.0f && glm::dot(d, light.normal) >= light.cos_outer
                       ? 1.0f / (2.0f * kPi * light.one_minus_cos)
                       : 0.0f;
        case LightKind::quad: {
            const float cos_l = -glm::dot(light.normal, d);
            return cos_l > 0.0f ? t * t / (cos_l * light.area_m2) : 0.0f;
        }
        case LightKind::sphere: {
            const glm::vec3 dc = light.position - from;
            return sphere_light_pdf(glm::dot(dc, dc), light.radius_m * light.radius_m);
        }
        case LightKind::environment:
            if (light.map && light.sampling == EnvironmentSampling::luminance)
                return environment_pdf(*light.map, light.to_map * d);
            if (light.map && light.sampling == EnvironmentSampling::uniform)
                return 1.0f / (4.0f * kPi);
            return std::max(0.0f, glm::dot(n, d)) / kPi;
    }
    return 0.0f;
}

}  // namespace lensbake::render
