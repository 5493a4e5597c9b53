// Participating media (render/volume/medium.h, volume/grid.h, volume/majorant.h,
// volume_integrator.h): no OpenVDB without a VDB volume; majorants that bound the interpolated grid
// and a DDA that visits the right blocks (worked by hand); homogeneous transmittance exp(-sigma_t
// d), exactly and through delta tracking and rendering; a constant VDB grid renders as the
// homogeneous fog; delta and ratio tracking are unbiased against a fine ray-marched reference on a
// heterogeneous grid; single scattering and emission against quadrature and closed forms; the phase
// functions and the blackbody colours; live and cached lens, 1 and 2 threads, adaptive sampling;
// every kind of bad volume input.
//
// Statistical checks compare with the estimator's own standard error (from the sample variance,
// or binomial where the estimator is 0 or a constant): |z| < 4.5 (p < 1e-5 per check).
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>

#include "common/cache/key.h"
#include "common/cache/writer.h"
#include "common/camera/live_lens.h"
#include "common/image/image.h"
#include "common/image/metrics.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/scene/scene_file.h"
#include "render/volume/blackbody.h"
#include "render/volume/grid.h"
#include "render/volume/majorant.h"
#include "render/volume/medium.h"
#include "render/volume/phase_function.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-volume");
}

// --- grids written for the tests ------------------------------------------------------------

using GridFill = std::function<void(openvdb::FloatGrid&)>;

// Writes float grids (name, voxel size, fill) to temp_dir()/file; returns the path.
std::string write_vdb(const std::string& file,
                      const std::vector<std::tuple<std::string, double, GridFill>>& grids) {
    openvdb::initialize();
    openvdb::GridPtrVec out;
    for (const auto& [name, voxel_m, fill] : grids) {
        auto g = openvdb::FloatGrid::create(0.0f);
        g->setTransform(openvdb::math::Transform::createLinearTransform(voxel_m));
        g->setName(name);
        fill(*g);
        out.push_back(g);
    }
    const fs::path path = temp_dir() / file;
    openvdb::io::File f(path.string());
    f.write(out);
    f.close();
    return path.string();
}

// A constant value over the voxels [lo, hi]^3 (as OpenVDB tiles where it can).
GridFill constant(float value, int lo, int hi) {
    return [=](openvdb::FloatGrid& g) {
        g.fill(openvdb::CoordBBox(openvdb::Coord(lo), openvdb::Coord(hi)), value, true);
    };
}

// The heterogeneous test density over [0, 47]^3: smooth waves, clipped at 0, and empty in the
// slab 16 <= i <= 23 (a whole column of leaf nodes without a value).
double wave_density(int i, int j, int k) {
    if (i >= 16 && i <= 23) return 0.0;
    return std::max(0.0, 1.2 + std::sin(0.31 * i + 0.5) * std::cos(0.23 * j) +
                             0.7 * std::sin(0.17 * k + 0.11 * i));
}

void fill_waves(openvdb::FloatGrid& g) {
    auto a = g.getAccessor();
    for (int k = 0; k < 48; ++k)
        for (int j = 0; j < 48; ++j)
            for (int i = 0; i < 48; ++i)
                if (const double v = wave_density(i, j, k); v > 0.0)
                    a.setValue(openvdb::Coord(i, j, k), static_cast<float>(v));
}

// --- scenes ---------------------------------------------------------------------------------

Scene parse(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "scene.json").string());
    INFO(text);
    REQUIRE(s);
    return std::move(*s);
}

std::string error_of(const std::string& text) {
    auto s = parse_scene(text, (temp_dir() / "bad.json").string());
    return s ? std::string() : s.error();
}

RenderResult render_scene(const Scene& scene, int threads = 2, const AdaptiveOptions& a = {},
                          const LensSourceOptions& lens = {}) {
    auto cam = make_scene_camera(scene.camera, scene.film, scene.file, lens);
    INFO((cam ? std::string() : cam.error()));
    REQUIRE(cam);
    RenderOptions options;
    options.threads = threads;
    options.adaptive = a;
    auto result = render::render(scene, *cam, options);
    REQUIRE(result);
    return std::move(*result);
}

bool same_pixels(const image::Image& a, const image::Image& b) {
    return a.width == b.width && a.height == b.height &&
           std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec3)) == 0;
}

// The mean over the image and the variance of that mean (from the per-pixel variance of the
// mean of the luminance; pixels are independent).
struct ImageMean {
    glm::dvec3 rgb{0.0};
    double luminance = 0.0;
    double variance = 0.0;
};

ImageMean image_mean(const RenderResult& r) {
    ImageMean m;
    const double n = static_cast<double>(r.image.pixels.size());
    for (int y = 0; y < r.image.height; ++y)
        for (int x = 0; x < r.image.width; ++x) {
            const glm::vec3 c = r.image.at(x, y);
            m.rgb += glm::dvec3(c) / n;
            m.luminance += image::luminance(c) / n;
            m.variance += r.aovs.variance_of_mean.at(x, y) / (n * n);
        }
    return m;
}

// A narrow pinhole (f = 500 mm, sensor `sensor_mm` square): every ray within a fraction of a
// degree of -z. The pinhole sits at z = 0 (the camera's position is the sensor, 0.5 m behind).
std::string narrow_camera(double sensor_mm, int pixels, int spp, int seed = 0) {
    return fmt::format(R"("camera": {{"type": "pinhole", "focal_length_mm": 500,
                                    "sensor_mm": [{0}, {0}], "position": [0, 0, 0.5],
                                    "look_at": [0, 0, -1]}},
                        "film": {{"width": {1}, "height": {1}, "spp": {2}, "seed": {3}}})",
                       sensor_mm, pixels, spp, seed);
}

// Sampling from the integrator's SampleStream for estimator tests: one key per trial.
SampleStream stream_for(std::uint32_t ray, std::uint32_t trial) {
    return SampleStream(sampling::SampleKey{3, ray, trial});
}

// z-score of an estimate against an expected value
double z_of(double estimate, double expected, double standard_error) {
    return standard_error > 0.0 ? (estimate - expected) / standard_error
                                : (estimate == expected ? 0.0 : 1e9);
}

}  // namespace

// --- no cost when absent -------------------------------------------------------------------------

// First in the file: no earlier test case may have touched OpenVDB (CTest runs each case in a
// process of its own; run as one executable, this one runs first). This test executable links
// OpenVDB itself (to write grids); the renderer does not: it loads the OpenVDB module on demand.
TEST_CASE("volumes: scenes without VDB volumes never load or initialise OpenVDB",
          "[render][volume]") {
    const auto module_mapped = [] {
        std::ifstream maps("/proc/self/maps");
        const std::string all((std::istreambuf_iterator<char>(maps)),
                              std::istreambuf_iterator<char>());
        return all.find("liblensbake_vdb") != std::string::npos;
    };
    const std::string plain = "{" + narrow_camera(2, 4, 4) + R"(,
        "materials": {"glow": {"type": "emissive", "radiance": 1}},
        "shapes": [{"type": "sphere", "center": [0, 0, -3], "radius": 1, "material": "glow"}]})";
    const RenderResult r = render_scene(parse(plain));
    CHECK(r.image.at(1, 1).x == 1.0f);
    CHECK_FALSE(openvdb_loaded());
    CHECK_FALSE(openvdb_initialized());
    // homogeneous fog needs no OpenVDB either
    const std::string fog = "{" + narrow_camera(2, 4, 4) + R"(,
        "materials": {"glow": {"type": "emissive", "radiance": 1}},
        "shapes": [{"type": "sphere", "center": [0, 0, -3], "radius": 1, "material": "glow"}],
        "volumes": [{"type": "homogeneous", "sigma_a": 0.5, "sigma_s": 0}]})";
    const RenderResult f = render_scene(parse(fog));
    CHECK(f.image.at(1, 1).x < 1.0f);
    CHECK_FALSE(openvdb_loaded());
    CHECK_FALSE(openvdb_initialized());
    CHECK_FALSE(module_mapped());
    // the probes work: reading a VDB file (even one that is not one) loads and initialises it
    const auto not_vdb = temp_dir() / "not-a-grid.vdb";
    std::ofstream(not_vdb) << "not a VDB file\n";
    CHECK_FALSE(read_volume_grid(not_vdb.string(), "density"));
    CHECK(openvdb_loaded());
    CHECK(openvdb_initialized());
    CHECK(module_mapped());
}

TEST_CASE("volumes: the render executable does not link OpenVDB", "[render][volume]") {
    const auto ldd = testing::run_command(fmt::format("ldd {}/render", LENSBAKE_BIN_DIR));
    REQUIRE(ldd.exit_code == 0);
    const std::string& output = ldd.output;
    CAPTURE(output);
    CHECK_THAT(output, Contains("libembree"));  // it is the renderer's list of libraries
    CHECK_THAT(output, !Contains("openvdb"));
}

// --- majorants and the DDA -----------------------------------------------------------------------

TEST_CASE("volume majorants: a block bounds the voxels its points interpolate",
          "[render][volume]") {
    // one voxel at (8, 8, 8): the blocks cover voxels [7, 9] -> blocks 0 and 1 per axis; a
    // point in block 0 ([0, 8)) next to x = 8 interpolates voxel 8, so all 8 blocks hold 5
    MajorantBuilder one(glm::ivec3(8), glm::ivec3(8));
    one.add_voxel(glm::ivec3(8), 5.0f);
    const MajorantGrid g = std::move(one).finish();
    CHECK(g.origin == glm::ivec3(0));
    CHECK(g.block == 8);
    CHECK(g.blocks == glm::ivec3(2));
    CHECK(g.max == std::vector<float>(8, 5.0f));

    // a voxel at (0, 0, 0): blocks -1 and 0 per axis (origin -8); block (-1) reads voxel 0 from
    // its upper face, block 0 holds it: every block 3
    MajorantBuilder corner(glm::ivec3(0), glm::ivec3(0));
    corner.add_voxel(glm::ivec3(0), 3.0f);
    const MajorantGrid c = std::move(corner).finish();
    CHECK(c.origin == glm::ivec3(-8));
    CHECK(c.max == std::vector<float>(8, 3.0f));

    // a long row: values in block 0 and block 3 along x only; block 2 takes block 3's (it reads
    // its first layer), block 1 reads nothing non-zero
    MajorantBuilder row(glm::ivec3(1, 0, 0), glm::ivec3(30, 0, 0));
    row.add_voxel(glm::ivec3(2, 0, 0), 1.0f);
    row.add_box(glm::ivec3(25, 0, 0), glm::ivec3(30, 0, 0), 2.0f);
    const MajorantGrid r = std::move(row).finish();
    REQUIRE(r.origin.x == 0);
    REQUIRE(r.blocks.x == 4);
    CHECK(r.max[r.index(0, 1, 1)] == 1.0f);  // block (0, -1, -1) in index terms: origin y = -8
    CHECK(r.max[r.index(1, 1, 1)] == 0.0f);
    CHECK(r.max[r.index(2, 1, 1)] == 2.0f);
    CHECK(r.max[r.index(3, 1, 1)] == 2.0f);
}

TEST_CASE("volume majorants: the DDA visits the crossed blocks in order", "[render][volume]") {
    MajorantGrid g;
    g.origin = glm::ivec3(0);
    g.block = 8;
    g.blocks = glm::ivec3(4, 2, 1);
    g.max.resize(8);
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 4; ++x) g.max[g.index(x, y, 0)] = static_cast<float>(1 + x + 4 * y);
    struct Visit {
        float m, t0, t1;
    };
    const auto walk = [&](glm::vec3 o, glm::vec3 d, float t0, float t1) {
        std::vector<Visit> v;
        for_each_block(g, o, d, t0, t1, [&](float m, float a, float b) {
            v.push_back({m, a, b});
            return true;
        });
        return v;
    };
    const auto check = [](const std::vector<Visit>& got, const std::vector<Visit>& want) {
        REQUIRE(got.size() == want.size());
        for (size_t i = 0; i < got.size(); ++i) {
            CAPTURE(i);
            CHECK(got[i].m == want[i].m);
            CHECK(got[i].t0 == Approx(want[i].t0).margin(1e-5));
            CHECK(got[i].t1 == Approx(want[i].t1).margin(1e-5));
        }
    };
    // along +x at y = 4: blocks x = 0..3 of row 0, entered at x = 0 (t = 4)
    check(walk({-4, 4, 4}, {1, 0, 0}, 0, 100), {{1, 4, 12}, {2, 12, 20}, {3, 20, 28}, {4, 28, 36}});
    // clipped by t1, and starting inside at t0
    check(walk({-4, 4, 4}, {1, 0, 0}, 14, 22), {{2, 14, 20}, {3, 20, 22}});
    // q(t) = (2t, 3 + t) / 8: x crossings at t = 4, 8, 12, 16, y crossings at t = 5 and 13 (out)
    check(walk({0, 3, 4}, {2, 1, 0}, 0, 100),
          {{1, 0, 4}, {2, 4, 5}, {6, 5, 8}, {7, 8, 12}, {8, 12, 13}});
    // backwards along -x from x = 30 (block 3) at y = 12
    check(walk({30, 12, 4}, {-1, 0, 0}, 0, 100), {{8, 0, 6}, {7, 6, 14}, {6, 14, 22}, {5, 22, 30}});
    // an empty block is skipped: no visit, the next one starts where it ends
    g.max[g.index(2, 1, 0)] = 0.0f;
    check(walk({0, 3, 4}, {2, 1, 0}, 0, 100), {{1, 0, 4}, {2, 4, 5}, {6, 5, 8}, {8, 12, 13}});
    // a ray that misses the box, one parallel to a face outside it
    CHECK(walk({-4, 20, 4}, {1, 0, 0}, 0, 100).empty());
    CHECK(walk({-4, 4, 9}, {1, 0, 0}, 0, 100).empty());
    // the next level: 16-voxel blocks, each the largest of the 2 x 2 x 1 it covers
    g.max[g.index(2, 1, 0)] = 7.0f;
    const MajorantGrid c = coarsen(g);
    CHECK(c.origin == g.origin);
    CHECK(c.block == 16);
    CHECK(c.blocks == glm::ivec3(2, 1, 1));
    CHECK(c.max == std::vector<float>{6.0f, 8.0f});  // max(1, 2, 5, 6), max(3, 4, 7, 8)
}

TEST_CASE("volume grid: the majorants bound every interpolated value of a real grid",
          "[render][volume]") {
    const std::string path = write_vdb(
        "bound.vdb", {{"waves", 0.02, fill_waves}, {"tiles", 0.05, constant(2.5f, -20, 90)}});
    for (const char* name : {"waves", "tiles"}) {
        CAPTURE(name);
        auto grid = read_volume_grid(path, name);
        REQUIRE(grid);
        const VolumeGrid& g = **grid;
        REQUIRE(g.majorants.size() >= 3);
        CHECK(g.majorants[0].block == 8);
        CHECK(std::max({g.majorants.back().blocks.x, g.majorants.back().blocks.y,
                        g.majorants.back().blocks.z}) <= 2);
        for (std::size_t level = 0; level < g.majorants.size(); ++level) {
            CAPTURE(level);
            const MajorantGrid& m = g.majorants[level];
            REQUIRE_FALSE(m.empty());
            CHECK(m.block == 8 << level);
            // points all over the blocks, and just inside the faces of blocks
            int checked = 0, empty_blocks = 0, violations = 0;
            for (std::uint32_t n = 0; n < 20000; ++n) {
                const SampleStream s = stream_for(0, n);
                glm::vec3 p;
                for (int a = 0; a < 3; ++a) {
                    const float extent = static_cast<float>(m.blocks[a] * m.block);
                    float u = s.uniform(static_cast<std::uint32_t>(a));
                    if (n % 4 == 0)  // on a block boundary, within 1e-3 voxel either side
                        u = (std::round(u * static_cast<float>(m.blocks[a])) +
                             (s.uniform(7) - 0.5f) * 2e-3f / static_cast<float>(m.block)) /
                            static_cast<float>(m.blocks[a]);
                    p[a] =
                        static_cast<float>(m.origin[a]) + std::clamp(u, 0.0f, 0.999999f) * extent;
                }
                const glm::ivec3 b =
                    glm::ivec3(glm::floor((p - glm::vec3(m.origin)) / static_cast<float>(m.block)));
                if (glm::any(glm::lessThan(b, glm::ivec3(0))) ||
                    glm::any(glm::greaterThanEqual(b, m.blocks)))
                    continue;
                const float v = grid_value(g, p);
                const float bound = m.max[m.index(b.x, b.y, b.z)];
                if (bound == 0.0f) ++empty_blocks;
                if (!(v <= bound * (1.0f + 1e-5f))) ++violations;
                ++checked;
            }
            CHECK(violations == 0);
            CHECK(checked > 19000);
            if (level == 0 && std::string(name) == "waves")
                CHECK(empty_blocks > 100);  // the empty slab's blocks are empty (0): skipped
        }
        if (std::string(name) == "waves") {
            CHECK(g.index_min == glm::ivec3(0));
            CHECK(g.index_max == glm::ivec3(47));
        } else {
            CHECK(g.max_value == 2.5f);
            CHECK(g.index_min == glm::ivec3(-20));
            CHECK(g.index_max == glm::ivec3(90));
        }
        const MajorantGrid& m = g.majorants[0];
        // outside the blocks the value is 0
        CHECK(grid_value(g, glm::vec3(m.origin) - 0.5f) == 0.0f);
    }
}

// --- homogeneous media ---------------------------------------------------------------------------

TEST_CASE("homogeneous fog: transmittance is exp(-sigma_t d)", "[render][volume]") {
    const Scene scene = parse("{" + narrow_camera(2, 4, 4) + R"(,
        "volumes": [{"type": "homogeneous", "sigma_a": 0.3, "sigma_s": 0.4,
                     "box": {"min": [-1, -1, -1], "max": [1, 1, 1]}},
                    {"type": "homogeneous", "albedo": 0.5, "sigma_t": 0.25}]})");
    const Media media = make_media(scene);
    REQUIRE(media.count() == 2);
    CHECK(media.optics(0).sigma_t == Approx(0.7));
    CHECK(media.optics(0).albedo.x == Approx(0.4 / 0.7));
    const SampleStream s = stream_for(0, 0);
    // across the box (2 m) and 5 m of the scene-filling fog
    CHECK(transmittance(media, {-3, 0.2f, 0.1f}, {1, 0, 0}, 5.0f, s, 0) ==
          Approx(std::exp(-0.7 * 2.0 - 0.25 * 5.0)).epsilon(1e-5));
    // from inside the box, stopping inside it
    CHECK(transmittance(media, {0, 0, 0}, {0, 0, -1}, 0.5f, s, 0) ==
          Approx(std::exp(-0.7 * 0.5 - 0.25 * 0.5)).epsilon(1e-5));
    // endless fog: nothing gets through to infinity
    CHECK(transmittance(media, {0, 0, 0}, {0, 1, 0}, std::numeric_limits<float>::infinity(), s,
                        0) == 0.0f);
    CHECK(extinction(media, {0, 0, 0}) == Approx(0.95));
    CHECK(extinction(media, {0, 2, 0}) == Approx(0.25));

    // delta tracking through the box alone (a ray that leaves the endless fog's reach: a second
    // scene): P(no collision) = exp(-1.4); mean collision distance given one, the truncated
    // exponential's: 1/sigma - l exp(-sigma l) / (1 - exp(-sigma l)), after the 2 m to the box
    const Scene box_only = parse("{" + narrow_camera(2, 4, 4) + R"(,
        "volumes": [{"type": "homogeneous", "sigma_a": 0.3, "sigma_s": 0.4,
                     "box": {"min": [-1, -1, -1], "max": [1, 1, 1]}}]})");
    const Media box = make_media(box_only);
    constexpr int kTrials = 40000;
    int passed = 0;
    double sum_t = 0.0, sum_t2 = 0.0;
    for (int n = 0; n < kTrials; ++n) {
        const MediumCollision c = sample_collision(box, {-3, 0.2f, 0.1f}, {1, 0, 0}, 10.0f,
                                                   stream_for(1, static_cast<std::uint32_t>(n)), 0);
        REQUIRE_FALSE(c.absorbed);
        if (c.medium < 0) {
            ++passed;
            continue;
        }
        REQUIRE(c.t >= 2.0f);
        REQUIRE(c.t <= 4.0f);
        sum_t += c.t;
        sum_t2 += c.t * c.t;
    }
    const double t_expected = std::exp(-1.4);
    const double p = static_cast<double>(passed) / kTrials;
    CHECK(std::abs(z_of(p, t_expected, std::sqrt(t_expected * (1 - t_expected) / kTrials))) < 4.5);
    const double hits = kTrials - passed;
    const double mean_t = sum_t / hits, var_t = sum_t2 / hits - mean_t * mean_t;
    const double expected_t = 2.0 + 1.0 / 0.7 - 2.0 * std::exp(-1.4) / (1.0 - std::exp(-1.4));
    CAPTURE(p, t_expected, mean_t, expected_t);
    CHECK(std::abs(z_of(mean_t, expected_t, std::sqrt(var_t / hits))) < 4.5);
}

TEST_CASE("homogeneous fog: a rendered wall behind it dims by exp(-sigma_t d)",
          "[render][volume]") {
    // an emissive wall (radiance 2) at z = -4 seen from the pinhole at z = 0, through a 1 m box
    // of absorbing fog (sigma_a 1.2) or through 4 m of scene-filling fog (0.3): T = exp(-1.2)
    // both times. The estimator is 2 or 0 per sample: standard error 2 sqrt(T (1 - T) / N).
    const std::string fog =
        GENERATE(std::string(R"({"type": "homogeneous", "sigma_a": 1.2, "sigma_s": 0,
                       "box": {"min": [-1, -1, -3], "max": [1, 1, -2]}})"),
                 std::string(R"({"type": "homogeneous", "sigma_a": 0.3, "sigma_s": 0})"));
    CAPTURE(fog);
    const Scene scene = parse("{" + narrow_camera(6, 16, 64) + R"(,
        "materials": {"glow": {"type": "emissive", "radiance": 2}},
        "shapes": [{"type": "quad", "corner": [-2, -2, -4], "edge_u": [4, 0, 0],
                    "edge_v": [0, 4, 0], "material": "glow"}],
        "volumes": [)" + fog + "]}");
    const RenderResult r = render_scene(scene);
    const double t = std::exp(-1.2), n = 16.0 * 16.0 * 64.0;
    const ImageMean m = image_mean(r);
    CAPTURE(m.luminance, 2.0 * t);
    CHECK(std::abs(z_of(m.luminance, 2.0 * t, 2.0 * std::sqrt(t * (1.0 - t) / n))) < 4.5);
    // without the fog: exactly 2
    Scene clear = scene;
    clear.volumes.clear();
    CHECK(image_mean(render_scene(clear)).luminance == Approx(2.0).epsilon(1e-6));
}

TEST_CASE("single scattering in a homogeneous box matches quadrature", "[render][volume]") {
    // A point light (4 W/sr) at (0, 1.5, -1.5) above a box of fog [-1, 1] x [-1, 1] x [-3, -1]
    // (sigma_s 0.5, sigma_a 0.1); the camera ray runs down -z from the pinhole at the origin.
    // L = integral_1^3 sigma_s p(dot(wi, d)) I / r^2 exp(-sigma_t (t - 1)) exp(-sigma_t r_in) dt,
    // x = (0, 0, -t), wi = (light - x) / r, and the shadow segment lies in the box for the part
    // below y = 1: r_in = r / 1.5. The phase function decides the answer: forward (g = 0.5),
    // backward (-0.5) and isotropic scattering differ by tens of percent.
    const auto [phase, g] = GENERATE(table<std::string, double>(
        {{"isotropic", 0.0}, {"henyey_greenstein", 0.5}, {"henyey_greenstein", -0.5}}));
    CAPTURE(phase, g);
    const std::string g_key = phase == "isotropic" ? "" : fmt::format(R"(, "g": {})", g);
    const Scene scene = parse("{" + narrow_camera(2, 4, 1024) +
                              fmt::format(R"(,
        "lights": [{{"type": "point", "position": [0, 1.5, -1.5], "intensity": 4}}],
        "volumes": [{{"type": "homogeneous", "sigma_a": 0.1, "sigma_s": 0.5,
                     "phase": "{}"{}, "box": {{"min": [-1, -1, -3], "max": [1, 1, -1]}}}}]}})",
                                          phase, g_key));
    const PhaseKind kind =
        phase == "isotropic" ? PhaseKind::isotropic : PhaseKind::henyey_greenstein;
    const glm::dvec3 light(0, 1.5, -1.5), d(0, 0, -1);
    const auto integrand = [&](double t) {
        const glm::dvec3 x(0, 0, -t);
        const glm::dvec3 v = light - x;
        const double r = glm::length(v);
        // the HG phase function written out here, independent of phase_value
        const double c = glm::dot(v / r, d);
        const double p =
            kind == PhaseKind::isotropic
                ? 1.0 / (4.0 * std::numbers::pi)
                : (1 - g * g) / (4 * std::numbers::pi * std::pow(1 + g * g - 2 * g * c, 1.5));
        return 0.5 * p * 4.0 / (r * r) * std::exp(-0.6 * (t - 1.0)) * std::exp(-0.6 * r / 1.5);
    };
    double expected = 0.0;  // Simpson, 2000 intervals
    constexpr int kIntervals = 2000;
    for (int i = 0; i <= kIntervals; ++i) {
        const double w = (i == 0 || i == kIntervals) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        expected += w * integrand(1.0 + 2.0 * i / kIntervals);
    }
    expected *= 2.0 / kIntervals / 3.0;
    const RenderResult r = render_scene(scene);
    const ImageMean m = image_mean(r);
    CAPTURE(m.luminance, expected, std::sqrt(m.variance));
    CHECK(std::abs(z_of(m.luminance, expected, std::sqrt(m.variance))) < 4.5);
    CHECK(std::sqrt(m.variance) < 0.02 * expected);  // a test that could tell 5 % apart
}

// --- VDB grids -----------------------------------------------------------------------------------

TEST_CASE("a constant VDB grid renders as the homogeneous fog", "[render][volume]") {
    // A grid of 1.0 over voxels [0, 99]^3 (5 cm; tiles and voxels), moved so that the camera,
    // the wall it looks at and the point light all lie inside its constant part: every path is
    // inside it. Interpolation ramps to 0 over the outer half voxel each side, so its
    // homogeneous twin is the box [-0.5, 99.5] voxels. One renders with delta and ratio
    // tracking against the grid's majorants, the other with exact free flights and exp(-s d).
    const std::string vdb = write_vdb("constant.vdb", {{"density", 0.05, constant(1.0f, 0, 99)}});
    const auto scene_with = [&](const std::string& volume, int seed) {
        return parse("{" +
                     fmt::format(R"("camera": {{"type": "pinhole", "focal_length_mm": 35,
                                        "sensor_mm": [12, 12], "position": [0, 1, 0.3],
                                        "look_at": [0, 1, -1]}},
                        "film": {{"width": 16, "height": 16, "spp": 64, "seed": {}}})",
                                 seed) +
                     R"(,
            "materials": {"wall": {"type": "diffuse", "albedo": 0.6}},
            "shapes": [{"type": "quad", "corner": [-2, -0.3, -3], "edge_u": [4, 0, 0],
                        "edge_v": [0, 3.5, 0], "material": "wall"}],
            "lights": [{"type": "point", "position": [0.8, 2.2, -1.5], "intensity": 3}],
            "volumes": [)" +
                     volume + "]}");
    };
    const std::string optics = R"("albedo": 0.8, "phase": "henyey_greenstein", "g": 0.4)";
    const Scene grid = scene_with(fmt::format(R"({{"type": "vdb", "file": "{}", {},
        "density_scale": 0.6, "transform": {{"translate": [-2.5, -0.5, -4.5]}}}})",
                                              vdb, optics),
                                  1);
    const auto fog = [&](double sigma_t) {
        return scene_with(fmt::format(R"({{"type": "homogeneous", {}, "sigma_t": {},
            "box": {{"min": [-2.525, -0.525, -4.525], "max": [2.475, 4.475, 0.475]}}}})",
                                      optics, sigma_t),
                          2);
    };
    const RenderResult a = render_scene(grid);
    const RenderResult b = render_scene(fog(0.6));
    // 16 regions of 4 x 4 pixels, and the whole image
    double max_z = 0.0, chi2 = 0.0;
    for (int ry = 0; ry < 4; ++ry)
        for (int rx = 0; rx < 4; ++rx) {
            double diff = 0.0, var = 0.0;
            for (int y = 4 * ry; y < 4 * ry + 4; ++y)
                for (int x = 4 * rx; x < 4 * rx + 4; ++x) {
                    diff += image::luminance(a.image.at(x, y)) - image::luminance(b.image.at(x, y));
                    var += a.aovs.variance_of_mean.at(x, y) + b.aovs.variance_of_mean.at(x, y);
                }
            const double z = diff / std::sqrt(var);
            max_z = std::max(max_z, std::abs(z));
            chi2 += z * z;
        }
    const ImageMean ma = image_mean(a), mb = image_mean(b);
    const double z_all = (ma.luminance - mb.luminance) / std::sqrt(ma.variance + mb.variance);
    CAPTURE(ma.luminance, mb.luminance, z_all, max_z, chi2);
    CHECK(std::abs(z_all) < 4.5);
    CHECK(max_z < 4.5);
    CHECK(chi2 < 45.0);  // 16 dof: p = 2e-4
    // the comparison has the power to see a 10 % denser fog
    const ImageMean mc = image_mean(render_scene(fog(0.66)));
    CHECK(std::abs(ma.luminance - mc.luminance) / std::sqrt(ma.variance + mc.variance) > 5.0);
}

TEST_CASE("tracking through a heterogeneous grid is unbiased against ray marching",
          "[render][volume]") {
    // The wave grid (2 cm voxels, empty slab inside), scaled, rotated and moved in the scene.
    // Reference: the optical depth by the midpoint rule, 0.1 mm steps, of the same trilinear
    // field (OpenVDB's BoxSampler at the point mapped by OpenVDB's own transform), exp(-tau).
    // Ratio tracking's mean and delta tracking's escape fraction must match it, each within 4.5
    // standard errors of 20000 trials.
    const std::string vdb = write_vdb("waves.vdb", {{"density", 0.02, fill_waves}});
    const Scene scene = parse("{" + narrow_camera(2, 4, 4) +
                              fmt::format(R"(,
        "volumes": [{{"type": "vdb", "file": "{}", "sigma_a": 0.5, "sigma_s": 1.0,
                     "transform": {{"translate": [-0.6, -0.5, -1.6], "rotate_deg": [0, 25, 10],
                                    "scale": 1.3}}}}]}})",
                                          vdb));
    Media media = make_media(scene);
    REQUIRE(media.grids.size() == 1);
    // any majorant level gives the same expectation: the finest and the coarsest
    const std::vector<MajorantGrid>& levels = media.grids[0].density->majorants;
    const std::size_t level = GENERATE(std::size_t{0}, std::size_t{99});
    media.grids[0].majorants = &levels[std::min(level, levels.size() - 1)];
    CAPTURE(media.grids[0].majorants->block);

    openvdb::io::File file(vdb);
    file.open();
    const auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("density"));
    file.close();
    REQUIRE(grid);
    // scene_from_world as docs/scene-format.md defines it: translate * Rz * Ry * Rx * scale
    glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(-0.6, -0.5, -1.6));
    m = glm::rotate(m, glm::radians(10.0), glm::dvec3(0, 0, 1));
    m = glm::rotate(m, glm::radians(25.0), glm::dvec3(0, 1, 0));
    m = glm::scale(m, glm::dvec3(1.3));
    const glm::dmat4 world_from_scene = glm::inverse(m);
    const auto sigma = [&](const glm::dvec3& p_scene) {
        const glm::dvec3 w(world_from_scene * glm::dvec4(p_scene, 1.0));
        const openvdb::Vec3d ijk = grid->worldToIndex(openvdb::Vec3d(w.x, w.y, w.z));
        return 1.5 * openvdb::tools::BoxSampler::sample(grid->tree(), ijk);
    };
    const glm::dvec3 centre(m * glm::dvec4(0.47, 0.47, 0.47, 1.0));
    struct Ray {
        glm::dvec3 o, d;
        double t_max;
    };
    const Ray rays[] = {
        {centre + glm::dvec3(-1.5, 0.1, 0.05), glm::normalize(glm::dvec3(1, -0.05, 0.02)), 4.0},
        {centre + glm::dvec3(-1, -1, 0.3), glm::normalize(glm::dvec3(1, 1, -0.3)), 4.0},
        {centre + glm::dvec3(0.2, -1.5, 0.1), glm::dvec3(0, 1, 0), 4.0},
        {centre + glm::dvec3(-1.5, 0, 0), glm::dvec3(1, 0, 0), 1.5},  // ends at the centre
    };
    constexpr int kTrials = 20000;
    for (std::uint32_t r = 0; r < 4; ++r) {
        const Ray& ray = rays[r];
        constexpr double h = 1e-4;
        double tau = 0.0, tau_half = 0.0;
        for (double t = 0.5 * h; t < ray.t_max; t += h) {
            tau += sigma(ray.o + t * ray.d) * h;
            if (t < 0.5 * ray.t_max) tau_half += sigma(ray.o + t * ray.d) * h;
        }
        const double expected = std::exp(-tau);
        double sum = 0.0, sum2 = 0.0;
        int escaped = 0, before_half = 0;
        for (int n = 0; n < kTrials; ++n) {
            const auto k = static_cast<std::uint32_t>(n);
            const float tr = transmittance(media, glm::vec3(ray.o), glm::vec3(ray.d),
                                           static_cast<float>(ray.t_max), stream_for(r, k), 0);
            sum += tr;
            sum2 += static_cast<double>(tr) * tr;
            const MediumCollision c =
                sample_collision(media, glm::vec3(ray.o), glm::vec3(ray.d),
                                 static_cast<float>(ray.t_max), stream_for(r, k), 1);
            REQUIRE_FALSE(c.absorbed);
            if (c.medium < 0) ++escaped;
            if (c.medium >= 0 && c.t < 0.5 * ray.t_max) ++before_half;
        }
        const double mean = sum / kTrials, var = sum2 / kTrials - mean * mean;
        const double esc = static_cast<double>(escaped) / kTrials;
        const double p_half = 1.0 - std::exp(-tau_half);
        const double first_half = static_cast<double>(before_half) / kTrials;
        CAPTURE(r, tau, expected, mean, esc, tau_half, first_half);
        REQUIRE(tau > 0.3);  // the ray does cross the grid
        CHECK(std::abs(z_of(mean, expected, std::sqrt(var / kTrials))) < 4.5);
        CHECK(std::abs(z_of(esc, expected, std::sqrt(expected * (1 - expected) / kTrials))) < 4.5);
        CHECK(std::abs(z_of(first_half, p_half, std::sqrt(p_half * (1 - p_half) / kTrials))) < 4.5);
    }
}

TEST_CASE("an emissive grid glows L_e (1 - exp(-tau)); a temperature grid as a blackbody",
          "[render][volume]") {
    // Density 1 over voxels [0, 19]^3 (5 cm), so 1 m of effective depth along z; the emission
    // (or temperature) grid is constant over a larger box, so that L_e is the same wherever
    // there is density. Albedo 0, sigma_a 1.5: L = integral sigma_a L_e exp(-tau) = L_e (1 -
    // exp(-1.5)); the collision estimator gives L_e or 0 per sample.
    const std::string vdb = write_vdb("glow.vdb", {{"density", 0.05, constant(1.0f, 0, 19)},
                                                   {"heat", 0.05, constant(1.0f, -4, 23)}});
    const bool temperature = GENERATE(false, true);
    CAPTURE(temperature);
    const std::string emission =
        temperature ? R"("temperature_grid": "heat", "temperature_scale": 2000, "emission": 0.001)"
                    : R"("emission_grid": "heat", "emission": [2, 1, 0.5])";
    const Scene scene = parse("{" + narrow_camera(2, 4, 1024) +
                              fmt::format(R"(,
        "volumes": [{{"type": "vdb", "file": "{}", "sigma_a": 1.5, "sigma_s": 0, {},
                     "transform": {{"translate": [-0.475, -0.475, -2]}}}}]}})",
                                          vdb, emission));
    const glm::dvec3 le =
        temperature ? 0.001 * glm::dvec3(blackbody_rgb(2000.0)) : glm::dvec3(2.0, 1.0, 0.5);
    const double p = 1.0 - std::exp(-1.5), n = 16.0 * 1024.0;
    const ImageMean m = image_mean(render_scene(scene));
    REQUIRE(le.x > 0.0);
    for (int c = 0; c < 3; ++c) {
        CAPTURE(c, m.rgb[c], le[c] * p);
        CHECK(std::abs(z_of(m.rgb[c], le[c] * p, le[c] * std::sqrt(p * (1 - p) / n))) < 4.5);
    }
}

// --- phase functions and blackbody ---------------------------------------------------------------

TEST_CASE("phase functions integrate to 1, have mean cosine g, and sample as they evaluate",
          "[render][volume]") {
    const double g = GENERATE(0.0, 0.5, -0.7, 0.9);
    CAPTURE(g);
    const PhaseKind kind = g == 0.0 ? PhaseKind::isotropic : PhaseKind::henyey_greenstein;
    const auto gf = static_cast<float>(g);
    // integral over the sphere = 2 pi integral_-1^1 p(c) dc (midpoint, 200000 steps)
    double integral = 0.0, mean_cos = 0.0;
    constexpr int kSteps = 200000;
    for (int i = 0; i < kSteps; ++i) {
        const double c = -1.0 + (i + 0.5) * 2.0 / kSteps;
        const double p = phase_value(kind, gf, static_cast<float>(c));
        integral += 2.0 * std::numbers::pi * p * 2.0 / kSteps;
        mean_cos += 2.0 * std::numbers::pi * p * c * 2.0 / kSteps;
    }
    CHECK(integral == Approx(1.0).epsilon(1e-3));
    CHECK(mean_cos == Approx(g).margin(2e-3));
    // sampled directions: mean cosine g, and the fraction with cos > 0.5 as the integral says
    double above = 0.0;
    for (int i = 0; i < kSteps; ++i) {
        const double c = -1.0 + (i + 0.5) * 2.0 / kSteps;
        if (c > 0.5)
            above += 2.0 * std::numbers::pi * phase_value(kind, gf, static_cast<float>(c)) * 2.0 /
                     kSteps;
    }
    constexpr int kTrials = 100000;
    double sum = 0.0, sum2 = 0.0;
    int n_above = 0;
    const glm::vec3 forward = glm::normalize(glm::vec3(0.3f, -0.5f, 0.8f));
    for (int n = 0; n < kTrials; ++n) {
        const SampleStream s = stream_for(5, static_cast<std::uint32_t>(n));
        const glm::vec3 w = sample_phase_direction(kind, gf, forward, s.uniform(0), s.uniform(1));
        REQUIRE(glm::length(w) == Approx(1.0f).epsilon(1e-4));
        const double c = glm::dot(w, forward);
        sum += c;
        sum2 += c * c;
        if (c > 0.5) ++n_above;
    }
    const double mean = sum / kTrials, var = sum2 / kTrials - mean * mean;
    const double frac = static_cast<double>(n_above) / kTrials;
    CAPTURE(mean, frac, above);
    CHECK(std::abs(z_of(mean, g, std::sqrt(var / kTrials))) < 4.5);
    CHECK(std::abs(z_of(frac, above, std::sqrt(above * (1 - above) / kTrials))) < 4.5);
}

TEST_CASE("blackbody colours lie on the Planckian locus", "[render][volume]") {
    // CIE 1931 chromaticities of the Planckian locus (CIE 15:2004): 2856 K is illuminant A
    // (0.4476, 0.4074); 6504 K (0.3135, 0.3236)
    struct Point {
        double kelvin, x, y;
    };
    for (const Point& p : {Point{2856, 0.4476, 0.4074}, Point{6504, 0.3135, 0.3236}}) {
        const glm::dvec3 xyz = blackbody_xyz(p.kelvin);
        const double sum = xyz.x + xyz.y + xyz.z;
        CAPTURE(p.kelvin, xyz.x / sum, xyz.y / sum);
        CHECK(xyz.x / sum == Approx(p.x).margin(0.004));
        CHECK(xyz.y / sum == Approx(p.y).margin(0.004));
    }
    // hotter is brighter, and a low temperature glows red
    CHECK(blackbody_xyz(3000).y > 100.0 * blackbody_xyz(1500).y);
    const glm::vec3 ember = blackbody_rgb(1500);
    CHECK(ember.x > 3.0f * ember.y);
    CHECK(ember.y > ember.z);
}

// --- the renderer with volumes -------------------------------------------------------------------

namespace {

constexpr int kCacheSpp = 40;
constexpr std::uint64_t kCacheSeed = 7;

// 32 x 24 px through the 50 mm double Gauss at f/2, focused at 2 m: a floor, a sphere, a small
// emitter far out of focus; thin scene-filling haze and a wave-grid puff in front of the
// sphere, lit by a quad light and a sphere light.
std::string realistic_fog_scene(const std::string& vdb, int spp, std::uint64_t seed) {
    return fmt::format(R"({{
        "camera": {{"type": "realistic", "lens": "lenses/double-gauss-50mm.lens", "focus_m": 2,
                    "sensor_mm": [24, 18], "position": [0, 0.3, 2], "look_at": [0, 0.15, 0]}},
        "film": {{"width": 32, "height": 24, "spp": {}, "seed": {}}},
        "materials": {{"floor": {{"type": "diffuse", "albedo": 0.4}},
                      "grey": {{"type": "diffuse", "albedo": 0.7}},
                      "glow": {{"type": "emissive", "radiance": [8, 6, 4]}}}},
        "shapes": [{{"type": "plane", "material": "floor"}},
                   {{"type": "sphere", "center": [0, 0.15, 0], "radius": 0.15, "material": "grey"}},
                   {{"type": "sphere", "center": [-0.3, 0.35, -2.5], "radius": 0.03,
                     "material": "glow"}}],
        "lights": [{{"type": "quad", "corner": [-0.3, 2, -0.5], "edge_u": [0.6, 0, 0],
                     "edge_v": [0, 0, 0.6], "radiance": [20, 20, 20]}},
                   {{"type": "sphere", "center": [0.6, 0.5, -1.5], "radius": 0.05,
                     "radiance": 200}}],
        "volumes": [{{"type": "homogeneous", "sigma_a": 0.02, "sigma_s": 0.15,
                      "phase": "henyey_greenstein", "g": 0.6}},
                    {{"type": "vdb", "file": "{}", "albedo": 0.9, "density_scale": 2.5,
                      "transform": {{"translate": [-0.3, 0.05, 0.3], "scale": 0.6}}}}]}})",
                       spp, seed, vdb);
}

const std::string& wave_vdb() {
    static const std::string path = write_vdb("fog-waves.vdb", {{"density", 0.02, fill_waves}});
    return path;
}

}  // namespace

TEST_CASE("volumes: 1 and 2 threads give the same image", "[render][volume]") {
    const Scene scene = parse(realistic_fog_scene(wave_vdb(), kCacheSpp, kCacheSeed));
    LensSourceOptions live;
    live.cache = "off";
    const RenderResult one = render_scene(scene, 1, {}, live);
    const RenderResult two = render_scene(scene, 2, {}, live);
    CHECK(same_pixels(one.image, two.image));
    // not trivially: the media change the image
    Scene clear = scene;
    clear.volumes.clear();
    CHECK_FALSE(same_pixels(one.image, render_scene(clear, 2, {}, live).image));
}

TEST_CASE("volumes: the cached lens renders the live image bit for bit", "[render][volume]") {
    const std::string text = realistic_fog_scene(wave_vdb(), kCacheSpp, kCacheSeed);
    const Scene scene = parse(text);
    const auto lens = camera::make_live_lens(camera::lens_setup(scene.camera, scene.film));
    REQUIRE(lens);
    const auto key = cache::make_cache_key(*lens, kCacheSpp, kCacheSeed, camera::SamplePlan::pixel);
    REQUIRE(key);
    const fs::path cache = temp_dir() / "fog.lbc";
    REQUIRE(cache::bake_cache(*lens, *key, cache.string()));
    LensSourceOptions live, cached;
    live.cache = "off";
    cached.cache = cache.string();
    cached.cache_dir = (temp_dir() / "no-auto-caches").string();
    auto cam = make_scene_camera(scene.camera, scene.film, scene.file, cached);
    REQUIRE(cam);
    REQUIRE(std::get<LensSource>(cam->model).source == LensRaySource::cached);
    const RenderResult a = render_scene(scene, 2, {}, live);
    const RenderResult b = render_scene(scene, 2, {}, cached);
    CHECK(same_pixels(a.image, b.image));
}

TEST_CASE("volumes under the path integrator: deterministic, cached = live, adaptive",
          "[render][volume][path]") {
    const std::string text = realistic_fog_scene(wave_vdb(), kCacheSpp, kCacheSeed);
    Scene scene = parse(text);
    scene.render.integrator = IntegratorKind::path;
    LensSourceOptions live;
    live.cache = "off";
    const RenderResult one = render_scene(scene, 1, {}, live);
    const RenderResult two = render_scene(scene, 2, {}, live);
    CHECK(same_pixels(one.image, two.image));
    Scene whitted = scene;
    whitted.render.integrator = IntegratorKind::whitted;
    CHECK_FALSE(same_pixels(one.image, render_scene(whitted, 2, {}, live).image));
    // the lens cache
    const auto lens = camera::make_live_lens(camera::lens_setup(scene.camera, scene.film));
    REQUIRE(lens);
    const auto key = cache::make_cache_key(*lens, kCacheSpp, kCacheSeed, camera::SamplePlan::pixel);
    REQUIRE(key);
    const fs::path cache = temp_dir() / "fog-path.lbc";
    REQUIRE(cache::bake_cache(*lens, *key, cache.string()));
    LensSourceOptions cached;
    cached.cache = cache.string();
    cached.cache_dir = (temp_dir() / "no-auto-caches").string();
    CHECK(same_pixels(one.image, render_scene(scene, 2, {}, cached).image));
    // adaptive sampling stops pixels early and still renders every pixel finite
    AdaptiveOptions a;
    a.enabled = true;
    a.target_error = 0.2;
    a.min_spp = 4;
    const RenderResult ad = render_scene(scene, 2, a, live);
    CHECK(ad.stats.mean_spp < kCacheSpp);
    CHECK(ad.stats.mean_spp >= 4.0);
}

TEST_CASE("volumes: adaptive sampling", "[render][volume]") {
    const Scene scene = parse(realistic_fog_scene(wave_vdb(), kCacheSpp, kCacheSeed));
    LensSourceOptions live;
    live.cache = "off";
    // target 0: every pixel takes every pass: the uniform image, bit for bit
    AdaptiveOptions all;
    all.enabled = true;
    all.target_error = 0.0;
    all.min_spp = 16;
    CHECK(same_pixels(render_scene(scene, 2, all, live).image,
                      render_scene(scene, 2, {}, live).image));
    // a real target: pixels stop at different counts, and the image agrees with a uniform one
    // of another seed within the noise (8 x 6 regions of 4 x 4 pixels)
    const Scene deep = parse(realistic_fog_scene(wave_vdb(), 512, 1));
    AdaptiveOptions a;
    a.enabled = true;
    a.target_error = 0.05;
    a.min_spp = 16;
    const RenderResult ad = render_scene(deep, 2, a, live);
    const RenderResult un =
        render_scene(parse(realistic_fog_scene(wave_vdb(), 512, 2)), 2, {}, live);
    CAPTURE(ad.stats.mean_spp);
    CHECK(ad.stats.mean_spp < 400.0);
    CHECK(ad.stats.mean_spp > 16.0);
    double max_z = 0.0, chi2 = 0.0;
    for (int ry = 0; ry < 6; ++ry)
        for (int rx = 0; rx < 8; ++rx) {
            double diff = 0.0, var = 0.0;
            for (int y = 4 * ry; y < 4 * ry + 4; ++y)
                for (int x = 4 * rx; x < 4 * rx + 4; ++x) {
                    diff +=
                        image::luminance(ad.image.at(x, y)) - image::luminance(un.image.at(x, y));
                    // the uniform image's per-sample variance, for both (the adaptive pixel's own
                    // estimate is noisy where it stopped early)
                    const double s2 = un.aovs.variance_of_mean.at(x, y) * 512.0;
                    var += s2 * (1.0 / ad.aovs.samples.at(x, y) + 1.0 / 512.0);
                }
            const double z = var > 0.0 ? diff / std::sqrt(var) : (diff == 0.0 ? 0.0 : 1e9);
            max_z = std::max(max_z, std::abs(z));
            chi2 += z * z;
        }
    CAPTURE(max_z, chi2);
    CHECK(max_z < 4.5);
    CHECK(chi2 < 90.0);  // 48 dof: p = 2e-4
}

// --- bad input -----------------------------------------------------------------------------------

TEST_CASE("volumes: mistakes are errors naming the file and key path", "[render][volume]") {
    write_vdb("good.vdb", {{"density", 0.05, constant(1.0f, 0, 9)}});
    write_vdb("two.vdb", {{"density", 0.05, constant(2.0f, 0, 9)}});
    {
        openvdb::initialize();
        auto v = openvdb::Vec3SGrid::create();
        v->setName("velocity");
        auto d = openvdb::FloatGrid::create(0.0f);
        d->setName("density");
        d->fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(3)), 1.0f);
        v->fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(3)), openvdb::Vec3s(1, 0, 0));
        openvdb::io::File f((temp_dir() / "mixed.vdb").string());
        f.write({d, v});
        f.close();
    }
    write_vdb("negative.vdb", {{"density", 0.05, [](openvdb::FloatGrid& g) {
                                    g.tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
                                    g.tree().setValue(openvdb::Coord(4, 5, 6), -0.5f);
                                }}});
    write_vdb("nan.vdb", {{"density", 0.05, [](openvdb::FloatGrid& g) {
                               g.tree().setValue(openvdb::Coord(1, 2, 3),
                                                 std::numeric_limits<float>::quiet_NaN());
                           }}});
    write_vdb("empty.vdb", {{"density", 0.05, [](openvdb::FloatGrid&) {}}});
    std::ofstream(temp_dir() / "text.vdb") << "not a VDB file\n";

    const auto scene = [](const std::string& volume) {
        return R"({"camera": {"type": "pinhole", "sensor_mm": [36, 36]},
                   "shapes": [{"type": "sphere", "center": [0, 0, -3], "radius": 1,
                               "material": "m"}],
                   "materials": {"m": {"type": "diffuse"}},
                   "volumes": [)" +
               volume + "]}";
    };
    const auto vdb = [&](const std::string& rest) {
        return scene(R"({"type": "vdb", "file": "good.vdb", )" + rest + "}");
    };
    using Case = std::pair<std::string, std::string>;
    const Case c = GENERATE_COPY(
        Case{scene(R"({"type": "vdb", "file": "nope.vdb", "sigma_s": 1})"),
             "bad.json: volumes[0].file: file not found: \"nope.vdb\""},
        Case{scene(R"({"type": "vdb", "file": "text.vdb", "sigma_s": 1})"),
             "bad.json: volumes[0].file: "},
        Case{scene(R"({"type": "vdb", "file": "text.vdb", "sigma_s": 1})"),
             "text.vdb: cannot read it as an OpenVDB file"},
        Case{scene(R"({"type": "vdb", "file": "mixed.vdb", "grid": "smoke", "sigma_s": 1})"),
             "bad.json: volumes[0].grid: "},
        Case{scene(R"({"type": "vdb", "file": "mixed.vdb", "grid": "smoke", "sigma_s": 1})"),
             "mixed.vdb: no grid named \"smoke\" (grids: density (float), velocity (vec3s))"},
        Case{scene(R"({"type": "vdb", "file": "mixed.vdb", "grid": "velocity", "sigma_s": 1})"),
             "bad.json: volumes[0].grid: "},
        Case{scene(R"({"type": "vdb", "file": "mixed.vdb", "grid": "velocity", "sigma_s": 1})"),
             "grid \"velocity\" holds vec3s values, expected float"},
        Case{scene(R"({"type": "vdb", "file": "negative.vdb", "sigma_s": 1})"),
             "bad.json: volumes[0].grid: "},
        Case{
            scene(R"({"type": "vdb", "file": "negative.vdb", "sigma_s": 1})"),
            "grid \"density\" has the value -0.5 at voxel [4, 5, 6] (expected finite values >= 0)"},
        Case{scene(R"({"type": "vdb", "file": "nan.vdb", "sigma_s": 1})"),
             "grid \"density\" has the value nan at voxel [1, 2, 3]"},
        Case{scene(R"({"type": "vdb", "file": "empty.vdb", "sigma_s": 1})"),
             "grid \"density\" is empty (no value above 0)"},
        Case{vdb(R"("sigma_s": -1)"),
             "bad.json: volumes[0].sigma_s: expected a finite number >= 0 (1/m), got -1"},
        Case{vdb(R"("sigma_a": 1e39, "sigma_s": 1)"),
             "bad.json: volumes[0].sigma_a: expected a finite number >= 0 (1/m), got 1e+39"},
        Case{scene(R"({"type": "vdb", "file": "two.vdb", "albedo": 0.5, "density_scale": 3e38})"),
             "bad.json: volumes[0].density_scale: the extinction at the grid's largest value (2) "
             "overflows a float"},
        Case{scene(R"({"type": "homogeneous", "sigma_t": -0.1, "albedo": 0.5})"),
             "bad.json: volumes[0].sigma_t: expected a finite number >= 0 (1/m), got -0.1"},
        Case{scene(R"({"type": "homogeneous", "albedo": [0.5, 1.5, 0], "sigma_t": 1})"),
             "bad.json: volumes[0].albedo: expected a colour"},
        Case{vdb(R"("sigma_s": 1, "transform": {"translate": [100, 0, 0]})"),
             "bad.json: volumes[0].grid: grid \"density\" spans [99.95, -0.05, -0.05] .. "
             "[100.5, 0.5, 0.5] m, which does not meet the scene"},
        Case{scene(R"({"type": "homogeneous", "sigma_s": 1,
                      "box": {"min": [0, -50, 0], "max": [1, -40, 1]}})"),
             "bad.json: volumes[0].box: the box spans [0, -50, 0] .. [1, -40, 1] m, which does "
             "not meet the scene"},
        Case{scene(R"({"type": "homogeneous", "sigma_s": 1,
                      "box": {"min": [0, 0, 0], "max": [1, 0, 1]}})"),
             "bad.json: volumes[0].box.max: must exceed min in x, y and z"},
        Case{vdb(R"("sigma_s": 1, "albedo": 0.5)"),
             "bad.json: volumes[0].albedo: give sigma_a and sigma_s, or albedo and "
             "density_scale, not both"},
        Case{vdb(R"("albedo": 0.5)"),
             "bad.json: volumes[0].density_scale: missing (albedo needs density_scale"},
        Case{scene(R"({"type": "homogeneous"})"),
             "bad.json: volumes[0].sigma_s: missing (a volume needs sigma_a and sigma_s, or "
             "albedo and sigma_t, in 1/m)"},
        Case{vdb(R"("sigma_s": 1, "g": 0.5)"),
             "bad.json: volumes[0].g: only the henyey_greenstein phase function takes g"},
        Case{vdb(R"("sigma_s": 1, "phase": "henyey_greenstein", "g": 1)"),
             "bad.json: volumes[0].g: expected a number in (-1, 1), got 1"},
        Case{vdb(R"("sigma_s": 1, "phase": "rayleigh")"),
             "bad.json: volumes[0].phase: expected isotropic or henyey_greenstein"},
        Case{vdb(R"("sigma_s": 1, "emission": 2)"),
             "bad.json: volumes[0].emission: emission scales an emission_grid or "
             "temperature_grid; give one"},
        Case{vdb(R"("sigma_s": 1, "emission_grid": "density", "temperature_grid": "density")"),
             "bad.json: volumes[0].temperature_grid: give emission_grid or temperature_grid"},
        Case{vdb(R"("sigma_s": 1, "emission_grid": "heat")"),
             "bad.json: volumes[0].emission_grid: "},
        Case{vdb(R"("sigma_s": 1, "sigma_ss": 1)"),
             "bad.json: volumes[0].sigma_ss: unknown key (did you mean \"sigma_s\"?)"},
        Case{scene(R"({"type": "smoke"})"),
             "bad.json: volumes[0].type: expected homogeneous or vdb, got \"smoke\""},
        Case{R"({"camera": {"type": "pinhole"}, "volumes": {}})",
             "bad.json: volumes: expected an array of volumes, got an object"});
    CAPTURE(c.first);
    CHECK_THAT(error_of(c.first), Contains(c.second));
}

TEST_CASE("volumes: render exits with an error for a bad volume", "[render][volume]") {
    write_vdb("cli.vdb", {{"density", 0.05, constant(1.0f, 0, 3)}});
    const fs::path scene = temp_dir() / "cli.json";
    std::ofstream(scene) << R"({"camera": {"type": "pinhole"},
        "volumes": [{"type": "vdb", "file": "cli.vdb", "grid": "smoke", "sigma_s": 1}]})";
    const auto run =
        testing::run_command(fmt::format("{}/render {} --out {}", LENSBAKE_BIN_DIR, scene.string(),
                                         (temp_dir() / "cli.png").string()));
    const std::string& output = run.output;
    CAPTURE(output);
    CHECK(run.exit_code == 1);
    CHECK_THAT(output, Contains("cli.json: volumes[0].grid: "));
    CHECK_THAT(output, Contains("no grid named \"smoke\" (grids: density (float))"));
    CHECK_FALSE(fs::exists(temp_dir() / "cli.png"));
}
