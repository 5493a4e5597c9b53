#pragma once
// What a surface does with light, for the path integrator (path.cpp) and the specular rays of
// the Whitted integrator: per material (render/scene/scene.h), the BSDF times the cosine,
// evaluated for a pair of directions, and a direction sampled from it with its weight
// f cos / pdf and its pdf.
//
// | material   | lobes                                                                       |
// |------------|-----------------------------------------------------------------------------|
// | diffuse    | Lambert (albedo)                                                            |
// | mirror     | a perfect mirror (tint) + Lambert (albedo)                                  |
// | glossy     | GGX with a constant Fresnel (tint) + Lambert (albedo)                       |
// | emissive   | Lambert (albedo, 0 unless given) under what it emits                        |
// | dielectric | glass: Fresnel reflection or refraction (index `ior`, tint on               |
// |            | transmission), one chosen with the Fresnel probability; smooth, or rough    |
// |            | (GGX microfacets, Walter et al. 2007) with roughness > 0                    |
// | conductor  | a metal: exact conductor Fresnel (eta, k per channel) or Schlick's from an   |
// |            | artist's colour (the reflectance at normal incidence); smooth or GGX        |
// | principled | glTF's metallic-roughness: GGX with a Fresnel that blends the dielectric's  |
// |            | (index ior) into Schlick's from the base colour as metallic goes to 1, over |
// |            | Lambert (base colour) weighted by (1 - metallic) (1 - E(cos_o)), E the      |
// |            | dielectric layer's directional albedo: what the layer does not reflect      |
// |            | reaches the base, so the albedo is E + (1 - E) base <= 1 (energy kept       |
// |            | exactly for a white base, up to the table's accuracy)                       |
//
// GGX: alpha = roughness^2, Smith's separable shadowing G1(wo) G1(wi), directions sampled from
// the visible normals (Heitz 2018), so that a sample's weight is F G1(wi) <= F: energy is never
// created. Where a material has two lobes, one is chosen per sample with probability in
// proportion to its luminance (the pdf of a direction is the mixture's). All directions are in
// scene space; `n` is the shading normal on the side of wo (the caller flips it), n_g the
// geometric normal on the same side.

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "render/integrator/light_sampling.h"
#include "render/scene/scene.h"

namespace lensbake::render {

// E(cos_o, roughness): the directional albedo of a GGX dielectric layer of one index (Fresnel
// at the microfacet, Smith's G1 G1), integrated by stratified visible-normal samples on a grid
// of kSize x kSize points, read bilinearly.
struct SpecularAlbedoTable {
    static constexpr int kSize = 32;
    float ior = 1.5f;
    float values[kSize * kSize] = {};  // [roughness][cos_o], both from 0 to 1

    float at(float cos_o, float roughness) const {
        const float x = std::clamp(cos_o, 0.0f, 1.0f) * (kSize - 1);
        const float y = std::clamp(roughness, 0.0f, 1.0f) * (kSize - 1);
        const int x0 = std::min(static_cast<int>(x), kSize - 2);
        const int y0 = std::min(static_cast<int>(y), kSize - 2);
        const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
        const float* r0 = values + y0 * kSize;
        const float* r1 = r0 + kSize;
        return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
               fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
    }
};

}  // namespace lensbake::render

namespace lensbake::render::bsdf {

inline constexpr float kPi = std::numbers::pi_v<float>;

inline float luminance(const glm::vec3& c) {
    return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z;
}

// Unpolarised Fresnel reflectance of a dielectric interface. cos_i > 0 on the incident side,
// eta = n_transmitted / n_incident. 1 under total internal reflection.
inline float fresnel_dielectric(float cos_i, float eta) {
    cos_i = std::clamp(cos_i, 0.0f, 1.0f);
    const float sin2_t = (1.0f - cos_i * cos_i) / (eta * eta);
    if (sin2_t >= 1.0f) return 1.0f;
    const float cos_t = std::sqrt(1.0f - sin2_t);
    const float r_par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    const float r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5f * (r_par * r_par + r_perp * r_perp);
}

// Unpolarised Fresnel reflectance of a conductor of complex index eta + i k, from a dielectric
// of index 1 (the exact formula, e.g. Born & Wolf; in the form pbrt-v3 writes as FrConductor).
inline float fresnel_conductor(float cos_i, float eta, float k) {
    cos_i = std::clamp(cos_i, 0.0f, 1.0f);
    const float cos2 = cos_i * cos_i;
    const float sin2 = 1.0f - cos2;
    const float eta2 = eta * eta, k2 = k * k;
    const float t0 = eta2 - k2 - sin2;
    const float a2_plus_b2 = std::sqrt(std::max(0.0f, t0 * t0 + 4.0f * eta2 * k2));
    const float t1 = a2_plus_b2 + cos2;
    const float a = std::sqrt(std::max(0.0f, 0.5f * (a2_plus_b2 + t0)));
    const float t2 = 2.0f * cos_i * a;
    const float rs = (t1 - t2) / std::max(t1 + t2, 1e-30f);
    const float t3 = cos2 * a2_plus_b2 + sin2 * sin2;
    const float t4 = t2 * sin2;
    const float rp = rs * (t3 - t4) / std::max(t3 + t4, 1e-30f);
    return std::clamp(0.5f * (rp + rs), 0.0f, 1.0f);
}

// A conductor's reflectance at the angle whose cosine is cos_i, per channel.
inline glm::vec3 conductor_fresnel(const Material& m, float cos_i) {
    if (m.conductor_schlick) {
        const float c = 1.0f - std::clamp(cos_i, 0.0f, 1.0f);
        const float c5 = c * c * c * c * c;
        return m.tint + (glm::vec3(1.0f) - m.tint) * c5;
    }
    return glm::vec3(fresnel_conductor(cos_i, m.eta.x, m.k.x),
                     fresnel_conductor(cos_i, m.eta.y, m.k.y),
                     fresnel_conductor(cos_i, m.eta.z, m.k.z));
}

// --- GGX -------------------------------------------------------------------------------------

// Smith's masking term for GGX: G1 = 2 / (1 + sqrt(1 + alpha^2 tan^2 theta)).
inline float smith_g1(float cos_theta, float alpha) {
    const float cos2 = cos_theta * cos_theta;
    const float tan2 = std::max(0.0f, 1.0f - cos2) / cos2;
    return 2.0f / (1.0f + std::sqrt(1.0f + alpha * alpha * tan2));
}

// The GGX normal distribution D(m), cos_m = n . m.
inline float ggx_d(float cos_m, float alpha) {
    if (cos_m <= 0.0f) return 0.0f;
    const float a2 = alpha * alpha;
    const float t = cos_m * cos_m * (a2 - 1.0f) + 1.0f;
    return a2 / (kPi * t * t);
}

// A GGX reflection direction by sampling visible normals (Heitz 2018, "Sampling the GGX
// distribution of visible normals"), in the local frame where the normal is +z; m is the
// microfacet normal. Returns G1(wi) (the weight f cos / pdf divided by F), 0 when wi leaves
// below the surface.
inline float sample_ggx(const glm::vec3& wo, float alpha, float u1, float u2, glm::vec3& wi,
                        glm::vec3& m) {
    const glm::vec3 vh = glm::normalize(glm::vec3(alpha * wo.x, alpha * wo.y, wo.z));
    const float len2 = vh.x * vh.x + vh.y * vh.y;
    const glm::vec3 t1 =
        len2 > 0.0f ? glm::vec3(-vh.y, vh.x, 0.0f) / std::sqrt(len2) : glm::vec3(1.0f, 0.0f, 0.0f);
    const glm::vec3 t2 = glm::cross(vh, t1);
    const float r = std::sqrt(u1);
    const float phi = 2.0f * kPi * u2;
    const float p1 = r * std::cos(phi);
    const float s = 0.5f * (1.0f + vh.z);
    const float p2 = (1.0f - s) * std::sqrt(std::max(0.0f, 1.0f - p1 * p1)) + s * r * std::sin(phi);
    const glm::vec3 nh =
        p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0f, 1.0f - p1 * p1 - p2 * p2)) * vh;
    m = glm::normalize(glm::vec3(alpha * nh.x, alpha * nh.y, std::max(1e-6f, nh.z)));
    wi = 2.0f * glm::dot(wo, m) * m - wo;
    if (wi.z <= 0.0f) return 0.0f;
    return smith_g1(wi.z, alpha);
}

// The visible-normal sampling pdf of wi (per steradian): G1(wo) D(m) / (4 cos_o).
inline float ggx_pdf(float cos_o, float cos_m, float alpha) {
    return smith_g1(cos_o, alpha) * ggx_d(cos_m, alpha) / (4.0f * cos_o);
}

// --- the principled material's layer ----------------------------------------------------------

// The smallest GGX alpha: roughness 0 (common in glTF files) is a very sharp lobe, not a delta.
inline constexpr float kMinAlpha = 1e-3f;

// The table for a dielectric layer of index ior (bsdf.cpp).
SpecularAlbedoTable make_specular_albedo_table(float ior);

// --- the material's lobes --------------------------------------------------------------------

inline float ggx_alpha(const Material& m) {
    const float a = m.roughness * m.roughness;
    return m.kind == MaterialKind::principled ? std::max(a, kMinAlpha) : a;
}

// The principled material's specular Fresnel at the microfacet (cos_h = wo . m).
inline glm::vec3 principled_fresnel(const Material& m, float cos_h) {
    const float c = 1.0f - std::clamp(cos_h, 0.0f, 1.0f);
    const float c5 = c * c * c * c * c;
    const glm::vec3 metal = m.albedo + (glm::vec3(1.0f) - m.albedo) * c5;
    return (1.0f - m.metallic) * fresnel_dielectric(cos_h, m.ior) + m.metallic * metal;
}

// The principled material's layer albedo E at cos_o (0 without a table).
inline float principled_layer_albedo(const Material& m, float cos_o) {
    return m.specular_albedo ? m.specular_albedo->at(cos_o, m.roughness) : 0.0f;
}

// The diffuse part's reflectance (Lambert) toward wo (cos_o), for every kind that has one.
inline glm::vec3 diffuse_albedo(const Material& m, float cos_o = 1.0f) {
    switch (m.kind) {
        case MaterialKind::dielectric:
        case MaterialKind::conductor:
            return glm::vec3(0.0f);
        case MaterialKind::principled:
            return m.albedo *
                   ((1.0f - m.metallic) * std::max(0.0f, 1.0f - principled_layer_albedo(m, cos_o)));
        default:
            return m.albedo;
    }
}

// Is there a part that is not a delta (so that light sampling can reach it)?
inline bool has_smooth_part(const Material& m) {
    if (m.kind == MaterialKind::principled) return true;
    if (diffuse_albedo(m) != glm::vec3(0.0f)) return true;
    return (m.kind == MaterialKind::glossy ||
            (m.kind == MaterialKind::conductor && m.roughness > 0.0f));
}

// The specular part's weight for choosing between it and the diffuse part: the luminance of
// its tint (a conductor: 1, it has no diffuse part; principled: its layer's albedo, blended to
// the metal's).
inline float specular_weight(const Material& m, float cos_o) {
    switch (m.kind) {
        case MaterialKind::mirror:
        case MaterialKind::glossy:
            return luminance(m.tint);
        case MaterialKind::conductor:
        case MaterialKind::dielectric:
            return 1.0f;
        case MaterialKind::principled:
            return (1.0f - m.metallic) * principled_layer_albedo(m, cos_o) +
                   m.metallic * std::max(0.05f, luminance(m.albedo));
        default:
            return 0.0f;
    }
}

// The probability of sampling the specular part (the rest: the diffuse part) toward wo.
inline float specular_probability(const Material& m, float cos_o) {
    const float s = specular_weight(m, cos_o);
    const float d = luminance(diffuse_albedo(m, cos_o));
    return s + d > 0.0f ? s / (s + d) : 0.0f;
}

struct Eval {
    glm::vec3 f_cos{0.0f};  // BSDF * |cos wi|
    float pdf = 0.0f;       // of sampling wi by sample() (the smooth parts; per steradian)
};

// The smooth parts at (wo, wi); delta parts (mirrors, smooth glass and metal) contribute
// nothing here. Reflection only: wi on the side of n (and n_g).
inline Eval evaluate(const Material& m, const glm::vec3& n, const glm::vec3& n_g,
                     const glm::vec3& wo, const glm::vec3& wi) {
    Eval e;
    const float cos_i = glm::dot(n, wi);
    const float cos_o = glm::dot(n, wo);
    if (cos_i <= 0.0f || cos_o <= 0.0f || glm::dot(n_g, wi) <= 0.0f) return e;
    const float p_spec = specular_probability(m, cos_o);
    const glm::vec3 albedo = diffuse_albedo(m, cos_o);
    if (albedo != glm::vec3(0.0f)) {
        e.f_cos += albedo * (cos_i / kPi);
        e.pdf += (1.0f - p_spec) * cos_i / kPi;
    }
    const bool rough_metal = m.kind == MaterialKind::conductor && m.roughness > 0.0f;
    const bool principled = m.kind == MaterialKind::principled;
    if (m.kind == MaterialKind::glossy || rough_metal || principled) {
        const float alpha = ggx_alpha(m);
        const glm::vec3 h = glm::normalize(wo + wi);
        const float cos_m = glm::dot(n, h);
        const float d = ggx_d(cos_m, alpha);
        const glm::vec3 f = rough_metal  ? conductor_fresnel(m, glm::dot(wo, h))
                            : principled ? principled_fresnel(m, glm::dot(wo, h))
                                         : m.tint;
        // f cos_i = F D G1(wo) G1(wi) / (4 cos_o)
        e.f_cos += f * (d * smith_g1(cos_o, alpha) * smith_g1(cos_i, alpha) / (4.0f * cos_o));
        e.pdf += p_spec * ggx_pdf(cos_o, cos_m, alpha);
    }
    return e;
}

struct Sample {
    glm::vec3 wi{0.0f};
    glm::vec3 weight{0.0f};    // f |cos| / pdf; 0: the path ends
    float pdf = 0.0f;          // per steradian; meaningless for a delta
    bool delta = false;        // a mirror direction or a refraction (no light sampling can match)
    bool transmitted = false;  // wi on the other side of the surface
    // the (n_o / n_i)^2 of a refraction that the weight includes (1 otherwise): radiance, not
    // energy, so Russian roulette leaves it out
    float radiance_scale = 1.0f;
};

// A sample of a smooth part weighed against the whole mixture (one-sample MIS over the parts):
// pdf and weight f cos / pdf from evaluate() at its direction; the weight stays 0 where the
// mixture has no density there.
inline Sample with_mixture_weight(const Material& m, const glm::vec3& n, const glm::vec3& n_g,
                                  const glm::vec3& wo, Sample s) {
    const Eval e = evaluate(m, n, n_g, wo, s.wi);
    if (!(e.pdf > 0.0f)) return s;
    s.pdf = e.pdf;
    s.weight = e.f_cos / e.pdf;
    return s;
}

// A direction from the whole BSDF. u0, u1: the direction; u_lobe: the choice between parts
// (and between reflection and refraction). `entering`: wo is on the outside of the surface (the
// side its geometric normal faces), which for glass decides which index is on which side.
inline Sample sample(const Material& m, const glm::vec3& n, const glm::vec3& n_g,
                     const glm::vec3& wo, bool entering, float u0, float u1, float u_lobe) {
    Sample s;
    const float cos_o = glm::dot(n, wo);
    if (m.kind == MaterialKind::dielectric && m.roughness > 0.0f) {
        // rough glass (Walter et al. 2007) with visible-normal sampling: a microfacet normal,
        // then reflection or refraction about it with its Fresnel probability; the weight is
        // G1(wi) either way (times tint / eta^2 through it), so energy is never created. No
        // light sampling reaches it: lights are found by these samples (delta: weight 1).
        const float eta = entering ? m.ior : 1.0f / m.ior;
        s.delta = true;
        s.pdf = 1.0f;
        if (cos_o <= 0.0f) return s;
        const float alpha = std::max(ggx_alpha(m), kMinAlpha);
        glm::vec3 t, b;
        basis(n, t, b);
        const glm::vec3 wo_local(glm::dot(wo, t), glm::dot(wo, b), cos_o);
        glm::vec3 reflected, h;
        sample_ggx(wo_local, alpha, u0, u1, reflected, h);
        const float cos_h = glm::dot(wo_local, h);
        if (!(cos_h > 0.0f)) return s;
        const float f = fresnel_dielectric(cos_h, eta);
        glm::vec3 wi_local;
        if (u_lobe < f) {
            wi_local = 2.0f * cos_h * h - wo_local;
            if (wi_local.z <= 0.0f) return s;
        } else {
            const float sin2_t = (1.0f - cos_h * cos_h) / (eta * eta);
            const float cos_t = std::sqrt(std::max(0.0f, 1.0f - sin2_t));
            wi_local = -wo_local / eta + (cos_h / eta - cos_t) * h;
            if (wi_local.z >= 0.0f) return s;
            s.transmitted = true;
        }
        s.wi = glm::normalize(wi_local.x * t + wi_local.y * b + wi_local.z * n);
        const float side = glm::dot(n_g, s.wi);
        if (s.transmitted ? side >= 0.0f : side <= 0.0f) return s;
        const float g1 = smith_g1(std::abs(wi_local.z) / glm::length(wi_local), alpha);
        s.weight = s.transmitted ? m.tint * (g1 / (eta * eta)) : glm::vec3(g1);
        if (s.transmitted) s.radiance_scale = 1.0f / (eta * eta);
        return s;
    }
    if (m.kind == MaterialKind::dielectric) {
        const float eta = entering ? m.ior : 1.0f / m.ior;  // n_transmitted / n_incident
        const float cos_i = std::abs(cos_o);
        const float f = fresnel_dielectric(cos_i, eta);
        s.delta = true;
        s.pdf = 1.0f;
        if (u_lobe < f) {  // reflect: weight F / F
            s.wi = 2.0f * cos_o * n - wo;
            s.weight = glm::vec3(1.0f);
            return s;
        }
        // refract (Snell): wt = -wo / eta + (cos_i / eta - cos_t) n
        const float sin2_t = (1.0f - cos_i * cos_i) / (eta * eta);
        const float cos_t = std::sqrt(std::max(0.0f, 1.0f - sin2_t));
        s.wi = glm::normalize(-wo / eta + (cos_i / eta - cos_t) * n);
        s.transmitted = true;
        // radiance / n^2 is what refraction keeps: L_o = T L_i (n_o / n_i)^2
        s.weight = m.tint / (eta * eta);
        s.radiance_scale = 1.0f / (eta * eta);
        return s;
    }
    if (cos_o <= 0.0f) return s;
    const float p_spec = specular_probability(m, cos_o);
    const bool choose_specular = u_lobe < p_spec;
    if (!choose_specular) {  // cosine-weighted hemisphere about n
        float cos_i;
        s.wi = sample_cosine_hemisphere(n, u0, u1, cos_i);
        if (glm::dot(n_g, s.wi) <= 0.0f) return s;
        return with_mixture_weight(m, n, n_g, wo, s);
    }
    const bool smooth_metal = m.kind == MaterialKind::conductor && m.roughness == 0.0f;
    if (m.kind == MaterialKind::mirror || smooth_metal) {
        s.wi = 2.0f * cos_o * n - wo;
        s.delta = true;
        s.pdf = 1.0f;
        const glm::vec3 f = smooth_metal ? conductor_fresnel(m, cos_o) : m.tint;
        s.weight = f / p_spec;
        if (glm::dot(n_g, s.wi) <= 0.0f) s.weight = glm::vec3(0.0f);
        return s;
    }
    // glossy, rough metal, principled: GGX
    glm::vec3 t, b;
    basis(n, t, b);
    const glm::vec3 wo_local(glm::dot(wo, t), glm::dot(wo, b), cos_o);
    glm::vec3 wi_local, m_local;
    if (sample_ggx(wo_local, ggx_alpha(m), u0, u1, wi_local, m_local) == 0.0f) return s;
    s.wi = glm::normalize(wi_local.x * t + wi_local.y * b + wi_local.z * n);
    if (glm::dot(n_g, s.wi) <= 0.0f) return s;
    return with_mixture_weight(m, n, n_g, wo, s);
}

}  // namespace lensbake::render::bsdf
