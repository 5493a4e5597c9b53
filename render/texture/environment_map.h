#pragma once
// Environment maps: radiance arriving from every direction, read from a lat-long
// (equirectangular) image, and importance sampling of it for direct light.
//
// Direction <-> image, in scene space (right-handed, y up), for a direction w of any length:
//
//     phi   = atan2(w.x, -w.z)     azimuth: 0 toward -z, pi/2 toward +x, +-pi toward +z
//     theta = acos(w.y / |w|)      polar angle from +y (the zenith)
//     u     = 0.5 + phi / (2 pi)   the image's centre column looks along -z; u = 0 and 1 are
//                                  the seam at +z. Seen from inside (a camera looking along -z)
//                                  the image is not mirrored: +x, to the right, is u = 0.75.
//     v     = 1 - theta / pi       OBJ's v (render/texture/image_texture.h): v = 1 is the
//                                  image's top row (the zenith), v = 0 its bottom (the nadir)
//
// Texel (x, y), row y = 0 the file's top row, covers u in [x, x + 1) / width and theta in
// [y, y + 1) pi / height: a solid angle of (2 pi / width) (cos(pi y / height) - cos(pi (y + 1) /
// height)).
//
// Lookups and sampling, for a map of the nearest-texel kind throughout:
// - eval_environment: the radiance of the texel the direction falls in (nearest texel, no
//   filtering), times the scale; W / (m^2 sr).
// - sample_environment: picks a texel with probability proportional to its luminance (Rec. 709)
//   times its solid angle (the exact sin(theta) weighting of its row), then a direction
//   uniformly, in solid angle, within it (phi uniform, cos(theta) uniform). Its pdf is constant
//   over each texel, pdf = P(texel) / solid angle(texel), so it is exactly proportional to the
//   luminance of eval: eval / pdf has the same luminance, the map's integral, for every sample.
//   A texel of zero radiance is never sampled and has pdf 0.
// - environment_pdf: that density per steradian, for a direction found otherwise (BSDF
//   sampling, for MIS); sample_environment's pdf is environment_pdf(wi), exactly.
// - A map that is black everywhere (or a scale of 0) samples uniformly over the sphere (pdf
//   1 / (4 pi)); a black row within a lit map is never sampled.
//
// Building: texel values below 0 (ringing of a filtered HDR) are clamped to 0; the texture's
// values times `scale` must stay within config::kMaxEmission; scale must be finite and >= 0.
// Errors "path: message".

#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "common/sampling/distribution.h"
#include "render/texture/image_texture.h"

namespace lensbake::render {

struct EnvironmentMap {
    std::string path;  // the image's (for messages)
    int width = 0;
    int height = 0;
    float scale = 1.0f;
    std::vector<glm::vec3> radiance;       // texel * scale, row-major, row 0 = the zenith's
    std::vector<float> cos_theta;          // height + 1 row edges: cos(pi y / height), 1 down to -1
    std::vector<float> texel_solid_angle;  // per row, sr
    sampling::Distribution2D distribution;  // over the texels: luminance * solid angle
};

// `image`: a lat-long map (any size; 2:1 is usual), linear (load it with TextureDecoding::linear
// or from an EXR); a grey one gives grey radiance.
tl::expected<EnvironmentMap, std::string> make_environment_map(const ImageTexture& image,
                                                               float scale);

struct EnvironmentSample {
    glm::vec3 wi{0.0f, 1.0f, 0.0f};  // unit direction toward the environment
    glm::vec3 radiance{0.0f};        // eval_environment(wi)
    float pdf = 0.0f;                // per steradian, > 0; environment_pdf(wi)
};

// u0, u1 in [0, 1) (others are clamped).
EnvironmentSample sample_environment(const EnvironmentMap& map, float u0, float u1);

float environment_pdf(const EnvironmentMap& map, const glm::vec3& wi);

glm::vec3 eval_environment(const EnvironmentMap& map, const glm::vec3& wi);

// The mapping above: uv of a direction (u in [0, 1], v in [0, 1]; a NaN or zero direction
// gives (0.5, 1)), and the unit direction of a uv.
glm::vec2 environment_uv(const glm::vec3& wi);
glm::vec3 environment_direction(glm::vec2 uv);

}  // namespace lensbake::render
