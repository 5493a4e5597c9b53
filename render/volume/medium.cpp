#include "render/volume/medium.h"

#include <algorithm>
#include <cmath>

#include <glm/matrix.hpp>

#include "render/volume/grid.h"

namespace lensbake::render {

namespace {

// The first dimension of (stream, medium)'s random numbers.
inline std::uint32_t first_dim(const Media& media, std::uint32_t stream, std::uint32_t medium) {
    const std::uint64_t slot =
        (std::uint64_t{stream} * media.count() + medium) % std::uint64_t{kVolumeStreams};
    return kFirstVolumeDim + static_cast<std::uint32_t>(slot) * kVolumeStreamDims;
}

// The part [t0, t1] of (0, t_max) where o + t d is inside the box; false when there is none.
inline bool clip_to_box(const glm::vec3& lo, const glm::vec3& hi, const glm::vec3& o,
                        const glm::vec3& d, float t_max, float& t0, float& t1) {
    t0 = 0.0f;
    t1 = t_max;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0f) {
            if (!(o[a] >= lo[a] && o[a] <= hi[a])) return false;
            continue;
        }
        const float inv = 1.0f / d[a];
        float ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return t0 < t1;
}

inline bool clip(const HomogeneousMedium& m, const glm::vec3& o, const glm::vec3& d, float t_max,
                 float& t0, float& t1) {
    if (!m.bounded) {
        t0 = 0.0f;
        t1 = t_max;
        return t_max > 0.0f;
    }
    return clip_to_box(m.box_min, m.box_max, o, d, t_max, t0, t1);
}

inline glm::vec3 transform_point(const glm::mat4& m, const glm::vec3& p) {
    return glm::vec3(m * glm::vec4(p, 1.0f));
}

inline glm::vec3 transform_direction(const glm::mat4& m, const glm::vec3& d) {
    return glm::vec3(m * glm::vec4(d, 0.0f));
}

}  // namespace

Media make_media(const Scene& scene) {
    Media media;
    for (const Volume& volume : scene.volumes) {
        if (const auto* h = std::get_if<HomogeneousVolume>(&volume)) {
            if (!(h->optics.sigma_t > 0.0f)) continue;  // vacuum: nothing to track
            media.homogeneous.push_back(
                {h->optics, h->bounded, glm::vec3(h->box_min), glm::vec3(h->box_max)});
        }
    }
    for (const Volume& volume : scene.volumes) {
        const auto* v = std::get_if<VdbVolume>(&volume);
        if (!v || !(v->optics.sigma_t > 0.0f)) continue;
        GridMedium g;
        g.optics = v->optics;
        g.density = v->density.get();
        const glm::dmat4 scene_from_index = v->scene_from_world * v->density->world_from_index;
        g.index_from_scene = glm::mat4(glm::inverse(scene_from_index));
        // the longest edge of a voxel in scene metres
        const double voxel_m = std::max({glm::length(glm::dvec3(scene_from_index[0])),
                                         glm::length(glm::dvec3(scene_from_index[1])),
                                         glm::length(glm::dvec3(scene_from_index[2]))});
        const std::vector<MajorantGrid>& levels = v->density->majorants;
        g.majorants = &levels.front();
        for (const MajorantGrid& level : levels)
            if (static_cast<double>(v->density->max_value) * v->optics.sigma_t * level.block *
                    voxel_m <=
                1.0)
                g.majorants = &level;
        g.emission = v->emission;
        if (v->emission != VolumeEmission::none) {
            g.emission_grid = v->emission_data.get();
            g.emission_index_from_scene =
                glm::mat4(glm::inverse(v->scene_from_world * v->emission_data->world_from_index));
            g.emission_scale = v->emission_scale;
            g.temperature_scale = v->temperature_scale;
            if (v->emission == VolumeEmission::temperature)
                g.blackbody =
                    BlackbodyTable::make(v->emission_data->max_value * v->temperature_scale);
        }
        media.grids.push_back(std::move(g));
    }
    return media;
}

MediumCollision sample_collision(const Media& media, const glm::vec3& o, const glm::vec3& d,
                                 float t_max, const SampleStream& samples, std::uint32_t stream) {
    MediumCollision nearest;
    float t_cut = t_max;  // only collisions nearer than the nearest so far matter
    std::uint32_t m = 0;
    for (const HomogeneousMedium& h : media.homogeneous) {
        float t0, t1;
        if (clip(h, o, d, t_cut, t0, t1)) {
            // free flight: t0 + exponential(sigma_t)
            const float t =
                t0 - std::log1p(-samples.uniform(first_dim(media, stream, m))) / h.optics.sigma_t;
            if (t < t1) {
                nearest.t = t_cut = t;
                nearest.medium = static_cast<int>(m);
            }
        }
        ++m;
    }
    for (const GridMedium& g : media.grids) {
        const float t = delta_track(*g.density, *g.majorants, g.optics.sigma_t,
                                    transform_point(g.index_from_scene, o),
                                    transform_direction(g.index_from_scene, d), 0.0f, t_cut,
                                    samples, first_dim(media, stream, m), kVolumeStreamDims);
        if (t < 0.0f) {
            nearest.absorbed = true;
            return nearest;
        }
        if (t < t_cut) {
            nearest.t = t_cut = t;
            nearest.medium = static_cast<int>(m);
        }
        ++m;
    }
    return nearest;
}

float transmittance(const Media& media, const glm::vec3& o, const glm::vec3& d, float t_max,
                    const SampleStream& samples, std::uint32_t stream) {
    float optical_depth = 0.0f;  // of the homogeneous media: exact
    for (const HomogeneousMedium& h : media.homogeneous) {
        float t0, t1;
        if (clip(h, o, d, t_max, t0, t1)) optical_depth += h.optics.sigma_t * (t1 - t0);
    }
    float tr = std::exp(-optical_depth);  // exp(-inf) = 0: endless fog
    std::uint32_t m = static_cast<std::uint32_t>(media.homogeneous.size());
    for (const GridMedium& g : media.grids) {
        if (tr == 0.0f) break;
        tr *= ratio_track(*g.density, *g.majorants, g.optics.sigma_t,
                          transform_point(g.index_from_scene, o),
                          transform_direction(g.index_from_scene, d), 0.0f, t_max, samples,
                          first_dim(media, stream, m), kVolumeStreamDims);
        ++m;
    }
    return tr;
}

glm::vec3 collision_emission(const Media& media, int medium, const glm::vec3& p) {
    const int h = static_cast<int>(media.homogeneous.size());
    if (medium < h) return glm::vec3(0.0f);
    const GridMedium& g = media.grids[medium - h];
    if (g.emission == VolumeEmission::none) return glm::vec3(0.0f);
    const float value =
        grid_value(*g.emission_grid, transform_point(g.emission_index_from_scene, p));
    const glm::vec3 le = g.emission == VolumeEmission::grid
                             ? g.emission_scale * value
                             : g.emission_scale * g.blackbody.at(value * g.temperature_scale);
    return (glm::vec3(1.0f) - g.optics.albedo) * le;
}

float extinction(const Media& media, const glm::vec3& p) {
    float sigma = 0.0f;
    for (const HomogeneousMedium& h : media.homogeneous)
        if (!h.bounded || (glm::all(glm::greaterThanEqual(p, h.box_min)) &&
                           glm::all(glm::lessThanEqual(p, h.box_max))))
            sigma += h.optics.sigma_t;
    for (const GridMedium& g : media.grids)
        sigma += g.optics.sigma_t * grid_value(*g.density, transform_point(g.index_from_scene, p));
    return sigma;
}

}  // namespace lensbake::render
