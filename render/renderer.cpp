#include "render/renderer.h"

#include <atomic>
#include <chrono>
#include <limits>
#include <mutex>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include "render/embree_scene.h"
#include "render/integrator.h"

namespace lensbake::render {

namespace {

using Clock = std::chrono::steady_clock;

struct TileCounters {
    std::uint64_t blocked = 0;
    std::uint64_t camera_rays = 0;
    std::uint64_t rays = 0;
};

// One pixel: all its samples, in order. Each chunk's camera rays go to Embree as one coherent
// packet; blocked samples (weight 0) are inactive lanes and cost no scene ray.
glm::vec3 render_pixel(const Integrator& in, const SceneCamera& cam, const camera::FilmConfig& film,
                       int x, int y, TileCounters& counters) {
    static_assert(kChunk == 16, "the camera packet is an RTCRayHit16");
    camera::CameraRay rays[kChunk];
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[kChunk];
    const auto pixel = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(film.width) +
                       static_cast<std::uint32_t>(x);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    glm::dvec3 sum(0.0);
    for (int begin = 0; begin < film.spp; begin += kChunk) {
        const int n = std::min(kChunk, film.spp - begin);
        camera_rays(cam, film.seed, x, y, static_cast<std::uint32_t>(begin), n, rays);
        for (int k = 0; k < kChunk; ++k) {
            valid[k] = k < n && rays[k].weight != 0.0f ? -1 : 0;
            glm::vec3 o(0.0f), d(0.0f, 0.0f, -1.0f);
            if (valid[k]) {
                o = glm::vec3(camera::point_to_scene(cam.frame, glm::dvec3(rays[k].o_mm)));
                d = glm::vec3(
                    glm::normalize(camera::direction_to_scene(cam.frame, glm::dvec3(rays[k].d))));
            }
            packet.ray.org_x[k] = o.x, packet.ray.org_y[k] = o.y, packet.ray.org_z[k] = o.z;
            packet.ray.dir_x[k] = d.x, packet.ray.dir_y[k] = d.y, packet.ray.dir_z[k] = d.z;
            packet.ray.tnear[k] = 0.0f;
            packet.ray.tfar[k] = std::numeric_limits<float>::infinity();
            packet.ray.time[k] = 0.0f;
            packet.ray.mask[k] = 0xffffffffu;
            packet.ray.id[k] = static_cast<unsigned>(k);
            packet.ray.flags[k] = 0;
            packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
            packet.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
            packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, in.geometry->handle(), &context, &packet);
        for (int k = 0; k < n; ++k) {
            if (!valid[k]) {  // blocked by the lens: counts toward the mean, costs no ray
                ++counters.blocked;
                continue;
            }
            ++counters.camera_rays;
            const glm::vec3 o(packet.ray.org_x[k], packet.ray.org_y[k], packet.ray.org_z[k]);
            const glm::vec3 d(packet.ray.dir_x[k], packet.ray.dir_y[k], packet.ray.dir_z[k]);
            const RayHit hit{packet.ray.tfar[k],      packet.hit.geomID[k], packet.hit.primID[k],
                             packet.hit.instID[0][k], packet.hit.u[k],      packet.hit.v[k]};
            const SampleStream samples(
                sampling::SampleKey{film.seed, pixel, static_cast<std::uint32_t>(begin + k)});
            const glm::vec3 l = radiance(in, o, d, hit, samples, counters.rays);
            sum += glm::dvec3(l) * static_cast<double>(rays[k].weight);
        }
    }
    return glm::vec3(sum / static_cast<double>(film.spp));
}

}  // namespace

tl::expected<RenderResult, std::string> render(const Scene& scene, const SceneCamera& cam,
                                               const RenderOptions& options) {
    const camera::FilmConfig& film = scene.film;
    RenderResult result;
    result.image = image::make_image(film.width, film.height);
    tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
    result.stats.threads = arena.max_concurrency();

    std::unique_ptr<EmbreeScene> geometry;
    std::string error;
    const auto t0 = Clock::now();
    arena.execute([&] {
        auto built = EmbreeScene::build(scene, result.stats.threads);
        if (built)
            geometry = std::move(*built);
        else
            error = built.error();
    });
    if (!geometry) return tl::unexpected(error);
    const Integrator integrator = make_integrator(scene, *geometry);
    const auto t1 = Clock::now();

    const int tiles_x = (film.width + kTileSize - 1) / kTileSize;
    const int tiles_y = (film.height + kTileSize - 1) / kTileSize;
    const int tiles = tiles_x * tiles_y;
    std::atomic<std::uint64_t> blocked{0}, camera_rays{0}, rays{0};
    std::atomic<int> tiles_done{0};
    std::mutex progress_mutex;
    arena.execute([&] {
        tbb::parallel_for(
            tbb::blocked_range<int>(0, tiles, 1),
            [&](const tbb::blocked_range<int>& range) {
                for (int tile = range.begin(); tile != range.end(); ++tile) {
                    const int x0 = (tile % tiles_x) * kTileSize;
                    const int y0 = (tile / tiles_x) * kTileSize;
                    const int x1 = std::min(film.width, x0 + kTileSize);
                    const int y1 = std::min(film.height, y0 + kTileSize);
                    TileCounters counters;
                    for (int y = y0; y < y1; ++y)
                        for (int x = x0; x < x1; ++x)
                            result.image.at(x, y) =
                                render_pixel(integrator, cam, film, x, y, counters);
                    blocked += counters.blocked;
                    camera_rays += counters.camera_rays;
                    rays += counters.rays + counters.camera_rays;
                    const int done = ++tiles_done;
                    if (options.on_progress) {
                        std::unique_lock<std::mutex> lock(progress_mutex, std::try_to_lock);
                        if (lock.owns_lock()) options.on_progress(done, tiles, rays.load());
                    }
                }
            },
            tbb::simple_partitioner());
    });
    const auto t2 = Clock::now();
    if (std::string e = geometry->errors(); !e.empty()) return tl::unexpected(e);

    RenderStats& s = result.stats;
    s.camera_samples = static_cast<std::uint64_t>(film.width) * film.height * film.spp;
    s.blocked_samples = blocked;
    s.camera_rays = camera_rays;
    s.rays = rays;
    s.build_seconds = std::chrono::duration<double>(t1 - t0).count();
    s.render_seconds = std::chrono::duration<double>(t2 - t1).count();
    return result;
}

}  // namespace lensbake::render
