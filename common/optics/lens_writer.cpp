#include "common/optics/lens_writer.h"

#include <cmath>

#include <fmt/format.h>

namespace lensbake::optics {

namespace {

// Free text on a header line: one line, no '#' (it would start a comment).
std::string header_text(std::string_view text) {
    std::string out;
    for (const char c : text) out += c == '\n' || c == '\r' || c == '#' ? ' ' : c;
    while (!out.empty() && (out.back() == ' ' || out.back() == '\t')) out.pop_back();
    return out;
}

}  // namespace

tl::expected<std::string, std::string> lens_file_text(const Prescription& p,
                                                      std::string_view comment) {
    if (p.stop_shape.kind == StopShapeKind::mask)
        return tl::unexpected(
            fmt::format("{}: the stop has an image mask, which a written lens file cannot carry",
                        p.path.empty() ? "<lens>" : p.path));
    std::string out =
        "# lensbake native lens file; the format is described in docs/lens-format.md.\n";
    size_t begin = 0;
    while (begin <= comment.size() && !comment.empty()) {
        size_t end = comment.find('\n', begin);
        if (end == std::string_view::npos) end = comment.size();
        out += fmt::format("# {}\n", comment.substr(begin, end - begin));
        begin = end + 1;
    }
    out += "lensbake-lens 1\n";
    if (const std::string name = header_text(p.name); !name.empty())
        out += fmt::format("name             {}\n", name);
    if (const std::string source = header_text(p.source); !source.empty())
        out += fmt::format("source           {}\n", source);
    if (p.nominal_focal_length_mm != 0.0)
        out += fmt::format("focal_length_mm  {}\n", p.nominal_focal_length_mm);
    out += "\n#         radius      thickness   n_d       V_d    aperture   [key=value ...]\n";
    for (const Surface& s : p.surfaces) {
        if (s.is_stop) {
            out += fmt::format("stop                  {:<11} {:<17} {:<10}", s.thickness_mm, "",
                               s.aperture_diameter_mm);
            const StopShape& shape = p.stop_shape;
            if (shape.kind == StopShapeKind::polygon) {
                out += fmt::format(" blades={}", shape.blades);
                if (shape.rotation_deg != 0.0)
                    out += fmt::format(" rotation_deg={}", shape.rotation_deg);
                if (shape.roundness != 0.0) out += fmt::format(" roundness={}", shape.roundness);
            }
        } else {
            const std::string v_d = s.abbe_v_d == 0.0 ? "-" : fmt::format("{}", s.abbe_v_d);
            out += fmt::format("surface   {:<11} {:<11} {:<9} {:<6} {:<10}", s.radius_mm,
                               s.thickness_mm, s.n_d, v_d, s.aperture_diameter_mm);
            if (s.conic != 0.0) out += fmt::format(" conic={}", s.conic);
            for (int j = 0; j < kAsphereTerms; ++j)
                if (const double a = s.asphere_a[static_cast<size_t>(j)]; a != 0.0)
                    out += fmt::format(" a{}={}", 4 + 2 * j, a);
            if (!s.glass.empty()) out += fmt::format(" glass={}", s.glass);
        }
        while (!out.empty() && out.back() == ' ') out.pop_back();
        out += '\n';
    }
    return out;
}

}  // namespace lensbake::optics
