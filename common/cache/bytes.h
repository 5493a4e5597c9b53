#pragma once
// Little-endian fields appended to a byte vector: what the cache key's hash input
// (key.cpp) and the pupil grid file (pupil_grid_file.cpp) are written with. (The cache header's
// fixed layout, format.cpp, writes at offsets instead.)

#include <bit>
#include <cstdint>
#include <vector>

namespace lensbake::cache {

inline void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
inline void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
inline void put_f64(std::vector<std::uint8_t>& out, double v) {
    put_u64(out, std::bit_cast<std::uint64_t>(v));
}

}  // namespace lensbake::cache
