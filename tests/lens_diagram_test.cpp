// Tests for optics/lens_diagram.h: element outlines, traced ray fans, the SVG, `bake diagram`.
#include "common/optics/lens_diagram.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>

#include <catch2/catch.hpp>

#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "tests/test_helpers.h"

namespace fs = std::filesystem;
using namespace lensbake::optics;

namespace {

std::vector<std::string> shipped_lenses() {
    std::vector<std::string> paths;
    for (const auto& e : fs::directory_iterator(fs::path(LENSBAKE_SOURCE_DIR) / "lenses"))
        if (e.path().extension() == ".lens") paths.push_back(e.path().string());
    std::sort(paths.begin(), paths.end());
    return paths;
}

Prescription load(const std::string& path) {
    auto p = load_lens(path);
    INFO(path);
    REQUIRE(p.has_value());
    return *p;
}

Surface glass(double radius_mm, double thickness_mm, double n_d, double aperture_mm) {
    Surface s;
    s.radius_mm = radius_mm;
    s.thickness_mm = thickness_mm;
    s.n_d = n_d;
    s.aperture_diameter_mm = aperture_mm;
    return s;
}

bool has_point(const std::vector<SectionPoint>& pts, double z_mm, double y_mm) {
    return std::any_of(pts.begin(), pts.end(), [&](const SectionPoint& q) {
        return std::abs(q.z_mm - z_mm) < 1e-9 && std::abs(q.y_mm - y_mm) < 1e-9;
    });
}

// A minimal XML check for what render_svg emits: every tag is closed or self-closed and nested
// properly, attribute values are quoted, no stray '<' or '&' in text. Returns "" when fine.
std::string xml_problem(const std::string& s) {
    std::vector<std::string> open;
    size_t i = 0;
    while (i < s.size()) {
        if (s[i] != '<') {
            if (s[i] == '&') {
                const size_t semi = s.find(';', i);
                if (semi == std::string::npos || semi - i > 6) return "stray &";
            }
            ++i;
            continue;
        }
        const size_t end = s.find('>', i);
        if (end == std::string::npos) return "unterminated tag";
        std::string tag = s.substr(i + 1, end - i - 1);
        if (tag.find('<') != std::string::npos) return "'<' inside a tag: " + tag;
        if (std::count(tag.begin(), tag.end(), '"') % 2 != 0) return "unbalanced quotes: " + tag;
        if (tag.empty()) return "empty tag";
        if (tag[0] == '/') {
            const std::string name = tag.substr(1);
            if (open.empty() || open.back() != name) return "mismatched </" + name + ">";
            open.pop_back();
        } else if (tag.back() != '/') {
            open.push_back(tag.substr(0, tag.find_first_of(" \n\t")));
        }
        i = end + 1;
    }
    if (!open.empty()) return "unclosed <" + open.back() + ">";
    return "";
}

size_t count_of(const std::string& s, const std::string& what) {
    size_t n = 0;
    for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
    return n;
}

// The points="..." lists of every <polyline class="ray ..."> in document order, in pixels.
std::vector<std::vector<SectionPoint>> svg_ray_polylines(const std::string& svg) {
    std::vector<std::vector<SectionPoint>> out;
    const std::string tag = "<polyline class=\"ray";
    for (size_t at = svg.find(tag); at != std::string::npos; at = svg.find(tag, at + 1)) {
        const size_t p0 = svg.find("points=\"", at) + 8;
        const size_t p1 = svg.find('"', p0);
        std::string list = svg.substr(p0, p1 - p0);
        std::replace(list.begin(), list.end(), ',', ' ');
        std::istringstream in(list);
        std::vector<SectionPoint> pts;
        double x = 0.0, y = 0.0;
        while (in >> x >> y) pts.push_back({x, y});  // (x_px, y_px)
        out.push_back(std::move(pts));
    }
    return out;
}

}  // namespace

// --- element outlines ---------------------------------------------------------------------------

TEST_CASE("lens_diagram: a biconvex singlet's outline is its two caps and a cylinder",
          "[optics][diagram]") {
    // R = +-50 mm, 5 mm thick, 20 mm aperture: sag(10) = 50 - sqrt(2500 - 100) = 1.010205 mm
    Prescription p;
    p.surfaces = {glass(50.0, 5.0, 1.5, 20.0), glass(-50.0, 45.0, 1.0, 20.0)};
    const auto outlines = element_outlines(p, 8);
    REQUIRE(outlines.size() == 1);
    const auto& pts = outlines[0].outline;
    const double sag = 50.0 - std::sqrt(2400.0);
    CHECK(pts.front().z_mm == Approx(sag));
    CHECK(pts.front().y_mm == Approx(-10.0));
    CHECK(has_point(pts, 0.0, 0.0));         // front vertex
    CHECK(has_point(pts, 5.0, 0.0));         // rear vertex
    CHECK(has_point(pts, 5.0 - sag, 10.0));  // rear cap edge
    CHECK(has_point(pts, 5.0 - sag, -10.0));
    // 9 points per cap, equal apertures: no ring points
    CHECK(pts.size() == 18);
    for (const auto& q : pts) CHECK(std::abs(q.y_mm) <= 10.0 + 1e-12);
}

TEST_CASE("lens_diagram: unequal apertures are joined by a flat ring and a cylinder edge",
          "[optics][diagram]") {
    // front 20 mm, rear 16 mm: the rear cap (R = -50) ends at z = 5 - (50 - sqrt(2500 - 64)),
    // a ring there runs out to y = 10, and the cylinder y = 10 joins the front cap's edge.
    Prescription p;
    p.surfaces = {glass(50.0, 5.0, 1.5, 20.0), glass(-50.0, 45.0, 1.0, 16.0)};
    const auto pts = element_outlines(p, 8).at(0).outline;
    const double z_front_edge = 50.0 - std::sqrt(2400.0);
    const double z_rear_edge = 5.0 - (50.0 - std::sqrt(2436.0));
    CHECK(has_point(pts, z_front_edge, 10.0));
    CHECK(has_point(pts, z_rear_edge, 10.0));  // cylinder end = ring's outer corner
    CHECK(has_point(pts, z_rear_edge, 8.0));   // ring's inner corner = rear cap edge
    CHECK(has_point(pts, z_rear_edge, -10.0));
    CHECK(has_point(pts, z_rear_edge, -8.0));
    CHECK(pts.size() == 18 + 2);
}

TEST_CASE("lens_diagram: cemented elements share their common surface", "[optics][diagram]") {
    Prescription p;
    // rows 0 and 1 have glass behind them, cemented (row 1 follows row 0's glass directly)
    p.surfaces = {glass(40.0, 6.0, 1.6, 20.0), glass(-30.0, 2.0, 1.7, 20.0),
                  glass(-80.0, 40.0, 1.0, 18.0)};
    const auto outlines = element_outlines(p, 16);
    REQUIRE(outlines.size() == 2);
    CHECK(outlines[0].front_surface == 0);
    CHECK(outlines[1].front_surface == 1);
    // element 0's rear cap (points 17..33, top to bottom) is element 1's front cap reversed
    const auto& a = outlines[0].outline;
    const auto& b = outlines[1].outline;
    for (int k = 0; k <= 16; ++k) {
        CHECK(a[17 + k].z_mm == b[16 - k].z_mm);
        CHECK(a[17 + k].y_mm == b[16 - k].y_mm);
    }
}

// --- shipped lenses ----------------------------------------------------------------------------

TEST_CASE("lens_diagram: every shipped lens draws one outline per glass element",
          "[optics][diagram]") {
    // element counts read off shared/LENSES.md (rows with n_d > 1)
    const std::vector<std::pair<std::string, size_t>> expected = {{"double-gauss-50mm.lens", 6},
                                                                  {"double-gauss-100mm.lens", 6},
                                                                  {"wide-angle-22mm.lens", 7},
                                                                  {"telephoto-250mm.lens", 4},
                                                                  {"fisheye-10mm.lens", 6}};
    const auto paths = shipped_lenses();
    REQUIRE(paths.size() >= expected.size());
    for (const auto& [file, count] : expected) {
        INFO(file);
        const auto p = load((fs::path(LENSBAKE_SOURCE_DIR) / "lenses" / file).string());
        CHECK(element_outlines(p).size() == count);
    }
}

TEST_CASE("lens_diagram: SVG of each shipped lens is well formed and complete",
          "[optics][diagram]") {
    for (const auto& path : shipped_lenses()) {
        for (int rays : {1, 7, 11}) {
            INFO(path << " rays " << rays);
            const auto p = load(path);
            DiagramOptions options;
            options.rays_per_fan = rays;
            const auto layout = layout_lens(p, options);
            INFO((layout ? std::string() : layout.error()));
            REQUIRE(layout.has_value());
            const SvgFrame frame = svg_frame(*layout);
            const std::string svg = render_svg(*layout, frame);

            CHECK(svg.rfind("<svg", 0) == 0);
            CHECK(svg.size() > 7);
            CHECK(svg.substr(svg.size() - 7) == "</svg>\n");
            CHECK(xml_problem(svg).empty());
            INFO(xml_problem(svg));
            CHECK(count_of(svg, "<path class=\"element\"") == element_outlines(p).size());
            CHECK(count_of(svg, "<polyline class=\"ray") == static_cast<size_t>(2 * rays));
            // one cross per blocked ray
            size_t blocked = 0;
            for (const auto& fan : layout->fans)
                for (const auto& r : fan.rays) blocked += r.passed() ? 0 : 1;
            CHECK(count_of(svg, "<path class=\"mark fan") == blocked);
            CHECK(frame.width_px == 1200.0);

            // the emitted coordinates are the layout's points mapped by the frame
            const auto lines = svg_ray_polylines(svg);
            REQUIRE(lines.size() == static_cast<size_t>(2 * rays));
            size_t j = 0;
            for (const auto& fan : layout->fans) {
                for (const auto& r : fan.rays) {
                    REQUIRE(lines[j].size() == r.points.size());
                    for (size_t i = 0; i < r.points.size(); ++i) {
                        const double z = (lines[j][i].z_mm - frame.x0_px) / frame.px_per_mm;
                        const double y = (frame.y0_px - lines[j][i].y_mm) / frame.px_per_mm;
                        CHECK(z == Approx(r.points[i].z_mm).margin(0.006 / frame.px_per_mm));
                        CHECK(y == Approx(r.points[i].y_mm).margin(0.006 / frame.px_per_mm));
                    }
                    ++j;
                }
            }
            // everything drawn lies inside the SVG's box
            for (const auto& line : lines)
                for (const auto& q : line) {
                    CHECK(q.z_mm >= 0.0);
                    CHECK(q.z_mm <= frame.width_px);
                    CHECK(q.y_mm >= 0.0);
                    CHECK(q.y_mm <= frame.height_px);
                }
        }
    }
}

TEST_CASE("lens_diagram: rays are aimed across the stop and end where they stop",
          "[optics][diagram]") {
    size_t blocked_total = 0;
    for (const auto& path : shipped_lenses()) {
        for (bool near_focus : {false, true}) {
            INFO(path << (near_focus ? " focus 1.5 m" : " focus inf"));
            const auto p = load(path);
            DiagramOptions options;
            if (near_focus) options.focus_m = 1.5;
            const auto L = layout_lens(p, options);
            INFO((L ? std::string() : L.error()));
            REQUIRE(L.has_value());
            REQUIRE(L->fans.size() == 2);
            CHECK(L->fans[0].field_deg == 0.0);
            CHECK(L->fans[1].field_deg == Approx(0.7 * L->half_field_deg));
            CHECK(L->half_field_deg > 0.0);
            const size_t stop = L->diaphragm;
            REQUIRE(p.surfaces[stop].is_stop);
            const double stop_z = vertex_z_mm(p, stop);
            const double stop_semi = 0.5 * p.surfaces[stop].aperture_diameter_mm;
            for (const auto& fan : L->fans) {
                REQUIRE(fan.rays.size() == 11);
                for (const auto& r : fan.rays) {
                    INFO("field " << fan.field_deg << " pupil " << r.pupil_coordinate);
                    REQUIRE(r.points.size() >= 2);
                    // drawn from in front of the first surface
                    CHECK(r.points[0].z_mm < 0.0);
                    // points[k + 1] is the hit on surface k; the diaphragm is crossed at the
                    // height aimed at
                    if (r.aimed && (r.passed() || r.blocked_at > static_cast<int>(stop))) {
                        CHECK(r.points[stop + 1].z_mm == Approx(stop_z));
                        CHECK(r.points[stop + 1].y_mm ==
                              Approx(r.pupil_coordinate * stop_semi).margin(1e-6));
                    }
                    for (size_t k = 0; k + 2 < r.points.size(); ++k) {
                        const double z_profile =
                            vertex_z_mm(p, k) + sag_mm(p.surfaces[k], r.points[k + 1].y_mm);
                        CHECK(r.points[k + 1].z_mm == Approx(z_profile).margin(1e-9));
                    }
                    if (r.passed()) {
                        CHECK(r.points.size() == p.surfaces.size() + 2);
                        CHECK(r.points.back().z_mm == Approx(L->sensor_z_mm));
                        continue;
                    }
                    ++blocked_total;
                    const size_t b = static_cast<size_t>(r.blocked_at);
                    REQUIRE(r.points.size() == b + 2);
                    const SectionPoint end = r.points.back();
                    if (r.reason == Blocked::miss) {
                        CHECK(end.z_mm == Approx(vertex_z_mm(p, b)));
                    } else {
                        // on the blocking surface's profile ...
                        CHECK(end.z_mm ==
                              Approx(vertex_z_mm(p, b) + sag_mm(p.surfaces[b], end.y_mm))
                                  .margin(1e-9));
                        // ... and, for an aperture block, outside its clear aperture
                        if (r.reason == Blocked::aperture)
                            CHECK(std::abs(end.y_mm) > 0.5 * p.surfaces[b].aperture_diameter_mm);
                    }
                }
            }
            // the axial fan is symmetric about the axis and its chief ray stays on it
            const auto& axial = L->fans[0].rays;
            for (size_t k = 0; k < axial.size(); ++k) {
                const auto& a = axial[k];
                const auto& m = axial[axial.size() - 1 - k];
                REQUIRE(a.points.size() == m.points.size());
                for (size_t i = 0; i < a.points.size(); ++i)
                    CHECK(a.points[i].y_mm == Approx(-m.points[i].y_mm).margin(1e-6));
            }
            for (const auto& q : axial[axial.size() / 2].points) CHECK(std::abs(q.y_mm) < 1e-9);
        }
    }
    // the off-axis fans at 0.7 of the half field are vignetted somewhere: the test above has
    // blocked rays to look at
    CHECK(blocked_total > 0);
}

TEST_CASE("lens_diagram: sensor plane follows focus", "[optics][diagram]") {
    const auto p = load(std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens");
    const auto g = analyze(p);
    REQUIRE(g.has_value());
    // the file leaves the last thickness 0: at infinity the sensor is the rear focal plane
    REQUIRE(p.surfaces.back().thickness_mm == 0.0);
    const auto inf = layout_lens(p);
    REQUIRE(inf.has_value());
    CHECK(inf->sensor_z_mm == Approx(g->rear_focal_z_mm));
    CHECK_FALSE(inf->focus_m.has_value());
    DiagramOptions near;
    near.focus_m = 1.0;
    const auto at1 = layout_lens(p, near);
    REQUIRE(at1.has_value());
    const auto f = focus(*g, 1.0);
    REQUIRE(f.has_value());
    CHECK(at1->sensor_z_mm == Approx(f->sensor_z_mm));
    // Newton's lens equation x x' = f^2, x from the object to F, x' from F' to the sensor: with
    // F about 27 mm in front of the lens, x is about 900 mm and x' about 50.4^2 / 900 = 2.8 mm
    const double x_mm = g->front_focal_z_mm - (at1->sensor_z_mm - 1000.0);
    const double x_image_mm = at1->sensor_z_mm - g->rear_focal_z_mm;
    CHECK(x_mm * x_image_mm == Approx(g->efl_mm * g->efl_mm).epsilon(1e-9));
    CHECK(x_image_mm == Approx(2.8).margin(0.1));
    // rays of the finite-focus axial fan diverge from one object point on the axis
    const auto& r0 = at1->fans[0].rays.front();
    const auto& r1 = at1->fans[0].rays.back();
    const double slope0 =
        (r0.points[1].y_mm - r0.points[0].y_mm) / (r0.points[1].z_mm - r0.points[0].z_mm);
    const double slope1 =
        (r1.points[1].y_mm - r1.points[0].y_mm) / (r1.points[1].z_mm - r1.points[0].z_mm);
    const double z_object = at1->sensor_z_mm - 1000.0;
    CHECK(r0.points[0].y_mm - slope0 * (r0.points[0].z_mm - z_object) == Approx(0.0).margin(1e-6));
    CHECK(r1.points[0].y_mm - slope1 * (r1.points[0].z_mm - z_object) == Approx(0.0).margin(1e-6));
}

TEST_CASE("lens_diagram: a file's own sensor distance is used when it gives one",
          "[optics][diagram]") {
    auto p = load(std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens");
    p.surfaces.back().thickness_mm = 40.0;
    const auto L = layout_lens(p);
    REQUIRE(L.has_value());
    CHECK(L->sensor_z_mm == Approx(last_vertex_z_mm(p) + 40.0));
}

TEST_CASE("lens_diagram: bad options are errors", "[optics][diagram]") {
    const auto p = load(std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens");
    DiagramOptions none;
    none.rays_per_fan = 0;
    CHECK_FALSE(layout_lens(p, none).has_value());
    DiagramOptions too_close;
    too_close.focus_m = 0.05;  // closer than 4 f: no real image
    const auto r = layout_lens(p, too_close);
    REQUIRE_FALSE(r.has_value());
    CHECK(r.error().find("double-gauss-50mm.lens: ") != std::string::npos);
}

// --- the command -------------------------------------------------------------------------------

namespace {

using Run = lensbake::testing::CommandResult;

Run run(const std::string& args) {
    return lensbake::testing::run_command(std::string(LENSBAKE_BIN_DIR) + "/bake " + args);
}

}  // namespace

TEST_CASE("bake diagram: writes the SVG, reports errors with exit code 1", "[bake][diagram]") {
    const fs::path dir = fs::temp_directory_path() / "lensbake_diagram_test";
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string lens = std::string(LENSBAKE_SOURCE_DIR) + "/lenses/telephoto-250mm.lens";

    const fs::path out = dir / "tele.svg";
    const Run ok = run("diagram " + lens + " --out " + out.string() + " --focus 5 --rays 5");
    INFO(ok.output);
    CHECK(ok.exit_code == 0);
    REQUIRE(fs::exists(out));
    // written through a temporary file that is gone: the folder holds the SVG only
    CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);
    std::ifstream in(out);
    const std::string svg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(svg.rfind("<svg", 0) == 0);
    CHECK(count_of(svg, "<polyline class=\"ray") == 10);
    CHECK(svg.find("focus 5 m") != std::string::npos);

    const Run unwritable = run("diagram " + lens + " --out " + (dir / "no/such/dir.svg").string());
    CHECK(unwritable.exit_code == 1);
    CHECK(unwritable.output.rfind("bake diagram: ", 0) == 0);

    const fs::path bad = dir / "bad.lens";
    std::ofstream(bad) << "lensbake-lens 1\nsurface 10 nonsense\n";
    const Run bad_lens = run("diagram " + bad.string() + " --out " + (dir / "x.svg").string());
    CHECK(bad_lens.exit_code == 1);
    CHECK(bad_lens.output.rfind("bake diagram: ", 0) == 0);
    CHECK_FALSE(fs::exists(dir / "x.svg"));

    const Run missing =
        run("diagram " + (dir / "missing.lens").string() + " --out " + (dir / "y.svg").string());
    CHECK(missing.exit_code == 1);
    CHECK(missing.output.rfind("bake diagram: ", 0) == 0);
    fs::remove_all(dir);
}
