#pragma once
// Piecewise-constant distributions: pick an index in proportion to non-negative weights (light
// selection, a texel of an environment map), or a point of [0, 1) / [0, 1)^2 with a density
// constant over each bin (pbrt's Distribution1D / 2D, PBR 3rd ed. 13.3).
//
// | type             | built from                     | sampling                               |
// |------------------|--------------------------------|----------------------------------------|
// | `Distribution1D` | n weights                      | index i with probability w_i / sum w   |
// | `Distribution2D` | width x height weights,        | row y by its sum (the marginal), then  |
// |                  | row-major                      | x within the row (the conditional)     |
//
// Rules every function keeps:
// - Only the cumulative table is stored (float, accumulated in double); the probability of a
//   bin is the difference of its two table entries, so what sampling picks and what pmf()
//   reports are the same numbers.
// - A bin of weight 0 is never sampled, for any u in [0, 1] (u = 1 and NaN are clamped into
//   [0, 1)), and its pmf is 0. Negative, NaN and infinite weights count as 0.
// - All weights 0 (or none positive): sampled uniformly, and `total` is 0 so that the caller
//   can tell (a 2D row of zeros inside a non-zero table is uniform too, but never chosen).
// - `remapped` returns where u fell inside the chosen bin, uniform in [0, 1): the same random
//   number serves the next decision (the offset within the bin, a texel's position).
// A distribution must have at least one bin (asserted).

#include <cstddef>
#include <span>
#include <vector>

#include <glm/vec2.hpp>

namespace lensbake::sampling {

struct Distribution1D {
    std::vector<float> cdf;  // n + 1 entries: 0 = cdf[0] <= cdf[1] <= ... <= cdf[n] = 1
    double total = 0.0;      // the sum of the weights that counted (0: sampled uniformly)
    std::size_t size() const { return cdf.empty() ? 0 : cdf.size() - 1; }
};

Distribution1D make_distribution_1d(std::span<const float> weights);

struct DiscreteSample {
    std::size_t index = 0;
    float pmf = 0.0f;       // probability of `index`, > 0
    float remapped = 0.0f;  // u's position within the bin, in [0, 1)
};

DiscreteSample sample_discrete(const Distribution1D& d, float u);

// Probability of bin `index` (0 past the end).
float pmf(const Distribution1D& d, std::size_t index);

struct ContinuousSample {
    float x = 0.0f;    // in [0, 1): bin index + remapped, over n
    float pdf = 0.0f;  // density with respect to x: pmf * n
    std::size_t index = 0;
};

ContinuousSample sample_continuous(const Distribution1D& d, float u);

// Density at x (bins of width 1/n over [0, 1)); 0 outside [0, 1) and for NaN.
float pdf_continuous(const Distribution1D& d, float x);

struct Distribution2D {
    std::size_t width = 0, height = 0;
    std::vector<float> conditional_cdf;  // height rows of width + 1 entries, each as a 1D cdf
    Distribution1D marginal;             // over the rows, weighted by their sums
    double total = 0.0;                  // the sum of all weights that counted
};

// weights: row-major, width * height of them (asserted), width, height > 0.
Distribution2D make_distribution_2d(std::span<const float> weights, std::size_t width,
                                    std::size_t height);

struct DiscreteSample2D {
    std::size_t x = 0, y = 0;
    float pmf = 0.0f;          // probability of the cell (x, y), > 0
    glm::vec2 remapped{0.0f};  // (u0, u1) within the cell, each in [0, 1)
};

// u0 chooses the column within the row that u1 chooses.
DiscreteSample2D sample_discrete(const Distribution2D& d, float u0, float u1);

// Probability of the cell (x, y) (0 outside the table).
float pmf(const Distribution2D& d, std::size_t x, std::size_t y);

struct ContinuousSample2D {
    glm::vec2 p{0.0f};  // in [0, 1)^2: ((x + remapped.x) / width, (y + remapped.y) / height)
    float pdf = 0.0f;   // density with respect to area on the unit square: pmf * width * height
    std::size_t x = 0, y = 0;
};

ContinuousSample2D sample_continuous(const Distribution2D& d, float u0, float u1);

// Density at p (0 outside [0, 1)^2 and for NaN).
float pdf_continuous(const Distribution2D& d, glm::vec2 p);

}  // namespace lensbake::sampling
