#include "common/optics/zemax.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "common/optics/glass.h"
#include "common/optics/lens_file.h"
#include "common/optics/lens_text.h"

namespace lensbake::optics {
namespace {

using Error = tl::unexpected<std::string>;
using lens_text::at_line;
using lens_text::is_blank;
using lens_text::parse_number;
using lens_text::trim;

// --- bytes -> UTF-8 -------------------------------------------------------------------------

void append_utf8(std::string& out, std::uint32_t cp) {
    if (cp < 0x80) {
        out += static_cast<char>(cp);
    } else if (cp < 0x800) {
        out += static_cast<char>(0xC0 | (cp >> 6));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
        out += static_cast<char>(0xE0 | (cp >> 12));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
        out += static_cast<char>(0xF0 | (cp >> 18));
        out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
        out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
        out += static_cast<char>(0x80 | (cp & 0x3F));
    }
}

tl::expected<std::string, std::string> utf16_to_utf8(std::string_view bytes, bool big_endian,
                                                     std::string_view file) {
    const auto unit = [&](size_t i) -> std::uint32_t {
        const auto hi = static_cast<std::uint8_t>(bytes[big_endian ? i : i + 1]);
        const auto lo = static_cast<std::uint8_t>(bytes[big_endian ? i + 1 : i]);
        return (std::uint32_t{hi} << 8) | lo;
    };
    std::string out;
    out.reserve(bytes.size() / 2);
    int line = 1;
    const char* order = big_endian ? "BE" : "LE";
    if (bytes.size() % 2 != 0)
        return Error(
            at_line(file, 1,
                    fmt::format("UTF-16 {} text of an odd number of bytes ({}): truncated?", order,
                                bytes.size())));
    for (size_t i = 0; i < bytes.size(); i += 2) {
        std::uint32_t cp = unit(i);
        if (cp >= 0xD800 && cp <= 0xDBFF) {  // high surrogate: a low one must follow
            const std::uint32_t low = i + 2 < bytes.size() ? unit(i + 2) : 0;
            if (low < 0xDC00 || low > 0xDFFF)
                return Error(at_line(
                    file, line, fmt::format("invalid UTF-16 {}: an unpaired surrogate", order)));
            cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
            i += 2;
        } else if (cp >= 0xDC00 && cp <= 0xDFFF) {
            return Error(at_line(file, line,
                                 fmt::format("invalid UTF-16 {}: an unpaired surrogate", order)));
        }
        if (cp == '\n') ++line;
        append_utf8(out, cp);
    }
    return out;
}

// --- lines and fields -----------------------------------------------------------------------

struct ZmxLine {
    int number = 0;                        // 1-based
    bool indented = false;                 // surface data lines are indented in a .zmx file
    std::vector<std::string_view> fields;  // split on blanks
    std::string_view rest;                 // the text after the first field, trimmed
};

std::string upper(std::string_view s) {
    std::string out(s);
    for (char& c : out)
        if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
    return out;
}

// An integer in [lo, hi] ("3", also "3.0" as some writers print it).
tl::expected<int, std::string> parse_integer(std::string_view field, std::string_view what, int lo,
                                             int hi) {
    const auto value = parse_number(field, what);
    if (!value) return Error(value.error());
    if (*value != std::floor(*value) || *value < lo || *value > hi)
        return Error(
            fmt::format("{}: expected an integer from {} to {}, found '{}'", what, lo, hi, field));
    return static_cast<int>(*value);
}

// --- surface blocks -------------------------------------------------------------------------

enum class ZmxType { standard, evenasph };

// The medium behind a surface as its GLAS line gives it.
struct ZmxMedium {
    double n_d = 1.0;
    double v_d = 0.0;   // 0 = unknown
    std::string glass;  // catalogue name when from the catalogue
};

// One SURF block, in the file's units (converted at the end).
struct ZmxSurface {
    int line = 0;  // the SURF line
    int index = 0;
    ZmxType type = ZmxType::standard;
    int type_line = 0;
    double curvature = 0.0;           // 1 / lens units
    std::optional<double> thickness;  // DISZ; nullopt = missing, +inf = INFINITY
    int thickness_line = 0;
    std::optional<double> semi_diameter;  // DIAM (or CLAP's maximum radius, which wins)
    std::optional<double> clap_radius;
    double conic = 0.0;
    std::array<double, 9> parm{};  // PARM 0 ... 8
    std::array<int, 9> parm_line{};
    bool stop = false;
    ZmxMedium medium;
    int glass_line = 0;
};

// Surface data lines lensbake does not need: comments, drawing, coating, optimisation variables,
// thermal and physical-optics data. Read and dropped (docs/import.md).
constexpr std::array<std::string_view, 19> skipped_surface_keys = {
    "COMM", "HIDE", "MIRR", "SLAB", "POPS", "MAZH", "TCE",  "CARB", "PZUP", "COAT",
    "MEMA", "FLAP", "XDAT", "VPAR", "VDSZ", "VCON", "PPAR", "BLNK", "FIMP"};

// Surface types and lines that would make another lens than the one lensbake models.
constexpr std::string_view supported_types = "STANDARD, EVENASPH";

constexpr std::string_view surface_keys_read =
    "TYPE, CURV, CONI, PARM, DISZ, GLAS, DIAM, CLAP, STOP, IGNR, OBDC, OBSC, SQAP, ELAP";

bool in(std::string_view key, const auto& list) {
    return std::find(list.begin(), list.end(), key) != list.end();
}

bool is_surface_key(std::string_view key) {
    constexpr std::array<std::string_view, 18> read = {
        "TYPE", "CURV", "CONI", "PARM", "DISZ", "GLAS", "DIAM", "CLAP", "STOP",
        "IGNR", "OBDC", "OBSC", "SQAP", "ELAP", "SQOB", "ELOB", "UDAP", "COMM"};
    return in(key, read) || in(key, skipped_surface_keys);
}

struct ZmxFile {
    std::vector<ZmxSurface> surfaces;
    std::string name;
    double mm_per_unit = 1.0;
    int last_line = 1;
};

struct Parser {
    std::string_view file;
    ZmxFile out;

    Error fail(int line, std::string_view message) const {
        return Error(at_line(file, line, message));
    }

    // Where an error in surface block s points: "SURF 3 (line 40)".
    static std::string surf(const ZmxSurface& s) { return fmt::format("SURF {}", s.index); }

    tl::expected<void, std::string> glass(ZmxSurface& s, const ZmxLine& l) {
        if (l.fields.size() < 2)
            return fail(l.number, fmt::format("{}: GLAS needs a name", surf(s)));
        const std::string name = upper(l.fields[1]);
        s.glass_line = l.number;
        if (name == "MIRROR")
            return fail(l.number,
                        fmt::format("{}: GLAS MIRROR: a mirror folds the light back; lensbake "
                                    "traces refracting lenses only",
                                    surf(s)));
        if (name == "AIR") {
            s.medium = {};
            return {};
        }
        // GLAS name solve pickup n_d V_d dPgF ... (the solve: 0 fixed, 1 model, 2 pickup,
        // 3 substitute, 4 offset)
        int solve = 0;
        if (l.fields.size() >= 3) {
            auto parsed = parse_integer(l.fields[2], "GLAS solve type", 0, 99);
            if (!parsed) return fail(l.number, fmt::format("{}: {}", surf(s), parsed.error()));
            solve = *parsed;
        }
        std::optional<double> n_d, v_d;
        if (l.fields.size() >= 5) {
            auto n = parse_number(l.fields[4], "GLAS n_d");
            if (!n) return fail(l.number, fmt::format("{}: {}", surf(s), n.error()));
            n_d = *n;
        }
        if (l.fields.size() >= 6) {
            auto v = parse_number(l.fields[5], "GLAS V_d");
            if (!v) return fail(l.number, fmt::format("{}: {}", surf(s), v.error()));
            v_d = *v;
        }
        switch (solve) {
            case 1: {  // model glass: the numbers are the glass
                if (!n_d || !v_d)
                    return fail(l.number,
                                fmt::format("{}: model glass '{}' needs n_d and V_d (GLAS name 1 "
                                            "0 n_d V_d ...)",
                                            surf(s), l.fields[1]));
                if (*n_d < 1.0 || *n_d > max_lens_index)
                    return fail(l.number,
                                fmt::format("{}: model glass n_d {} is out of range (1 to {})",
                                            surf(s), *n_d, max_lens_index));
                if (*v_d < 0.0 || *v_d > 1000.0)
                    return fail(l.number,
                                fmt::format("{}: model glass V_d {} is out of range (0 = unknown, "
                                            "at most 1000)",
                                            surf(s), *v_d));
                s.medium = {*n_d, *n_d == 1.0 ? 0.0 : *v_d, {}};
                return {};
            }
            case 2: {  // pickup: the medium of an earlier surface
                if (l.fields.size() < 4)
                    return fail(l.number,
                                fmt::format("{}: a glass pickup needs the surface it picks up "
                                            "from (GLAS name 2 SURFACE ...)",
                                            surf(s)));
                auto from =
                    parse_integer(l.fields[3], "GLAS pickup surface", 1, std::max(1, s.index - 1));
                if (!from || *from >= s.index)
                    return fail(l.number, fmt::format("{}: {}", surf(s),
                                                      from ? fmt::format("GLAS pickup surface "
                                                                         "{} is not before this "
                                                                         "one",
                                                                         *from)
                                                           : from.error()));
                s.medium = out.surfaces[static_cast<size_t>(*from)].medium;
                return {};
            }
            case 0:
            case 3: {  // a catalogue glass (3: a substitute, as it stands now)
                if (auto g = find_glass(l.fields[1])) {
                    s.medium = {(*g)->n_d, (*g)->v_d, std::string((*g)->name)};
                    return {};
                }
                if (n_d && v_d && *n_d > 1.0 && *n_d <= max_lens_index && *v_d > 0.0 &&
                    *v_d <= 1000.0) {  // not ours, but the file carries its numbers
                    s.medium = {*n_d, *v_d, {}};
                    return {};
                }
                std::string known;
                for (const SellmeierGlass& g : glass_catalogue())
                    known += (known.empty() ? "" : ", ") + std::string(g.name);
                return fail(l.number,
                            fmt::format("{}: unknown glass '{}': not in lensbake's catalogue "
                                        "(known: {}), and the GLAS line gives no n_d and V_d",
                                        surf(s), l.fields[1], known));
            }
            default:
                return fail(l.number,
                            fmt::format("{}: GLAS solve type {} ({}) is not supported (known: 0 "
                                        "fixed, 1 model, 2 pickup, 3 substitute)",
                                        surf(s), solve, solve == 4 ? "offset" : "unknown"));
        }
    }

    tl::expected<void, std::string> surface_line(ZmxSurface& s, const ZmxLine& l) {
        const std::string key = upper(l.fields[0]);
        const auto number_at = [&](size_t k,
                                   std::string_view what) -> tl::expected<double, std::string> {
            if (l.fields.size() <= k)
                return fail(l.number, fmt::format("{}: {} needs a value", surf(s), key));
            auto v = parse_number(l.fields[k], fmt::format("{} {}", key, what));
            if (!v) return fail(l.number, fmt::format("{}: {}", surf(s), v.error()));
            return *v;
        };
        if (key == "TYPE") {
            if (l.fields.size() < 2)
                return fail(l.number, fmt::format("{}: TYPE needs a name", surf(s)));
            const std::string type = upper(l.fields[1]);
            s.type_line = l.number;
            if (type == "STANDARD") {
                s.type = ZmxType::standard;
            } else if (type == "EVENASPH") {
                s.type = ZmxType::evenasph;
            } else {
                return fail(
                    l.number,
                    fmt::format("{}: surface type {} is not supported (lensbake reads "
                                "{}){}",
                                surf(s), l.fields[1], supported_types,
                                type == "COORDBRK" ? ": a coordinate break tilts or decenters what "
                                                     "follows, and lensbake's lenses are coaxial"
                                                   : ""));
            }
        } else if (key == "CURV") {
            auto c = number_at(1, "(curvature)");
            if (!c) return Error(c.error());
            s.curvature = *c;
        } else if (key == "CONI") {
            auto k = number_at(1, "(conic)");
            if (!k) return Error(k.error());
            s.conic = *k;
        } else if (key == "PARM") {
            if (l.fields.size() < 3)
                return fail(l.number, fmt::format("{}: PARM needs an index and a value", surf(s)));
            auto i = parse_integer(l.fields[1], "PARM index", 0, 64);
            if (!i) return fail(l.number, fmt::format("{}: {}", surf(s), i.error()));
            auto v = number_at(2, fmt::format("{}", *i));
            if (!v) return Error(v.error());
            if (*i >= static_cast<int>(s.parm.size())) {
                if (*v != 0.0 && s.type == ZmxType::evenasph)
                    return fail(l.number, fmt::format("{}: PARM {} = {}: an even asphere has "
                                                      "terms PARM 1 ... 8 (r^2 ... r^16) only",
                                                      surf(s), *i, *v));
                return {};
            }
            s.parm[static_cast<size_t>(*i)] = *v;
            s.parm_line[static_cast<size_t>(*i)] = l.number;
        } else if (key == "DISZ") {
            if (l.fields.size() >= 2 && upper(l.fields[1]) == "INFINITY") {
                s.thickness = HUGE_VAL;
            } else {
                auto t = number_at(1, "(thickness)");
                if (!t) return Error(t.error());
                s.thickness = *t;
            }
            s.thickness_line = l.number;
        } else if (key == "DIAM") {
            auto d = number_at(1, "(semi-diameter)");
            if (!d) return Error(d.error());
            s.semi_diameter = *d;
        } else if (key == "CLAP") {  // circular aperture: CLAP r_min r_max
            auto r_min = number_at(1, "(minimum radius)");
            if (!r_min) return Error(r_min.error());
            auto r_max = number_at(2, "(maximum radius)");
            if (!r_max) return Error(r_max.error());
            if (*r_min != 0.0)
                return fail(l.number, fmt::format("{}: CLAP with a minimum radius {}: an annular "
                                                  "aperture is not supported",
                                                  surf(s), *r_min));
            s.clap_radius = *r_max;
        } else if (key == "STOP") {
            s.stop = true;
        } else if (key == "GLAS") {
            return glass(s, l);
        } else if (key == "IGNR") {
            if (l.fields.size() >= 2 && l.fields[1] != "0")
                return fail(l.number, fmt::format("{}: the surface is marked ignored (IGNR {}); "
                                                  "remove it from the file",
                                                  surf(s), l.fields[1]));
        } else if (key == "OBDC") {  // aperture decenter
            for (size_t k = 1; k < l.fields.size() && k <= 2; ++k) {
                auto v = number_at(k, "(decenter)");
                if (!v) return Error(v.error());
                if (*v != 0.0)
                    return fail(l.number, fmt::format("{}: a decentered aperture (OBDC) is not "
                                                      "supported: lensbake's lenses are coaxial",
                                                      surf(s)));
            }
        } else if (key == "OBSC" || key == "SQAP" || key == "ELAP" || key == "SQOB" ||
                   key == "ELOB" || key == "UDAP") {
            return fail(l.number, fmt::format("{}: aperture {} (an obscuration or a non-circular "
                                              "aperture) is not supported",
                                              surf(s), key));
        } else if (!in(key, skipped_surface_keys)) {
            return fail(l.number,
                        fmt::format("{}: unknown surface data '{}' (lensbake reads {} and skips "
                                    "{}; a tilt, decenter or other surface data it does not "
                                    "know would change the lens, so it is refused)",
                                    surf(s), l.fields[0], surface_keys_read,
                                    "COMM, HIDE, MIRR, SLAB, POPS, MAZH, TCE, CARB, PZUP, COAT, "
                                    "MEMA, FLAP, XDAT, VPAR, VDSZ, VCON, PPAR, BLNK, FIMP"));
        }
        return {};
    }

    tl::expected<void, std::string> global_line(const ZmxLine& l) {
        const std::string key = upper(l.fields[0]);
        if (key == "MODE") {
            const std::string mode = l.fields.size() >= 2 ? upper(l.fields[1]) : "";
            if (mode != "SEQ")
                return fail(l.number,
                            fmt::format("MODE {}: only sequential files (MODE SEQ) "
                                        "are lenses lensbake reads{}",
                                        l.rest, mode == "NSC" ? " (NSC: non-sequential)" : ""));
        } else if (key == "NAME") {
            out.name = std::string(l.rest);
        } else if (key == "UNIT") {
            const std::string unit = l.fields.size() >= 2 ? upper(l.fields[1]) : "";
            if (unit == "MM") {
                out.mm_per_unit = 1.0;
            } else if (unit == "CM") {
                out.mm_per_unit = 10.0;
            } else if (unit == "IN") {
                out.mm_per_unit = 25.4;
            } else if (unit == "METER" || unit == "M") {
                out.mm_per_unit = 1000.0;
            } else {
                return fail(l.number, fmt::format("UNIT '{}': unknown lens unit (known: MM, CM, "
                                                  "IN, METER)",
                                                  l.rest));
            }
        }
        // every other line outside a surface block (VERS, NOTE, ENPD, FNUM, FTYP, wavelengths,
        // fields, GCAT, tolerances, merit function, ...) describes how the lens is used or
        // analysed, not its surfaces: read and dropped
        return {};
    }

    tl::expected<void, std::string> run(std::string_view text) {
        int number = 0;
        bool in_surface = false;
        size_t begin = 0;
        std::string_view raw;
        while (lens_text::next_line(text, begin, number, raw)) {
            if (raw.size() > max_zemax_line_bytes)
                return fail(number,
                            fmt::format("line is longer than {} bytes", max_zemax_line_bytes));
            ZmxLine l;
            l.number = number;
            l.indented = !raw.empty() && is_blank(raw.front());
            const std::string_view t = trim(raw);
            for (size_t k = 0; k < t.size();) {
                while (k < t.size() && is_blank(t[k])) ++k;
                const size_t b = k;
                while (k < t.size() && !is_blank(t[k])) ++k;
                if (k > b) l.fields.push_back(t.substr(b, k - b));
            }
            if (l.fields.empty()) continue;
            l.rest = trim(t.substr(l.fields[0].size()));
            const std::string key = upper(l.fields[0]);
            if (key == "SURF") {
                if (out.surfaces.size() == max_zemax_surfaces)
                    return fail(number, fmt::format("too many surfaces (at most {} SURF blocks)",
                                                    max_zemax_surfaces));
                if (l.fields.size() != 2)
                    return fail(number, "SURF takes one number, the surface's index");
                auto index = parse_integer(l.fields[1], "SURF", 0, 1 << 20);
                if (!index) return fail(number, index.error());
                if (*index != static_cast<int>(out.surfaces.size()))
                    return fail(number, fmt::format("SURF {}: expected SURF {} (surfaces are "
                                                    "numbered 0, 1, 2, ... in order)",
                                                    *index, out.surfaces.size()));
                ZmxSurface s;
                s.line = number;
                s.index = *index;
                out.surfaces.push_back(s);
                in_surface = true;
                continue;
            }
            // surface data is indented; a known surface key that is not (a hand-edited file)
            // still belongs to the block rather than being dropped as a global line
            if (!l.indented && !is_surface_key(key)) in_surface = false;
            auto done = in_surface ? surface_line(out.surfaces.back(), l) : global_line(l);
            if (!done) return done;
        }
        out.last_line = std::max(number, 1);
        return {};
    }
};

// The .zmx surfaces as lensbake rows (object and image surfaces dropped), in mm.
tl::expected<Prescription, std::string> to_prescription(const ZmxFile& z, std::string_view file) {
    const auto fail = [&](int line, std::string_view message) {
        return Error(at_line(file, line, message));
    };
    if (z.surfaces.empty())
        return fail(z.last_line, "no SURF blocks: not a Zemax sequential lens file (.zmx)");
    if (z.surfaces.size() < 3)
        return fail(z.last_line,
                    fmt::format("{} SURF block(s): a lens needs the object surface, at least one "
                                "lens surface and the image surface",
                                z.surfaces.size()));
    const double s = z.mm_per_unit;
    const ZmxSurface& object = z.surfaces.front();
    if (object.medium.n_d != 1.0)
        return fail(object.glass_line, "SURF 0: the object space must be air");
    if (object.stop) return fail(object.line, "SURF 0: the object surface cannot be the stop");
    const ZmxSurface& image = z.surfaces.back();
    if (image.curvature != 0.0)
        return fail(image.line,
                    fmt::format("SURF {}: the image surface is curved (CURV {}); lensbake's sensor "
                                "is a plane",
                                image.index, image.curvature));
    if (image.stop)
        return fail(image.line,
                    fmt::format("SURF {}: the image surface cannot be the stop", image.index));

    Prescription p;
    p.path = std::string(file);
    p.name = z.name;
    p.source = fmt::format("Zemax file {}", file);
    for (size_t i = 1; i + 1 < z.surfaces.size(); ++i) {
        const ZmxSurface& zs = z.surfaces[i];
        const std::string where = fmt::format("SURF {}", zs.index);
        if (!zs.thickness)
            return fail(zs.line,
                        fmt::format("{}: no DISZ (the thickness to the next surface)", where));
        if (!std::isfinite(*zs.thickness))
            return fail(zs.thickness_line,
                        fmt::format("{}: DISZ INFINITY: only the object surface may be at "
                                    "infinity",
                                    where));
        const std::optional<double> semi = zs.clap_radius ? zs.clap_radius : zs.semi_diameter;
        if (!semi) return fail(zs.line, fmt::format("{}: no DIAM (the semi-diameter)", where));
        // lengths: bounded here so that the unit conversion stays finite (validate() bounds them
        // again in mm)
        for (const double v : {zs.curvature, *zs.thickness, *semi, zs.conic})
            if (std::abs(v) > 1e12)
                return fail(zs.line, fmt::format("{}: a value of {} is out of range", where, v));
        Surface row;
        row.line = zs.line;
        row.radius_mm = zs.curvature == 0.0 ? 0.0 : s / zs.curvature;
        row.thickness_mm = *zs.thickness * s;
        row.aperture_diameter_mm = 2.0 * *semi * s;
        row.n_d = zs.medium.n_d;
        row.abbe_v_d = zs.medium.v_d;
        row.glass = zs.medium.glass;
        row.conic = zs.conic;
        if (zs.type == ZmxType::evenasph) {
            if (zs.parm[1] != 0.0)
                return fail(zs.parm_line[1],
                            fmt::format("{}: PARM 1 = {} is an r^2 term; lensbake's asphere has "
                                        "none (fold it into the curvature: c' = c + 2 a2)",
                                        where, zs.parm[1]));
            for (int j = 0; j < kAsphereTerms; ++j) {
                // PARM (2 + j) multiplies r^(4 + 2j); in mm: A_mm = A_unit * s^(1 - (4 + 2j))
                const double a = zs.parm[static_cast<size_t>(2 + j)];
                row.asphere_a[static_cast<size_t>(j)] = a * std::pow(s, -(3.0 + 2.0 * j));
            }
        }
        if (zs.stop) {
            const double n_front = z.surfaces[i - 1].medium.n_d;
            if (row.radius_mm != 0.0 || row.n_d != 1.0 || n_front != 1.0 || is_aspheric(row))
                return fail(
                    zs.line,
                    fmt::format("{}: the STOP is on a {}; lensbake's aperture stop is a "
                                "planar diaphragm with air on both sides: put the STOP on "
                                "a plane dummy surface in air",
                                where,
                                row.radius_mm != 0.0 || is_aspheric(row) ? "curved surface"
                                                                         : "surface in glass"));
            row.is_stop = true;
            row.n_d = 1.0;
            row.abbe_v_d = 0.0;
            row.glass.clear();
        }
        p.surfaces.push_back(row);
    }
    if (std::none_of(p.surfaces.begin(), p.surfaces.end(),
                     [](const Surface& row) { return row.is_stop; }))
        return fail(z.last_line,
                    "no STOP surface: mark the aperture stop (a plane dummy surface in air) "
                    "with a STOP line");
    return p;
}

}  // namespace

tl::expected<std::string, std::string> zemax_text_as_utf8(std::string_view bytes,
                                                          std::string_view file) {
    if (bytes.size() > max_zemax_file_bytes)
        return Error(at_line(
            file, 1,
            fmt::format("file is larger than {} bytes; not a lens file", max_zemax_file_bytes)));
    const auto starts = [&](std::string_view p) { return bytes.substr(0, p.size()) == p; };
    if (starts("\xFF\xFE")) return utf16_to_utf8(bytes.substr(2), false, file);
    if (starts("\xFE\xFF")) return utf16_to_utf8(bytes.substr(2), true, file);
    // no BOM: ASCII text written as UTF-16 has a NUL in every other byte
    if (bytes.size() >= 2 && bytes[0] != '\0' && bytes[1] == '\0')
        return utf16_to_utf8(bytes, false, file);
    if (bytes.size() >= 2 && bytes[0] == '\0' && bytes[1] != '\0')
        return utf16_to_utf8(bytes, true, file);
    if (starts("\xEF\xBB\xBF")) bytes.remove_prefix(3);
    return std::string(bytes);
}

tl::expected<Prescription, std::string> parse_zemax(std::string_view bytes, std::string_view file) {
    const auto text = zemax_text_as_utf8(bytes, file);
    if (!text) return Error(text.error());
    int bad_line = 1;
    if (const auto reason = lens_text_problem(*text, bad_line))
        return Error(at_line(file, bad_line, fmt::format("not a text file ({})", *reason)));
    Parser parser{file, {}};
    if (auto read = parser.run(*text); !read) return Error(read.error());
    auto p = to_prescription(parser.out, file);
    if (!p) return p;
    if (auto valid = validate(*p); !valid) return Error(valid.error());
    return p;
}

}  // namespace lensbake::optics
