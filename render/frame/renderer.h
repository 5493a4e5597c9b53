#pragma once
// Rendering a frame: the image is cut into tiles handed out dynamically to the threads of a
// TBB arena (--threads). Each pixel asks its camera for its samples in chunks of kChunk (so the
// realistic camera batches its lens trace), traces the chunk's camera rays as one Embree
// packet (coherent) and shades each hit with the integrator. A pixel is the mean of weight *
// radiance over all its samples, blocked ones (weight 0, no scene ray) included, summed in
// sample order: the image is the same for any thread count.
//
// Samples are taken in passes (render/frame/adaptive.h): uniform rendering is one pass of spp
// samples; adaptive rendering (RenderOptions::adaptive) takes the lens cache's passes, up to spp,
// and between passes stops the pixels whose error estimate is below the target. Tiles with no live
// pixel are skipped.
//
// Spectral film (docs/spectral.md): when the camera's rays carry wavelengths (a dispersive lens
// with spectral on), light transport stays RGB and the wavelength enters at the lens and the
// film: a sample's radiance L becomes its spectrum's value at the sample's bin (the smooth
// RGB -> spectrum of color/rgb_to_spectrum.h), added with the bin's sRGB response over its
// probability (color/wavelength_sampling.h) times the camera weight. The round trip is exact in
// expectation, so exposure and colour match the RGB film; only the lens sees the wavelength.

#include <cstdint>
#include <functional>
#include <string>

#include <tl/expected.hpp>

#include "common/camera/tiles.h"
#include "common/image/image.h"
#include "render/camera/scene_camera.h"
#include "render/frame/adaptive.h"
#include "render/scene/scene.h"

namespace lensbake::render {

using camera::kTileSize;           // common/camera/tiles.h: the cache's chunks are these tiles
inline constexpr int kChunk = 16;  // camera samples per camera call and per Embree packet

struct RenderOptions {
    int threads = 0;           // 0 = every core
    AdaptiveOptions adaptive;  // off: spp samples in every pixel
    // The spectral film even when the camera's rays carry no wavelength (tests: a lens without
    // dispersion through the spectral round trip; the bin is drawn as the camera draws it).
    bool spectral_film = false;
    // Called after each tile from a worker thread, never by two threads at once:
    // (tiles done, tiles in all, rays traced so far); adaptive: tile-passes, those skipped
    // counted as done.
    std::function<void(int, int, std::uint64_t)> on_progress;
};

struct RenderStats {
    std::uint64_t camera_samples = 0;   // samples taken in all pixels (uniform: pixels * spp)
    std::uint64_t blocked_samples = 0;  // weight-0 camera samples (the lens blocked them)
    std::uint64_t camera_rays = 0;      // camera rays traced into the scene
    std::uint64_t rays = 0;             // every ray traced: camera, shadow, reflection
    double build_seconds = 0.0;         // Embree scene
    double render_seconds = 0.0;        // tiles
    int threads = 0;
    double mean_spp = 0.0;            // camera_samples / pixels
    double converged_fraction = 0.0;  // pixels whose error estimate met the adaptive target
};

struct RenderResult {
    image::Image image;
    RenderStats stats;
    SamplingAovs aovs;  // per-pixel sample counts and error estimates (uniform renders too)
};

tl::expected<RenderResult, std::string> render(const Scene& scene, const SceneCamera& camera,
                                               const RenderOptions& options);

}  // namespace lensbake::render
