#pragma once
// What a decoded cache record must be (docs/cache-format.md, "Records"): checksums only say the
// bytes are the ones written, not that a correct build wrote them, so a reader checks every
// record before its ray is used. A ray record (ray32, and the ray of a ray40) is either blocked
// (weight 0, every byte 0) or:
//
// | field         | must be                                                              |
// |---------------|----------------------------------------------------------------------|
// | o_mm          | finite, each |coordinate| <= optics::max_lens_length_mm (on the lens) |
// | d             | finite, unit length (| |d|^2 - 1 | <= kUnitTolerance), d.z < 0        |
// | weight        | finite, in (0, kMaxRayWeight]                                        |
// | wavelength_nm | 0 in an RGB cache; an integer in [360, 830] in a spectral one        |
// | stop_mm (ray40) | finite, each |coordinate| <= optics::max_lens_length_mm            |

#include <cstddef>
#include <optional>
#include <string>

#include <tl/expected.hpp>

#include "common/cache/format.h"

namespace lensbake::cache {

// Float32 rounding of a unit vector leaves |d|^2 within a few 1e-7 of 1.
inline constexpr float kUnitTolerance = 1e-5f;
// Weights are normalised to about 1 on axis (camera/live_lens.h); no lens comes near this.
inline constexpr float kMaxRayWeight = 1e6f;

// Why one ray record is not one a bake writes ("direction not unit length (|d|^2 = 4)"), or
// nullopt. `spectral`: the cache's key.spectral.
std::optional<std::string> ray_problem(const camera::CameraRay& ray, bool spectral);

// Checks `count` records of the header's format (camera::CameraRay or camera::RadialEntry);
// the error names the first bad record: "record 17: direction points away from the object
// (d.z = 0.5)".
// `first`: the number the first record has in messages (its place in its chunk).
tl::expected<void, std::string> check_records(const CacheHeader& header, const void* records,
                                              std::size_t count, std::size_t first = 0);

}  // namespace lensbake::cache
