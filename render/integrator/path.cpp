// The path integrator (integrator.h, `path`): next-event estimation with multiple importance
// sampling, Russian roulette, a depth limit.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

#include "render/integrator/bsdf.h"
#include "render/integrator/emitters.h"
#include "render/integrator/integrator.h"
#include "render/integrator/light_sampling.h"
#include "render/volume/volume_integrator.h"

namespace lensbake::render {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kInfinity = std::numeric_limits<float>::infinity();

// The power heuristic (beta = 2) weight of a strategy of density a against one of density b,
// a^2 / (a^2 + b^2), through the ratio of the smaller to the larger: densities near a grazing
// light reach 1e22 and their squares would overflow.
inline float power_heuristic(float a, float b) {
    if (!(a > 0.0f)) return 0.0f;
    if (!(b > 0.0f)) return 1.0f;
    if (a >= b) {
        const float r = b / a;
        return 1.0f / (1.0f + r * r);
    }
    const float r = a / b;
    return r * r / (1.0f + r * r);
}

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

// The light sample of light `light` at p, the same directions as the Whitted integrator's
// (integrator.cpp) for the same random numbers. n: the shading normal used at p (an environment
// is sampled cosine-weighted about it), n_g: the geometric one on the same side.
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

// The pdf with which sample_light would have chosen direction d from `from` (normal n there),
// d meeting the light at distance t (an environment: t infinite).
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

// The previous vertex of a path, for weighting what its BSDF sample finds.
struct Vertex {
    glm::vec3 p{0.0f};
    glm::vec3 n{0.0f};  // the shading normal used there
    float pdf = 0.0f;   // of the BSDF sample that left it
    bool delta = true;  // that sample was a delta (or this is the camera): weight 1
};

}  // namespace

template <bool kMedia>
glm::vec3 path_radiance(const Integrator& in, glm::vec3 o, glm::vec3 d, RayHit hit,
                        const SampleStream& samples, std::uint64_t& rays) {
    glm::vec3 result(0.0f);
    glm::vec3 throughput(1.0f);
    Vertex previous;
    float eta_scale = 1.0f;  // the product of 1 / radiance_scale along the path
    const auto lights = static_cast<std::uint32_t>(in.lights.size());
    for (int bounce = 0;; ++bounce) {
        if constexpr (kMedia) {  // single scattering: a collision in a medium ends the path
            glm::vec3 scattered;
            if (medium_interaction(in, o, d, hit, samples, bounce, rays, scattered))
                return result + throughput * scattered;
        }
        if (hit.geom_id == RTC_INVALID_GEOMETRY_ID) {
            for (std::size_t i = 0; i < in.lights.size(); ++i) {
                const LightData& light = in.lights[i];
                if (light.kind == LightKind::distant) {  // its disc, where the ray meets it
                    if (!(light.one_minus_cos > 0.0f &&
                          glm::dot(d, light.normal) >= light.cos_outer))
                        continue;
                } else if (light.kind != LightKind::environment) {
                    continue;
                }
                const float w =
                    previous.delta
                        ? 1.0f
                        : power_heuristic(previous.pdf,
                                          light_pdf(light, previous.p, previous.n, d, kInfinity));
                const glm::vec3 l = light.kind == LightKind::environment
                                        ? environment_radiance(light, d)
                                        : light.emission;
                result += throughput * l * w;
            }
            return result;
        }
        SurfaceHit s =
            in.geometry->surface(o, d, hit.t, hit.geom_id, hit.prim_id, hit.inst_id, hit.u, hit.v);
        if (s.light >= 0) {  // a light's own surface: it emits and reflects nothing
            const LightData& light = in.lights[s.light];
            if (light.kind != LightKind::quad || glm::dot(d, light.normal) < 0.0f) {
                const float w =
                    previous.delta ? 1.0f
                                   : power_heuristic(previous.pdf, light_pdf(light, previous.p,
                                                                             previous.n, d, hit.t));
                result += throughput * light.emission * w;
            }
            return result;
        }
        Material textured;  // the material's values at the hit, where it has textures
        const Material& m = textured_material(in.materials[s.material], in.textures, s, textured);
        const bool entering = glm::dot(s.n_geometric, d) < 0.0f;
        if (!entering) {  // shade the side the ray arrives on
            s.n_geometric = -s.n_geometric;
            s.n_shading = -s.n_shading;
        }
        if (m.kind == MaterialKind::emissive) {
            float w = 1.0f;
            if (!previous.delta && !in.emitters.empty())
                if (const int e =
                        emitter_of(in.emitters, hit.geom_id, hit.prim_id, hit.inst_id, s.material);
                    e >= 0)
                    w = power_heuristic(previous.pdf, emitter_pdf(in.emitters, e, previous.p, d,
                                                                  hit.t, s.n_geometric));
            result += throughput * m.radiance * w;
        }
        if (bounce >= in.max_depth) return result;
        const std::uint32_t dim =
            sampling::dim::first_integrator + static_cast<std::uint32_t>(bounce) * in.stride;
        const glm::vec3 wo = -d;
        glm::vec3 n = s.n_shading;
        if (glm::dot(n, wo) <= 0.0f) n = s.n_geometric;  // interpolated normal faces away

        // next-event estimation: one sample per light
        if (bsdf::has_smooth_part(m)) {
            const glm::vec3 origin = s.p + s.n_geometric * ray_offset(s.p);
            for (std::uint32_t i = 0; i < lights; ++i) {
                const LightData& light = in.lights[i];
                const std::uint32_t dl = dim + 2 + 2 * i;
                const LightSample ls = sample_light(light, s.p, n, s.n_geometric,
                                                    samples.uniform(dl), samples.uniform(dl + 1));
                if (!ls.valid) continue;
                const bsdf::Eval e = bsdf::evaluate(m, n, s.n_geometric, wo, ls.wi);
                if (e.f_cos == glm::vec3(0.0f)) continue;
                ++rays;
                if (ls.to_infinity ? occluded(in, origin, ls.wi, kInfinity)
                                   : segment_occluded(in, origin, ls.target))
                    continue;
                float transmittance = 1.0f;
                if constexpr (kMedia)
                    transmittance = ls.to_infinity ? shadow_transmittance_to_infinity(
                                                         in, origin, ls.wi, samples, bounce, i)
                                                   : shadow_transmittance(in, origin, ls.target,
                                                                          samples, bounce, i);
                const float w = ls.pdf > 0.0f ? power_heuristic(ls.pdf, e.pdf) : 1.0f;
                result += throughput * e.f_cos * ls.value * (w * transmittance);
            }
            if (!in.emitters.empty()) {  // one emissive surface, chosen by power
                const std::uint32_t de = dim + 4 + 2 * lights;
                const EmitterSample es =
                    sample_emitters(in.emitters, s.p, samples.uniform(de + 2), samples.uniform(de),
                                    samples.uniform(de + 1));
                if (es.valid && glm::dot(s.n_geometric, es.wi) > 0.0f) {
                    const bsdf::Eval e = bsdf::evaluate(m, n, s.n_geometric, wo, es.wi);
                    if (e.f_cos != glm::vec3(0.0f)) {
                        ++rays;
                        if (!segment_occluded(in, origin, es.target)) {
                            float transmittance = 1.0f;
                            if constexpr (kMedia)  // the stream of a light past the last one
                                transmittance = shadow_transmittance(in, origin, es.target, samples,
                                                                     bounce, lights);
                            result += throughput * e.f_cos * es.value *
                                      (power_heuristic(es.pdf, e.pdf) * transmittance);
                        }
                    }
                }
            }
        }

        // the BSDF sample that continues the path
        const std::uint32_t dx = dim + 2 + 2 * lights;
        const bsdf::Sample bs =
            bsdf::sample(m, n, s.n_geometric, wo, entering, samples.uniform(dim),
                         samples.uniform(dim + 1), samples.uniform(dx));
        if (bs.weight == glm::vec3(0.0f)) return result;
        throughput *= bs.weight;
        eta_scale /= bs.radiance_scale;
        previous = Vertex{s.p, n, bs.pdf, bs.delta};
        // Russian roulette from the second vertex on, on the energy the path carries (without
        // the radiance scaling of refractions, which a path out of glass undoes)
        const float q = std::max({throughput.x, throughput.y, throughput.z}) * eta_scale;
        if (bounce >= 1 && q < 1.0f) {
            if (samples.uniform(dx + 1) >= q) return result;
            throughput /= q;
        }
        o = s.p + (bs.transmitted ? -s.n_geometric : s.n_geometric) * ray_offset(s.p);
        d = glm::normalize(bs.wi);
        ++rays;
        hit = intersect(in, o, d);
    }
}

template glm::vec3 path_radiance<false>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                        const SampleStream&, std::uint64_t&);
template glm::vec3 path_radiance<true>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                       const SampleStream&, std::uint64_t&);

}  // namespace lensbake::render
