#include "render/integrator/integrator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/trigonometric.hpp>

#include <glm/geometric.hpp>

#include "render/integrator/bsdf.h"
#include "render/integrator/light_sample.h"
#include "render/integrator/light_sampling.h"
#include "render/volume/volume_integrator.h"

namespace lensbake::render {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kInfinity = std::numeric_limits<float>::infinity();

// One light's sample through sample_light (light_sample.h), for the lights the paper did not
// have: L cos / pdf, zero when it is below the surface or blocked; `d` its first dimension.
template <bool kMedia>
glm::vec3 sampled_light(const Integrator& in, const LightData& light, std::size_t i,
                        const glm::vec3& p, const glm::vec3& n_s, const glm::vec3& n_g,
                        const glm::vec3& origin, const SampleStream& samples, std::uint32_t d,
                        [[maybe_unused]] int bounce, std::uint64_t& rays) {
    const LightSample ls =
        sample_light(light, p, n_s, n_g, samples.uniform(d), samples.uniform(d + 1));
    const float cos_s = glm::dot(n_s, ls.wi);
    if (!ls.valid || cos_s <= 0.0f) return glm::vec3(0.0f);
    ++rays;
    if (ls.to_infinity ? occluded(in, origin, ls.wi, kInfinity)
                       : segment_occluded(in, origin, ls.target))
        return glm::vec3(0.0f);
    float tr = 1.0f;
    if constexpr (kMedia)
        tr = ls.to_infinity
                 ? shadow_transmittance_to_infinity(in, origin, ls.wi, samples, bounce, i)
                 : shadow_transmittance(in, origin, ls.target, samples, bounce, i);
    return ls.value * (tr * cos_s);
}

// Irradiance-like sum over the lights at p: sum of L cos / pdf per light (one sample each), so
// that reflected radiance = albedo / pi * sum. n_s, n_g: shading and geometric normals on the
// side the light must arrive from. kMedia: each shadow ray is weighted by the media's
// transmittance (volume_integrator.h; `bounce` numbers its random stream).
template <bool kMedia>
glm::vec3 direct_light(const Integrator& in, const glm::vec3& p, const glm::vec3& n_s,
                       const glm::vec3& n_g, const SampleStream& samples, std::uint32_t dim,
                       [[maybe_unused]] int bounce, std::uint64_t& rays) {
    const glm::vec3 origin = p + n_g * ray_offset(p);
    glm::vec3 sum(0.0f);
    for (size_t i = 0; i < in.lights.size(); ++i) {
        const LightData& light = in.lights[i];
        const std::uint32_t d = dim + 2 + 2 * static_cast<std::uint32_t>(i);
        switch (light.kind) {
            case LightKind::point: {
                glm::vec3 wi = light.position - p;
                const float dist2 = glm::dot(wi, wi);
                if (!(dist2 > 0.0f)) break;  // the light on the point: no direction to it
                const float dist = std::sqrt(dist2);
                wi /= dist;
                const float cos_s = glm::dot(n_s, wi);
                if (cos_s <= 0.0f || glm::dot(n_g, wi) <= 0.0f) break;  // behind the surface
                ++rays;
                if (segment_occluded(in, origin, light.position)) break;
                if constexpr (kMedia) {
                    sum += light.emission *
                           (shadow_transmittance(in, origin, light.position, samples, bounce, i) *
                            cos_s / dist2);
                    break;
                }
                sum += light.emission * (cos_s / dist2);  // E = I cos / r^2
                break;
            }
            case LightKind::quad: {
                // one-sided: nothing reaches points behind the light's plane
                if (glm::dot(light.normal, p - light.position) <= 0.0f) break;
                // nothing reaches a point whose tangent plane has the whole light below it
                const glm::vec3 c0 = light.position - p;
                if (glm::dot(n_g, c0) <= 0.0f && glm::dot(n_g, c0 + light.edge_u) <= 0.0f &&
                    glm::dot(n_g, c0 + light.edge_v) <= 0.0f &&
                    glm::dot(n_g, c0 + light.edge_u + light.edge_v) <= 0.0f)
                    break;
                const glm::vec3 q = c0 + samples.uniform(d) * light.edge_u +
                                    samples.uniform(d + 1) * light.edge_v;  // uniform in area
                const float dist2 = glm::dot(q, q);
                if (!(dist2 > 0.0f)) break;  // the sample on the point: no direction to it
                const float dist = std::sqrt(dist2);
                const glm::vec3 wi = q / dist;
                const float cos_s = glm::dot(n_s, wi);
                const float cos_l = -glm::dot(light.normal, wi);
                if (cos_s <= 0.0f || cos_l <= 0.0f || glm::dot(n_g, wi) <= 0.0f) break;
                ++rays;
                if (segment_occluded(in, origin, p + q)) break;
                if constexpr (kMedia) {
                    sum += light.emission *
                           (shadow_transmittance(in, origin, p + q, samples, bounce, i) * cos_s *
                            cos_l * light.area_m2 / dist2);
                    break;
                }
                // area sampling: L cos_s cos_l / r^2 / (1 / A)
                sum += light.emission * (cos_s * cos_l * light.area_m2 / dist2);
                break;
            }
            case LightKind::sphere: {
                const glm::vec3 dc = light.position - p;
                const float dist2 = glm::dot(dc, dc);
                const float r2 = light.radius_m * light.radius_m;
                if (dist2 <= r2) break;                           // inside the light
                if (glm::dot(n_g, dc) <= -light.radius_m) break;  // wholly below the horizon
                const SphereLightSample ls =
                    sample_sphere_light(dc, dist2, r2, samples.uniform(d), samples.uniform(d + 1));
                const glm::vec3& wi = ls.wi;
                const float t_hit = ls.t_hit, one_minus_cos_max = ls.one_minus_cos_max;
                const float cos_s = glm::dot(n_s, wi);
                if (cos_s <= 0.0f || glm::dot(n_g, wi) <= 0.0f) break;
                ++rays;
                if (segment_occluded(in, origin, p + wi * t_hit)) break;
                if constexpr (kMedia) {
                    sum += light.emission *
                           (shadow_transmittance(in, origin, p + wi * t_hit, samples, bounce, i) *
                            cos_s * 2.0f * kPi * one_minus_cos_max);
                    break;
                }
                sum += light.emission * (cos_s * 2.0f * kPi * one_minus_cos_max);
                break;
            }
            case LightKind::spot:
            case LightKind::distant:
                sum += sampled_light<kMedia>(in, light, i, p, n_s, n_g, origin, samples, d, bounce,
                                             rays);
                break;
            case LightKind::environment: {
                if (light.map && light.sampling != EnvironmentSampling::cosine) {
                    sum += sampled_light<kMedia>(in, light, i, p, n_s, n_g, origin, samples, d,
                                                 bounce, rays);
                    break;
                }
                // cosine-weighted hemisphere: L cos / (cos / pi) = pi L
                const float r = std::sqrt(samples.uniform(d));
                const float phi = 2.0f * kPi * samples.uniform(d + 1);
                glm::vec3 t, b;
                basis(n_s, t, b);
                const float z = std::sqrt(std::max(0.0f, 1.0f - r * r));
                const glm::vec3 wi = (r * std::cos(phi)) * t + (r * std::sin(phi)) * b + z * n_s;
                if (glm::dot(n_g, wi) <= 0.0f) break;
                ++rays;
                if (occluded(in, origin, wi, kInfinity)) break;
                const glm::vec3 l = light.map ? environment_radiance(light, wi) : light.emission;
                if constexpr (kMedia) {
                    sum +=
                        l * (shadow_transmittance_to_infinity(in, origin, wi, samples, bounce, i) *
                             kPi);
                    break;
                }
                sum += l * kPi;
                break;
            }
        }
    }
    return sum;
}

}  // namespace

void attach_albedo_tables(std::vector<Material>& materials,
                          std::vector<std::shared_ptr<const SpecularAlbedoTable>>& tables) {
    for (Material& m : materials) {
        if (m.kind != MaterialKind::principled) continue;
        const SpecularAlbedoTable* table = nullptr;
        for (const auto& t : tables)
            if (t->ior == m.ior) table = t.get();
        if (!table) {
            tables.push_back(std::make_shared<const SpecularAlbedoTable>(
                bsdf::make_specular_albedo_table(m.ior)));
            table = tables.back().get();
        }
        m.specular_albedo = table;
    }
}

Integrator make_integrator(const Scene& scene, const EmbreeScene& geometry) {
    Integrator in;
    in.geometry = &geometry;
    in.materials = scene.materials;
    for (Material& m : in.materials) m.name.clear();  // a textured hit copies its material
    in.textures = scene.textures;
    attach_albedo_tables(in.materials, in.albedo_tables);
    in.max_depth = scene.render.max_depth;
    in.path = scene.render.integrator == IntegratorKind::path;
    for (const Light& light : scene.lights) {
        LightData l;
        if (const auto* p = std::get_if<PointLight>(&light)) {
            l.kind = LightKind::point;
            l.position = glm::vec3(p->position);
            l.emission = p->intensity;
        } else if (const auto* q = std::get_if<QuadLight>(&light)) {
            l.kind = LightKind::quad;
            l.position = glm::vec3(q->corner);
            l.edge_u = glm::vec3(q->edge_u);
            l.edge_v = glm::vec3(q->edge_v);
            const glm::dvec3 n = glm::cross(q->edge_u, q->edge_v);
            l.normal = glm::vec3(glm::normalize(n));
            l.area_m2 = static_cast<float>(glm::length(n));
            l.emission = q->radiance;
        } else if (const auto* s = std::get_if<SphereLight>(&light)) {
            l.kind = LightKind::sphere;
            l.position = glm::vec3(s->center);
            l.radius_m = static_cast<float>(s->radius);
            l.emission = s->radiance;
        } else if (const auto* e = std::get_if<EnvironmentLight>(&light)) {
            l.kind = LightKind::environment;
            l.emission = e->radiance;
            in.environment = e->radiance;
            if (e->map) {
                l.map = e->map.get();
                const double a = glm::radians(e->rotate_deg);
                // from_map: a rotation by a about +y (right-handed: +z toward +x for a > 0)
                l.from_map = glm::mat3(glm::dmat3(std::cos(a), 0.0, -std::sin(a), 0.0, 1.0, 0.0,
                                                  std::sin(a), 0.0, std::cos(a)));
                l.to_map = glm::transpose(l.from_map);
                l.sampling = e->sampling;
                in.environment_map = static_cast<int>(in.lights.size());
            }
        } else if (const auto* spot = std::get_if<SpotLight>(&light)) {
            l.kind = LightKind::spot;
            l.position = glm::vec3(spot->position);
            l.normal = glm::vec3(spot->direction);
            l.emission = spot->intensity;
            const double outer = glm::radians(spot->cone_deg);
            l.cos_outer = static_cast<float>(std::cos(outer));
            l.cos_inner = static_cast<float>(std::cos(outer - glm::radians(spot->cone_delta_deg)));
        } else if (const auto* sun = std::get_if<DistantLight>(&light)) {
            l.kind = LightKind::distant;
            l.normal = glm::vec3(sun->direction);
            const double half = 0.5 * glm::radians(sun->angle_deg);
            const double sin_half = std::sin(half);
            l.cos_outer = static_cast<float>(std::cos(half));
            // 1 - cos = 2 sin^2(half / 2), without cancellation
            l.one_minus_cos = static_cast<float>(2.0 * std::pow(std::sin(0.5 * half), 2.0));
            // a uniform disc of half-angle h gives a surface facing it E = L pi sin^2 h
            l.emission = l.one_minus_cos > 0.0f
                             ? glm::vec3(glm::dvec3(sun->irradiance) /
                                         (std::numbers::pi * sin_half * sin_half))
                             : sun->irradiance;
            in.discs = in.discs || l.one_minus_cos > 0.0f;
        }
        in.lights.push_back(l);
    }
    in.stride = (in.path ? 7 : 2) + 2 * static_cast<std::uint32_t>(in.lights.size());
    // Whitted: rough glass takes a third number per bounce (dim + 2, a light's otherwise)
    if (!in.path && in.stride < 3 &&
        std::any_of(in.materials.begin(), in.materials.end(), [](const Material& m) {
            return m.kind == MaterialKind::dielectric && m.roughness > 0.0f;
        }))
        in.stride = 3;
    if (in.path) in.emitters = make_emitters(scene, geometry);
    return in;
}

RayHit intersect(const Integrator& in, const glm::vec3& o, const glm::vec3& d) {
    if (!traceable(o, d)) {
        count_untraceable(in);
        return RayHit{};  // a miss
    }
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh;
    rh.ray.org_x = o.x, rh.ray.org_y = o.y, rh.ray.org_z = o.z;
    rh.ray.dir_x = d.x, rh.ray.dir_y = d.y, rh.ray.dir_z = d.z;
    rh.ray.tnear = 0.0f;
    rh.ray.tfar = kInfinity;
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(in.geometry->handle(), &context, &rh);
    return RayHit{rh.ray.tfar, rh.hit.geomID, rh.hit.primID, rh.hit.instID[0], rh.hit.u, rh.hit.v};
}

template <bool kMedia>
glm::vec3 radiance(const Integrator& in, glm::vec3 o, glm::vec3 d, RayHit hit,
                   const SampleStream& samples, std::uint64_t& rays) {
    glm::vec3 result(0.0f);
    glm::vec3 throughput(1.0f);
    for (int bounce = 0;; ++bounce) {
        if constexpr (kMedia) {  // a collision in a medium before the hit ends the path there
            glm::vec3 scattered;
            if (medium_interaction(in, o, d, hit, samples, bounce, rays, scattered))
                return result + throughput * scattered;
        }
        if (hit.geom_id == RTC_INVALID_GEOMETRY_ID) {
            result += throughput * (in.environment_map >= 0
                                        ? environment_radiance(in.lights[in.environment_map], d)
                                        : in.environment);
            if (in.discs) result += throughput * distant_discs(in.lights, d);
            return result;
        }
        SurfaceHit s =
            in.geometry->surface(o, d, hit.t, hit.geom_id, hit.prim_id, hit.inst_id, hit.u, hit.v);
        if (s.light >= 0) {  // a light's own surface: it emits and reflects nothing
            const LightData& light = in.lights[s.light];
            if (light.kind != LightKind::quad || glm::dot(d, light.normal) < 0.0f)
                result += throughput * light.emission;
            return result;
        }
        Material textured;  // the material's values at the hit, where it has textures
        const Material& m = textured_material(in.materials[s.material], in.textures, s, textured);
        // two-sided surfaces: shade the side the ray arrives on
        const bool entering = !(glm::dot(s.n_geometric, d) > 0.0f);
        if (!entering) {
            s.n_geometric = -s.n_geometric;
            s.n_shading = -s.n_shading;
        }
        const std::uint32_t dim =
            sampling::dim::first_integrator + static_cast<std::uint32_t>(bounce) * in.stride;
        if (m.kind == MaterialKind::emissive) {
            result += throughput * m.radiance;
            if (m.albedo == glm::vec3(0.0f)) return result;
        }
        if (m.kind == MaterialKind::dielectric || m.kind == MaterialKind::conductor) {
            if (bounce >= in.max_depth) return result;
            glm::vec3 n = s.n_shading;
            if (glm::dot(n, -d) <= 0.0f) n = s.n_geometric;
            // smooth glass: the choice between reflection and refraction takes the reflection
            // sample's first number (the direction needs none); rough glass takes a third
            // (the stride has room for it: make_integrator)
            const bool glass = m.kind == MaterialKind::dielectric;
            const bool smooth_glass = glass && m.roughness == 0.0f;
            const bsdf::Sample bs = bsdf::sample(
                m, n, s.n_geometric, -d, entering, smooth_glass ? 0.0f : samples.uniform(dim),
                smooth_glass ? 0.0f : samples.uniform(dim + 1),
                smooth_glass ? samples.uniform(dim) : (glass ? samples.uniform(dim + 2) : 0.0f));
            throughput *= bs.weight;
            if (throughput == glm::vec3(0.0f)) return result;
            o = s.p + (bs.transmitted ? -s.n_geometric : s.n_geometric) * ray_offset(s.p);
            d = glm::normalize(bs.wi);
            ++rays;
            hit = intersect(in, o, d);
            continue;
        }
        if (m.kind == MaterialKind::principled) {  // direct light on the base, one GGX ray
            glm::vec3 n = s.n_shading;
            if (glm::dot(n, -d) <= 0.0f) n = s.n_geometric;
            const glm::vec3 base = bsdf::diffuse_albedo(m, glm::dot(n, -d));
            if (base != glm::vec3(0.0f))
                result += throughput * base *
                          (direct_light<kMedia>(in, s.p, s.n_shading, s.n_geometric, samples, dim,
                                                bounce, rays) /
                           kPi);
            if (bounce >= in.max_depth) return result;
            glm::vec3 t, b;
            basis(n, t, b);
            const glm::vec3 wo(glm::dot(-d, t), glm::dot(-d, b), glm::dot(-d, n));
            glm::vec3 wi_local, m_local;
            const float g1 = bsdf::sample_ggx(wo, bsdf::ggx_alpha(m), samples.uniform(dim),
                                              samples.uniform(dim + 1), wi_local, m_local);
            if (g1 == 0.0f) return result;
            throughput *= bsdf::principled_fresnel(m, glm::dot(wo, m_local)) * g1;
            const glm::vec3 wi = wi_local.x * t + wi_local.y * b + wi_local.z * n;
            if (glm::dot(wi, s.n_geometric) <= 0.0f) return result;
            o = s.p + s.n_geometric * ray_offset(s.p);
            d = glm::normalize(wi);
            ++rays;
            hit = intersect(in, o, d);
            continue;
        }
        if (m.albedo != glm::vec3(0.0f))
            result += throughput * m.albedo *
                      (direct_light<kMedia>(in, s.p, s.n_shading, s.n_geometric, samples, dim,
                                            bounce, rays) /
                       kPi);
        if (m.kind == MaterialKind::diffuse || m.kind == MaterialKind::emissive ||
            bounce >= in.max_depth)
            return result;

        // specular reflection: one ray, about the shading normal
        glm::vec3 wi;
        const glm::vec3 wo = -d;
        glm::vec3 n = s.n_shading;
        if (glm::dot(n, wo) <= 0.0f) n = s.n_geometric;  // interpolated normal faces away
        if (m.kind == MaterialKind::mirror) {
            wi = 2.0f * glm::dot(wo, n) * n - wo;
            throughput *= m.tint;
        } else {
            glm::vec3 t, b;
            basis(n, t, b);
            const glm::vec3 wo_local(glm::dot(wo, t), glm::dot(wo, b), glm::dot(wo, n));
            glm::vec3 wi_local, m_local;
            const float alpha = m.roughness * m.roughness;
            const float weight = bsdf::sample_ggx(wo_local, alpha, samples.uniform(dim),
                                                  samples.uniform(dim + 1), wi_local, m_local);
            if (weight == 0.0f) return result;
            wi = wi_local.x * t + wi_local.y * b + wi_local.z * n;
            throughput *= m.tint * weight;
        }
        if (glm::dot(wi, s.n_geometric) <= 0.0f || throughput == glm::vec3(0.0f)) return result;
        o = s.p + s.n_geometric * ray_offset(s.p);
        d = glm::normalize(wi);
        ++rays;
        hit = intersect(in, o, d);
    }
}

template glm::vec3 radiance<false>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                   const SampleStream&, std::uint64_t&);
template glm::vec3 radiance<true>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                  const SampleStream&, std::uint64_t&);

}  // namespace lensbake::render
