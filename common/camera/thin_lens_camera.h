#pragma once
// The ideal thin lens, in camera space (camera_ray.h): the lens in the plane z = 0, the sensor
// plane at z = s_i, where 1/f = 1/s_o + 1/s_i and s_o + s_i = focus_m (sensor to the plane in
// focus). A pixel sample's sensor point is the pinhole camera's (pinhole_camera.h, with s_i in
// place of f); its ray leaves a uniformly sampled point of the aperture disc (radius f / (2N))
// toward the point of the focus plane z = -s_o that the lens centre images it onto. Weight 1:
// a uniform radiance L images to L.

#include <cstdint>
#include <string>

#include <tl/expected.hpp>

#include "common/camera/camera_ray.h"

namespace lensbake::camera {

struct ThinLensCamera {
    double focal_length_mm = 50.0;
    double aperture_radius_mm = 0.0;  // f / (2N)
    double image_distance_mm = 0.0;   // s_i: lens to sensor (the sensor's z)
    double object_distance_mm = 0.0;  // s_o: lens to the plane in focus
    double sensor_width_mm = 36.0;
    double sensor_height_mm = 24.0;
    int width = 200;  // pixels
    int height = 200;
};

// Errors: non-positive or non-finite f, N or focus, and a focus closer than 4 f (no real image).
tl::expected<ThinLensCamera, std::string> make_thin_lens_camera(double focal_length_mm,
                                                                double fstop, double focus_m,
                                                                double sensor_width_mm,
                                                                double sensor_height_mm, int width,
                                                                int height);

inline double sensor_z_mm(const ThinLensCamera& camera) {
    return camera.image_distance_mm;
}

// Camera rays for samples [sample_begin, sample_begin + count) of pixel (x, y); a pure function
// of (seed, pixel, sample index).
void thin_lens_rays(const ThinLensCamera& camera, std::uint64_t seed, int x, int y,
                    std::uint32_t sample_begin, int count, CameraRay* out);

}  // namespace lensbake::camera
