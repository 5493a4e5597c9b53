#include "common/camera/camera_config.h"

#include <algorithm>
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
using config::JsonFields;

bool is_finite_number(const json& v) {
    return v.is_number() && std::isfinite(v.get<double>());
}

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
    c.position_m = f.vec3("position", c.position_m);
    c.look_at_m = f.vec3("look_at", c.look_at_m);
    c.up = f.vec3("up", c.up);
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
    film.exposure_stops = f.number("exposure", film.exposure_stops);
    return film;
}

tl::expected<void, std::string> check_camera_film(const CameraConfig& c, const FilmConfig& film,
                                                  std::string_view file) {
    const auto error = [&](std::string_view key, std::string message) {
        return tl::unexpected(fmt::format("{}: camera.{}: {}", file, key, message));
    };
    if (c.type == CameraType::realistic && c.lens_path.empty())
        return error("lens", "a realistic camera needs a lens file");
    if (!std::isfinite(c.focus_m) && c.type == CameraType::thin_lens)
        return error("focus_m", "a thin lens cannot focus at infinity here (give a distance)");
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
    if (!(glm::length(c.up) > 1e-9) || glm::length(glm::cross(f, glm::normalize(c.up))) < 1e-6)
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
