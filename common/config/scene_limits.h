#pragma once
// The bounds on a scene file's numbers (docs/scene-format.md, "Limits"). The renderer works in
// float and Embree accepts no ray with a coordinate beyond about 1.8e18 (its FLT_LARGE), so
// every value that places geometry, the camera or light is bounded here, far inside what a
// float holds: within them no ray the renderer computes can be non-finite, and a radiance sum
// cannot overflow a float. The scene reader (render/scene/scene_file.cpp) and the camera's
// check (camera/camera_config.h check_camera_film) reject what lies outside, naming the key.

namespace lensbake::config {

// |x|, |y|, |z| of every point a scene gives (positions, centres, corners, translations, box
// corners, mesh vertices after their transform): 1000 km.
inline constexpr double kMaxCoordinate_m = 1e6;
// Radii and edge lengths, m; mesh scale factors (dimensionless) too.
inline constexpr double kMinLength_m = 1e-6;
inline constexpr double kMaxLength_m = 1e6;
// Directions (up, a plane's normal): each |component| at most this, the length at least
// kMinLength_m.
inline constexpr double kMaxDirectionComponent = 1e6;
// Camera lengths in mm: sensor sides, focal length, aperture diameter (as optics::
// max_lens_length_mm bounds a lens's).
inline constexpr double kMinCameraLength_mm = 1e-3;
inline constexpr double kMaxCameraLength_mm = 1e6;
inline constexpr double kMaxFocus_m = 1e6;
inline constexpr double kMinFstop = 0.1;
inline constexpr double kMaxFstop = 1e6;
// Radiance (W/(m^2 sr)) and intensity (W/sr) per channel, and all lights' together: a float
// holds 3.4e38, so that cos / r^2 and area factors leave room.
inline constexpr double kMaxEmission = 1e20;
// A temperature grid's largest value times temperature_scale, K.
inline constexpr double kMaxTemperature_K = 1e6;

}  // namespace lensbake::config
