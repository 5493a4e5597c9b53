#include "render/scene/scene_file.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <tuple>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "common/config/printable.h"
#include "common/config/scene_limits.h"
#include "render/import/gltf.h"
#include "render/import/import.h"
#include "render/scene/ply.h"
#include "render/texture/environment_map.h"
#include "render/texture/image_texture.h"
#include "render/texture/texture_cache.h"
#include "render/volume/grid.h"

namespace lensbake::render {

namespace {

using config::JsonFields;
using json = nlohmann::json;

// The bounds of docs/scene-format.md, "Limits" (common/config/scene_limits.h).
using config::kMaxCoordinate_m;
using config::kMaxEmission;
constexpr config::Range kLength_m{config::kMinLength_m, config::kMaxLength_m, false, "m"};
constexpr config::Range kScale{config::kMinLength_m, config::kMaxLength_m, false, ""};
// A dielectric's index (inside; outside is 1): diamond is 2.42, no optical glass reaches 4.
constexpr config::Range kIndexOfRefraction{1.0, 4.0, true, ""};
// A conductor's complex index: measured metals' eta and k in the visible stay below 10.
constexpr double kMaxConductorIndex = 20.0;

glm::vec3 to_float(const glm::dvec3& v) {
    return glm::vec3(v);
}

struct Reader {
    Scene scene;
    std::string dir;                          // the scene file's folder
    std::map<std::string, int> mesh_of_file;  // resolved path -> Scene::meshes index
    TextureCache texture_cache;               // each (file, decoding) read once
    GltfFiles gltf_files;                     // each glTF file parsed once
    // (glTF file's key, mesh, primitive) -> Scene::meshes index
    std::map<std::tuple<std::string, int, int>, int> mesh_of_gltf_primitive;
    std::string error;

    // The Scene::textures index of an image file (read on its first use).
    int texture_index(JsonFields& f, std::string_view key, const std::string& path,
                      TextureDecoding decoding) {
        auto loaded = texture_cache.load(path, decoding);
        if (!loaded) {
            f.fail(key, loaded.error());
            return -1;
        }
        return scene_texture(*loaded);
    }

    // The Scene::textures index of a loaded texture (added on its first use).
    int scene_texture(const std::shared_ptr<const ImageTexture>& texture) {
        for (std::size_t i = 0; i < scene.textures.size(); ++i)
            if (scene.textures[i] == texture) return static_cast<int>(i);
        scene.textures.push_back(texture);
        return static_cast<int>(scene.textures.size()) - 1;
    }

    // The texture of {"texture": FILE, ...}: the image file, or with "gltf_image": I the glTF
    // file's images[I] (render/import/gltf.h).
    int texture_file(JsonFields& t, const std::string& file, TextureDecoding decoding) {
        if (!t.has("gltf_image")) return texture_index(t, "texture", file, decoding);
        const int image = t.integer("gltf_image", 0, 0, std::numeric_limits<int>::max());
        if (!t.ok()) return -1;
        auto gltf = gltf_files.load(file);
        if (!gltf) {
            t.fail("texture", gltf.error());
            return -1;
        }
        auto loaded = texture_cache.load_embedded(
            file, image, decoding, [&] { return load_gltf_image(**gltf, image, decoding); });
        if (!loaded) {
            t.fail("gltf_image", loaded.error());
            return -1;
        }
        return scene_texture(*loaded);
    }

    // {"texture": FILE, "decoding": ..., "channel": C, "scale": ...}: the map's index, its
    // channel and its scale (what the texels are multiplied by) read from an object at `key`.
    struct TextureRef {
        int map = -1;
        int channel = 0;
        glm::dvec3 scale{1.0};
    };
    TextureRef texture_ref(JsonFields& f, std::string_view key, TextureDecoding decoding,
                           bool colour) {
        TextureRef ref;
        JsonFields t = f.object(key);
        if (!f.ok() || !t.valid()) return ref;
        const std::string file = t.required_file("texture", dir);
        if (const auto d = t.choice("decoding", kTextureDecodingNames, decoding)) decoding = *d;
        if (colour) {
            ref.scale = t.color("scale", glm::dvec3(1.0), 1.0);
        } else {
            ref.scale = glm::dvec3(t.fraction("scale", 1.0));
            ref.channel = t.integer("channel", 0, 0, 2);
        }
        if (t.ok()) ref.map = texture_file(t, file, decoding);
        if (!set_error(t.finish())) ref.map = -1;
        return ref;
    }

    bool is_object(JsonFields& f, std::string_view key) {
        const json* v = f.has(key) ? f.get(key) : nullptr;
        return v && v->is_object();
    }

    // A colour in [0, 1], or an image texture ({"texture": ...}, sRGB unless told) whose texels
    // are multiplied by its "scale".
    glm::vec3 color_or_texture(JsonFields& f, std::string_view key, glm::dvec3 fallback, int& map) {
        if (!is_object(f, key)) return to_float(f.color(key, fallback, 1.0));
        const TextureRef ref = texture_ref(f, key, TextureDecoding::srgb, true);
        map = ref.map;
        return to_float(ref.scale);
    }

    // A fraction in [0, 1], or one channel of an image texture (linear unless told).
    float fraction_or_texture(JsonFields& f, std::string_view key, double fallback, int& map,
                              int& channel) {
        if (!is_object(f, key)) return static_cast<float>(f.fraction(key, fallback));
        const TextureRef ref = texture_ref(f, key, TextureDecoding::linear, false);
        map = ref.map;
        channel = ref.channel;
        return static_cast<float>(ref.scale.x);
    }

    // "normal_map": FILE or {"texture": FILE}: a tangent-space normal map (linear).
    void normal_map(JsonFields& f, Material& m) {
        if (!f.has("normal_map")) return;
        if (is_object(f, "normal_map")) {
            JsonFields t = f.object("normal_map");
            const std::string file = t.required_file("texture", dir);
            if (t.ok()) m.normal_map = texture_file(t, file, TextureDecoding::linear);
            set_error(t.finish());
            return;
        }
        const std::string file = f.required_file("normal_map", dir);
        if (f.ok()) m.normal_map = texture_index(f, "normal_map", file, TextureDecoding::linear);
    }

    bool set_error(const tl::expected<void, std::string>& r) {
        if (!r && error.empty()) error = r.error();
        return r.has_value();
    }

    void read_materials(JsonFields& top) {
        const json* block = top.get("materials");
        if (!block) return;
        if (!block->is_object()) {
            top.fail("materials", fmt::format("expected an object of named materials, got {}",
                                              config::describe_json(*block)));
            return;
        }
        for (const auto& [name, value] : block->items()) {
            JsonFields f(value, scene.file, fmt::format("materials.{}", config::printable(name)));
            Material m;
            m.name = name;
            if (const auto kind = f.choice("type", kMaterialKindNames, std::nullopt))
                m.kind = *kind;
            switch (m.kind) {
                case MaterialKind::diffuse:
                    m.albedo = color_or_texture(f, "albedo", glm::dvec3(0.8), m.albedo_map);
                    break;
                case MaterialKind::mirror:
                    m.tint = to_float(f.color("tint", glm::dvec3(1.0), 1.0));
                    m.albedo = color_or_texture(f, "albedo", glm::dvec3(0.0), m.albedo_map);
                    break;
                case MaterialKind::glossy:
                    m.tint = to_float(f.color("tint", glm::dvec3(1.0), 1.0));
                    m.albedo = color_or_texture(f, "albedo", glm::dvec3(0.0), m.albedo_map);
                    if (is_object(f, "roughness")) {
                        m.roughness = fraction_or_texture(f, "roughness", 1.0, m.roughness_map,
                                                          m.roughness_channel);
                    } else if (const json* r = f.get("roughness")) {
                        if (r->is_number() && r->get<double>() > 0.0 && r->get<double>() <= 1.0)
                            m.roughness = r->get<float>();
                        else
                            f.fail("roughness", fmt::format("expected a number in (0, 1] (a mirror "
                                                            "for 0), got {}",
                                                            config::describe_json(*r)));
                    } else {
                        m.roughness = 0.2f;
                    }
                    break;
                case MaterialKind::emissive:
                    m.radiance = to_float(f.required_color("radiance", kMaxEmission));
                    m.albedo = color_or_texture(f, "albedo", glm::dvec3(0.0), m.albedo_map);
                    break;
                case MaterialKind::dielectric:
                    m.ior = static_cast<float>(f.number_in("ior", 1.5, kIndexOfRefraction));
                    m.tint = to_float(f.color("tint", glm::dvec3(1.0), 1.0));
                    m.roughness = static_cast<float>(f.fraction("roughness", 0.0));
                    break;
                case MaterialKind::conductor:
                    read_conductor(f, m);
                    break;
                case MaterialKind::principled:
                    m.albedo = color_or_texture(f, "base_color", glm::dvec3(0.8), m.albedo_map);
                    m.metallic =
                        fraction_or_texture(f, "metallic", 0.0, m.metallic_map, m.metallic_channel);
                    m.roughness = fraction_or_texture(f, "roughness", 0.5, m.roughness_map,
                                                      m.roughness_channel);
                    m.ior = static_cast<float>(f.number_in("ior", 1.5, kIndexOfRefraction));
                    break;
            }
            if (m.kind != MaterialKind::emissive) normal_map(f, m);
            if (m.specular() && f.ok()) {
                const glm::vec3 sum = m.albedo + m.tint;
                if (sum.x > 1.0f || sum.y > 1.0f || sum.z > 1.0f)
                    f.fail("tint",
                           "albedo + tint must not exceed 1 in any channel (the surface "
                           "would reflect more light than it receives)");
            }
            if (!set_error(f.finish())) return;
            scene.materials.push_back(m);
        }
    }

    // A metal: measured (eta and k per channel) or an artist's colour, smooth or rough.
    void read_conductor(JsonFields& f, Material& m) {
        const bool measured = f.has("eta") || f.has("k");
        if (f.has("color") && measured) {
            f.fail("color",
                   "give either color (an artist's reflectance at normal incidence) or "
                   "eta and k (a measured complex index), not both");
            return;
        }
        if (measured) {
            m.eta = to_float(f.required_color("eta", kMaxConductorIndex));
            m.k = to_float(f.required_color("k", kMaxConductorIndex));
            for (int c = 0; c < 3 && f.ok(); ++c)
                if (!(m.eta[c] > 0.0f)) f.fail("eta", "every channel of eta must be positive");
        } else {
            m.tint = to_float(f.required_color("color", 1.0));
            m.conductor_schlick = true;
        }
        m.roughness =
            fraction_or_texture(f, "roughness", 0.0, m.roughness_map, m.roughness_channel);
    }

    int material(JsonFields& f) {
        const std::string name = f.required_string("material");
        if (!f.ok()) return 0;
        for (size_t i = 0; i < scene.materials.size(); ++i)
            if (scene.materials[i].name == name) return static_cast<int>(i);
        std::string names;
        for (const Material& m : scene.materials)
            names += (names.empty() ? "" : ", ") + config::printable(m.name);
        f.fail("material",
               fmt::format("unknown material \"{}\" (materials: {})", config::printable(name),
                           names.empty() ? "none defined" : names));
        return 0;
    }

    // corner + edges of a parallelogram; the edges must span an area
    void parallelogram(JsonFields& f, glm::dvec3& corner, glm::dvec3& edge_u, glm::dvec3& edge_v) {
        corner = f.required_vec3_within("corner", kMaxCoordinate_m, "m");
        edge_u = f.required_vec3_within("edge_u", config::kMaxLength_m, "m");
        edge_v = f.required_vec3_within("edge_v", config::kMaxLength_m, "m");
        for (const auto& [key, edge] : {std::pair{"edge_u", edge_u}, {"edge_v", edge_v}})
            if (f.ok() && !(glm::length(edge) >= config::kMinLength_m))
                f.fail(key, fmt::format("an edge must be at least {} m long",
                                        config::number_text(config::kMinLength_m)));
        const double area = glm::length(glm::cross(edge_u, edge_v));
        if (f.ok() && !(area > 1e-9 * glm::length(edge_u) * glm::length(edge_v) && area > 0.0))
            f.fail("edge_v", "edge_u and edge_v must not be zero or parallel");
    }

    // "matrix": 16 numbers, row by row, an affine map (its last row 0 0 0 1) that is not
    // singular; as glm keeps columns, m[c][r] is element (r, c).
    glm::dmat4 matrix(JsonFields& f) {
        for (const char* key : {"translate", "rotate_deg", "scale"})
            if (f.has(key)) {
                f.fail(key, "not together with \"matrix\" (the matrix is the whole transform)");
                return glm::dmat4(1.0);
            }
        const json& v = *f.get("matrix");
        const bool numbers =
            v.is_array() && v.size() == 16 && std::all_of(v.begin(), v.end(), [](const json& x) {
                return x.is_number() && std::isfinite(x.get<double>()) &&
                       std::abs(x.get<double>()) <= kMaxCoordinate_m;
            });
        if (!numbers) {
            f.fail("matrix",
                   fmt::format("expected 16 finite numbers (a 4 x 4 matrix, row by row), "
                               "each of magnitude at most {}, got {}",
                               config::number_text(kMaxCoordinate_m), config::describe_json(v)));
            return glm::dmat4(1.0);
        }
        glm::dmat4 m(1.0);
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c)
                m[c][r] = v[static_cast<std::size_t>(4 * r + c)].get<double>();
        if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0) {
            f.fail("matrix", "its last row must be 0 0 0 1 (an affine transform: no projection)");
            return glm::dmat4(1.0);
        }
        const glm::dmat3 linear(m);
        const double columns =
            glm::length(linear[0]) * glm::length(linear[1]) * glm::length(linear[2]);
        if (!(std::abs(glm::determinant(linear)) > 1e-9 * columns && columns > 0.0)) {
            f.fail("matrix", "it is singular (it flattens space: a zero scale or parallel axes)");
            return glm::dmat4(1.0);
        }
        return m;
    }

    glm::dmat4 transform(JsonFields& parent) {
        JsonFields f = parent.object("transform");
        if (!f.valid()) return glm::dmat4(1.0);
        if (f.has("matrix")) {
            const glm::dmat4 m = matrix(f);
            set_error(f.finish());
            return m;
        }
        const glm::dvec3 translate =
            f.vec3_within("translate", glm::dvec3(0.0), kMaxCoordinate_m, "m");
        const glm::dvec3 rotate_deg = f.vec3("rotate_deg", glm::dvec3(0.0));
        glm::dvec3 scale(1.0);
        if (const json* s = f.get("scale")) {
            const auto positive = [](const json& v) {
                return v.is_number() && kScale.contains(v.get<double>());
            };
            if (positive(*s))
                scale = glm::dvec3(s->get<double>());
            else if (s->is_array() && s->size() == 3 && positive((*s)[0]) && positive((*s)[1]) &&
                     positive((*s)[2]))
                scale =
                    glm::dvec3((*s)[0].get<double>(), (*s)[1].get<double>(), (*s)[2].get<double>());
            else
                f.fail("scale", fmt::format("expected a number or 3 numbers in {}, got {}",
                                            config::range_text(kScale), config::describe_json(*s)));
        }
        set_error(f.finish());
        // translate * Rz * Ry * Rx * scale: rotate about x first, then y, then z
        glm::dmat4 m = glm::translate(glm::dmat4(1.0), translate);
        m = glm::rotate(m, glm::radians(rotate_deg.z), glm::dvec3(0, 0, 1));
        m = glm::rotate(m, glm::radians(rotate_deg.y), glm::dvec3(0, 1, 0));
        m = glm::rotate(m, glm::radians(rotate_deg.x), glm::dvec3(1, 0, 0));
        return glm::scale(m, scale);
    }

    // A mesh's vertices, transformed, within kMaxCoordinate_m (its box's corners are).
    void check_mesh_bounds(JsonFields& f, const MeshShape& m) {
        if (!f.ok() || !error.empty()) return;
        const std::vector<glm::vec3>& positions = scene.meshes[m.mesh].positions;
        if (positions.empty()) return;
        glm::dvec3 lo(positions[0]), hi(positions[0]);
        for (const glm::vec3& p : positions)
            lo = glm::min(lo, glm::dvec3(p)), hi = glm::max(hi, glm::dvec3(p));
        for (int corner = 0; corner < 8; ++corner) {
            const glm::dvec3 p(corner & 1 ? hi.x : lo.x, corner & 2 ? hi.y : lo.y,
                               corner & 4 ? hi.z : lo.z);
            const glm::dvec3 q(m.scene_from_mesh * glm::dvec4(p, 1.0));
            if (!(glm::all(glm::lessThanEqual(glm::abs(q), glm::dvec3(kMaxCoordinate_m))))) {
                f.fail(
                    f.has("transform") ? "transform"
                    : f.has("mesh")    ? "mesh"
                                       : "file",
                    fmt::format("the mesh reaches [{}, {}, {}] m in the scene: beyond |x|, "
                                "|y|, |z| <= {} m",
                                config::number_text(q.x), config::number_text(q.y),
                                config::number_text(q.z), config::number_text(kMaxCoordinate_m)));
                return;
            }
        }
    }

    // A flat array at `key` of whole numbers (`integers`) or finite floats, `width` to an
    // element; empty and a problem on `f` when it is not one.
    template <typename T>
    std::vector<T> flat_array(JsonFields& f, std::string_view key, std::size_t width,
                              bool required) {
        std::vector<T> out;
        const json* v = f.get(key);
        if (!v) {
            if (required) f.fail(key, "missing (a flat array of numbers)");
            return out;
        }
        const auto what = std::is_integral_v<T> ? "whole numbers from 0" : "finite numbers";
        if (!v->is_array() || v->size() % width != 0 || v->empty()) {
            f.fail(key,
                   fmt::format("expected a flat array of {}, {} per vertex or triangle, got {}",
                               what, width, config::describe_json(*v)));
            return out;
        }
        out.reserve(v->size());
        for (std::size_t i = 0; i < v->size(); ++i) {
            const json& x = (*v)[i];
            const bool good = std::is_integral_v<T>
                                  ? x.is_number_integer() && x.get<std::int64_t>() >= 0 &&
                                        x.get<std::uint64_t>() <= std::numeric_limits<T>::max()
                                  : x.is_number() && std::isfinite(x.get<double>()) &&
                                        std::abs(x.get<double>()) <= kMaxCoordinate_m;
            if (!good) {
                f.fail(key, fmt::format("element {}: expected one of {}{}, got {}", i, what,
                                        std::is_integral_v<T> ? "" : " of magnitude at most 1e6",
                                        config::describe_json(x)));
                return {};
            }
            out.push_back(x.get<T>());
        }
        return out;
    }

    // A named mesh of the top-level "meshes" block: its vertices and triangles in the scene file.
    TriangleMesh inline_mesh(JsonFields& f, const std::string& name) {
        TriangleMesh m;
        m.path = fmt::format("{}: meshes.{}", scene.file, config::printable(name));
        const auto p = flat_array<float>(f, "positions", 3, true);
        const auto t = flat_array<std::uint32_t>(f, "indices", 3, true);
        const auto n = flat_array<float>(f, "normals", 3, false);
        const auto uv = flat_array<float>(f, "uvs", 2, false);
        if (!f.ok()) return m;
        const std::size_t vertices = p.size() / 3;
        if (!n.empty() && n.size() != p.size())
            f.fail("normals", fmt::format("{} normals for {} positions", n.size() / 3, vertices));
        if (!uv.empty() && uv.size() / 2 != vertices)
            f.fail("uvs", fmt::format("{} uvs for {} positions", uv.size() / 2, vertices));
        for (std::size_t i = 0; i < t.size() && f.ok(); ++i)
            if (t[i] >= vertices)
                f.fail("indices", fmt::format("element {}: refers to vertex {} (there are {})", i,
                                              t[i], vertices));
        if (!f.ok()) return m;
        for (std::size_t i = 0; i < vertices; ++i)
            m.positions.emplace_back(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
        for (std::size_t i = 0; i < t.size(); i += 3)
            m.triangles.emplace_back(t[i], t[i + 1], t[i + 2]);
        for (std::size_t i = 0; i < uv.size(); i += 2) m.uvs.emplace_back(uv[i], uv[i + 1]);
        if (n.empty()) {
            compute_vertex_normals(m);
        } else {
            for (std::size_t i = 0; i < n.size(); i += 3)
                m.normals.push_back(unit_normal(glm::vec3(n[i], n[i + 1], n[i + 2])));
            m.normals_from_file = true;
        }
        return m;
    }

    std::map<std::string, int> mesh_of_name;  // "meshes" block name -> Scene::meshes index

    void read_meshes(JsonFields& top) {
        const json* block = top.get("meshes");
        if (!block) return;
        if (!block->is_object()) {
            top.fail("meshes", fmt::format("expected an object of named meshes, got {}",
                                           config::describe_json(*block)));
            set_error(top.finish());  // now: the shapes that name its meshes come next
            return;
        }
        for (const auto& [name, value] : block->items()) {
            JsonFields f(value, scene.file, fmt::format("meshes.{}", config::printable(name)));
            TriangleMesh m = inline_mesh(f, name);
            if (!set_error(f.finish())) return;
            mesh_of_name.emplace(name, static_cast<int>(scene.meshes.size()));
            scene.meshes.push_back(std::move(m));
        }
    }

    int mesh(JsonFields& f) {
        if (f.has("mesh")) {
            if (f.has("file")) {
                f.fail("mesh", "not together with \"file\" (a shape is one mesh)");
                return 0;
            }
            const std::string name = f.required_string("mesh");
            if (!f.ok()) return 0;
            if (auto it = mesh_of_name.find(name); it != mesh_of_name.end()) return it->second;
            f.fail("mesh", fmt::format("no mesh \"{}\" in the scene's \"meshes\"",
                                       config::printable(name)));
            return 0;
        }
        const std::string path = f.required_file("file", dir);
        if (!f.ok()) return 0;
        if (f.has("gltf_mesh") || f.has("gltf_primitive")) return gltf_primitive(f, path);
        if (scene_format(path) == SceneFormat::gltf) {
            f.fail("file",
                   "a glTF file as a mesh needs \"gltf_mesh\" (and \"gltf_primitive\"): "
                   "which of its meshes; render the file itself to import it whole");
            return 0;
        }
        if (auto it = mesh_of_file.find(path); it != mesh_of_file.end()) return it->second;
        auto loaded = is_ply_file(path) ? load_ply(path) : load_obj(path);
        if (!loaded) {
            f.fail("file", loaded.error());
            return 0;
        }
        const int index = static_cast<int>(scene.meshes.size());
        scene.meshes.push_back(std::move(*loaded));
        mesh_of_file.emplace(path, index);
        return index;
    }

    // {"file": FILE, "gltf_mesh": M, "gltf_primitive": P}: a glTF file's
    // meshes[M].primitives[P], loaded once however many shapes name it.
    int gltf_primitive(JsonFields& f, const std::string& path) {
        const int max = std::numeric_limits<int>::max();
        const int mesh_index = f.integer("gltf_mesh", 0, 0, max);
        const int primitive = f.integer("gltf_primitive", 0, 0, max);
        if (!f.ok()) return 0;
        auto gltf = gltf_files.load(path);
        if (!gltf) {
            f.fail("file", gltf.error());
            return 0;
        }
        const auto key = std::make_tuple(file_key(path), mesh_index, primitive);
        if (auto it = mesh_of_gltf_primitive.find(key); it != mesh_of_gltf_primitive.end())
            return it->second;
        auto loaded = load_gltf_primitive(**gltf, mesh_index, primitive);
        if (!loaded) {
            f.fail(f.has("gltf_mesh") ? "gltf_mesh" : "gltf_primitive", loaded.error());
            return 0;
        }
        const int index = static_cast<int>(scene.meshes.size());
        scene.meshes.push_back(std::move(*loaded));
        mesh_of_gltf_primitive.emplace(key, index);
        return index;
    }

    std::map<int, std::vector<int>> materials_of_mesh;  // Scene::meshes index -> its groups

    // A mesh shape without a material takes its OBJ file's own (usemtl, mtllib): one scene
    // material per usemtl group, made once per file (docs/import.md, "OBJ materials").
    std::vector<int> file_materials(JsonFields& f, int mesh_index) {
        if (auto it = materials_of_mesh.find(mesh_index); it != materials_of_mesh.end())
            return it->second;
        const TriangleMesh& mesh = scene.meshes[mesh_index];
        if (mesh.triangle_group.empty()) {
            f.fail("material", fmt::format("missing: {} has no materials of its own (no usemtl); "
                                           "give the shape a material",
                                           config::printable(mesh.path)));
            return {};
        }
        if (!mesh.material_problem.empty()) {
            f.fail("file", mesh.material_problem);
            return {};
        }
        for (const std::string& note : mesh.material_notes) scene.notes.push_back(note);
        const std::string stem = std::filesystem::path(mesh.path).stem().string();
        std::vector<int> groups;
        for (const std::string& name : mesh.groups) {
            Material m;
            if (name.empty()) {
                m.name = stem + "/(none)";
                m.albedo = glm::vec3(0.8f);
                if (std::count(mesh.triangle_group.begin(), mesh.triangle_group.end(), 0u) > 0)
                    scene.notes.push_back(
                        fmt::format("{}: faces before the first usemtl: diffuse, albedo 0.8",
                                    config::printable(mesh.path)));
            } else {
                const auto mtl = std::find_if(mesh.materials.begin(), mesh.materials.end(),
                                              [&](const MtlMaterial& x) { return x.name == name; });
                m = from_mtl(f, *mtl, stem);
            }
            if (!f.ok()) return {};
            groups.push_back(static_cast<int>(scene.materials.size()));
            scene.materials.push_back(std::move(m));
        }
        materials_of_mesh.emplace(mesh_index, groups);
        return groups;
    }

    // An .mtl material as the renderer's (docs/import.md, "OBJ materials").
    // map_Bump: the format's height map, or, as exporters such as Blender's write it, a
    // tangent-space normal map. Read as a normal map when its texels say it is one (RGB, the
    // mean texel within 0.15 of the flat normal's (0.5, 0.5) in red and green and above 0.6 in
    // blue); a height map is noted and not applied (the renderer reads normal maps only).
    void bump_map(JsonFields& f, const MtlMaterial& x, Material& m) {
        auto loaded = texture_cache.load(x.bump, TextureDecoding::linear);
        if (!loaded) {
            f.fail("file", fmt::format("{}:{}: map_Bump: {}", x.file, x.bump_line, loaded.error()));
            return;
        }
        const ImageTexture& t = **loaded;
        glm::dvec3 mean(0.0);
        if (t.channels == 3)
            for (std::size_t i = 0; i + 2 < t.texels.size(); i += 3)
                mean += glm::dvec3(t.texels[i], t.texels[i + 1], t.texels[i + 2]);
        mean /= std::max<double>(1.0, static_cast<double>(t.texels.size() / 3));
        const bool normals = t.channels == 3 && std::abs(mean.x - 0.5) < 0.15 &&
                             std::abs(mean.y - 0.5) < 0.15 && mean.z > 0.6;
        scene.notes.push_back(fmt::format(
            "{}:{}: material {}: map_Bump {} {}", x.file, x.bump_line, config::printable(x.name),
            config::printable(std::filesystem::path(x.bump).filename().string()),
            normals ? "is read as a tangent-space normal map (its texels are the bluish ones of "
                      "a normal map)"
                    : "is a height map, not applied (the renderer reads normal maps: give one "
                      "with norm)"));
        if (normals) m.normal_map = scene_texture(*loaded);
    }

    Material from_mtl(JsonFields& f, const MtlMaterial& x, const std::string& stem) {
        Material m;
        m.name = stem + "/" + x.name;
        const auto note = [&](const std::string& what) {
            scene.notes.push_back(fmt::format("{}:{}: material {}: {}", x.file, x.line,
                                              config::printable(x.name), what));
        };
        const float ks = std::max({x.ks.x, x.ks.y, x.ks.z});
        const bool pbr = x.pr >= 0.0f || x.pm >= 0.0f || !x.map_pr.empty() || !x.map_pm.empty();
        if (pbr) {
            m.kind = MaterialKind::principled;
            m.albedo = x.kd;
            m.roughness = x.pr >= 0.0f ? x.pr : (x.map_pr.empty() ? 0.5f : 1.0f);
            m.metallic = x.pm >= 0.0f ? x.pm : (x.map_pm.empty() ? 0.0f : 1.0f);
            if (!x.map_pr.empty())
                m.roughness_map = texture_index(f, "file", x.map_pr, TextureDecoding::linear);
            if (!x.map_pm.empty())
                m.metallic_map = texture_index(f, "file", x.map_pm, TextureDecoding::linear);
        } else if (std::max({x.ke.x, x.ke.y, x.ke.z}) > 0.0f) {
            m.kind = MaterialKind::emissive;
            m.radiance = x.ke;
            m.albedo = x.kd;
        } else if (x.illum == 4 || x.illum == 6 || x.illum == 7 || x.illum == 9 || x.d < 1.0f) {
            m.kind = MaterialKind::dielectric;
            m.ior = x.ni > 1.0f ? std::min(x.ni, 4.0f) : 1.5f;
            if (!(x.ni > 1.0f))
                note(fmt::format("glass without an index above 1 (Ni {:g}): 1.5", x.ni));
            if (x.d < 1.0f && x.d > 0.0f)
                note(fmt::format("d {:g} (partly transparent) is rendered as clear glass", x.d));
            m.tint = x.tf;
        } else if (x.illum == 3 || x.illum == 5 || x.illum == 8) {
            m.kind = MaterialKind::mirror;
            m.tint = x.ks;
            m.albedo = x.kd;
        } else if (ks > 0.0f && x.illum != 0 && x.illum != 1) {
            // Blinn-Phong exponent to GGX: alpha = sqrt(2 / (Ns + 2)) (Walter et al. 2007)
            m.kind = MaterialKind::glossy;
            m.tint = x.ks;
            m.albedo = x.kd;
            const float alpha = std::sqrt(2.0f / (x.ns + 2.0f));
            m.roughness = std::clamp(std::sqrt(alpha), 0.01f, 1.0f);
        } else {
            m.kind = MaterialKind::diffuse;
            m.albedo = x.kd;
        }
        if (m.specular()) {  // albedo + tint <= 1: scaled together, as the renderer requires
            const glm::vec3 sum = m.albedo + m.tint;
            const float most = std::max({sum.x, sum.y, sum.z});
            if (most > 1.0f) {
                m.albedo /= most;
                m.tint /= most;
                note(fmt::format("Kd + Ks reaches {:g}: both scaled by 1/{:g}", most, most));
            }
        }
        if (!x.map_kd.empty() && m.kind != MaterialKind::dielectric) {
            m.albedo_map = texture_index(f, "file", x.map_kd, TextureDecoding::srgb);  // times Kd
        }
        if (!x.norm.empty() && m.kind != MaterialKind::emissive)
            m.normal_map = texture_index(f, "file", x.norm, TextureDecoding::linear);
        else if (!x.bump.empty() && m.kind != MaterialKind::emissive)
            bump_map(f, x, m);
        return m;
    }

    void read_shapes(JsonFields& top) {
        const json* block = top.get("shapes");
        if (!block) return;
        if (!block->is_array()) {
            top.fail("shapes", fmt::format("expected an array of shapes, got {}",
                                           config::describe_json(*block)));
            return;
        }
        for (size_t i = 0; i < block->size() && error.empty(); ++i) {
            JsonFields f((*block)[i], scene.file, fmt::format("shapes[{}]", i));
            const int type = f.choice("type", {"sphere", "quad", "plane", "mesh"}, -1);
            switch (type) {
                case 0: {
                    SphereShape s;
                    s.center = f.required_vec3_within("center", kMaxCoordinate_m, "m");
                    s.radius = f.required_number_in("radius", kLength_m);
                    s.material = material(f);
                    scene.shapes.emplace_back(s);
                    break;
                }
                case 1: {
                    QuadShape q;
                    parallelogram(f, q.corner, q.edge_u, q.edge_v);
                    q.material = material(f);
                    scene.shapes.emplace_back(q);
                    break;
                }
                case 2: {
                    PlaneShape p;
                    p.point = f.vec3_within("point", p.point, kMaxCoordinate_m, "m");
                    const glm::dvec3 n =
                        f.vec3_within("normal", p.normal, config::kMaxDirectionComponent, "");
                    if (f.ok() && !(glm::length(n) >= config::kMinLength_m))
                        f.fail("normal", fmt::format("must not be zero (a length of at least {})",
                                                     config::number_text(config::kMinLength_m)));
                    else if (f.ok())
                        p.normal = glm::normalize(n);
                    p.material = material(f);
                    scene.shapes.emplace_back(p);
                    break;
                }
                case 3: {
                    MeshShape m;
                    m.mesh = mesh(f);
                    m.scene_from_mesh = transform(f);
                    check_mesh_bounds(f, m);
                    if (f.has("material") || !f.ok())
                        m.material = material(f);
                    else
                        m.group_material = file_materials(f, m.mesh);
                    scene.shapes.emplace_back(m);
                    break;
                }
                default:
                    break;
            }
            set_error(f.finish());
        }
    }

    // The lights' emission together (the largest channel of each) stays within kMaxEmission, so
    // that the direct light a point sums from them all cannot overflow a float.
    double emission_total = 0.0;
    void add_emission(JsonFields& f, std::string_view key, const glm::dvec3& emission) {
        if (!f.ok()) return;
        emission_total += std::max({emission.x, emission.y, emission.z});
        if (emission_total > kMaxEmission)
            f.fail(key, fmt::format("the lights' emission adds up to more than {} (the largest "
                                    "channel of each light's radiance or intensity): the "
                                    "renderer's sums would overflow",
                                    config::number_text(kMaxEmission)));
    }

    void read_lights(JsonFields& top) {
        const json* block = top.get("lights");
        if (!block) return;
        if (!block->is_array()) {
            top.fail("lights", fmt::format("expected an array of lights, got {}",
                                           config::describe_json(*block)));
            return;
        }
        bool environment = false;
        for (size_t i = 0; i < block->size() && error.empty(); ++i) {
            JsonFields f((*block)[i], scene.file, fmt::format("lights[{}]", i));
            const int type =
                f.choice("type", {"point", "quad", "sphere", "environment", "spot", "distant"}, -1);
            switch (type) {
                case 0: {
                    PointLight l;
                    l.position = f.required_vec3_within("position", kMaxCoordinate_m, "m");
                    const glm::dvec3 intensity = f.required_color("intensity", kMaxEmission);
                    l.intensity = to_float(intensity);
                    add_emission(f, "intensity", intensity);
                    scene.lights.emplace_back(l);
                    break;
                }
                case 1: {
                    QuadLight l;
                    parallelogram(f, l.corner, l.edge_u, l.edge_v);
                    const glm::dvec3 radiance = f.required_color("radiance", kMaxEmission);
                    l.radiance = to_float(radiance);
                    add_emission(f, "radiance", radiance);
                    scene.lights.emplace_back(l);
                    break;
                }
                case 2: {
                    SphereLight l;
                    l.center = f.required_vec3_within("center", kMaxCoordinate_m, "m");
                    l.radius = f.required_number_in("radius", kLength_m);
                    const glm::dvec3 radiance = f.required_color("radiance", kMaxEmission);
                    l.radiance = to_float(radiance);
                    add_emission(f, "radiance", radiance);
                    scene.lights.emplace_back(l);
                    break;
                }
                case 3: {
                    EnvironmentLight l;
                    read_environment(f, l);
                    if (environment && f.ok())
                        f.fail("type", "only one environment light is allowed");
                    environment = true;
                    scene.lights.emplace_back(l);
                    break;
                }
                case 4: {
                    SpotLight l;
                    l.position = f.required_vec3_within("position", kMaxCoordinate_m, "m");
                    l.direction = aim(f, l.position);
                    const glm::dvec3 intensity = f.required_color("intensity", kMaxEmission);
                    l.intensity = to_float(intensity);
                    add_emission(f, "intensity", intensity);
                    l.cone_deg = f.number_in("cone_deg", l.cone_deg, {0.0, 90.0, true, "deg"});
                    l.cone_delta_deg = f.number_in("cone_delta_deg", std::min(5.0, l.cone_deg),
                                                   {0.0, 90.0, false, "deg"});
                    if (f.ok() && l.cone_delta_deg > l.cone_deg)
                        f.fail("cone_delta_deg",
                               fmt::format("the falloff ({:g} deg) is wider than the cone ({:g} "
                                           "deg)",
                                           l.cone_delta_deg, l.cone_deg));
                    scene.lights.emplace_back(l);
                    break;
                }
                case 5: {
                    DistantLight l;
                    l.direction = unit_direction(f, "direction");
                    const glm::dvec3 irradiance = f.required_color("irradiance", kMaxEmission);
                    l.irradiance = to_float(irradiance);
                    add_emission(f, "irradiance", irradiance);
                    l.angle_deg = f.number_in("angle_deg", l.angle_deg, {0.0, 30.0, false, "deg"});
                    scene.lights.emplace_back(l);
                    break;
                }
                default:
                    break;
            }
            set_error(f.finish());
        }
    }

    // An environment: a constant radiance, or a lat-long map (render/texture/environment_map.h).
    void read_environment(JsonFields& f, EnvironmentLight& l) {
        if (f.has("map") && f.has("radiance")) {
            f.fail("map", "give radiance (a constant) or map (an image), not both");
            return;
        }
        if (!f.has("map")) {
            const glm::dvec3 radiance = f.required_color("radiance", kMaxEmission);
            l.radiance = to_float(radiance);
            add_emission(f, "radiance", radiance);
            for (const char* key : {"scale", "rotate_deg", "sampling"})
                if (f.has(key) && f.ok()) f.fail(key, "only an environment map takes this key");
            return;
        }
        l.map_file = f.required_file("map", dir);
        l.scale = static_cast<float>(f.number_in("scale", 1.0, {0.0, kMaxEmission, false, ""}));
        l.rotate_deg = f.number_in("rotate_deg", 0.0, {-360.0, 360.0, false, "deg"});
        if (const auto sampling =
                f.choice("sampling", kEnvironmentSamplingNames, EnvironmentSampling::luminance))
            l.sampling = *sampling;
        if (!f.ok()) return;
        auto image = texture_cache.load(l.map_file, TextureDecoding::linear);
        if (!image) {
            f.fail("map", image.error());
            return;
        }
        auto map = make_environment_map(**image, l.scale);
        if (!map) {
            f.fail("map", map.error());
            return;
        }
        float brightest = 0.0f;
        for (const glm::vec3& c : map->radiance) brightest = std::max({brightest, c.x, c.y, c.z});
        add_emission(f, "scale", glm::dvec3(brightest));
        l.map = std::make_shared<const EnvironmentMap>(std::move(*map));
    }

    // A required direction, normalised; not zero.
    static glm::dvec3 unit_direction(JsonFields& f, std::string_view key) {
        const glm::dvec3 d = f.required_vec3_within(key, kMaxCoordinate_m, "");
        if (!f.ok()) return glm::dvec3(0.0, 1.0, 0.0);
        const double length = glm::length(d);
        if (!(length > 1e-12)) {
            f.fail(key, "expected a direction, got the zero vector");
            return glm::dvec3(0.0, 1.0, 0.0);
        }
        return d / length;
    }

    // A spot light's axis: `direction`, or toward `look_at` (not both), default straight down.
    static glm::dvec3 aim(JsonFields& f, const glm::dvec3& position) {
        if (f.has("direction") && f.has("look_at")) {
            f.fail("look_at", "give direction or look_at, not both");
            return glm::dvec3(0.0, -1.0, 0.0);
        }
        if (f.has("direction")) return unit_direction(f, "direction");
        if (!f.has("look_at")) return glm::dvec3(0.0, -1.0, 0.0);
        const glm::dvec3 target = f.required_vec3_within("look_at", kMaxCoordinate_m, "m");
        const double length = glm::length(target - position);
        if (f.ok() && !(length > 1e-9)) {
            f.fail("look_at", "the light's look_at point is its position");
            return glm::dvec3(0.0, -1.0, 0.0);
        }
        return f.ok() ? (target - position) / length : glm::dvec3(0.0, -1.0, 0.0);
    }

    // --- volumes (docs/scene-format.md, "volumes") ---------------------------------------------

    // A coefficient in 1/m: finite (as a float) and >= 0.
    float coefficient(JsonFields& f, std::string_view key, double fallback) {
        const json* v = f.get(key);
        if (!v) return static_cast<float>(fallback);
        if (!v->is_number() || !(v->get<double>() >= 0.0) ||
            !(v->get<double>() <= std::numeric_limits<float>::max())) {
            f.fail(key, fmt::format("expected a finite number >= 0 (1/m), got {}",
                                    config::describe_json(*v)));
            return static_cast<float>(fallback);
        }
        return v->get<float>();
    }

    // sigma_a + sigma_s, or albedo + `extinction_key` (sigma_t, or a grid's density_scale); the
    // phase function.
    MediumOptics medium_optics(JsonFields& f, std::string_view extinction_key) {
        MediumOptics o;
        const bool coefficients = f.has("sigma_a") || f.has("sigma_s");
        const bool albedo_form = f.has("albedo") || f.has(extinction_key);
        if (coefficients && albedo_form) {
            f.fail(f.has("albedo") ? "albedo" : extinction_key,
                   fmt::format("give sigma_a and sigma_s, or albedo and {}, not both",
                               extinction_key));
        } else if (coefficients) {
            const float sigma_a = coefficient(f, "sigma_a", 0.0);
            const float sigma_s = coefficient(f, "sigma_s", 0.0);
            o.sigma_t = sigma_a + sigma_s;
            if (f.ok() && !std::isfinite(o.sigma_t))
                f.fail("sigma_s", "sigma_a + sigma_s overflows a float");
            o.albedo = glm::vec3(o.sigma_t > 0.0f ? sigma_s / o.sigma_t : 0.0f);
        } else if (albedo_form) {
            o.albedo = to_float(f.color("albedo", glm::dvec3(1.0), 1.0));
            if (!f.has(extinction_key))
                f.fail(extinction_key,
                       fmt::format("missing (albedo needs {}, in 1/m)", extinction_key));
            o.sigma_t = coefficient(f, extinction_key, 0.0);
        } else {
            f.fail("sigma_s", fmt::format("missing (a volume needs sigma_a and sigma_s, or "
                                          "albedo and {}, in 1/m)",
                                          extinction_key));
        }
        if (const auto phase = f.choice("phase", kPhaseKindNames, PhaseKind::isotropic))
            o.phase = *phase;
        if (const json* g = f.get("g")) {
            if (o.phase != PhaseKind::henyey_greenstein)
                f.fail("g", "only the henyey_greenstein phase function takes g");
            else if (g->is_number() && g->get<double>() > -1.0 && g->get<double>() < 1.0)
                o.g = g->get<float>();
            else
                f.fail("g", fmt::format("expected a number in (-1, 1), got {}",
                                        config::describe_json(*g)));
        }
        return o;
    }

    // The box around the camera, its look_at point, the shapes (planes excepted: they have no
    // bounds) and the lights: a volume must meet it.
    void scene_bounds(glm::dvec3& lo, glm::dvec3& hi) const {
        lo = glm::min(scene.camera.position_m, scene.camera.look_at_m);
        hi = glm::max(scene.camera.position_m, scene.camera.look_at_m);
        const auto add = [&](const glm::dvec3& p) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        };
        const auto add_parallelogram = [&](const glm::dvec3& c, const glm::dvec3& u,
                                           const glm::dvec3& v) {
            add(c), add(c + u), add(c + v), add(c + u + v);
        };
        for (const Shape& shape : scene.shapes) {
            if (const auto* s = std::get_if<SphereShape>(&shape)) {
                add(s->center - s->radius), add(s->center + s->radius);
            } else if (const auto* q = std::get_if<QuadShape>(&shape)) {
                add_parallelogram(q->corner, q->edge_u, q->edge_v);
            } else if (const auto* m = std::get_if<MeshShape>(&shape)) {
                glm::vec3 mesh_lo(std::numeric_limits<float>::max()), mesh_hi(-mesh_lo);
                for (const glm::vec3& p : scene.meshes[m->mesh].positions)
                    mesh_lo = glm::min(mesh_lo, p), mesh_hi = glm::max(mesh_hi, p);
                if (mesh_lo.x > mesh_hi.x) continue;
                for (int corner = 0; corner < 8; ++corner) {
                    const glm::dvec3 p(corner & 1 ? mesh_hi.x : mesh_lo.x,
                                       corner & 2 ? mesh_hi.y : mesh_lo.y,
                                       corner & 4 ? mesh_hi.z : mesh_lo.z);
                    add(glm::dvec3(m->scene_from_mesh * glm::dvec4(p, 1.0)));
                }
            }
        }
        for (const Light& light : scene.lights) {
            if (const auto* p = std::get_if<PointLight>(&light)) {
                add(p->position);
            } else if (const auto* q = std::get_if<QuadLight>(&light)) {
                add_parallelogram(q->corner, q->edge_u, q->edge_v);
            } else if (const auto* s = std::get_if<SphereLight>(&light)) {
                add(s->center - s->radius), add(s->center + s->radius);
            } else if (const auto* spot = std::get_if<SpotLight>(&light)) {
                add(spot->position);
            }
        }
    }

    // A volume's box must meet the scene's (a transform or unit mistake otherwise).
    void check_meets_scene(JsonFields& f, std::string_view key, std::string_view what,
                           const glm::dvec3& lo, const glm::dvec3& hi) {
        if (!f.ok()) return;
        glm::dvec3 scene_lo, scene_hi;
        scene_bounds(scene_lo, scene_hi);
        if (glm::all(glm::lessThanEqual(lo, scene_hi)) &&
            glm::all(glm::lessThanEqual(scene_lo, hi)))
            return;  // the boxes overlap
        f.fail(key, fmt::format("{} spans [{:g}, {:g}, {:g}] .. [{:g}, {:g}, {:g}] m, which does "
                                "not meet the scene ([{:g}, {:g}, {:g}] .. [{:g}, {:g}, {:g}] m: "
                                "the camera, its look_at point, the shapes but planes, the "
                                "lights); check its transform and units",
                                what, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z, scene_lo.x, scene_lo.y,
                                scene_lo.z, scene_hi.x, scene_hi.y, scene_hi.z));
    }

    // A float grid of a VDB file, problems reported at `file_key` or `grid_key`.
    std::shared_ptr<const VolumeGrid> vdb_grid(JsonFields& f, const std::string& path,
                                               std::string_view grid_key, const std::string& name) {
        if (!f.ok()) return nullptr;
        auto grid = read_volume_grid(path, name);
        if (!grid) {
            f.fail(grid.error().key == VdbProblem::file ? "file" : grid_key, grid.error().message);
            return nullptr;
        }
        return *grid;
    }

    void read_vdb(JsonFields& f, VdbVolume& v) {
        v.file = f.required_file("file", dir);
        v.grid = f.string("grid", "density");
        v.optics = medium_optics(f, "density_scale");
        v.scene_from_world = transform(f);
        const bool emission = f.has("emission_grid"), temperature = f.has("temperature_grid");
        if (emission && temperature)
            f.fail("temperature_grid", "give emission_grid or temperature_grid, not both");
        if (emission) v.emission = VolumeEmission::grid;
        if (temperature) v.emission = VolumeEmission::temperature;
        v.emission_grid =
            temperature ? f.string("temperature_grid", "") : f.string("emission_grid", "");
        if (f.has("emission") && v.emission == VolumeEmission::none)
            f.fail("emission", "emission scales an emission_grid or temperature_grid; give one");
        v.emission_scale = to_float(f.color("emission", glm::dvec3(1.0), kMaxEmission));
        if (f.has("temperature_scale") && v.emission != VolumeEmission::temperature)
            f.fail("temperature_scale", "temperature_scale needs a temperature_grid");
        v.temperature_scale = static_cast<float>(f.positive("temperature_scale", 1.0));

        v.density = vdb_grid(f, v.file, "grid", v.grid);
        if (v.density && !std::isfinite(v.optics.sigma_t * v.density->max_value))
            f.fail(
                f.has("sigma_s") ? "sigma_s" : "density_scale",
                fmt::format("the extinction at the grid's largest value ({:g}) overflows a float",
                            v.density->max_value));
        if (v.emission != VolumeEmission::none)
            v.emission_data = vdb_grid(
                f, v.file, temperature ? "temperature_grid" : "emission_grid", v.emission_grid);
        if (temperature && v.emission_data &&
            !(static_cast<double>(v.emission_data->max_value) * v.temperature_scale <=
              config::kMaxTemperature_K))
            f.fail(f.has("temperature_scale") ? "temperature_scale" : "temperature_grid",
                   fmt::format("the grid's largest temperature, {:g} x temperature_scale {:g}, "
                               "is above {} K",
                               v.emission_data->max_value, v.temperature_scale,
                               config::number_text(config::kMaxTemperature_K)));
        if (!v.density) return;
        // the box of the non-zero interpolated values, in scene space
        const glm::dmat4 scene_from_index = v.scene_from_world * v.density->world_from_index;
        glm::dvec3 lo(std::numeric_limits<double>::max()), hi(-lo);
        for (int corner = 0; corner < 8; ++corner) {
            const glm::dvec3 p(
                corner & 1 ? v.density->index_max.x + 1 : v.density->index_min.x - 1,
                corner & 2 ? v.density->index_max.y + 1 : v.density->index_min.y - 1,
                corner & 4 ? v.density->index_max.z + 1 : v.density->index_min.z - 1);
            const glm::dvec3 q(scene_from_index * glm::dvec4(p, 1.0));
            lo = glm::min(lo, q);
            hi = glm::max(hi, q);
        }
        check_meets_scene(f, "grid", fmt::format("grid \"{}\"", v.grid), lo, hi);
    }

    void read_volumes(JsonFields& top) {
        const json* block = top.get("volumes");
        if (!block) return;
        if (!block->is_array()) {
            top.fail("volumes", fmt::format("expected an array of volumes, got {}",
                                            config::describe_json(*block)));
            return;
        }
        for (size_t i = 0; i < block->size() && error.empty(); ++i) {
            JsonFields f((*block)[i], scene.file, fmt::format("volumes[{}]", i));
            const int type = f.choice("type", {"homogeneous", "vdb"}, -1);
            if (type == 0) {
                HomogeneousVolume h;
                h.optics = medium_optics(f, "sigma_t");
                JsonFields box = f.object("box");
                if (box.valid()) {
                    h.bounded = true;
                    h.box_min = box.required_vec3_within("min", kMaxCoordinate_m, "m");
                    h.box_max = box.required_vec3_within("max", kMaxCoordinate_m, "m");
                    if (box.ok() && !glm::all(glm::lessThan(h.box_min, h.box_max)))
                        box.fail("max", "must exceed min in x, y and z");
                    set_error(box.finish());
                    if (error.empty()) check_meets_scene(f, "box", "the box", h.box_min, h.box_max);
                }
                scene.volumes.emplace_back(h);
            } else if (type == 1) {
                VdbVolume v;
                read_vdb(f, v);
                scene.volumes.emplace_back(std::move(v));
            }
            set_error(f.finish());
        }
    }
};

// The scene of a parsed file.
tl::expected<Scene, std::string> read_scene(const json& root, const std::string& file) {
    Reader r;
    r.scene.file = file;
    r.scene.name = std::filesystem::path(file).stem().string();
    r.dir = config::scene_folder(file);

    // Unknown top-level keys first: a misspelt block name would otherwise go unnoticed.
    JsonFields top(root, file, "");
    for (const char* key : {"description", "camera", "film", "render", "materials", "meshes",
                            "shapes", "lights", "volumes"})
        top.get(key);
    if (auto known = top.finish(); !known) return tl::unexpected(known.error());
    top.string("description", "");

    auto camera_film = camera::read_camera_film(root, file);
    if (!camera_film) return tl::unexpected(camera_film.error());
    r.scene.camera = camera_film->camera;
    r.scene.film = camera_film->film;
    JsonFields render_fields = top.object("render");
    r.scene.render.max_depth = render_fields.integer("max_depth", r.scene.render.max_depth, 0, 64);
    if (const auto kind =
            render_fields.choice("integrator", kIntegratorKindNames, r.scene.render.integrator))
        r.scene.render.integrator = *kind;
    if (!r.set_error(render_fields.finish())) return tl::unexpected(r.error);
    if (!r.set_error(top.finish())) return tl::unexpected(r.error);

    r.read_materials(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    r.read_meshes(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    r.read_shapes(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    r.read_lights(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    r.read_volumes(top);  // after the shapes and lights: a volume must meet them
    if (!r.error.empty()) return tl::unexpected(r.error);
    if (!r.set_error(top.finish())) return tl::unexpected(r.error);
    return std::move(r.scene);
}

}  // namespace

tl::expected<Scene, std::string> parse_scene(std::string_view text, const std::string& file) {
    auto parsed = config::parse_json(text, file);
    if (!parsed) return tl::unexpected(parsed.error());
    return read_scene(*parsed, file);
}

tl::expected<Scene, std::string> parse_scene_json(const json& root, const std::string& file) {
    return read_scene(root, file);
}

tl::expected<Scene, std::string> load_scene(const std::string& path) {
    auto parsed = config::load_json(path);
    if (!parsed) return tl::unexpected(parsed.error());
    return read_scene(*parsed, path);
}

}  // namespace lensbake::render
