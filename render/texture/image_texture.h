#pragma once
// Image textures: linear float texels read from an image file, looked up at a surface's uv
// with bilinear filtering. Materials hold them through texture_cache.h, which reads each file
// once however many materials name it.
//
// | file   | texels                                   | decoding                                |
// |--------|------------------------------------------|-----------------------------------------|
// | `.png` | grey, grey + alpha -> 1 channel; RGB,    | `srgb`: the sRGB EOTF (IEC 61966-2-1)   |
// |        | RGBA, palette -> 3; alpha is dropped;    | of code / (2^bits - 1), exact (not a    |
// |        | 8 or 16 bits (1, 2, 4-bit grey too)      | 2.2 gamma); `linear`: code / (2^bits-1) |
// | `.exr` | R G B -> 3 (other channels ignored)      | linear always: the decoding is ignored  |
// | `.pfm` | 3 (grey files as grey RGB)               | linear always                           |
//
// `srgb` is for colour (base colour, albedo, emission); `linear` for data (roughness, metallic,
// normal maps, masks). A PNG's gAMA / iCCP / sRGB chunks are not read: the decoding says what
// its codes are.
//
// Conventions of eval_texture:
// - uv is OBJ's: (0, 0) is the image's bottom-left corner and v grows upward, so v = 0 is the
//   file's bottom row and v = 1 its top (texels are stored as in the file, row 0 = top). glTF's
//   v = 0 is the top row: a glTF caller looks up uv_from_gltf(st) = (s, 1 - t).
// - Texel (x, y) is centred at uv ((x + 0.5) / width, 1 - (y + 0.5) / height); between centres
//   the four nearest texels are blended bilinearly.
// - Repeat wrapping: u and v count modulo 1 (u = 1.25 reads as 0.25, u = -0.25 as 0.75), and
//   the texels beyond one edge are those of the opposite edge, as for a tile.
// - Any float uv gives a finite value inside the range of the texels, never a read outside
//   them: a non-finite component (NaN, +-inf) reads as 0 (so NaN gives the value at uv 0, the
//   blend of the four corner texels), a huge one (|u| >= 2^24, no fraction left in a float)
//   as its fractional part, 0.
//
// Limits and errors: at most kMaxTextureTexels (2^28) texels; an EXR or PFM value that is not
// finite is an error (NaN or infinity in a texture is a broken file, not a colour). Errors are
// "path: message": cannot open, not a regular file, unknown extension, not a PNG file,
// truncated, corrupt, too large.

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "common/config/names.h"
#include "common/image/image.h"
#include "common/image/image_io.h"

namespace lensbake::render {

enum class TextureDecoding { srgb, linear };

inline constexpr config::NameTable<TextureDecoding, 2> kTextureDecodingNames{{
    {TextureDecoding::srgb, "srgb"},
    {TextureDecoding::linear, "linear"},
}};

inline constexpr std::int64_t kMaxTextureTexels = image::kMaxReadPixels;

struct ImageTexture {
    std::string path;  // as loaded (for messages)
    int width = 0;
    int height = 0;
    int channels = 0;           // 1 (grey) or 3 (RGB)
    std::vector<float> texels;  // linear; row-major, y down (row 0 = top), channels interleaved

    float texel(int x, int y, int c) const {
        return texels[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                       static_cast<std::size_t>(x)) *
                          static_cast<std::size_t>(channels) +
                      static_cast<std::size_t>(c)];
    }
};

// Reads a .png, .exr or .pfm file (extension case-insensitive) as a texture.
tl::expected<ImageTexture, std::string> load_image_texture(const std::string& path,
                                                           TextureDecoding decoding);

// A texture of stored samples: `channels` (1 grey, 2 grey + alpha, 3 RGB, 4 RGBA) interleaved,
// row-major, y down, 16 bits (an 8-bit code c as c * 257), decoded as `decoding`; alpha is
// dropped, as for a PNG file. `path` names it in messages. Errors: a size that does not match.
tl::expected<ImageTexture, std::string> make_coded_texture(
    int width, int height, int channels, const std::vector<std::uint16_t>& samples,
    TextureDecoding decoding, const std::string& path);

// A texture of a linear RGB image in memory (3 channels); `path` names it in messages. Errors:
// an invalid image, a value that is not finite.
tl::expected<ImageTexture, std::string> make_image_texture(const image::Image& image,
                                                           const std::string& path);

// The bilinearly filtered RGB at uv (a grey texture's value in all three channels).
glm::vec3 eval_texture(const ImageTexture& texture, glm::vec2 uv);

// One channel at uv (a grey texture has only channel 0, which every `channel` reads): e.g.
// roughness in G (1) and metallic in B (2) of a glTF metallic-roughness map.
float eval_texture_channel(const ImageTexture& texture, glm::vec2 uv, int channel);

// glTF's texture coordinates (v = 0 at the image's top) as the uv eval_texture takes.
inline glm::vec2 uv_from_gltf(glm::vec2 st) {
    return {st.x, 1.0f - st.y};
}

}  // namespace lensbake::render
