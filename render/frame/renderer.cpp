#include "render/frame/renderer.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <type_traits>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include "common/color/rgb_to_spectrum.h"
#include "common/color/wavelength_sampling.h"
#include "render/integrator/integrator.h"
#include "render/scene/embree_scene.h"
#include "render/volume/medium.h"

namespace lensbake::render {

namespace {

using Clock = std::chrono::steady_clock;

struct BadPixel {
    int x = 0, y = 0;
    const char* what = "";
};

// The first pixel (row by row) that is not finite.
std::optional<BadPixel> first_non_finite_pixel(const image::Image& image) {
    for (int y = 0; y < image.height; ++y)
        for (int x = 0; x < image.width; ++x) {
            const glm::vec3 c = image.at(x, y);
            for (int a = 0; a < 3; ++a)
                if (!std::isfinite(c[a]))
                    return BadPixel{x, y, std::isnan(c[a]) ? "NaN" : "infinite"};
        }
    return std::nullopt;
}

struct TileCounters {
    std::uint64_t blocked = 0;
    std::uint64_t camera_rays = 0;
    std::uint64_t rays = 0;
};

// One pixel: its samples [sums.samples, sample_end), in order, added to its sums. Each chunk's
// camera rays go to Embree as one coherent packet; blocked samples (weight 0) are inactive lanes
// and cost no scene ray. kMedia: the scene has volumes (radiance<true>), chosen once per render.
// kSpectral: the spectral film (renderer.h), chosen once per render too.
template <bool kMedia, bool kSpectral>
void render_pixel(const Integrator& in, const SceneCamera& cam, const camera::FilmConfig& film,
                  int x, int y, std::uint32_t sample_end, PixelSums& sums, TileCounters& counters) {
    static_assert(kChunk == 16, "the camera packet is an RTCRayHit16");
    camera::CameraRay rays[kChunk];
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[kChunk];
    const auto pixel = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(film.width) +
                       static_cast<std::uint32_t>(x);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    glm::dvec3 sum = sums.sum;
    glm::dvec3 sum_c2 = sums.sum_c2;
    double sum_y2 = sums.sum_y2;
    for (std::uint32_t begin = sums.samples; begin < sample_end; begin += kChunk) {
        const int n = static_cast<int>(std::min<std::uint32_t>(kChunk, sample_end - begin));
        camera_rays(cam, film.seed, x, y, begin, n, rays);
        for (int k = 0; k < kChunk; ++k) {
            valid[k] = k < n && rays[k].weight != 0.0f ? -1 : 0;
            glm::vec3 o(0.0f), d(0.0f, 0.0f, -1.0f);
            if (valid[k]) {
                o = glm::vec3(camera::point_to_scene(cam.frame, glm::dvec3(rays[k].o_mm)));
                d = glm::vec3(
                    glm::normalize(camera::direction_to_scene(cam.frame, glm::dvec3(rays[k].d))));
                if (!traceable(o, d)) {  // never given to Embree; the render fails
                    count_untraceable(in);
                    valid[k] = 0;
                    o = glm::vec3(0.0f), d = glm::vec3(0.0f, 0.0f, -1.0f);
                }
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
                sampling::SampleKey{film.seed, pixel, begin + static_cast<std::uint32_t>(k)});
            const glm::vec3 l = in.path
                                    ? path_radiance<kMedia>(in, o, d, hit, samples, counters.rays)
                                    : radiance<kMedia>(in, o, d, hit, samples, counters.rays);
            glm::dvec3 c = glm::dvec3(l) * static_cast<double>(rays[k].weight);
            if constexpr (kSpectral) {  // L's spectrum at the sample's bin, seen by the film
                const sampling::SampleKey key{film.seed, pixel,
                                              begin + static_cast<std::uint32_t>(k)};
                const int bin =
                    rays[k].wavelength_nm > 0.0f
                        ? color::nearest_bin(rays[k].wavelength_nm)
                        : color::sample_wavelength(color::stratified_wavelength_u(key)).bin;
                const double s = color::spectrum_value(color::rgb_to_spectrum(glm::dvec3(l)), bin);
                c = color::wavelength_sample_to_srgb({bin, color::wavelength_pmf()[bin]}, s) *
                    static_cast<double>(rays[k].weight);
            }
            sum += c;
            sum_c2 += c * c;
            sum_y2 += luminance_d(c) * luminance_d(c);
        }
    }
    sums.sum = sum;
    sums.sum_c2 = sum_c2;
    sums.sum_y2 = sum_y2;
    sums.samples = std::max(sums.samples, sample_end);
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
    // spheres' lat-long uv costs two arctangents a hit: only where a material reads a texture
    geometry->sphere_texture_coordinates =
        std::any_of(scene.materials.begin(), scene.materials.end(),
                    [](const Material& m) { return m.textured(); });
    // spheres' lat-long uv costs two arctangents a hit: only where a material reads a texture
    geometry->sphere_texture_coordinates =
        std::any_of(scene.materials.begin(), scene.materials.end(),
                    [](const Material& m) { return m.textured(); });
    Integrator integrator;  // in the arena: its set-up (albedo tables) uses `threads` at most
    arena.execute([&] { integrator = make_integrator(scene, *geometry); });
    std::atomic<std::uint64_t> untraceable_rays{0};
    integrator.untraceable_rays = &untraceable_rays;
    // participating media: only a scene with volumes has any (and renders with radiance<true>)
    const Media media = scene.volumes.empty() ? Media{} : make_media(scene);
    if (media.count() > 0) integrator.media = &media;
    const auto t1 = Clock::now();

    AdaptiveState sampler = make_adaptive_state(film.width, film.height, film.spp, kTileSize,
                                                options.adaptive, film.exposure_stops);
    const int tiles_x = sampler.tiles_x;
    const int tiles = tiles_x * sampler.tiles_y;
    const int work = tiles * static_cast<int>(sampler.passes.size());  // tile-passes
    std::atomic<std::uint64_t> blocked{0}, camera_rays{0}, rays{0};
    std::atomic<int> tiles_done{0};
    std::mutex progress_mutex;
    // Pass by pass: every live pixel takes the pass's samples, then (all pixels done) the
    // sampler decides which pixels take the next pass. Tiles without a live pixel are skipped.
    // The whole loop is instantiated with and without media, and with and without the spectral
    // film, and chosen here, once.
    const auto passes = [&]<bool kMedia, bool kSpectral>(std::bool_constant<kMedia>,
                                                         std::bool_constant<kSpectral>) {
        for (; !frame_done(sampler); end_pass(sampler)) {
            const std::uint32_t pass_end = sampler.passes[sampler.next_pass].end;
            const std::vector<int> live_tiles = centre_out_order(sampler);
            plan_camera_pass(cam, sampler.live);
            tiles_done += tiles - static_cast<int>(live_tiles.size());
            arena.execute([&] {
                // Tiles in order from one counter: TBB's range splitting would start the threads at
                // opposite ends of the list, and the radial cache wants them on neighbouring tiles.
                std::atomic<std::size_t> next{0};
                tbb::parallel_for(0, arena.max_concurrency(), [&](int) {
                    for (std::size_t i; (i = next.fetch_add(1)) < live_tiles.size();) {
                        const int tile = live_tiles[i];
                        const int x0 = (tile % tiles_x) * kTileSize;
                        const int y0 = (tile / tiles_x) * kTileSize;
                        const int x1 = std::min(film.width, x0 + kTileSize);
                        const int y1 = std::min(film.height, y0 + kTileSize);
                        TileCounters counters;
                        for (int y = y0; y < y1; ++y)
                            for (int x = x0; x < x1; ++x) {
                                const std::size_t p = result.image.index(x, y);
                                if (sampler.live[p])
                                    render_pixel<kMedia, kSpectral>(integrator, cam, film, x, y,
                                                                    pass_end, sampler.pixels[p],
                                                                    counters);
                            }
                        blocked += counters.blocked;
                        camera_rays += counters.camera_rays;
                        rays += counters.rays + counters.camera_rays;
                        const int done = ++tiles_done;
                        if (options.on_progress) {
                            std::unique_lock<std::mutex> lock(progress_mutex, std::try_to_lock);
                            if (lock.owns_lock()) options.on_progress(done, work, rays.load());
                        }
                    }
                });
            });
        }
    };
    const bool spectral = cam.spectral() || options.spectral_film;
    const auto with_film = [&]<bool kMedia>(std::bool_constant<kMedia> with_media) {
        if (spectral)
            passes(with_media, std::true_type{});
        else
            passes(with_media, std::false_type{});
    };
    if (integrator.media)
        with_film(std::true_type{});
    else
        with_film(std::false_type{});
    result.image = mean_image(sampler);
    result.aovs = sampling_aovs(sampler);
    const SamplingSummary summary = sampling_summary(sampler);
    const auto t2 = Clock::now();
    if (std::string e = geometry->errors(); !e.empty()) return tl::unexpected(e);
    if (const std::uint64_t n = untraceable_rays.load(); n > 0)
        return tl::unexpected(fmt::format(
            "internal error: {} ray{} with a coordinate that is not finite (or beyond {:g}) "
            "were not traced; the scene's bounds should have made that impossible: please "
            "report it with the scene",
            n, n == 1 ? "" : "s", kMaxTraceableCoordinate));
    if (const auto bad = first_non_finite_pixel(result.image))
        return tl::unexpected(fmt::format(
            "pixel ({}, {}) came out {}: the scene's radiance overflows a float (look at the "
            "lights' radiance and intensity, emissive materials and volumes' emission); no "
            "image is written",
            bad->x, bad->y, bad->what));

    RenderStats& s = result.stats;
    s.camera_samples = summary.samples;
    s.mean_spp = summary.mean_spp;
    s.converged_fraction = summary.converged_fraction;
    s.blocked_samples = blocked;
    s.camera_rays = camera_rays;
    s.rays = rays;
    s.build_seconds = std::chrono::duration<double>(t1 - t0).count();
    s.render_seconds = std::chrono::duration<double>(t2 - t1).count();
    return result;
}

}  // namespace lensbake::render
