// `bake inspect LENS [--focus M] [--aperture-mm D | --fstop F] [--json]`: the lens's paraxial
// (Gaussian) data, optics/paraxial.h: focal length, focal distances, cardinal points, aperture
// stop, pupils, f-number, track; with --focus the sensor position that focuses at M metres
// (measured from the sensor plane, like a camera's distance scale). The stop's shape (the lens
// file's, or set here) and its effective f-number: that of the circle with the same open area.
//
// | option        | unit | meaning                                                          |
// |---------------|------|------------------------------------------------------------------|
// | LENS          |      | lens file (.lens native, .dat pbrt / paper, .zmx Zemax)          |
// | --focus       | m    | object distance from the sensor plane ("inf" = infinity)         |
// | --aperture-mm | mm   | diaphragm diameter (default: as in the file)                     |
// | --fstop       |      | f-number to open or close the diaphragm to (excludes the above)  |
// | --blades      |      | a polygonal stop of N blades (3-64)                              |
// | --aperture-rotation | deg | turns the blades or the mask                              |
// | --aperture-roundness | | blade curvature: 0 straight, 1 the circle                  |
// | --aperture-mask |    | PNG stop mask, grey = transmission (excludes --blades)           |
// | --json        |      | print one JSON object (keys: see inspect_json) instead of a table|
#include <cmath>
#include <exception>
#include <memory>
#include <numbers>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <tl/expected.hpp>

#include "bake/commands.h"
#include "common/camera/camera_options.h"
#include "common/optics/aperture_shape.h"
#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"

namespace lensbake::bake {

namespace {

struct InspectArgs {
    camera::CameraOverrides overrides;  // the command line's
    // what inspect() reads, from the overrides (apply)
    std::string lens_path;
    std::optional<double> focus_m;
    std::optional<double> aperture_mm;
    std::optional<double> fstop;
    optics::ApertureOverrides aperture;
    bool json = false;
};

struct Inspection {
    optics::Prescription lens;  // with the diaphragm as requested
    optics::GaussianOptics optics;
    std::optional<optics::Focus> focus;
    double diaphragm_diameter_mm = 0.0;
    bool diaphragm_changed = false;
    optics::ApertureShape stop;  // the stop's shape at that diameter
    double open_area_fraction = 1.0;
};

// The command line's options through the one override path (camera_overrides.h): the lens
// found on the search path, the aperture options' exclusions and checks as everywhere.
tl::expected<void, std::string> apply(InspectArgs& args) {
    camera::CameraConfig cam;
    cam.type = camera::CameraType::realistic;
    camera::FilmConfig film;
    camera::sensor_follows_film(cam, film);
    // the focus is inspect's own (paraxial, infinity allowed), not a camera's set-up
    camera::CameraOverrides overrides = args.overrides;
    overrides.focus_m.reset();
    auto applied = camera::apply_overrides(cam, film, overrides, {}, "the command line");
    if (!applied) return tl::unexpected(applied.error());
    args.lens_path = cam.lens_path;
    args.focus_m = args.overrides.focus_m;
    args.aperture_mm = cam.aperture_mm;
    args.fstop = cam.fstop;
    args.aperture = cam.aperture;
    return {};
}

tl::expected<Inspection, std::string> inspect(const InspectArgs& args) {
    auto loaded = optics::load_lens(args.lens_path);
    if (!loaded) return tl::unexpected(loaded.error());
    Inspection out;
    out.lens = std::move(*loaded);

    // aperture: a diaphragm diameter, or the one that gives the f-number
    std::optional<double> diameter_mm = args.aperture_mm;
    if (args.fstop) {
        auto d = optics::diaphragm_for_fstop(out.lens, *args.fstop);
        if (!d) return tl::unexpected(d.error());
        diameter_mm = *d;
    }
    if (diameter_mm) {
        auto stopped = optics::with_diaphragm_diameter(out.lens, *diameter_mm);
        if (!stopped) return tl::unexpected(stopped.error());
        out.lens = std::move(*stopped);
        out.diaphragm_changed = true;
    }
    if (const auto d = optics::diaphragm_index(out.lens))
        out.diaphragm_diameter_mm = out.lens.surfaces[*d].aperture_diameter_mm;
    if (args.aperture.rotation_deg && !std::isfinite(*args.aperture.rotation_deg))
        return tl::unexpected(std::string("--aperture-rotation: expected a finite number"));
    auto shape = optics::apply_aperture_overrides(out.lens.stop_shape, args.aperture);
    if (!shape) return tl::unexpected(shape.error());
    out.lens.stop_shape = *shape;
    if (out.diaphragm_diameter_mm > 0.0) {
        auto compiled = optics::make_aperture_shape(*shape, out.diaphragm_diameter_mm);
        if (!compiled) return tl::unexpected(compiled.error());
        out.stop = std::move(*compiled);
        out.open_area_fraction = optics::open_area_fraction(out.stop);
    }

    auto analysed = optics::analyze(out.lens);
    if (!analysed) return tl::unexpected(analysed.error());
    out.optics = *analysed;

    if (args.focus_m) {
        auto focused = optics::focus(out.optics, *args.focus_m);
        if (!focused) return tl::unexpected(focused.error());
        out.focus = *focused;
    }
    return out;
}

// Infinite or undefined values (a telecentric pupil) become null.
nlohmann::json number(double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

std::string inspect_json(const Inspection& r) {
    const optics::GaussianOptics& g = r.optics;
    nlohmann::json j;
    j["efl_mm"] = number(g.efl_mm);
    j["bfd_mm"] = number(g.bfd_mm);
    j["ffd_mm"] = number(g.ffd_mm);
    j["front_principal_z_mm"] = number(g.front_principal_z_mm);
    j["rear_principal_z_mm"] = number(g.rear_principal_z_mm);
    j["front_focal_z_mm"] = number(g.front_focal_z_mm);
    j["rear_focal_z_mm"] = number(g.rear_focal_z_mm);
    j["stop_index"] = g.stop_index;
    j["entrance_pupil_z_mm"] = number(g.entrance_pupil_z_mm);
    j["entrance_pupil_radius_mm"] = number(g.entrance_pupil_radius_mm);
    j["exit_pupil_z_mm"] = number(g.exit_pupil_z_mm);
    j["exit_pupil_radius_mm"] = number(g.exit_pupil_radius_mm);
    j["f_number"] = number(g.f_number);
    nlohmann::json stop;
    const optics::StopShape& shape = r.stop.shape;
    constexpr const char* kinds[] = {"circle", "polygon", "mask"};
    stop["kind"] = kinds[static_cast<int>(shape.kind)];
    if (shape.kind == optics::StopShapeKind::polygon) {
        stop["blades"] = shape.blades;
        stop["roundness"] = shape.roundness;
    }
    if (shape.kind != optics::StopShapeKind::circle) stop["rotation_deg"] = shape.rotation_deg;
    if (shape.mask) stop["mask"] = shape.mask->path;
    j["stop_shape"] = stop;
    j["open_area_fraction"] = number(r.open_area_fraction);
    j["open_area_mm2"] = number(r.open_area_fraction * std::numbers::pi *
                                std::pow(0.5 * r.diaphragm_diameter_mm, 2));
    j["effective_f_number"] = number(optics::effective_f_number(g.f_number, r.open_area_fraction));
    j["total_track_mm"] = number(g.total_track_mm);
    if (r.focus) {
        j["sensor_distance_mm"] = number(r.focus->sensor_distance_mm);
        j["sensor_z_mm"] = number(r.focus->sensor_z_mm);
    }
    return j.dump(2) + "\n";  // nlohmann writes doubles so that they read back exactly
}

std::string mm(double v) {
    return std::isfinite(v) ? fmt::format("{:.4f} mm", v) : "at infinity";
}
std::string z_mm(double v) {
    return std::isfinite(v) ? fmt::format("z = {:.4f} mm", v) : "at infinity";
}

std::string inspect_text(const Inspection& r, const InspectArgs& args) {
    const optics::GaussianOptics& g = r.optics;
    const optics::Prescription& p = r.lens;
    std::string s;
    auto row = [&s](const char* what, const std::string& value) {
        s += fmt::format("  {:<34} {}\n", what, value);
    };
    s += fmt::format("lens: {}\n", p.name.empty() ? args.lens_path : p.name);
    if (!p.name.empty()) s += fmt::format("file: {}\n", args.lens_path);
    s += fmt::format("{} surfaces; lens space: first vertex at z = 0, +z toward the image\n\n",
                     p.surfaces.size());

    row("effective focal length (EFL)", mm(g.efl_mm));
    if (p.nominal_focal_length_mm > 0.0)
        row("  nominal", fmt::format("{:g} mm", p.nominal_focal_length_mm));
    row("back focal distance (BFD)", mm(g.bfd_mm) + "  (last vertex to F')");
    row("front focal distance (FFD)", mm(g.ffd_mm) + "  (F to first vertex, > 0 in front)");
    row("front principal plane P", z_mm(g.front_principal_z_mm));
    row("rear principal plane P'", z_mm(g.rear_principal_z_mm));
    row("front focal point F", z_mm(g.front_focal_z_mm));
    row("rear focal point F'", z_mm(g.rear_focal_z_mm));

    std::string stop = fmt::format("surface {}", g.stop_index);
    if (g.stop_is_diaphragm()) {
        stop += " (the diaphragm)";
    } else if (g.diaphragm_index >= 0) {
        stop += fmt::format(" (NOT the diaphragm, surface {}: surface {} limits the axial beam)",
                            g.diaphragm_index, g.stop_index);
    } else {
        stop += " (the lens has no diaphragm row)";
    }
    row("aperture stop (largest |y|/a)", stop);
    if (g.diaphragm_index >= 0)
        row("diaphragm diameter",
            mm(r.diaphragm_diameter_mm) +
                (r.diaphragm_changed ? (args.fstop ? fmt::format("  (set for f/{:g})", *args.fstop)
                                                   : "  (as requested)")
                                     : "  (as in the file)"));
    row("entrance pupil", std::isfinite(g.entrance_pupil_z_mm)
                              ? fmt::format("{}, radius {}", z_mm(g.entrance_pupil_z_mm),
                                            mm(g.entrance_pupil_radius_mm))
                              : "at infinity (telecentric in object space)");
    row("exit pupil",
        std::isfinite(g.exit_pupil_z_mm)
            ? fmt::format("{}, radius {}", z_mm(g.exit_pupil_z_mm), mm(g.exit_pupil_radius_mm))
            : "at infinity (telecentric in image space)");
    row("f-number (EFL / EP diameter)",
        std::isfinite(g.f_number) ? fmt::format("f/{:.3f}", g.f_number) : "undefined");
    if (g.diaphragm_index >= 0) {
        row("stop shape", optics::describe(r.stop.shape));
        if (!r.stop.circle) {
            const double area_mm2 = r.open_area_fraction * std::numbers::pi *
                                    std::pow(0.5 * r.diaphragm_diameter_mm, 2);
            row("open area", fmt::format("{:.4f} mm^2, {:.2f} % of the diaphragm's circle",
                                         area_mm2, 100.0 * r.open_area_fraction));
            const double n_eff = optics::effective_f_number(g.f_number, r.open_area_fraction);
            row("effective f-number (same area)",
                std::isfinite(n_eff)
                    ? fmt::format("f/{:.3f}  (exposure {:+.2f} stops against the "
                                  "circle{})",
                                  n_eff, std::log2(r.open_area_fraction),
                                  g.stop_is_diaphragm() ? ""
                                                        : "; the diaphragm is not the aperture "
                                                          "stop here, so on axis less")
                    : "undefined");
        }
    }
    const double last_thickness = p.surfaces.empty() ? 0.0 : p.surfaces.back().thickness_mm;
    row("total track", mm(g.total_track_mm) + (last_thickness == 0.0
                                                   ? "  (first to last vertex; the file leaves "
                                                     "the sensor to focusing)"
                                                   : "  (first vertex to the sensor in the file)"));
    if (r.focus) {
        const optics::Focus& f = *r.focus;
        s += "\n";
        row("focus distance (sensor to object)",
            std::isfinite(f.focus_m) ? fmt::format("{:g} m", f.focus_m) : "infinity");
        row("sensor distance (last vertex)", mm(f.sensor_distance_mm));
        row("sensor", z_mm(f.sensor_z_mm));
        row("object plane", z_mm(f.object_z_mm));
        row("magnification", fmt::format("{:.6g}", f.magnification));
    }
    return s;
}

}  // namespace

void add_inspect_command(CLI::App& app, int& exit_code) {
    auto args = std::make_shared<InspectArgs>();
    CLI::App* cmd =
        app.add_subcommand("inspect",
                           "Paraxial data of a lens: focal length, cardinal points, stop, pupils, "
                           "f-number; with --focus the sensor position");
    cmd->add_option("lens", args->overrides.lens, "Lens file (.lens, pbrt .dat or Zemax .zmx)")
        ->required();
    camera::add_camera_options(*cmd, args->overrides,
                               camera::kOptionFocus | camera::kOptionFocusAtInfinity |
                                   camera::kOptionAperture | camera::kOptionShape);
    cmd->add_flag("--json", args->json, "Print the data as one JSON object");
    cmd->callback([args, &exit_code] {
        try {
            if (auto applied = apply(*args); !applied) {
                fmt::print(stderr, "bake inspect: {}\n", applied.error());
                exit_code = 1;
                return;
            }
            const auto result = inspect(*args);
            if (!result) {
                fmt::print(stderr, "bake inspect: {}\n", result.error());
                exit_code = 1;
                return;
            }
            fmt::print("{}", args->json ? inspect_json(*result) : inspect_text(*result, *args));
        } catch (const std::exception& e) {
            fmt::print(stderr, "bake inspect: internal error: {}\n", e.what());
            exit_code = 1;
        }
    });
}

}  // namespace lensbake::bake
