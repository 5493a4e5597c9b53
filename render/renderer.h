#pragma once
// Rendering a frame: the image is cut into tiles handed out dynamically to the threads of a
// TBB arena (--threads). Each pixel asks its camera for its samples in chunks of kChunk (so the
// realistic camera batches its lens trace), traces the chunk's camera rays as one Embree
// packet (coherent) and shades each hit with the integrator. A pixel is the mean of weight *
// radiance over all its samples, blocked ones (weight 0, no scene ray) included, summed in
// sample order: the image is the same for any thread count.

#include <cstdint>
#include <functional>
#include <string>

#include <tl/expected.hpp>

#include "common/image/image.h"
#include "render/scene.h"
#include "render/scene_camera.h"

namespace lensbake::render {

inline constexpr int kTileSize = 16;
inline constexpr int kChunk = 16;  // camera samples per camera call and per Embree packet

struct RenderOptions {
    int threads = 0;  // 0 = every core
    // Called after each tile from a worker thread, never by two threads at once:
    // (tiles done, tiles in all, rays traced so far).
    std::function<void(int, int, std::uint64_t)> on_progress;
};

struct RenderStats {
    std::uint64_t camera_samples = 0;   // pixels * spp
    std::uint64_t blocked_samples = 0;  // weight-0 camera samples (the lens blocked them)
    std::uint64_t camera_rays = 0;      // camera rays traced into the scene
    std::uint64_t rays = 0;             // every ray traced: camera, shadow, reflection
    double build_seconds = 0.0;         // Embree scene
    double render_seconds = 0.0;        // tiles
    int threads = 0;
};

struct RenderResult {
    image::Image image;
    RenderStats stats;
};

tl::expected<RenderResult, std::string> render(const Scene& scene, const SceneCamera& camera,
                                               const RenderOptions& options);

}  // namespace lensbake::render
