// Piecewise-constant distributions (common/sampling/distribution.h): probabilities in
// proportion to the weights, bins of weight 0 never sampled for any u, uniform when all weights
// are 0, sampled densities equal to the densities looked up, histograms that match.
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <catch2/catch.hpp>

#include "common/sampling/distribution.h"

using namespace lensbake::sampling;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// u values that stress the ends: 0, the largest float below 1, 1, outside [0, 1], NaN.
const std::vector<float> kEdgeUs = {0.0f,   1e-30f, 0x1.fffffep-1f, 1.0f, 1.5f,
                                    -0.25f, -0.0f,  kNaN,           kInf, -kInf};

// Pearson's chi-square of observed counts against expected probabilities (over bins with
// p > 0); counts in bins of p = 0 are returned in `impossible`.
double chi_square(const std::vector<std::uint64_t>& counts, const std::vector<double>& p,
                  std::uint64_t n, std::uint64_t& impossible, int& dof) {
    double chi2 = 0.0;
    impossible = 0;
    dof = -1;
    for (std::size_t i = 0; i < counts.size(); ++i) {
        if (p[i] == 0.0) {
            impossible += counts[i];
            continue;
        }
        const double e = p[i] * static_cast<double>(n);
        chi2 += (static_cast<double>(counts[i]) - e) * (static_cast<double>(counts[i]) - e) / e;
        ++dof;
    }
    return chi2;
}

}  // namespace

TEST_CASE("distribution 1D: probabilities are the weights over their sum", "[sampling]") {
    const std::vector<float> w = {1.0f, 0.0f, 3.0f, 0.0f, 0.0f, 4.0f, 0.0f};
    const Distribution1D d = make_distribution_1d(w);
    REQUIRE(d.size() == w.size());
    CHECK(d.total == 8.0);
    for (std::size_t i = 0; i < w.size(); ++i) CHECK(pmf(d, i) == Approx(w[i] / 8.0f));
    CHECK(pmf(d, w.size()) == 0.0f);
    CHECK(pdf_continuous(d, 0.3f) == Approx(3.0f / 8.0f * 7.0f));  // bin 2 of 7
    CHECK(pdf_continuous(d, 1.0f) == 0.0f);
    CHECK(pdf_continuous(d, -0.1f) == 0.0f);
    CHECK(pdf_continuous(d, kNaN) == 0.0f);
}

TEST_CASE("distribution 1D: a bin of weight 0 is never sampled, for any u", "[sampling]") {
    // zeros first, between and last: the edges of the table
    const std::vector<float> w = {0.0f, 0.0f, 2.0f, 0.0f, 1e-6f, 5.0f, 0.0f, 0.0f};
    const Distribution1D d = make_distribution_1d(w);
    std::vector<float> us = kEdgeUs;
    const int n = 200000;
    for (int k = 0; k <= n; ++k) us.push_back(static_cast<float>(k) / n);
    std::vector<double> share(w.size(), 0.0);
    for (float u : us) {
        CAPTURE(u);
        const DiscreteSample s = sample_discrete(d, u);
        REQUIRE(s.index < w.size());
        CHECK(w[s.index] > 0.0f);
        CHECK(s.pmf == pmf(d, s.index));
        CHECK(s.remapped >= 0.0f);
        CHECK(s.remapped < 1.0f);
        share[s.index] += 1.0 / static_cast<double>(us.size());
    }
    // evenly spread u: each bin gets its probability's share
    for (std::size_t i = 0; i < w.size(); ++i) CHECK(share[i] == Approx(pmf(d, i)).margin(1e-4));
}

TEST_CASE("distribution 1D: all weights 0, negative or not finite: uniform, total 0",
          "[sampling]") {
    const std::vector<float> w = {0.0f, -1.0f, kNaN, kInf, -kInf, 0.0f};
    const Distribution1D d = make_distribution_1d(w);
    CHECK(d.total == 0.0);
    for (std::size_t i = 0; i < w.size(); ++i) CHECK(pmf(d, i) == Approx(1.0f / 6.0f));
    for (float u : kEdgeUs) CHECK(sample_discrete(d, u).pmf > 0.0f);
    // one positive weight among bad ones: only it is sampled
    const Distribution1D one = make_distribution_1d(std::vector<float>{-1.0f, kNaN, 2.0f, kInf});
    CHECK(one.total == 2.0);
    for (float u : kEdgeUs) CHECK(sample_discrete(one, u).index == 2);
}

TEST_CASE("distribution 1D: the sampled density is the density looked up", "[sampling]") {
    // many bins of very different weights: rounding of (i + remapped) / n must not carry a
    // point into the neighbouring bin
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    std::vector<float> w(10007);
    for (std::size_t i = 0; i < w.size(); ++i)
        w[i] = i % 3 == 0 ? 0.0f : std::exp(20.0f * uniform(rng) - 10.0f);
    const Distribution1D d = make_distribution_1d(w);
    std::vector<float> us = kEdgeUs;
    for (int k = 0; k < 100000; ++k) us.push_back(uniform(rng));
    for (float u : us) {
        const ContinuousSample s = sample_continuous(d, u);
        REQUIRE(s.x >= 0.0f);
        REQUIRE(s.x < 1.0f);
        REQUIRE(s.pdf > 0.0f);
        REQUIRE(pdf_continuous(d, s.x) == s.pdf);
        REQUIRE(w[s.index] > 0.0f);
    }
}

TEST_CASE("distribution 2D: cells by their weight, zero rows never chosen, histogram",
          "[sampling]") {
    const std::size_t width = 5, height = 4;
    const std::vector<float> w = {1, 2, 0, 4, 1,    //
                                  0, 0, 0, 0, 0,    // a black row
                                  0, 8, 0, 0, 0.5,  //
                                  3, 3, 3, 3, 3};
    const Distribution2D d = make_distribution_2d(w, width, height);
    double sum = 0.0;
    for (float v : w) sum += v;
    CHECK(d.total == sum);
    std::vector<double> p(w.size());
    double pmf_sum = 0.0;
    for (std::size_t y = 0; y < height; ++y)
        for (std::size_t x = 0; x < width; ++x) {
            p[y * width + x] = w[y * width + x] / sum;
            CHECK(pmf(d, x, y) == Approx(p[y * width + x]).margin(1e-7));
            pmf_sum += pmf(d, x, y);
        }
    CHECK(pmf_sum == Approx(1.0).epsilon(1e-6));
    CHECK(pmf(d, width, 0) == 0.0f);
    CHECK(pmf(d, 0, height) == 0.0f);

    // the density integrates to 1 over the unit square (midpoints of a grid finer than the cells)
    double integral = 0.0;
    const int g = 200;
    for (int j = 0; j < g; ++j)
        for (int i = 0; i < g; ++i)
            integral += pdf_continuous(d, glm::vec2((static_cast<float>(i) + 0.5f) / g,
                                                    (static_cast<float>(j) + 0.5f) / g)) /
                        (g * g);
    CHECK(integral == Approx(1.0).epsilon(1e-5));

    std::mt19937 rng(11);
    std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
    const std::uint64_t n = 200000;
    std::vector<std::uint64_t> counts(w.size(), 0);
    for (std::uint64_t k = 0; k < n; ++k) {
        const ContinuousSample2D s = sample_continuous(d, uniform(rng), uniform(rng));
        REQUIRE(s.pdf == pdf_continuous(d, s.p));
        REQUIRE(s.p.x < 1.0f);
        REQUIRE(s.p.y < 1.0f);
        ++counts[s.y * width + s.x];
    }
    std::uint64_t impossible = 0;
    int dof = 0;
    const double chi2 = chi_square(counts, p, n, impossible, dof);
    CHECK(impossible == 0);
    CHECK(dof == 10);
    CHECK(chi2 < 36.0);  // 10 degrees of freedom: P(chi2 > 36) ~ 1e-4
}

TEST_CASE("distribution 2D: an all-zero table is uniform over the cells", "[sampling]") {
    const std::vector<float> w(12, 0.0f);
    const Distribution2D d = make_distribution_2d(w, 4, 3);
    CHECK(d.total == 0.0);
    for (std::size_t y = 0; y < 3; ++y)
        for (std::size_t x = 0; x < 4; ++x) CHECK(pmf(d, x, y) == Approx(1.0 / 12.0));
    for (float u : kEdgeUs) {
        const DiscreteSample2D s = sample_discrete(d, u, u);
        CHECK(s.x < 4);
        CHECK(s.y < 3);
        CHECK(s.pmf == Approx(1.0 / 12.0));
    }
}
