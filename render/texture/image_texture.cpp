#include "render/texture/image_texture.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "common/config/input_file.h"
#include "common/image/srgb.h"

namespace lensbake::render {

namespace {

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

// The linear value of every 16-bit sample (read_png widens 8-bit codes c to c * 257, so
// sample / 65535 = c / 255 exactly for either depth).
std::vector<float> decode_table(TextureDecoding decoding) {
    std::vector<float> table(65536);
    for (std::size_t c = 0; c < table.size(); ++c) {
        const float v = static_cast<float>(static_cast<double>(c) / 65535.0);
        table[c] = decoding == TextureDecoding::srgb ? image::srgb_to_linear(v) : v;
    }
    return table;
}

tl::expected<ImageTexture, std::string> load_png_texture(const std::string& path,
                                                         TextureDecoding decoding) {
    auto png = image::read_png(path);
    if (!png) return tl::unexpected(png.error());
    return make_coded_texture(png->width, png->height, png->channels, png->samples, decoding, path);
}

// The bilinear footprint of uv: the four texels' offsets into `texels` and the weights.
struct Footprint {
    std::size_t i00, i10, i01, i11;  // (x0, y0), (x1, y0), (x0, y1), (x1, y1)
    float fx, fy;                    // weights of x1 and y1
};

// The fractional part in [0, 1], 0 for a non-finite value (floor(inf) would give inf - inf).
float wrap_unit(float u) {
    return std::isfinite(u) ? u - std::floor(u) : 0.0f;
}

// One axis: texel coordinate t (centres at integers) -> the two texels and the weight of the
// second, wrapping around n.
void axis(float t, int n, int& i0, int& i1, float& f) {
    const float t0 = std::floor(t);
    f = t - t0;
    i0 = std::clamp(static_cast<int>(t0), -1, n - 1);  // t in [-0.5, n - 0.5]
    if (i0 < 0) i0 = n - 1;
    i1 = i0 + 1 == n ? 0 : i0 + 1;
}

Footprint footprint(const ImageTexture& t, glm::vec2 uv) {
    int x0, x1, y0, y1;
    float fx, fy;
    axis(wrap_unit(uv.x) * static_cast<float>(t.width) - 0.5f, t.width, x0, x1, fx);
    // v grows upward, rows downward
    axis((1.0f - wrap_unit(uv.y)) * static_cast<float>(t.height) - 0.5f, t.height, y0, y1, fy);
    const std::size_t w = static_cast<std::size_t>(t.width);
    const std::size_t c = static_cast<std::size_t>(t.channels);
    const auto at = [&](int x, int y) {
        return (static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)) * c;
    };
    return {at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1), fx, fy};
}

// (1 - f) a + f b, not a + f (b - a): b - a may overflow where a and b do not
float lerp(float a, float b, float f) {
    return (1.0f - f) * a + f * b;
}

float blend(const std::vector<float>& texels, const Footprint& f, std::size_t c) {
    return lerp(lerp(texels[f.i00 + c], texels[f.i10 + c], f.fx),
                lerp(texels[f.i01 + c], texels[f.i11 + c], f.fx), f.fy);
}

}  // namespace

tl::expected<ImageTexture, std::string> make_coded_texture(
    int width, int height, int channels, const std::vector<std::uint16_t>& samples,
    TextureDecoding decoding, const std::string& path) {
    if (width < 1 || height < 1 || channels < 1 || channels > 4 ||
        static_cast<std::int64_t>(width) * height > kMaxTextureTexels ||
        samples.size() != image::pixel_count(width, height) * static_cast<std::size_t>(channels))
        return tl::unexpected(fmt::format("{}: not a valid image ({} x {}, {} channels)", path,
                                          width, height, channels));
    const std::vector<float> decode = decode_table(decoding);
    ImageTexture t;
    t.path = path;
    t.width = width;
    t.height = height;
    t.channels = channels <= 2 ? 1 : 3;  // alpha dropped
    const std::size_t pixels = image::pixel_count(t.width, t.height);
    const std::size_t in_channels = static_cast<std::size_t>(channels);
    const std::size_t out_channels = static_cast<std::size_t>(t.channels);
    t.texels.resize(pixels * out_channels);
    for (std::size_t i = 0; i < pixels; ++i)
        for (std::size_t c = 0; c < out_channels; ++c)
            t.texels[i * out_channels + c] = decode[samples[i * in_channels + c]];
    return t;
}

tl::expected<ImageTexture, std::string> make_image_texture(const image::Image& image,
                                                           const std::string& path) {
    if (!image::is_valid(image))
        return tl::unexpected(fmt::format("{}: not a valid image ({}x{} with {} pixels)", path,
                                          image.width, image.height, image.pixels.size()));
    if (static_cast<std::int64_t>(image.pixels.size()) > kMaxTextureTexels)
        return tl::unexpected(
            fmt::format("{}: {}x{} texels: more than the {} (2^28) a texture "
                        "may have",
                        path, image.width, image.height, kMaxTextureTexels));
    ImageTexture t;
    t.path = path;
    t.width = image.width;
    t.height = image.height;
    t.channels = 3;
    t.texels.resize(image.pixels.size() * 3);
    for (std::size_t i = 0; i < image.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const float v = image.pixels[i][c];
            if (!std::isfinite(v)) {
                const std::size_t w = static_cast<std::size_t>(image.width);
                return tl::unexpected(
                    fmt::format("{}: texel ({}, {}) channel {} is {}: a texture "
                                "must hold finite values",
                                path, i % w, i / w, "RGB"[c], v));
            }
            t.texels[3 * i + static_cast<std::size_t>(c)] = v;
        }
    return t;
}

tl::expected<ImageTexture, std::string> load_image_texture(const std::string& path,
                                                           TextureDecoding decoding) {
    const std::string ext = lower_extension(path);
    if (ext == ".png") return load_png_texture(path, decoding);
    if (ext != ".exr" && ext != ".pfm")
        return tl::unexpected(fmt::format(
            "{}: unknown texture extension \"{}\" (supported: .png, .exr, .pfm)", path, ext));
    // OpenEXR and the PFM reader open by name: refuse a FIFO or a device before they block
    if (auto ok = config::check_input_file(path, config::kMaxTextureFileBytes, "texture"); !ok)
        return tl::unexpected(ok.error());
    const auto im = image::read_image(path);  // linear whatever the decoding
    if (!im) return tl::unexpected(im.error());
    return make_image_texture(*im, path);
}

glm::vec3 eval_texture(const ImageTexture& texture, glm::vec2 uv) {
    const Footprint f = footprint(texture, uv);
    if (texture.channels == 1) return glm::vec3(blend(texture.texels, f, 0));
    return {blend(texture.texels, f, 0), blend(texture.texels, f, 1), blend(texture.texels, f, 2)};
}

float eval_texture_channel(const ImageTexture& texture, glm::vec2 uv, int channel) {
    const Footprint f = footprint(texture, uv);
    const int c = texture.channels == 1 ? 0 : std::clamp(channel, 0, texture.channels - 1);
    return blend(texture.texels, f, static_cast<std::size_t>(c));
}

}  // namespace lensbake::render
