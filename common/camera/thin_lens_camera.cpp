#include "common/camera/thin_lens_camera.h"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "common/sampling/random.h"

namespace lensbake::camera {

tl::expected<ThinLensCamera, std::string> make_thin_lens_camera(double focal_length_mm,
                                                                double fstop, double focus_m,
                                                                double sensor_width_mm,
                                                                double sensor_height_mm, int width,
                                                                int height) {
    const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
    if (!positive(focal_length_mm))
        return tl::unexpected(
            fmt::format("thin lens: focal length must be positive, got {} mm", focal_length_mm));
    if (!positive(fstop))
        return tl::unexpected(fmt::format("thin lens: f-number must be positive, got {}", fstop));
    const double total_mm = focus_m * 1000.0;
    // s_o + s_i = D with 1/f = 1/s_o + 1/s_i: s_i^2 - D s_i + f D = 0, real roots need D >= 4f
    if (!positive(focus_m) || total_mm < 4.0 * focal_length_mm)
        return tl::unexpected(fmt::format(
            "thin lens: cannot focus at {} m with f = {} mm (the closest focus is 4f = {} m)",
            focus_m, focal_length_mm, 4e-3 * focal_length_mm));
    ThinLensCamera c;
    c.focal_length_mm = focal_length_mm;
    c.aperture_radius_mm = focal_length_mm / (2.0 * fstop);
    // the small root (sensor near the focal plane), written without cancellation
    const double root = std::sqrt(total_mm * total_mm - 4.0 * focal_length_mm * total_mm);
    c.image_distance_mm = 2.0 * focal_length_mm * total_mm / (total_mm + root);
    c.object_distance_mm = total_mm - c.image_distance_mm;
    c.sensor_width_mm = sensor_width_mm;
    c.sensor_height_mm = sensor_height_mm;
    c.width = width;
    c.height = height;
    return c;
}

void thin_lens_rays(const ThinLensCamera& c, std::uint64_t seed, int x, int y,
                    std::uint32_t sample_begin, int count, CameraRay* out) {
    const auto pixel = static_cast<std::uint32_t>(y) * static_cast<std::uint32_t>(c.width) +
                       static_cast<std::uint32_t>(x);
    const double scale = c.object_distance_mm / c.image_distance_mm;  // sensor -> focus plane
    for (int k = 0; k < count; ++k) {
        const sampling::SampleKey key{seed, pixel, sample_begin + static_cast<std::uint32_t>(k)};
        const double u = (x + sampling::uniform(key, sampling::dim::film_x)) / c.width;
        const double v = (y + sampling::uniform(key, sampling::dim::film_y)) / c.height;
        // the chief ray through the lens centre meets the focus plane at -p_sensor * s_o / s_i
        const double fx = (u - 0.5) * c.sensor_width_mm * scale;
        const double fy = -(v - 0.5) * c.sensor_height_mm * scale;
        const double fz = -c.object_distance_mm;
        // uniform point on the aperture disc (polar map: r = R sqrt(xi))
        const double r =
            c.aperture_radius_mm * std::sqrt(sampling::uniform(key, sampling::dim::lens_u));
        const double phi = 2.0 * std::numbers::pi * sampling::uniform(key, sampling::dim::lens_v);
        const double lx = r * std::cos(phi), ly = r * std::sin(phi);
        const double dx = fx - lx, dy = fy - ly, dz = fz;
        const double inv_len = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz);
        out[k] =
            CameraRay{glm::vec3(static_cast<float>(lx), static_cast<float>(ly), 0.0f),
                      glm::vec3(static_cast<float>(dx * inv_len), static_cast<float>(dy * inv_len),
                                static_cast<float>(dz * inv_len)),
                      1.0f, 0.0f};
    }
}

}  // namespace lensbake::camera
