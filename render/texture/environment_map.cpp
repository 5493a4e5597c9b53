#include "render/texture/environment_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "common/config/scene_limits.h"
#include "common/image/metrics.h"

namespace lensbake::render {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kPiF = std::numbers::pi_v<float>;

struct Texel {
    int x = 0, y = 0;
};

// (u, theta / pi) of a direction; (0.5, 0) (the zenith) for a zero or non-finite one.
glm::vec2 u_and_polar(const glm::vec3& wi) {
    const float m = std::max({std::abs(wi.x), std::abs(wi.y), std::abs(wi.z)});
    if (!(m > 0.0f) || !std::isfinite(m)) return {0.5f, 0.0f};
    const glm::vec3 w = wi / m;  // no overflow in the length
    const float cos_theta = std::clamp(w.y / glm::length(w), -1.0f, 1.0f);
    // + 0: -(+0) is -0, and atan2(0, -0) = pi; the poles get u = 0.5
    const float u = 0.5f + std::atan2(w.x + 0.0f, -w.z + 0.0f) / (2.0f * kPiF);
    return {std::clamp(u, 0.0f, 1.0f), std::clamp(std::acos(cos_theta) / kPiF, 0.0f, 1.0f)};
}

Texel texel_of(const EnvironmentMap& map, const glm::vec3& wi) {
    const glm::vec2 ut = u_and_polar(wi);
    return {std::min(map.width - 1, static_cast<int>(ut.x * static_cast<float>(map.width))),
            std::min(map.height - 1, static_cast<int>(ut.y * static_cast<float>(map.height)))};
}

std::size_t index_of(const EnvironmentMap& map, Texel t) {
    return static_cast<std::size_t>(t.y) * static_cast<std::size_t>(map.width) +
           static_cast<std::size_t>(t.x);
}

// The direction at u, cos(theta).
glm::vec3 direction_at(float u, float cos_theta) {
    const float phi = 2.0f * kPiF * (u - 0.5f);
    const float sin_theta = std::sqrt(std::max(0.0f, 1.0f - cos_theta * cos_theta));
    return {sin_theta * std::sin(phi), cos_theta, -sin_theta * std::cos(phi)};
}

}  // namespace

glm::vec2 environment_uv(const glm::vec3& wi) {
    const glm::vec2 ut = u_and_polar(wi);
    return {ut.x, 1.0f - ut.y};
}

glm::vec3 environment_direction(glm::vec2 uv) {
    return direction_at(uv.x, std::cos(kPiF * (1.0f - uv.y)));
}

tl::expected<EnvironmentMap, std::string> make_environment_map(const ImageTexture& image,
                                                               float scale) {
    const auto fail = [&](const std::string& what) {
        return tl::unexpected(fmt::format("{}: {}", image.path, what));
    };
    if (!(scale >= 0.0f) || !std::isfinite(scale))
        return fail(
            fmt::format("an environment map's scale must be finite and >= 0, not {}", scale));
    if (image.width <= 0 || image.height <= 0 || (image.channels != 1 && image.channels != 3) ||
        image.texels.size() != image::pixel_count(image.width, image.height) *
                                   static_cast<std::size_t>(image.channels))
        return fail(fmt::format("not a valid texture ({}x{}, {} channels, {} values)", image.width,
                                image.height, image.channels, image.texels.size()));

    EnvironmentMap map;
    map.path = image.path;
    map.width = image.width;
    map.height = image.height;
    map.scale = scale;
    const std::size_t pixels = image::pixel_count(image.width, image.height);
    map.radiance.resize(pixels);
    for (std::size_t i = 0; i < pixels; ++i) {
        glm::vec3 texel =
            image.channels == 1
                ? glm::vec3(image.texels[i])
                : glm::vec3(image.texels[3 * i], image.texels[3 * i + 1], image.texels[3 * i + 2]);
        texel = glm::max(texel, glm::vec3(0.0f)) * scale;  // a NaN stays, and fails below
        for (int c = 0; c < 3; ++c)
            if (!(texel[c] <= static_cast<float>(config::kMaxEmission)))
                return fail(fmt::format("texel ({}, {}) times the scale is {}: radiance beyond {}",
                                        i % static_cast<std::size_t>(map.width),
                                        i / static_cast<std::size_t>(map.width), texel[c],
                                        config::kMaxEmission));
        map.radiance[i] = texel;
    }

    // rows of equal theta; solid angle (2 pi / width) (cos top - cos bottom), in double
    map.cos_theta.resize(static_cast<std::size_t>(map.height) + 1);
    map.texel_solid_angle.resize(static_cast<std::size_t>(map.height));
    std::vector<double> band(static_cast<std::size_t>(map.height));  // cos top - cos bottom
    for (int y = 0; y <= map.height; ++y)
        map.cos_theta[static_cast<std::size_t>(y)] = static_cast<float>(
            y == map.height ? -1.0 : std::cos(kPi * y / static_cast<double>(map.height)));
    for (int y = 0; y < map.height; ++y) {
        const double top = std::cos(kPi * y / static_cast<double>(map.height));
        const double bottom =
            y + 1 == map.height ? -1.0 : std::cos(kPi * (y + 1) / static_cast<double>(map.height));
        band[static_cast<std::size_t>(y)] = top - bottom;
        map.texel_solid_angle[static_cast<std::size_t>(y)] =
            static_cast<float>(2.0 * kPi / map.width * (top - bottom));
    }

    // luminance times solid angle (the constant 2 pi / width left out)
    std::vector<float> weights(pixels);
    for (std::size_t i = 0; i < pixels; ++i)
        weights[i] = static_cast<float>(static_cast<double>(image::luminance(map.radiance[i])) *
                                        band[i / static_cast<std::size_t>(map.width)]);
    map.distribution = sampling::make_distribution_2d(weights, static_cast<std::size_t>(map.width),
                                                      static_cast<std::size_t>(map.height));
    if (map.distribution.total == 0.0) {  // black: uniform over the sphere
        for (std::size_t i = 0; i < pixels; ++i)
            weights[i] = static_cast<float>(band[i / static_cast<std::size_t>(map.width)]);
        map.distribution = sampling::make_distribution_2d(
            weights, static_cast<std::size_t>(map.width), static_cast<std::size_t>(map.height));
    }
    return map;
}

EnvironmentSample sample_environment(const EnvironmentMap& map, float u0, float u1) {
    const sampling::DiscreteSample2D s = sampling::sample_discrete(map.distribution, u0, u1);
    const Texel texel{static_cast<int>(s.x), static_cast<int>(s.y)};
    const float top = map.cos_theta[s.y], bottom = map.cos_theta[s.y + 1];
    EnvironmentSample out;
    // uniform in solid angle within the texel: phi and cos(theta) uniform. Where rounding puts
    // the direction across the texel's edge (environment_pdf would find the neighbour), the
    // point moves inward, so that the pdf returned is environment_pdf(wi) exactly.
    for (int attempt = 0; attempt < 3; ++attempt) {
        glm::vec2 r = s.remapped;
        if (attempt == 1) r = glm::clamp(r, glm::vec2(1e-3f), glm::vec2(1.0f - 1e-3f));
        if (attempt == 2) r = glm::vec2(0.5f);
        const float u = (static_cast<float>(s.x) + r.x) / static_cast<float>(map.width);
        out.wi = direction_at(u, top + r.y * (bottom - top));
        const Texel found = texel_of(map, out.wi);
        if (found.x == texel.x && found.y == texel.y) break;
    }
    out.radiance = map.radiance[index_of(map, texel)];
    out.pdf = s.pmf / map.texel_solid_angle[s.y];
    return out;
}

float environment_pdf(const EnvironmentMap& map, const glm::vec3& wi) {
    const Texel t = texel_of(map, wi);
    return sampling::pmf(map.distribution, static_cast<std::size_t>(t.x),
                         static_cast<std::size_t>(t.y)) /
           map.texel_solid_angle[static_cast<std::size_t>(t.y)];
}

glm::vec3 eval_environment(const EnvironmentMap& map, const glm::vec3& wi) {
    return map.radiance[index_of(map, texel_of(map, wi))];
}

}  // namespace lensbake::render
