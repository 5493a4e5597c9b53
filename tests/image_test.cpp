// Tests for common/image: float images, EXR/PFM/PNG I/O, metrics, heat maps.

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include <png.h>
#include <sys/resource.h>
#include <unistd.h>

#include "common/image/heatmap.h"
#include "common/image/image.h"
#include "common/image/image_io.h"
#include "common/image/metrics.h"
#include "common/image/srgb.h"
#include "tests/png_files.h"

namespace fs = std::filesystem;
using namespace lensbake::image;

namespace {

// A fresh, empty directory per test, removed afterwards.
struct TempDir {
    fs::path path;
    TempDir() {
        static int counter = 0;
        path = fs::temp_directory_path() / ("lensbake_image_test_" + std::to_string(::getpid()) +
                                            "_" + std::to_string(counter++));
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string file(const std::string& name) const { return (path / name).string(); }
    std::set<std::string> entries() const {
        std::set<std::string> names;
        for (const auto& e : fs::directory_iterator(path)) names.insert(e.path().filename());
        return names;
    }
};

std::vector<unsigned char> read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<unsigned char>& bytes) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
}

void append(std::vector<unsigned char>& out, const std::string& s) {
    out.insert(out.end(), s.begin(), s.end());
}

std::uint32_t bits_of(float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, sizeof u);
    return u;
}

float float_of(std::uint32_t u) {
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
}

void append_float(std::vector<unsigned char>& out, float f, bool little_endian) {
    const std::uint32_t u = bits_of(f);
    for (int i = 0; i < 4; ++i) {
        const int shift = little_endian ? 8 * i : 8 * (3 - i);
        out.push_back(static_cast<unsigned char>(u >> shift));
    }
}

// Hard cases for an exact round trip: signed zero, denormals, extremes, infinities, a NaN
// with a payload, and values that are not representable as half.
Image tricky_image() {
    const float values[] = {0.0f,
                            -0.0f,
                            1.0f / 3.0f,
                            -2.5f,
                            std::numeric_limits<float>::denorm_min(),
                            std::numeric_limits<float>::min(),
                            std::numeric_limits<float>::max(),
                            -std::numeric_limits<float>::max(),
                            std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity(),
                            float_of(0x7fc01234u),  // quiet NaN with payload
                            1e-20f,
                            123456.789f,
                            0.1f,
                            65504.0f,
                            70000.0f,
                            3.14159265f,
                            1e30f};
    Image im = make_image(3, 2);  // not square, so a swapped width/height or row order shows
    const std::size_t n = std::size(values);
    for (std::size_t i = 0; i < im.pixels.size(); ++i)
        im.pixels[i] = {values[(3 * i) % n], values[(3 * i + 1) % n], values[(3 * i + 2) % n]};
    return im;
}

// A deterministic, poorly compressible image (so EXR/PNG files are far above a few KiB).
Image noise_image(int width, int height) {
    Image im = make_image(width, height);
    std::uint32_t state = 12345u;
    for (glm::vec3& p : im.pixels)
        for (int c = 0; c < 3; ++c) {
            state = state * 1664525u + 1013904223u;  // LCG (Numerical Recipes)
            p[c] = static_cast<float>(state >> 8) * 0x1.0p-24f;
        }
    return im;
}

void require_bitwise_equal(const Image& a, const Image& b) {
    REQUIRE(a.width == b.width);
    REQUIRE(a.height == b.height);
    REQUIRE(a.pixels.size() == b.pixels.size());
    for (std::size_t i = 0; i < a.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            INFO("pixel " << i << " channel " << c << ": " << a.pixels[i][c] << " vs "
                          << b.pixels[i][c]);
            REQUIRE(bits_of(a.pixels[i][c]) == bits_of(b.pixels[i][c]));
        }
}

struct PngInfo {
    std::uint32_t width = 0, height = 0;
    int bit_depth = 0, colour_type = 0;
    std::vector<std::string> chunks;
};

// Walks the PNG chunk structure by hand (independently of libpng).
PngInfo parse_png_chunks(const std::vector<unsigned char>& b) {
    const unsigned char signature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
    REQUIRE(b.size() >= 8);
    REQUIRE(std::memcmp(b.data(), signature, 8) == 0);
    auto be32 = [&](std::size_t at) {
        return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) |
               (std::uint32_t{b[at + 2]} << 8) | std::uint32_t{b[at + 3]};
    };
    PngInfo info;
    std::size_t pos = 8;
    while (pos + 12 <= b.size()) {
        const std::uint32_t length = be32(pos);
        const std::string type(b.begin() + static_cast<long>(pos) + 4,
                               b.begin() + static_cast<long>(pos) + 8);
        if (type == "IHDR") {
            info.width = be32(pos + 8);
            info.height = be32(pos + 12);
            info.bit_depth = b[pos + 16];
            info.colour_type = b[pos + 17];
        }
        info.chunks.push_back(type);
        pos += 12 + length;
    }
    REQUIRE(pos == b.size());
    return info;
}

// Reads an 8-bit RGB PNG with libpng's simplified API.
std::vector<unsigned char> read_png_rgb8(const std::string& path, int& width, int& height) {
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    REQUIRE(png_image_begin_read_from_file(&png, path.c_str()) != 0);
    png.format = PNG_FORMAT_RGB;
    std::vector<unsigned char> pixels(PNG_IMAGE_SIZE(png));
    REQUIRE(png_image_finish_read(&png, nullptr, pixels.data(), 0, nullptr) != 0);
    width = static_cast<int>(png.width);
    height = static_cast<int>(png.height);
    return pixels;
}

// Lowers the process's file size limit for its lifetime, so that writes past it fail with
// EFBIG (SIGXFSZ, which would kill the process, is ignored meanwhile).
struct FileSizeLimit {
    rlimit saved{};
    void (*saved_handler)(int) = nullptr;
    explicit FileSizeLimit(rlim_t bytes) {
        REQUIRE(getrlimit(RLIMIT_FSIZE, &saved) == 0);
        saved_handler = std::signal(SIGXFSZ, SIG_IGN);
        rlimit lowered = saved;
        lowered.rlim_cur = bytes;
        REQUIRE(setrlimit(RLIMIT_FSIZE, &lowered) == 0);
    }
    ~FileSizeLimit() {
        setrlimit(RLIMIT_FSIZE, &saved);
        std::signal(SIGXFSZ, saved_handler);
    }
};

}  // namespace

// --- Image ------------------------------------------------------------------------------------

TEST_CASE("image: pixels are row-major with y down", "[image]") {
    Image im = make_image(3, 2, glm::vec3(7.0f));
    REQUIRE(im.pixels.size() == 6);
    REQUIRE(is_valid(im));
    im.at(2, 0) = glm::vec3(1.0f);
    im.at(0, 1) = glm::vec3(2.0f);
    CHECK(im.pixels[2] == glm::vec3(1.0f));
    CHECK(im.pixels[3] == glm::vec3(2.0f));
    CHECK(im.pixels[0] == glm::vec3(7.0f));

    Image broken{3, 2, std::vector<glm::vec3>(5)};
    CHECK_FALSE(is_valid(broken));
    CHECK_FALSE(is_valid(Image{}));

    ScalarImage s = make_scalar_image(2, 2);
    s.at(1, 1) = 4.0f;
    const Image grey = to_rgb(s);
    CHECK(grey.at(1, 1) == glm::vec3(4.0f));
    CHECK(grey.at(0, 1) == glm::vec3(0.0f));
}

// --- PFM --------------------------------------------------------------------------------------

TEST_CASE("pfm: round trip is bit for bit", "[image][pfm]") {
    TempDir dir;
    const Image original = tricky_image();
    const std::string path = dir.file("tricky.pfm");
    REQUIRE(write_image(path, original).has_value());
    const auto back = read_image(path);
    REQUIRE(back.has_value());
    require_bitwise_equal(original, *back);
    CHECK(dir.entries() == std::set<std::string>{"tricky.pfm"});  // no temporary left behind
}

TEST_CASE("pfm: file layout follows the format (little-endian, bottom row first)", "[image][pfm]") {
    TempDir dir;
    Image im = make_image(2, 2);
    im.at(0, 0) = {1.0f, 2.0f, 3.0f};  // top left
    im.at(1, 0) = {4.0f, 5.0f, 6.0f};
    im.at(0, 1) = {-1.0f, 0.5f, 0.25f};  // bottom left: first in the file
    im.at(1, 1) = {8.0f, 9.0f, 10.0f};
    const std::string path = dir.file("layout.pfm");
    REQUIRE(write_image(path, im).has_value());

    std::vector<unsigned char> expected;
    append(expected, "PF\n2 2\n-1.0\n");
    for (float v : {-1.0f, 0.5f, 0.25f, 8.0f, 9.0f, 10.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f})
        append_float(expected, v, true);
    CHECK(read_bytes(path) == expected);
    // 1.0f little-endian is 00 00 80 3f: checks the helper itself against a known constant
    const std::vector<unsigned char> one = {0x00, 0x00, 0x80, 0x3f};
    std::vector<unsigned char> encoded;
    append_float(encoded, 1.0f, true);
    CHECK(encoded == one);
}

TEST_CASE("pfm: reads big-endian and greyscale files written by hand", "[image][pfm]") {
    TempDir dir;
    SECTION("big-endian RGB (positive scale), 1x2") {
        std::vector<unsigned char> bytes;
        append(bytes, "PF\n1 2\n1.0\n");
        for (float v : {0.5f, 1.5f, 2.5f, -3.0f, 4.0f, 5.0f}) append_float(bytes, v, false);
        write_bytes(dir.file("be.pfm"), bytes);
        const auto im = read_image(dir.file("be.pfm"));
        REQUIRE(im.has_value());
        REQUIRE(im->width == 1);
        REQUIRE(im->height == 2);
        CHECK(im->at(0, 1) == glm::vec3(0.5f, 1.5f, 2.5f));  // first row in file = bottom
        CHECK(im->at(0, 0) == glm::vec3(-3.0f, 4.0f, 5.0f));
    }
    SECTION("greyscale Pf, 2x1, header tokens separated by spaces") {
        std::vector<unsigned char> bytes;
        append(bytes, "Pf 2 1 -1\n");
        for (float v : {0.75f, 2.0f}) append_float(bytes, v, true);
        write_bytes(dir.file("grey.PFM"), bytes);  // extension case does not matter
        const auto im = read_image(dir.file("grey.PFM"));
        REQUIRE(im.has_value());
        REQUIRE(im->width == 2);
        REQUIRE(im->height == 1);
        CHECK(im->at(0, 0) == glm::vec3(0.75f));
        CHECK(im->at(1, 0) == glm::vec3(2.0f));
    }
}

TEST_CASE("pfm: truncated and corrupt files fail cleanly", "[image][pfm]") {
    TempDir dir;
    const std::string path = dir.file("img.pfm");
    REQUIRE(write_image(path, noise_image(5, 4)).has_value());
    const std::vector<unsigned char> good = read_bytes(path);
    REQUIRE(good.size() == std::string("PF\n5 4\n-1.0\n").size() + 5 * 4 * 12);

    auto read_error = [&](const std::vector<unsigned char>& bytes) {
        write_bytes(path, bytes);
        const auto r = read_image(path);
        REQUIRE_FALSE(r.has_value());
        INFO(r.error());
        CHECK(r.error().rfind(path + ": ", 0) == 0);  // "path: message"
        return r.error();
    };

    SECTION("pixel data cut short") {
        std::vector<unsigned char> cut(good.begin(), good.end() - 7);
        CHECK_THAT(read_error(cut), Catch::Contains("truncated"));
    }
    SECTION("header only") {
        std::vector<unsigned char> cut(good.begin(), good.begin() + 12);
        CHECK_THAT(read_error(cut), Catch::Contains("truncated"));
    }
    SECTION("header cut inside") {
        CHECK_THAT(read_error({'P', 'F', '\n', '5', ' '}), Catch::Contains("height"));
    }
    SECTION("empty file") {
        CHECK_THAT(read_error({}), Catch::Contains("not a PFM"));
    }
    SECTION("wrong magic") {
        std::vector<unsigned char> bad = good;
        bad[1] = 'X';
        CHECK_THAT(read_error(bad), Catch::Contains("not a PFM"));
    }
    SECTION("bad width") {
        std::vector<unsigned char> bad;
        append(bad, "PF\n-5 4\n-1.0\n");
        CHECK_THAT(read_error(bad), Catch::Contains("invalid width"));
    }
    SECTION("zero scale") {
        std::vector<unsigned char> bad;
        append(bad, "PF\n1 1\n0\n");
        for (int i = 0; i < 3; ++i) append_float(bad, 1.0f, true);
        CHECK_THAT(read_error(bad), Catch::Contains("invalid scale"));
    }
    SECTION("bytes after the pixels") {
        std::vector<unsigned char> bad = good;
        bad.push_back(0);
        CHECK_THAT(read_error(bad), Catch::Contains("after the pixel data"));
    }
}

TEST_CASE("read_image: missing file and unsupported extensions", "[image]") {
    TempDir dir;
    for (const char* name : {"missing.pfm", "missing.exr", "missing.png"}) {
        const auto r = read_image(dir.file(name));
        REQUIRE_FALSE(r.has_value());
        CHECK_THAT(r.error(), Catch::Contains(name) && Catch::Contains("No such file"));
    }
    const auto jpg = read_image(dir.file("a.jpg"));
    REQUIRE_FALSE(jpg.has_value());
    CHECK_THAT(jpg.error(),
               Catch::Contains(".exr") && Catch::Contains(".pfm") && Catch::Contains(".png"));
}

// --- EXR --------------------------------------------------------------------------------------

TEST_CASE("exr: float round trip is bit for bit", "[image][exr]") {
    TempDir dir;
    const std::string path = dir.file("tricky.exr");
    const Image original = tricky_image();
    REQUIRE(write_image(path, original).has_value());
    const auto back = read_image(path);
    REQUIRE(back.has_value());
    require_bitwise_equal(original, *back);

    const Image noise = noise_image(37, 23);  // several ZIP blocks of 16 rows
    REQUIRE(write_image(dir.file("noise.EXR"), noise).has_value());
    const auto noise_back = read_image(dir.file("noise.EXR"));
    REQUIRE(noise_back.has_value());
    require_bitwise_equal(noise, *noise_back);
    CHECK(dir.entries() == std::set<std::string>{"tricky.exr", "noise.EXR"});
}

TEST_CASE("exr: half output keeps 11 significant bits", "[image][exr]") {
    TempDir dir;
    Image im = make_image(2, 1);
    im.at(0, 0) = {0.5f, 1024.0f, -0.375f};       // exactly representable in half
    im.at(1, 0) = {1.0f / 3.0f, 0.1f, 70000.0f};  // rounded; 70000 > 65504 overflows
    const std::string path = dir.file("half.exr");
    WriteOptions options;
    options.exr_pixel_type = ExrPixelType::half16;
    REQUIRE(write_image(path, im, options).has_value());
    const auto back = read_image(path);
    REQUIRE(back.has_value());
    CHECK(back->at(0, 0) == im.at(0, 0));
    // half: 10 stored mantissa bits, round to nearest -> relative error <= 2^-11
    CHECK(std::abs(back->at(1, 0).x - 1.0f / 3.0f) <= (1.0f / 3.0f) * 0x1.0p-11f);
    CHECK(back->at(1, 0).x != 1.0f / 3.0f);
    CHECK(std::abs(back->at(1, 0).y - 0.1f) <= 0.1f * 0x1.0p-11f);
    CHECK(std::isinf(back->at(1, 0).z));
    // a half file is smaller than the float file of the same noise
    const Image noise = noise_image(64, 64);
    REQUIRE(write_image(dir.file("n16.exr"), noise, options).has_value());
    REQUIRE(write_image(dir.file("n32.exr"), noise).has_value());
    CHECK(fs::file_size(dir.file("n16.exr")) < fs::file_size(dir.file("n32.exr")));
}

TEST_CASE("exr: truncated and corrupt files fail cleanly", "[image][exr]") {
    TempDir dir;
    const std::string path = dir.file("img.exr");
    REQUIRE(write_image(path, noise_image(64, 64)).has_value());
    const std::vector<unsigned char> good = read_bytes(path);

    SECTION("cut in half") {
        write_bytes(path, std::vector<unsigned char>(
                              good.begin(), good.begin() + static_cast<long>(good.size() / 2)));
    }
    SECTION("cut inside the header") {
        write_bytes(path, std::vector<unsigned char>(good.begin(), good.begin() + 40));
    }
    SECTION("not an EXR") {
        std::vector<unsigned char> text;
        append(text, "this is not an image file, just text\n");
        write_bytes(path, text);
    }
    const auto r = read_image(path);
    REQUIRE_FALSE(r.has_value());
    INFO(r.error());
    CHECK(r.error().rfind(path + ": cannot read EXR", 0) == 0);
}

// --- PNG --------------------------------------------------------------------------------------

TEST_CASE("png: valid 8-bit sRGB file with the sRGB transfer function", "[image][png]") {
    TempDir dir;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const float inf = std::numeric_limits<float>::infinity();
    // expected codes from the sRGB formula by hand: 255 * (1.055 v^(1/2.4) - 0.055), or
    // 255 * 12.92 v for v <= 0.0031308; rounded to nearest
    //   0.5 -> 187.516 -> 188    0.2 -> 123.555 -> 124    0.04 -> 56.334 -> 56
    //   0.8 -> 231.115 -> 231    0.001 -> 3.295 -> 3      0.0031308 -> 10.315 -> 10
    Image im = make_image(4, 3);
    im.at(0, 0) = {0.5f, 0.2f, 0.04f};
    im.at(1, 0) = {0.8f, 0.001f, 0.0031308f};
    im.at(2, 0) = {0.0f, 1.0f, 2.0f};  // clamped above
    im.at(3, 0) = {-1.0f, nan, inf};   // negative and NaN -> 0, +inf -> 255
    im.at(0, 2) = {0.5f, 0.5f, 0.5f};  // bottom-left: checks the row order
    const std::string path = dir.file("srgb.png");
    REQUIRE(write_image(path, im).has_value());
    CHECK(dir.entries() == std::set<std::string>{"srgb.png"});

    const PngInfo info = parse_png_chunks(read_bytes(path));
    CHECK(info.width == 4);
    CHECK(info.height == 3);
    CHECK(info.bit_depth == 8);
    CHECK(info.colour_type == 2);  // truecolour RGB
    REQUIRE(!info.chunks.empty());
    CHECK(info.chunks.front() == "IHDR");
    CHECK(info.chunks.back() == "IEND");
    CHECK(std::find(info.chunks.begin(), info.chunks.end(), "sRGB") != info.chunks.end());

    int w = 0, h = 0;
    const std::vector<unsigned char> px = read_png_rgb8(path, w, h);
    REQUIRE(w == 4);
    REQUIRE(h == 3);
    auto rgb = [&](int x, int y) {
        const std::size_t i = 3 * (static_cast<std::size_t>(y) * 4 + static_cast<std::size_t>(x));
        return std::vector<int>{px[i], px[i + 1], px[i + 2]};
    };
    CHECK(rgb(0, 0) == std::vector<int>{188, 124, 56});
    CHECK(rgb(1, 0) == std::vector<int>{231, 3, 10});
    CHECK(rgb(2, 0) == std::vector<int>{0, 255, 255});
    CHECK(rgb(3, 0) == std::vector<int>{0, 0, 255});
    CHECK(rgb(0, 2) == std::vector<int>{188, 188, 188});
    CHECK(rgb(1, 1) == std::vector<int>{0, 0, 0});
}

TEST_CASE("png: exposure in stops scales by 2^stops before encoding", "[image][png]") {
    TempDir dir;
    Image im = make_image(2, 1);
    im.at(0, 0) = glm::vec3(0.25f);
    im.at(1, 0) = glm::vec3(1.0f);
    const std::string path = dir.file("exposure.png");
    int w = 0, h = 0;

    WriteOptions plus_one;
    plus_one.exposure_stops = 1.0f;  // 0.25 -> 0.5 -> 188; 1.0 -> 2.0 -> 255
    REQUIRE(write_image(path, im, plus_one).has_value());
    std::vector<unsigned char> px = read_png_rgb8(path, w, h);
    CHECK(std::vector<int>(px.begin(), px.end()) == std::vector<int>{188, 188, 188, 255, 255, 255});

    WriteOptions minus_one;
    minus_one.exposure_stops = -1.0f;                       // 0.25 -> 0.125; 1.0 -> 0.5 -> 188
    REQUIRE(write_image(path, im, minus_one).has_value());  // also overwrites an existing file
    px = read_png_rgb8(path, w, h);
    // 0.125: 1.055 * 0.125^(1/2.4) - 0.055 = 0.38857 -> 99.09 -> 99
    CHECK(std::vector<int>(px.begin(), px.end()) == std::vector<int>{99, 99, 99, 188, 188, 188});

    WriteOptions bad;
    bad.exposure_stops = std::numeric_limits<float>::quiet_NaN();
    CHECK_FALSE(write_image(dir.file("nan.png"), im, bad).has_value());
}

TEST_CASE("png: read_image decodes what write_image encoded, to within 8-bit steps",
          "[image][png]") {
    TempDir dir;
    Image im = make_image(5, 3);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 5; ++x)
            im.at(x, y) = {0.1f * static_cast<float>(x) + 0.01f, 0.3f * static_cast<float>(y),
                           x == y ? 1.0f : 0.002f};
    const std::string path = dir.file("round.png");
    REQUIRE(write_image(path, im).has_value());
    const auto back = read_image(path);
    REQUIRE(back.has_value());
    REQUIRE(back->width == 5);
    REQUIRE(back->height == 3);
    for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 5; ++x)
            for (int c = 0; c < 3; ++c) {
                // exactly the decoded 8-bit code: the sRGB EOTF of round(255 * encode(v)) / 255
                const float v = im.at(x, y)[c];
                const float code = static_cast<float>(linear_to_srgb8(v));
                CHECK(back->at(x, y)[c] == Approx(srgb_to_linear(code / 255.0f)).epsilon(1e-6));
                CHECK(back->at(x, y)[c] == Approx(v).margin(0.01));
            }
}

TEST_CASE("png: read_png gives the stored samples of every colour type and depth", "[image][png]") {
    TempDir dir;
    using lensbake::testing::png_spec;
    using lensbake::testing::PngSpec;
    struct Case {
        const char* name;
        PngSpec spec;
        int channels;
        std::vector<std::uint16_t> expected;  // 16-bit samples
    };
    std::vector<Case> cases;
    cases.push_back({"grey8", png_spec(2, 1, PNG_COLOR_TYPE_GRAY, 8, {0, 200}), 1, {0, 200 * 257}});
    cases.push_back({"grey16", png_spec(2, 1, PNG_COLOR_TYPE_GRAY, 16, {1, 65535}), 1, {1, 65535}});
    cases.push_back(
        {"grey1", png_spec(3, 1, PNG_COLOR_TYPE_GRAY, 1, {1, 0, 1}), 1, {65535, 0, 65535}});
    cases.push_back(
        {"grey4", png_spec(2, 1, PNG_COLOR_TYPE_GRAY, 4, {15, 5}), 1, {65535, 5 * 17 * 257}});
    cases.push_back({"grey-alpha8",
                     png_spec(1, 1, PNG_COLOR_TYPE_GRAY_ALPHA, 8, {10, 20}),
                     2,
                     {10 * 257, 20 * 257}});
    cases.push_back({"rgb16",
                     png_spec(1, 1, PNG_COLOR_TYPE_RGB, 16, {1000, 2000, 3000}),
                     3,
                     {1000, 2000, 3000}});
    cases.push_back({"rgba8",
                     png_spec(1, 1, PNG_COLOR_TYPE_RGB_ALPHA, 8, {1, 2, 3, 4}),
                     4,
                     {257, 514, 771, 1028}});
    cases.push_back({"palette",
                     png_spec(2, 1, PNG_COLOR_TYPE_PALETTE, 8, {1, 0}, {{9, 8, 7}, {1, 2, 3}}),
                     3,
                     {257, 514, 771, 9 * 257, 8 * 257, 7 * 257}});
    cases.push_back(
        {"palette2-trns",
         png_spec(2, 1, PNG_COLOR_TYPE_PALETTE, 2, {0, 1}, {{9, 8, 7}, {1, 2, 3}}, {128}),
         4,
         {9 * 257, 8 * 257, 7 * 257, 128 * 257, 257, 514, 771, 65535}});
    for (const Case& c : cases) {
        CAPTURE(c.name);
        const std::string path = dir.file(std::string(c.name) + ".png");
        REQUIRE(lensbake::testing::write_png_samples(path, c.spec).empty());
        const auto png = read_png(path);
        REQUIRE(png.has_value());
        CHECK(png->width == c.spec.width);
        CHECK(png->height == c.spec.height);
        CHECK(png->channels == c.channels);
        CHECK(png->file_bit_depth == c.spec.bit_depth);
        CHECK(png->samples == c.expected);
    }
}

TEST_CASE("png: an interlaced file reads as the plain one", "[image][png]") {
    TempDir dir;
    lensbake::testing::PngSpec spec =
        lensbake::testing::png_spec(13, 7, PNG_COLOR_TYPE_RGB, 16, {});
    for (int i = 0; i < 13 * 7 * 3; ++i)
        spec.samples.push_back(static_cast<std::uint16_t>((i * 7919) % 65536));
    REQUIRE(lensbake::testing::write_png_samples(dir.file("plain.png"), spec).empty());
    spec.interlaced = true;
    REQUIRE(lensbake::testing::write_png_samples(dir.file("adam7.png"), spec).empty());
    const auto plain = read_png(dir.file("plain.png"));
    const auto adam7 = read_png(dir.file("adam7.png"));
    REQUIRE(plain.has_value());
    REQUIRE(adam7.has_value());
    CHECK(plain->samples == spec.samples);
    CHECK(adam7->samples == spec.samples);
}

TEST_CASE("png: bad files are errors naming the file, never a crash", "[image][png]") {
    TempDir dir;
    using namespace lensbake::testing;
    const auto error_of = [&](const std::string& name, const std::vector<std::uint8_t>& bytes) {
        const std::string path = dir.file(name);
        write_bytes(path, bytes);
        const auto png = read_png(path);
        const auto rgb = read_image(path);
        CHECK_FALSE(rgb.has_value());
        return png ? std::string("(read)") : png.error();
    };
    PngSpec good = png_spec(16, 16, PNG_COLOR_TYPE_RGB, 8, {});
    for (int i = 0; i < 16 * 16 * 3; ++i)
        good.samples.push_back(static_cast<std::uint16_t>((i * 7919) % 251));
    REQUIRE(write_png_samples(dir.file("good.png"), good).empty());
    const std::vector<unsigned char> bytes = read_bytes(dir.file("good.png"));

    CHECK_THAT(error_of("empty.png", {}),
               Catch::Contains("empty.png: not a PNG file (it is empty)"));
    CHECK_THAT(error_of("text.png", {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'}),
               Catch::Contains("text.png: not a PNG file (no PNG signature)"));
    CHECK_THAT(error_of("short.png", {0x89, 'P', 'N'}), Catch::Contains("short.png: not a PNG"));
    // cut anywhere after the signature: inside IHDR, inside the image data, before IEND
    for (const std::size_t keep :
         {std::size_t{8}, std::size_t{20}, bytes.size() / 2, bytes.size() - 13, bytes.size() - 1}) {
        CAPTURE(keep);
        const std::string e =
            error_of("cut.png", std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + keep));
        CHECK_THAT(e, Catch::Contains("cut.png: ") &&
                          (Catch::Contains("truncated") || Catch::Contains("cannot read PNG")));
    }
    // a flipped bit in the image data: its CRC no longer matches
    std::vector<std::uint8_t> flipped(bytes.begin(), bytes.end());
    flipped[bytes.size() / 2] ^= 0x10;
    CHECK_THAT(error_of("flipped.png", flipped), Catch::Contains("flipped.png: cannot read PNG"));

    const auto crafted = [](std::uint32_t w, std::uint32_t h) {
        std::vector<std::uint8_t> f = png_signature();
        png_chunk(f, "IHDR", ihdr(w, h));
        png_chunk(f, "IDAT", {0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01});
        png_chunk(f, "IEND", {});
        return f;
    };
    CHECK_THAT(error_of("zero.png", crafted(0, 10)),
               Catch::Contains("zero.png: cannot read PNG") && Catch::Contains("width"));
    // more pixels than kMaxReadPixels: refused before the pixels are allocated
    CHECK_THAT(error_of("huge.png", crafted(20000, 20000)),
               Catch::Contains("huge.png: PNG of 20000x20000 pixels: more than the 268435456"));
    // within the limit, but a few bytes cannot hold 16000 x 16000 pixels
    CHECK_THAT(error_of("bomb.png", crafted(16000, 16000)),
               Catch::Contains("bomb.png: truncated: a 16000x16000 PNG needs at least"));
    // a plausible size and too little data: libpng finds the stream short
    CHECK_THAT(error_of("small.png", crafted(40, 40)),
               Catch::Contains("small.png: cannot read PNG"));

    const auto dir_error = read_png(dir.path.string());
    REQUIRE_FALSE(dir_error.has_value());
    CHECK_THAT(dir_error.error(), Catch::Contains("not a regular file (a directory)"));
}

TEST_CASE("srgb: encode and decode are inverse", "[image][png]") {
    for (float v : {0.0f, 0.001f, 0.0031308f, 0.01f, 0.2f, 0.5f, 0.9f, 1.0f})
        CHECK(srgb_to_linear(linear_to_srgb(v)) == Approx(v).margin(1e-6).epsilon(1e-5));
    CHECK(linear_to_srgb8(0.5f) == 188);
}

// --- writing: errors and the temporary-then-rename rule --------------------------------------

TEST_CASE("write_image: unknown extension names the supported ones", "[image]") {
    TempDir dir;
    for (const char* name : {"a.tif", "noext"}) {
        const auto r = write_image(dir.file(name), make_image(1, 1));
        REQUIRE_FALSE(r.has_value());
        CHECK_THAT(r.error(),
                   Catch::Contains(".exr") && Catch::Contains(".pfm") && Catch::Contains(".png"));
    }
    CHECK(dir.entries().empty());
}

TEST_CASE("write_image: an invalid image is refused before any file is made", "[image]") {
    TempDir dir;
    const Image broken{3, 2, std::vector<glm::vec3>(5)};
    for (const char* name : {"a.exr", "a.pfm", "a.png"}) {
        const auto r = write_image(dir.file(name), broken);
        REQUIRE_FALSE(r.has_value());
        CHECK_THAT(r.error(), Catch::Contains("invalid image"));
    }
    CHECK_FALSE(write_image(dir.file("empty.pfm"), Image{}).has_value());
    CHECK(dir.entries().empty());
}

TEST_CASE("write_image: an unwritable path fails with a message", "[image]") {
    TempDir dir;
    const std::string name = GENERATE("x.exr", "x.pfm", "x.png");
    const std::string path = dir.file("no/such/dir/" + name);
    const auto r = write_image(path, make_image(2, 2, glm::vec3(0.5f)));
    REQUIRE_FALSE(r.has_value());
    INFO(r.error());
    CHECK(r.error().rfind(path + ": ", 0) == 0);
    CHECK_THAT(r.error(), Catch::Contains("No such file or directory"));
    CHECK(dir.entries().empty());
}

TEST_CASE("write_image: a write that fails midway leaves neither a partial nor a temporary file",
          "[image]") {
    TempDir dir;
    const std::string name = GENERATE("big.exr", "big.pfm", "big.png");
    const std::string path = dir.file(name);
    const Image big = noise_image(128, 128);  // > 40 KiB in every format

    SECTION("no file there before") {
        {
            FileSizeLimit limit(4096);
            const auto r = write_image(path, big);
            REQUIRE_FALSE(r.has_value());
            INFO(r.error());
            CHECK(r.error().rfind(path + ": ", 0) == 0);
        }
        CHECK(dir.entries().empty());
    }
    SECTION("an existing file stays as it was") {
        REQUIRE(write_image(path, make_image(2, 2, glm::vec3(0.5f))).has_value());
        const std::vector<unsigned char> before = read_bytes(path);
        {
            FileSizeLimit limit(4096);
            REQUIRE_FALSE(write_image(path, big).has_value());
        }
        CHECK(read_bytes(path) == before);
        CHECK(dir.entries() == std::set<std::string>{name});
        // and without the limit the same write goes through
        REQUIRE(write_image(path, big).has_value());
        CHECK(read_bytes(path) != before);
        CHECK(dir.entries() == std::set<std::string>{name});
    }
}

TEST_CASE("write_image: failure to rename removes the temporary", "[image]") {
    TempDir dir;
    const std::string name = GENERATE("d.exr", "d.pfm", "d.png");
    fs::create_directory(dir.path / name);  // the target is a directory: rename must fail
    const auto r = write_image(dir.file(name), make_image(2, 2));
    REQUIRE_FALSE(r.has_value());
    INFO(r.error());
    CHECK_THAT(r.error(), Catch::Contains("cannot move the finished file into place"));
    CHECK(dir.entries() == std::set<std::string>{name});
    CHECK(fs::is_directory(dir.path / name));
}

// --- metrics ----------------------------------------------------------------------------------

TEST_CASE("metrics: hand-computed 2x2 images", "[image][metrics]") {
    // a - b per pixel: (0,0,0), (-1,0,0), (0,0,0), (1,0,-2): sum of squares 6 over 12 values
    Image a = make_image(2, 2);
    Image b = make_image(2, 2);
    a.at(0, 0) = {1, 2, 3};
    b.at(0, 0) = {1, 2, 3};
    a.at(1, 0) = {0, 0, 0};
    b.at(1, 0) = {1, 0, 0};
    a.at(0, 1) = {0.5f, 0.5f, 0.5f};
    b.at(0, 1) = {0.5f, 0.5f, 0.5f};
    a.at(1, 1) = {1, 1, 1};
    b.at(1, 1) = {0, 1, 3};

    CHECK(*mse(a, b) == Approx(0.5));
    CHECK(*rmse(a, b) == Approx(std::sqrt(0.5)));
    CHECK(*rmse(a, a) == 0.0);
    // relmse, b the reference: 1/(1 + eps) + 1/(0 + eps) + 4/(9 + eps), over 12
    //   eps = 1e-2: (0.990099 + 100 + 0.443951) / 12 = 8.4528375
    //   eps = 1:    (0.5 + 1 + 0.4) / 12 = 0.1583333
    CHECK(*relmse(a, b) == Approx(8.4528375146));
    CHECK(*relmse(a, b, 1.0) == Approx(1.9 / 12.0));
    CHECK(*relmse(b, b) == 0.0);
    CHECK_FALSE(relmse(a, b, 0.0).has_value());

    // means: top row = pixels (1,2,3), (0,0,0); right column = (0,0,0), (1,1,1)
    CHECK(*region_mean(a, Rect{0, 0, 2, 1}) == glm::dvec3(0.5, 1.0, 1.5));
    CHECK(*region_mean(a, Rect{1, 0, 1, 2}) == glm::dvec3(0.5, 0.5, 0.5));
    CHECK(*mean(a) == glm::dvec3(2.5 / 4, 3.5 / 4, 4.5 / 4));
    CHECK_FALSE(region_mean(a, Rect{1, 1, 2, 1}).has_value());  // past the right edge
    CHECK_FALSE(region_mean(a, Rect{0, 0, 0, 1}).has_value());  // empty
    CHECK_FALSE(region_mean(a, Rect{-1, 0, 1, 1}).has_value());

    const auto nan_rmse = rmse(a, make_image(2, 2, glm::vec3(std::nanf(""))));
    REQUIRE(nan_rmse.has_value());
    CHECK(std::isnan(*nan_rmse));  // NaN must not hide
}

TEST_CASE("metrics: sizes that differ are errors", "[image][metrics]") {
    const Image a = make_image(2, 2);
    const Image wide = make_image(4, 1);  // same pixel count, different shape
    const auto r = rmse(a, wide);
    REQUIRE_FALSE(r.has_value());
    CHECK_THAT(r.error(), Catch::Contains("2x2") && Catch::Contains("4x1"));
    CHECK_FALSE(relmse(a, wide).has_value());
    CHECK_FALSE(mse(a, Image{2, 2, std::vector<glm::vec3>(3)}).has_value());
}

TEST_CASE("metrics: Rec. 709 luminance", "[image][metrics]") {
    CHECK(luminance(glm::vec3(1, 0, 0)) == Approx(0.2126f));
    CHECK(luminance(glm::vec3(0, 1, 0)) == Approx(0.7152f));
    CHECK(luminance(glm::vec3(0, 0, 1)) == Approx(0.0722f));
    CHECK(luminance(glm::vec3(2, 2, 2)) == Approx(2.0f));
    Image im = make_image(2, 1);
    im.at(1, 0) = {0, 1, 0};
    const ScalarImage y = luminance(im);
    REQUIRE(y.width == 2);
    REQUIRE(y.height == 1);
    CHECK(y.at(0, 0) == 0.0f);
    CHECK(y.at(1, 0) == Approx(0.7152f));
}

// --- heat map ---------------------------------------------------------------------------------

TEST_CASE("heatmap: viridis colours land in the PNG", "[image][heatmap]") {
    // linear range 0..8: 0 -> t=0, 4 -> t=0.5, 8 -> t=1; NaN -> black; 12 clamps to the top
    ScalarImage s = make_scalar_image(5, 1);
    s.values = {0.0f, 4.0f, 8.0f, std::nanf(""), 12.0f};
    HeatmapOptions options;
    options.min_value = 0.0f;
    options.max_value = 8.0f;
    const auto map = heatmap(s, options);
    REQUIRE(map.has_value());
    TempDir dir;
    REQUIRE(write_image(dir.file("heat.png"), *map).has_value());
    int w = 0, h = 0;
    const std::vector<unsigned char> px = read_png_rgb8(dir.file("heat.png"), w, h);
    REQUIRE(w == 5);
    // matplotlib's viridis: #440154 (t=0), #21918c (t=0.5), #fde725 (t=1)
    CHECK(std::vector<int>(px.begin(), px.begin() + 15) ==
          std::vector<int>{68, 1, 84, 33, 145, 140, 253, 231, 37, 0, 0, 0, 253, 231, 37});
}

TEST_CASE("heatmap: automatic range, log scale, and bad options", "[image][heatmap]") {
    ScalarImage s = make_scalar_image(4, 1);
    s.values = {1.0f, 10.0f, 100.0f, 0.0f};

    SECTION("log scale: decades are equal steps; 0 goes to the low end") {
        HeatmapOptions options;
        options.log_scale = true;  // automatic range: smallest positive 1 .. 100
        const auto map = heatmap(s, options);
        REQUIRE(map.has_value());
        const glm::vec3 mid = viridis_srgb(0.5f);
        CHECK(linear_to_srgb(map->at(1, 0).g) == Approx(mid.g).margin(1e-5));
        CHECK(linear_to_srgb(map->at(0, 0).r) == Approx(viridis_srgb(0.0f).r).margin(1e-5));
        CHECK(linear_to_srgb(map->at(2, 0).g) == Approx(viridis_srgb(1.0f).g).margin(1e-5));
        CHECK(map->at(3, 0) == map->at(0, 0));
    }
    SECTION("linear scale: automatic range 0 .. 100") {
        const auto map = heatmap(s);
        REQUIRE(map.has_value());
        CHECK(linear_to_srgb(map->at(1, 0).g) == Approx(viridis_srgb(0.1f).g).margin(1e-5));
        CHECK(map->at(3, 0) != map->at(0, 0));
        CHECK(linear_to_srgb(map->at(3, 0).b) == Approx(viridis_srgb(0.0f).b).margin(1e-5));
    }
    SECTION("interpolation between stops") {
        // t = 1/16 lies halfway between the first two stops (#440154 and #472d7b)
        const glm::vec3 c = viridis_srgb(1.0f / 16.0f);
        CHECK(c.g == Approx((0.004874f + 0.175490f) / 2));
        CHECK(viridis_srgb(-1.0f) == viridis_srgb(0.0f));
        CHECK(viridis_srgb(2.0f) == viridis_srgb(1.0f));
    }
    SECTION("errors") {
        HeatmapOptions reversed;
        reversed.min_value = 2.0f;
        reversed.max_value = 1.0f;
        CHECK_FALSE(heatmap(s, reversed).has_value());
        HeatmapOptions log_from_zero;
        log_from_zero.log_scale = true;
        log_from_zero.min_value = 0.0f;
        CHECK_FALSE(heatmap(s, log_from_zero).has_value());
        CHECK_FALSE(heatmap(ScalarImage{2, 2, {1.0f}}).has_value());
    }
}
