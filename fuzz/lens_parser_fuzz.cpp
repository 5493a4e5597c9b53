// libFuzzer target for the lens file parsers: feeds the bytes to parse_lens() as a pbrt .dat
// file and as a native .lens file, and to parse_zemax() as a Zemax .zmx file. Besides crashes and
// sanitizer reports it checks what the parsers promise (lens_file.h, prescription.h): a lens that
// parses is valid, and an error names the input and a line inside it.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "common/optics/lens_file.h"
#include "common/optics/zemax.h"

namespace {

using namespace lensbake::optics;

[[noreturn]] void broken(const char* what, const std::string& detail) {
    std::fprintf(stderr, "lens_parser_fuzz: invariant broken: %s\n%s\n", what, detail.c_str());
    std::abort();
}

// Checks one parser's answer for `text`. A .zmx in UTF-16 has fewer lines than LF bytes (each
// line feed is one of them), so the bound below holds for it too.
template <typename Parsed>
void check_result(std::string_view text, const Parsed& p, std::string_view name) {
    const long lines = 1 + std::count(text.begin(), text.end(), '\n');
    if (!p) {
        // "fuzz:<line>: message" with the line inside the input
        const std::string& e = p.error();
        if (e.rfind("fuzz:", 0) != 0) broken("error does not start with the file name", e);
        const long line = std::strtol(e.c_str() + name.size() + 1, nullptr, 10);
        if (line < 1 || line > lines) broken("error names a line outside the input", e);
        return;
    }
    if (const auto valid = validate(*p); !valid)
        broken("parsed lens fails validate()", valid.error());
    if (p->surfaces.empty() || p->surfaces.size() > max_lens_surfaces)
        broken("surface count out of range", std::to_string(p->surfaces.size()));
    int stops = 0;
    for (const Surface& s : p->surfaces) {
        stops += s.is_stop ? 1 : 0;
        if (s.line < 1 || s.line > lines) broken("surface line outside the input", "");
        if (!(s.aperture_diameter_mm > 0.0) || s.thickness_mm < 0.0 || s.n_d < 1.0)
            broken("surface values out of range", "");
    }
    if (stops != 1) broken("not exactly one stop", std::to_string(stops));
    if (!std::isfinite(last_vertex_z_mm(*p))) broken("lens length not finite", "");
}

void check(std::string_view text, LensFormat format) {
    constexpr std::string_view name = "fuzz";
    check_result(text, parse_lens(text, format, name), name);
}

void check_zemax(std::string_view text) {
    constexpr std::string_view name = "fuzz";
    check_result(text, parse_zemax(text, name), name);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    check(text, LensFormat::pbrt_dat);
    check(text, LensFormat::native);
    check_zemax(text);
    return 0;
}
