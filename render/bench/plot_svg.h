#pragma once
// Log-log line plots as standalone SVG files that a browser shows (the bench's time-against-
// error plots, render/bench/bench.h). No scripting, no external fonts or styles: plain SVG 1.1.
//
// | field                  | meaning                                                      |
// |------------------------|--------------------------------------------------------------|
// | `title`, `subtitle`    | text above the plot (the subtitle smaller, in grey; one line |
// |                        | per '\n')                                                    |
// | `x_label`, `y_label`   | axis titles                                                  |
// | `series`               | one polyline with a marker at each point per series, in the  |
// |                        | order given; the points are drawn in the order given         |
// | `width_px`,`height_px` | size of the whole picture (the legend takes the right side)  |
//
// Axes: each spans whole decades, from the decade at or below the smallest value to the one at
// or above the largest (at least one decade); a labelled tick at every decade, unlabelled ticks
// at 2..9 times each decade, and labels at 2 and 5 as well when the axis spans at most two
// decades. Series get colours and marker shapes in turn (ten of each). Errors: no point at all,
// or a point that is not finite and positive (a log axis cannot show it).

#include <string>
#include <vector>
#include "common/image/xml_escape.h"

#include <tl/expected.hpp>

namespace lensbake::render {

struct PlotPoint {
    double x = 0.0;
    double y = 0.0;
};

struct PlotSeries {
    std::string name;  // in the legend
    std::vector<PlotPoint> points;
    bool dashed = false;  // e.g. for modes that are not the quantity measured (wrong cameras)
};

struct LogLogPlot {
    std::string title;
    std::string subtitle;
    std::string x_label;
    std::string y_label;
    std::vector<PlotSeries> series;
    int width_px = 900;
    int height_px = 560;
};

tl::expected<std::string, std::string> loglog_svg(const LogLogPlot& plot);

// The decade range [lo, hi] (powers of ten, lo < hi) that an axis from min_value to max_value
// spans, as described above; both values finite and positive, min_value <= max_value.
struct DecadeRange {
    int lo = 0;
    int hi = 1;
};
DecadeRange decade_range(double min_value, double max_value);

// "0.01", "1", "100", "1e+06": a tick label for value m * 10^k.
std::string tick_label(double value);

// Text for SVG: & < > " escaped.
using image::xml_escape;  // common/image/xml_escape.h

}  // namespace lensbake::render
