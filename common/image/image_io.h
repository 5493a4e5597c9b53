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
// | `.png` | 8-bit RGB, sRGB transfer function (sRGB      | any PNG (8 or 16 bit; grey, |
// |        | chunk), value * 2^exposure_stops, clamped    | grey + alpha, RGB, RGBA,   |
// |        |                                              | palette; interlaced): the  |
// |        |                                              | sRGB EOTF decodes every    |
// |        |                                              | sample, grey -> grey RGB,  |
// |        |                                              | alpha dropped              |
//
// read_png gives a PNG's samples as stored, before any transfer function, for callers that
// decode them themselves (render/texture/: sRGB colour or linear data). Its gAMA, cHRM, sRGB
// and iCCP chunks are not applied: the caller says what the samples are.
//
// Reading refuses an image of more than kMaxReadPixels pixels before allocating it, and a PNG
// file too short for its dimensions (deflate compresses at most 1032:1) as truncated.
//
// Writing goes to a temporary file in the target's directory, renamed over the target only
// when the whole file has been written and closed: a failed write never leaves a partial
// image under the final name, and an existing file there stays as it was.
//
// Errors are "path: message".

#include <cstdint>
#include <string>
#include <vector>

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

// An image file claiming more pixels than this (2^28, e.g. 16384 x 16384) is refused as
// implausible rather than allocated.
inline constexpr std::int64_t kMaxReadPixels = std::int64_t{1} << 28;

// Reads an .exr, .pfm or .png file. Missing, truncated and corrupt files are errors.
tl::expected<Image, std::string> read_image(const std::string& path);

// A PNG file's samples, expanded but not decoded.
struct PngSamples {
    int width = 0;
    int height = 0;
    // 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA. A palette becomes RGB (RGBA with a tRNS chunk);
    // grey or RGB with a tRNS chunk gains an alpha channel.
    int channels = 0;
    int file_bit_depth = 0;  // as stored: 1, 2, 4, 8 or 16 (a palette's: of its indices)
    // Row-major, y down, channels interleaved, 16 bits: sample / 65535 is the stored value in
    // [0, 1] whatever the file's depth (an 8-bit code c is stored as c * 257, exactly c / 255).
    std::vector<std::uint16_t> samples;
};

// Reads a PNG file (only a regular file: common/config/input_file.h). Errors: "path: message"
// (cannot open, not a PNG file, truncated, a CRC error, too many pixels).
tl::expected<PngSamples, std::string> read_png(const std::string& path);

}  // namespace lensbake::image
