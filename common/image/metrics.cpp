#include "common/image/metrics.h"

#include <cmath>

#include <fmt/format.h>

namespace lensbake::image {
namespace {

tl::expected<void, std::string> check_pair(const char* metric, const Image& a, const Image& b) {
    if (!is_valid(a) || !is_valid(b))
        return tl::unexpected(
            fmt::format("{}: invalid image (size does not match pixel count, "
                        "or empty)",
                        metric));
    if (a.width != b.width || a.height != b.height)
        return tl::unexpected(fmt::format("{}: image sizes differ ({}x{} vs {}x{})", metric,
                                          a.width, a.height, b.width, b.height));
    return {};
}

}  // namespace

tl::expected<double, std::string> mse(const Image& a, const Image& b) {
    if (auto ok = check_pair("mse", a, b); !ok) return tl::unexpected(ok.error());
    double sum = 0.0;
    for (std::size_t i = 0; i < a.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const double d = double{a.pixels[i][c]} - double{b.pixels[i][c]};
            sum += d * d;
        }
    return sum / (3.0 * static_cast<double>(a.pixels.size()));
}

tl::expected<double, std::string> rmse(const Image& a, const Image& b) {
    return mse(a, b).map([](double m) { return std::sqrt(m); });
}

tl::expected<double, std::string> relmse(const Image& test, const Image& reference, double eps) {
    if (auto ok = check_pair("relmse", test, reference); !ok) return tl::unexpected(ok.error());
    if (!(eps > 0.0)) return tl::unexpected(fmt::format("relmse: eps must be > 0 (got {})", eps));
    double sum = 0.0;
    for (std::size_t i = 0; i < test.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c) {
            const double ref = reference.pixels[i][c];
            const double d = double{test.pixels[i][c]} - ref;
            sum += d * d / (ref * ref + eps);
        }
    return sum / (3.0 * static_cast<double>(test.pixels.size()));
}

tl::expected<glm::dvec3, std::string> region_mean(const Image& image, const Rect& region) {
    if (!is_valid(image)) return tl::unexpected(std::string("region_mean: invalid image"));
    // compare in 64 bits so that x + width cannot overflow
    const long long x1 = static_cast<long long>(region.x) + region.width;
    const long long y1 = static_cast<long long>(region.y) + region.height;
    if (region.width <= 0 || region.height <= 0 || region.x < 0 || region.y < 0 ||
        x1 > image.width || y1 > image.height)
        return tl::unexpected(fmt::format(
            "region_mean: rectangle x={} y={} {}x{} is empty or not inside the {}x{} image",
            region.x, region.y, region.width, region.height, image.width, image.height));
    glm::dvec3 sum(0.0);
    for (int y = region.y; y < region.y + region.height; ++y)
        for (int x = region.x; x < region.x + region.width; ++x) sum += glm::dvec3(image.at(x, y));
    return sum / (static_cast<double>(region.width) * static_cast<double>(region.height));
}

tl::expected<glm::dvec3, std::string> mean(const Image& image) {
    return region_mean(image, Rect{0, 0, image.width, image.height});
}

ScalarImage luminance(const Image& image) {
    if (!is_valid(image)) return {};
    ScalarImage out{image.width, image.height, {}};
    out.values.reserve(image.pixels.size());
    for (const glm::vec3& p : image.pixels) out.values.push_back(luminance(p));
    return out;
}

}  // namespace lensbake::image
