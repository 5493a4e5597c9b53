#include "common/image/heatmap.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <fmt/format.h>

#include "common/image/srgb.h"

namespace lensbake::image {
namespace {

// matplotlib's _viridis_data at indices 0, 32, 64, 96, 128, 160, 192, 224, 255
// (#440154 #472d7b #3b528b #2c728e #21918c #28ae80 #5ec962 #addc30 #fde725).
constexpr std::array<glm::vec3, 9> kViridis = {{
    {0.267004f, 0.004874f, 0.329415f},
    {0.278826f, 0.175490f, 0.483397f},
    {0.229739f, 0.322361f, 0.545706f},
    {0.172719f, 0.448791f, 0.557885f},
    {0.127568f, 0.566949f, 0.550556f},
    {0.157851f, 0.683765f, 0.501686f},
    {0.369214f, 0.788888f, 0.382914f},
    {0.678489f, 0.863742f, 0.189503f},
    {0.993248f, 0.906157f, 0.143936f},
}};

}  // namespace

glm::vec3 viridis_srgb(float t) {
    if (!(t > 0.0f)) return kViridis.front();  // also NaN
    if (t >= 1.0f) return kViridis.back();
    const float s = t * static_cast<float>(kViridis.size() - 1);
    const std::size_t i = std::min(static_cast<std::size_t>(s), kViridis.size() - 2);
    const float f = s - static_cast<float>(i);
    return kViridis[i] + f * (kViridis[i + 1] - kViridis[i]);
}

tl::expected<Image, std::string> heatmap(const ScalarImage& values, const HeatmapOptions& options) {
    if (!is_valid(values))
        return tl::unexpected(fmt::format("heatmap: invalid scalar image ({}x{} with {} values)",
                                          values.width, values.height, values.values.size()));

    // the mapped coordinate: the value itself, or its log10 (undefined for v <= 0)
    const bool log = options.log_scale;
    auto usable = [log](float v) { return std::isfinite(v) && (!log || v > 0.0f); };

    float lo = options.min_value;
    float hi = options.max_value;
    if (std::isnan(lo) || std::isnan(hi)) {
        float data_lo = std::numeric_limits<float>::infinity();
        float data_hi = -std::numeric_limits<float>::infinity();
        for (float v : values.values)
            if (usable(v)) {
                data_lo = std::min(data_lo, v);
                data_hi = std::max(data_hi, v);
            }
        if (data_lo > data_hi) data_lo = data_hi = 1.0f;  // nothing usable: any range will do
        if (std::isnan(lo)) lo = data_lo;
        if (std::isnan(hi)) hi = data_hi;
    }
    if (!(lo <= hi))
        return tl::unexpected(fmt::format("heatmap: min_value {} > max_value {}", lo, hi));
    if (log && !(lo > 0.0f))
        return tl::unexpected(fmt::format("heatmap: log scale needs min_value > 0 (got {})", lo));

    const double lo_m = log ? std::log10(double{lo}) : double{lo};
    const double hi_m = log ? std::log10(double{hi}) : double{hi};
    const double span = hi_m - lo_m;

    Image out{values.width, values.height, {}};
    out.pixels.reserve(values.values.size());
    for (float v : values.values) {
        if (std::isnan(v)) {
            out.pixels.emplace_back(0.0f);
            continue;
        }
        double t = 0.0;
        if (log && v <= 0.0f) {
            t = 0.0;
        } else if (span > 0.0) {
            const double m = log ? std::log10(double{v}) : double{v};
            t = std::clamp((m - lo_m) / span, 0.0, 1.0);  // +-inf clamp to the ends
        }
        const glm::vec3 srgb = viridis_srgb(static_cast<float>(t));
        out.pixels.emplace_back(srgb_to_linear(srgb.r), srgb_to_linear(srgb.g),
                                srgb_to_linear(srgb.b));
    }
    return out;
}

}  // namespace lensbake::image
