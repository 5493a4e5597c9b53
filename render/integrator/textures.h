#pragma once
// A textured material at a surface hit (scene.h, Material::albedo_map and the others): the
// material with its textures looked up at the hit's uv, and its shading normal bent by a normal
// map. Untextured materials are used as they are (no copy, no lookup).
//
// - albedo_map: texel (RGB, bilinear) times the material's albedo, clamped so that albedo +
//   tint <= 1 per channel (an EXR's texels may exceed 1; the surface must not reflect more than
//   it receives).
// - roughness_map, metallic_map: one channel's texel times the material's value, clamped to
//   [0, 1].
// - normal_map: a tangent-space normal n_t = 2 texel - 1 (OpenGL's convention, +y along +v, as
//   glTF), in the frame (dpdu, bitangent_sign cross(n, dpdu), n) of the hit
//   (render/scene/embree_scene.h); the bent normal replaces n_shading, and is put back on the
//   geometric normal's side where it would leave it.

#include <algorithm>
#include <memory>
#include <vector>

#include <glm/geometric.hpp>

#include "render/scene/embree_scene.h"
#include "render/scene/scene.h"
#include "render/texture/image_texture.h"

namespace lensbake::render {

using TextureList = std::vector<std::shared_ptr<const ImageTexture>>;

// The material at the hit: `m` itself, or `local` filled with its textured values. The normal
// map (if any) changes s.n_shading; call before the normals are flipped toward the ray.
inline const Material& textured_material(const Material& m, const TextureList& textures,
                                         SurfaceHit& s, Material& local) {
    if (!m.textured()) return m;
    local = m;
    if (m.albedo_map >= 0) {
        const glm::vec3 a = eval_texture(*textures[m.albedo_map], s.uv) * m.albedo;
        local.albedo = glm::clamp(a, glm::vec3(0.0f), glm::vec3(1.0f) - m.tint);
    }
    if (m.roughness_map >= 0)
        local.roughness =
            std::clamp(eval_texture_channel(*textures[m.roughness_map], s.uv, m.roughness_channel) *
                           m.roughness,
                       m.kind == MaterialKind::glossy ? 1e-3f : 0.0f, 1.0f);
    if (m.metallic_map >= 0)
        local.metallic = std::clamp(
            eval_texture_channel(*textures[m.metallic_map], s.uv, m.metallic_channel) * m.metallic,
            0.0f, 1.0f);
    if (m.normal_map >= 0) {
        const glm::vec3 t = eval_texture(*textures[m.normal_map], s.uv) * 2.0f - 1.0f;
        const glm::vec3 n = s.n_shading;
        const glm::vec3 b = s.bitangent_sign * glm::cross(n, s.dpdu);
        glm::vec3 bent = t.x * s.dpdu + t.y * b + t.z * n;
        const float len = glm::length(bent);
        if (len > 0.0f) {
            bent /= len;
            // a bent normal on the far side of the surface would shade its back: keep it in front
            const float below = glm::dot(bent, s.n_geometric) * glm::dot(n, s.n_geometric);
            if (below > 0.0f) s.n_shading = bent;
        }
    }
    return local;
}

}  // namespace lensbake::render
