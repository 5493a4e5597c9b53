#pragma once
// Reading and writing images; the format follows the file extension (case-insensitive).
//
// | ext    | write                                        | read                       |
// |--------|----------------------------------------------|----------------------------|
// | `.exr` | linear RGB, channels R G B, FLOAT (exact) or | R G B (any pixel type;     |
// |        | HALF, ZIP (lossless) compression             | others ignored)            |
// | `.pfm` | binary `PF`, little-endian (scale -1.0),     | `PF` (RGB) and `Pf` (grey, |
// |        | rows bottom to top as the format requires    | read as grey RGB), either  |
// |        |                                              | byte order                 |
// | `.png` | 8-bit RGB, sRGB transfer function (sRGB      | not supported              |
// |        | chunk), value * 2^exposure_stops, clamped    |                            |
//
// Writing goes to a temporary file in the target's directory, renamed over the target only
// when the whole file has been written and closed: a failed write never leaves a partial
// image under the final name, and an existing file there stays as it was.
//
// Errors are "path: message".

#include <string>

#include <tl/expected.hpp>

#include "common/image/image.h"

namespace lensbake::image {

enum class ExrPixelType {
    float32,  // 32-bit float: values round-trip bit for bit
    half16,   // 16-bit half: 11 significant bits, |v| > 65504 becomes infinity; half the size
};

struct WriteOptions {
    ExrPixelType exr_pixel_type = ExrPixelType::float32;
    // PNG only (linear formats store the values as rendered): scales by 2^exposure_stops
    // before encoding.
    float exposure_stops = 0.0f;
};

tl::expected<void, std::string> write_image(const std::string& path, const Image& image,
                                            const WriteOptions& options = {});

// Reads an .exr or .pfm file. Missing, truncated and corrupt files are errors.
tl::expected<Image, std::string> read_image(const std::string& path);

}  // namespace lensbake::image
