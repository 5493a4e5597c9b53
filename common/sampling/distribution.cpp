#include "common/sampling/distribution.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace lensbake::sampling {

namespace {

constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;  // the largest float below 1

bool counts(float w) {
    return w > 0.0f && std::isfinite(w);
}

// u clamped into [0, 1); NaN -> 0.
float clamp_unit(float u) {
    return u >= 0.0f ? std::min(u, kOneMinusEpsilon) : 0.0f;
}

// Fills cdf (n + 1 entries) from n weights; returns the sum of those that count.
double fill_cdf(std::span<const float> weights, float* cdf) {
    const std::size_t n = weights.size();
    double total = 0.0;
    for (float w : weights)
        if (counts(w)) total += static_cast<double>(w);
    cdf[0] = 0.0f;
    if (total > 0.0) {
        // the same sum again, divided: equal entries around a zero weight, exactly
        double sum = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            if (counts(weights[i])) sum += static_cast<double>(weights[i]);
            cdf[i + 1] = static_cast<float>(sum / total);
        }
    } else {
        for (std::size_t i = 0; i < n; ++i)
            cdf[i + 1] = static_cast<float>(static_cast<double>(i + 1) / static_cast<double>(n));
    }
    cdf[n] = 1.0f;
    return total;
}

DiscreteSample sample_cdf(std::span<const float> cdf, float u) {
    assert(cdf.size() >= 2);
    u = clamp_unit(u);
    // the first entry above u (one exists: cdf.back() = 1 > u); the bin before it holds u and
    // has a positive width, so a bin of weight 0 (two equal entries) is never chosen
    const auto above = std::upper_bound(cdf.begin() + 1, cdf.end(), u);
    const std::size_t i = static_cast<std::size_t>(above - cdf.begin()) - 1;
    DiscreteSample s;
    s.index = i;
    s.pmf = cdf[i + 1] - cdf[i];
    s.remapped = std::clamp((u - cdf[i]) / s.pmf, 0.0f, kOneMinusEpsilon);
    return s;
}

float pmf_cdf(std::span<const float> cdf, std::size_t i) {
    return i + 1 < cdf.size() ? cdf[i + 1] - cdf[i] : 0.0f;
}

// The bin of x in [0, 1) among n (n for anything else, NaN included).
std::size_t bin_of(float x, std::size_t n) {
    if (!(x >= 0.0f && x < 1.0f)) return n;
    return std::min(n - 1, static_cast<std::size_t>(x * static_cast<float>(n)));
}

// (i + remapped) / n, nudged by an ulp where rounding carried it into a neighbouring bin, so
// that pdf_continuous(x) finds bin i again.
float point_in_bin(std::size_t i, float remapped, std::size_t n) {
    const float nf = static_cast<float>(n);
    float x = std::min((static_cast<float>(i) + remapped) / nf, kOneMinusEpsilon);
    while (bin_of(x, n) > i) x = std::nextafter(x, 0.0f);
    while (bin_of(x, n) < i) x = std::nextafter(x, 1.0f);
    return x;
}

std::span<const float> row_cdf(const Distribution2D& d, std::size_t y) {
    return std::span<const float>(d.conditional_cdf).subspan(y * (d.width + 1), d.width + 1);
}

}  // namespace

Distribution1D make_distribution_1d(std::span<const float> weights) {
    assert(!weights.empty());
    Distribution1D d;
    d.cdf.resize(weights.size() + 1);
    d.total = fill_cdf(weights, d.cdf.data());
    return d;
}

DiscreteSample sample_discrete(const Distribution1D& d, float u) {
    return sample_cdf(d.cdf, u);
}

float pmf(const Distribution1D& d, std::size_t index) {
    return pmf_cdf(d.cdf, index);
}

ContinuousSample sample_continuous(const Distribution1D& d, float u) {
    const DiscreteSample s = sample_discrete(d, u);
    const float n = static_cast<float>(d.size());
    ContinuousSample c;
    c.index = s.index;
    c.x = point_in_bin(s.index, s.remapped, d.size());
    c.pdf = s.pmf * n;
    return c;
}

float pdf_continuous(const Distribution1D& d, float x) {
    const std::size_t n = d.size();
    return pmf(d, bin_of(x, n)) * static_cast<float>(n);
}

Distribution2D make_distribution_2d(std::span<const float> weights, std::size_t width,
                                    std::size_t height) {
    assert(width > 0 && height > 0 && weights.size() == width * height);
    Distribution2D d;
    d.width = width;
    d.height = height;
    d.conditional_cdf.resize((width + 1) * height);
    std::vector<float> row_sums(height);
    for (std::size_t y = 0; y < height; ++y) {
        const double sum =
            fill_cdf(weights.subspan(y * width, width), d.conditional_cdf.data() + y * (width + 1));
        row_sums[y] = static_cast<float>(sum);
        d.total += sum;
    }
    d.marginal = make_distribution_1d(row_sums);
    return d;
}

DiscreteSample2D sample_discrete(const Distribution2D& d, float u0, float u1) {
    const DiscreteSample row = sample_discrete(d.marginal, u1);
    const DiscreteSample column = sample_cdf(row_cdf(d, row.index), u0);
    DiscreteSample2D s;
    s.x = column.index;
    s.y = row.index;
    s.pmf = row.pmf * column.pmf;
    s.remapped = glm::vec2(column.remapped, row.remapped);
    return s;
}

float pmf(const Distribution2D& d, std::size_t x, std::size_t y) {
    if (x >= d.width || y >= d.height) return 0.0f;
    return pmf(d.marginal, y) * pmf_cdf(row_cdf(d, y), x);
}

ContinuousSample2D sample_continuous(const Distribution2D& d, float u0, float u1) {
    const DiscreteSample2D s = sample_discrete(d, u0, u1);
    const float w = static_cast<float>(d.width), h = static_cast<float>(d.height);
    ContinuousSample2D c;
    c.x = s.x;
    c.y = s.y;
    c.p = glm::vec2(point_in_bin(s.x, s.remapped.x, d.width),
                    point_in_bin(s.y, s.remapped.y, d.height));
    c.pdf = s.pmf * w * h;
    return c;
}

float pdf_continuous(const Distribution2D& d, glm::vec2 p) {
    return pmf(d, bin_of(p.x, d.width), bin_of(p.y, d.height)) * static_cast<float>(d.width) *
           static_cast<float>(d.height);
}

}  // namespace lensbake::sampling
