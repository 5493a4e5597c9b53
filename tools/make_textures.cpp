// make_textures: writes the images the scenes use as textures and environment maps
// (scenes/textures/, git-ignored) from nothing but code, so that a fresh clone renders its
// textured scenes without downloads. The build runs it (render/CMakeLists.txt, target
// `textures`); every run writes the same pixels.
//
//   city-night.exr  a lat-long (2048 x 1024) HDR of a city at night, linear RGB in W/(m^2 sr):
//                   a sky that glows orange toward the horizon (light pollution) over deep blue;
//                   a ring of building silhouettes whose windows are lit at random (warm and
//                   cool white, radiance 8 to 60); rows of street lamps along the horizon
//                   (sodium orange, 300 to 900) and a few red beacons on the roofs. The lamps
//                   and windows are the bright, small sources that a defocused lens turns into
//                   bokeh. The map's centre column looks along -z (render/texture/
//                   environment_map.h).
//   wood.png        1024 x 1024 sRGB: a planked wood colour (rings, grain, planks of slightly
//                   different tone), for a table top.
//   checker.png     512 x 256 sRGB: a cream and terracotta checker, 16 x 8 squares, for a sphere
//                   (lat-long uv: square cells at the equator).
//   tiles-normal.png 512 x 512 linear: a tangent-space normal map (x, y, z in [-1, 1] stored as
//                   (n + 1) / 2) of rounded square tiles with grooves between them.
//
// usage: make_textures OUT_DIR
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <string>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "common/image/image.h"
#include "common/image/image_io.h"

namespace {

namespace fs = std::filesystem;
using lensbake::image::Image;

constexpr double kPi = std::numbers::pi;

// A small deterministic generator (SplitMix64): the same images on every machine.
struct Rng {
    std::uint64_t state;
    explicit Rng(std::uint64_t seed) : state(seed) {}
    std::uint64_t next() {
        std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    }
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
};

// Value noise on a 1D lattice, smooth (for the grain's wobble).
double value_noise(double x, std::uint64_t seed) {
    const double i = std::floor(x);
    const double f = x - i;
    const auto hash = [&](double k) {
        Rng r(seed ^
              (static_cast<std::uint64_t>(static_cast<std::int64_t>(k)) * 0x632be59bd9b4e019ull));
        return r.uniform();
    };
    const double t = f * f * (3 - 2 * f);
    return hash(i) * (1 - t) + hash(i + 1) * t;
}

// --- the city -----------------------------------------------------------------------------------

Image city_night() {
    constexpr int kW = 2048, kH = 1024;
    Image im = lensbake::image::make_image(kW, kH);
    // elevation of row y's centre, radians (+pi/2 the zenith)
    const auto elevation = [&](int y) { return kPi / 2 - (y + 0.5) * kPi / kH; };
    const auto row_of = [&](double elev) {
        return std::clamp(static_cast<int>((kPi / 2 - elev) / kPi * kH), 0, kH - 1);
    };
    const auto column_of = [&](double azimuth) {  // azimuth in [0, 2 pi): u = azimuth / 2 pi
        double u = azimuth / (2 * kPi);
        u -= std::floor(u);
        return std::clamp(static_cast<int>(u * kW), 0, kW - 1);
    };
    // the sky and the ground
    for (int y = 0; y < kH; ++y) {
        const double e = elevation(y);
        glm::vec3 c;
        if (e > 0) {
            const double glow = std::exp(-e / 0.12);  // light pollution near the horizon
            c = glm::vec3(0.004f, 0.007f, 0.02f) +
                static_cast<float>(glow) * glm::vec3(0.09f, 0.05f, 0.03f);
        } else {
            c = glm::vec3(0.006f, 0.005f, 0.005f);
        }
        for (int x = 0; x < kW; ++x) im.at(x, y) = c;
    }
    Rng rng(20261222);
    // buildings: a ring of blocks, each with a height, a width and a grid of windows
    double azimuth = 0.0;
    while (azimuth < 2 * kPi) {
        const double width = rng.uniform(0.012, 0.06);  // radians
        const double height = rng.uniform(0.02, 0.16) * (rng.uniform() < 0.15 ? 2.2 : 1.0);
        const int x0 = column_of(azimuth);
        const int columns = std::max(1, static_cast<int>(width / (2 * kPi) * kW));
        const int top = row_of(height), bottom = row_of(-0.004);
        const float facade = static_cast<float>(rng.uniform(0.002, 0.006));
        for (int y = top; y <= bottom; ++y)
            for (int i = 0; i < columns; ++i) im.at((x0 + i) % kW, y) = glm::vec3(facade);
        // windows: 2 x 2 texels every 4 columns and 5 rows, lit at random
        const bool cool = rng.uniform() < 0.3;
        for (int y = top + 3; y + 2 < bottom; y += 5)
            for (int i = 1; i + 2 < columns; i += 4) {
                if (rng.uniform() > 0.33) continue;
                const float l = static_cast<float>(rng.uniform(8.0, 60.0));
                const glm::vec3 tone =
                    cool ? glm::vec3(0.8f, 0.9f, 1.0f) : glm::vec3(1.0f, 0.72f, 0.4f);
                for (int dy = 0; dy < 2; ++dy)
                    for (int dx = 0; dx < 2; ++dx) im.at((x0 + i + dx) % kW, y + dy) = l * tone;
            }
        // a red beacon on one roof in eight
        if (rng.uniform() < 0.125) {
            const int bx = column_of(azimuth + width / 2);
            im.at(bx, std::max(0, top - 1)) = glm::vec3(400.0f, 20.0f, 10.0f);
        }
        azimuth += width + rng.uniform(0.0, 0.02);
    }
    // street lamps: rows along the horizon, one texel each
    for (int row = 0; row < 3; ++row) {
        const double e = -0.002 - 0.006 * row;
        for (double a = rng.uniform(0.0, 0.02); a < 2 * kPi; a += rng.uniform(0.012, 0.03)) {
            const float l = static_cast<float>(rng.uniform(300.0, 900.0));
            im.at(column_of(a), row_of(e)) = l * glm::vec3(1.0f, 0.55f, 0.18f);
        }
    }
    return im;
}

// --- object textures --------------------------------------------------------------------------

Image wood() {
    constexpr int kN = 1024;
    Image im = lensbake::image::make_image(kN, kN);
    const glm::vec3 light(0.55f, 0.36f, 0.2f), dark(0.3f, 0.17f, 0.08f);
    for (int y = 0; y < kN; ++y)
        for (int x = 0; x < kN; ++x) {
            const int plank = y / 128;  // planks run along x
            const double v = (y % 128) / 128.0;
            const double wobble = 0.15 * value_noise(x / 90.0, 7 + plank);
            const double rings = 0.5 + 0.5 * std::sin(2 * kPi * (6.0 * v + wobble + 0.3 * plank) +
                                                      2.0 * value_noise(x / 300.0, 11 + plank));
            const double grain = 0.08 * value_noise(x / 3.0 + 50.0 * v, 13 + plank);
            const double tone = 0.85 + 0.3 * value_noise(plank * 1.7, 17);
            glm::vec3 c = (dark + (light - dark) * static_cast<float>(rings * rings)) *
                          static_cast<float>(tone * (1.0 - grain));
            if (y % 128 < 2) c *= 0.35f;  // the gap between planks
            im.at(x, y) = c;
        }
    return im;
}

Image checker() {
    constexpr int kW = 512, kH = 256;
    Image im = lensbake::image::make_image(kW, kH);
    const glm::vec3 cream(0.8f, 0.72f, 0.55f), terracotta(0.6f, 0.2f, 0.1f);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) im.at(x, y) = ((x / 32 + y / 32) % 2) ? cream : terracotta;
    return im;
}

// A tangent-space normal map stored as (n + 1) / 2 in linear values: written to PNG, whose
// writer applies the sRGB curve, the inverse curve is applied first so that the codes hold the
// linear values (the map is read with "linear" decoding).
Image tiles_normal() {
    constexpr int kN = 512, kTile = 64;
    Image im = lensbake::image::make_image(kN, kN);
    const auto height = [&](int x, int y) {
        const double fx = (x % kTile + 0.5) / kTile - 0.5, fy = (y % kTile + 0.5) / kTile - 0.5;
        const double d = std::max(std::abs(fx), std::abs(fy));           // 0 centre, 0.5 edge
        return d < 0.42 ? 1.0 : std::max(0.0, 1.0 - (d - 0.42) / 0.08);  // a bevelled groove
    };
    const auto stored = [](double code) {  // what the PNG writer encodes as this code (sRGB)
        return code <= 0.04045 ? code / 12.92 : std::pow((code + 0.055) / 1.055, 2.4);
    };
    for (int y = 0; y < kN; ++y)
        for (int x = 0; x < kN; ++x) {
            const double dhdx = (height((x + 1) % kN, y) - height((x + kN - 1) % kN, y)) * 4.0;
            // image rows go down; +v (the tangent frame's y) goes up
            const double dhdy = (height(x, (y + kN - 1) % kN) - height(x, (y + 1) % kN)) * 4.0;
            const glm::dvec3 n = glm::normalize(glm::dvec3(-dhdx, -dhdy, 1.0));
            im.at(x, y) = glm::vec3(static_cast<float>(stored((n.x + 1) / 2)),
                                    static_cast<float>(stored((n.y + 1) / 2)),
                                    static_cast<float>(stored((n.z + 1) / 2)));
        }
    return im;
}

bool write(const fs::path& dir, const char* name, const Image& image) {
    const auto written = lensbake::image::write_image((dir / name).string(), image);
    if (!written) {
        std::fprintf(stderr, "make_textures: %s\n", written.error().c_str());
        return false;
    }
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_textures OUT_DIR\n");
        return 2;
    }
    const fs::path dir = argv[1];
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) {
        std::fprintf(stderr, "make_textures: %s: %s\n", dir.c_str(), ec.message().c_str());
        return 1;
    }
    const bool ok = write(dir, "city-night.exr", city_night()) && write(dir, "wood.png", wood()) &&
                    write(dir, "checker.png", checker()) &&
                    write(dir, "tiles-normal.png", tiles_normal());
    return ok ? 0 : 1;
}
