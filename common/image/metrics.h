#pragma once
// Error metrics between a rendered image and a reference, and simple image statistics.
//
// | function      | definition (mean over all pixels and the three channels)            |
// |---------------|----------------------------------------------------------------------|
// | `mse`         | (a - b)^2                                                            |
// | `rmse`        | sqrt(mse)                                                            |
// | `relmse`      | (a - b)^2 / (b^2 + eps), b = the reference; eps = 1e-2 by default    |
// |               | keeps dark reference pixels from dominating                          |
// | `region_mean` | per-channel mean over a rectangle (unbiasedness tests compare these) |
// | `luminance`   | Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec. 709 / sRGB primaries)       |
//
// Sums are accumulated in double. Images of different sizes, invalid images and empty or
// out-of-bounds rectangles are errors. A NaN pixel makes the result NaN (on purpose: it must
// not hide).

#include <string>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "common/image/image.h"

namespace lensbake::image {

tl::expected<double, std::string> mse(const Image& a, const Image& b);
tl::expected<double, std::string> rmse(const Image& a, const Image& b);

// Relative MSE of `test` against `reference`; eps (default 1e-2) is added to reference^2.
tl::expected<double, std::string> relmse(const Image& test, const Image& reference,
                                         double eps = 1e-2);

// Per-channel mean of the pixels in `region` (which must lie inside the image, non-empty).
tl::expected<glm::dvec3, std::string> region_mean(const Image& image, const Rect& region);

// Per-channel mean of the whole image.
tl::expected<glm::dvec3, std::string> mean(const Image& image);

inline float luminance(glm::vec3 rgb) {
    return 0.2126f * rgb.r + 0.7152f * rgb.g + 0.0722f * rgb.b;
}

// Per-pixel luminance of a valid image (an invalid one gives an empty ScalarImage).
ScalarImage luminance(const Image& image);

}  // namespace lensbake::image
