// Image textures and the texture cache (render/texture/): PNG decoding against the sRGB
// formula, the uv convention, bilinear values and wrapping, any float uv safe, bad files as
// errors.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>

#include "common/image/image_io.h"
#include "render/texture/image_texture.h"
#include "render/texture/texture_cache.h"
#include "tests/png_files.h"
#include "tests/test_helpers.h"

using namespace lensbake::render;
using Catch::Matchers::Contains;
using lensbake::testing::png_spec;
namespace fs = std::filesystem;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

fs::path temp_dir() {
    return lensbake::testing::temp_dir_named("render-texture");
}

std::string temp_file(const std::string& name) {
    return (temp_dir() / name).string();
}

// The sRGB EOTF (IEC 61966-2-1) in double, written out here, independent of the code.
double srgb_eotf(double v) {
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

std::string write_png(const std::string& name, const lensbake::testing::PngSpec& spec) {
    const std::string path = temp_file(name);
    const std::string error = lensbake::testing::write_png_samples(path, spec);
    REQUIRE(error.empty());
    return path;
}

// A linear grey texture in memory, row 0 on top.
ImageTexture grey_texture(int width, int height, std::vector<float> texels) {
    ImageTexture t;
    t.path = "grey";
    t.width = width;
    t.height = height;
    t.channels = 1;
    t.texels = std::move(texels);
    return t;
}

// uv of the centre of texel (x, y) (y down, row 0 = top).
glm::vec2 centre(const ImageTexture& t, int x, int y) {
    return {(static_cast<float>(x) + 0.5f) / static_cast<float>(t.width),
            1.0f - (static_cast<float>(y) + 0.5f) / static_cast<float>(t.height)};
}

}  // namespace

// --- decoding ------------------------------------------------------------------------------------

TEST_CASE("texture: PNG codes decode with the exact sRGB EOTF, or linearly", "[texture]") {
    // codes around the formula's knee (0.04045 = 10.3 / 255) and elsewhere; 128 tells the
    // exact EOTF (0.21586) from a 2.2 gamma (0.21952)
    const std::vector<std::uint16_t> codes8 = {0, 1, 10, 11, 50, 128, 200, 254, 255};
    const std::string grey = write_png(
        "grey8.png", png_spec(static_cast<int>(codes8.size()), 1, PNG_COLOR_TYPE_GRAY, 8, codes8));
    const std::vector<std::uint16_t> codes16 = {0, 1, 2650, 2651, 30000, 40000, 65534, 65535, 7};
    const std::string rgb16 =
        write_png("rgb16.png", png_spec(3, 1, PNG_COLOR_TYPE_RGB, 16, codes16));

    const auto srgb8 = load_image_texture(grey, TextureDecoding::srgb);
    const auto linear8 = load_image_texture(grey, TextureDecoding::linear);
    REQUIRE(srgb8);
    REQUIRE(linear8);
    CHECK(srgb8->channels == 1);
    for (std::size_t i = 0; i < codes8.size(); ++i) {
        CAPTURE(codes8[i]);
        const double v = codes8[i] / 255.0;
        CHECK(srgb8->texels[i] == Approx(srgb_eotf(v)).epsilon(2e-6).margin(1e-9));
        CHECK(linear8->texels[i] == Approx(v).epsilon(1e-7));
    }
    CHECK(srgb8->texels[5] == Approx(0.2158605).epsilon(1e-5));  // not 0.2195 (gamma 2.2)

    const auto srgb16 = load_image_texture(rgb16, TextureDecoding::srgb);
    const auto linear16 = load_image_texture(rgb16, TextureDecoding::linear);
    REQUIRE(srgb16);
    REQUIRE(linear16);
    CHECK(srgb16->channels == 3);
    for (std::size_t i = 0; i < codes16.size(); ++i) {
        CAPTURE(codes16[i]);
        const double v = codes16[i] / 65535.0;
        CHECK(srgb16->texels[i] == Approx(srgb_eotf(v)).epsilon(2e-6).margin(1e-9));
        CHECK(linear16->texels[i] == Approx(v).epsilon(1e-7));
    }
}

TEST_CASE("texture: grey keeps one channel, colour three, alpha is dropped", "[texture]") {
    struct Case {
        const char* name;
        lensbake::testing::PngSpec spec;
        int channels;
        std::vector<float> linear;  // the texels, decoded linearly
    };
    const std::vector<Case> cases = {
        {"ga.png",
         png_spec(2, 1, PNG_COLOR_TYPE_GRAY_ALPHA, 8, {51, 0, 102, 255}),
         1,
         {0.2f, 0.4f}},
        {"rgba.png",
         png_spec(1, 1, PNG_COLOR_TYPE_RGB_ALPHA, 16, {65535, 0, 13107, 9}),
         3,
         {1.0f, 0.0f, 0.2f}},
        {"palette.png",
         png_spec(3, 1, PNG_COLOR_TYPE_PALETTE, 4, {2, 0, 1},
                  {{255, 0, 0}, {0, 51, 0}, {0, 0, 102}}, {0, 128, 255}),
         3,
         {0.0f, 0.0f, 0.4f, 1.0f, 0.0f, 0.0f, 0.0f, 0.2f, 0.0f}},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        const auto t = load_image_texture(write_png(c.name, c.spec), TextureDecoding::linear);
        REQUIRE(t);
        CHECK(t->channels == c.channels);
        REQUIRE(t->texels.size() == c.linear.size());
        for (std::size_t i = 0; i < c.linear.size(); ++i)
            CHECK(t->texels[i] == Approx(c.linear[i]).margin(1e-7));
    }
}

TEST_CASE("texture: an EXR is linear whatever the decoding; a NaN in it is an error", "[texture]") {
    lensbake::image::Image im = lensbake::image::make_image(2, 1);
    im.at(0, 0) = {0.5f, 2.0f, -0.25f};  // HDR and negative values pass unchanged
    im.at(1, 0) = {1e4f, 0.0f, 0.125f};
    const std::string path = temp_file("linear.exr");
    REQUIRE(lensbake::image::write_image(path, im));
    const auto t = load_image_texture(path, TextureDecoding::srgb);
    REQUIRE(t);
    CHECK(t->channels == 3);
    CHECK(t->texels == std::vector<float>{0.5f, 2.0f, -0.25f, 1e4f, 0.0f, 0.125f});

    im.at(1, 0).g = kNaN;
    const std::string bad = temp_file("nan.exr");
    REQUIRE(lensbake::image::write_image(bad, im));
    const auto nan = load_image_texture(bad, TextureDecoding::linear);
    REQUIRE_FALSE(nan);
    CHECK_THAT(nan.error(), Contains(bad + ": texel (1, 0) channel G is nan"));
}

// --- lookup --------------------------------------------------------------------------------------

TEST_CASE("texture: OBJ's v = 0 is the image's bottom row; glTF callers flip", "[texture]") {
    // 2 x 2, the file's top row 1 2, its bottom row 3 4
    const ImageTexture t = grey_texture(2, 2, {1, 2, 3, 4});
    CHECK(eval_texture(t, {0.25f, 0.75f}).x == 1.0f);  // top left
    CHECK(eval_texture(t, {0.75f, 0.75f}).x == 2.0f);
    CHECK(eval_texture(t, {0.25f, 0.25f}).x == 3.0f);  // bottom left: uv near (0, 0)
    CHECK(eval_texture(t, {0.75f, 0.25f}).x == 4.0f);
    CHECK(eval_texture(t, uv_from_gltf({0.25f, 0.25f})).x == 1.0f);  // glTF: (0, 0) is top left
    CHECK(eval_texture(t, uv_from_gltf({0.75f, 0.75f})).x == 4.0f);
}

TEST_CASE("texture: bilinear values at texel centres and between them", "[texture]") {
    // 4 x 3, values chosen so that every blend is distinct
    const std::vector<float> v = {0,  1,  4,  9,  //
                                  16, 25, 36, 49, 64, 81, 100, 121};
    const ImageTexture t = grey_texture(4, 3, v);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 4; ++x) {
            CAPTURE(x, y);
            CHECK(eval_texture(t, centre(t, x, y)).x == Approx(v[4 * y + x]).margin(1e-5));
        }
    // halfway between (1, 0) and (2, 0): u = 0.5, v at row 0's centre
    CHECK(eval_texture(t, {0.5f, 1.0f - 0.5f / 3.0f}).x == Approx(2.5f));
    // a quarter of the way from (0, 1) to (1, 1): 0.75 * 16 + 0.25 * 25
    CHECK(eval_texture(t, {(0.5f + 0.25f) / 4.0f, 0.5f}).x == Approx(18.25f));
    // the corner of texels (1, 1), (2, 1), (1, 2), (2, 2): their mean
    CHECK(eval_texture(t, {0.5f, 1.0f / 3.0f}).x == Approx((25 + 36 + 81 + 100) / 4.0f));
    // one channel of an RGB texture; a grey one reads channel 0 for any channel
    ImageTexture rgb = grey_texture(2, 1, {0.1f, 0.2f, 0.3f, 0.5f, 0.6f, 0.7f});
    rgb.channels = 3;
    CHECK(eval_texture_channel(rgb, {0.5f, 0.5f}, 1) == Approx(0.4f));
    CHECK(eval_texture(rgb, {0.25f, 0.5f}) == glm::vec3(0.1f, 0.2f, 0.3f));
    CHECK(eval_texture_channel(t, centre(t, 3, 2), 2) == Approx(121.0f));
}

TEST_CASE("texture: repeat wrapping, and the edges blend with the opposite edge", "[texture]") {
    const ImageTexture t = grey_texture(4, 2, {1, 2, 3, 5, 7, 11, 13, 17});
    const glm::vec2 p = centre(t, 1, 0);
    for (const glm::vec2 shift : {glm::vec2(1, 0), glm::vec2(-1, 0), glm::vec2(3, -2),
                                  glm::vec2(-7, 5), glm::vec2(1000, -1000)}) {
        CAPTURE(shift.x, shift.y);
        CHECK(eval_texture(t, p + shift).x == Approx(2.0f).margin(1e-3));
    }
    // u = 0 lies between the last column and the first; v = 0 between the bottom row and the top
    CHECK(eval_texture(t, {0.0f, 0.75f}).x == Approx((5.0f + 1.0f) / 2.0f));
    CHECK(eval_texture(t, {1.0f, 0.75f}).x == Approx((5.0f + 1.0f) / 2.0f));
    CHECK(eval_texture(t, {0.125f, 0.0f}).x == Approx((7.0f + 1.0f) / 2.0f));
    CHECK(eval_texture(t, {0.0f, 0.0f}).x == Approx((1.0f + 5.0f + 7.0f + 17.0f) / 4.0f));
}

TEST_CASE("texture: any float uv gives a finite value among the texels", "[texture]") {
    const ImageTexture t = grey_texture(3, 5, {3, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5, 8, 9, 7, 9});
    const float max = std::numeric_limits<float>::max();
    const float tiny = std::numeric_limits<float>::denorm_min();
    const std::vector<float> values = {
        kNaN,        kInf, -kInf, max,   -max,           1e30f, -1e30f,  16777217.0f, -16777216.5f,
        1e7f + 0.5f, tiny, -tiny, -0.0f, 0x1.fffffep-1f, 1.0f,  -1e-30f, 0.5f};
    for (float u : values)
        for (float v : values) {
            CAPTURE(u, v);
            const float value = eval_texture(t, {u, v}).x;
            REQUIRE(std::isfinite(value));
            CHECK(value >= 1.0f - 1e-5f);
            CHECK(value <= 9.0f + 1e-5f);
        }
    // a non-finite component reads as 0
    CHECK(eval_texture(t, {kNaN, kNaN}).x == eval_texture(t, {0.0f, 0.0f}).x);
    CHECK(eval_texture(t, {kInf, 0.3f}).x == eval_texture(t, {0.0f, 0.3f}).x);
    CHECK(eval_texture(t, {0.7f, -kInf}).x == eval_texture(t, {0.7f, 0.0f}).x);
}

// --- bad files -----------------------------------------------------------------------------------

TEST_CASE("texture: bad files are errors naming the file, never a crash", "[texture]") {
    using namespace lensbake::testing;
    const auto error_of = [](const std::string& path) {
        const auto t = load_image_texture(path, TextureDecoding::srgb);
        return t ? std::string("(loaded)") : t.error();
    };
    const auto file_with = [](const std::string& name, const std::vector<std::uint8_t>& bytes) {
        const std::string path = temp_file(name);
        write_bytes(path, bytes);
        return path;
    };
    CHECK_THAT(error_of(temp_file("missing.png")),
               Contains("missing.png: cannot open") && Contains("No such file"));
    CHECK_THAT(error_of(temp_file("missing.exr")),
               Contains("missing.exr: cannot open") && Contains("No such file"));
    CHECK_THAT(error_of(file_with("picture.jpg", {0xff, 0xd8, 0xff})),
               Contains("picture.jpg: unknown texture extension \".jpg\" (supported: .png, .exr"));
    CHECK_THAT(error_of(file_with("empty.png", {})), Contains("empty.png: not a PNG file"));
    CHECK_THAT(error_of(file_with("empty.exr", {})), Contains("empty.exr: cannot read EXR"));
    CHECK_THAT(error_of(file_with("text.png", {'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'g'})),
               Contains("text.png: not a PNG file (no PNG signature)"));
    CHECK_THAT(error_of(file_with("text.exr", {'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'g'})),
               Contains("text.exr: cannot read EXR"));
    CHECK_THAT(error_of(temp_dir().string()), Contains("unknown texture extension"));
    const fs::path folder = temp_dir() / "folder.png";
    fs::create_directories(folder);
    CHECK_THAT(error_of(folder.string()), Contains("folder.png: not a regular file (a directory)"));

    // truncated PNG and EXR files, cut at several places
    std::vector<std::uint16_t> samples;
    for (int i = 0; i < 32 * 32 * 3; ++i)
        samples.push_back(static_cast<std::uint16_t>(i * 7 % 251));
    const auto png =
        read_bytes(write_png("whole.png", png_spec(32, 32, PNG_COLOR_TYPE_RGB, 8, samples)));
    lensbake::image::Image im = lensbake::image::make_image(32, 32);
    for (std::size_t i = 0; i < im.pixels.size(); ++i)
        im.pixels[i] = glm::vec3(static_cast<float>(i % 97), 0.5f, static_cast<float>(i) * 1e-3f);
    REQUIRE(lensbake::image::write_image(temp_file("whole.exr"), im));
    const auto exr = read_bytes(temp_file("whole.exr"));
    for (const double keep : {0.1, 0.5, 0.9, 0.99}) {
        CAPTURE(keep);
        const auto cut = [&](const std::vector<std::uint8_t>& b) {
            return std::vector<std::uint8_t>(
                b.begin(),
                b.begin() + static_cast<std::ptrdiff_t>(keep * static_cast<double>(b.size())));
        };
        CHECK_THAT(error_of(file_with("cut.png", cut(png))), Contains("cut.png: "));
        CHECK_THAT(error_of(file_with("cut.exr", cut(exr))), Contains("cut.exr: cannot read EXR"));
    }
    // absurd dimensions: refused before anything is allocated
    std::vector<std::uint8_t> huge = png_signature();
    png_chunk(huge, "IHDR", ihdr(1000000, 1000000));
    png_chunk(huge, "IDAT", {0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01});
    png_chunk(huge, "IEND", {});
    CHECK_THAT(error_of(file_with("huge.png", huge)),
               Contains("huge.png: PNG of 1000000x1000000 pixels: more than the 268435456"));
    std::vector<std::uint8_t> zero = png_signature();
    png_chunk(zero, "IHDR", ihdr(7, 0));
    png_chunk(zero, "IEND", {});
    CHECK_THAT(error_of(file_with("zero.png", zero)), Contains("zero.png: cannot read PNG"));
}

// --- the cache -----------------------------------------------------------------------------------

TEST_CASE("texture cache: one texture per file and decoding, however it is named", "[texture]") {
    const std::string path =
        write_png("shared.png", png_spec(2, 1, PNG_COLOR_TYPE_GRAY, 8, {0, 255}));
    TextureCache cache;
    const auto a = cache.load(path, TextureDecoding::srgb);
    const auto b = cache.load((temp_dir() / "." / "shared.png").string(), TextureDecoding::srgb);
    const auto c =
        cache.load((temp_dir() / "sub" / ".." / "shared.png").string(), TextureDecoding::srgb);
    REQUIRE(a);
    REQUIRE(b);
    REQUIRE(c);
    CHECK(a->get() == b->get());
    CHECK(a->get() == c->get());
    CHECK(cache.size() == 1);
    const auto linear = cache.load(path, TextureDecoding::linear);
    REQUIRE(linear);
    CHECK(linear->get() != a->get());
    CHECK(cache.size() == 2);

    // EXR: both decodings are the same linear texture
    lensbake::image::Image im = lensbake::image::make_image(1, 1, glm::vec3(0.5f));
    const std::string exr = temp_file("shared.exr");
    REQUIRE(lensbake::image::write_image(exr, im));
    const auto e1 = cache.load(exr, TextureDecoding::srgb);
    const auto e2 = cache.load(exr, TextureDecoding::linear);
    REQUIRE(e1);
    REQUIRE(e2);
    CHECK(e1->get() == e2->get());
    CHECK(cache.size() == 3);

    // a failure is not remembered: the file made afterwards loads
    const std::string later = temp_file("later.png");
    const auto missing = cache.load(later, TextureDecoding::srgb);
    REQUIRE_FALSE(missing);
    CHECK_THAT(missing.error(), Contains("later.png: cannot open"));
    write_png("later.png", png_spec(1, 1, PNG_COLOR_TYPE_GRAY, 8, {128}));
    CHECK(cache.load(later, TextureDecoding::srgb));
    CHECK(cache.size() == 4);
}
