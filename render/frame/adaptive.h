#pragma once
// Adaptive, variance-driven sampling (docs/adaptive-sampling.md): each pixel estimates the
// relative standard error of its mean in each colour channel and stops taking samples once that is
// below a target; unconverged pixels keep their neighbourhood alive so that noise islands (a bokeh
// disc whose first samples all missed the light) do not freeze early.
//
// Passes are global and are the lens cache's sample passes, [0,16), [16,64), [64,256),
// [256,1024) ... truncated at max_spp (cache::sample_passes): every live pixel takes the
// pass's samples, then -- with all pixels done -- convergence is decided from the accumulated
// sums only and the unconverged set is dilated over the whole image. The result does not
// depend on the thread count, sample s of a pixel is the same camera ray as in a uniform
// render, and a cached render reads only the chunks of the passes it uses.
//
// | option                 | type   | default | meaning                                        |
// |------------------------|--------|---------|------------------------------------------------|
// | `enabled`              | bool   | false   | off: one pass of max_spp samples (uniform)     |
// | `target_error`         | double | 0.01    | stop when the relative error is below it (0:   |
// |                        |        |         | never: a uniform render in passes)             |
// | `min_spp`              | int    | 64      | no pixel stops before this many samples        |
// | `neighbourhood_radius` | int    | 1       | an unconverged pixel keeps the (2r+1)^2 block  |
// |                        |        |         | around it alive (Chebyshev dilation)           |
//
// max_spp is the film's spp: it fixes the passes and the cache key, so a cache baked for
// spp = N serves adaptive renders with --max-spp N.
//
// The estimator, for a pixel with n samples c_i (weight * radiance, RGB), k = 2^exposure (the
// PNG's scale), per channel c of R, G, B with mean m_c = sum c_i / n:
//   s_c^2 = (sum c_i^2 - n m_c^2) / (n - 1)             sample variance of the channel
//   e_c   = k sqrt(s_c^2 / n) / (1e-4 + b_c),  b_c = k |m_c| if k |m_c| >= 1, else sqrt(k |m_c|)
//   e     = max(e_R, e_G, e_B)
// i.e. each channel's standard error of the mean relative to its own displayed brightness (to
// its square root in the dark, where the eye and sRGB are more sensitive than linear: the rule
// Cycles uses), and the pixel is as converged as its worst channel. Luminance alone weighs a
// channel's noise by its share of the luminance (R 0.2126, B 0.0722): a pixel of a saturated
// colour stopped while a channel was still far noisier, relative to its own value, than the
// target, and on a red scene the error stopped falling however tight the target (docs/
// adaptive-sampling.md). variance_of_mean (and SamplingAovs::variance_of_mean) stays the
// luminance's s_y^2 / n, y = luminance(c): the noise of the pixel's luminance, with which tests
// put error bars on luminance means; it no longer decides convergence.
// A pixel is converged when n >= min_spp and e < target_error; it is live in the next pass
// when some pixel within neighbourhood_radius of it is unconverged and it has fewer than
// max_spp samples (a pixel that stopped earlier is revived and catches up from its own n).

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "common/cache/format.h"
#include "common/image/image.h"

namespace lensbake::render {

struct AdaptiveOptions {
    bool enabled = false;
    double target_error = 0.01;
    int min_spp = 64;
    int neighbourhood_radius = 1;
};

// What a pixel has accumulated; samples are always [0, samples).
struct PixelSums {
    glm::dvec3 sum{0.0};     // sum of weight * radiance over the samples
    glm::dvec3 sum_c2{0.0};  // per channel, sum of (weight * radiance)^2: the estimator's
    double sum_y2 = 0.0;     // sum of luminance(weight * radiance)^2: variance_of_mean's
    std::uint32_t samples = 0;
};

// Luminance in double (common/image/metrics.h's weights).
inline double luminance_d(const glm::dvec3& c) {
    return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
}

// The estimate of the mean's luminance variance, s_y^2 / n (0 when n < 2: unknown).
double variance_of_mean(const PixelSums& p);

// The same per channel, s_c^2 / n (0 when n < 2).
glm::dvec3 channel_variance_of_mean(const PixelSums& p);

// The per-channel relative errors e_c above; +infinity when n < 2.
glm::dvec3 channel_relative_errors(const PixelSums& p, double exposure_scale);

// The relative error e above, the largest e_c: what decides convergence; +infinity when n < 2
// (one sample says nothing about its error). exposure_scale = 2^exposure_stops.
double relative_error(const PixelSums& p, double exposure_scale);

// The same rule on the luminance alone (the estimator before per-channel sums; for comparison in
// tests and measurements, not used by the sampler).
double luminance_relative_error(const PixelSums& p, double exposure_scale);

// The sample passes for max_spp samples: adaptive, the cache's passes; uniform, one pass.
std::vector<cache::SampleRange> sampling_passes(int max_spp, bool adaptive);

// Every pixel within `radius` (Chebyshev distance) of a set pixel of `mask` (width x height,
// row-major, 0 / 1): a separable max filter, rows then columns.
std::vector<std::uint8_t> dilate(const std::vector<std::uint8_t>& mask, int width, int height,
                                 int radius);

// The sampler's state for one frame: plain data, driven by render() (renderer.cpp).
struct AdaptiveState {
    int width = 0, height = 0;
    int max_spp = 0;
    int tile_size = 16, tiles_x = 0, tiles_y = 0;
    AdaptiveOptions options;
    double exposure_scale = 1.0;
    std::vector<cache::SampleRange> passes;
    std::size_t next_pass = 0;       // index into passes of the pass to render next
    std::vector<PixelSums> pixels;   // row-major
    std::vector<std::uint8_t> live;  // 1: renders in the next pass
    std::vector<int> live_tiles;     // tiles (row-major) with a live pixel, ascending
};

AdaptiveState make_adaptive_state(int width, int height, int max_spp, int tile_size,
                                  const AdaptiveOptions& options, double exposure_stops);

// After every live pixel has rendered passes[next_pass]: decides convergence, dilates, and
// The live tiles in the order a pass renders them: from the image centre outward (by the
// distance of the tile's centre, ties in index order). Threads then work on tiles at about the
// same sensor radius, so that the radial plan's cache reads a narrow range of radial bins at a
// time instead of the whole table (the image does not depend on the order).
std::vector<int> centre_out_order(const AdaptiveState& s);

// fills `live` and `live_tiles` for the next pass (both empty when the frame is done).
void end_pass(AdaptiveState& state);

inline bool frame_done(const AdaptiveState& s) {
    return s.next_pass >= s.passes.size() || s.live_tiles.empty();
}

// The per-pixel outputs of sampling.
struct SamplingAovs {
    image::ScalarImage samples;           // samples taken
    image::ScalarImage relative_error;    // the estimator e (its worst channel's) at the last
                                          // sample
    image::ScalarImage variance_of_mean;  // s_y^2 / n of the luminance (noise of the pixel's
                                          // luminance; not what decides convergence)
};

struct SamplingSummary {
    double mean_spp = 0.0;
    double converged_fraction = 0.0;  // pixels with n >= min_spp and e < target_error (0 when
                                      // not adaptive)
    std::uint64_t samples = 0;        // in all
};

image::Image mean_image(const AdaptiveState& state);  // sum / n per pixel
SamplingAovs sampling_aovs(const AdaptiveState& state);
SamplingSummary sampling_summary(const AdaptiveState& state);

// --- --aov files ---------------------------------------------------------------------------

// Beside the image "DIR/NAME.EXT": NAME.spp.png, NAME.spp.exr, NAME.error.png, NAME.error.exr.
struct AovPaths {
    std::string spp_png, spp_exr, error_png, error_exr;
};
AovPaths aov_paths(const std::string& image_path);

// Heat-map scales (log10, viridis): samples over [first pass, max_spp]; error over
// [target / 10, target * 10], so the target sits mid-scale (teal), converged pixels on the blue
// side, unconverged ones on the yellow side; zero error is the low end. A target of 0 scales
// around 0.01. The EXR files hold the values themselves (grey RGB, float32).
struct AovScales {
    float spp_min = 16.0f, spp_max = 16.0f;
    float error_min = 1e-3f, error_max = 1e-1f;
};
AovScales aov_scales(int max_spp, double target_error);

tl::expected<AovPaths, std::string> write_sampling_aovs(const std::string& image_path,
                                                        const SamplingAovs& aovs,
                                                        const AovScales& scales);

}  // namespace lensbake::render
