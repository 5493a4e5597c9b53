// Relative illumination across the image: the sensor irradiance of a uniform radiance, as the
// realistic camera sees it, against the sensor radius, next to the cos^4 law of the chief ray.
// Irradiance by quadrature (not by the camera's sampler): midpoints of a fine lattice over the
// square where rays can leave the rear element, cos^4(theta) / dz^2 dA for each ray that passes.
//
//   build/bin/lens_falloff [--lens FILE] [--focus M] [--fstop F ...] [--svg OUT.svg]
//
// Prints a Markdown table (radius, irradiance relative to the centre for each f-number, cos^4)
// and writes the curves as an SVG plot.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "common/camera/live_lens.h"
#include "common/config/cli.h"

using namespace lensbake;

namespace {

double irradiance(const camera::LiveLens& lens, double r_mm, int n) {
    const double e = lens.probe_extent_mm;
    const double cell = 2.0 * e / n;
    const double dz = lens.sampling_plane_z_mm - lens.sensor_z_mm;
    double sum = 0.0;
    optics::RayBatch batch;
    for (int j = 0; j < n; ++j) {
        const double qy = -e + (j + 0.5) * cell;
        for (int begin = 0; begin < n; begin += optics::kTraceBatch) {
            const int count = std::min(optics::kTraceBatch, n - begin);
            for (int k = 0; k < count; ++k) {
                const double qx = -e + (begin + k + 0.5) * cell;
                batch.ox[k] = r_mm, batch.oy[k] = 0.0, batch.oz[k] = lens.sensor_z_mm;
                batch.dx[k] = qx - r_mm, batch.dy[k] = qy, batch.dz[k] = dz;
            }
            optics::trace_batch_to_object(lens.trace_lens, batch, count);
            for (int k = 0; k < count; ++k) {
                if (batch.reason[k] != optics::Blocked::none) continue;
                const double qx = -e + (begin + k + 0.5) * cell;
                const double cos2 = dz * dz / ((qx - r_mm) * (qx - r_mm) + qy * qy + dz * dz);
                sum += cos2 * cos2;
            }
        }
    }
    return sum * cell * cell / (dz * dz);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"relative illumination (vignetting) of a lens across the image"};
    std::string lens_path = "lenses/double-gauss-50mm.lens";
    double focus_m = 5.0;
    std::vector<double> fstops{0.0, 4.0, 8.0};  // 0 = as in the lens file
    std::string svg_path;
    int lattice = 768;
    app.add_option("--lens", lens_path, "lens file");
    app.add_option("--focus", focus_m, "focus distance from the sensor, m");
    app.add_option("--fstop", fstops, "f-numbers (0 = the lens file's aperture)");
    app.add_option("--svg", svg_path, "write the curves as SVG");
    app.add_option("--lattice", lattice, "quadrature points per side");
    if (const auto done = lensbake::config::parse_command_line(app, argc, argv, "lens_falloff"))
        return *done;

    constexpr int kRadii = 25;
    std::vector<std::vector<double>> curves;
    std::vector<std::string> names;
    double field_mm = 0.0, exit_pupil_dz = 0.0;
    for (double f : fstops) {
        camera::LensSetup s;
        s.lens_path = lens_path;
        s.focus_m = focus_m;
        if (f > 0.0) s.fstop = f;
        auto lens = camera::make_live_lens(s);
        if (!lens) {
            fmt::print(stderr, "lens_falloff: {}\n", lens.error());
            return 1;
        }
        field_mm = lens->field_radius_mm;
        exit_pupil_dz = lens->sensor_z_mm - lens->optics.exit_pupil_z_mm;
        names.push_back(fmt::format("f/{:.3g}", lens->optics.f_number));
        std::vector<double> curve;
        const double e0 = irradiance(*lens, 0.0, lattice);
        for (int i = 0; i < kRadii; ++i)
            curve.push_back(irradiance(*lens, field_mm * i / (kRadii - 1), lattice) / e0);
        curves.push_back(curve);
    }
    // cos^4 of the paraxial chief ray, from the centre of the exit pupil
    std::vector<double> cos4;
    for (int i = 0; i < kRadii; ++i) {
        const double t = std::atan(field_mm * i / (kRadii - 1) / exit_pupil_dz);
        cos4.push_back(std::pow(std::cos(t), 4));
    }

    fmt::print("| sensor radius mm |");
    for (const auto& n : names) fmt::print(" {} |", n);
    fmt::print(" cos^4 |\n|---|");
    for (size_t k = 0; k <= names.size(); ++k) fmt::print("---|");
    fmt::print("\n");
    for (int i = 0; i < kRadii; i += 2) {
        fmt::print("| {:.2f} |", field_mm * i / (kRadii - 1));
        for (const auto& c : curves) fmt::print(" {:.3f} |", c[i]);
        fmt::print(" {:.3f} |\n", cos4[i]);
    }

    if (!svg_path.empty()) {
        const double w = 640, h = 400, l = 60, b = 50, t = 30, rm = 120;
        auto px = [&](double r) { return l + (w - l - rm) * r / field_mm; };
        auto py = [&](double v) { return h - b - (h - b - t) * v / 1.05; };
        const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b"};
        std::string svg = fmt::format(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" "
            "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
            "fill=\"white\"/>\n",
            w, h);
        svg += fmt::format(
            "<text x=\"{}\" y=\"18\">Relative illumination, {} focused at {} m"
            "</text>\n",
            l, lens_path, focus_m);
        for (int k = 0; k <= 10; k += 2) {
            const double v = k / 10.0;
            svg += fmt::format(
                "<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" "
                "stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1f}\" "
                "text-anchor=\"end\">{:.1f}</text>\n",
                l, py(v), w - rm, py(v), l - 6, py(v) + 4, v);
        }
        for (int k = 0; k <= 4; ++k) {
            const double r = field_mm * k / 4;
            svg += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{:.1f}</text>\n",
                               px(r), h - b + 16, r);
        }
        svg += fmt::format(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">sensor radius (mm); "
            "the right end is the sensor corner</text>\n",
            (l + w - rm) / 2, h - 12);
        auto polyline = [&](const std::vector<double>& c, const char* colour, const char* dash) {
            std::string pts;
            for (int i = 0; i < kRadii; ++i)
                pts += fmt::format("{:.1f},{:.1f} ", px(field_mm * i / (kRadii - 1)), py(c[i]));
            return fmt::format(
                "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"2\" "
                "stroke-dasharray=\"{}\" points=\"{}\"/>\n",
                colour, dash, pts);
        };
        for (size_t k = 0; k < curves.size(); ++k) {
            svg += polyline(curves[k], colours[k % 5], "none");
            svg += fmt::format("<text x=\"{}\" y=\"{}\" fill=\"{}\">{}</text>\n", w - rm + 10,
                               t + 20 + 18 * static_cast<double>(k), colours[k % 5], names[k]);
        }
        svg += polyline(cos4, "#555", "6,4");
        svg += fmt::format("<text x=\"{}\" y=\"{}\" fill=\"#555\">cos^4 (chief ray)</text>\n",
                           w - rm + 10, t + 20 + 18 * static_cast<double>(curves.size()));
        svg += "</svg>\n";
        std::ofstream(svg_path) << svg;
    }
    return 0;
}
