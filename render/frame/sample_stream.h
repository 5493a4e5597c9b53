#pragma once
// The integrator's random numbers for one camera sample: exactly sampling::uniform_f(key, dim)
// (common/sampling/random.h), through sampling::SampleHasher, which computes the part of the
// hash that depends only on (seed, pixel, sample) once instead of once per dimension.
//
// Dimensions: the camera uses those below sampling::dim::first_integrator; bounce b of the
// integrator uses first_integrator + b * stride + k, with k = 0, 1 for the reflection sample
// and k = 2 + 2 i, 3 + 2 i for light i (stride = 2 + 2 * light count). The path integrator adds
// k = 2 + 2 n (the choice between a BSDF's parts), 3 + 2 n (Russian roulette), 4 + 2 n and
// 5 + 2 n (a point on an emissive surface) and 6 + 2 n (which emissive surface), n lights
// (stride = 7 + 2 n).

#include <cstdint>

#include "common/sampling/random.h"

namespace lensbake::render {

class SampleStream {
public:
    explicit SampleStream(const sampling::SampleKey& key) : hasher_(key) {}

    // == sampling::uniform_f(key, dimension)
    float uniform(std::uint32_t dimension) const { return hasher_.uniform_f(dimension); }

private:
    sampling::SampleHasher hasher_;
};

}  // namespace lensbake::render
