#pragma once
// The pinhole camera, in camera space (camera_ray.h): the pinhole at the origin, the sensor
// plane at z = focal_length_mm. Pixel (x, y), x to the right and y down the image, maps to the
// sensor point (-(u - 0.5) W, (v - 0.5) H, f), u = (x + jx) / width, v = (y + jy) / height (the
// same inverted point the realistic camera uses), and its ray runs from the pinhole away from
// that point, so the image comes out upright and unmirrored. Every ray has weight 1: a uniform
// radiance L images to L.

#include <cstdint>

#include "common/camera/camera_ray.h"

namespace lensbake::camera {

struct PinholeCamera {
    double focal_length_mm = 50.0;  // pinhole to sensor
    double sensor_width_mm = 36.0;
    double sensor_height_mm = 24.0;
    int width = 200;  // pixels
    int height = 200;
};

inline double sensor_z_mm(const PinholeCamera& camera) {
    return camera.focal_length_mm;
}

// Camera rays for samples [sample_begin, sample_begin + count) of pixel (x, y); a pure function
// of (seed, pixel, sample index).
void pinhole_rays(const PinholeCamera& camera, std::uint64_t seed, int x, int y,
                  std::uint32_t sample_begin, int count, CameraRay* out);

}  // namespace lensbake::camera
