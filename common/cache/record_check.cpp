#include "common/cache/record_check.h"

#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "common/camera/radial_plan.h"
#include "common/color/spectral_grid.h"
#include "common/config/json_fields.h"
#include "common/optics/lens_file.h"

namespace lensbake::cache {

namespace {

constexpr float kMaxCoordinate_mm = static_cast<float>(optics::max_lens_length_mm);

bool all_zero(const void* bytes, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(bytes);
    for (std::size_t i = 0; i < size; ++i)
        if (p[i] != 0) return false;
    return true;
}

std::string n(double v) {
    return config::number_text(v);
}

bool on_lens(float v) {
    return std::abs(v) <= kMaxCoordinate_mm;  // false for NaN and infinities
}

// The fast test of every record: true when nothing is wrong (the slow path says what is).
bool ray_ok(const camera::CameraRay& r, bool spectral) {
    if (r.weight == 0.0f) return all_zero(&r, sizeof r);
    const float d2 = r.d.x * r.d.x + r.d.y * r.d.y + r.d.z * r.d.z;
    const bool wavelength_ok =
        spectral ? r.wavelength_nm >= static_cast<float>(color::kFirstWavelengthNm) &&
                       r.wavelength_nm <= static_cast<float>(color::kLastWavelengthNm) &&
                       r.wavelength_nm == std::floor(r.wavelength_nm)
                 : r.wavelength_nm == 0.0f;
    return on_lens(r.o_mm.x) && on_lens(r.o_mm.y) && on_lens(r.o_mm.z) &&
           std::abs(d2 - 1.0f) <= kUnitTolerance && r.d.z < 0.0f && r.weight > 0.0f &&
           r.weight <= kMaxRayWeight && wavelength_ok;
}

}  // namespace

std::optional<std::string> ray_problem(const camera::CameraRay& r, bool spectral) {
    if (ray_ok(r, spectral)) return std::nullopt;
    if (r.weight == 0.0f)
        return std::string("a blocked ray (weight 0) whose other fields are not 0");
    for (int a = 0; a < 3; ++a)
        if (!on_lens(r.o_mm[a]))
            return fmt::format("origin {} = {} mm is not a finite coordinate on a lens (|x| <= {})",
                               "xyz"[a], n(r.o_mm[a]), n(optics::max_lens_length_mm));
    if (!std::isfinite(r.d.x) || !std::isfinite(r.d.y) || !std::isfinite(r.d.z))
        return fmt::format("direction ({}, {}, {}) is not finite", n(r.d.x), n(r.d.y), n(r.d.z));
    const float d2 = r.d.x * r.d.x + r.d.y * r.d.y + r.d.z * r.d.z;
    if (!(std::abs(d2 - 1.0f) <= kUnitTolerance))
        return fmt::format("direction is not unit length (|d|^2 = {})", n(d2));
    if (!(r.d.z < 0.0f))
        return fmt::format("direction points away from the object (d.z = {}, must be < 0)",
                           n(r.d.z));
    if (!(r.weight > 0.0f && r.weight <= kMaxRayWeight))
        return fmt::format("weight {} is not in (0, {}]", n(r.weight), n(kMaxRayWeight));
    if (spectral)
        return fmt::format("wavelength {} nm is not an integer in [{}, {}] nm", n(r.wavelength_nm),
                           color::kFirstWavelengthNm, color::kLastWavelengthNm);
    return fmt::format("wavelength {} nm in an RGB cache (must be 0)", n(r.wavelength_nm));
}

tl::expected<void, std::string> check_records(const CacheHeader& h, const void* records,
                                              std::size_t count, std::size_t first) {
    const bool spectral = h.key.spectral != 0;
    const auto bad = [first](std::size_t i, const std::string& why) {
        return tl::unexpected(fmt::format("record {}: {}", first + i, why));
    };
    switch (h.key.layout) {
        case camera::SamplePlan::pixel: {
            const auto* rays = static_cast<const camera::CameraRay*>(records);
            bool ok = true;
            for (std::size_t i = 0; i < count; ++i) ok &= ray_ok(rays[i], spectral);
            if (ok) return {};
            for (std::size_t i = 0; i < count; ++i)
                if (const auto why = ray_problem(rays[i], spectral)) return bad(i, *why);
            return {};
        }
        case camera::SamplePlan::radial: {
            const auto* entries = static_cast<const camera::RadialEntry*>(records);
            for (std::size_t i = 0; i < count; ++i) {
                const camera::RadialEntry& e = entries[i];
                if (e.ray.weight == 0.0f) {
                    if (!all_zero(&e, sizeof e))
                        return bad(i, "a blocked entry (weight 0) whose other fields are not 0");
                    continue;
                }
                if (const auto why = ray_problem(e.ray, spectral)) return bad(i, *why);
                if (!on_lens(e.stop_x_mm) || !on_lens(e.stop_y_mm))
                    return bad(i, fmt::format("stop crossing ({}, {}) mm is not a finite point "
                                              "on a lens",
                                              n(e.stop_x_mm), n(e.stop_y_mm)));
            }
            return {};
        }
    }
    return tl::unexpected(
        fmt::format("unknown layout {}", static_cast<std::uint32_t>(h.key.layout)));
}

}  // namespace lensbake::cache
