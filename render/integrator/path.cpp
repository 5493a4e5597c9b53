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
#include "render/integrator/light_sample.h"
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
