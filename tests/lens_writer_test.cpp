// Writing native .lens files (common/optics/lens_writer.h): every shipped lens reads back the same.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include "common/optics/lens_file.h"
#include "common/optics/lens_writer.h"

using namespace lensbake::optics;

namespace {

const std::string source_dir = LENSBAKE_SOURCE_DIR;

}  // namespace

TEST_CASE("lens writer: every shipped lens reads back to the same prescription", "[optics]") {
    for (const auto& entry : std::filesystem::directory_iterator(source_dir + "/lenses")) {
        if (entry.path().extension() != ".lens") continue;
        INFO(entry.path().string());
        const auto p = load_lens(entry.path().string());
        REQUIRE(p);
        const auto text = lens_file_text(*p, "written by the test\nfrom a shipped lens");
        REQUIRE(text);
        CHECK(text->find("# written by the test\n# from a shipped lens\n") != std::string::npos);
        const auto back = parse_lens(*text, LensFormat::native, "back.lens");
        REQUIRE(back);
        CHECK(back->name == p->name);
        CHECK(back->source == p->source);
        CHECK(back->nominal_focal_length_mm == p->nominal_focal_length_mm);
        CHECK(back->stop_shape.kind == p->stop_shape.kind);
        CHECK(back->stop_shape.blades == p->stop_shape.blades);
        REQUIRE(back->surfaces.size() == p->surfaces.size());
        for (size_t i = 0; i < p->surfaces.size(); ++i) {
            const Surface &a = p->surfaces[i], &b = back->surfaces[i];
            INFO("surface " << i + 1);
            CHECK(a.radius_mm == b.radius_mm);  // exact: the shortest round-trip form
            CHECK(a.thickness_mm == b.thickness_mm);
            CHECK(a.n_d == b.n_d);
            CHECK(a.abbe_v_d == b.abbe_v_d);
            CHECK(a.aperture_diameter_mm == b.aperture_diameter_mm);
            CHECK(a.is_stop == b.is_stop);
            CHECK(a.conic == b.conic);
            CHECK(a.asphere_a == b.asphere_a);
            CHECK(a.glass == b.glass);
        }
    }
}

TEST_CASE(
    "lens writer: a bladed stop and a catalogue glass survive; '#' in the name does not cut it",
    "[optics]") {
    Prescription p;
    p.name = "test # lens";
    const auto row = [](double radius, double thickness, double n_d, double v_d, double aperture) {
        Surface s;
        s.radius_mm = radius;
        s.thickness_mm = thickness;
        s.n_d = n_d;
        s.abbe_v_d = v_d;
        s.aperture_diameter_mm = aperture;
        return s;
    };
    Surface front = row(50, 4, 1.5168, 64.17, 20);
    front.glass = "N-BK7";
    const Surface back = row(-50, 5, 1, 0, 20);
    Surface stop = row(0, 40, 1, 0, 10);
    stop.is_stop = true;
    p.surfaces = {front, back, stop};
    p.stop_shape.kind = StopShapeKind::polygon;
    p.stop_shape.blades = 7;
    p.stop_shape.rotation_deg = 10;
    const auto text = lens_file_text(p, "");
    REQUIRE(text);
    const auto read = parse_lens(*text, LensFormat::native, "x.lens");
    REQUIRE(read);
    CHECK(read->name == "test   lens");
    CHECK(read->surfaces[0].glass == "N-BK7");
    CHECK(read->stop_shape.blades == 7);
    CHECK(read->stop_shape.rotation_deg == 10);
}
