#include "render/bench/plot_svg.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace lensbake::render {

namespace {

// Tableau 10: distinct, and readable on white.
constexpr std::array<const char*, 10> kColours = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2",
                                                  "#59a14f", "#edc948", "#b07aa1", "#ff9da7",
                                                  "#9c755f", "#7f7f7f"};
constexpr int kMarkerShapes = 8;

// A marker of shape `shape` centred at (x, y), radius about r px.
std::string marker(int shape, double x, double y, double r, const char* colour) {
    const auto poly = [&](std::initializer_list<std::pair<double, double>> pts) {
        std::string d;
        for (const auto& [dx, dy] : pts) d += fmt::format("{:.1f},{:.1f} ", x + dx * r, y + dy * r);
        return fmt::format(R"(<polygon points="{}" fill="{}" stroke="white" stroke-width="0.8"/>)",
                           d, colour);
    };
    switch (shape % kMarkerShapes) {
        case 0:
            return fmt::format(
                R"(<circle cx="{:.1f}" cy="{:.1f}" r="{:.1f}" fill="{}" stroke="white" )"
                R"(stroke-width="0.8"/>)",
                x, y, r, colour);
        case 1:
            return poly({{-0.9, -0.9}, {0.9, -0.9}, {0.9, 0.9}, {-0.9, 0.9}});
        case 2:
            return poly({{0.0, -1.2}, {1.1, 0.9}, {-1.1, 0.9}});
        case 3:
            return poly({{0.0, -1.3}, {1.1, 0.0}, {0.0, 1.3}, {-1.1, 0.0}});
        case 4:
            return poly({{0.0, 1.2}, {1.1, -0.9}, {-1.1, -0.9}});
        case 5:
            return fmt::format(
                R"(<path d="M{0:.1f},{1:.1f}L{2:.1f},{3:.1f}M{0:.1f},{3:.1f}L{2:.1f},{1:.1f}" )"
                R"(stroke="{4}" stroke-width="2.2" fill="none"/>)",
                x - r, y - r, x + r, y + r, colour);
        case 6:
            return fmt::format(
                R"(<path d="M{0:.1f},{1:.1f}L{2:.1f},{1:.1f}M{3:.1f},{4:.1f}L{3:.1f},{5:.1f}" )"
                R"(stroke="{6}" stroke-width="2.2" fill="none"/>)",
                x - 1.2 * r, y, x + 1.2 * r, x, y - 1.2 * r, y + 1.2 * r, colour);
        default:
            return poly({{1.1, 0.0},
                         {0.55, 0.95},
                         {-0.55, 0.95},
                         {-1.1, 0.0},
                         {-0.55, -0.95},
                         {0.55, -0.95}});
    }
}

}  // namespace

DecadeRange decade_range(double min_value, double max_value) {
    // a hair of slack so that 0.1 (stored as 0.1000000000000000055) stays in its own decade
    DecadeRange r;
    r.lo = static_cast<int>(std::floor(std::log10(min_value) + 1e-9));
    r.hi = static_cast<int>(std::ceil(std::log10(max_value) - 1e-9));
    if (r.hi <= r.lo) r.hi = r.lo + 1;
    return r;
}

std::string tick_label(double value) {
    return fmt::format("{:g}", value);
}

tl::expected<std::string, std::string> loglog_svg(const LogLogPlot& plot) {
    double x_min = std::numeric_limits<double>::infinity(), x_max = 0.0;
    double y_min = x_min, y_max = 0.0;
    std::size_t count = 0;
    for (const PlotSeries& s : plot.series)
        for (const PlotPoint& p : s.points) {
            if (!(std::isfinite(p.x) && std::isfinite(p.y) && p.x > 0.0 && p.y > 0.0))
                return tl::unexpected(fmt::format(
                    "plot \"{}\": series \"{}\": point ({}, {}) cannot be shown on log axes "
                    "(values must be finite and positive)",
                    plot.title, s.name, p.x, p.y));
            x_min = std::min(x_min, p.x), x_max = std::max(x_max, p.x);
            y_min = std::min(y_min, p.y), y_max = std::max(y_max, p.y);
            ++count;
        }
    if (count == 0) return tl::unexpected(fmt::format("plot \"{}\": no points", plot.title));

    const DecadeRange xr = decade_range(x_min, x_max), yr = decade_range(y_min, y_max);
    const double W = plot.width_px, H = plot.height_px;
    std::vector<std::string> subtitle_lines;
    for (std::size_t begin = 0; begin < plot.subtitle.size();) {
        const std::size_t end = std::min(plot.subtitle.find('\n', begin), plot.subtitle.size());
        subtitle_lines.push_back(plot.subtitle.substr(begin, end - begin));
        begin = end + 1;
    }
    const double left = 78.0, right = 250.0, bottom = 58.0;
    const double top = 48.0 + 14.0 * static_cast<double>(subtitle_lines.size());
    const double pw = W - left - right, ph = H - top - bottom;
    const auto px = [&](double x) { return left + (std::log10(x) - xr.lo) / (xr.hi - xr.lo) * pw; };
    const auto py = [&](double y) {
        return top + ph - (std::log10(y) - yr.lo) / (yr.hi - yr.lo) * ph;
    };

    std::string svg = fmt::format(
        R"(<?xml version="1.0" encoding="UTF-8"?>)"
        "\n"
        R"(<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{0}" height="{1}" )"
        R"(viewBox="0 0 {0} {1}" font-family="Helvetica, Arial, sans-serif" font-size="12">)"
        "\n",
        plot.width_px, plot.height_px);
    svg += fmt::format(R"(<rect x="0" y="0" width="{}" height="{}" fill="white"/>)"
                       "\n",
                       plot.width_px, plot.height_px);
    svg += fmt::format(R"(<text x="{:.1f}" y="22" font-size="15" font-weight="bold">{}</text>)"
                       "\n",
                       left, xml_escape(plot.title));
    for (std::size_t i = 0; i < subtitle_lines.size(); ++i)
        svg +=
            fmt::format(R"(<text x="{:.1f}" y="{:.1f}" font-size="11" fill="#555">{}</text>)"
                        "\n",
                        left, 40.0 + 14.0 * static_cast<double>(i), xml_escape(subtitle_lines[i]));

    // --- grid and ticks ------------------------------------------------------------------------
    const auto axis_ticks = [&](const DecadeRange& r, bool is_x) {
        std::string out;
        const bool label_minor = r.hi - r.lo <= 2;
        for (int k = r.lo; k <= r.hi; ++k)
            for (int m = 1; m <= 9; ++m) {
                if (k == r.hi && m > 1) break;
                const double v = m * std::pow(10.0, k);
                const bool major = m == 1;
                const bool labelled = major || (label_minor && (m == 2 || m == 5));
                const char* grid = major ? "#cfcfcf" : "#eeeeee";
                const double tick = major ? 6.0 : 3.5;
                if (is_x) {
                    const double x = px(v);
                    out += fmt::format(R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{0:.1f}" )"
                                       R"(y2="{2:.1f}" stroke="{3}" stroke-width="1"/>)"
                                       "\n",
                                       x, top, top + ph, grid);
                    out += fmt::format(R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{0:.1f}" )"
                                       R"(y2="{2:.1f}" stroke="black" stroke-width="1"/>)"
                                       "\n",
                                       x, top + ph, top + ph + tick);
                    if (labelled)
                        out += fmt::format(
                            R"(<text x="{:.1f}" y="{:.1f}" text-anchor="middle"{}>{}</text>)"
                            "\n",
                            x, top + ph + 20.0, major ? "" : R"( fill="#666" font-size="10")",
                            tick_label(v));
                } else {
                    const double y = py(v);
                    out += fmt::format(R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{2:.1f}" )"
                                       R"(y2="{1:.1f}" stroke="{3}" stroke-width="1"/>)"
                                       "\n",
                                       left, y, left + pw, grid);
                    out += fmt::format(R"(<line x1="{0:.1f}" y1="{1:.1f}" x2="{2:.1f}" )"
                                       R"(y2="{1:.1f}" stroke="black" stroke-width="1"/>)"
                                       "\n",
                                       left - tick, y, left);
                    if (labelled)
                        out += fmt::format(
                            R"(<text x="{:.1f}" y="{:.1f}" text-anchor="end"{}>{}</text>)"
                            "\n",
                            left - 9.0, y + 4.0, major ? "" : R"( fill="#666" font-size="10")",
                            tick_label(v));
                }
            }
        return out;
    };
    svg += axis_ticks(xr, true);
    svg += axis_ticks(yr, false);
    svg += fmt::format(R"(<rect x="{:.1f}" y="{:.1f}" width="{:.1f}" height="{:.1f}" )"
                       R"(fill="none" stroke="black" stroke-width="1"/>)"
                       "\n",
                       left, top, pw, ph);
    svg += fmt::format(R"(<text x="{:.1f}" y="{:.1f}" text-anchor="middle">{}</text>)"
                       "\n",
                       left + pw / 2.0, H - 16.0, xml_escape(plot.x_label));
    svg += fmt::format(R"(<text x="18" y="{0:.1f}" text-anchor="middle" )"
                       R"svg(transform="rotate(-90 18 {0:.1f})">{1}</text>)svg"
                       "\n",
                       top + ph / 2.0, xml_escape(plot.y_label));

    // --- series and legend ---------------------------------------------------------------------
    const double legend_x = left + pw + 22.0;
    for (std::size_t i = 0; i < plot.series.size(); ++i) {
        const PlotSeries& s = plot.series[i];
        const char* colour = kColours[i % kColours.size()];
        const int shape = static_cast<int>(i % kMarkerShapes);
        const char* dash = s.dashed ? R"( stroke-dasharray="6 4")" : "";
        svg += fmt::format(R"(<g><title>{}</title>)"
                           "\n",
                           xml_escape(s.name));
        if (s.points.size() > 1) {
            std::string pts;
            for (const PlotPoint& p : s.points)
                pts += fmt::format("{:.1f},{:.1f} ", px(p.x), py(p.y));
            svg += fmt::format(R"(<polyline points="{}" fill="none" stroke="{}" )"
                               R"(stroke-width="1.6"{}/>)"
                               "\n",
                               pts, colour, dash);
        }
        for (const PlotPoint& p : s.points)
            svg += marker(shape, px(p.x), py(p.y), 4.2, colour) + "\n";
        svg += "</g>\n";
        const double ly = top + 10.0 + 20.0 * static_cast<double>(i);
        svg += fmt::format(R"(<line x1="{:.1f}" y1="{:.1f}" x2="{:.1f}" y2="{:.1f}" )"
                           R"(stroke="{}" stroke-width="1.6"{}/>)"
                           "\n",
                           legend_x, ly, legend_x + 28.0, ly, colour, dash);
        svg += marker(shape, legend_x + 14.0, ly, 4.2, colour) + "\n";
        svg += fmt::format(R"(<text x="{:.1f}" y="{:.1f}">{}</text>)"
                           "\n",
                           legend_x + 36.0, ly + 4.0, xml_escape(s.name));
    }
    svg += "</svg>\n";
    return svg;
}

}  // namespace lensbake::render
