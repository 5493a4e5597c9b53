// Zemax .zmx lens files (common/optics/zemax.h, docs/import.md): every shipped lens written as a
// .zmx (UTF-8 LF and CRLF, UTF-16 LE and BE) reads back surface by surface; published designs
// typed in from their tables have their published focal lengths; bad input is refused with
// "file:line: message".
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "common/optics/glass.h"
#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "common/optics/zemax.h"
#include "test_helpers.h"

using namespace lensbake::optics;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

const std::string source_dir = LENSBAKE_SOURCE_DIR;

// --- a small .zmx writer (what OpticStudio writes, trimmed to what a lens needs) ------------

// A prescription as a sequential .zmx: the object at infinity, one SURF per row (the stop row a
// plane dummy surface with STOP), model glasses from n_d and V_d, the image surface last. Lines
// lensbake skips (HIDE, MIRR, POPS, wavelengths, fields) are written too, as OpticStudio does.
std::string to_zmx(const Prescription& p, std::string_view eol = "\n") {
    std::string out;
    const auto line = [&](std::string_view text) {
        out += text;
        out += eol;
    };
    line("VERS 190513 80 123457 L123457");
    line("MODE SEQ");
    line(fmt::format("NAME {}", p.name));
    line("NOTE 0 written by tests/zemax_test.cpp");
    line("UNIT MM X W X CM MR CPMM");
    line("ENPD 2.0E+1");
    line("ENVD 2.0E+1 1 0");
    line("GFAC 0 0");
    line("GCAT SCHOTT OHARA");
    line("XFLN 0 0 0 0 0 0 0 0 0 0 0 0");
    line("YFLN 0 7 14 0 0 0 0 0 0 0 0 0");
    line("WAVM 1 5.875618E-1 1");
    line("PWAV 1");
    line("SURF 0");
    line("  TYPE STANDARD");
    line("  CURV 0.0 0 0 0 0 \"\"");
    line("  HIDE 0 0 0 0 0 0 0 0 0 0");
    line("  DISZ INFINITY");
    for (size_t i = 0; i < p.surfaces.size(); ++i) {
        const Surface& s = p.surfaces[i];
        const bool polynomial =
            std::any_of(s.asphere_a.begin(), s.asphere_a.end(), [](double a) { return a != 0.0; });
        line(fmt::format("SURF {}", i + 1));
        if (s.is_stop) line("  STOP");
        line(fmt::format("  TYPE {}", polynomial ? "EVENASPH" : "STANDARD"));
        line(fmt::format("  CURV {:.17g} 0 0 0 0 \"\"", s.radius_mm == 0 ? 0.0 : 1 / s.radius_mm));
        line("  HIDE 0 0 0 0 0 0 0 0 0 0");
        line("  MIRR 2 0");
        if (polynomial) {
            line("  PARM 1 0");
            for (int j = 0; j < kAsphereTerms; ++j)
                line(fmt::format("  PARM {} {:.17g}", 2 + j, s.asphere_a[static_cast<size_t>(j)]));
        }
        line("  SLAB 1");
        line(fmt::format("  DISZ {:.17g}", s.thickness_mm));
        if (s.n_d != 1.0)
            line(fmt::format("  GLAS ___BLANK 1 0 {:.17g} {:.17g} 0 0 0 0 0 0", s.n_d, s.abbe_v_d));
        if (s.conic != 0.0) line(fmt::format("  CONI {:.17g}", s.conic));
        line(fmt::format("  DIAM {:.17g} 1 0 0 1 \"\"", s.aperture_diameter_mm / 2));
        line("  POPS 0 0 0 0 0 0 0 0 1 1 1 1 0 0 0 0");
    }
    line(fmt::format("SURF {}", p.surfaces.size() + 1));
    line("  TYPE STANDARD");
    line("  CURV 0.0 0 0 0 0 \"\"");
    line("  DISZ 0");
    line("  DIAM 2.0E+1 0 0 0 1 \"\"");
    return out;
}

// UTF-8 -> UTF-16 (surrogate pairs above U+FFFF) with a byte order mark.
std::string to_utf16(std::string_view utf8, bool big_endian) {
    std::string out;
    const auto unit = [&](std::uint32_t u) {
        const char hi = static_cast<char>(u >> 8), lo = static_cast<char>(u & 0xFF);
        out += big_endian ? hi : lo;
        out += big_endian ? lo : hi;
    };
    unit(0xFEFF);
    for (size_t i = 0; i < utf8.size();) {
        const auto c = static_cast<std::uint8_t>(utf8[i]);
        const size_t n = c < 0x80 ? 1 : c < 0xE0 ? 2 : c < 0xF0 ? 3 : 4;
        std::uint32_t cp = n == 1 ? c : n == 2 ? c & 0x1F : n == 3 ? c & 0x0F : c & 0x07;
        for (size_t k = 1; k < n; ++k)
            cp = (cp << 6) | (static_cast<std::uint8_t>(utf8[i + k]) & 0x3F);
        i += n;
        if (cp >= 0x10000) {
            unit(0xD800 + ((cp - 0x10000) >> 10));
            unit(0xDC00 + ((cp - 0x10000) & 0x3FF));
        } else {
            unit(cp);
        }
    }
    return out;
}

Prescription load_ok(const std::string& path) {
    auto p = load_lens(path);
    INFO(path);
    REQUIRE(p);
    return *p;
}

Prescription zmx_ok(std::string_view bytes, std::string_view name = "test.zmx") {
    auto p = parse_zemax(bytes, name);
    if (!p) FAIL(p.error());
    return *p;
}

// Rows equal as the .zmx carries them: radius through 1 / curvature (to rounding), the rest
// exactly; the stop's shape and the header lines are not part of a .zmx.
void require_same_rows(const Prescription& a, const Prescription& b) {
    REQUIRE(a.surfaces.size() == b.surfaces.size());
    for (size_t i = 0; i < a.surfaces.size(); ++i) {
        INFO("row " << i + 1);
        const Surface &s = a.surfaces[i], &t = b.surfaces[i];
        if (s.radius_mm == 0.0)
            CHECK(t.radius_mm == 0.0);
        else
            CHECK(t.radius_mm == Approx(s.radius_mm).epsilon(1e-14));
        CHECK(t.thickness_mm == s.thickness_mm);
        CHECK(t.n_d == s.n_d);
        CHECK(t.abbe_v_d == s.abbe_v_d);
        CHECK(t.aperture_diameter_mm == s.aperture_diameter_mm);
        CHECK(t.is_stop == s.is_stop);
        CHECK(t.conic == s.conic);
        CHECK(t.asphere_a == s.asphere_a);
    }
    const auto ga = analyze(a), gb = analyze(b);
    REQUIRE(ga);
    REQUIRE(gb);
    CHECK(gb->efl_mm == Approx(ga->efl_mm).epsilon(1e-12));
}

std::vector<std::string> shipped_lenses() {
    std::vector<std::string> paths;
    for (const auto& e : std::filesystem::directory_iterator(source_dir + "/lenses"))
        if (e.path().extension() == ".lens") paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
    return paths;
}

std::string write_temp(const std::string& name, std::string_view bytes) {
    const auto path = lensbake::testing::temp_dir_named("zemax") / name;
    std::ofstream f(path, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return path.string();
}

}  // namespace

// --- (1) the shipped lenses through .zmx ------------------------------------------------------

TEST_CASE("zemax: every shipped lens written as .zmx reads back row by row, in every encoding",
          "[optics][zemax]") {
    const auto paths = shipped_lenses();
    REQUIRE(paths.size() >= 6);
    for (const std::string& path : paths) {
        const Prescription lens = load_ok(path);
        const std::string lf = to_zmx(lens);
        const std::string crlf = to_zmx(lens, "\r\n");
        struct Variant {
            const char* name;
            std::string bytes;
        };
        const Variant variants[] = {{"UTF-8 LF", lf},
                                    {"UTF-8 CRLF", crlf},
                                    {"UTF-8 BOM", "\xEF\xBB\xBF" + lf},
                                    {"UTF-16 LE CRLF", to_utf16(crlf, false)},
                                    {"UTF-16 BE LF", to_utf16(lf, true)},
                                    {"UTF-16 LE, no BOM", to_utf16(crlf, false).substr(2)}};
        for (const Variant& v : variants) {
            INFO(path << ", " << v.name);
            const Prescription back = zmx_ok(v.bytes);
            CHECK(back.name == lens.name);
            CHECK(back.source == "Zemax file test.zmx");
            require_same_rows(lens, back);
        }
    }
}

TEST_CASE(
    "zemax: load_lens reads .zmx and .ZMX files; bake convert writes a .lens that reads "
    "back the same and names its source",
    "[optics][zemax]") {
    const Prescription lens = load_ok(source_dir + "/lenses/canon-rf-50mm-f1.8.lens");
    const std::string zmx = write_temp("canon.ZMX", to_utf16(to_zmx(lens, "\r\n"), false));
    const Prescription read = load_ok(zmx);
    require_same_rows(lens, read);
    CHECK(read.path == zmx);

    const std::string out = (lensbake::testing::temp_dir_named("zemax") / "canon.lens").string();
    const auto r = lensbake::testing::run_command(
        fmt::format("'{}/bake' convert '{}' -o '{}'", LENSBAKE_BIN_DIR, zmx, out));
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
    std::ifstream in(out);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    CHECK_THAT(text, Contains("# converted by bake convert from canon.ZMX"));
    CHECK_THAT(text, Contains("source           Zemax file"));
    const Prescription converted = load_ok(out);
    REQUIRE(converted.surfaces.size() == read.surfaces.size());
    for (size_t i = 0; i < read.surfaces.size(); ++i) {  // the native file is exact
        CHECK(converted.surfaces[i].radius_mm == read.surfaces[i].radius_mm);
        CHECK(converted.surfaces[i].asphere_a == read.surfaces[i].asphere_a);
        CHECK(converted.surfaces[i].aperture_diameter_mm == read.surfaces[i].aperture_diameter_mm);
    }

    const auto inspect = lensbake::testing::run_command(
        fmt::format("'{}/bake' inspect '{}'", LENSBAKE_BIN_DIR, zmx));
    CHECK(inspect.exit_code == 0);
    CHECK_THAT(inspect.output, Contains("effective focal length (EFL)       49.56"));

    const auto not_lens = lensbake::testing::run_command(
        fmt::format("'{}/bake' convert '{}' -o '{}.svg'", LENSBAKE_BIN_DIR, zmx, out));
    CHECK(not_lens.exit_code != 0);
    CHECK_THAT(not_lens.output, Contains("give a .lens file name"));
}

// --- (2) published designs typed in from their tables ---------------------------------------

// US patent 2,673,491 (Tronnier), as W. J. Smith, Modern Lens Design, p. 312 tabulates it for a
// focal length of 100 mm (/work/shared/LENSES.md lists it scaled to 50 mm; here the book's own
// 100 mm numbers, with the model glasses' n_d and V_d, the stop on a dummy plane). The book
// rounds radii to 0.01 mm and indices to 3 decimals: the EFL is 100 mm within 1 %.
constexpr std::string_view tronnier_zmx = R"(VERS 190513 80 123457 L123457
MODE SEQ
NAME Double Gauss f/2 (US 2,673,491, Tronnier; Smith MLD p. 312)
UNIT MM X W X CM MR CPMM
FNUM 2 0
SURF 0
  TYPE STANDARD
  CURV 0.0 0 0 0 0 ""
  DISZ INFINITY
SURF 1
  TYPE STANDARD
  CURV 1.6963528413910092E-002 0 0 0 0 ""
  DISZ 7.52
  GLAS ___BLANK 1 0 1.67 47.1 0 0 0 0 0 0
  DIAM 25.2 1 0 0 1 ""
SURF 2
  CURV 5.894141223623718E-003 0 0 0 0 ""
  DISZ 0.24
  DIAM 25.2 1 0 0 1 ""
SURF 3
  CURV 2.594033722438392E-002 0 0 0 0 ""
  DISZ 8.05
  GLAS ___BLANK 1 0 1.67 47.1 0 0 0 0 0 0
  DIAM 23 1 0 0 1 ""
SURF 4
  CURV 1.226391954868776E-002 0 0 0 0 ""
  DISZ 6.55
  GLAS ___BLANK 1 0 1.699 30.1 0 0 0 0 0 0
  DIAM 23 1 0 0 1 ""
SURF 5
  CURV 3.92156862745098E-002 0 0 0 0 ""
  DISZ 11.41
  DIAM 18 1 0 0 1 ""
SURF 6
  STOP
  CURV 0.0 0 0 0 0 ""
  DISZ 9
  DIAM 17.1 1 0 0 1 ""
SURF 7
  CURV -3.449465332873405E-002 0 0 0 0 ""
  DISZ 2.36
  GLAS ___BLANK 1 0 1.603 38.0 0 0 0 0 0 0
  DIAM 17 1 0 0 1 ""
SURF 8
  CURV 1.226391954868776E-002 0 0 0 0 ""
  DISZ 12.13
  GLAS ___BLANK 1 0 1.658 57.3 0 0 0 0 0 0
  DIAM 20 1 0 0 1 ""
SURF 9
  CURV -2.452783909737552E-002 0 0 0 0 ""
  DISZ 0.38
  DIAM 20 1 0 0 1 ""
SURF 10
  CURV 1.1439946003454864E-003 0 0 0 0 ""
  DISZ 6.44
  GLAS ___BLANK 1 0 1.717 48.0 0 0 0 0 0 0
  DIAM 20 1 0 0 1 ""
SURF 11
  CURV -1.2584948401711553E-002 0 0 0 0 ""
  DISZ 0
  DIAM 20 1 0 0 1 ""
SURF 12
  TYPE STANDARD
  CURV 0.0 0 0 0 0 ""
  DISZ 0
)";

TEST_CASE("zemax: the Tronnier double Gauss from its published table has EFL 100 mm within 1 %",
          "[optics][zemax]") {
    const Prescription p = zmx_ok(tronnier_zmx, "tronnier.zmx");
    REQUIRE(p.surfaces.size() == 11);
    CHECK(p.surfaces[0].radius_mm == Approx(58.95).epsilon(1e-12));
    CHECK(p.surfaces[0].aperture_diameter_mm == 50.4);  // DIAM is the semi-diameter
    CHECK(p.surfaces[5].is_stop);
    CHECK(p.surfaces[5].aperture_diameter_mm == 34.2);
    const auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->efl_mm == Approx(100.0).epsilon(0.01));
    // and it is the shipped 100 mm lens (lenses/double-gauss-100mm.lens), row by row
    const Prescription shipped = load_ok(source_dir + "/lenses/double-gauss-100mm.lens");
    require_same_rows(shipped, p);
}

// US 2021/0263286 A1 (Canon), Example 1 (the Canon RF 50 mm F1.8 STM), surfaces 9 and 10 even
// aspheres (k = 0, A4 ... A12), numbers as lenses/canon-rf-50mm-f1.8.lens transcribes them. Its
// paraxial EFL is 49.56 mm; the lens is sold as 50 mm: within 1 %.
TEST_CASE(
    "zemax: the Canon RF 50 mm (US 2021/0263286 Example 1) with its aspheres has EFL 50 mm "
    "within 1 %",
    "[optics][zemax]") {
    const std::string rows[][2] = {
        {"28.621 4.2 1.83481 42.7 15.0", ""},
        {"68.136 0.18 1 0 14.24", ""},
        {"17.772 6.7 1.79952 42.2 12.0", ""},
        {"59.525 1.1 1.80518 25.4 10.35", ""},
        {"11.427 5.27 1 0 8.36", ""},
        {"0 6.2 1 0 8.12", "stop"},
        {"-16.726 0.9 1.67270 32.1 7.5", ""},
        {"-29.829 0.83 1 0 7.73", ""},
        {"-25.0 2.95 1.53110 55.9 7.76",
         "-4.12032e-05 -2.90015e-07 -4.67119e-09 7.90646e-11 -9.2847e-13"},
        {"-18.373 0.98 1 0 9.7", "-2.41619e-05 -3.29146e-07 1.91098e-10 -9.28593e-13 -2.29193e-13"},
        {"280.004 4.6 1.7340 51.5 12.23", ""},
        {"-34.002 0 1 0 12.85", ""}};
    std::string zmx =
        "MODE SEQ\r\nNAME Canon RF 50 mm F1.8 STM\r\nUNIT MM\r\nSURF 0\r\n  DISZ INFINITY\r\n";
    int k = 1;
    for (const auto& row : rows) {
        double r, t, n, v, semi;
        REQUIRE(std::sscanf(row[0].c_str(), "%lf %lf %lf %lf %lf", &r, &t, &n, &v, &semi) == 5);
        const bool asphere = !row[1].empty() && row[1] != "stop";
        zmx += fmt::format("SURF {}\r\n  TYPE {}\r\n", k++, asphere ? "EVENASPH" : "STANDARD");
        if (row[1] == "stop") zmx += "  STOP\r\n";
        zmx += fmt::format("  CURV {:.17g}\r\n  DISZ {}\r\n  DIAM {}\r\n", r == 0 ? 0.0 : 1 / r, t,
                           semi);
        if (n != 1) zmx += fmt::format("  GLAS ___BLANK 1 0 {} {}\r\n", n, v);
        if (asphere) {
            double a[5];
            REQUIRE(std::sscanf(row[1].c_str(), "%lf %lf %lf %lf %lf", &a[0], &a[1], &a[2], &a[3],
                                &a[4]) == 5);
            for (int j = 0; j < 5; ++j) zmx += fmt::format("  PARM {} {}\r\n", 2 + j, a[j]);
        }
    }
    zmx += fmt::format("SURF {}\r\n  DISZ 0\r\n", k);
    const Prescription p = zmx_ok(to_utf16(zmx, false), "canon.zmx");
    const auto g = analyze(p);
    REQUIRE(g);
    CHECK(g->efl_mm == Approx(50.0).epsilon(0.01));
    require_same_rows(load_ok(source_dir + "/lenses/canon-rf-50mm-f1.8.lens"), p);
}

// --- what is read besides model glasses --------------------------------------------------------

namespace {

// A singlet behind a stop; `glass` is the GLAS line of the lens's front surface (line 16).
std::string singlet(std::string_view glass = "  GLAS N-BK7 0 0 1.5168 64.17 0 0 0 0 0 0") {
    return fmt::format(R"(VERS 190513 80 123457 L123457
MODE SEQ
NAME singlet
UNIT MM X W X CM MR CPMM
SURF 0
  TYPE STANDARD
  DISZ INFINITY
SURF 1
  STOP
  DISZ 5
  DIAM 5
SURF 2
  TYPE STANDARD
  CURV 0.02
  DISZ 4
{}
  DIAM 10
SURF 3
  TYPE STANDARD
  CURV -0.01
  DISZ 95
  DIAM 10
SURF 4
  DISZ 0
)",
                       glass);
}

// singlet() with its line `line` (1-based) replaced by `text` (several lines, or none).
std::string singlet_with(int line, std::string_view text) {
    const std::string base = singlet();
    std::string out;
    int number = 1;
    size_t begin = 0;
    while (begin < base.size()) {
        const size_t end = base.find('\n', begin);
        const std::string_view l = std::string_view(base).substr(begin, end - begin);
        if (number == line) {
            if (!text.empty()) out += std::string(text) + "\n";
        } else {
            out += std::string(l) + "\n";
        }
        begin = end + 1;
        ++number;
    }
    return out;
}

}  // namespace

TEST_CASE("zemax: catalogue glasses, glasses by their numbers and pickups", "[optics][zemax]") {
    const Prescription bk7 = zmx_ok(singlet());
    REQUIRE(bk7.surfaces.size() == 3);
    CHECK(bk7.surfaces[0].is_stop);
    CHECK(bk7.surfaces[1].glass == "N-BK7");
    CHECK(bk7.surfaces[1].n_d == 1.5168);
    CHECK(bk7.surfaces[1].abbe_v_d == 64.17);
    CHECK(bk7.surfaces[1].radius_mm == 50.0);
    CHECK(bk7.surfaces[2].thickness_mm == 95.0);  // the last DISZ: to the image surface

    // an OHARA glass, the name in another case, no numbers on the line
    const Prescription lah = zmx_ok(singlet("  GLAS s-lah55v 0 0"));
    CHECK(lah.surfaces[1].glass == "S-LAH55V");
    CHECK(lah.surfaces[1].n_d == 1.83481);

    // a glass lensbake does not know, but the line carries its n_d and V_d (as OpticStudio writes)
    const Prescription hoya = zmx_ok(singlet("  GLAS TAFD25 0 0 1.90366 31.31 0 0 0 0 0 0"));
    CHECK(hoya.surfaces[1].glass.empty());
    CHECK(hoya.surfaces[1].n_d == 1.90366);
    CHECK(hoya.surfaces[1].abbe_v_d == 31.31);

    // a model glass
    const Prescription model = zmx_ok(singlet("  GLAS ___BLANK 1 0 1.6 40 0 0 0 0 0 0"));
    CHECK(model.surfaces[1].n_d == 1.6);
    CHECK(model.surfaces[1].abbe_v_d == 40);
    CHECK(model.surfaces[1].glass.empty());
}

TEST_CASE("zemax: a lens in CM, IN or METER units is the same lens in mm", "[optics][zemax]") {
    const Prescription mm =
        zmx_ok(singlet_with(13, "  TYPE EVENASPH\n  PARM 2 1e-6\n  PARM 3 -2e-9"));
    struct Unit {
        const char* name;
        double mm;
    };
    for (const Unit u : {Unit{"CM", 10.0}, Unit{"IN", 25.4}, Unit{"METER", 1000.0}}) {
        INFO(u.name);
        const double s = u.mm;
        const std::string zmx = fmt::format(
            "MODE SEQ\nUNIT {} X W X CM MR CPMM\nSURF 0\n  DISZ INFINITY\nSURF 1\n  STOP\n  DISZ "
            "{:.17g}\n  DIAM {:.17g}\nSURF 2\n  TYPE EVENASPH\n  PARM 2 {:.17g}\n  PARM 3 "
            "{:.17g}\n  "
            "CURV {:.17g}\n  DISZ {:.17g}\n  GLAS N-BK7 0 0\n  DIAM {:.17g}\nSURF 3\n  CURV "
            "{:.17g}\n  DISZ {:.17g}\n  DIAM {:.17g}\nSURF 4\n  DISZ 0\n",
            u.name, 5 / s, 5 / s, 1e-6 * std::pow(s, 3), -2e-9 * std::pow(s, 5), 0.02 * s, 4 / s,
            10 / s, -0.01 * s, 95 / s, 10 / s);
        const Prescription p = zmx_ok(zmx);
        REQUIRE(p.surfaces.size() == mm.surfaces.size());
        for (size_t i = 0; i < p.surfaces.size(); ++i) {
            const Surface &a = mm.surfaces[i], &b = p.surfaces[i];
            CHECK(b.radius_mm == Approx(a.radius_mm).epsilon(1e-12));
            CHECK(b.thickness_mm == Approx(a.thickness_mm).epsilon(1e-12));
            CHECK(b.aperture_diameter_mm == Approx(a.aperture_diameter_mm).epsilon(1e-12));
            for (int j = 0; j < kAsphereTerms; ++j)
                CHECK(b.asphere_a[static_cast<size_t>(j)] ==
                      Approx(a.asphere_a[static_cast<size_t>(j)]).epsilon(1e-12).margin(1e-30));
        }
    }
}

TEST_CASE("zemax: a conic, a glass pickup and a CLAP aperture", "[optics][zemax]") {
    const Prescription p = zmx_ok(singlet_with(
        14, "  CURV 0.02\n  CONI -0.5\n  CLAP 0 9 0"));  // CLAP's radius wins over DIAM
    CHECK(p.surfaces[1].conic == -0.5);
    CHECK(p.surfaces[1].aperture_diameter_mm == 18.0);
    // a doublet: the second element picks its glass up from SURF 2
    const std::string doublet = singlet_with(
        22,
        "  DIAM 10\nSURF 4\n  CURV -0.005\n  DISZ 3\n  GLAS N-BK7 2 2\n  DIAM 10\nSURF 5\n  "
        "CURV -0.004\n  DISZ 90\n  DIAM 10");
    std::string fixed = doublet;
    fixed.replace(fixed.find("SURF 4\n  DISZ 0"), 15, "SURF 6\n  DISZ 0");
    const Prescription d = zmx_ok(fixed);
    REQUIRE(d.surfaces.size() == 5);
    CHECK(d.surfaces[3].glass == "N-BK7");
    CHECK(d.surfaces[3].n_d == 1.5168);
}

// --- (3) refused input ---------------------------------------------------------------------

TEST_CASE("zemax: what lensbake cannot model is refused with file:line naming the surface",
          "[optics][zemax]") {
    struct Bad {
        const char* what;
        int line;              // singlet()'s line replaced
        const char* text;      // by this
        int error_line;        // expected in "bad.zmx:LINE: "
        const char* contains;  // expected in the message
    };
    const Bad cases[] = {
        {"toroidal", 13, "  TYPE TOROIDAL", 13, "SURF 2: surface type TOROIDAL is not supported"},
        {"coordinate break", 13, "  TYPE COORDBRK", 13, "coordinate break tilts or decenters"},
        {"paraxial", 13, "  TYPE PARAXIAL", 13, "PARAXIAL is not supported"},
        {"grid sag", 13, "  TYPE GRID_SAG", 13, "GRID_SAG is not supported"},
        {"mirror", 16, "  GLAS MIRROR 0 0", 16, "SURF 2: GLAS MIRROR"},
        {"non-sequential", 2, "MODE NSC", 2, "non-sequential"},
        {"unknown unit", 4, "UNIT FT X W X CM MR CPMM", 4, "unknown lens unit"},
        {"decentered aperture", 17, "  DIAM 10\n  OBDC 0.5 0", 18, "decentered aperture"},
        {"a tilt it does not know", 17, "  DIAM 10\n  DECX 1", 18,
         "SURF 2: unknown surface data 'DECX'"},
        {"obscuration", 17, "  DIAM 10\n  OBSC 0 2", 18, "obscuration"},
        {"annular aperture", 17, "  CLAP 1 5 0", 17, "annular"},
        {"ignored surface", 17, "  DIAM 10\n  IGNR 1", 18, "ignored"},
        {"missing DISZ", 15, "", 12, "SURF 2: no DISZ"},
        {"missing DIAM", 17, "", 12, "SURF 2: no DIAM"},
        {"DISZ INFINITY inside the lens", 15, "  DISZ INFINITY", 15, "only the object surface"},
        {"CURV not a number", 14, "  CURV abc", 14, "expected a number, found 'abc'"},
        {"DISZ nan", 15, "  DISZ nan", 15, "'nan' is not a finite number"},
        {"DISZ 1e400", 15, "  DISZ 1e400", 15, "out of range"},
        {"DIAM inf", 17, "  DIAM inf", 17, "'inf' is not a finite number"},
        {"huge radius", 14, "  CURV 1e-300", 12, "out of range"},
        {"huge aperture", 17, "  DIAM 1e13", 12, "out of range"},
        {"negative aperture", 17, "  DIAM -1", 12, "the aperture diameter must be > 0"},
        {"missing glass", 16, "  GLAS FOO-77 0 0 0 0", 16, "unknown glass 'FOO-77'"},
        {"missing glass, no numbers", 16, "  GLAS FOO-77", 16, "gives no n_d and V_d"},
        {"offset glass", 16, "  GLAS N-BK7 4 0 1.5 60", 16, "solve type 4 (offset)"},
        {"model glass out of range", 16, "  GLAS ___BLANK 1 0 7.5 30", 16, "out of range"},
        {"model glass without numbers", 16, "  GLAS ___BLANK 1 0", 16, "needs n_d and V_d"},
        {"pickup from a later surface", 16, "  GLAS N-BK7 2 5", 16, "pickup surface"},
        {"r^2 term", 13, "  TYPE EVENASPH\n  PARM 1 0.001", 14, "r^2 term"},
        {"PARM beyond r^16", 13, "  TYPE EVENASPH\n  PARM 12 1e-9", 14, "PARM 1 ... 8"},
        {"absurd PARM index", 13, "  TYPE EVENASPH\n  PARM 99999 0", 14, "PARM index"},
        {"stop on a curved surface", 13, "  TYPE STANDARD\n  STOP", 12, "STOP is on a curved"},
        {"no stop", 9, "", 23, "no STOP surface"},
        {"curved image surface", 24, "  DISZ 0\n  CURV 0.01", 23, "image surface is curved"},
        {"surfaces out of order", 18, "SURF 7", 18, "expected SURF 3"},
        {"SURF without a number", 18, "SURF", 18, "SURF takes one number"},
        {"glass in front of the stop", 7, "  DISZ INFINITY\n  GLAS N-BK7 0 0", 8,
         "object space must be air"},
    };
    for (const Bad& c : cases) {
        INFO(c.what);
        const auto p = parse_zemax(singlet_with(c.line, c.text), "bad.zmx");
        REQUIRE_FALSE(p);
        CHECK_THAT(p.error(), StartsWith(fmt::format("bad.zmx:{}: ", c.error_line)));
        CHECK_THAT(p.error(), Contains(c.contains));
    }
}

TEST_CASE("zemax: truncated, empty, foreign and absurd files are refused with a line",
          "[optics][zemax]") {
    const auto refused = [](std::string_view bytes, int line, std::string_view contains) {
        const auto p = parse_zemax(bytes, "x.zmx");
        REQUIRE_FALSE(p);
        CHECK_THAT(p.error(), StartsWith(fmt::format("x.zmx:{}: ", line)));
        CHECK_THAT(p.error(), Contains(std::string(contains)));
    };
    const std::string good = singlet();
    // cut after line N
    const auto first_lines = [&](int n) {
        size_t at = 0;
        for (int k = 0; k < n; ++k) at = good.find('\n', at) + 1;
        return good.substr(0, at);
    };
    SECTION("truncated") {
        refused(first_lines(10), 10, "2 SURF block(s)");
        refused(first_lines(14), 12, "image surface is curved");  // SURF 2 became the image
        refused(first_lines(20), 18, "image surface is curved");
        const std::string utf16 = to_utf16(good, false);
        refused(utf16.substr(0, utf16.size() - 1), 1, "odd number of bytes");
        refused(utf16.substr(0, 40) + std::string("\x00\xD8"
                                                  "A"
                                                  "\x00",
                                                  4),
                1, "unpaired surrogate");
    }
    SECTION("empty or not a .zmx") {
        refused("", 1, "no SURF blocks");
        std::ifstream in(source_dir + "/lenses/double-gauss-50mm.lens");
        const std::string native((std::istreambuf_iterator<char>(in)), {});
        refused(native, 25, "not a Zemax sequential lens file");
        refused("29.475 3.76 1.67 25.2\n0 4.5 0 17.1\n", 2, "no SURF blocks");
        refused(std::string("SURF 0\n  DISZ 1\x01\n", 17), 2, "not a text file");
        refused(std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16), 1, "not a text file");
    }
    SECTION("absurd counts and sizes") {
        std::string many = "MODE SEQ\nSURF 0\n  DISZ INFINITY\n";
        for (int k = 1; k < 400; ++k) many += fmt::format("SURF {}\n  DISZ 1\n  DIAM 1\n", k);
        refused(many, 1 + 3 * 258, "too many surfaces");
        refused("SURF 0\nSURF 1000000000\n", 2, "expected an integer from 0 to");
        refused("SURF 0\nSURF 5\n", 2, "expected SURF 1");
        refused(std::string(max_zemax_file_bytes + 1, ' '), 1, "larger than");
        refused("NOTE " + std::string(max_zemax_line_bytes, 'x') + "\n", 1, "longer than");
    }
}

TEST_CASE("zemax: load_lens refuses a .zmx that is missing, with the path", "[optics][zemax]") {
    const auto p = load_lens("/nonexistent/lens.zmx");
    REQUIRE_FALSE(p);
    CHECK_THAT(p.error(), StartsWith("/nonexistent/lens.zmx"));
}

TEST_CASE("zemax: the fuzzer's .zmx seeds (tests/data/zemax) are lenses; UTF-16 and UTF-8 agree",
          "[optics][zemax]") {
    const std::string dir = source_dir + "/tests/data/zemax/";
    for (const auto& e : std::filesystem::directory_iterator(dir)) load_ok(e.path().string());
    require_same_rows(load_ok(dir + "double-gauss-100mm.zmx"),
                      load_ok(dir + "double-gauss-100mm-utf16le.zmx"));
    CHECK(load_ok(dir + "singlet-asphere.zmx").surfaces[2].asphere_a[0] == 1e-6);
}
