// Lens file parsers and validation (common/optics/lens_file.h, docs/lens-format.md).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "common/optics/lens_file.h"

using namespace lensbake::optics;

namespace {

const std::string source_dir = LENSBAKE_SOURCE_DIR;
const std::string lens_dir = source_dir + "/lenses/";
const std::string data_dir = source_dir + "/tests/data/lenses/";

std::string read_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    REQUIRE(in);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

// Everything optical about two surface lists is equal (the file lines may differ).
void require_same_surfaces(const Prescription& a, const Prescription& b) {
    REQUIRE(a.surfaces.size() == b.surfaces.size());
    for (size_t i = 0; i < a.surfaces.size(); ++i) {
        INFO("surface " << i + 1);
        const Surface& s = a.surfaces[i];
        const Surface& t = b.surfaces[i];
        CHECK(s.radius_mm == t.radius_mm);
        CHECK(s.thickness_mm == t.thickness_mm);
        CHECK(s.n_d == t.n_d);
        // a .dat file has no Abbe numbers: where one side has none, there is nothing to compare
        CHECK((s.abbe_v_d == 0.0 || t.abbe_v_d == 0.0 || s.abbe_v_d == t.abbe_v_d));
        CHECK(s.aperture_diameter_mm == t.aperture_diameter_mm);
        CHECK(s.is_stop == t.is_stop);
    }
}

Prescription load_ok(const std::string& path) {
    const auto p = load_lens(path);
    INFO(path);
    if (!p) FAIL(p.error());
    return *p;
}

}  // namespace

TEST_CASE("lens_file: every shipped lens loads in both formats with identical surfaces",
          "[optics]") {
    struct Shipped {
        const char* stem;
        size_t surface_count;
        size_t stop_index;
        double focal_length_mm;
    };
    // counts and stop positions read off the tables of shared LENSES.md
    const Shipped lens = GENERATE(values<Shipped>({{"double-gauss-50mm", 11, 5, 50.0},
                                                   {"double-gauss-100mm", 11, 5, 100.0},
                                                   {"wide-angle-22mm", 13, 5, 22.0},
                                                   {"telephoto-250mm", 7, 3, 250.0},
                                                   {"fisheye-10mm", 12, 6, 10.0}}));
    INFO(lens.stem);
    const Prescription native = load_ok(lens_dir + lens.stem + ".lens");
    const Prescription dat = load_ok(data_dir + lens.stem + ".dat");
    require_same_surfaces(native, dat);

    CHECK(native.surfaces.size() == lens.surface_count);
    CHECK(diaphragm_index(native) == lens.stop_index);
    CHECK(diaphragm_index(dat) == lens.stop_index);
    CHECK(native.nominal_focal_length_mm == lens.focal_length_mm);
    CHECK_FALSE(native.name.empty());
    CHECK(native.source.find("Modern Lens Design") != std::string::npos);
    CHECK(native.path == lens_dir + lens.stem + ".lens");
    // the stop is the diaphragm: planar with air behind
    const Surface& stop = native.surfaces[lens.stop_index];
    CHECK(stop.radius_mm == 0.0);
    CHECK(stop.n_d == 1.0);
    // each row remembers its line: rows are on increasing lines
    for (size_t i = 1; i < native.surfaces.size(); ++i)
        CHECK(native.surfaces[i].line > native.surfaces[i - 1].line);
    // every lens is to be focused: the last row's thickness is 0
    CHECK(native.surfaces.back().thickness_mm == 0.0);
}

TEST_CASE("lens_file: double Gauss 50 mm reads the published numbers", "[optics]") {
    const Prescription p = load_ok(lens_dir + "double-gauss-50mm.lens");
    CHECK(p.name == "Double Gauss 50 mm f/2, 22 deg half field");
    CHECK(p.source ==
          "US patent 2,673,491 (Tronnier); W. J. Smith, Modern Lens Design, p. 312; scaled from "
          "100 mm");
    const Surface& first = p.surfaces.front();
    CHECK(first.radius_mm == 29.475);
    CHECK(first.thickness_mm == 3.76);
    CHECK(first.n_d == 1.67);
    CHECK(first.abbe_v_d == 47.1);
    CHECK(first.aperture_diameter_mm == 25.2);
    CHECK(first.line == 8);
    CHECK(p.surfaces[5].is_stop);
    CHECK(p.surfaces[5].thickness_mm == 4.5);
    CHECK(p.surfaces[5].aperture_diameter_mm == 17.1);
    CHECK(p.surfaces.back().radius_mm == -39.73);
    // 3.76 + 0.12 + 4.025 + 3.275 + 5.705 + 4.5 + 1.18 + 6.065 + 0.19 + 3.22, added by hand
    CHECK(last_vertex_z_mm(p) == Approx(32.04).margin(1e-12));
}

TEST_CASE("lens_file: the 100 mm double Gauss is the 50 mm one with every length doubled",
          "[optics]") {
    const Prescription p50 = load_ok(lens_dir + "double-gauss-50mm.lens");
    const Prescription p100 = load_ok(lens_dir + "double-gauss-100mm.lens");
    REQUIRE(p50.surfaces.size() == p100.surfaces.size());
    for (size_t i = 0; i < p50.surfaces.size(); ++i) {
        INFO("surface " << i + 1);
        const Surface& a = p50.surfaces[i];
        const Surface& b = p100.surfaces[i];
        // doubling is exact in binary and decimal parsing rounds correctly: exact equality
        CHECK(b.radius_mm == 2.0 * a.radius_mm);
        CHECK(b.thickness_mm == 2.0 * a.thickness_mm);
        CHECK(b.aperture_diameter_mm == 2.0 * a.aperture_diameter_mm);
        CHECK(b.n_d == a.n_d);
        CHECK(b.is_stop == a.is_stop);
    }
}

TEST_CASE("lens_file: the paper's column order equals the pbrt file", "[optics]") {
    const Prescription pbrt = load_ok(data_dir + "double-gauss-50mm.dat");
    const Prescription paper = load_ok(data_dir + "double-gauss-50mm-paper-order.dat");
    require_same_surfaces(pbrt, paper);
    // the declaration also accepts pbrt's own order, spelled out
    const std::string declared_pbrt = "# columns: radius thickness ior aperture\n" +
                                      read_file(data_dir + "double-gauss-50mm.dat");
    const auto p = parse_lens(declared_pbrt, LensFormat::pbrt_dat, "declared.dat");
    REQUIRE(p);
    require_same_surfaces(pbrt, *p);
}

TEST_CASE("lens_file: small valid files", "[optics]") {
    SECTION("native: V_d, a leading plus sign and a trailing comment") {
        const Prescription p = load_ok(data_dir + "singlet.lens");
        REQUIRE(p.surfaces.size() == 3);
        CHECK(p.name.empty());
        CHECK(p.nominal_focal_length_mm == 0.0);
        CHECK(p.surfaces[0].is_stop);
        CHECK(p.surfaces[1].n_d == 1.5168);
        CHECK(p.surfaces[1].abbe_v_d == 64.17);
        CHECK(p.surfaces[2].thickness_mm == 40.0);
        CHECK(p.surfaces[2].line == 5);
    }
    SECTION("zero air thickness between profiles that touch but never cross") {
        const Prescription p = load_ok(data_dir + "zero-air-gap-ok.dat");
        REQUIRE(p.surfaces.size() == 5);
        CHECK(p.surfaces[2].thickness_mm == 0.0);
    }
    SECTION("CRLF line endings and a byte order mark read the same") {
        const std::string text = read_file(data_dir + "wide-angle-22mm.dat");
        std::string crlf = "\xEF\xBB\xBF";
        for (const char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
        const auto a = parse_lens(text, LensFormat::pbrt_dat, "lf.dat");
        const auto b = parse_lens(crlf, LensFormat::pbrt_dat, "crlf.dat");
        REQUIRE(a);
        REQUIRE(b);
        require_same_surfaces(*a, *b);
        CHECK(a->surfaces[3].line == b->surfaces[3].line);
    }
}

namespace {

struct BadCase {
    const char* file;  // in tests/data/lenses/
    int line;          // the line the message must name
    std::vector<const char*> words;
};

}  // namespace

TEST_CASE("lens_file: each validation error names its line and the problem", "[optics]") {
    const BadCase c = GENERATE(values<BadCase>({
        {"bad-empty.dat", 1, {"no surfaces"}},
        {"bad-comments-only.dat", 3, {"no surfaces"}},
        {"bad-empty.lens", 1, {"no surfaces"}},
        {"bad-header-only.lens", 3, {"no surfaces"}},
        {"bad-nul-byte.dat", 2, {"not a text file", "NUL"}},
        {"bad-invalid-utf8.dat", 3, {"not a text file", "UTF-8"}},
        {"bad-control-char.lens", 2, {"not a text file", "control character 0x1B"}},
        {"bad-non-numeric.dat", 3, {"column 2 (thickness)", "expected a number", "'abc'"}},
        {"bad-missing-column.dat", 3, {"found 3", "column 4 (aperture) is missing"}},
        {"bad-extra-column.dat", 4, {"expected 4 columns", "found 5", "'7'"}},
        {"bad-inf.dat", 3, {"column 1 (radius)", "'inf' is not a finite number"}},
        {"bad-nan.lens", 3, {"column 3 (thickness)", "'nan' is not a finite number"}},
        {"bad-out-of-range.dat", 2, {"column 4 (aperture)", "'1e999' is out of range"}},
        {"bad-aperture-zero.dat", 3, {"aperture diameter must be > 0", "found 0"}},
        {"bad-aperture-negative.dat", 4, {"aperture diameter must be > 0", "found -20"}},
        {"bad-radius-below-semi-aperture.dat", 3, {"|radius| 8", "semi-aperture 10"}},
        {"bad-ior-below-one.dat", 3, {"index of refraction must be >= 1", "0.8"}},
        {"bad-curved-stop.dat", 2, {"aperture stop", "radius must be 0", "found 5"}},
        {"bad-negative-thickness.dat", 2, {"negative thickness -2"}},
        {"bad-zero-thickness-glass.dat", 4, {"glass of zero thickness", "n_d 1.5"}},
        {"bad-negative-thickness-glass.dat", 3, {"glass of negative thickness", "-3"}},
        {"bad-crossing-air.dat", 4, {"cross", "(line 5)", "the air between them"}},
        {"bad-crossing-glass.dat", 2, {"cross", "(line 3)", "the glass between them"}},
        {"bad-no-stop.dat", 3, {"no aperture stop row"}},
        {"bad-two-stops.dat", 5, {"second aperture stop", "first is on line 2"}},
        {"bad-columns.dat", 2, {"unknown column list 'radius ior thickness aperture'"}},
        {"bad-columns-after-rows.dat", 3, {"column declaration must come before the first row"}},
        {"bad-glass-before-stop.dat", 3, {"stop must have air in front", "line 2"}},
        {"bad-glass-behind-last.dat", 3, {"last surface must have air behind it"}},
        {"bad-no-magic.lens", 2, {"expected 'lensbake-lens 1'", "'name Test singlet'"}},
        {"bad-version.lens", 2, {"unsupported format version '2'", "known: 1"}},
        {"bad-unknown-directive.lens",
         4,
         {"unknown directive 'surfce'", "valid: name, source, focal_length_mm, surface, stop"}},
        {"bad-unknown-key.lens", 3, {"unknown key 'conik' (known on a surface row:"}},
        {"bad-duplicate-name.lens", 3, {"'name' given twice", "first on line 2"}},
        {"bad-header-after-surface.lens",
         4,
         {"'focal_length_mm' must come before the first surface", "line 2"}},
        {"bad-v-d.lens", 3, {"column 5 (V_d)", "expected a number", "'abc'"}},
        {"bad-n-d-zero.lens", 2, {"index of refraction must be >= 1", "write a 'stop' row"}},
        {"bad-missing-column.lens", 3, {"column 3 (aperture) is missing", "a stop row is"}},
    }));
    const std::string path = data_dir + c.file;
    const auto p = load_lens(path);
    INFO(c.file);
    REQUIRE_FALSE(p);
    INFO(p.error());
    CHECK(p.error().rfind(fmt::format("{}:{}: ", path, c.line), 0) == 0);
    for (const char* word : c.words) CHECK(p.error().find(word) != std::string::npos);
    // only the distance-from-previous trap gets the hint
    CHECK(p.error().find("distance from the previous surface") == std::string::npos);
}

TEST_CASE("lens_file: parse errors in small inline texts", "[optics]") {
    struct InlineCase {
        LensFormat format;
        const char* text;
        int line;
        const char* words;
    };
    constexpr LensFormat dat = LensFormat::pbrt_dat;
    constexpr LensFormat lens = LensFormat::native;
    const InlineCase c = GENERATE(values<InlineCase>({
        {dat,
         "# columns: radius aperture ior thickness\n# Columns: radius, aperture, ior, thickness\n",
         2, "columns declared twice (first on line 1)"},
        {dat, "0 2 0 10\n50 +-3 1.5 20\n-50 40 1 20\n", 2, "expected a number, found '+-3'"},
        {dat, "0 2 0 10\n50 0x10 1.5 20\n-50 40 1 20\n", 2, "expected a number, found '0x10'"},
        {dat, "0 2 0 10\n50 3 1.5.2 20\n-50 40 1 20\n", 2, "expected a number, found '1.5.2'"},
        {dat, "0 2 0 10\n-infinity 3 1.5 20\n", 2, "'-infinity' is not a finite number"},
        {dat, "0 2 0 10\n50 3 NaN 20\n", 2, "'NaN' is not a finite number"},
        {dat, "0 2 0 10\n50 3 6 20\n-50 40 1 20\n", 2, "index of refraction 6 is out of range"},
        {dat, "0 2 0 10\n\n\n  50 3 1.5 20  # ok\n-50 40 1\t20e0 \n0 1 1 1e7\n", 6,
         "aperture diameter 10000000 mm is out of range"},
        {lens, "lensbake-lens 1 extra\n", 1,
         "expected 'lensbake-lens 1', found 'lensbake-lens 1 extra'"},
        {lens, "lensbake-lens 1\nstop 2 10 7\n", 2, "unexpected '7' after column 3"},
        {lens, "lensbake-lens 1\nstop 2 10 =3\n", 2, "expected key=value, found '=3'"},
        {lens, "lensbake-lens 1\nsurface 50 3 1.5 - 20 a3=1e-6\n", 2, "unknown key 'a3'"},
        {lens, "lensbake-lens 1\nsurface 50 3 1.5 - conic=1\n", 2,
         "column 6 (aperture) is missing, found 'conic=1'"},
        {lens, "lensbake-lens 1\nfocal_length_mm 50 mm\n", 2, "focal_length_mm takes one number"},
        {lens, "lensbake-lens 1\nfocal_length_mm 0\n", 2, "focal_length_mm must not be 0"},
        {lens, "lensbake-lens 1\nname   # nothing\n", 2, "'name' needs a value"},
        {lens, "lensbake-lens 1\nsurface 50 3 1.5 0 20\n", 2, "the Abbe number must be > 0"},
        {lens, "lensbake-lens 1\nstop 2 10\nsurface 50 3 1 40 20\nsurface -50 40 1 - 20\n", 3,
         "V_d is given for air"},
        {lens, "\n\n# nothing but comments\n\n", 4, "no surfaces"},
    }));
    const auto p = parse_lens(c.text, c.format, "t");
    INFO(c.text);
    REQUIRE_FALSE(p);
    INFO(p.error());
    CHECK(p.error().rfind(fmt::format("t:{}: ", c.line), 0) == 0);
    CHECK(p.error().find(c.words) != std::string::npos);
}

TEST_CASE("lens_file: a table of distances from the previous surface is caught, with a hint",
          "[optics]") {
    const std::string path = data_dir + "trap-distance-from-previous.dat";
    const auto p = load_lens(path);
    REQUIRE_FALSE(p);
    INFO(p.error());
    // row 1 (line 5) is glass (n_d 1.67) with "thickness" 0
    CHECK(p.error().rfind(path + ":5: glass of zero thickness", 0) == 0);
    CHECK(p.error().find("n_d 1.67") != std::string::npos);
    CHECK(p.error().find("(the table may list the distance from the previous surface; lensbake "
                         "expects the distance to the next vertex)") != std::string::npos);
}

TEST_CASE("lens_file: limits on surfaces and line length", "[optics]") {
    // a stop and air planes: valid at any count up to the limit
    const auto planes = [](size_t rows) {
        std::string text = "0 1 0 10\n";
        for (size_t i = 1; i < rows; ++i) text += "0 1 1 10\n";
        return text;
    };
    CHECK(parse_lens(planes(max_lens_surfaces), LensFormat::pbrt_dat, "max.dat"));
    const auto too_many = parse_lens(planes(max_lens_surfaces + 1), LensFormat::pbrt_dat, "n.dat");
    REQUIRE_FALSE(too_many);
    CHECK(too_many.error() == fmt::format("n.dat:{}: too many surfaces (at most {})",
                                          max_lens_surfaces + 1, max_lens_surfaces));

    const std::string long_line =
        "lensbake-lens 1\n#" + std::string(max_lens_line_bytes, 'x') + "\nstop 2 10\n";
    const auto too_long = parse_lens(long_line, LensFormat::native, "long.lens");
    REQUIRE_FALSE(too_long);
    CHECK(too_long.error() ==
          fmt::format("long.lens:2: line is longer than {} bytes", max_lens_line_bytes));

    const std::string huge(max_lens_file_bytes + 1, ' ');
    const auto too_big = parse_lens(huge, LensFormat::pbrt_dat, "huge.dat");
    REQUIRE_FALSE(too_big);
    CHECK(too_big.error().find("huge.dat:1: file is larger than") == 0);
}

TEST_CASE("lens_file: garbage and binary input fail cleanly", "[optics]") {
    const LensFormat format = GENERATE(LensFormat::pbrt_dat, LensFormat::native);
    const bool printable = GENERATE(false, true);
    std::mt19937 rng(printable ? 7u : 11u);
    // printable garbage is built from the tokens a lens file uses, to get past the text check
    const std::vector<std::string> tokens = {"0",  "1.5", "-20", "stop", "surface", "-", "#",
                                             "\n", " ",   "e9",  "=",    "inf",     ".", "name"};
    for (int trial = 0; trial < 200; ++trial) {
        std::string bytes;
        const int length = 1 + static_cast<int>(rng() % 300);
        for (int k = 0; k < length; ++k) {
            if (printable)
                bytes += tokens[rng() % tokens.size()];
            else
                bytes += static_cast<char>(rng() & 0xFF);
        }
        const auto p = parse_lens(bytes, format, "garbage");
        if (p) {
            // whatever parses must be a valid lens
            CHECK(validate(*p));
            continue;
        }
        INFO(p.error());
        CHECK(p.error().rfind("garbage:", 0) == 0);
        // the line named lies inside the input
        const int line = std::atoi(p.error().c_str() + 8);
        const int lines = 1 + static_cast<int>(std::count(bytes.begin(), bytes.end(), '\n'));
        CHECK(line >= 1);
        CHECK(line <= lines);
    }
    // the format that does not fit the file is an error, not a misreading
    const std::string native_text = read_file(lens_dir + "telephoto-250mm.lens");
    CHECK_FALSE(parse_lens(native_text, LensFormat::pbrt_dat, "x.dat"));
    const std::string dat_text = read_file(data_dir + "telephoto-250mm.dat");
    CHECK_FALSE(parse_lens(dat_text, LensFormat::native, "x.lens"));
}

TEST_CASE("lens_file: load_lens reports files it cannot read", "[optics]") {
    const auto missing = load_lens(data_dir + "no-such-lens.dat");
    REQUIRE_FALSE(missing);
    CHECK(missing.error() ==
          data_dir + "no-such-lens.dat: cannot open the lens file: No such file or directory");
    const auto extension = load_lens(source_dir + "/CMakeLists.txt");
    REQUIRE_FALSE(extension);
    CHECK(extension.error().find("unknown lens file extension '.txt' (known: .dat, .lens, .zmx)") !=
          std::string::npos);
}

TEST_CASE("lens_file: validate() checks prescriptions built in code", "[optics]") {
    Prescription p = load_ok(lens_dir + "double-gauss-50mm.lens");
    p.path.clear();
    for (Surface& s : p.surfaces) s.line = 0;
    REQUIRE(validate(p));

    SECTION("errors name the surface when there is no file line") {
        p.surfaces[2].aperture_diameter_mm = -1.0;
        const auto v = validate(p);
        REQUIRE_FALSE(v);
        CHECK(v.error() == "<lens>: surface 3: the aperture diameter must be > 0, found -1");
    }
    SECTION("non-finite numbers") {
        p.surfaces[0].radius_mm = std::numeric_limits<double>::infinity();
        const auto v = validate(p);
        REQUIRE_FALSE(v);
        CHECK(v.error() == "<lens>: surface 1: the radius is not a finite number");
    }
    SECTION("no stop") {
        p.surfaces[5].is_stop = false;
        const auto v = validate(p);
        REQUIRE_FALSE(v);
        CHECK(v.error().rfind("<lens>: surface 11: no aperture stop row", 0) == 0);
    }
    SECTION("a stop with glass behind it") {
        p.surfaces[5].n_d = 1.5;
        CHECK_FALSE(validate(p));
    }
    SECTION("absurd lengths") {
        p.surfaces[3].thickness_mm = 2 * max_lens_length_mm;
        const auto v = validate(p);
        REQUIRE_FALSE(v);
        CHECK(v.error().find(
                  "surface 4: the thickness 2000000 mm is out of range (at most 1000000 mm)") !=
              std::string::npos);
    }
    SECTION("the glass margin: a biconvex element whose edge thins to zero") {
        // R = 20, semi-aperture 10: each sag is 20 - sqrt(300) = 2.6795 mm, so a centre
        // thickness of 2 * 2.6795 leaves a knife edge; a little more leaves glass
        Prescription lens;
        const double edge_mm = 2.0 * (20.0 - std::sqrt(300.0));
        const auto row = [](double radius, double thickness, double n_d, bool stop) {
            Surface r;
            r.radius_mm = radius, r.thickness_mm = thickness, r.n_d = n_d;
            r.aperture_diameter_mm = 20.0, r.is_stop = stop;
            return r;
        };
        lens.surfaces = {row(0.0, 2.0, 1.0, true), row(20.0, edge_mm, 1.5, false),
                         row(-20.0, 10.0, 1.0, false)};
        CHECK_FALSE(validate(lens));
        lens.surfaces[1].thickness_mm = edge_mm + 0.5 * min_glass_edge_mm;
        CHECK_FALSE(validate(lens));
        lens.surfaces[1].thickness_mm = edge_mm + 2.0 * min_glass_edge_mm;
        CHECK(validate(lens));
    }
}
