#pragma once
// False-colour maps of scalar images (per-pixel sample counts, error and variance estimates).
//
// The colour table is matplotlib's viridis (S. van der Walt, N. Smith, E. Firing, 2015;
// CC0): perceptually uniform, ordered dark blue -> green -> yellow, readable in grey and with
// colour-vision deficiencies. It is stored as 9 stops sampled at t = k/8 from matplotlib's
// 256-entry table and interpolated linearly in encoded sRGB, as matplotlib does.
//
// | option      | type  | default | meaning                                                 |
// |-------------|-------|---------|---------------------------------------------------------|
// | `log_scale` | bool  | false   | map log10(value); values <= 0 go to the low end          |
// | `min_value` | float | NaN     | value mapped to the low end; NaN = smallest finite value |
// |             |       |         | in the image (smallest positive one with log_scale)      |
// | `max_value` | float | NaN     | value mapped to the high end; NaN = largest finite value |
//
// Values outside [min_value, max_value] clamp to the ends; NaN pixels are black (viridis has
// no black, so they stand out). If the range is a single value, every pixel gets the low end.
// The result is a LINEAR RGB Image whose sRGB encoding is the table's colour, so that
// write_image(".png", heatmap(...)) at exposure 0 shows exactly the viridis colours.

#include <limits>
#include <string>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "common/image/image.h"

namespace lensbake::image {

struct HeatmapOptions {
    bool log_scale = false;
    float min_value = std::numeric_limits<float>::quiet_NaN();
    float max_value = std::numeric_limits<float>::quiet_NaN();
};

// The viridis colour at t in [0, 1] (clamped), in encoded sRGB, each channel in [0, 1].
glm::vec3 viridis_srgb(float t);

// Errors: an invalid image, min_value > max_value, or log_scale with a bound <= 0.
tl::expected<Image, std::string> heatmap(const ScalarImage& values,
                                         const HeatmapOptions& options = {});

}  // namespace lensbake::image
