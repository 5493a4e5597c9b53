#include "common/camera/camera_overrides.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/config/search_path.h"

namespace lensbake::camera {

namespace {

// A file named on the command line: the working folder, then the lens search path.
tl::expected<std::string, std::string> resolve_option_file(const std::string& given,
                                                           std::string_view option) {
    std::string resolved = config::resolve_data_path(given, ".");
    if (resolved.empty())
        return tl::unexpected(fmt::format("{}: file not found: \"{}\" (looked in {})", option,
                                          given, config::describe_search_path(".")));
    return resolved;
}

}  // namespace

tl::expected<std::vector<std::string>, std::string> apply_overrides(CameraConfig& cam,
                                                                    FilmConfig& film,
                                                                    const CameraOverrides& c,
                                                                    const FilmOverrides& f,
                                                                    std::string_view file) {
    std::vector<std::string> notes;

    // --- the film ---------------------------------------------------------------------------
    const int old_width = film.width, old_height = film.height;
    if (f.width && !f.height) {
        film.width = *f.width;
        film.height = std::clamp(
            static_cast<int>(std::lround(static_cast<double>(*f.width) * old_height / old_width)),
            1, kMaxFilmSize);
        if (film.height != old_height)
            notes.push_back(fmt::format("--width {}: height {}, keeping the film's aspect",
                                        film.width, film.height));
    } else if (f.height && !f.width) {
        film.height = *f.height;
        film.width = std::clamp(
            static_cast<int>(std::lround(static_cast<double>(*f.height) * old_width / old_height)),
            1, kMaxFilmSize);
        if (film.width != old_width)
            notes.push_back(fmt::format("--height {}: width {}, keeping the film's aspect",
                                        film.height, film.width));
    } else if (f.width && f.height) {
        film.width = *f.width;
        film.height = *f.height;
    }
    if (f.spp) film.spp = *f.spp;
    if (f.seed) film.seed = *f.seed;
    if (f.exposure_stops) {
        if (!std::isfinite(*f.exposure_stops))
            return tl::unexpected(
                fmt::format("--exposure: expected a finite number of stops, got "
                            "{}",
                            *f.exposure_stops));
        film.exposure_stops = *f.exposure_stops;
    }

    // --- the sensor: given, or its height follows a film whose aspect changed -----------------
    if (c.sensor_width_mm && c.sensor_height_mm) {
        cam.sensor_width_mm = *c.sensor_width_mm;
        cam.sensor_height_mm = *c.sensor_height_mm;
    } else if (film.width * old_height != film.height * old_width) {
        const double height_mm = cam.sensor_width_mm * film.height / film.width;
        notes.push_back(
            fmt::format("{} x {} px: the sensor is {:g} x {:g} mm (its width kept, "
                        "its height following the film's aspect)",
                        film.width, film.height, cam.sensor_width_mm, height_mm));
        cam.sensor_height_mm = height_mm;
    }

    // --- the camera and its lens --------------------------------------------------------------
    if (c.type) {
        cam.type = *c.type;
        // --camera thinlens / pinhole on a scene whose lens has a shaped stop: the shape is the
        // lens's, and goes with it (a shape given on the command line too is still an error)
        const bool shape_given =
            c.blades || !c.aperture_mask.empty() || c.aperture_rotation_deg || c.aperture_roundness;
        if (cam.type != CameraType::realistic && cam.aperture.any() && !shape_given) {
            notes.push_back(fmt::format(
                "--camera {}: the scene's aperture shape ignored (only the realistic camera has a "
                "diaphragm to shape)",
                to_string(cam.type)));
            cam.aperture = {};
        }
    }
    if (!c.lens.empty()) {
        auto lens = resolve_option_file(c.lens, "--lens");
        if (!lens) return tl::unexpected(lens.error());
        cam.lens_path = *lens;
    }
    // a lens, or the realistic camera, fixes the focal length
    if (!c.lens.empty() || cam.type == CameraType::realistic) cam.focal_length_mm.reset();
    if (c.focus_m) cam.focus_m = *c.focus_m;
    if (c.aperture_mm) cam.aperture_mm = *c.aperture_mm, cam.fstop.reset();
    if (c.fstop) cam.fstop = *c.fstop, cam.aperture_mm.reset();
    if (c.blades) cam.aperture.blades = *c.blades, cam.aperture.mask_path.clear();
    if (!c.aperture_mask.empty()) {
        auto mask = resolve_option_file(c.aperture_mask, "--aperture-mask");
        if (!mask) return tl::unexpected(mask.error());
        cam.aperture.mask_path = *mask;
        cam.aperture.blades.reset(), cam.aperture.roundness.reset();
    }
    if (c.aperture_rotation_deg) cam.aperture.rotation_deg = *c.aperture_rotation_deg;
    if (c.aperture_roundness) cam.aperture.roundness = *c.aperture_roundness;
    if (c.spectral) cam.spectral = true;

    if (auto checked = check_camera_film(cam, film, file); !checked)
        return tl::unexpected(checked.error());
    return notes;
}

}  // namespace lensbake::camera
