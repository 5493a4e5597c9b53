#pragma once
// The participating media of a render, in scene space (metres), and the estimators the
// integrator needs along a ray o + t d (d unit, t in metres):
//  - sample_collision: the first real collision with any medium, delta tracking: exact
//    free-flight sampling in homogeneous fog, null collisions against the grid's per-block
//    majorants in a VDB grid (render/volume/majorant.h: empty blocks are skipped unsampled);
//  - transmittance: exp(-sigma_t length) in homogeneous fog (exact), ratio tracking in grids.
//
// Several media are independent and their extinctions add. The first collision of the sum is
// the nearest of each medium's own first collision (the minimum of independent free-flight
// distances), and the medium that gave it is the one the ray collided in (chosen with
// probability sigma_i / sigma_t there, as it must be). A medium's search stops at the nearest
// collision found so far; transmittance is the product of the media's.
//
// Media are regions, not surfaces: a ray from the camera (its origin on the lens's front
// element) or from a surface starts inside every medium that contains its origin; fog that
// fills the scene contains the camera.
//
// Random numbers: every estimate draws from a stream of kVolumeStreamDims dimensions that
// belongs to (stream, medium): dimension kFirstVolumeDim + ((stream * media + medium) mod
// kVolumeStreams) * kVolumeStreamDims + k. The integrator numbers its streams per bounce
// (render/volume/volume_integrator.h). All of them lie above the camera's and the surfaces' dimensions.

#include <cstdint>
#include <limits>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "render/frame/sample_stream.h"
#include "render/scene/scene.h"
#include "render/volume/blackbody.h"
#include "render/volume/majorant.h"

namespace lensbake::render {

inline constexpr std::uint32_t kFirstVolumeDim = 1u << 31;
inline constexpr std::uint32_t kVolumeStreamDims = 1u << 14;
inline constexpr std::uint32_t kVolumeStreams = (1u << 31) / kVolumeStreamDims;

struct HomogeneousMedium {
    MediumOptics optics;
    bool bounded = false;  // false: everywhere
    glm::vec3 box_min{0.0f}, box_max{0.0f};
};

struct GridMedium {
    MediumOptics optics;  // sigma_t per unit density
    const VolumeGrid* density = nullptr;
    const MajorantGrid* majorants = nullptr;  // the level of density->majorants it walks
    glm::mat4 index_from_scene{1.0f};
    VolumeEmission emission = VolumeEmission::none;
    const VolumeGrid* emission_grid = nullptr;
    glm::mat4 emission_index_from_scene{1.0f};
    glm::vec3 emission_scale{1.0f};
    float temperature_scale = 1.0f;
    BlackbodyTable blackbody;  // temperature grids
};

// Media are numbered homogeneous first, then grids, in the scene's order within each kind.
struct Media {
    std::vector<HomogeneousMedium> homogeneous;
    std::vector<GridMedium> grids;
    std::uint32_t count() const {
        return static_cast<std::uint32_t>(homogeneous.size() + grids.size());
    }
    const MediumOptics& optics(int medium) const {
        const auto h = static_cast<int>(homogeneous.size());
        return medium < h ? homogeneous[medium].optics : grids[medium - h].optics;
    }
};

// The media of a scene (its VDB grids, which it must outlive; empty when it has no volumes).
// A grid walks the coarsest majorant level whose blocks hold at most one unit of majorant
// optical depth (largest value * sigma_t * block edge), or the finest.
Media make_media(const Scene& scene);

struct MediumCollision {
    float t = std::numeric_limits<float>::infinity();  // along the ray
    int medium = -1;        // the medium it collided in; -1: none before t_max
    bool absorbed = false;  // a grid walk ran out of random numbers: the path ends, dark
};

// The first real collision along o + t d, t in (0, t_max) (t_max may be infinite).
MediumCollision sample_collision(const Media& media, const glm::vec3& o, const glm::vec3& d,
                                 float t_max, const SampleStream& samples, std::uint32_t stream);

// An unbiased estimate of the transmittance of o + t d, t in (0, t_max).
float transmittance(const Media& media, const glm::vec3& o, const glm::vec3& d, float t_max,
                    const SampleStream& samples, std::uint32_t stream);

// What the collision estimator adds for emission at a collision in `medium` at p: sigma_a L_e /
// sigma_t = (1 - albedo) L_e(p). Zero for media without an emission or temperature grid.
glm::vec3 collision_emission(const Media& media, int medium, const glm::vec3& p);

// The extinction coefficient sigma_t at p (1/m), summed over the media; for tests and tools.
float extinction(const Media& media, const glm::vec3& p);

}  // namespace lensbake::render
