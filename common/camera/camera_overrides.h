#pragma once
// The one way a camera set-up is changed after its scene file (or its defaults) is read: the
// command line's lens and film options, in `render`, `render bench`, `bake cache` and
// `bake inspect` alike. apply_overrides owns the rules that tie the values together:
// - aperture_mm and fstop exclude each other: setting one clears the other; blades and a mask
//   likewise (a mask also clears the blades' roundness);
// - a lens (or the realistic camera) fixes the focal length: focal_length_mm is cleared;
// - the film keeps its aspect when only --width or only --height is given (the other follows,
//   rounded); when both change the aspect, the sensor's height follows the film's aspect
//   (pixels are square), keeping its width, and a note says so; an explicit --sensor must then
//   match the film, as a scene's sensor_mm must;
// - file names given on the command line resolve against the working folder, then the lens
//   search path (config/search_path.h).
// Values are range-checked where they are declared (camera_options.h); this checks what only
// the values together decide (check_camera_film), so that no combination reaches the renderer.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/camera/camera_config.h"

namespace lensbake::camera {

struct CameraOverrides {
    std::optional<CameraType> type;
    std::string lens;  // as given; resolved by apply_overrides
    std::optional<double> focus_m;
    std::optional<double> aperture_mm;
    std::optional<double> fstop;
    std::optional<double> sensor_width_mm, sensor_height_mm;  // --sensor WxH: both or neither
    std::optional<int> blades;
    std::optional<double> aperture_rotation_deg;
    std::optional<double> aperture_roundness;
    std::string aperture_mask;  // as given
    bool spectral = false;      // a flag: turns spectral tracing on, never off
};

struct FilmOverrides {
    std::optional<int> width, height;
    std::optional<int> spp;
    std::optional<std::uint64_t> seed;
    std::optional<double> exposure_stops;
};

// Applies the overrides to a camera and film read from a scene (or defaults), then checks the
// result (check_camera_film). Returns the notes worth telling the user (what an override did
// to another value), or the first error, naming the option ("--lens: file not found: ...").
// `file` names the scene in errors about its own values.
tl::expected<std::vector<std::string>, std::string> apply_overrides(CameraConfig& camera,
                                                                    FilmConfig& film,
                                                                    const CameraOverrides& c,
                                                                    const FilmOverrides& f,
                                                                    std::string_view file);

}  // namespace lensbake::camera
