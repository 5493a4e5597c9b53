#pragma once
// Counter-based random numbers (docs/design.md, determinism rule): every random decision is a pure
// function of (seed, pixel, sample index, dimension), so the same seed gives the same image for
// any thread count and live and cached rendering draw the same camera rays.
//
// The hash is a 64-bit finaliser chain (SplitMix64 / Stafford variant 13 mixing) over the
// packed key; its outputs pass as independent uniform streams for rendering purposes.

#include <cstdint>

namespace lensbake::sampling {

struct SampleKey {
    std::uint64_t seed = 0;
    std::uint32_t pixel = 0;   // y * width + x
    std::uint32_t sample = 0;  // sample index within the pixel
};

inline std::uint64_t mix64(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// The part of the hash that depends only on (seed, pixel, sample): computed once when many
// dimensions of one sample are drawn. hash(d) == hash_key(key, d) for every d.
class SampleHasher {
public:
    explicit SampleHasher(const SampleKey& key)
        : prefix_(mix64(mix64(key.seed + 0x9e3779b97f4a7c15ull) ^
                        ((std::uint64_t{key.pixel} << 32) | key.sample))) {}
    std::uint64_t hash(std::uint32_t dimension) const {
        return mix64(prefix_ ^ (std::uint64_t{dimension} * 0x9e3779b97f4a7c15ull));
    }
    // Uniform double in [0, 1) with 53 random bits.
    double uniform(std::uint32_t dimension) const {
        return static_cast<double>(hash(dimension) >> 11) * 0x1.0p-53;
    }
    // Uniform float in [0, 1) with 24 random bits.
    float uniform_f(std::uint32_t dimension) const {
        return static_cast<float>(hash(dimension) >> 40) * 0x1.0p-24f;
    }

private:
    std::uint64_t prefix_;
};

inline std::uint64_t hash_key(const SampleKey& key, std::uint32_t dimension) {
    return SampleHasher(key).hash(dimension);
}

// Uniform double in [0, 1) with 53 random bits.
inline double uniform(const SampleKey& key, std::uint32_t dimension) {
    return SampleHasher(key).uniform(dimension);
}

// Uniform float in [0, 1) with 24 random bits.
inline float uniform_f(const SampleKey& key, std::uint32_t dimension) {
    return SampleHasher(key).uniform_f(dimension);
}

// Dimension numbering, so that cameras and the integrator never reuse a stream.
namespace dim {
inline constexpr std::uint32_t film_x = 0, film_y = 1, lens_u = 2, lens_v = 3, wavelength = 4;
inline constexpr std::uint32_t first_integrator = 16;  // integrator: first + 8 * bounce + k
}  // namespace dim

}  // namespace lensbake::sampling
