#include "common/camera/pinhole_camera.h"

#include <cmath>

#include "common/sampling/random.h"

namespace lensbake::camera {

void pinhole_rays(const PinholeCamera& c, std::uint64_t seed, int x, int y,
                  std::uint32_t sample_begin, int count, CameraRay* out) {
    const auto pixel = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(c.width) +
                       static_cast<std::uint32_t>(x);
    for (int k = 0; k < count; ++k) {
        const sampling::SampleKey key{seed, pixel, sample_begin + static_cast<std::uint32_t>(k)};
        const double u = (x + sampling::uniform(key, sampling::dim::film_x)) / c.width;
        const double v = (y + sampling::uniform(key, sampling::dim::film_y)) / c.height;
        // from the pinhole away from the (inverted) sensor point
        const double dx = (u - 0.5) * c.sensor_width_mm;
        const double dy = -(v - 0.5) * c.sensor_height_mm;
        const double dz = -c.focal_length_mm;
        const double inv_len = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz);
        out[k] =
            CameraRay{glm::vec3(0.0f),
                      glm::vec3(static_cast<float>(dx * inv_len), static_cast<float>(dy * inv_len),
                                static_cast<float>(dz * inv_len)),
                      1.0f, 0.0f};
    }
}

}  // namespace lensbake::camera
