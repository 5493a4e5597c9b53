#include "render/integrator/emitters.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "render/integrator/bsdf.h"
#include "render/integrator/light_sampling.h"

namespace lensbake::render {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;

bool glows(const Material& m) {
    return m.kind == MaterialKind::emissive && bsdf::luminance(m.radiance) > 0.0f;
}

// The index of the first running sum above u in [begin, end) (the last when none is: rounding).
std::uint32_t pick(const std::vector<float>& cdf, std::uint32_t begin, std::uint32_t end, float u) {
    const auto it = std::upper_bound(cdf.begin() + begin, cdf.begin() + end, u);
    return std::min(static_cast<std::uint32_t>(it - cdf.begin()), end - 1);
}

// u rescaled into [0, 1) within the bin [lo, hi) that it fell in
float rescale(float u, float lo, float hi) {
    return hi > lo ? std::clamp((u - lo) / (hi - lo), 0.0f, 0.99999994f) : 0.0f;
}

}  // namespace

EmitterSet make_emitters(const Scene& scene, const EmbreeScene& geometry) {
    const std::vector<Material>& materials = scene.materials;
    EmitterSet set;
    set.sphere_emitter.assign(geometry.spheres.size(), -1);
    set.quad_emitter.assign(geometry.quads.size(), -1);
    set.instance_emitter.resize(geometry.instances.size());
    const auto add = [&](Emitter e, int& slot) {
        if (!(e.area > 0.0f)) return;
        slot = static_cast<int>(set.emitters.size());
        set.emitters.push_back(e);
    };
    for (std::size_t i = 0; i < geometry.spheres.size(); ++i) {
        const SphereRecord& s = geometry.spheres[i];
        if (s.material < 0 || !glows(materials[s.material])) continue;
        Emitter e;
        e.kind = Emitter::Kind::sphere;
        e.position = s.center;
        e.radius = s.radius;
        e.area = 4.0f * kPi * s.radius * s.radius;
        e.radiance = materials[s.material].radiance;
        add(e, set.sphere_emitter[i]);
    }
    for (std::size_t i = 0; i < geometry.quads.size(); ++i) {
        const QuadRecord& q = geometry.quads[i];
        if (q.material < 0 || !glows(materials[q.material])) continue;
        Emitter e;
        e.kind = Emitter::Kind::quad;
        e.position = q.corner;
        e.edge_u = q.edge_u;
        e.edge_v = q.edge_v;
        e.area = glm::length(glm::cross(q.edge_u, q.edge_v));
        e.radiance = materials[q.material].radiance;
        add(e, set.quad_emitter[i]);
    }
    // instance k is the k-th mesh shape (embree_scene.cpp builds them in that order)
    std::size_t k = 0;
    for (const Shape& shape : scene.shapes) {
        const auto* m = std::get_if<MeshShape>(&shape);
        if (!m) continue;
        const std::size_t i = k++;
        if (i >= geometry.instances.size()) break;
        const InstanceRecord& inst = geometry.instances[i];
        const TriangleMesh& mesh = *inst.mesh;
        const auto material_of = [&](std::size_t t) {
            return inst.group_material ? (*inst.group_material)[mesh.triangle_group[t]]
                                       : inst.material;
        };
        // one emitter per glowing material of the instance (its usemtl groups may differ)
        std::vector<int> done;
        for (std::size_t first = 0; first < mesh.triangles.size(); ++first) {
            const int material = material_of(first);
            if (!glows(materials[material]) ||
                std::find(done.begin(), done.end(), material) != done.end())
                continue;
            done.push_back(material);
            Emitter e;
            e.kind = Emitter::Kind::triangles;
            e.radiance = materials[material].radiance;
            e.first = static_cast<std::uint32_t>(set.triangles.size());
            double area = 0.0;
            for (std::size_t t = first; t < mesh.triangles.size(); ++t) {
                if (material_of(t) != material) continue;
                const glm::uvec3 tri_index = mesh.triangles[t];
                const auto to_scene = [&](std::uint32_t v) {
                    return glm::vec3(m->scene_from_mesh *
                                     glm::dvec4(glm::dvec3(mesh.positions[v]), 1.0));
                };
                EmitterTriangle tri;
                tri.p0 = to_scene(tri_index.x);
                tri.e1 = to_scene(tri_index.y) - tri.p0;
                tri.e2 = to_scene(tri_index.z) - tri.p0;
                const float ta = 0.5f * glm::length(glm::cross(tri.e1, tri.e2));
                if (!(ta > 0.0f)) continue;  // degenerate: never sampled
                area += ta;
                set.triangles.push_back(tri);
                set.triangle_cdf.push_back(static_cast<float>(area));
            }
            e.count = static_cast<std::uint32_t>(set.triangles.size()) - e.first;
            e.area = static_cast<float>(area);
            for (std::uint32_t j = e.first; j < e.first + e.count; ++j)
                set.triangle_cdf[j] = static_cast<float>(set.triangle_cdf[j] / area);
            if (e.count > 0) set.triangle_cdf.back() = 1.0f;
            int slot = -1;
            add(e, slot);
            if (slot >= 0) set.instance_emitter[i].emplace_back(material, slot);
        }
    }
    double total = 0.0;
    for (const Emitter& e : set.emitters) total += bsdf::luminance(e.radiance) * e.area;
    double running = 0.0;
    for (const Emitter& e : set.emitters) {
        const double power = bsdf::luminance(e.radiance) * e.area;
        running += power;
        set.pmf.push_back(static_cast<float>(power / total));
        set.cdf.push_back(static_cast<float>(running / total));
    }
    if (!set.cdf.empty()) set.cdf.back() = 1.0f;
    return set;
}

int emitter_of(const EmitterSet& set, unsigned geom_id, unsigned prim_id, unsigned inst_id,
               int hit_material) {
    if (inst_id != RTC_INVALID_GEOMETRY_ID) {
        const auto& of_material = set.instance_emitter[inst_id - kFirstInstance];
        for (const auto& [material, emitter] : of_material)
            if (material == hit_material) return emitter;
        return -1;
    }
    if (geom_id == kSphereGeometry) return set.sphere_emitter[prim_id];
    if (geom_id == kQuadGeometry) return set.quad_emitter[prim_id];
    return -1;
}

EmitterSample sample_emitters(const EmitterSet& set, const glm::vec3& p, float u_choice, float u0,
                              float u1) {
    EmitterSample s;
    const auto n = static_cast<std::uint32_t>(set.emitters.size());
    const std::uint32_t i = pick(set.cdf, 0, n, u_choice);
    const Emitter& e = set.emitters[i];
    const float choice = set.pmf[i];
    if (!(choice > 0.0f)) return s;
    if (e.kind == Emitter::Kind::sphere) {
        const glm::vec3 dc = e.position - p;
        const float dist2 = glm::dot(dc, dc);
        const float r2 = e.radius * e.radius;
        if (dist2 <= r2) return s;  // inside: left to BSDF sampling
        const SphereLightSample ls = sample_sphere_light(dc, dist2, r2, u0, u1);
        s.wi = ls.wi;
        s.target = p + ls.wi * ls.t_hit;
        s.pdf = choice / (2.0f * kPi * ls.one_minus_cos_max);
        s.value = e.radiance / s.pdf;
        s.valid = true;
        return s;
    }
    glm::vec3 q, normal;
    if (e.kind == Emitter::Kind::quad) {
        q = e.position + u0 * e.edge_u + u1 * e.edge_v;
        normal = glm::cross(e.edge_u, e.edge_v);
    } else {
        // a triangle by area; the choice's number, rescaled within its bin, places the point
        const std::uint32_t k = pick(set.triangle_cdf, e.first, e.first + e.count, u0);
        const float lo = k > e.first ? set.triangle_cdf[k - 1] : 0.0f;
        const float v0 = rescale(u0, lo, set.triangle_cdf[k]);
        const EmitterTriangle& t = set.triangles[k];
        const float r = std::sqrt(v0);  // uniform in the triangle
        q = t.p0 + (r * (1.0f - u1)) * t.e1 + (r * u1) * t.e2;
        normal = glm::cross(t.e1, t.e2);
    }
    const glm::vec3 v = q - p;
    const float dist2 = glm::dot(v, v);
    if (!(dist2 > 0.0f)) return s;
    const float dist = std::sqrt(dist2);
    s.wi = v / dist;
    const float len = glm::length(normal);
    if (!(len > 0.0f)) return s;
    const float cos_l = std::abs(glm::dot(normal, s.wi)) / len;  // both sides glow
    if (!(cos_l > 0.0f)) return s;
    s.pdf = choice * dist2 / (cos_l * e.area);
    s.value = e.radiance / s.pdf;
    s.target = q;
    s.valid = std::isfinite(s.pdf) && s.pdf > 0.0f;
    return s;
}

float emitter_pdf(const EmitterSet& set, int e_index, const glm::vec3& from, const glm::vec3& d,
                  float t, const glm::vec3& n_l) {
    const Emitter& e = set.emitters[e_index];
    const float choice = set.pmf[e_index];
    if (e.kind == Emitter::Kind::sphere) {
        const glm::vec3 dc = e.position - from;
        return choice * sphere_light_pdf(glm::dot(dc, dc), e.radius * e.radius);
    }
    const float cos_l = std::abs(glm::dot(n_l, d));
    return cos_l > 0.0f ? choice * t * t / (cos_l * e.area) : 0.0f;
}

}  // namespace lensbake::render
