// The realistic camera in rendered images: a point at the focus distance images to a spot no
// larger than the lens's own spot, where the paraxial magnification puts it; a point off the
// focus plane images to a disc of the paraxially predicted diameter.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "common/camera/live_lens.h"
#include "common/optics/trace.h"
#include "render/frame/renderer.h"
#include "render/camera/scene_camera.h"
#include "render/scene/scene_file.h"

using namespace lensbake;

namespace {

const std::string kLens = "lenses/double-gauss-50mm.lens";

image::Image render_text(const std::string& text) {
    auto scene = render::parse_scene(text, "test.json");
    INFO(text);
    REQUIRE(scene);
    auto cam = render::make_scene_camera(scene->camera, scene->film, scene->file);
    REQUIRE(cam);
    render::RenderOptions options;
    options.threads = 2;
    auto result = render::render(*scene, *cam, options);
    REQUIRE(result);
    return std::move(result->image);
}

// The camera the scene below sets up, built here on its own so that its paraxial optics and
// sensor position can be read (make_live_lens is deterministic).
camera::LiveLens lens_for(double focus_m, double sensor_mm, int pixels) {
    camera::LensSetup s;
    s.lens_path = std::string(LENSBAKE_SOURCE_DIR) + "/" + kLens;
    s.focus_m = focus_m;
    s.sensor_width_mm = sensor_mm;
    s.sensor_height_mm = sensor_mm;
    s.width = pixels;
    s.height = pixels;
    auto lens = camera::make_live_lens(s);
    REQUIRE(lens);
    return std::move(*lens);
}

// A scene: camera at the origin looking down -z, one emissive sphere, nothing else.
std::string emitter_scene(double focus_m, double sensor_mm, int pixels, int spp, double x_m,
                          double y_m, double distance_m, double radius_m) {
    return fmt::format(R"({{
        "camera": {{"type": "realistic", "lens": "{}", "focus_m": {}, "sensor_mm": [{}, {}],
                    "position": [0, 0, 0], "look_at": [0, 0, -1]}},
        "film": {{"width": {}, "height": {}, "spp": {}, "seed": 11}},
        "materials": {{"glow": {{"type": "emissive", "radiance": 1}}}},
        "shapes": [{{"type": "sphere", "center": [{}, {}, {}], "radius": {}, "material": "glow"}}]}})",
                       kLens, focus_m, sensor_mm, sensor_mm, pixels, pixels, spp, x_m, y_m,
                       -distance_m, radius_m);
}

}  // namespace

TEST_CASE("render lens: a point at the focus distance lands where the magnification says, "
          "as sharp as the lens allows",
          "[render][camera]") {
    const double focus_m = 3.0, sensor_mm = 3.0;
    const int pixels = 301;
    const double pixel_mm = sensor_mm / pixels;
    // the object: 80 mm right of and 50 mm below the axis, in the plane of focus
    const double x_m = 0.08, y_m = -0.05, radius_m = 0.0003;
    const camera::LiveLens lens = lens_for(focus_m, sensor_mm, pixels);
    auto focus = optics::focus(lens.optics, focus_m);
    REQUIRE(focus);
    const double m = std::abs(focus->magnification);

    // The lens's own spot: the object point traced exactly across the whole entrance pupil
    // region onto the sensor, RMS radius about the spot's centroid.
    const optics::TraceLens<double> trace = optics::make_trace_lens<double>(lens.prescription);
    // lens space: camera -z is lens -z, camera x right = lens x, y up = lens y
    const glm::dvec3 object(x_m * 1000.0, y_m * 1000.0, focus->object_z_mm);
    std::vector<glm::dvec2> hits;
    const double front_r = 0.5 * lens.prescription.surfaces.front().aperture_diameter_mm;
    for (int j = -200; j <= 200; ++j)
        for (int i = -200; i <= 200; ++i) {
            const glm::dvec3 target(front_r * i / 200.0, front_r * j / 200.0, 0.0);
            auto r = optics::trace_to_image(trace, {object, target - object});
            if (!r.passed()) continue;
            const double t = (lens.sensor_z_mm - r.ray.o.z) / r.ray.d.z;
            hits.emplace_back(r.ray.o.x + t * r.ray.d.x, r.ray.o.y + t * r.ray.d.y);
        }
    REQUIRE(hits.size() > 1000);
    glm::dvec2 mean(0.0);
    for (const auto& h : hits) mean += h;
    mean /= static_cast<double>(hits.size());
    double spot2 = 0.0;
    for (const auto& h : hits) spot2 += glm::dot(h - mean, h - mean);
    spot2 /= static_cast<double>(hits.size());

    const image::Image im = render_text(
        emitter_scene(focus_m, sensor_mm, pixels, 256, x_m, y_m, focus_m, radius_m));
    double sum = 0.0, sx = 0.0, sy = 0.0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const double v = im.at(x, y).r;
            sum += v, sx += v * (x + 0.5), sy += v * (y + 0.5);
        }
    REQUIRE(sum > 0.0);
    const double cx = sx / sum, cy = sy / sum;
    double r2 = 0.0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const double dx = (x + 0.5 - cx) * pixel_mm, dy = (y + 0.5 - cy) * pixel_mm;
            r2 += im.at(x, y).r * (dx * dx + dy * dy);
        }
    r2 /= sum;
    // upright image: right of the axis -> right of the centre, below -> below (y down)
    const double expected_x = 0.5 * pixels + x_m * 1000.0 * m / pixel_mm;
    const double expected_y = 0.5 * pixels - y_m * 1000.0 * m / pixel_mm;
    // what may widen the image beyond the lens's spot: the pixel, twice (the sensor point is
    // jittered over it, p^2 / 12 per axis, and the moments are taken at pixel centres, another
    // p^2 / 12 per axis) and the source's own image
    const double allowed2 = spot2 + pixel_mm * pixel_mm / 3.0 + std::pow(radius_m * 1000 * m, 2);
    CAPTURE(cx, cy, expected_x, expected_y, std::sqrt(spot2), std::sqrt(r2), std::sqrt(allowed2));
    // position: the paraxial magnification, to within the spot's own size plus a pixel
    // (distortion of the real lens moves the centroid a little off the paraxial prediction)
    const double tolerance_px = 1.0 + std::sqrt(spot2) / pixel_mm;
    CHECK(std::abs(cx - expected_x) < tolerance_px);
    CHECK(std::abs(cy - expected_y) < tolerance_px);
    CHECK(r2 <= 1.1 * allowed2);
}

TEST_CASE("render lens: a point off the focus plane images to the paraxial blur disc",
          "[render][camera]") {
    const double focus_m = GENERATE(3.0, 1.2);
    const double object_m = 0.6, sensor_mm = 4.0;
    const int pixels = 100;
    const double pixel_mm = sensor_mm / pixels;
    const camera::LiveLens lens = lens_for(focus_m, sensor_mm, pixels);
    const optics::GaussianOptics& g = lens.optics;
    // paraxial blur disc: the exit pupil's cone toward the object's image, cut by the sensor
    const double object_z = lens.sensor_z_mm - object_m * 1000.0;
    const double image_z = optics::paraxial_image_z_mm(g, object_z);
    const double blur_radius_mm = g.exit_pupil_radius_mm * std::abs(lens.sensor_z_mm - image_z) /
                                  std::abs(image_z - g.exit_pupil_z_mm);
    // a source whose sharp image is small against the disc; the half-maximum of the disc's
    // edge, a disc convolved with that small image, stays at the disc's own radius
    const double source_m = 0.0012;
    const image::Image im =
        render_text(emitter_scene(focus_m, sensor_mm, pixels, 1024, 0, 0, object_m, source_m));

    // azimuthally averaged profile around the image centre, in bins of half a pixel
    const int bins = pixels;
    std::vector<double> sum(bins, 0.0), count(bins, 0.0);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            const double r = std::hypot(x + 0.5 - 0.5 * pixels, y + 0.5 - 0.5 * pixels);
            const int b = static_cast<int>(r * 2.0);
            if (b >= bins) continue;
            sum[b] += im.at(x, y).r;
            count[b] += 1.0;
        }
    std::vector<double> profile(bins, 0.0);
    for (int b = 0; b < bins; ++b) profile[b] = count[b] > 0 ? sum[b] / count[b] : 0.0;
    // the plateau: the mean over the inner half of the predicted disc
    const int inner = static_cast<int>(blur_radius_mm / pixel_mm);  // bins of half a pixel
    double plateau = 0.0;
    for (int b = 0; b < inner; ++b) plateau += profile[b];
    plateau /= inner;
    REQUIRE(plateau > 0.0);
    // where the profile falls through half the plateau (linear between bins)
    double measured_px = -1.0;
    for (int b = inner; b + 1 < bins; ++b)
        if (profile[b] >= 0.5 * plateau && profile[b + 1] < 0.5 * plateau) {
            const double f = (profile[b] - 0.5 * plateau) / (profile[b] - profile[b + 1]);
            measured_px = 0.5 * (b + 0.5 + f);
            break;
        }
    const double measured_mm = measured_px * pixel_mm;
    CAPTURE(focus_m, blur_radius_mm, measured_mm, plateau);
    REQUIRE(measured_px > 0.0);
    CHECK(measured_mm == Approx(blur_radius_mm).epsilon(0.05));
}
