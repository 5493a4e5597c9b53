#pragma once
// The integrator's random numbers for one camera sample: exactly sampling::uniform_f(key, dim)
// (common/sampling/random.h), with the part of the hash that depends only on (seed, pixel,
// sample) computed once instead of once per dimension.
//
// Dimensions: the camera uses those below sampling::dim::first_integrator; bounce b of the
// integrator uses first_integrator + b * stride + k, with k = 0, 1 for the reflection sample
// and k = 2 + 2 i, 3 + 2 i for light i (stride = 2 + 2 * light count).

#include <cstdint>

#include "common/sampling/random.h"

namespace lensbake::render {

class SampleStream {
public:
    explicit SampleStream(const sampling::SampleKey& key)
        : prefix_(sampling::mix64(sampling::mix64(key.seed + 0x9e3779b97f4a7c15ull) ^
                                  ((std::uint64_t{key.pixel} << 32) | key.sample))) {}

    // == sampling::uniform_f(key, dimension)
    float uniform(std::uint32_t dimension) const {
        const std::uint64_t h =
            sampling::mix64(prefix_ ^ (std::uint64_t{dimension} * 0x9e3779b97f4a7c15ull));
        return static_cast<float>(h >> 40) * 0x1.0p-24f;
    }

private:
    std::uint64_t prefix_;
};

}  // namespace lensbake::render
