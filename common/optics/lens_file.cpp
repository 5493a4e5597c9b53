#include "common/optics/lens_file.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "common/config/input_file.h"
#include "common/optics/aperture_shape.h"
#include "common/optics/glass.h"
#include "common/optics/lens_text.h"
#include "common/optics/zemax.h"

namespace lensbake::optics {
namespace {

using Error = tl::unexpected<std::string>;
using lens_text::at_line;
using lens_text::is_blank;
using lens_text::parse_number;
using lens_text::trim;

// --- text -> lines --------------------------------------------------------------------------

// One non-blank line of a lens file: '#' starts a comment anywhere, fields split on blanks.
struct LensLine {
    int number = 0;                        // 1-based
    std::string_view text;                 // before the '#', trimmed; empty for comment lines
    std::string_view comment;              // after the '#', trimmed; empty when none
    std::vector<std::string_view> fields;  // `text` split on spaces and tabs
};

struct LensText {
    std::vector<LensLine> lines;
    int last_line = 1;  // the file's last line, where "end of file" errors point
};

// Why `text` is not UTF-8 text without control characters (tab, LF and CRLF are fine), and the
// 1-based line of the first offending byte; nullopt when it is text.
std::optional<std::string> non_text_reason(std::string_view text, int& line) {
    const auto byte = [&](size_t i) { return static_cast<std::uint8_t>(text[i]); };
    line = 1;
    size_t i = 0;
    if (text.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // a UTF-8 byte order mark is harmless
    while (i < text.size()) {
        const std::uint8_t c = byte(i);
        if (c < 0x80) {
            if (c == '\n') {
                ++line;
            } else if (c == 0) {
                return "NUL byte";
            } else if (c == '\r') {
                if (i + 1 >= text.size() || text[i + 1] != '\n')
                    return "carriage return not followed by a line feed";
            } else if ((c < 0x20 && c != '\t') || c == 0x7F) {
                return fmt::format("control character 0x{:02X}", c);
            }
            ++i;
            continue;
        }
        // multi-byte UTF-8: the lead byte fixes the length and the range of the second byte
        // (which excludes overlong forms, surrogates and code points above U+10FFFF)
        size_t length = 0;
        std::uint8_t second_lo = 0x80, second_hi = 0xBF;
        if (c >= 0xC2 && c <= 0xDF) {
            length = 2;
        } else if (c >= 0xE0 && c <= 0xEF) {
            length = 3;
            if (c == 0xE0) second_lo = 0xA0;
            if (c == 0xED) second_hi = 0x9F;
        } else if (c >= 0xF0 && c <= 0xF4) {
            length = 4;
            if (c == 0xF0) second_lo = 0x90;
            if (c == 0xF4) second_hi = 0x8F;
        } else {
            return std::string("invalid UTF-8");
        }
        if (i + length > text.size()) return std::string("invalid UTF-8");
        if (byte(i + 1) < second_lo || byte(i + 1) > second_hi) return std::string("invalid UTF-8");
        for (size_t k = 2; k < length; ++k)
            if ((byte(i + k) & 0xC0) != 0x80) return std::string("invalid UTF-8");
        if (c == 0xC2 && byte(i + 1) < 0xA0)  // U+0080..U+009F: C1 control characters
            return fmt::format("control character U+{:04X}", byte(i + 1));
        i += length;
    }
    return std::nullopt;
}

// The one tokenizer both formats share: checks that the input is text within the limits, strips
// comments, splits fields and numbers lines from 1. Blank lines are dropped.
tl::expected<LensText, std::string> split_lines(std::string_view text, std::string_view file) {
    if (text.size() > max_lens_file_bytes)
        return Error(at_line(
            file, 1,
            fmt::format("file is larger than {} bytes; not a lens file", max_lens_file_bytes)));
    int bad_line = 1;
    if (const auto reason = non_text_reason(text, bad_line))
        return Error(at_line(file, bad_line, fmt::format("not a text file ({})", *reason)));
    if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);

    LensText out;
    int number = 0;
    size_t begin = 0;
    std::string_view raw;
    while (lens_text::next_line(text, begin, number, raw)) {
        if (raw.size() > max_lens_line_bytes)
            return Error(at_line(file, number,
                                 fmt::format("line is longer than {} bytes", max_lens_line_bytes)));
        LensLine line;
        line.number = number;
        const size_t hash = raw.find('#');
        line.text = trim(raw.substr(0, hash));
        if (hash != std::string_view::npos) line.comment = trim(raw.substr(hash + 1));
        if (line.text.empty() && line.comment.empty()) continue;
        for (size_t k = 0; k < line.text.size();) {
            while (k < line.text.size() && is_blank(line.text[k])) ++k;
            const size_t field_begin = k;
            while (k < line.text.size() && !is_blank(line.text[k])) ++k;
            if (k > field_begin)
                line.fields.push_back(line.text.substr(field_begin, k - field_begin));
        }
        out.lines.push_back(line);
    }
    out.last_line = std::max(number, 1);
    return out;
}

std::string lower(std::string_view s) {
    std::string out(s);
    for (char& c : out)
        if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    return out;
}

tl::expected<Prescription, std::string> no_surfaces(std::string_view file, int last_line) {
    return Error(at_line(file, last_line, "no surfaces"));
}

// --- pbrt .dat (and the paper's column order) -----------------------------------------------

enum class Column { radius, thickness, ior, aperture };
using ColumnOrder = std::array<Column, 4>;
constexpr ColumnOrder pbrt_order = {Column::radius, Column::thickness, Column::ior,
                                    Column::aperture};
constexpr ColumnOrder paper_order = {Column::radius, Column::aperture, Column::ior,
                                     Column::thickness};

const char* column_name(Column c) {
    switch (c) {
        case Column::radius:
            return "radius";
        case Column::thickness:
            return "thickness";
        case Column::ior:
            return "ior";
        case Column::aperture:
            return "aperture";
    }
    return "?";
}

std::string order_text(const ColumnOrder& order) {
    return fmt::format("{} {} {} {}", column_name(order[0]), column_name(order[1]),
                       column_name(order[2]), column_name(order[3]));
}

// "columns: radius aperture ior thickness" -> that order; nullopt when the comment is no
// column declaration; an error when it is one with an unknown column list.
tl::expected<std::optional<ColumnOrder>, std::string> column_declaration(std::string_view comment) {
    const std::string text = lower(comment);
    constexpr std::string_view keyword = "columns:";
    if (text.rfind(keyword, 0) != 0) return std::optional<ColumnOrder>{};
    std::vector<std::string> names;
    std::string name;
    for (const char c : std::string_view(text).substr(keyword.size())) {
        if (is_blank(c) || c == ',') {
            if (!name.empty()) names.push_back(name);
            name.clear();
        } else {
            name += c;
        }
    }
    if (!name.empty()) names.push_back(name);
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : " ") + n;
    for (const ColumnOrder& order : {pbrt_order, paper_order})
        if (list == order_text(order)) return std::optional<ColumnOrder>{order};
    return Error(
        fmt::format("unknown column list '{}'; expected '# columns: {}' (pbrt) or "
                    "'# columns: {}' (the paper)",
                    list, order_text(pbrt_order), order_text(paper_order)));
}

tl::expected<Prescription, std::string> parse_dat(const LensText& lens, std::string_view file) {
    Prescription p;
    p.path = std::string(file);
    ColumnOrder order = pbrt_order;
    int declaration_line = 0;
    for (const LensLine& line : lens.lines) {
        const auto fail = [&](std::string_view message) {
            return Error(at_line(file, line.number, message));
        };
        if (line.text.empty()) {  // a comment line: maybe the column declaration
            const auto declared = column_declaration(line.comment);
            if (!declared) return fail(declared.error());
            if (!*declared) continue;
            if (declaration_line != 0)
                return fail(
                    fmt::format("columns declared twice (first on line {})", declaration_line));
            if (!p.surfaces.empty())
                return fail("the column declaration must come before the first row");
            order = **declared;
            declaration_line = line.number;
            continue;
        }
        if (p.surfaces.size() == max_lens_surfaces)
            return fail(fmt::format("too many surfaces (at most {})", max_lens_surfaces));
        if (line.fields.size() != 4) {
            const std::string expected = fmt::format("expected 4 columns ({})", order_text(order));
            if (line.fields.size() < 4)
                return fail(fmt::format("{}, found {}: column {} ({}) is missing", expected,
                                        line.fields.size(), line.fields.size() + 1,
                                        column_name(order[line.fields.size()])));
            return fail(fmt::format("{}, found {}: unexpected '{}'", expected, line.fields.size(),
                                    line.fields[4]));
        }
        std::array<double, 4> by_column{};  // indexed by Column
        for (size_t k = 0; k < 4; ++k) {
            const auto value = parse_number(
                line.fields[k], fmt::format("column {} ({})", k + 1, column_name(order[k])));
            if (!value) return fail(value.error());
            by_column[static_cast<size_t>(order[k])] = *value;
        }
        Surface s;
        s.radius_mm = by_column[static_cast<size_t>(Column::radius)];
        s.thickness_mm = by_column[static_cast<size_t>(Column::thickness)];
        s.aperture_diameter_mm = by_column[static_cast<size_t>(Column::aperture)];
        const double ior = by_column[static_cast<size_t>(Column::ior)];
        s.is_stop = ior == 0.0;  // pbrt's convention: ior 0 is the diaphragm, air behind it
        s.n_d = s.is_stop ? 1.0 : ior;
        s.line = line.number;
        p.surfaces.push_back(s);
    }
    if (p.surfaces.empty()) return no_surfaces(file, lens.last_line);
    return p;
}

// --- native .lens ---------------------------------------------------------------------------

constexpr std::string_view native_magic = "lensbake-lens";
constexpr std::string_view native_version = "1";
constexpr std::string_view native_directives = "name, source, focal_length_mm, surface, stop";
constexpr std::string_view surface_syntax =
    "a surface row is: surface radius thickness n_d V_d aperture [key=value ...]";
constexpr std::string_view stop_syntax = "a stop row is: stop thickness aperture [key=value ...]";

// Reads the positional columns fields[1..names.size()] of a row; the rest must be key=value,
// handed back in `extras` when given (the row knows keys), else an error.
tl::expected<std::vector<std::string_view>, std::string> row_columns(
    const LensLine& line, const std::vector<std::string_view>& names, std::string_view syntax,
    std::vector<std::string_view>* extras = nullptr) {
    std::vector<std::string_view> columns;
    for (size_t k = 0; k < names.size(); ++k) {
        const size_t at = k + 1;
        if (at >= line.fields.size() || line.fields[at].find('=') != std::string_view::npos) {
            const std::string found =
                at < line.fields.size() ? fmt::format(", found '{}'", line.fields[at]) : "";
            return Error(
                fmt::format("column {} ({}) is missing{} ({})", at + 1, names[k], found, syntax));
        }
        columns.push_back(line.fields[at]);
    }
    // extras: key=value; none are defined yet (docs/lens-format.md lists the planned ones)
    for (size_t at = names.size() + 1; at < line.fields.size(); ++at) {
        const std::string_view extra = line.fields[at];
        const size_t eq = extra.find('=');
        if (eq == std::string_view::npos)
            return Error(fmt::format("unexpected '{}' after column {} ({}; extras are key=value)",
                                     extra, names.size() + 1, syntax));
        if (eq == 0) return Error(fmt::format("expected key=value, found '{}'", extra));
        if (extras) {
            extras->push_back(extra);
            continue;
        }
        return Error(fmt::format("unknown key '{}' (known: none yet)", extra.substr(0, eq)));
    }
    return columns;
}

// The stop row's key=value extras: its shape (docs/lens-format.md, optics/aperture_shape.h).
// A mask's file name is relative to the lens file's folder.
constexpr std::string_view stop_keys = "blades, rotation_deg, roundness, mask";

tl::expected<StopShape, std::string> parse_stop_extras(const std::vector<std::string_view>& extras,
                                                       std::string_view file) {
    std::optional<double> blades, rotation_deg, roundness;
    std::optional<std::string_view> mask;
    for (const std::string_view extra : extras) {
        const size_t eq = extra.find('=');
        const std::string_view key = extra.substr(0, eq), value = extra.substr(eq + 1);
        std::optional<double>* number = key == "blades"         ? &blades
                                        : key == "rotation_deg" ? &rotation_deg
                                        : key == "roundness"    ? &roundness
                                                                : nullptr;
        if (!number && key != "mask")
            return Error(fmt::format("unknown key '{}' (known on a stop row: {})", key, stop_keys));
        if ((number && number->has_value()) || (!number && mask))
            return Error(fmt::format("'{}' given twice", key));
        if (value.empty()) return Error(fmt::format("{}= needs a value", key));
        if (!number) {
            mask = value;
            continue;
        }
        const auto parsed = parse_number(value, fmt::format("{}=", key));
        if (!parsed) return Error(parsed.error());
        *number = *parsed;
    }
    StopShape shape;
    if (blades && mask) return Error("blades= and mask= exclude each other: give one shape");
    if (roundness && !blades)
        return Error("roundness= rounds the blades: it needs blades= (a circle: leave both out)");
    if (rotation_deg && !blades && !mask) return Error("rotation_deg= needs blades= or mask=");
    if (blades) {
        if (*blades != std::floor(*blades) || *blades < kMinBlades || *blades > kMaxBlades)
            return Error(fmt::format("blades={}: expected an integer from {} to {}", *blades,
                                     kMinBlades, kMaxBlades));
        shape.kind = StopShapeKind::polygon;
        shape.blades = static_cast<int>(*blades);
        shape.roundness = roundness.value_or(0.0);
    }
    shape.rotation_deg = rotation_deg.value_or(0.0);
    if (mask) {
        const std::filesystem::path name(std::string{*mask});
        const std::string path =
            name.is_absolute() ? name.string()
                               : (std::filesystem::path(std::string(file)).parent_path() / name)
                                     .lexically_normal()
                                     .string();
        auto loaded = load_aperture_mask(path);
        if (!loaded) return Error(fmt::format("mask={}: {}", *mask, loaded.error()));
        shape.kind = StopShapeKind::mask;
        shape.mask = std::move(*loaded);
    }
    if (const auto problem = stop_shape_problem(shape)) return Error(*problem);
    return shape;
}

// The surface row's key=value extras: the asphere (docs/lens-format.md, optics/prescription.h).
constexpr std::string_view surface_keys = "conic, a4, a6, a8, a10, a12, a14, a16, glass";

// glass=NAME on a row whose n_d and V_d are read: the glass must be in the catalogue and fit
// the row (lens tables round n_d to 3 decimals; more than 2e-3 off is a typo or another glass).
tl::expected<void, std::string> parse_glass(std::string_view name, Surface& s) {
    if (name.empty()) return Error("glass= needs a catalogue name");
    auto glass = find_glass(name);
    if (!glass) return Error(fmt::format("glass={}: {}", name, glass.error()));
    const SellmeierGlass& g = **glass;
    if (!(s.n_d > 1.0))
        return Error(
            fmt::format("glass={}: the medium behind this row is air (n_d {})", g.name, s.n_d));
    constexpr double max_n_d_difference = 2e-3, max_v_d_difference = 0.5;
    if (std::abs(s.n_d - g.n_d) > max_n_d_difference)
        return Error(fmt::format("glass={}: its n_d {} differs from the row's {} by more than {}",
                                 g.name, g.n_d, s.n_d, max_n_d_difference));
    if (s.abbe_v_d != 0.0 && std::abs(s.abbe_v_d - g.v_d) > max_v_d_difference)
        return Error(
            fmt::format("glass={}: its V_d {} differs from the row's {} by more than {} "
                        "(write '-' to take the glass's)",
                        g.name, g.v_d, s.abbe_v_d, max_v_d_difference));
    s.glass = std::string(g.name);
    return {};
}

tl::expected<void, std::string> parse_surface_extras(const std::vector<std::string_view>& extras,
                                                     Surface& s) {
    std::array<bool, kAsphereTerms + 1> given{};  // [0] conic, [1 + j] A_(4 + 2j)
    for (const std::string_view extra : extras) {
        const size_t eq = extra.find('=');
        const std::string_view key = extra.substr(0, eq), value = extra.substr(eq + 1);
        if (key == "glass") {  // the medium's catalogue glass (optics/glass.h)
            if (!s.glass.empty()) return Error("'glass' given twice");
            if (auto glass = parse_glass(value, s); !glass) return Error(glass.error());
            continue;
        }
        int slot = key == "conic" ? 0 : -1;
        for (int j = 0; j < kAsphereTerms && slot < 0; ++j)
            if (key == fmt::format("a{}", 4 + 2 * j)) slot = 1 + j;
        if (slot < 0)
            return Error(fmt::format(
                "unknown key '{}' (known on a surface row: {}){}", key, surface_keys,
                key == "a2" ? "; an r^2 term is a change of the vertex curvature: fold it into "
                              "the radius"
                            : ""));
        if (given[static_cast<size_t>(slot)]) return Error(fmt::format("'{}' given twice", key));
        given[static_cast<size_t>(slot)] = true;
        if (value.empty()) return Error(fmt::format("{}= needs a value", key));
        const auto parsed = parse_number(value, fmt::format("{}=", key));
        if (!parsed) return Error(parsed.error());
        (slot == 0 ? s.conic : s.asphere_a[static_cast<size_t>(slot - 1)]) = *parsed;
    }
    return {};
}

tl::expected<Prescription, std::string> parse_native(const LensText& lens, std::string_view file) {
    Prescription p;
    p.path = std::string(file);
    bool have_magic = false;
    int name_line = 0, source_line = 0, focal_length_line = 0;
    for (const LensLine& line : lens.lines) {
        if (line.fields.empty()) continue;  // comment line
        const auto fail = [&](std::string_view message) {
            return Error(at_line(file, line.number, message));
        };
        const std::string_view directive = line.fields[0];
        if (!have_magic) {
            if (directive != native_magic)
                return fail(fmt::format("expected '{} {}' as the first line, found '{}'",
                                        native_magic, native_version, line.text));
            if (line.fields.size() != 2)
                return fail(fmt::format("expected '{} {}', found '{}'", native_magic,
                                        native_version, line.text));
            if (line.fields[1] != native_version)
                return fail(fmt::format("unsupported format version '{}' (known: {})",
                                        line.fields[1], native_version));
            have_magic = true;
            continue;
        }

        // header keys: once each, before the first surface
        int* seen_line = directive == "name"              ? &name_line
                         : directive == "source"          ? &source_line
                         : directive == "focal_length_mm" ? &focal_length_line
                                                          : nullptr;
        if (seen_line) {
            if (*seen_line != 0)
                return fail(
                    fmt::format("'{}' given twice (first on line {})", directive, *seen_line));
            if (!p.surfaces.empty())
                return fail(fmt::format("'{}' must come before the first surface (line {})",
                                        directive, p.surfaces.front().line));
            *seen_line = line.number;
            if (line.fields.size() < 2) return fail(fmt::format("'{}' needs a value", directive));
            const std::string_view value =
                line.text.substr(static_cast<size_t>(line.fields[1].data() - line.text.data()));
            if (directive == "name") {
                p.name = std::string(value);
            } else if (directive == "source") {
                p.source = std::string(value);
            } else {
                if (line.fields.size() != 2)
                    return fail(fmt::format("focal_length_mm takes one number, found '{}'", value));
                const auto f = parse_number(value, "focal_length_mm");
                if (!f) return fail(f.error());
                if (*f == 0.0) return fail("focal_length_mm must not be 0 (leave it out instead)");
                p.nominal_focal_length_mm = *f;
            }
            continue;
        }

        const bool is_surface = directive == "surface";
        if (!is_surface && directive != "stop")
            return fail(
                fmt::format("unknown directive '{}' (valid: {})", directive, native_directives));
        if (p.surfaces.size() == max_lens_surfaces)
            return fail(fmt::format("too many surfaces (at most {})", max_lens_surfaces));
        const std::vector<std::string_view> names =
            is_surface
                ? std::vector<std::string_view>{"radius", "thickness", "n_d", "V_d", "aperture"}
                : std::vector<std::string_view>{"thickness", "aperture"};
        std::vector<std::string_view> stop_extras, surface_extras;
        const auto columns = row_columns(line, names, is_surface ? surface_syntax : stop_syntax,
                                         is_surface ? &surface_extras : &stop_extras);
        if (!columns) return fail(columns.error());
        if (!is_surface) {
            auto shape = parse_stop_extras(stop_extras, file);
            if (!shape) return fail(shape.error());
            p.stop_shape = std::move(*shape);
        }
        std::vector<double> values;
        for (size_t k = 0; k < names.size(); ++k) {
            if (names[k] == "V_d" && (*columns)[k] == "-") {  // unknown dispersion
                values.push_back(0.0);
                continue;
            }
            const auto value =
                parse_number((*columns)[k], fmt::format("column {} ({})", k + 2, names[k]));
            if (!value) return fail(value.error());
            if (names[k] == "V_d" && *value <= 0.0)
                return fail(
                    fmt::format("column {} (V_d): the Abbe number must be > 0, found "
                                "'{}' (write '-' when it is unknown)",
                                k + 2, (*columns)[k]));
            values.push_back(*value);
        }
        Surface s;
        if (is_surface) {
            s.radius_mm = values[0];
            s.thickness_mm = values[1];
            s.n_d = values[2];
            s.abbe_v_d = values[3];
            s.aperture_diameter_mm = values[4];
            if (auto asphere = parse_surface_extras(surface_extras, s); !asphere)
                return fail(asphere.error());
        } else {
            s.is_stop = true;
            s.thickness_mm = values[0];
            s.aperture_diameter_mm = values[1];
        }
        s.line = line.number;
        p.surfaces.push_back(s);
    }
    if (p.surfaces.empty()) return no_surfaces(file, lens.last_line);
    return p;
}

// --- validation -----------------------------------------------------------------------------

// Smallest axial gap (next profile minus this profile) between surface i and i+1 over their
// common aperture, and the height where it occurs. Profile of surface k: z_k + sag_k(r).
struct Gap {
    double gap_mm = 0.0;
    double r_mm = 0.0;
};

Gap min_gap(const Surface& front, const Surface& back) {
    const double r_max = 0.5 * std::min(front.aperture_diameter_mm, back.aperture_diameter_mm);
    // plus both endpoints; aspheric profiles can wiggle between samples: sample them finer
    const int samples = is_aspheric(front) || is_aspheric(back) ? 4096 : 256;
    Gap smallest{front.thickness_mm, 0.0};
    for (int k = 0; k <= samples; ++k) {
        const double r = r_max * k / samples;
        const double gap = front.thickness_mm + sag_mm(back, r) - sag_mm(front, r);
        if (gap < smallest.gap_mm) smallest = {gap, r};
    }
    return smallest;
}

// Why an aspheric surface's sag is not a single-valued, finite function over its clear
// aperture, or nullopt when it is.
std::optional<std::string> asphere_problem(const Surface& s) {
    if (!std::isfinite(s.conic)) return std::string("conic= is not a finite number");
    for (int j = 0; j < kAsphereTerms; ++j)
        if (!std::isfinite(s.asphere_a[static_cast<size_t>(j)]))
            return fmt::format("a{}= is not a finite number", 4 + 2 * j);
    const double semi_mm = 0.5 * s.aperture_diameter_mm;
    if (s.radius_mm == 0.0 && s.conic != 0.0)
        return fmt::format(
            "conic={} on a plane (radius 0) changes nothing: a conic needs a "
            "curved surface (leave it out, or give the vertex radius)",
            s.conic);
    if (s.radius_mm != 0.0) {
        // the conic c r^2 / (1 + sqrt(1 - (1 + k) c^2 r^2)) ends where the root vanishes: there
        // its slope is vertical and past it the section folds back (a sphere: r = |R|)
        const double c = 1.0 / s.radius_mm;
        const double w_sq = 1.0 - (1.0 + s.conic) * c * c * semi_mm * semi_mm;
        if (!(w_sq > 0.0))
            return fmt::format(
                "conic={}: the profile folds back inside the clear aperture: 1 - (1 + k) c^2 "
                "r^2 <= 0 from r = {:.6g} mm on, the semi-aperture is {} mm (the sag is not "
                "single-valued there)",
                s.conic, 1.0 / (std::abs(c) * std::sqrt(1.0 + s.conic)), semi_mm);
    }
    constexpr int samples = 4096;
    for (int k = 0; k <= samples; ++k) {
        const double r = semi_mm * k / samples;
        if (!std::isfinite(sag_mm(s, r)) || !std::isfinite(sag_slope(s, r)))
            return fmt::format(
                "the aspheric sag or its slope is not a finite number at r = "
                "{:.6g} mm, inside the semi-aperture {} mm",
                r, semi_mm);
    }
    return std::nullopt;
}

}  // namespace

std::optional<std::string> lens_text_problem(std::string_view text, int& line) {
    return non_text_reason(text, line);
}

tl::expected<void, std::string> validate(const Prescription& p) {
    const std::string file = p.path.empty() ? std::string("<lens>") : p.path;
    // "file:line: ..." for rows read from a file, "file: surface N: ..." for rows built in code
    const auto where = [&](size_t i) {
        const int line = p.surfaces[i].line;
        return line > 0 ? fmt::format("{}:{}", file, line)
                        : fmt::format("{}: surface {}", file, i + 1);
    };
    const auto row = [&](size_t i) {
        const int line = p.surfaces[i].line;
        return line > 0 ? fmt::format("line {}", line) : fmt::format("surface {}", i + 1);
    };
    const auto fail = [&](size_t i, std::string_view message) {
        return Error(fmt::format("{}: {}", where(i), message));
    };

    if (p.surfaces.empty()) return Error(fmt::format("{}: no surfaces", file));
    if (p.surfaces.size() > max_lens_surfaces)
        return Error(fmt::format("{}: too many surfaces ({}; at most {})", file, p.surfaces.size(),
                                 max_lens_surfaces));
    if (!std::isfinite(p.nominal_focal_length_mm))
        return Error(fmt::format("{}: the nominal focal length is not a finite number", file));

    std::optional<size_t> stop;
    const size_t last = p.surfaces.size() - 1;
    for (size_t i = 0; i <= last; ++i) {
        const Surface& s = p.surfaces[i];
        const std::array<std::pair<const char*, double>, 3> lengths = {
            {{"radius", s.radius_mm},
             {"thickness", s.thickness_mm},
             {"aperture diameter", s.aperture_diameter_mm}}};
        for (const auto& [what, value] : lengths) {
            if (!std::isfinite(value))
                return fail(i, fmt::format("the {} is not a finite number", what));
            if (std::abs(value) > max_lens_length_mm)
                return fail(i, fmt::format("the {} {} mm is out of range (at most {} mm)", what,
                                           value, max_lens_length_mm));
        }
        if (!std::isfinite(s.n_d) || !std::isfinite(s.abbe_v_d))
            return fail(i, "n_d and V_d must be finite numbers");

        // the surface itself
        if (s.aperture_diameter_mm <= 0.0)
            return fail(i, fmt::format("the aperture diameter must be > 0, found {}",
                                       s.aperture_diameter_mm));
        if (s.is_stop) {
            if (stop)
                return fail(i, fmt::format("a second aperture stop row (the first is on {}); a "
                                           "lens has exactly one",
                                           row(*stop)));
            stop = i;
            if (s.radius_mm != 0.0)
                return fail(i, fmt::format("the aperture stop (ior 0 / 'stop' row) is a planar "
                                           "diaphragm: its radius must be 0, found {}",
                                           s.radius_mm));
            if (is_aspheric(s))
                return fail(i,
                            "the aperture stop is a planar diaphragm: it takes no conic or "
                            "asphere terms");
            if (s.n_d != 1.0 || s.abbe_v_d != 0.0)
                return fail(i, "the aperture stop must have air behind it (n_d 1, no V_d)");
            if (i > 0 && p.surfaces[i - 1].n_d != 1.0)
                return fail(i, fmt::format("the aperture stop must have air in front of it, but "
                                           "{} has n_d {} behind it",
                                           row(i - 1), p.surfaces[i - 1].n_d));
            if (const auto problem = stop_shape_problem(p.stop_shape)) return fail(i, *problem);
        } else {
            if (s.n_d > max_lens_index)
                return fail(i, fmt::format("the index of refraction {} is out of range (at most "
                                           "{})",
                                           s.n_d, max_lens_index));
            if (s.n_d < 1.0)
                return fail(i,
                            fmt::format("the index of refraction must be >= 1, found {}{}", s.n_d,
                                        s.n_d == 0.0 && s.line > 0
                                            ? " (ior 0 marks the stop only in .dat files; "
                                              "write a 'stop' row)"
                                            : ""));
            const double semi_aperture_mm = 0.5 * s.aperture_diameter_mm;
            if (is_aspheric(s)) {
                if (const auto problem = asphere_problem(s)) return fail(i, *problem);
            } else if (s.radius_mm != 0.0 && std::abs(s.radius_mm) < semi_aperture_mm)
                return fail(i, fmt::format("|radius| {} is smaller than the semi-aperture {} "
                                           "(aperture {}): a sphere cannot span its aperture",
                                           std::abs(s.radius_mm), semi_aperture_mm,
                                           s.aperture_diameter_mm));
        }
        if (s.abbe_v_d < 0.0)
            return fail(i, fmt::format("the Abbe number V_d must be > 0, found {}", s.abbe_v_d));
        if (s.abbe_v_d != 0.0 && s.n_d == 1.0)
            return fail(i, "V_d is given for air (n_d 1): write '-'");
        if (i == last && s.n_d != 1.0)
            return fail(i, fmt::format("the last surface must have air behind it (the sensor "
                                       "is in air), found n_d {}",
                                       s.n_d));

        // the medium behind it
        if (s.n_d > 1.0 && s.thickness_mm <= 0.0) {
            const bool first_row_zero = p.surfaces[0].thickness_mm == 0.0;
            return fail(
                i, fmt::format("glass of {} thickness: n_d {} behind this surface, thickness {}{}",
                               s.thickness_mm == 0.0 ? "zero" : "negative", s.n_d, s.thickness_mm,
                               first_row_zero
                                   ? " (the table may list the distance from the previous "
                                     "surface; lensbake expects the distance to the next vertex)"
                                   : ""));
        }
        if (s.thickness_mm < 0.0)
            return fail(i, fmt::format("negative thickness {}", s.thickness_mm));

        // the profiles of this surface and the previous one must not cross: over the common
        // aperture z_{i-1} + sag_{i-1}(r) <= z_i + sag_i(r), with some glass left between
        if (i > 0) {
            const Surface& front = p.surfaces[i - 1];
            const Gap g = min_gap(front, s);
            const bool glass = front.n_d > 1.0;
            const double allowed_mm = glass ? min_glass_edge_mm : 0.0;
            if (g.gap_mm < allowed_mm)
                return fail(
                    i - 1,
                    fmt::format(
                        "this surface and the next ({}) cross at r = {:.4g} mm, "
                        "inside their common aperture {} mm: the {} between "
                        "them is {:.4g} mm thick there{}",
                        row(i), g.r_mm,
                        std::min(front.aperture_diameter_mm, s.aperture_diameter_mm),
                        glass ? "glass" : "air", g.gap_mm,
                        glass ? fmt::format(" (at least {} mm needed)", min_glass_edge_mm) : ""));
        }
    }
    if (!stop)
        return fail(last,
                    "no aperture stop row (mark it with ior 0 in a .dat file, or a "
                    "'stop' row in a .lens file)");
    return {};
}

tl::expected<Prescription, std::string> parse_lens(std::string_view text, LensFormat format,
                                                   std::string_view name_for_messages) {
    const auto lens = split_lines(text, name_for_messages);
    if (!lens) return Error(lens.error());
    tl::expected<Prescription, std::string> p;
    switch (format) {
        case LensFormat::pbrt_dat:
            p = parse_dat(*lens, name_for_messages);
            break;
        case LensFormat::native:
            p = parse_native(*lens, name_for_messages);
            break;
    }
    if (!p) return p;
    if (auto valid = validate(*p); !valid) return Error(valid.error());
    return p;
}

tl::expected<Prescription, std::string> load_lens(const std::string& path) {
    const size_t dot = path.find_last_of('.');
    const size_t slash = path.find_last_of('/');
    const std::string extension =
        dot == std::string::npos || (slash != std::string::npos && dot < slash)
            ? std::string()
            : lower(std::string_view(path).substr(dot));
    LensFormat format = LensFormat::native;
    if (extension == ".zmx") {  // Zemax (optics/zemax.h): its own limits and encodings
        const auto bytes = config::read_input_file(path, max_zemax_file_bytes, "lens file");
        if (!bytes) return Error(bytes.error());
        return parse_zemax(*bytes, path);
    }
    if (extension == ".dat") {
        format = LensFormat::pbrt_dat;
    } else if (extension != ".lens") {
        return Error(fmt::format("{}: unknown lens file extension '{}' (known: .dat, .lens, .zmx)",
                                 path, extension));
    }
    // a regular file of at most max_lens_file_bytes (a FIFO or a device is refused unread)
    const auto text = config::read_input_file(path, max_lens_file_bytes, "lens file");
    if (!text) return Error(text.error());
    return parse_lens(*text, format, path);
}

}  // namespace lensbake::optics
