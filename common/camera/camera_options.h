#pragma once
// The command line's camera and film options, declared once for every command that takes them
// (`render`, `bake cache`, `bake inspect`): the same names, help, units and checks everywhere.
// They fill CameraOverrides / FilmOverrides (camera_overrides.h), which apply_overrides applies.
//
// | option               | unit | checked                 | meaning                             |
// |----------------------|------|-------------------------|-------------------------------------|
// | --camera             |      | realistic, thinlens, pinhole | the camera model               |
// | --lens               |      | a file                  | lens file (.lens, .dat, .zmx)       |
// | --focus              | m    | > 0 (inspect: or inf)   | sensor plane to the plane in focus  |
// | --aperture-mm        | mm   | > 0 (not with --fstop)  | diaphragm (thin lens: lens) diameter|
// | --fstop              |      | > 0                     | f-number                            |
// | --sensor             | mm   | WxH, both > 0           | sensor size                         |
// | --blades             |      | 3-64 (not with a mask)  | a polygonal stop of N blades        |
// | --aperture-rotation  | deg  | finite                  | turns the blades or the mask        |
// | --aperture-roundness |      | 0-1                     | blade curvature, 1 = the circle     |
// | --aperture-mask      |      | a file                  | PNG stop mask, grey = transmission  |
// | --spectral           |      |                         | each sample at its own wavelength   |
// | --width, --height    | px   | 1-16384                 | image size (one alone keeps aspect) |
// | --spp                |      | 1-1000000               | samples per pixel                   |
// | --seed               |      | 0 .. 2^64-1             | seed of every random decision       |
// | --exposure           | stops| finite                  | PNG output scale 2^exposure         |

#include <cstdint>
#include <vector>

#include "common/camera/camera_overrides.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace lensbake::camera {

// Which of the options a command takes.
enum CameraOption : std::uint32_t {
    kOptionCamera = 1u << 0,    // --camera
    kOptionLens = 1u << 1,      // --lens
    kOptionFocus = 1u << 2,     // --focus
    kOptionAperture = 1u << 3,  // --aperture-mm, --fstop
    kOptionSensor = 1u << 4,    // --sensor
    kOptionShape = 1u << 5,  // --blades, --aperture-rotation, --aperture-roundness, --aperture-mask
    kOptionSpectral = 1u << 6,         // --spectral
    kOptionFocusAtInfinity = 1u << 7,  // --focus also takes inf (bake inspect: paraxial focus)
    kOptionsLensSetup = kOptionLens | kOptionFocus | kOptionAperture | kOptionSensor |
                        kOptionShape | kOptionSpectral,
};

enum FilmOption : std::uint32_t {
    kOptionSize = 1u << 0,      // --width, --height
    kOptionSpp = 1u << 1,       // --spp
    kOptionSeed = 1u << 2,      // --seed
    kOptionExposure = 1u << 3,  // --exposure
    kOptionsFilm = kOptionSize | kOptionSpp | kOptionSeed,
};

// Declares the chosen camera options on `app`, filling `overrides` when parsed. Returns the
// options declared (for excludes/needs between them and a command's own options).
std::vector<CLI::Option*> add_camera_options(CLI::App& app, CameraOverrides& overrides,
                                             std::uint32_t which);

std::vector<CLI::Option*> add_film_options(CLI::App& app, FilmOverrides& overrides,
                                           std::uint32_t which);

}  // namespace lensbake::camera
