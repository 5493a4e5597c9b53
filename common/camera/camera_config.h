#pragma once
// The "camera" and "film" blocks of a scene file (docs/scene-format.md), read here in common so
// that `bake cache --scene` can use them without the renderer.
//
// camera block (docs/scene-format.md has the full table)
// | key             | type        | unit | default          | meaning                          |
// |-----------------|-------------|------|------------------|----------------------------------|
// | type            | string      |      | required         | realistic, thinlens or pinhole   |
// | lens            | string      |      | none             | lens file (scene folder, then the|
// |                 |             |      |                  | project root); realistic needs it|
// | focus_m         | number > 0  | m    | 2                | sensor plane to the focus plane  |
// | aperture_mm     | number > 0  | mm   | the lens's       | diaphragm (realistic) or lens    |
// |                 |             |      |                  | (thinlens) diameter; not w/ fstop|
// | fstop           | number > 0  |      | the lens's       | f-number; not with aperture_mm   |
// | aperture_blades | int 3-64    |      | the lens's stop  | realistic: a polygonal stop of   |
// |                 |             |      |                  | this many blades (not with mask) |
// | aperture_rotation_deg | number | deg | the lens's / 0   | turns the blades or the mask     |
// | aperture_roundness | 0..1     |      | the lens's / 0   | blade curvature, 1 = the circle  |
// | aperture_mask   | string      |      | none             | a PNG stop mask, grey = trans-   |
// |                 |             |      |                  | mission (optics/aperture_shape.h)|
// | sensor_mm       | [w, h] > 0  | mm   | 36 wide, film's  | w / h must match the film's      |
// |                 |             |      | aspect           | (square pixels)                  |
// | focal_length_mm | number > 0  | mm   | lens EFL, or 50  | pinhole and thinlens only        |
// | position        | [x, y, z]   | m    | [0, 0, 0]        | the sensor centre                |
// | look_at         | [x, y, z]   | m    | [0, 0, -1]       | a point on the view axis         |
// | up              | [x, y, z]   |      | [0, 1, 0]        | not parallel to the view         |
// | spectral        | bool        |      | false            | realistic: each sample at its own|
// |                 |             |      |                  | wavelength (docs/spectral.md)    |
//
// film block
// | key      | type        | unit  | default | meaning                                        |
// |----------|-------------|-------|---------|------------------------------------------------|
// | width    | int 1-16384 | px    | 200     | image width                                    |
// | height   | int 1-16384 | px    | 200     | image height                                   |
// | spp      | int 1-1e6   |       | 16      | camera samples per pixel                       |
// | seed     | int >= 0    |       | 0       | seed of every random decision (< 2^64)         |
// | exposure | -64 .. 64   | stops | 0       | PNG output scale 2^exposure (EXR, PFM: linear) |
//
// Every number is also bounded as config/scene_limits.h says (docs/scene-format.md, "Limits");
// check_camera_film checks the bounds on whatever the blocks and the command line gave.
//
// Both blocks are read with config::JsonFields (common/config/json_fields.h), as the rest of a
// scene file is.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>
#include <tl/expected.hpp>

#include "common/camera/live_lens.h"
#include "common/config/json_fields.h"
#include "common/config/scene_limits.h"

namespace lensbake::camera {

// --- the camera and film blocks -----------------------------------------------------------------

enum class CameraType { realistic, thin_lens, pinhole };

inline constexpr config::NameTable<CameraType, 3> kCameraTypeNames{{
    {CameraType::realistic, "realistic"},
    {CameraType::thin_lens, "thinlens"},
    {CameraType::pinhole, "pinhole"},
}};

inline std::string_view to_string(CameraType type) {
    return config::name_of(kCameraTypeNames, type);
}

struct CameraConfig {
    CameraType type = CameraType::pinhole;
    std::string lens_path;              // resolved lens file; empty = none
    double focus_m = 2.0;               // sensor plane to the plane in focus
    std::optional<double> aperture_mm;  // diaphragm (realistic) / lens (thin lens) diameter
    std::optional<double> fstop;
    optics::ApertureOverrides aperture;  // the stop's shape over the lens file's (aperture_*)
    double sensor_width_mm = 36.0;
    double sensor_height_mm = 24.0;
    std::optional<double> focal_length_mm;  // pinhole / thin lens; unset = lens EFL, else 50
    glm::dvec3 position_m{0.0, 0.0, 0.0};   // the sensor centre
    glm::dvec3 look_at_m{0.0, 0.0, -1.0};
    glm::dvec3 up{0.0, 1.0, 0.0};
    bool spectral = false;  // realistic: trace each sample at its wavelength (a dispersive lens)
};

struct FilmConfig {
    int width = 200;
    int height = 200;
    int spp = 16;
    std::uint64_t seed = 0;
    double exposure_stops = 0.0;
};

inline constexpr double kDefaultFocalLengthMm = 50.0;
// film.exposure, stops: 2^64 is as far as a PNG scale needs to go either way.
inline constexpr config::Range kExposureRange{-64.0, 64.0, false, "stops"};
inline constexpr int kMaxFilmSize = 16384;  // pixels per side
inline constexpr int kMaxSpp = 1000000;

// The scene's "camera" block. `fields` is that block's reader (errors name its path).
CameraConfig read_camera_config(config::JsonFields& fields, const std::string& scene_dir);

// The scene's "film" block.
FilmConfig read_film_config(config::JsonFields& fields);

// Checks what only the blocks together (and the command line's overrides) decide: a realistic
// camera has a lens, aperture_mm and fstop are not both set, the view is not degenerate, and the
// sensor's aspect matches the film's (pixels are square). Errors: "file: camera.key: message".
tl::expected<void, std::string> check_camera_film(const CameraConfig& camera,
                                                  const FilmConfig& film, std::string_view file);

struct CameraFilm {
    CameraConfig camera;
    FilmConfig film;
};

// The "camera" (required) and "film" blocks of a parsed scene file, every key checked, then
// checked together (check_camera_film). Other top-level keys are not looked at: they are the
// renderer's. `file` names the scene in messages; relative paths start from its folder.
tl::expected<CameraFilm, std::string> read_camera_film(const nlohmann::json& scene,
                                                       const std::string& file);

// Reads a scene file's camera and film blocks (what `bake cache --scene` needs).
tl::expected<CameraFilm, std::string> load_camera_film(const std::string& scene_path);

// A sensor without an explicit size: 36 mm wide, its height the film's aspect (square pixels).
void sensor_follows_film(CameraConfig& camera, const FilmConfig& film);

// The realistic camera's lens set-up.
LensSetup lens_setup(const CameraConfig& camera, const FilmConfig& film);

}  // namespace lensbake::camera
