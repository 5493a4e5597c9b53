// Image textures, the texture cache and environment maps (render/texture/): PNG decoding
// against the sRGB formula, the uv convention, bilinear values and wrapping, any float uv
// safe, bad files as errors; environment-map sampling against its pdf and its integral.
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
#include "render/texture/environment_map.h"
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

// --- environment maps ----------------------------------------------------------------------------

namespace {

constexpr double kPi = 3.14159265358979323846;

// An RGB texture of width x height from a function of the texel.
template <class F>
ImageTexture rgb_texture(int width, int height, F texel) {
    ImageTexture t;
    t.path = "env";
    t.width = width;
    t.height = height;
    t.channels = 3;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const glm::vec3 c = texel(x, y);
            t.texels.insert(t.texels.end(), {c.r, c.g, c.b});
        }
    return t;
}

// A map with structure: colours that differ per channel, black texels, a black row, a bright
// spot near the zenith (where texels are small) and one near the nadir.
ImageTexture test_map() {
    return rgb_texture(16, 8, [](int x, int y) {
        if (y == 5) return glm::vec3(0.0f);                // a black row
        if ((x + 2 * y) % 7 == 0) return glm::vec3(0.0f);  // black texels
        if (x == 3 && y == 0) return glm::vec3(40.0f, 20.0f, 5.0f);
        if (x == 12 && y == 7) return glm::vec3(1.0f, 8.0f, 30.0f);
        return glm::vec3(0.1f + 0.05f * static_cast<float>(x), 0.3f,
                         0.02f * static_cast<float>(y * y));
    });
}

// The direction of (u, z = cos theta), written out independently of the code under test.
glm::dvec3 direction_of(double u, double z) {
    const double phi = 2.0 * kPi * (u - 0.5);
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    return {s * std::sin(phi), z, -s * std::cos(phi)};
}

// Midpoint quadrature over the sphere in (u, cos theta): dw = 2 pi du dz.
template <class F>
void for_sphere_grid(int nu, int nz, F f) {
    const double weight = 2.0 * kPi / nu * 2.0 / nz;
    for (int j = 0; j < nz; ++j)
        for (int i = 0; i < nu; ++i)
            f(glm::vec3(direction_of((i + 0.5) / nu, -1.0 + (j + 0.5) * 2.0 / nz)), weight);
}

// Luminance * solid angle of texel (x, y), computed here from the mapping's definition.
double texel_weight(const ImageTexture& t, int x, int y) {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * t.width + x);
    const double lum = 0.2126 * t.texels[i] + 0.7152 * t.texels[i + 1] + 0.0722 * t.texels[i + 2];
    const double solid_angle =
        2.0 * kPi / t.width * (std::cos(kPi * y / t.height) - std::cos(kPi * (y + 1) / t.height));
    return lum * solid_angle;
}

}  // namespace

TEST_CASE("environment: the direction <-> uv mapping, its axes and round trips", "[texture]") {
    struct Axis {
        glm::vec3 d;
        glm::vec2 uv;
    };
    for (const Axis& a : {Axis{{0, 0, -1}, {0.5f, 0.5f}}, Axis{{1, 0, 0}, {0.75f, 0.5f}},
                          Axis{{-1, 0, 0}, {0.25f, 0.5f}}, Axis{{0, 1, 0}, {0.5f, 1.0f}},
                          Axis{{0, -1, 0}, {0.5f, 0.0f}}, Axis{{0, 0, -5}, {0.5f, 0.5f}}}) {
        CAPTURE(a.d.x, a.d.y, a.d.z);
        const glm::vec2 uv = environment_uv(a.d);
        CHECK(uv.x == Approx(a.uv.x).margin(1e-6));
        CHECK(uv.y == Approx(a.uv.y).margin(1e-6));
    }
    const float seam = environment_uv({0, 0, 1}).x;  // +z: the seam, u = 0 or 1
    CHECK((seam == Approx(0.0f).margin(1e-6) || seam == Approx(1.0f).margin(1e-6)));
    CHECK(environment_uv({0, 0, 0}) == glm::vec2(0.5f, 1.0f));
    CHECK(environment_uv({kNaN, 0, 1}) == glm::vec2(0.5f, 1.0f));

    std::mt19937 rng(3);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    for (int k = 0; k < 10000; ++k) {
        const glm::vec2 uv(uniform(rng), 0.001f + 0.998f * uniform(rng));
        const glm::vec3 d = environment_direction(uv);
        CHECK(glm::length(d) == Approx(1.0f).margin(1e-6));
        const glm::vec3 expected(direction_of(uv.x, std::cos(kPi * (1.0 - uv.y))));
        CHECK(glm::length(d - expected) < 1e-5f);
        const glm::vec2 back = environment_uv(d);
        CHECK(back.x == Approx(uv.x).margin(1e-5));
        CHECK(back.y == Approx(uv.y).margin(1e-4));
        const glm::vec3 again = environment_direction(environment_uv(3.0f * d));
        CHECK(glm::length(again - d) < 1e-4f);
    }
}

TEST_CASE("environment: the pdf integrates to 1 and eval to the texels' sum", "[texture]") {
    const ImageTexture image = test_map();
    const auto map = make_environment_map(image, 2.0f);
    REQUIRE(map);
    double pdf_integral = 0.0;
    glm::dvec3 radiance_integral(0.0);
    for_sphere_grid(16 * 40, 3000, [&](const glm::vec3& d, double dw) {
        pdf_integral += environment_pdf(*map, d) * dw;
        radiance_integral += glm::dvec3(eval_environment(*map, d)) * dw;
    });
    CHECK(pdf_integral == Approx(1.0).epsilon(1e-3));
    // the same integral, texel by texel: value * scale * solid angle
    glm::dvec3 exact(0.0);
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const std::size_t i = 3 * (static_cast<std::size_t>(y) * image.width + x);
            const double solid_angle =
                2.0 * kPi / image.width *
                (std::cos(kPi * y / image.height) - std::cos(kPi * (y + 1) / image.height));
            exact += 2.0 * solid_angle *
                     glm::dvec3(image.texels[i], image.texels[i + 1], image.texels[i + 2]);
        }
    for (int c = 0; c < 3; ++c) CHECK(radiance_integral[c] == Approx(exact[c]).epsilon(2e-3));
}

TEST_CASE(
    "environment: samples carry environment_pdf and eval of their direction, and follow "
    "the pdf (chi-square over texels)",
    "[texture]") {
    const ImageTexture image = test_map();
    const auto map = make_environment_map(image, 1.0f);
    REQUIRE(map);
    const int w = image.width, h = image.height;
    std::vector<double> p(static_cast<std::size_t>(w * h));
    double total = 0.0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) total += (p[y * w + x] = texel_weight(image, x, y));
    for (double& v : p) v /= total;

    std::mt19937 rng(12345);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    const int n = 200000;
    std::vector<std::uint64_t> counts(p.size(), 0);
    int mismatched = 0;
    for (int k = 0; k < n; ++k) {
        const EnvironmentSample s = sample_environment(*map, uniform(rng), uniform(rng));
        REQUIRE(s.pdf > 0.0f);
        REQUIRE(glm::length(s.wi) == Approx(1.0f).margin(1e-5));
        if (s.pdf != environment_pdf(*map, s.wi) || s.radiance != eval_environment(*map, s.wi))
            ++mismatched;
        // the texel, from the definition of the mapping
        const double u = 0.5 + std::atan2(double(s.wi.x), -double(s.wi.z)) / (2.0 * kPi);
        const double t = std::acos(std::clamp(double(s.wi.y), -1.0, 1.0)) / kPi;
        const int x = std::min(w - 1, static_cast<int>(u * w));
        const int y = std::min(h - 1, static_cast<int>(t * h));
        ++counts[static_cast<std::size_t>(y * w + x)];
    }
    CHECK(mismatched == 0);
    double chi2 = 0.0;
    int dof = -1;
    std::uint64_t impossible = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (p[i] == 0.0) {
            impossible += counts[i];
            continue;
        }
        const double e = p[i] * n;
        const double d = static_cast<double>(counts[i]) - e;
        chi2 += d * d / e;
        ++dof;
    }
    CHECK(impossible == 0);  // black texels and the black row are never sampled
    CAPTURE(dof, chi2);
    // ~95 degrees of freedom: mean 95, sd ~14; 170 is beyond 5 sd
    CHECK(chi2 < 170.0);
}

TEST_CASE("environment: a uniform map has pdf 1/(4 pi) and samples the sphere uniformly",
          "[texture]") {
    const float expected = static_cast<float>(1.0 / (4.0 * kPi));
    SECTION("a constant map, odd sizes") {
        const auto map = make_environment_map(
            rgb_texture(7, 5, [](int, int) { return glm::vec3(0.5f, 0.25f, 1.0f); }), 3.0f);
        REQUIRE(map);
        std::mt19937 rng(5);
        std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
        for (int k = 0; k < 2000; ++k) {
            const glm::vec3 d = environment_direction({uniform(rng), uniform(rng)});
            REQUIRE(environment_pdf(*map, d) == Approx(expected).epsilon(1e-5));
            REQUIRE(eval_environment(*map, d) == glm::vec3(1.5f, 0.75f, 3.0f));
        }
        // cos(theta) and phi of the samples are uniform: 20 bins each
        const int n = 100000, bins = 20;
        std::vector<int> z_bins(bins, 0), u_bins(bins, 0);
        for (int k = 0; k < n; ++k) {
            const EnvironmentSample s = sample_environment(*map, uniform(rng), uniform(rng));
            REQUIRE(s.pdf == Approx(expected).epsilon(1e-5));
            ++z_bins[std::min(bins - 1, static_cast<int>((s.wi.y + 1.0f) / 2.0f * bins))];
            ++u_bins[std::min(bins - 1, static_cast<int>(environment_uv(s.wi).x * bins))];
        }
        double chi_z = 0.0, chi_u = 0.0;
        const double e = static_cast<double>(n) / bins;
        for (int b = 0; b < bins; ++b) {
            chi_z += (z_bins[b] - e) * (z_bins[b] - e) / e;
            chi_u += (u_bins[b] - e) * (u_bins[b] - e) / e;
        }
        CAPTURE(chi_z, chi_u);
        CHECK(chi_z < 50.0);  // 19 degrees of freedom: P(chi2 > 50) ~ 1e-4
        CHECK(chi_u < 50.0);
    }
    SECTION("a black map, and a scale of 0, sample the sphere uniformly") {
        for (const float scale : {1.0f, 0.0f}) {
            const auto black = make_environment_map(
                rgb_texture(6, 3,
                            [&](int x, int) {
                                return glm::vec3(scale == 0.0f ? static_cast<float>(x) : 0.0f);
                            }),
                scale);
            REQUIRE(black);
            std::mt19937 rng(9);
            std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
            for (int k = 0; k < 1000; ++k) {
                const EnvironmentSample s = sample_environment(*black, uniform(rng), uniform(rng));
                REQUIRE(s.pdf == Approx(expected).epsilon(1e-5));
                REQUIRE(s.radiance == glm::vec3(0.0f));
            }
        }
    }
}

TEST_CASE("environment: eval / pdf averages to the map's integral", "[texture]") {
    const ImageTexture image = test_map();
    const auto map = make_environment_map(image, 0.5f);
    REQUIRE(map);
    // the integral by quadrature, independent of the sampling code
    glm::dvec3 integral(0.0);
    double luminance_integral = 0.0;
    for_sphere_grid(16 * 40, 3000, [&](const glm::vec3& d, double dw) {
        const glm::dvec3 l(eval_environment(*map, d));
        integral += l * dw;
        luminance_integral += (0.2126 * l.r + 0.7152 * l.g + 0.0722 * l.b) * dw;
    });
    std::mt19937 rng(2024);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    const int n = 20000;
    glm::dvec3 sum(0.0), sum2(0.0);
    for (int k = 0; k < n; ++k) {
        const EnvironmentSample s = sample_environment(*map, uniform(rng), uniform(rng));
        const glm::dvec3 f = glm::dvec3(s.radiance) / static_cast<double>(s.pdf);
        sum += f;
        sum2 += f * f;
        // the pdf is proportional to eval's luminance: every sample's estimate has the same
        const double lum = 0.2126 * f.r + 0.7152 * f.g + 0.0722 * f.b;
        REQUIRE(lum == Approx(luminance_integral).epsilon(3e-3));
    }
    for (int c = 0; c < 3; ++c) {
        const double mean = sum[c] / n;
        const double se = std::sqrt(std::max(0.0, sum2[c] / n - mean * mean) / n);
        CAPTURE(c, mean, se, integral[c]);
        CHECK(se > 0.0);  // the channels do vary: the check below is not trivial
        CHECK(std::abs(mean - integral[c]) < 4.0 * se + 2e-3 * integral[c]);
    }
}

TEST_CASE("environment: a grey image gives grey radiance, columns from -x to +x", "[texture]") {
    // two columns: u in [0, 0.5) holds -x (u = 0.25), u in [0.5, 1) holds +x (u = 0.75)
    const auto map = make_environment_map(grey_texture(2, 1, {1.0f, 3.0f}), 2.0f);
    REQUIRE(map);
    CHECK(eval_environment(*map, {-1, 0, 0}) == glm::vec3(2.0f));
    CHECK(eval_environment(*map, {1, 0, 0}) == glm::vec3(6.0f));
    // probabilities 1 : 3 over two halves of the sphere (2 pi sr each)
    CHECK(environment_pdf(*map, {-1, 0.3f, 0}) == Approx(0.25 / (2.0 * kPi)));
    CHECK(environment_pdf(*map, {1, -0.3f, 0}) == Approx(0.75 / (2.0 * kPi)));
}

TEST_CASE("environment: bad scales and radiance are errors naming the image", "[texture]") {
    const ImageTexture image = rgb_texture(4, 2, [](int, int) { return glm::vec3(1e19f); });
    for (const float scale : {-1.0f, kNaN, kInf}) {
        const auto map = make_environment_map(image, scale);
        REQUIRE_FALSE(map);
        CHECK_THAT(map.error(), Contains("env: an environment map's scale must be finite"));
    }
    const auto bright = make_environment_map(image, 100.0f);
    REQUIRE_FALSE(bright);
    CHECK_THAT(bright.error(), Contains("env: texel (0, 0) times the scale is"));
    ImageTexture broken = image;
    broken.texels.pop_back();
    CHECK_FALSE(make_environment_map(broken, 1.0f));
    // a texel below 0 counts as 0
    const auto negative = make_environment_map(
        rgb_texture(2, 1, [](int x, int) { return glm::vec3(x == 0 ? -5.0f : 1.0f); }), 1.0f);
    REQUIRE(negative);
    CHECK(eval_environment(*negative, {-1, 0, 0}) == glm::vec3(0.0f));
    CHECK(environment_pdf(*negative, {-1, 0, 0}) == 0.0f);
    CHECK(environment_pdf(*negative, {1, 0, 0}) == Approx(1.0 / (2.0 * kPi)));
}
