// The glTF 2.0 importer (render/import/gltf.h, docs/import.md "glTF 2.0"): a glTF scene and its
// hand-written native twin render the same image; materials, lights, the camera and the node
// hierarchy map as documented; each primitive loads once however often it is instanced; bad
// files (truncated, wrong types, missing buffers and images, accessors out of range, node
// cycles) are errors naming the file and the JSON pointer; unsupported extensions are notes,
// once each, or errors (required, or under strict). The glTF files are written here: JSON, a
// buffer as a data URI, a .bin or a .glb's BIN chunk, PNG textures by tests/png_files.h.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "common/image/metrics.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/import/gltf.h"
#include "render/import/import.h"
#include "render/scene/scene_file.h"
#include "tests/png_files.h"
#include "tests/render_test_helpers.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using namespace lensbake::render;
using Catch::Matchers::Contains;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("render-import-gltf");
}

std::string temp_path(const std::string& name) {
    return (temp_dir() / name).string();
}

void write_file(const std::string& path, const std::string& bytes) {
    std::ofstream(path, std::ios::binary) << bytes;
}

std::string base64(const std::string& bytes) {
    static constexpr char kDigits[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (std::size_t i = 0; i < bytes.size(); i += 3) {
        std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16;
        if (i + 1 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
        if (i + 2 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 2]);
        out += kDigits[(v >> 18) & 63];
        out += kDigits[(v >> 12) & 63];
        out += i + 1 < bytes.size() ? kDigits[(v >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? kDigits[v & 63] : '=';
    }
    return out;
}

// A PNG file's bytes (written by tests/png_files.h, read back).
std::string png_bytes(const testing::PngSpec& spec) {
    const std::string path = temp_path("texture-bytes.png");
    REQUIRE(testing::write_png_samples(path, spec).empty());
    const std::vector<std::uint8_t> b = testing::read_bytes(path);
    return std::string(b.begin(), b.end());
}

// A glTF document and its one buffer, built up by appending to both.
struct GltfBuilder {
    json doc = {{"asset", {{"version", "2.0"}}}};
    std::string bin;

    int push(const char* array, json value) {
        doc[array].push_back(std::move(value));
        return static_cast<int>(doc[array].size()) - 1;
    }

    int view(const std::string& bytes) {
        while (bin.size() % 4) bin += '\0';
        const int v =
            push("bufferViews",
                 {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes.size()}});
        bin += bytes;
        return v;
    }

    template <class T>
    static std::string raw(const std::vector<T>& v) {
        std::string s(v.size() * sizeof(T), '\0');
        std::memcpy(s.data(), v.data(), s.size());
        return s;
    }

    // VEC3 or VEC2 floats (min and max given for VEC3, as POSITION needs)
    int floats(const std::vector<float>& v, int components) {
        json a = {{"bufferView", view(raw(v))},
                  {"componentType", 5126},
                  {"count", v.size() / components},
                  {"type", components == 3 ? "VEC3" : "VEC2"}};
        if (components == 3) {
            std::vector<float> lo(3, 1e30f), hi(3, -1e30f);
            for (std::size_t i = 0; i < v.size(); ++i)
                lo[i % 3] = std::min(lo[i % 3], v[i]), hi[i % 3] = std::max(hi[i % 3], v[i]);
            a["min"] = lo;
            a["max"] = hi;
        }
        return push("accessors", a);
    }

    int indices(const std::vector<std::uint16_t>& v) {
        return push("accessors", {{"bufferView", view(raw(v))},
                                  {"componentType", 5123},
                                  {"count", v.size()},
                                  {"type", "SCALAR"}});
    }

    int png_image(const std::string& png) {
        return push("images", {{"bufferView", view(png)}, {"mimeType", "image/png"}});
    }

    // The square [-1, 1]^2 in the y = 0 plane facing +y, uv (s, t) = ((x + 1) / 2, (z + 1) / 2).
    int floor_mesh(int material) {
        const int position = floats({-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1}, 3);
        const int normal = floats({0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}, 3);
        const int uv = floats({0, 0, 1, 0, 1, 1, 0, 1}, 2);
        json primitive = {
            {"attributes", {{"POSITION", position}, {"NORMAL", normal}, {"TEXCOORD_0", uv}}},
            {"indices", indices({0, 2, 1, 0, 3, 2})}};
        if (material >= 0) primitive["material"] = material;
        return push("meshes", {{"primitives", json::array({primitive})}});
    }

    // The buffer as a data URI (or a .bin file beside `path`), the JSON at `path`.
    std::string write_gltf(const std::string& name, bool bin_file = false) {
        json d = doc;
        if (bin.empty()) {  // no geometry, no buffer (glTF has no empty buffers)
            write_file(temp_path(name), d.dump());
            return temp_path(name);
        }
        d["buffers"] = json::array({{{"byteLength", bin.size()}}});
        if (bin_file) {
            write_file(temp_path(name + ".bin"), bin);
            d["buffers"][0]["uri"] = name + ".bin";
        } else {
            d["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
        }
        const std::string path = temp_path(name);
        write_file(path, d.dump());
        return path;
    }

    // A .glb: the JSON chunk and the BIN chunk.
    std::string glb_bytes() const {
        json d = doc;
        d["buffers"] = json::array({{{"byteLength", bin.size()}}});
        std::string text = d.dump();
        while (text.size() % 4) text += ' ';
        std::string b = bin;
        while (b.size() % 4) b += '\0';
        std::string out;
        const auto u32 = [&](std::uint32_t v) {
            for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
        };
        out += "glTF";
        u32(2);
        u32(static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + b.size()));
        u32(static_cast<std::uint32_t>(text.size()));
        u32(0x4E4F534A);
        out += text;
        u32(static_cast<std::uint32_t>(b.size()));
        u32(0x004E4942);
        out += b;
        return out;
    }
};

// A quaternion [x, y, z, w] turning -z (a camera's view) down by `pitch` radians about +x.
json pitch_rotation(double pitch) {
    return json::array({std::sin(-0.5 * pitch), 0.0, 0.0, std::cos(0.5 * pitch)});
}

constexpr double kYfov = 0.8;
const glm::dvec3 kEye(0.0, 1.5, 2.5);
const double kPitch = std::atan2(1.5, 2.5);  // from kEye to the origin

// The floor with a checker texture, a white point light at (0, 1, 0) of 683 x 2 cd, a camera
// at kEye looking at the origin.
GltfBuilder textured_scene() {
    GltfBuilder b;
    const int image = b.png_image(png_bytes(testing::png_spec(
        2, 2, PNG_COLOR_TYPE_RGB, 8, {230, 40, 40, 30, 30, 200, 30, 200, 30, 220, 220, 220})));
    b.push("textures", {{"source", image}});
    b.push("materials", {{"name", "checker"},
                         {"pbrMetallicRoughness",
                          {{"baseColorTexture", {{"index", 0}}},
                           {"metallicFactor", 0.0},
                           {"roughnessFactor", 0.6}}}});
    b.floor_mesh(0);
    b.push("cameras", {{"type", "perspective"},
                       {"perspective", {{"yfov", kYfov}, {"aspectRatio", 1.0}, {"znear", 0.01}}}});
    b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
    b.doc["extensions"]["KHR_lights_punctual"]["lights"] =
        json::array({{{"type", "point"}, {"intensity", 2.0 * 683.0}}});
    b.push("nodes", {{"mesh", 0}});
    b.push("nodes", {{"camera", 0},
                     {"translation", {kEye.x, kEye.y, kEye.z}},
                     {"rotation", pitch_rotation(kPitch)}});
    b.push("nodes", {{"translation", {0.0, 1.0, 0.0}},
                     {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
    b.push("scenes", {{"nodes", {0, 1, 2}}});
    b.doc["scene"] = 0;
    return b;
}

Imported import_ok(const std::string& path, const ImportOptions& options = {}) {
    auto imported = import_gltf(path, options);
    INFO((imported ? std::string() : imported.error()));
    REQUIRE(imported);
    return std::move(*imported);
}

// The imported scene, parsed as `render` parses it (its paths relative to the glTF's folder).
Scene scene_of(const std::string& gltf_path, const Imported& imported) {
    auto scene = parse_scene(imported.scene.dump(), gltf_path);
    INFO(imported.scene.dump(2));
    INFO((scene ? std::string() : scene.error()));
    REQUIRE(scene);
    return std::move(*scene);
}

std::string import_error(const std::string& path, const ImportOptions& options = {}) {
    auto imported = import_gltf(path, options);
    if (!imported) return imported.error();
    auto scene = parse_scene(imported->scene.dump(), path);
    return scene ? std::string() : scene.error();
}

image::Image render_image(Scene& scene) {
    scene.film.width = 32;
    scene.film.height = 32;
    scene.film.spp = 16;
    return testing::render_scene_image(scene);
}

bool has_note(const Imported& imported, const std::string& text) {
    return std::count_if(imported.notes.begin(), imported.notes.end(), [&](const std::string& n) {
               return n.find(text) != std::string::npos;
           }) == 1;
}

}  // namespace

TEST_CASE("glTF: a textured floor under a punctual light renders as its native twin",
          "[render][gltf]") {
    GltfBuilder b = textured_scene();
    const std::string gltf = b.write_gltf("twin.gltf");
    const Imported imported = import_ok(gltf);
    Scene from_gltf = scene_of(gltf, imported);

    // the twin: the same floor as an OBJ (v = 1 - t), the texture as a PNG file, the light in
    // W/sr (683 cd per W/sr), a pinhole whose sensor gives the glTF camera's vertical fov, its
    // pinhole at the glTF camera's position
    write_file(
        temp_path("twin-checker.png"),
        png_bytes(testing::png_spec(2, 2, PNG_COLOR_TYPE_RGB, 8,
                                    {230, 40, 40, 30, 30, 200, 30, 200, 30, 220, 220, 220})));
    write_file(temp_path("twin-floor.obj"),
               "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\n"
               "vn 0 1 0\nf 1/1/1 3/3/1 2/2/1\nf 1/1/1 4/4/1 3/3/1\n");
    const double sensor_mm = 2.0 * 50.0 * std::tan(0.5 * kYfov);
    const glm::dvec3 forward = glm::normalize(-kEye);
    const glm::dvec3 position = kEye - 0.05 * forward;
    const std::string native = fmt::format(
        R"({{"camera": {{"type": "pinhole", "focal_length_mm": 50, "sensor_mm": [{0}, {0}],
                         "position": [{1}, {2}, {3}], "look_at": [0, 0, 0]}},
             "film": {{"width": 32, "height": 32, "spp": 16}},
             "materials": {{"checker": {{"type": "principled", "base_color": {{"texture": "twin-checker.png"}},
                                        "metallic": 0, "roughness": 0.6}}}},
             "shapes": [{{"type": "mesh", "file": "twin-floor.obj", "material": "checker"}}],
             "lights": [{{"type": "point", "position": [0, 1, 0], "intensity": 2}}]}})",
        sensor_mm, position.x, position.y, position.z);
    auto twin = parse_scene(native, temp_path("twin.json"));
    INFO((twin ? std::string() : twin.error()));
    REQUIRE(twin);

    const image::Image a = render_image(from_gltf);
    const image::Image b_image = render_image(*twin);
    const glm::dvec3 mean_a = *image::mean(a), mean_b = *image::mean(b_image);
    INFO(imported.scene.dump(2));
    CHECK(mean_a.x > 0.01);  // lit, and the red texel seen
    CHECK(glm::length(mean_a - mean_b) < 0.02 * glm::length(mean_b));
    const double rmse = *image::rmse(a, b_image);
    CHECK(rmse < 0.05 * glm::length(mean_b));
}

TEST_CASE("glTF: the .glb of a scene imports as its .gltf does", "[render][gltf]") {
    GltfBuilder b = textured_scene();
    const std::string gltf = b.write_gltf("same.gltf");
    const std::string glb = temp_path("same.glb");
    write_file(glb, b.glb_bytes());
    Imported from_gltf = import_ok(gltf), from_glb = import_ok(glb);
    // the same scene but for the file names
    std::string text = from_glb.scene.dump();
    for (std::size_t at; (at = text.find("same.glb")) != std::string::npos;)
        text.replace(at, 8, "same.gltf");
    CHECK(json::parse(text) == from_gltf.scene);
    Scene s = scene_of(glb, from_glb);
    CHECK(s.meshes.size() == 1);
    CHECK(s.textures.size() == 1);
}

TEST_CASE("glTF: materials map to principled ones, textures by image and channel",
          "[render][gltf]") {
    GltfBuilder b;
    const std::string png = png_bytes(testing::png_spec(1, 1, PNG_COLOR_TYPE_RGB, 8, {10, 20, 30}));
    b.png_image(png);
    b.push("textures", {{"source", 0}});
    b.push("materials", {{"name", "metal"},
                         {"pbrMetallicRoughness",
                          {{"baseColorFactor", {0.5, 0.25, 1.0, 1.0}},
                           {"metallicFactor", 0.75},
                           {"roughnessFactor", 0.5},
                           {"metallicRoughnessTexture", {{"index", 0}}}}},
                         {"normalTexture", {{"index", 0}}},
                         {"extensions", {{"KHR_materials_ior", {{"ior", 1.33}}}}}});
    b.push("materials",
           {{"emissiveFactor", {1.0, 0.5, 0.0}},
            {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}});
    b.floor_mesh(0);
    b.floor_mesh(1);
    b.floor_mesh(-1);
    b.push("nodes", {{"mesh", 0}});
    b.push("nodes", {{"mesh", 1}, {"translation", {0.0, 1.0, 0.0}}});
    b.push("nodes", {{"mesh", 2}, {"translation", {0.0, 2.0, 0.0}}});
    b.push("scenes", {{"nodes", {0, 1, 2}}});
    const std::string path = b.write_gltf("materials.gltf");
    const Imported imported = import_ok(path);
    const json& m = imported.scene["materials"];
    INFO(m.dump(2));
    const json& metal = m["0 metal"];
    CHECK(metal["type"] == "principled");
    CHECK(metal["base_color"] == json::array({0.5, 0.25, 1.0}));
    CHECK(
        metal["metallic"] ==
        json({{"texture", "materials.gltf"}, {"gltf_image", 0}, {"channel", 2}, {"scale", 0.75}}));
    CHECK(metal["roughness"] ==
          json({{"texture", "materials.gltf"}, {"gltf_image", 0}, {"channel", 1}, {"scale", 0.5}}));
    CHECK(metal["normal_map"] == json({{"texture", "materials.gltf"}, {"gltf_image", 0}}));
    CHECK(metal["ior"] == 1.33);
    const json& glow = m["material 1"];
    CHECK(glow["type"] == "emissive");
    CHECK(glow["radiance"] == json::array({4.0, 2.0, 0.0}));
    CHECK(
        m["default"] ==
        json({{"type", "principled"}, {"base_color", 1.0}, {"metallic", 1.0}, {"roughness", 1.0}}));
    CHECK(imported.scene["shapes"][2]["material"] == "default");

    Scene s = scene_of(path, imported);
    // one image, decoded linear (metallic, roughness, normal map): one texture
    CHECK(s.textures.size() == 1);
    REQUIRE(s.textures[0]->channels == 3);
    CHECK(s.textures[0]->texels[0] == Approx(10.0 / 255.0));
}

TEST_CASE("glTF: punctual lights convert at 683 lm/W; nodes' transforms compose",
          "[render][gltf]") {
    GltfBuilder b;
    b.doc["extensions"]["KHR_lights_punctual"]["lights"] =
        json::array({{{"type", "point"}, {"intensity", 683.0}, {"color", {1.0, 0.5, 0.25}}},
                     {{"type", "spot"},
                      {"intensity", 1366.0},
                      {"spot", {{"innerConeAngle", 0.25}, {"outerConeAngle", 0.5}}}},
                     {{"type", "directional"}, {"intensity", 6830.0}}});
    const auto light = [](int i) { return json{{"KHR_lights_punctual", {{"light", i}}}}; };
    // a parent 2x scaled and moved up 1; its children: the point at +x 1 (so x 2 in the scene),
    // the spot turned to look down (-z to -y), the directional light unturned (toward +z)
    b.push("nodes",
           {{"translation", {0.0, 1.0, 0.0}}, {"scale", {2.0, 2.0, 2.0}}, {"children", {1, 2, 3}}});
    b.push("nodes", {{"translation", {1.0, 0.0, 0.0}}, {"extensions", light(0)}});
    b.push("nodes", {{"rotation", pitch_rotation(std::numbers::pi / 2)}, {"extensions", light(1)}});
    b.push("nodes", {{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}},
                     {"extensions", light(2)}});
    b.push("scenes", {{"nodes", {0}}});
    const Imported imported = import_ok(b.write_gltf("lights.gltf"));
    const json& l = imported.scene["lights"];
    INFO(l.dump(2));
    REQUIRE(l.size() == 3);
    CHECK(l[0]["type"] == "point");
    CHECK(l[0]["position"] == json::array({2.0, 1.0, 0.0}));
    CHECK(l[0]["intensity"] == json::array({1.0, 0.5, 0.25}));
    CHECK(l[1]["type"] == "spot");
    CHECK(l[1]["direction"][1].get<double>() == Approx(-1.0));
    CHECK(l[1]["cone_deg"].get<double>() == Approx(0.5 * 180.0 / std::numbers::pi));
    CHECK(l[1]["cone_delta_deg"].get<double>() == Approx(0.25 * 180.0 / std::numbers::pi));
    CHECK(l[1]["intensity"] == json::array({2.0, 2.0, 2.0}));
    CHECK(l[2]["type"] == "distant");
    CHECK(l[2]["direction"] == json::array({0.0, 0.0, 1.0}));
    CHECK(l[2]["irradiance"] == json::array({10.0, 10.0, 10.0}));
    CHECK(has_note(imported, "/extensions/KHR_lights_punctual/lights/1/spot"));
}

TEST_CASE("glTF: a primitive instanced by several nodes loads once; transforms are row-major",
          "[render][gltf]") {
    GltfBuilder b;
    b.floor_mesh(-1);
    b.push("nodes", {{"mesh", 0}});
    b.push("nodes", {{"mesh", 0}, {"translation", {0.0, 0.0, -3.0}}});
    b.push("nodes", {{"mesh", 0}, {"translation", {3.0, 0.0, 0.0}}, {"children", {3}}});
    b.push("nodes", {{"mesh", 0}, {"scale", {1.0, 2.0, 1.0}}});
    b.push("scenes", {{"nodes", {0, 1, 2}}});
    const std::string path = b.write_gltf("instances.gltf", true);
    const Imported imported = import_ok(path);
    const json& shapes = imported.scene["shapes"];
    REQUIRE(shapes.size() == 4);
    CHECK_FALSE(shapes[0].contains("transform"));
    CHECK(shapes[1]["transform"]["matrix"] ==
          json::array({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -3, 0, 0, 0, 1}));
    // a child: the parent's translation, then its own scale
    CHECK(shapes[3]["transform"]["matrix"] ==
          json::array({1, 0, 0, 3, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}));
    CHECK(shapes[3]["gltf_mesh"] == 0);
    CHECK(shapes[3]["gltf_primitive"] == 0);
    Scene s = scene_of(path, imported);
    CHECK(s.shapes.size() == 4);
    REQUIRE(s.meshes.size() == 1);
    CHECK(s.meshes[0].triangles.size() == 2);
    CHECK(s.meshes[0].uvs[0] == glm::vec2(0.0f, 1.0f));  // glTF's t = 0 is the image's top
}

TEST_CASE("glTF: without normals a primitive is flat-shaded; strips and fans are triangles",
          "[render][gltf]") {
    GltfBuilder b;
    const int position = b.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, 3);
    b.push("meshes", {{"primitives",
                       {{{"attributes", {{"POSITION", position}}}, {"mode", 5}},
                        {{"attributes", {{"POSITION", position}}}, {"mode", 6}},
                        {{"attributes", {{"POSITION", position}}}, {"mode", 1}}}}});
    b.push("nodes", {{"mesh", 0}});
    b.push("scenes", {{"nodes", {0}}});
    const std::string path = b.write_gltf("modes.gltf");
    const Imported imported = import_ok(path);
    CHECK(imported.scene["shapes"].size() == 2);
    CHECK(has_note(imported, "/meshes/0/primitives/2/mode: LINES primitives are not rendered"));
    Scene s = scene_of(path, imported);
    REQUIRE(s.meshes.size() == 2);
    for (const TriangleMesh& m : s.meshes) {
        CHECK(m.triangles.size() == 2);
        CHECK(m.positions.size() == 6);  // flat: three vertices per triangle
        for (const glm::vec3& n : m.normals) CHECK(std::abs(n.z) == Approx(1.0f));
    }
}

TEST_CASE("glTF: the camera's field of view sizes the sensor; a sidecar merges over the import",
          "[render][gltf]") {
    GltfBuilder b = textured_scene();
    const std::string path = b.write_gltf("camera.gltf");
    {
        const Imported imported = import_ok(path);
        const json& c = imported.scene["camera"];
        CHECK(c["type"] == "pinhole");
        CHECK(c["sensor_mm"][1].get<double>() == Approx(100.0 * std::tan(0.5 * kYfov)));
        CHECK(c["sensor_mm"][0] == c["sensor_mm"][1]);
        CHECK(imported.scene["film"] == json({{"width", 480}, {"height", 480}}));
    }
    // the sidecar: a thin lens of 35 mm focused at 3 m, a wider film, one more light
    write_file(temp_path("camera.lensbake.json"),
               R"({"camera": {"type": "thinlens", "focal_length_mm": 35, "fstop": 4,
                              "focus_m": 3},
                   "film": {"width": 64, "height": 32, "spp": 4},
                   "lights": [{"type": "environment", "radiance": 0.1}]})");
    const Imported imported = import_ok(path);
    fs::remove(temp_path("camera.lensbake.json"));
    const json& c = imported.scene["camera"];
    INFO(imported.scene.dump(2));
    CHECK(c["type"] == "thinlens");
    // the thin lens's magnification at 3 m: s_i / s_o with s_o + s_i = 3000, 1/s_o + 1/s_i = 1/35
    const double s_i = 0.5 * (3000.0 - std::sqrt(3000.0 * 3000.0 - 4.0 * 35.0 * 3000.0));
    const double m = s_i / (3000.0 - s_i);
    CHECK(c["sensor_mm"][1].get<double>() == Approx(2.0 * m * 3000.0 * std::tan(0.5 * kYfov)));
    CHECK(c["sensor_mm"][0].get<double>() == Approx(2.0 * c["sensor_mm"][1].get<double>()));
    CHECK(imported.scene["film"]["spp"] == 4);
    CHECK(imported.scene["lights"].size() == 2);
    CHECK(has_note(imported, "/cameras/0/perspective/aspectRatio"));
    scene_of(path, imported);
}

TEST_CASE(
    "glTF: a realistic lens from the command line frames the focus plane as the glTF "
    "camera does",
    "[render][gltf]") {
    GltfBuilder b = textured_scene();
    const std::string path = b.write_gltf("lens.gltf");
    ImportOptions options;
    options.lens = fs::absolute("lenses/double-gauss-100mm.lens").string();  // ctest: the root
    REQUIRE(fs::exists(options.lens));
    const Imported imported = import_ok(path, options);
    const json& c = imported.scene["camera"];
    CHECK(c["type"] == "realistic");
    const double h = c["sensor_mm"][1].get<double>();
    // a 100 mm lens at 2 m: about 1/19 of the 2 m-away plane's height 2 * 2000 tan(0.4)
    CHECK(h == Approx(2.0 * 2000.0 * std::tan(0.4) / 19.0).epsilon(0.1));
    scene_of(path, imported);
}

TEST_CASE("glTF: bad files are errors naming the file and the JSON pointer", "[render][gltf]") {
    struct Case {
        const char* name;
        void (*edit)(GltfBuilder&);
        const char* expected;
    };
    const Case cases[] = {
        {"a count of the wrong type", [](GltfBuilder& b) { b.doc["accessors"][0]["count"] = "4"; },
         "/accessors/0/count: expected an integer >= 0, got \"4\""},
        {"a missing componentType",
         [](GltfBuilder& b) { b.doc["accessors"][0].erase("componentType"); },
         "/accessors/0/componentType: missing"},
        {"positions of another component type",
         [](GltfBuilder& b) { b.doc["accessors"][0]["componentType"] = 5123; },
         "/accessors/0/componentType: POSITION cannot be UNSIGNED_SHORT"},
        {"positions of another type",
         [](GltfBuilder& b) { b.doc["accessors"][0]["type"] = "VEC2"; },
         "/accessors/0/type: POSITION needs 3 components"},
        {"an accessor beyond its bufferView",
         [](GltfBuilder& b) { b.doc["accessors"][0]["count"] = 5; },
         "/accessors/0/count: 5 elements"},
        {"an absurd count",
         [](GltfBuilder& b) { b.doc["accessors"][0]["count"] = 4000000000000000ull; },
         "/accessors/0/count: 4000000000000000 elements"},
        {"an accessor that does not exist",
         [](GltfBuilder& b) { b.doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 99; },
         "/meshes/0/primitives/0/attributes/NORMAL: accessor 99 does not exist"},
        {"an accessor without a bufferView (zeros)",
         [](GltfBuilder& b) { b.doc["accessors"][0].erase("bufferView"); },
         "/accessors/0/bufferView: missing: an accessor of zeros"},
        {"a bufferView beyond its buffer",
         [](GltfBuilder& b) { b.doc["bufferViews"][0]["byteLength"] = 100000; },
         "/bufferViews/0/byteLength"},
        {"a stride below the element",
         [](GltfBuilder& b) { b.doc["bufferViews"][0]["byteStride"] = 4; },
         "/bufferViews/0/byteStride: 4 bytes"},
        {"a sparse accessor",
         [](GltfBuilder& b) {
             b.doc["accessors"][0]["sparse"] = {
                 {"count", 1},
                 {"indices", {{"bufferView", 3}, {"componentType", 5123}}},
                 {"values", {{"bufferView", 0}}}};
         },
         "/accessors/0/sparse: sparse accessors are not supported"},
        {"indices beyond the vertices",
         [](GltfBuilder& b) {
             b.bin[b.doc["bufferViews"][3]["byteOffset"].get<std::size_t>()] = 9;
         },
         "/accessors/3: an index is 9, beyond the 4 vertices"},
        {"a node cycle",
         [](GltfBuilder& b) {
             b.doc["nodes"][0]["children"] = {1};
             b.push("nodes", {{"children", {0}}});
         },
         "/nodes/1/children/0: node 0 is reached twice"},
        {"a node with two parents",
         [](GltfBuilder& b) {
             b.push("nodes", {{"children", {0}}});
             b.doc["scenes"][0]["nodes"] = {0, 1};
         },
         "/nodes/1/children/0: node 0 is reached twice"},
        {"a scene naming no node", [](GltfBuilder& b) { b.doc["scenes"][0]["nodes"] = {7}; },
         "/scenes/0/nodes/0: node 7 does not exist"},
        {"a node's mesh that does not exist", [](GltfBuilder& b) { b.doc["nodes"][0]["mesh"] = 3; },
         "/nodes/0/mesh: mesh 3 does not exist"},
        {"a required extension",
         [](GltfBuilder& b) { b.doc["extensionsRequired"] = {"KHR_draco_mesh_compression"}; },
         "/extensionsRequired/0: the file requires KHR_draco_mesh_compression"},
        {"glTF 1.0", [](GltfBuilder& b) { b.doc["asset"]["version"] = "1.0"; },
         "/asset/version: glTF 1.0 is not supported"},
        {"a missing image file",
         [](GltfBuilder& b) {
             b.push("images", {{"uri", "no-such-image.png"}});
             b.push("textures", {{"source", 0}});
             b.push("materials",
                    {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
             b.doc["meshes"][0]["primitives"][0]["material"] = 0;
         },
         "/images/0/uri: cannot read \"no-such-image.png\""},
        {"an image that is no PNG or JPEG",
         [](GltfBuilder& b) {
             b.png_image("GIF89a not really");
             b.push("textures", {{"source", 0}});
             b.push("materials", {{"normalTexture", {{"index", 0}}}});
             b.doc["meshes"][0]["primitives"][0]["material"] = 0;
         },
         "/images/0: not a PNG or JPEG image"},
        {"a PNG chunk longer than the image (stb_image would allocate it)",
         [](GltfBuilder& b) {
             std::string png = png_bytes(testing::png_spec(1, 1, PNG_COLOR_TYPE_RGB, 8, {1, 2, 3}));
             png.resize(41);              // the signature, IHDR and the start of IDAT's header
             png[33] = png[34] = '\x7f';  // IDAT's length: about 2 GB
             b.png_image(png);
             b.push("textures", {{"source", 0}});
             b.push("materials", {{"normalTexture", {{"index", 0}}}});
             b.doc["meshes"][0]["primitives"][0]["material"] = 0;
         },
         "/images/0: a truncated or corrupt PNG"},
        {"a yfov of pi",
         [](GltfBuilder& b) {
             b.push("cameras", {{"type", "perspective"},
                                {"perspective", {{"yfov", std::numbers::pi}, {"znear", 0.1}}}});
             b.doc["nodes"][0]["camera"] = 0;
         },
         "/cameras/0/perspective/yfov"},
    };
    for (const Case& c : cases) {
        INFO(c.name);
        GltfBuilder b;
        b.floor_mesh(-1);
        b.push("nodes", {{"mesh", 0}});
        b.push("scenes", {{"nodes", {0}}});
        c.edit(b);
        const std::string path = b.write_gltf(fmt::format("bad-{}.gltf", &c - cases));
        const std::string error = import_error(path);
        CHECK_THAT(error, Contains(fs::path(path).filename().string()) && Contains(c.expected));
    }
}

TEST_CASE("glTF: truncated and corrupt files are errors, never crashes", "[render][gltf]") {
    GltfBuilder b = textured_scene();
    const std::string glb = b.glb_bytes();
    const std::string gltf_text = [&] {
        const std::string p = b.write_gltf("whole.gltf");
        const std::vector<std::uint8_t> bytes = testing::read_bytes(p);
        return std::string(bytes.begin(), bytes.end());
    }();
    // every prefix length a few ways through the file, both formats
    for (const std::size_t cut : {std::size_t{0}, std::size_t{3}, std::size_t{11}, std::size_t{19},
                                  std::size_t{40}, glb.size() / 2, glb.size() - 1}) {
        const std::string p = temp_path("cut.glb");
        write_file(p, glb.substr(0, cut));
        CHECK_THAT(import_error(p), Contains("cut.glb"));
    }
    for (const std::size_t cut : {std::size_t{1}, gltf_text.size() / 3, gltf_text.size() - 1}) {
        const std::string p = temp_path("cut.gltf");
        write_file(p, gltf_text.substr(0, cut));
        CHECK_THAT(import_error(p), Contains("cut.gltf"));
    }
    // a JSON chunk longer than the file
    std::string wrap = glb;
    wrap[12] = wrap[13] = wrap[14] = wrap[15] = '\xff';
    write_file(temp_path("wrap.glb"), wrap);
    CHECK_THAT(import_error(temp_path("wrap.glb")), Contains("the JSON chunk's length 4294967295"));
    // extras nested 100000 deep (tinygltf would read them recursively)
    write_file(temp_path("deep.gltf"), R"({"asset": {"version": "2.0"}, "extras": )" +
                                           std::string(100000, '[') + std::string(100000, ']') +
                                           "}");
    CHECK_THAT(import_error(temp_path("deep.gltf")),
               Contains("deep.gltf: /: arrays and objects nested more than 64 deep"));
    // data URIs: not base64, or not byteLength bytes
    for (const auto& [edit, expected] :
         {std::pair{"QUJD*", "/buffers/0/uri: the data URI is not valid base64"},
          std::pair{"QUJD", "/buffers/0/uri: the data URI holds 3 bytes, byteLength says"}}) {
        json d = json::parse(gltf_text);
        d["buffers"][0]["uri"] = std::string("data:application/octet-stream;base64,") + edit;
        write_file(temp_path("uri.gltf"), d.dump());
        CHECK_THAT(import_error(temp_path("uri.gltf")), Contains("uri.gltf") && Contains(expected));
    }
    // a missing .bin
    GltfBuilder floor;
    floor.floor_mesh(-1);
    floor.push("nodes", {{"mesh", 0}});
    floor.push("scenes", {{"nodes", {0}}});
    const std::string with_bin = floor.write_gltf("lost.gltf", true);
    fs::remove(temp_path("lost.gltf.bin"));
    CHECK_THAT(import_error(with_bin), Contains("lost.gltf") && Contains("lost.gltf.bin"));
}

TEST_CASE("glTF: unsupported extensions are noted once; strict makes notes errors",
          "[render][gltf]") {
    GltfBuilder b;
    b.floor_mesh(0);
    b.floor_mesh(1);
    b.push("materials", {{"extensions", {{"KHR_materials_clearcoat", json::object()}}}});
    b.push("materials",
           {{"extensions", {{"KHR_materials_clearcoat", json::object()}}}, {"alphaMode", "BLEND"}});
    b.doc["extensionsUsed"] = {"KHR_materials_clearcoat"};
    b.push("nodes", {{"mesh", 0}});
    b.push("nodes", {{"mesh", 1}});
    b.push("scenes", {{"nodes", {0, 1}}});
    const std::string path = b.write_gltf("notes.gltf");
    const Imported imported = import_ok(path);
    INFO(fmt::format("{}", fmt::join(imported.notes, "\n")));
    CHECK(std::count_if(imported.notes.begin(), imported.notes.end(), [](const std::string& n) {
              return n.find("KHR_materials_clearcoat") != std::string::npos;
          }) == 1);
    CHECK(has_note(imported,
                   "notes.gltf: /extensionsUsed/0: KHR_materials_clearcoat is not "
                   "supported"));
    CHECK(has_note(imported, "/materials/1/alphaMode: alphaMode BLEND"));
    scene_of(path, imported);
    ImportOptions strict;
    strict.strict = true;
    CHECK_THAT(
        import_error(path, strict),
        Contains("notes.gltf: /extensionsUsed/0: KHR_materials_clearcoat is not supported") &&
            Contains("(strict import)"));
}

TEST_CASE("glTF: render SCENE.glb imports and renders it, the notes on stderr", "[render][gltf]") {
    GltfBuilder b = textured_scene();
    b.doc["extensionsUsed"].push_back("KHR_texture_transform");
    const std::string glb = temp_path("cli.glb");
    write_file(glb, b.glb_bytes());
    const std::string out = temp_path("cli.png");
    const auto r = testing::run_command(
        fmt::format("{}/render {} --width 16 --height 16 --spp 1 --threads 1 --out {}",
                    LENSBAKE_BIN_DIR, glb, out));
    INFO(r.output);
    CHECK(r.exit_code == 0);
    CHECK_THAT(r.output, Contains("render: note: ") &&
                             Contains("cli.glb: /extensionsUsed/1: KHR_texture_transform"));
    CHECK(fs::exists(out));
    const auto bad = testing::run_command(
        fmt::format("{}/render {} --out {}", LENSBAKE_BIN_DIR, temp_path("no-such.gltf"), out));
    CHECK(bad.exit_code == 1);
    CHECK_THAT(bad.output, Contains("no-such.gltf"));
}
