#pragma once
// The sRGB transfer function (IEC 61966-2-1), between linear values and display-encoded
// values, both in [0, 1]. PNG output encodes with it; the heat map decodes its colour table
// (defined in encoded sRGB) with it so that a PNG of the heat map shows the table's colours.

#include <cmath>
#include <cstdint>

namespace lensbake::image {

// Linear -> encoded: 12.92 v below 0.0031308, else 1.055 v^(1/2.4) - 0.055. Input is clamped
// to [0, 1]; NaN encodes as 0.
inline float linear_to_srgb(float linear) {
    if (!(linear > 0.0f)) return 0.0f;  // also catches NaN
    if (linear >= 1.0f) return 1.0f;
    return linear <= 0.0031308f ? 12.92f * linear : 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

// Encoded -> linear: v / 12.92 below 0.04045, else ((v + 0.055) / 1.055)^2.4. Clamped to [0, 1].
inline float srgb_to_linear(float encoded) {
    if (!(encoded > 0.0f)) return 0.0f;
    if (encoded >= 1.0f) return 1.0f;
    return encoded <= 0.04045f ? encoded / 12.92f : std::pow((encoded + 0.055f) / 1.055f, 2.4f);
}

// Linear value -> 8-bit sRGB code, rounded to nearest (0.5 -> 188).
inline std::uint8_t linear_to_srgb8(float linear) {
    return static_cast<std::uint8_t>(std::lround(linear_to_srgb(linear) * 255.0f));
}

}  // namespace lensbake::image
