#include "common/camera/camera_options.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include "common/config/cli.h"

namespace lensbake::camera {

using config::finite_number;
using config::fraction;
using config::positive_number;
using config::seed_number;

std::vector<CLI::Option*> add_camera_options(CLI::App& app, CameraOverrides& o,
                                             std::uint32_t which) {
    std::vector<CLI::Option*> added;
    const auto keep = [&](CLI::Option* option) {
        added.push_back(option);
        return option;
    };
    if (which & kOptionCamera) {
        keep(app.add_option_function<std::string>(
                    "--camera",
                    [&o](const std::string& name) { o.type = from_name(kCameraTypeNames, name); },
                    "camera model")
                 ->check(CLI::IsMember(config::names(kCameraTypeNames))));
    }
    if (which & kOptionLens)
        keep(app.add_option("--lens", o.lens, "lens file (.lens, pbrt .dat or Zemax .zmx)"));
    if (which & kOptionFocus) {
        const bool infinity = (which & kOptionFocusAtInfinity) != 0;
        keep(app.add_option("--focus", o.focus_m,
                            infinity
                                ? "focus distance from the sensor plane, metres (inf: infinity)"
                                : "focus distance from the sensor plane, metres")
                 ->check(positive_number(infinity)));
    }
    if (which & kOptionAperture) {
        CLI::Option* aperture =
            keep(app.add_option("--aperture-mm", o.aperture_mm,
                                "aperture diameter, mm (a real lens: its diaphragm)")
                     ->check(positive_number(false)));
        keep(app.add_option("--fstop", o.fstop, "f-number")
                 ->check(positive_number(false))
                 ->excludes(aperture));
    }
    if (which & kOptionSensor) {
        keep(app.add_option_function<std::string>(
            "--sensor",
            [&o](const std::string& text) {
                double w = 0.0, h = 0.0;
                char x = 0, extra = 0;
                if (std::sscanf(text.c_str(), "%lf%c%lf%c", &w, &x, &h, &extra) != 3 ||
                    (x != 'x' && x != 'X') || !(w > 0.0) || !(h > 0.0) || !std::isfinite(w) ||
                    !std::isfinite(h))
                    throw CLI::ValidationError("--sensor",
                                               fmt::format("expected WIDTHxHEIGHT in mm, both "
                                                           "positive (36x24), got \"{}\"",
                                                           text));
                o.sensor_width_mm = w;
                o.sensor_height_mm = h;
            },
            "sensor size WIDTHxHEIGHT, mm (default 36 wide, the film's aspect)"));
    }
    if (which & kOptionShape) {
        CLI::Option* blades =
            keep(app.add_option("--blades", o.blades, "diaphragm blades: a polygonal stop (3-64)")
                     ->check(CLI::Range(optics::kMinBlades, optics::kMaxBlades)));
        keep(app.add_option("--aperture-rotation", o.aperture_rotation_deg,
                            "rotation of the blades or the mask, degrees")
                 ->check(finite_number()));
        keep(app.add_option("--aperture-roundness", o.aperture_roundness,
                            "blade curvature: 0 straight, 1 the circle")
                 ->check(fraction()));
        keep(app.add_option("--aperture-mask", o.aperture_mask,
                            "PNG mask of the stop, grey = transmission")
                 ->excludes(blades));
    }
    if (which & kOptionSpectral)
        keep(app.add_flag("--spectral", o.spectral,
                          "realistic camera: each sample at its own wavelength (chromatic "
                          "aberration of a lens with dispersion; docs/spectral.md)"));
    return added;
}

std::vector<CLI::Option*> add_film_options(CLI::App& app, FilmOverrides& o, std::uint32_t which) {
    std::vector<CLI::Option*> added;
    if (which & kOptionSize) {
        added.push_back(app.add_option("--width", o.width,
                                       "image width, px (alone: the height keeps the aspect)")
                            ->check(CLI::Range(1, kMaxFilmSize)));
        added.push_back(app.add_option("--height", o.height,
                                       "image height, px (alone: the width keeps the aspect)")
                            ->check(CLI::Range(1, kMaxFilmSize)));
    }
    if (which & kOptionSpp)
        added.push_back(app.add_option("--spp", o.spp, "camera samples per pixel")
                            ->check(CLI::Range(1, kMaxSpp)));
    if (which & kOptionSeed)
        added.push_back(app.add_option("--seed", o.seed, "seed of every random decision")
                            ->check(seed_number()));
    if (which & kOptionExposure)
        added.push_back(app.add_option("--exposure", o.exposure_stops, "PNG exposure, stops")
                            ->check(finite_number()));
    return added;
}

}  // namespace lensbake::camera
