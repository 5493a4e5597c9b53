#include "common/cache/key.h"

#include <bit>
#include <cstring>
#include <filesystem>
#include <vector>

#include <fmt/format.h>
#include <xxhash.h>

#include "common/cache/bytes.h"
#include "common/cache/format.h"
#include "common/config/input_file.h"
#include "common/config/printable.h"
#include "common/config/search_path.h"
#include "common/optics/glass.h"
#include "common/optics/lens_file.h"

namespace lensbake::cache {

namespace {

std::string hex(std::uint64_t v) {
    return fmt::format("{:016x}", v);
}

}  // namespace

std::string stop_shape_text(const CacheKey& k) {
    switch (static_cast<optics::StopShapeKind>(k.stop_kind)) {
        case optics::StopShapeKind::circle:
            return "a circular stop";
        case optics::StopShapeKind::polygon:
            return fmt::format("a stop of {} {} blades rotated {:g} deg", k.stop_blades,
                               k.stop_roundness == 0.0
                                   ? std::string("straight")
                                   : fmt::format("curved (roundness {:g})", k.stop_roundness),
                               k.stop_rotation_deg);
        case optics::StopShapeKind::mask:
            return fmt::format("a mask stop rotated {:g} deg", k.stop_rotation_deg);
    }
    return fmt::format("stop shape {}", k.stop_kind);
}

tl::expected<CacheKey, std::string> make_cache_key(const camera::LiveLens& lens, int spp,
                                                   std::uint64_t seed, camera::SamplePlan layout) {
    const camera::LensSetup& s = lens.setup;
    const auto read =
        config::read_input_file(s.lens_path, optics::max_lens_file_bytes, "lens file");
    if (!read) return tl::unexpected(read.error());
    const std::string& content = *read;
    if (spp <= 0)
        return tl::unexpected(fmt::format("samples per pixel must be positive, got {}", spp));

    CacheKey key;
    key.layout = layout;
    key.lens_name = std::filesystem::path(s.lens_path).stem().string();
    key.lens_content_hash = XXH64(content.data(), content.size(), 0);
    key.sensor_width_mm = s.sensor_width_mm;
    key.sensor_height_mm = s.sensor_height_mm;
    key.focus_m = s.focus_m;
    if (const auto d = optics::diaphragm_index(lens.prescription))
        key.diaphragm_mm = lens.prescription.surfaces[*d].aperture_diameter_mm;
    key.spp = static_cast<std::uint32_t>(spp);
    key.seed = seed;
    switch (layout) {
        case camera::SamplePlan::pixel:
            key.width = static_cast<std::uint32_t>(s.width);
            key.height = static_cast<std::uint32_t>(s.height);
            if (!lens.aperture.circle) {  // a circle (also of roundness-1 blades): all zero
                const optics::StopShape& shape = lens.aperture.shape;
                key.stop_kind = static_cast<std::uint32_t>(shape.kind);
                key.stop_blades = static_cast<std::uint32_t>(shape.blades);
                key.stop_rotation_deg = shape.rotation_deg;
                key.stop_roundness = shape.roundness;
                key.stop_mask_hash = shape.mask ? shape.mask->content_hash : 0;
            }
            break;
        case camera::SamplePlan::radial: {
            const camera::RadialPlan plan = camera::make_radial_plan(s, spp);
            key.radial_bin_width_mm = plan.bin_width_mm;
            key.radial_bin_count = plan.bin_count;
            key.radial_bundle_size = plan.bundle_size;
            break;
        }
    }
    if (lens.spectral) {  // the glass coefficients change the rays; the lens file does not say
        key.spectral = 1;
        key.glass_catalogue_version = optics::kGlassCatalogueVersion;
    }
    return key;
}

std::uint64_t cache_key_hash(const CacheKey& k) {
    std::vector<std::uint8_t> bytes;
    put_u32(bytes, kCacheFormatVersion);
    put_u32(bytes, static_cast<std::uint32_t>(k.layout));
    put_u64(bytes, k.lens_content_hash);
    put_f64(bytes, k.sensor_width_mm);
    put_f64(bytes, k.sensor_height_mm);
    put_u32(bytes, k.width);
    put_u32(bytes, k.height);
    put_f64(bytes, k.focus_m);
    put_f64(bytes, k.diaphragm_mm);
    put_u32(bytes, k.spp);
    put_u64(bytes, k.seed);
    put_f64(bytes, k.radial_bin_width_mm);
    put_u32(bytes, k.radial_bin_count);
    put_u32(bytes, k.radial_bundle_size);
    put_u32(bytes, k.stop_kind);
    put_u32(bytes, k.stop_blades);
    put_f64(bytes, k.stop_rotation_deg);
    put_f64(bytes, k.stop_roundness);
    put_u64(bytes, k.stop_mask_hash);
    if (k.spectral != 0 || k.glass_catalogue_version != 0) {  // RGB keys hash as they always did
        put_u32(bytes, k.spectral);
        put_u32(bytes, k.glass_catalogue_version);
    }
    return XXH3_64bits(bytes.data(), bytes.size());
}

std::string cache_file_name(const CacheKey& key) {
    return fmt::format("{}-{}-{}.lbc", key.lens_name.empty() ? "lens" : key.lens_name,
                       camera::to_string(key.layout), hex(cache_key_hash(key)));
}

std::string default_cache_dir() {
    return config::cache_folder();
}

camera::RadialPlan radial_plan_of(const CacheKey& key) {
    return {key.radial_bin_width_mm, key.radial_bin_count, key.radial_bundle_size};
}

std::optional<std::string> key_mismatch(const CacheKey& c, const CacheKey& w) {
    const auto differ = [](std::string what_cache, std::string what_wanted) {
        return fmt::format("cache is for {}, the camera wants {}", what_cache, what_wanted);
    };
    if (c.layout != w.layout)
        return differ(fmt::format("the {} sample plan", camera::to_string(c.layout)),
                      fmt::format("the {} plan", camera::to_string(w.layout)));
    if (c.lens_content_hash != w.lens_content_hash) {
        // names from files: escaped, so that no escape sequence reaches the terminal
        if (c.lens_name == w.lens_name)
            return fmt::format(
                "cache is for another version of lens {} (content hash {}, the "
                "camera's file has {}): the lens file changed since the bake",
                config::printable(c.lens_name), hex(c.lens_content_hash), hex(w.lens_content_hash));
        return differ(fmt::format("lens {}", config::printable(c.lens_name)),
                      fmt::format("lens {}", config::printable(w.lens_name)));
    }
    if (c.sensor_width_mm != w.sensor_width_mm || c.sensor_height_mm != w.sensor_height_mm)
        return differ(fmt::format("a {} x {} mm sensor", c.sensor_width_mm, c.sensor_height_mm),
                      fmt::format("{} x {} mm", w.sensor_width_mm, w.sensor_height_mm));
    if (c.width != w.width || c.height != w.height)
        return differ(fmt::format("{} x {} pixels", c.width, c.height),
                      fmt::format("{} x {}", w.width, w.height));
    if (c.focus_m != w.focus_m)
        return differ(fmt::format("focus {} m", c.focus_m), fmt::format("{} m", w.focus_m));
    if (c.diaphragm_mm != w.diaphragm_mm)
        return differ(fmt::format("a {} mm diaphragm", c.diaphragm_mm),
                      fmt::format("{} mm", w.diaphragm_mm));
    if (c.spp != w.spp)
        return differ(fmt::format("{} samples per pixel", c.spp), fmt::format("{}", w.spp));
    if (c.seed != w.seed) return differ(fmt::format("seed {}", c.seed), fmt::format("{}", w.seed));
    if (c.radial_bin_width_mm != w.radial_bin_width_mm || c.radial_bin_count != w.radial_bin_count)
        return differ(
            fmt::format("{} radial bins of {} um", c.radial_bin_count,
                        c.radial_bin_width_mm * 1000.0),
            fmt::format("{} of {} um", w.radial_bin_count, w.radial_bin_width_mm * 1000.0));
    if (c.radial_bundle_size != w.radial_bundle_size)
        return differ(fmt::format("bundles of {} rays per radial bin", c.radial_bundle_size),
                      fmt::format("{}", w.radial_bundle_size));
    if (c.stop_kind != w.stop_kind || c.stop_blades != w.stop_blades ||
        c.stop_rotation_deg != w.stop_rotation_deg || c.stop_roundness != w.stop_roundness)
        return differ(stop_shape_text(c), stop_shape_text(w));
    if (c.stop_mask_hash != w.stop_mask_hash)
        return fmt::format(
            "cache is for another stop mask (content hash {}, the camera's mask "
            "file has {}): the mask changed since the bake",
            hex(c.stop_mask_hash), hex(w.stop_mask_hash));
    if (c.spectral != w.spectral)
        return differ(c.spectral ? "spectral rays (one wavelength each)" : "RGB rays",
                      w.spectral ? "spectral rays" : "RGB rays");
    if (c.glass_catalogue_version != w.glass_catalogue_version)
        return differ(fmt::format("glass catalogue version {}", c.glass_catalogue_version),
                      fmt::format("version {}", w.glass_catalogue_version));
    return std::nullopt;
}

}  // namespace lensbake::cache
