#include "render/camera/scene_camera.h"

#include <fmt/format.h>

#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"

namespace lensbake::render {

namespace {

// Focal length and f-number of a lens file, as a thin lens or pinhole stands in for it.
struct LensEquivalent {
    double efl_mm = 0.0;
    double f_number = 0.0;
};

tl::expected<LensEquivalent, std::string> lens_equivalent(const camera::CameraConfig& c) {
    auto lens = optics::load_lens(c.lens_path);
    if (!lens) return tl::unexpected(lens.error());
    auto optics = optics::analyze(*lens);
    if (!optics) return tl::unexpected(optics.error());
    LensEquivalent eq{optics->efl_mm, optics->f_number};
    if (c.aperture_mm) {
        auto stopped = optics::with_diaphragm_diameter(*lens, *c.aperture_mm);
        if (!stopped) return tl::unexpected(stopped.error());
        auto stopped_optics = optics::analyze(*stopped);
        if (!stopped_optics) return tl::unexpected(stopped_optics.error());
        eq.f_number = stopped_optics->f_number;
    }
    return eq;
}

}  // namespace

tl::expected<SceneCamera, std::string> make_scene_camera(const camera::CameraConfig& c,
                                                         const camera::FilmConfig& film,
                                                         std::string_view file,
                                                         const LensSourceOptions& lens_options) {
    if (auto checked = camera::check_camera_film(c, film, file); !checked)
        return tl::unexpected(checked.error());
    const auto error = [&](std::string_view key, const std::string& message) {
        return tl::unexpected(fmt::format("{}: camera.{}: {}", file, key, message));
    };
    SceneCamera sc;
    sc.mode = camera::to_string(c.type);

    std::optional<LensEquivalent> eq;
    if (c.type != camera::CameraType::realistic && !c.lens_path.empty()) {
        auto found = lens_equivalent(c);
        if (!found) return error("lens", found.error());
        eq = *found;
    }
    const double f_mm = c.focal_length_mm ? *c.focal_length_mm
                        : eq              ? eq->efl_mm
                                          : camera::kDefaultFocalLengthMm;
    double sensor_z_mm = 0.0;
    switch (c.type) {
        case camera::CameraType::pinhole: {
            camera::PinholeCamera p{f_mm, c.sensor_width_mm, c.sensor_height_mm, film.width,
                                    film.height};
            sensor_z_mm = camera::sensor_z_mm(p);
            sc.description = fmt::format("f = {:.4g} mm", f_mm);
            sc.model = p;
            break;
        }
        case camera::CameraType::thin_lens: {
            double fstop = 0.0;
            if (c.fstop)
                fstop = *c.fstop;
            else if (eq)
                fstop = eq->f_number;
            else if (c.aperture_mm)
                fstop = f_mm / *c.aperture_mm;
            else
                return error("fstop",
                             "a thin lens needs fstop or aperture_mm (or a lens to take "
                             "them from)");
            auto t = camera::make_thin_lens_camera(f_mm, fstop, c.focus_m, c.sensor_width_mm,
                                                   c.sensor_height_mm, film.width, film.height);
            if (!t) return error("focus_m", t.error());
            sensor_z_mm = camera::sensor_z_mm(*t);
            sc.description =
                fmt::format("f = {:.4g} mm, f/{:.3g}, focus {:.4g} m", f_mm, fstop, c.focus_m);
            sc.model = *t;
            break;
        }
        case camera::CameraType::realistic: {
            auto source =
                make_lens_source(camera::lens_setup(c, film), film.spp, film.seed, lens_options);
            if (!source) return error("lens", source.error());
            const camera::LiveLens& lens = *source->live;
            sensor_z_mm = lens.sensor_z_mm;
            const bool cached = source->source == LensRaySource::cached;
            sc.mode = fmt::format("realistic {}", cached ? "cached" : "live");
            if (source->plan != camera::SamplePlan::pixel)
                sc.mode += fmt::format(", {} plan", camera::to_string(source->plan));
            sc.description = fmt::format("{}, f = {:.4g} mm, f/{:.3g}, focus {:.4g} m", c.lens_path,
                                         lens.optics.efl_mm, lens.optics.f_number, c.focus_m);
            sc.notes = std::move(source->notes);
            if (c.spectral)
                sc.notes.push_back(
                    lens.spectral
                        ? std::string("spectral: each sample at its own wavelength "
                                      "(docs/spectral.md)")
                        : fmt::format("spectral: {} has no dispersion data (no V_d or glass=): "
                                      "rendering RGB",
                                      c.lens_path));
            sc.model = std::move(*source);
            break;
        }
    }
    if (c.type != camera::CameraType::realistic) {
        if (lens_options.cache_given && lens_options.cache != "off")
            sc.notes.push_back(
                fmt::format("--cache {} ignored: only the realistic camera traces a "
                            "lens that a cache could hold",
                            lens_options.cache));
        if (lens_options.plan_given && lens_options.plan != camera::SamplePlan::pixel)
            sc.notes.push_back(
                fmt::format("--plan {} ignored: sample plans are the realistic "
                            "camera's",
                            camera::to_string(lens_options.plan)));
        if (c.spectral)
            sc.notes.push_back(
                fmt::format("spectral ignored: only the realistic camera has a lens that "
                            "disperses (this camera is {}): rendering RGB",
                            camera::to_string(c.type)));
    }
    sc.frame = camera::make_camera_frame(c.position_m, c.look_at_m, c.up, sensor_z_mm);
    return sc;
}

std::string cache_summary(const SceneCamera& camera) {
    if (const auto* source = std::get_if<LensSource>(&camera.model))
        return lens_cache_summary(*source);
    return "n/a";
}

void plan_camera_pass(const SceneCamera& camera, const std::vector<std::uint8_t>& live) {
    if (const auto* source = std::get_if<LensSource>(&camera.model)) plan_lens_pass(*source, live);
}

tl::expected<bool, std::string> prepare_rerender(SceneCamera& camera) {
    if (auto* source = std::get_if<LensSource>(&camera.model))
        return complete_lens_for_rerender(*source);
    return false;
}

}  // namespace lensbake::render
