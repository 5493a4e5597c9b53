#pragma once
// Sample plans: which camera ray is sample s of pixel (x, y).
//
// pixel   every (pixel, sample) has its own sensor point and pupil point: live_lens_rays().
// radial  the lens is rotationally symmetric, so the rays of a sensor point at radius r are those
//         of the point (r, 0) rotated about the axis. Sample s of pixel (x, y):
//           1. the sensor point p is jittered in the pixel exactly as live_lens_rays does it
//              (dimensions film_x, film_y of the sample key (seed, pixel, s));
//           2. its radius |p| snaps to the centre r_b = (b + 1/2) w of radial bin b = floor(|p|/w);
//           3. the ray is entry j = floor(uniform(key, lens_u) * M) of bin b's bundle, rotated
//              about the axis by p's azimuth.
//         Entry j of bin b is a pure function of (seed, b, j): a pupil point picked over the open
//         cells of make_live_lens's pupil grid for r_b (sample key (seed, pixel = b, sample = j),
//         dimensions kBundleDimU / kBundleDimV), traced from (r_b, 0, sensor_z) and rounded to
//         float32 with its weight (a spectral lens: at the wavelength bin drawn from the same
//         key, stratified over the bundle's entries, color/wavelength_sampling.h; the entry
//         carries its wavelength_nm). Live radial rendering computes the entries on the fly (each
//         bin once, on first use); a radial cache stores them. Both then run the same rotation on
//         the same float32 entry, so they give bit-identical CameraRays.
//
// Shaped stops (optics/aperture_shape.h): an entry is traced with the CIRCULAR stop of the
// diaphragm's diameter and stores where it crossed the stop (RadialEntry). At render time the
// crossing is rotated with the ray, by phi, and tested against the stop's shape in the lens's
// fixed frame: the weight is multiplied by the transmission there (0 = blocked). The lens with
// its circular stop is rotationally symmetric, so the rotated entry is exactly the ray from the
// rotated sensor point through the circle, and it crosses the stop exactly at the rotated point:
// the result is exact for every shape, polygon or mask, and one bundle (one radial cache) serves
// every shape of that diaphragm diameter. A circular stop skips the test.
//
// Plan parameters (make_radial_plan; both are part of a radial cache's key):
// | parameter    | value                                   | why                                  |
// |--------------|-----------------------------------------|--------------------------------------|
// | bin width w  | min(2 um, smallest pixel pitch / 4)     | snapping moves a sensor point by at  |
// |              |                                         | most w/2 <= 1/8 pixel and <= 1 um    |
// | bundle size M| spp clamped to [64, 1024]               | a pixel's samples fall in ~10 bins,  |
// |              |                                         | so they rarely share an entry        |
// A 36 x 24 mm sensor at 1920 px across has an 18.75 um pitch: w = 2 um, 10 817 bins.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <vector>

#include "common/camera/camera_ray.h"
#include "common/camera/live_lens.h"
#include "common/config/names.h"
#include "common/sampling/random.h"

namespace lensbake::camera {

enum class SamplePlan : std::uint32_t { pixel = 0, radial = 1 };

inline constexpr config::NameTable<SamplePlan, 2> kSamplePlanNames{{
    {SamplePlan::pixel, "pixel"},
    {SamplePlan::radial, "radial"},
}};

inline std::string_view to_string(SamplePlan plan) {
    return config::name_of(kSamplePlanNames, plan);
}

inline constexpr double kRadialBinMaxWidthMm = 0.002;
inline constexpr int kRadialBundleMin = 64;
inline constexpr int kRadialBundleMax = 1024;
// Sample dimensions of a bundle entry's pupil point (key: seed, pixel = bin, sample = entry).
// They differ from the pixel sample's dimensions so that pixel b's sample j and bin b's entry j
// never draw the same numbers.
inline constexpr std::uint32_t kBundleDimU = 5, kBundleDimV = 6;

struct RadialPlan {
    double bin_width_mm = 0.0;      // w
    std::uint32_t bin_count = 0;    // bins cover sensor radii [0, bin_count * w) >= the corner
    std::uint32_t bundle_size = 0;  // M entries per bin
};

// The plan for a set-up and sample count (table above).
RadialPlan make_radial_plan(const LensSetup& setup, int spp);

inline double radial_bin_centre_mm(const RadialPlan& plan, std::uint32_t bin) {
    return (static_cast<double>(bin) + 0.5) * plan.bin_width_mm;
}

// A bundle entry: the ray for the sensor point (r_b, 0), traced with the circular stop, and
// where it crossed the stop's plane (lens space mm, float32). A radial cache's record.
struct RadialEntry {
    CameraRay ray;
    float stop_x_mm = 0.0f, stop_y_mm = 0.0f;
};
static_assert(sizeof(RadialEntry) == 40, "a radial cache record is 40 bytes");

// Entries [entry_begin, entry_begin + count) of bin `bin`'s bundle: rays for the sensor point
// (r_b, 0, sensor_z), float32, weight 0 (and everything 0) where the lens blocks the ray.
void radial_bundle_entries(const LiveLens& lens, const RadialPlan& plan, std::uint64_t seed,
                           std::uint32_t bin, std::uint32_t entry_begin, int count,
                           RadialEntry* out);
// The same entries' rays alone.
void radial_bundle_entries(const LiveLens& lens, const RadialPlan& plan, std::uint64_t seed,
                           std::uint32_t bin, std::uint32_t entry_begin, int count, CameraRay* out);

// Where sample `sample` of pixel (x, y) takes its ray from, and the rotation to apply. Inline:
// it runs once per camera sample, for live and cached radial rays alike.
struct RadialSample {
    std::uint32_t bin = 0;
    std::uint32_t entry = 0;
    double cos_phi = 1.0, sin_phi = 0.0;  // azimuth of the jittered sensor point
};
inline RadialSample radial_sample(const LensSetup& s, const RadialPlan& plan, std::uint64_t seed,
                                  int x, int y, std::uint32_t sample) {
    const std::uint32_t pixel =
        static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(s.width) +
        static_cast<std::uint32_t>(x);
    const sampling::SampleKey key{seed, pixel, sample};
    // sensor point: exactly live_lens_rays's
    const double u = (x + sampling::uniform(key, sampling::dim::film_x)) / s.width;
    const double v = (y + sampling::uniform(key, sampling::dim::film_y)) / s.height;
    const double px = -(u - 0.5) * s.sensor_width_mm;
    const double py = (v - 0.5) * s.sensor_height_mm;
    const double r = std::sqrt(px * px + py * py);
    RadialSample out;
    out.bin = std::min(plan.bin_count - 1, static_cast<std::uint32_t>(r / plan.bin_width_mm));
    out.entry = std::min(plan.bundle_size - 1,
                         static_cast<std::uint32_t>(sampling::uniform(key, sampling::dim::lens_u) *
                                                    plan.bundle_size));
    if (r > 0.0) {
        out.cos_phi = px / r;
        out.sin_phi = py / r;
    }
    return out;
}

// A bundle entry rotated about the optical axis by phi (computed in double, rounded to float).
inline CameraRay rotate_about_axis(const CameraRay& ray, double cos_phi, double sin_phi) {
    if (ray.weight == 0.0f) return CameraRay{};
    CameraRay out = ray;
    const double ox = ray.o_mm.x, oy = ray.o_mm.y, dx = ray.d.x, dy = ray.d.y;
    out.o_mm.x = static_cast<float>(cos_phi * ox - sin_phi * oy);
    out.o_mm.y = static_cast<float>(sin_phi * ox + cos_phi * oy);
    out.d.x = static_cast<float>(cos_phi * dx - sin_phi * dy);
    out.d.y = static_cast<float>(sin_phi * dx + cos_phi * dy);
    return out;
}

// An entry as sample ray: rotated by phi, its stop crossing rotated alike and tested against the
// stop's shape in the lens's frame (a circle: no test).
inline CameraRay radial_entry_ray(const RadialEntry& e, double cos_phi, double sin_phi,
                                  const optics::ApertureShape& stop) {
    CameraRay out = rotate_about_axis(e.ray, cos_phi, sin_phi);
    if (stop.circle) return out;
    // t for every entry, then selects rather than branches on the entry's data (a blocked entry
    // is all zeros, and stays so)
    const double sx = e.stop_x_mm, sy = e.stop_y_mm;
    const double t = optics::aperture_transmission(stop, cos_phi * sx - sin_phi * sy,
                                                   sin_phi * sx + cos_phi * sy);
    const float weight = t < 1.0 ? static_cast<float>(static_cast<double>(out.weight) * t)
                                 : out.weight;  // t == 1: the weight as it is, exactly
    const bool kept = weight > 0.0f;
    out.o_mm = kept ? out.o_mm : glm::vec3(0.0f);
    out.d = kept ? out.d : glm::vec3(0.0f);
    out.weight = kept ? weight : 0.0f;
    out.wavelength_nm = kept ? out.wavelength_nm : 0.0f;
    return out;
}

// Samples [sample_begin, sample_begin + count) of pixel (x, y) under the radial plan, with bundle
// entries from `entry(bin, j)` (a const RadialEntry&) and the stop's shape `stop`: the one loop
// that live and cached radial rays share.
// Samples [sample_begin, sample_begin + count) of pixel (x, y) under the radial plan, with bundle
// entries from `entry(bin, j)` (a const RadialEntry&) and the stop's shape `stop`: the one loop
// that live and cached radial rays share (in one of two orders, the same rays).
template <class EntrySource>
inline void radial_plan_rays(const LensSetup& setup, const RadialPlan& plan,
                             const optics::ApertureShape& stop, std::uint64_t seed, int x, int y,
                             std::uint32_t sample_begin, int count, CameraRay* out,
                             EntrySource&& entry) {
    for (int k = 0; k < count; ++k) {
        const RadialSample s =
            radial_sample(setup, plan, seed, x, y, sample_begin + static_cast<std::uint32_t>(k));
        out[k] = radial_entry_ray(entry(s.bin, s.entry), s.cos_phi, s.sin_phi, stop);
    }
}

// The same rays, for entry sources whose references stay valid for 16 calls (the live bundles):
// the entries of a render's samples lie all over the bundles (100 MB), each a cache miss, so a
// group of samples is looked up and prefetched first and used after, which keeps the misses in
// flight together, most of all with a polygonal stop, whose test otherwise leaves room for few
// of them in flight (docs/BENCHMARKS.md).
template <class EntrySource>
inline void radial_plan_rays_prefetched(const LensSetup& setup, const RadialPlan& plan,
                                        const optics::ApertureShape& stop, std::uint64_t seed,
                                        int x, int y, std::uint32_t sample_begin, int count,
                                        CameraRay* out, EntrySource&& entry) {
    constexpr int kGroup = 16;
    RadialSample s[kGroup];
    const RadialEntry* e[kGroup];
    for (int k0 = 0; k0 < count; k0 += kGroup) {
        const int n = std::min(kGroup, count - k0);
        for (int i = 0; i < n; ++i) {
            s[i] = radial_sample(setup, plan, seed, x, y,
                                 sample_begin + static_cast<std::uint32_t>(k0 + i));
            e[i] = &entry(s[i].bin, s[i].entry);
            // a 40-byte entry may straddle two cache lines
            __builtin_prefetch(e[i]);
            __builtin_prefetch(reinterpret_cast<const char*>(e[i]) + sizeof(RadialEntry) - 1);
        }
        for (int i = 0; i < n; ++i)
            out[k0 + i] = radial_entry_ray(*e[i], s[i].cos_phi, s[i].sin_phi, stop);
    }
}

// The radial plan traced live: each bin's bundle is computed on first use and kept (at most
// bin_count * M * 40 bytes: 111 MB for 10 817 bins of 256 entries). Thread-safe.
class LiveRadialLens {
public:
    LiveRadialLens(const LiveLens& lens, int spp, std::uint64_t seed);

    const LiveLens& lens() const { return *lens_; }
    const RadialPlan& plan() const { return plan_; }
    std::uint64_t seed() const { return seed_; }
    // Bin b's M entries (computed on the first call for b).
    const RadialEntry* bundle(std::uint32_t bin) const;

private:
    const LiveLens* lens_;
    RadialPlan plan_;
    std::uint64_t seed_;
    std::unique_ptr<std::once_flag[]> once_;
    std::unique_ptr<std::atomic<bool>[]> ready_;  // bundles_[b] is filled
    mutable std::vector<std::vector<RadialEntry>> bundles_;
};

// Camera rays of the radial plan for samples [sample_begin, sample_begin + count) of (x, y).
void live_radial_rays(const LiveRadialLens& lens, int x, int y, std::uint32_t sample_begin,
                      int count, CameraRay* out);

}  // namespace lensbake::camera
