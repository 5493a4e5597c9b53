// The remembered pupil grids (cache/pupil_grid_file.h): read back they are the computed ones bit
// for bit (so are the live rays); a corrupt, truncated or foreign file is recomputed, never
// trusted; files appear whole or not at all; no folder means nothing remembered.
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "common/cache/pupil_grid_file.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
#include "test_helpers.h"

using namespace lensbake;
namespace fs = std::filesystem;

namespace {

using testing::read_bytes;
using testing::write_bytes;

fs::path temp_dir() {
    return testing::temp_dir_named("pupil-grid-file");
}

// A fresh folder per test case.
fs::path fresh_folder(const std::string& name) {
    const fs::path dir = temp_dir() / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

camera::LensSetup setup_for(const std::string& kind) {
    camera::LensSetup s;
    s.lens_path = std::string(LENSBAKE_SOURCE_DIR) + "/lenses/double-gauss-50mm.lens";
    s.focus_m = 2.0;
    s.width = 48;
    s.height = 32;
    if (kind == "hexagon") s.aperture.blades = 6, s.aperture.rotation_deg = 10.0;
    if (kind == "spectral") {
        s.lens_path = std::string(LENSBAKE_SOURCE_DIR) + "/lenses/wide-angle-22mm.lens";
        s.focus_m = 3.0;
        s.spectral = true;
    }
    return s;
}

camera::LiveLens optics_of(const camera::LensSetup& s) {
    auto lens = camera::make_lens_optics(s);
    REQUIRE(lens);
    return std::move(*lens);
}

void require_same_grids(const camera::LiveLens& a, const camera::LiveLens& b) {
    REQUIRE(std::memcmp(&a.weight_scale, &b.weight_scale, sizeof(double)) == 0);
    REQUIRE(a.bands.size() == b.bands.size());
    REQUIRE(a.shaped_bands.size() == b.shaped_bands.size());
    for (const auto& [x, y] : {std::pair{&a.bands, &b.bands}, {&a.shaped_bands, &b.shaped_bands}})
        for (std::size_t i = 0; i < x->size(); ++i) {
            const camera::PupilGrid &g = (*x)[i], &h = (*y)[i];
            const double gv[] = {g.x0_mm, g.y0_mm, g.cell_w_mm, g.cell_h_mm, g.open_area_mm2};
            const double hv[] = {h.x0_mm, h.y0_mm, h.cell_w_mm, h.cell_h_mm, h.open_area_mm2};
            REQUIRE(std::memcmp(gv, hv, sizeof gv) == 0);
            REQUIRE(g.open_cells == h.open_cells);
        }
}

// Every pixel's first samples, bit for bit.
void require_same_rays(const camera::LiveLens& a, const camera::LiveLens& b) {
    constexpr int n = 8;
    camera::CameraRay ra[n], rb[n];
    for (int y = 0; y < a.setup.height; y += 3)
        for (int x = 0; x < a.setup.width; x += 3) {
            camera::live_lens_rays(a, 5, x, y, 0, n, ra);
            camera::live_lens_rays(b, 5, x, y, 0, n, rb);
            REQUIRE(std::memcmp(ra, rb, sizeof ra) == 0);
        }
}

}  // namespace

TEST_CASE("pupil grid file: grids read back are the computed ones, and so are the rays",
          "[cache][live_lens]") {
    const std::string kind = GENERATE("circle", "hexagon", "spectral");
    const fs::path folder = fresh_folder("roundtrip-" + kind);
    const camera::LensSetup s = setup_for(kind);
    auto fresh = camera::make_live_lens(s);
    REQUIRE(fresh);
    if (kind == "hexagon") REQUIRE(!fresh->shaped_bands.empty());
    if (kind == "spectral") REQUIRE(fresh->spectral);

    camera::LiveLens first = optics_of(s);
    auto wrote = cache::add_pupil_grids_remembered(first, folder.string());
    REQUIRE(wrote);
    CHECK(!wrote->from_file);
    CHECK(wrote->written);
    CHECK(wrote->problem.empty());
    REQUIRE(fs::exists(wrote->path));
    require_same_grids(first, *fresh);

    camera::LiveLens second = optics_of(s);
    auto read = cache::add_pupil_grids_remembered(second, folder.string());
    REQUIRE(read);
    CHECK(read->from_file);
    CHECK(read->path == wrote->path);
    require_same_grids(second, *fresh);
    require_same_rays(second, *fresh);
    // the resolution is not part of the key: another film size reads the same file
    camera::LensSetup other_film = s;
    other_film.width = 30;
    camera::LiveLens third = optics_of(other_film);
    auto again = cache::add_pupil_grids_remembered(third, folder.string());
    REQUIRE(again);
    CHECK(again->from_file);
    // only the file is left in the folder: no temporary
    int entries = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(folder)) ++entries;
    CHECK(entries == 1);
}

TEST_CASE("pupil grid file: a damaged or foreign file is recomputed, not trusted",
          "[cache][live_lens]") {
    const fs::path folder = fresh_folder("damaged");
    const camera::LensSetup s = setup_for("circle");
    auto fresh = camera::make_live_lens(s);
    REQUIRE(fresh);
    camera::LiveLens lens = optics_of(s);
    auto wrote = cache::add_pupil_grids_remembered(lens, folder.string());
    REQUIRE(wrote);
    REQUIRE(wrote->written);
    const std::vector<std::uint8_t> good = read_bytes(wrote->path);
    REQUIRE(good.size() > cache::kPupilGridHeaderBytes + 100);

    // a grid file of another set-up (focus 3 m), put at this set-up's name
    camera::LensSetup other = s;
    other.focus_m = 3.0;
    camera::LiveLens other_lens = optics_of(other);
    auto other_key = cache::pupil_grid_key(other_lens);
    REQUIRE(other_key);
    REQUIRE(*other_key != *cache::pupil_grid_key(lens));
    REQUIRE(camera::add_pupil_grids(other_lens));
    const std::vector<std::uint8_t> foreign = cache::encode_pupil_grids(other_lens, *other_key);

    struct Damage {
        const char* what;
        std::vector<std::uint8_t> bytes;
    };
    std::vector<Damage> damages;
    damages.push_back({"empty", {}});
    damages.push_back({"header only", {good.begin(), good.begin() + 48}});
    damages.push_back({"truncated", {good.begin(), good.end() - 7}});
    damages.push_back({"one byte more", good});
    damages.back().bytes.push_back(0);
    damages.push_back({"payload byte flipped", good});
    damages.back().bytes[good.size() / 2] ^= 0x10;
    damages.push_back({"header byte flipped", good});
    damages.back().bytes[20] ^= 0x01;
    damages.push_back({"another set-up's file", foreign});
    damages.push_back({"not a grid file", std::vector<std::uint8_t>(good.size(), 'x')});
    for (const Damage& d : damages) {
        INFO(d.what);
        write_bytes(wrote->path, d.bytes);
        camera::LiveLens again = optics_of(s);
        auto result = cache::add_pupil_grids_remembered(again, folder.string());
        REQUIRE(result);
        CHECK(!result->from_file);
        CHECK(result->written);
        CHECK(!result->problem.empty());
        require_same_grids(again, *fresh);
        CHECK(read_bytes(wrote->path) == good);  // written again, whole
    }

    // decode itself: a wrong key is refused and leaves the lens as it was
    camera::LiveLens untouched = optics_of(s);
    CHECK(!cache::decode_pupil_grids(good, *other_key, untouched));
    CHECK(untouched.weight_scale == 0.0);
    CHECK(untouched.bands.front().open_cells.empty());
}

TEST_CASE("pupil grid file: whole files or none; no folder, nothing remembered",
          "[cache][live_lens]") {
    const fs::path folder = fresh_folder("atomic");
    const camera::LensSetup s = setup_for("circle");

    // a temporary file some killed process left behind (not yet renamed) is never read
    camera::LiveLens lens = optics_of(s);
    auto key = cache::pupil_grid_key(lens);
    REQUIRE(key);
    const fs::path target = folder / cache::pupil_grid_file_name(lens, *key);
    write_bytes(cache::temp_path_for(target.string()) + "1", {1, 2, 3});
    auto wrote = cache::add_pupil_grids_remembered(lens, folder.string());
    REQUIRE(wrote);
    CHECK(!wrote->from_file);
    CHECK(wrote->path == target.string());
    CHECK(!fs::exists(cache::temp_path_for(target.string())));  // renamed into place

    // write_file_atomically: into a folder that does not exist fails and creates nothing
    const std::vector<std::uint8_t> bytes = read_bytes(target);
    const fs::path missing = folder / "missing" / "x.lbg";
    CHECK(!cache::write_file_atomically(missing.string(), bytes));
    CHECK(!fs::exists(missing.parent_path()));
    // over an existing file: the new bytes, whole
    const fs::path copy = folder / "copy.lbg";
    write_bytes(copy, {9, 9, 9});
    REQUIRE(cache::write_file_atomically(copy.string(), bytes));
    CHECK(read_bytes(copy) == bytes);

    // no folder (missing, or ""): computed, nothing written, no problem
    for (const std::string& f : {(folder / "absent").string(), std::string()}) {
        camera::LiveLens l = optics_of(s);
        auto r = cache::add_pupil_grids_remembered(l, f);
        REQUIRE(r);
        CHECK(!r->from_file);
        CHECK(!r->written);
        CHECK(r->path.empty());
        CHECK(r->problem.empty());
        CHECK(!l.bands.front().open_cells.empty());
    }
    CHECK(!fs::exists(folder / "absent"));

    // LENSBAKE_SETUP_CACHE=off turns the files off
    const char* was = std::getenv("LENSBAKE_SETUP_CACHE");
    const std::string saved = was ? was : "";
    ::setenv("LENSBAKE_SETUP_CACHE", "off", 1);
    CHECK(cache::pupil_grid_folder(folder.string()).empty());
    ::setenv("LENSBAKE_SETUP_CACHE", "on", 1);
    CHECK(cache::pupil_grid_folder(folder.string()) == folder.string());
    if (was)
        ::setenv("LENSBAKE_SETUP_CACHE", saved.c_str(), 1);
    else
        ::unsetenv("LENSBAKE_SETUP_CACHE");
}
