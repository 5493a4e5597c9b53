#include "render/frame/adaptive.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include <fmt/format.h>

#include "common/image/heatmap.h"
#include "common/image/image_io.h"

namespace lensbake::render {

namespace {

// The unbiased sample variance of the mean, s^2 / n, from a sum and a sum of squares of n
// samples; rounding can take a constant pixel's a hair below 0.
double variance_of_mean(double sum, double sum_sq, double n) {
    const double m = sum / n;
    return std::max(0.0, (sum_sq - n * m * m) / (n - 1.0)) / n;
}

// One quantity's relative error: its displayed standard error over its displayed brightness
// (the square root of it below 1). |m|: the spectral film's out-of-gamut samples can take a
// channel's mean below 0, and its noise is then judged by the magnitude it shows in the EXR.
double relative_error(double mean, double var_of_mean, double k) {
    const double m = k * std::abs(mean);
    const double brightness = m >= 1.0 ? m : std::sqrt(m);
    return k * std::sqrt(var_of_mean) / (1e-4 + brightness);
}

}  // namespace

double variance_of_mean(const PixelSums& p) {
    if (p.samples < 2) return 0.0;
    return variance_of_mean(luminance_d(p.sum), p.sum_y2, p.samples);
}

glm::dvec3 channel_variance_of_mean(const PixelSums& p) {
    if (p.samples < 2) return glm::dvec3(0.0);
    const double n = p.samples;
    return {variance_of_mean(p.sum.x, p.sum_c2.x, n), variance_of_mean(p.sum.y, p.sum_c2.y, n),
            variance_of_mean(p.sum.z, p.sum_c2.z, n)};
}

glm::dvec3 channel_relative_errors(const PixelSums& p, double exposure_scale) {
    if (p.samples < 2) return glm::dvec3(std::numeric_limits<double>::infinity());
    const glm::dvec3 mean = p.sum / static_cast<double>(p.samples);
    const glm::dvec3 var = channel_variance_of_mean(p);
    return {relative_error(mean.x, var.x, exposure_scale),
            relative_error(mean.y, var.y, exposure_scale),
            relative_error(mean.z, var.z, exposure_scale)};
}

double relative_error(const PixelSums& p, double exposure_scale) {
    const glm::dvec3 e = channel_relative_errors(p, exposure_scale);
    return std::max({e.x, e.y, e.z});
}

double luminance_relative_error(const PixelSums& p, double exposure_scale) {
    if (p.samples < 2) return std::numeric_limits<double>::infinity();
    return relative_error(luminance_d(p.sum) / p.samples, variance_of_mean(p), exposure_scale);
}

std::vector<cache::SampleRange> sampling_passes(int max_spp, bool adaptive) {
    const auto spp = static_cast<std::uint32_t>(std::max(max_spp, 0));
    if (!adaptive)
        return spp > 0 ? std::vector<cache::SampleRange>{{0, spp}}
                       : std::vector<cache::SampleRange>{};
    return cache::sample_passes(spp);
}

std::vector<std::uint8_t> dilate(const std::vector<std::uint8_t>& mask, int width, int height,
                                 int radius) {
    if (radius <= 0) return mask;
    const auto at = [width](int x, int y) {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
               static_cast<std::size_t>(x);
    };
    std::vector<std::uint8_t> rows(mask.size(), 0), out(mask.size(), 0);
    // a set pixel marks [x - r, x + r] in its row, then each marked pixel [y - r, y + r]
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            if (mask[at(x, y)])
                for (int i = std::max(0, x - radius); i <= std::min(width - 1, x + radius); ++i)
                    rows[at(i, y)] = 1;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x)
            if (rows[at(x, y)])
                for (int j = std::max(0, y - radius); j <= std::min(height - 1, y + radius); ++j)
                    out[at(x, j)] = 1;
    return out;
}

namespace {

// Rebuilds the list of tiles that hold a live pixel.
void collect_live_tiles(AdaptiveState& s) {
    const int tile_size = s.tile_size;
    s.live_tiles.clear();
    for (int ty = 0; ty < s.tiles_y; ++ty)
        for (int tx = 0; tx < s.tiles_x; ++tx) {
            const int x0 = tx * tile_size, y0 = ty * tile_size;
            const int x1 = std::min(s.width, x0 + tile_size);
            const int y1 = std::min(s.height, y0 + tile_size);
            bool any = false;
            for (int y = y0; y < y1 && !any; ++y)
                for (int x = x0; x < x1 && !any; ++x)
                    any = s.live[static_cast<std::size_t>(y) * s.width + x] != 0;
            if (any) s.live_tiles.push_back(ty * s.tiles_x + tx);
        }
}

bool converged(const AdaptiveState& s, const PixelSums& p) {
    return p.samples >= static_cast<std::uint32_t>(s.options.min_spp) &&
           relative_error(p, s.exposure_scale) < s.options.target_error;
}

}  // namespace

AdaptiveState make_adaptive_state(int width, int height, int max_spp, int tile_size,
                                  const AdaptiveOptions& options, double exposure_stops) {
    AdaptiveState s;
    s.width = width;
    s.height = height;
    s.max_spp = max_spp;
    s.tile_size = tile_size;
    s.tiles_x = (width + tile_size - 1) / tile_size;
    s.tiles_y = (height + tile_size - 1) / tile_size;
    s.options = options;
    s.exposure_scale = std::exp2(exposure_stops);
    s.passes = sampling_passes(max_spp, options.enabled);
    const std::size_t n = image::pixel_count(width, height);
    s.pixels.assign(n, PixelSums{});
    s.live.assign(n, s.passes.empty() ? 0 : 1);
    collect_live_tiles(s);
    return s;
}

std::vector<int> centre_out_order(const AdaptiveState& s) {
    std::vector<std::pair<double, int>> by_radius;
    by_radius.reserve(s.live_tiles.size());
    for (int tile : s.live_tiles) {
        const int tx = tile % s.tiles_x, ty = tile / s.tiles_x;
        const double cx = std::min(s.width, (tx + 1) * s.tile_size) + tx * s.tile_size;
        const double cy = std::min(s.height, (ty + 1) * s.tile_size) + ty * s.tile_size;
        // twice the tile centre's offset from the image centre
        by_radius.emplace_back(std::hypot(cx - s.width, cy - s.height), tile);
    }
    std::sort(by_radius.begin(), by_radius.end());
    std::vector<int> order;
    order.reserve(by_radius.size());
    for (const auto& [r, tile] : by_radius) order.push_back(tile);
    return order;
}

void end_pass(AdaptiveState& s) {
    ++s.next_pass;
    if (s.next_pass >= s.passes.size()) {
        std::fill(s.live.begin(), s.live.end(), std::uint8_t{0});
        s.live_tiles.clear();
        return;
    }
    // every pixel, from its sums only: those that stopped earlier keep their estimate
    std::vector<std::uint8_t> unconverged(s.pixels.size(), 0);
    const auto max_spp = static_cast<std::uint32_t>(s.max_spp);
    for (std::size_t i = 0; i < s.pixels.size(); ++i)
        unconverged[i] = s.pixels[i].samples < max_spp && !converged(s, s.pixels[i]) ? 1 : 0;
    s.live = dilate(unconverged, s.width, s.height, s.options.neighbourhood_radius);
    for (std::size_t i = 0; i < s.pixels.size(); ++i)
        if (s.pixels[i].samples >= max_spp) s.live[i] = 0;
    collect_live_tiles(s);
}

image::Image mean_image(const AdaptiveState& s) {
    image::Image im = image::make_image(s.width, s.height);
    for (std::size_t i = 0; i < s.pixels.size(); ++i) {
        const PixelSums& p = s.pixels[i];
        if (p.samples > 0) im.pixels[i] = glm::vec3(p.sum / static_cast<double>(p.samples));
    }
    return im;
}

SamplingAovs sampling_aovs(const AdaptiveState& s) {
    SamplingAovs a;
    a.samples = image::make_scalar_image(s.width, s.height);
    a.relative_error = image::make_scalar_image(s.width, s.height);
    a.variance_of_mean = image::make_scalar_image(s.width, s.height);
    for (std::size_t i = 0; i < s.pixels.size(); ++i) {
        const PixelSums& p = s.pixels[i];
        a.samples.values[i] = static_cast<float>(p.samples);
        a.relative_error.values[i] = static_cast<float>(relative_error(p, s.exposure_scale));
        a.variance_of_mean.values[i] = static_cast<float>(variance_of_mean(p));
    }
    return a;
}

SamplingSummary sampling_summary(const AdaptiveState& s) {
    SamplingSummary sum;
    std::uint64_t done = 0;
    for (const PixelSums& p : s.pixels) {
        sum.samples += p.samples;
        if (s.options.enabled && converged(s, p)) ++done;
    }
    if (!s.pixels.empty()) {
        sum.mean_spp = static_cast<double>(sum.samples) / static_cast<double>(s.pixels.size());
        sum.converged_fraction = static_cast<double>(done) / static_cast<double>(s.pixels.size());
    }
    return sum;
}

AovPaths aov_paths(const std::string& image_path) {
    const std::filesystem::path p(image_path);
    const std::filesystem::path base = p.parent_path() / p.stem();
    const std::string b = base.string();
    return {b + ".spp.png", b + ".spp.exr", b + ".error.png", b + ".error.exr"};
}

AovScales aov_scales(int max_spp, double target_error) {
    AovScales s;
    const auto first = static_cast<int>(cache::kFirstPassSamples);
    s.spp_max = static_cast<float>(std::max(max_spp, 1));
    s.spp_min = static_cast<float>(std::max(1, std::min(first, max_spp)));
    const double t = target_error > 0.0 ? target_error : 0.01;
    s.error_min = static_cast<float>(t / 10.0);
    s.error_max = static_cast<float>(t * 10.0);
    return s;
}

tl::expected<AovPaths, std::string> write_sampling_aovs(const std::string& image_path,
                                                        const SamplingAovs& aovs,
                                                        const AovScales& scales) {
    const AovPaths paths = aov_paths(image_path);
    image::HeatmapOptions spp_map{true, scales.spp_min, scales.spp_max};
    image::HeatmapOptions error_map{true, scales.error_min, scales.error_max};
    auto spp_png = image::heatmap(aovs.samples, spp_map);
    if (!spp_png) return tl::unexpected(spp_png.error());
    auto error_png = image::heatmap(aovs.relative_error, error_map);
    if (!error_png) return tl::unexpected(error_png.error());
    const std::pair<const std::string*, const image::Image*> files[] = {
        {&paths.spp_png, &*spp_png},
        {&paths.error_png, &*error_png},
    };
    for (const auto& [path, im] : files)
        if (auto w = image::write_image(*path, *im); !w) return tl::unexpected(w.error());
    if (auto w = image::write_image(paths.spp_exr, image::to_rgb(aovs.samples)); !w)
        return tl::unexpected(w.error());
    if (auto w = image::write_image(paths.error_exr, image::to_rgb(aovs.relative_error)); !w)
        return tl::unexpected(w.error());
    return paths;
}

}  // namespace lensbake::render
