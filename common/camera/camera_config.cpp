#include "common/camera/camera_config.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace lensbake::camera {

namespace {

using json = nlohmann::json;
using config::describe_json;
using config::is_finite_number;
using config::JsonFields;

}  // namespace

// --- camera and film ----------------------------------------------------------------------------

CameraConfig read_camera_config(JsonFields& f, const std::string& scene_dir) {
    CameraConfig c;
    if (const auto type = f.choice("type", kCameraTypeNames, std::nullopt)) c.type = *type;
    if (f.has("lens"))
        c.lens_path = f.required_file("lens", scene_dir);
    else
        f.get("lens");
    c.focus_m = f.positive("focus_m", c.focus_m);
    c.aperture_mm = f.optional_positive("aperture_mm");
    c.fstop = f.optional_positive("fstop");
    // the stop's shape (optics/aperture_shape.h); combinations are check_camera_film's
    if (f.has("aperture_blades"))
        c.aperture.blades = f.integer("aperture_blades", optics::kMinBlades, optics::kMinBlades,
                                      optics::kMaxBlades);
    else
        f.get("aperture_blades");
    if (f.has("aperture_rotation_deg"))
        c.aperture.rotation_deg = f.number("aperture_rotation_deg", 0.0);
    else
        f.get("aperture_rotation_deg");
    if (f.has("aperture_roundness"))
        c.aperture.roundness = f.fraction("aperture_roundness", 0.0);
    else
        f.get("aperture_roundness");
    if (f.has("aperture_mask"))
        c.aperture.mask_path = f.required_file("aperture_mask", scene_dir);
    else
        f.get("aperture_mask");
    if (const nlohmann::json* s = f.get("sensor_mm")) {
        if (s->is_array() && s->size() == 2 && is_finite_number((*s)[0]) &&
            is_finite_number((*s)[1]) && (*s)[0].get<double>() > 0.0 &&
            (*s)[1].get<double>() > 0.0) {
            c.sensor_width_mm = (*s)[0].get<double>();
            c.sensor_height_mm = (*s)[1].get<double>();
        } else {
            f.fail("sensor_mm", fmt::format("expected [width, height] (2 positive numbers), got {}",
                                            s->is_array() ? s->dump() : describe_json(*s)));
        }
    }
    c.focal_length_mm = f.optional_positive("focal_length_mm");
    // the bounds of config/scene_limits.h: check_camera_film checks every number again (the
    // command line's overrides too)
    c.position_m = f.vec3_within("position", c.position_m, config::kMaxCoordinate_m, "m");
    c.look_at_m = f.vec3_within("look_at", c.look_at_m, config::kMaxCoordinate_m, "m");
    c.up = f.vec3_within("up", c.up, config::kMaxDirectionComponent, "");
    if (const nlohmann::json* spectral = f.get("spectral")) {
        if (spectral->is_boolean())
            c.spectral = spectral->get<bool>();
        else
            f.fail("spectral",
                   fmt::format("expected true or false, got {}", describe_json(*spectral)));
    }
    return c;
}

FilmConfig read_film_config(JsonFields& f) {
    FilmConfig film;
    film.width = f.integer("width", film.width, 1, kMaxFilmSize);
    film.height = f.integer("height", film.height, 1, kMaxFilmSize);
    film.spp = f.integer("spp", film.spp, 1, kMaxSpp);
    film.seed = f.unsigned_integer("seed", film.seed);
    // 2^exposure scales the PNG: a bound keeps the scale (and what it scales) finite
    film.exposure_stops = f.number_in("exposure", film.exposure_stops, kExposureRange);
    return film;
}

tl::expected<void, std::string> check_camera_film(const CameraConfig& c, const FilmConfig& film,
                                                  std::string_view file) {
    const auto error = [&](std::string_view key, std::string message) {
        return tl::unexpected(fmt::format("{}: camera.{}: {}", file, key, message));
    };
    if (c.type == CameraType::realistic && c.lens_path.empty())
        return error("lens", "a realistic camera needs a lens file");
    // Every number within the bounds of config/scene_limits.h (docs/scene-format.md,
    // "Limits"), whether the scene file or the command line set it: within them no camera ray
    // can be non-finite.
    const auto out_of_range = [&](std::string_view key, double value, const config::Range& range) {
        return error(
            key, fmt::format("{}{}{} is out of range: expected {}", config::number_text(value),
                             range.unit.empty() ? "" : " ", range.unit, config::range_text(range)));
    };
    const config::Range focus{0.0, config::kMaxFocus_m, true, "m"};
    const config::Range length_mm{config::kMinCameraLength_mm, config::kMaxCameraLength_mm, false,
                                  "mm"};
    const config::Range fstop{config::kMinFstop, config::kMaxFstop, false, ""};
    if (!focus.contains(c.focus_m)) return out_of_range("focus_m", c.focus_m, focus);
    if (c.aperture_mm && !length_mm.contains(*c.aperture_mm))
        return out_of_range("aperture_mm", *c.aperture_mm, length_mm);
    if (c.fstop && !fstop.contains(*c.fstop)) return out_of_range("fstop", *c.fstop, fstop);
    if (c.focal_length_mm && !length_mm.contains(*c.focal_length_mm))
        return out_of_range("focal_length_mm", *c.focal_length_mm, length_mm);
    if (!length_mm.contains(c.sensor_width_mm))
        return out_of_range("sensor_mm", c.sensor_width_mm, length_mm);
    if (!length_mm.contains(c.sensor_height_mm))
        return out_of_range("sensor_mm", c.sensor_height_mm, length_mm);
    if (c.aperture.rotation_deg && !std::isfinite(*c.aperture.rotation_deg))
        return error("aperture_rotation_deg", "must be a finite number");
    const auto within = [](const glm::dvec3& v, double max_abs) {
        return std::abs(v.x) <= max_abs && std::abs(v.y) <= max_abs && std::abs(v.z) <= max_abs;
    };
    const auto vec_text = [](const glm::dvec3& v) {
        return fmt::format("[{}, {}, {}]", config::number_text(v.x), config::number_text(v.y),
                           config::number_text(v.z));
    };
    for (const auto& [key, p] : {std::pair{"position", c.position_m}, {"look_at", c.look_at_m}})
        if (!within(p, config::kMaxCoordinate_m))
            return error(
                key, fmt::format("{} is out of range: expected |x|, |y|, |z| <= {} m", vec_text(p),
                                 config::number_text(config::kMaxCoordinate_m)));
    if (!within(c.up, config::kMaxDirectionComponent) ||
        !(glm::length(c.up) >= config::kMinLength_m))
        return error(
            "up", fmt::format("{} is not a direction: expected |x|, |y|, |z| <= {} and "
                              "a length of at least {}",
                              vec_text(c.up), config::number_text(config::kMaxDirectionComponent),
                              config::number_text(config::kMinLength_m)));
    if (!kExposureRange.contains(film.exposure_stops))
        return tl::unexpected(fmt::format(
            "{}: film.exposure: {} stops is out of range: expected {}", file,
            config::number_text(film.exposure_stops), config::range_text(kExposureRange)));
    if (c.aperture_mm && c.fstop)
        return error("aperture_mm", "give aperture_mm or fstop, not both");
    if (c.aperture.blades && !c.aperture.mask_path.empty())
        return error("aperture_mask", "give aperture_blades or aperture_mask, not both");
    if (c.aperture.roundness && !c.aperture.mask_path.empty())
        return error("aperture_roundness", "a mask has no blades to round");
    if (c.aperture.any() && c.type != CameraType::realistic) {
        const char* key = c.aperture.blades         ? "aperture_blades"
                          : c.aperture.rotation_deg ? "aperture_rotation_deg"
                          : c.aperture.roundness    ? "aperture_roundness"
                                                    : "aperture_mask";
        return error(key, fmt::format("only the realistic camera has a diaphragm to shape (this "
                                      "camera is {})",
                                      to_string(c.type)));
    }
    if (!c.lens_path.empty() && c.focal_length_mm)
        return error("focal_length_mm",
                     "give focal_length_mm or a lens, not both (the lens fixes "
                     "the focal length)");
    const glm::dvec3 forward = c.look_at_m - c.position_m;
    if (!(glm::length(forward) > 1e-9)) return error("look_at", "must differ from position");
    const glm::dvec3 f = glm::normalize(forward);
    if (glm::length(glm::cross(f, glm::normalize(c.up))) < 1e-6)
        return error("up", "must not be zero or parallel to the view direction");
    const double sensor_aspect = c.sensor_width_mm / c.sensor_height_mm;
    const double film_aspect = static_cast<double>(film.width) / film.height;
    if (std::abs(sensor_aspect / film_aspect - 1.0) > 5e-3)
        return error("sensor_mm",
                     fmt::format("a {} x {} mm sensor does not match the {} x {} film (pixels are "
                                 "square): use [{}, {}]",
                                 c.sensor_width_mm, c.sensor_height_mm, film.width, film.height,
                                 c.sensor_width_mm, c.sensor_width_mm / film_aspect));
    return {};
}

tl::expected<CameraFilm, std::string> read_camera_film(const json& scene, const std::string& file) {
    const std::string dir = config::scene_folder(file);
    JsonFields top(scene, file, "");
    if (!top.valid()) return tl::unexpected(top.finish().error());
    CameraFilm cf;
    JsonFields camera_fields = top.object("camera");
    if (!top.has("camera")) top.fail("camera", "missing (every scene needs a camera block)");
    if (!top.ok()) return tl::unexpected(top.finish().error());
    cf.camera = read_camera_config(camera_fields, dir);
    if (auto done = camera_fields.finish(); !done) return tl::unexpected(done.error());
    JsonFields film_fields = top.object("film");
    if (!top.ok()) return tl::unexpected(top.finish().error());
    cf.film = read_film_config(film_fields);
    if (auto done = film_fields.finish(); !done) return tl::unexpected(done.error());
    // without sensor_mm: 36 mm wide, the film's aspect (square pixels)
    if (!scene["camera"].contains("sensor_mm")) sensor_follows_film(cf.camera, cf.film);
    if (auto checked = check_camera_film(cf.camera, cf.film, file); !checked)
        return tl::unexpected(checked.error());
    return cf;
}

tl::expected<CameraFilm, std::string> load_camera_film(const std::string& scene_path) {
    // Imported formats are the renderer's (render/import/): name the way from here
    std::string ext = std::filesystem::path(scene_path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext == ".pbrt" || ext == ".gltf" || ext == ".glb")
        return tl::unexpected(fmt::format(
            "{}: --scene takes a native scene (.json); write one with `render convert {} --out "
            "SCENE.json`, or give the camera as options (--lens, --focus, --width, ...)",
            scene_path, scene_path));
    auto parsed = config::load_json(scene_path);
    if (!parsed) return tl::unexpected(parsed.error());
    return read_camera_film(*parsed, scene_path);
}

void sensor_follows_film(CameraConfig& camera, const FilmConfig& film) {
    camera.sensor_height_mm = camera.sensor_width_mm * film.height / film.width;
}

LensSetup lens_setup(const CameraConfig& c, const FilmConfig& film) {
    LensSetup s;
    s.lens_path = c.lens_path;
    s.focus_m = c.focus_m;
    s.aperture_mm = c.aperture_mm;
    s.fstop = c.fstop;
    s.sensor_width_mm = c.sensor_width_mm;
    s.sensor_height_mm = c.sensor_height_mm;
    s.width = film.width;
    s.height = film.height;
    s.aperture = c.aperture;
    s.spectral = c.spectral && c.type == CameraType::realistic;
    return s;
}

}  // namespace lensbake::camera
