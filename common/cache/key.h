#pragma once
// The lens cache's key: everything that changes the rays a cache holds (docs/design.md, "The
// cache"). Its hash names the file (caches/<lens-stem>-<layout>-<key hex>.lbc) and the fields
// are written out in full in the file's header, so that a mismatch can say which field differs.
//
// | field               | layouts | what                                                       |
// |---------------------|---------|------------------------------------------------------------|
// | layout              | both    | the sample plan the rays are for: pixel or radial          |
// | lens_content_hash   | both    | XXH64 of the lens file's bytes (not its name or path)      |
// | sensor_*_mm         | both    | sensor size, mm                                            |
// | width, height       | pixel   | resolution, px (0 in a radial cache: bins do not depend on |
// |                     |         | the pixel layout, only on the bin width below)             |
// | focus_m             | both    | object distance from the sensor plane, m                   |
// | diaphragm_mm        | both    | the diaphragm diameter after --aperture-mm / --fstop (so   |
// |                     |         | f/2 and the diameter that gives f/2 are the same key)      |
// | spp                 | both    | samples per pixel                                          |
// | seed                | both    | seed of every random decision                              |
// | radial_bin_width_mm,| radial  | the radial plan (camera/radial_plan.h); 0 in a pixel cache |
// | radial_bundle_size  |         |                                                            |
// | stop_kind, _blades, | pixel   | the stop's shape (optics/aperture_shape.h) after overrides:|
// | _rotation_deg,      |         | 0 = circle, 1 = polygon, 2 = mask, its blades, rotation    |
// | _roundness,         |         | (reduced to the shape's period) and roundness, and the     |
// | _mask_hash          |         | mask PNG's XXH64. All 0 in a radial cache: its records     |
// |                     |         | carry their stop crossings, so it serves every shape       |
// | spectral,           | both    | 1: every ray traced at its own wavelength (a dispersive    |
// | glass_catalogue_    |         | lens with spectral on), and the glass catalogue's version  |
// | version             |         | (optics/glass.h); both 0 for RGB rays, and then not hashed |
// |                     |         | (an RGB cache keeps the name it had before spectral keys)  |
// The hash also covers the format version. lens_name (the file's stem) is stored for messages
// and file names only.

#include <cstdint>
#include <optional>
#include <string>

#include <tl/expected.hpp>

#include "common/camera/live_lens.h"
#include "common/camera/radial_plan.h"

namespace lensbake::cache {

struct CacheKey {
    camera::SamplePlan layout = camera::SamplePlan::pixel;
    std::string lens_name;  // lens file stem (informational: not hashed, not compared)
    std::uint64_t lens_content_hash = 0;
    double sensor_width_mm = 0.0;
    double sensor_height_mm = 0.0;
    std::uint32_t width = 0;  // pixel layout only
    std::uint32_t height = 0;
    double focus_m = 0.0;
    double diaphragm_mm = 0.0;  // 0 = the lens has no diaphragm row
    std::uint32_t spp = 0;
    std::uint64_t seed = 0;
    double radial_bin_width_mm = 0.0;  // radial layout only
    std::uint32_t radial_bin_count = 0;
    std::uint32_t radial_bundle_size = 0;
    std::uint32_t stop_kind = 0;  // pixel layout only: optics::StopShapeKind, 0 = circle
    std::uint32_t stop_blades = 0;
    double stop_rotation_deg = 0.0;
    double stop_roundness = 0.0;
    std::uint64_t stop_mask_hash = 0;
    std::uint32_t spectral = 0;  // 1 = rays carry wavelengths (camera::LiveLens::spectral)
    std::uint32_t glass_catalogue_version = 0;  // spectral: optics::kGlassCatalogueVersion
};

// The key of the rays `lens` gives with spp samples per pixel and `seed`, in `layout`. Reads the
// lens file again to hash its content (errors: the file cannot be read).
tl::expected<CacheKey, std::string> make_cache_key(const camera::LiveLens& lens, int spp,
                                                   std::uint64_t seed, camera::SamplePlan layout);

// XXH3-64 of the key's fields (lens_name excluded) and the format version.
std::uint64_t cache_key_hash(const CacheKey& key);

// "<lens-stem>-<layout>-<16 hex digits>.lbc"
std::string cache_file_name(const CacheKey& key);

// Where `bake cache` writes and `render --cache auto` looks: <project root>/caches.
std::string default_cache_dir();

// "a circular stop", "a stop of 6 straight blades rotated 15 deg", "a mask stop rotated 0 deg".
std::string stop_shape_text(const CacheKey& key);

// The radial plan a radial key describes.
camera::RadialPlan radial_plan_of(const CacheKey& key);

// Why a cache with key `cache` cannot serve a camera that wants `wanted`, naming the first field
// that differs: "cache is for focus 2 m, the camera wants 3 m". nullopt when they match.
std::optional<std::string> key_mismatch(const CacheKey& cache, const CacheKey& wanted);

}  // namespace lensbake::cache
