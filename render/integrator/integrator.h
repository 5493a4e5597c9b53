#pragma once
// Two integrators (the scene's render.integrator, docs/scene-format.md):
//
// `whitted`, radiance(): recursive (Whitted-style) ray tracing, as in Andrews & Lubitz 2019:
//  - emitters (quad and sphere lights, emissive materials, the environment) are seen directly
//    and in reflections; point lights are not visible;
//  - at a diffuse surface (and under the albedo of mirror and glossy materials) direct light
//    from every light, one sample per light per hit, with a shadow ray; lights that cannot
//    reach the point get no ray (a quad light facing away, a light below the tangent plane);
//    diffuse surfaces do not recurse;
//  - mirror (tinted) and glossy reflection (GGX, visible-normal sampling; the weight tint *
//    G1(wi) never exceeds tint, so energy is never created) recurse, up to max_depth
//    reflection rays per camera ray; smooth glass (dielectric) and metals (conductor) recurse the
//    same way, glass with one ray, reflected or refracted with the Fresnel probability.
//
// `path`, path_radiance() (path.cpp): unidirectional path tracing. At every vertex whose BSDF
// has a part that is not a delta (render/integrator/bsdf.h), one light sample per light (next-
// event estimation), and one BSDF sample that continues the path; where the BSDF sample hits a
// light that the light samples could also have chosen, the two are weighted by the power
// heuristic (multiple importance sampling). Emissive spheres, quads and meshes are area lights
// too (emitters.h): one of them is sampled per vertex, chosen by power, and weighted against
// the BSDF samples that hit them the same way. Russian roulette from the second
// vertex on (survival probability: the throughput's largest channel, when below 1); at most
// max_depth scattering vertices.
//
// Nothing allocates per sample; the random numbers are SampleStream's (sample_stream.h).
//
// Participating media (render/volume/volume_integrator.h) live in radiance<true>; the renderer
// picks radiance<false> once per render for a scene without volumes, which runs no medium code at
// all.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "render/frame/sample_stream.h"
#include "render/integrator/emitters.h"
#include "render/integrator/textures.h"
#include "render/scene/embree_scene.h"
#include "render/scene/scene.h"
#include "render/texture/environment_map.h"

namespace lensbake::render {

enum class LightKind : std::uint8_t { point, quad, sphere, environment, spot, distant };

// A light as the integrator samples it (scene space).
struct LightData {
    LightKind kind = LightKind::point;
    glm::vec3 position{0.0f};  // point, spot: position; quad: corner; sphere: centre
    glm::vec3 edge_u{0.0f}, edge_v{0.0f};
    glm::vec3 normal{0.0f};  // quad: unit emitting side; spot: unit axis; distant: unit toward it
    float area_m2 = 0.0f;    // quad
    float radius_m = 0.0f;   // sphere
    // spot: the falloff's cosines (cos_outer: zero beyond; cos_inner: full within);
    // distant: cos_outer is the disc's half-angle cosine, one_minus_cos its 1 - cos (exact)
    float cos_outer = 0.0f, cos_inner = 0.0f, one_minus_cos = 0.0f;
    // point, spot: intensity W/sr; distant: irradiance W/m^2 when a delta (one_minus_cos 0),
    // else the disc's radiance; others: radiance W/(m^2 sr)
    glm::vec3 emission{0.0f};
    // environment with a map (render/texture/environment_map.h; null: the constant emission):
    // scene direction d looks up to_map * d; a map direction w is scene direction from_map * w
    const EnvironmentMap* map = nullptr;
    glm::mat3 to_map{1.0f}, from_map{1.0f};
    EnvironmentSampling sampling = EnvironmentSampling::luminance;  // how a map is sampled
};

// The environment's radiance toward scene direction d (the light is an environment).
inline glm::vec3 environment_radiance(const LightData& l, const glm::vec3& d) {
    return l.map ? eval_environment(*l.map, l.to_map * d) : l.emission;
}

// A spot light's intensity factor toward a direction whose cosine with the axis is c: pbrt's
// smoothstep from cos_outer (0) to cos_inner (1).
inline float spot_falloff(const LightData& light, float c) {
    if (c >= light.cos_inner) return 1.0f;
    if (c <= light.cos_outer) return 0.0f;
    const float t = (c - light.cos_outer) / (light.cos_inner - light.cos_outer);
    return t * t * (3.0f - 2.0f * t);
}

// What the discs of distant lights send along a ray that leaves the scene in direction d.
inline glm::vec3 distant_discs(const std::vector<LightData>& lights, const glm::vec3& d) {
    glm::vec3 sum(0.0f);
    for (const LightData& l : lights)
        if (l.kind == LightKind::distant && l.one_minus_cos > 0.0f &&
            glm::dot(d, l.normal) >= l.cos_outer)
            sum += l.emission;
    return sum;
}

struct Media;  // render/volume/medium.h

struct Integrator {
    const EmbreeScene* geometry = nullptr;
    std::vector<Material> materials;
    std::vector<LightData> lights;  // Scene::lights order (light index = hit's light)
    glm::vec3 environment{0.0f};    // radiance of rays that leave the scene
    int max_depth = 5;
    std::uint32_t stride = 2;  // random dimensions per bounce (sample_stream.h)
    bool path = false;         // path_radiance, not radiance
    bool discs = false;        // a distant light with a disc: rays that leave the scene see it
    int environment_map = -1;  // the light index of an environment with a map (rays that leave
                               // the scene look it up), or -1
    // Last, so that the fields above keep their offsets: radiance<false> is then the code of a
    // renderer without volumes, instruction for instruction (docs/BENCHMARKS.md, "Volumes").
    const Media* media = nullptr;  // the scene's volumes; null: none (use radiance<false>)
    // Counts the rays not given to Embree because they are not traceable (below); the renderer
    // fails the render when any was. Null: not counted.
    std::atomic<std::uint64_t>* untraceable_rays = nullptr;
    // path: the emissive shapes, sampled as area lights (emitters.h); empty under whitted
    EmitterSet emitters;
    // the principled materials' layer albedo tables, one per index (materials point into them)
    std::vector<std::shared_ptr<const SpecularAlbedoTable>> albedo_tables;
    TextureList textures;  // the scene's image textures (materials' maps index them)
};

// Embree asserts, and the process aborts, on a ray with a NaN or a coordinate beyond its
// FLT_LARGE (1.844e18); the scene's bounds (config/scene_limits.h) keep every ray far inside,
// and this is the last line: no ray that fails it is traced.
inline constexpr float kMaxTraceableCoordinate = 1.8e18f;
inline bool traceable(const glm::vec3& o, const glm::vec3& d) {
    constexpr float m = kMaxTraceableCoordinate;
    // each comparison is false for NaN
    return std::abs(o.x) <= m && std::abs(o.y) <= m && std::abs(o.z) <= m && std::abs(d.x) <= m &&
           std::abs(d.y) <= m && std::abs(d.z) <= m;
}
inline void count_untraceable(const Integrator& in) {
    if (in.untraceable_rays) in.untraceable_rays->fetch_add(1, std::memory_order_relaxed);
}

Integrator make_integrator(const Scene& scene, const EmbreeScene& geometry);

// Points every principled material at its layer's albedo table (bsdf.h), made once per index
// into `tables`.
void attach_albedo_tables(std::vector<Material>& materials,
                          std::vector<std::shared_ptr<const SpecularAlbedoTable>>& tables);

// The first hit of a ray as Embree reports it (geom_id == RTC_INVALID_GEOMETRY_ID: a miss).
struct RayHit {
    float t = 0.0f;
    unsigned geom_id = RTC_INVALID_GEOMETRY_ID;
    unsigned prim_id = RTC_INVALID_GEOMETRY_ID;
    unsigned inst_id = RTC_INVALID_GEOMETRY_ID;
    float u = 0.0f, v = 0.0f;
};

// Offset of secondary ray origins along the geometric normal (and of shadow segments' ends
// short of a light): well above the float error of a hit point (a few ulp of its coordinates),
// well below any feature of a scene in metres.
inline float ray_offset(const glm::vec3& p) {
    return 2e-5f * (1.0f + std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}));
}

// Does anything lie on o + t d, 0 <= t < t_far (one Embree occlusion ray)?
inline bool occluded(const Integrator& in, const glm::vec3& o, const glm::vec3& d, float t_far) {
    if (!traceable(o, d) || !(t_far >= 0.0f)) {
        count_untraceable(in);
        return true;  // no light along it
    }
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRay ray;
    ray.org_x = o.x, ray.org_y = o.y, ray.org_z = o.z;
    ray.dir_x = d.x, ray.dir_y = d.y, ray.dir_z = d.z;
    ray.tnear = 0.0f;
    ray.tfar = t_far;
    ray.time = 0.0f;
    ray.mask = 0xffffffffu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(in.geometry->handle(), &context, &ray);
    return ray.tfar == -std::numeric_limits<float>::infinity();  // Embree's mark of a hit
}

// Is the segment from a (offset) surface origin to a point on a light blocked? The ray stops a
// light-side offset short of the target, so that the light's own surface never counts as an
// occluder however far the scene lies from the origin.
inline bool segment_occluded(const Integrator& in, const glm::vec3& origin,
                             const glm::vec3& target) {
    const glm::vec3 d = target - origin;
    const float length = std::sqrt(glm::dot(d, d));
    const float t_far = length - ray_offset(target);
    if (!(t_far > 0.0f)) return false;
    return occluded(in, origin, d / length, t_far);
}

// Closest hit of o + t d, t > 0 (one Embree ray).
RayHit intersect(const Integrator& integrator, const glm::vec3& o, const glm::vec3& d);

// Radiance arriving at o from direction -d (scene space, d unit), the ray's first hit given.
// `rays` counts the rays traced here (shadow and reflection rays). kMedia: the integrator has
// media (integrator.media set); radiance<false> is the code path of a scene without volumes.
template <bool kMedia>
glm::vec3 radiance(const Integrator& integrator, glm::vec3 o, glm::vec3 d, RayHit hit,
                   const SampleStream& samples, std::uint64_t& rays);

extern template glm::vec3 radiance<false>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                          const SampleStream&, std::uint64_t&);
extern template glm::vec3 radiance<true>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                         const SampleStream&, std::uint64_t&);

// The same for the path integrator (integrator.path).
template <bool kMedia>
glm::vec3 path_radiance(const Integrator& integrator, glm::vec3 o, glm::vec3 d, RayHit hit,
                        const SampleStream& samples, std::uint64_t& rays);

extern template glm::vec3 path_radiance<false>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                               const SampleStream&, std::uint64_t&);
extern template glm::vec3 path_radiance<true>(const Integrator&, glm::vec3, glm::vec3, RayHit,
                                              const SampleStream&, std::uint64_t&);

}  // namespace lensbake::render
