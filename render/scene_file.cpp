#include "render/scene_file.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace lensbake::render {

namespace {

using camera::JsonFields;
using json = nlohmann::json;

constexpr double kInf = std::numeric_limits<double>::infinity();

glm::vec3 to_float(const glm::dvec3& v) {
    return glm::vec3(v);
}

struct Reader {
    Scene scene;
    std::string dir;                          // the scene file's folder
    std::map<std::string, int> mesh_of_file;  // resolved path -> Scene::meshes index
    std::string error;

    bool set_error(const tl::expected<void, std::string>& r) {
        if (!r && error.empty()) error = r.error();
        return r.has_value();
    }

    void read_materials(JsonFields& top) {
        const json* block = top.get("materials");
        if (!block) return;
        if (!block->is_object()) {
            top.fail("materials", fmt::format("expected an object of named materials, got {}",
                                              camera::describe_json(*block)));
            return;
        }
        for (const auto& [name, value] : block->items()) {
            JsonFields f(value, scene.file, fmt::format("materials.{}", name));
            Material m;
            m.name = name;
            const int kind = f.choice("type", {"diffuse", "mirror", "glossy", "emissive"}, -1);
            if (kind >= 0) m.kind = static_cast<MaterialKind>(kind);
            switch (m.kind) {
                case MaterialKind::diffuse:
                    m.albedo = to_float(f.color("albedo", glm::dvec3(0.8), 1.0));
                    break;
                case MaterialKind::mirror:
                    m.tint = to_float(f.color("tint", glm::dvec3(1.0), 1.0));
                    m.albedo = to_float(f.color("albedo", glm::dvec3(0.0), 1.0));
                    break;
                case MaterialKind::glossy:
                    m.tint = to_float(f.color("tint", glm::dvec3(1.0), 1.0));
                    m.albedo = to_float(f.color("albedo", glm::dvec3(0.0), 1.0));
                    if (const json* r = f.get("roughness")) {
                        if (r->is_number() && r->get<double>() > 0.0 && r->get<double>() <= 1.0)
                            m.roughness = r->get<float>();
                        else
                            f.fail("roughness", fmt::format("expected a number in (0, 1] (a mirror "
                                                            "for 0), got {}",
                                                            camera::describe_json(*r)));
                    } else {
                        m.roughness = 0.2f;
                    }
                    break;
                case MaterialKind::emissive:
                    m.radiance = to_float(f.required_color("radiance", kInf));
                    break;
            }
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

    int material(JsonFields& f) {
        const std::string name = f.required_string("material");
        if (!f.ok()) return 0;
        for (size_t i = 0; i < scene.materials.size(); ++i)
            if (scene.materials[i].name == name) return static_cast<int>(i);
        std::string names;
        for (const Material& m : scene.materials) names += (names.empty() ? "" : ", ") + m.name;
        f.fail("material", fmt::format("unknown material \"{}\" (materials: {})", name,
                                       names.empty() ? "none defined" : names));
        return 0;
    }

    // corner + edges of a parallelogram; the edges must span an area
    void parallelogram(JsonFields& f, glm::dvec3& corner, glm::dvec3& edge_u, glm::dvec3& edge_v) {
        corner = f.required_vec3("corner");
        edge_u = f.required_vec3("edge_u");
        edge_v = f.required_vec3("edge_v");
        const double area = glm::length(glm::cross(edge_u, edge_v));
        if (f.ok() && !(area > 1e-9 * glm::length(edge_u) * glm::length(edge_v) && area > 0.0))
            f.fail("edge_v", "edge_u and edge_v must not be zero or parallel");
    }

    glm::dmat4 transform(JsonFields& parent) {
        JsonFields f = parent.object("transform");
        if (!f.valid()) return glm::dmat4(1.0);
        const glm::dvec3 translate = f.vec3("translate", glm::dvec3(0.0));
        const glm::dvec3 rotate_deg = f.vec3("rotate_deg", glm::dvec3(0.0));
        glm::dvec3 scale(1.0);
        if (const json* s = f.get("scale")) {
            const auto positive = [](const json& v) {
                return v.is_number() && std::isfinite(v.get<double>()) && v.get<double>() > 0.0;
            };
            if (positive(*s))
                scale = glm::dvec3(s->get<double>());
            else if (s->is_array() && s->size() == 3 && positive((*s)[0]) && positive((*s)[1]) &&
                     positive((*s)[2]))
                scale =
                    glm::dvec3((*s)[0].get<double>(), (*s)[1].get<double>(), (*s)[2].get<double>());
            else
                f.fail("scale",
                       fmt::format("expected a positive number or 3 positive numbers, got {}",
                                   s->dump()));
        }
        set_error(f.finish());
        // translate * Rz * Ry * Rx * scale: rotate about x first, then y, then z
        glm::dmat4 m = glm::translate(glm::dmat4(1.0), translate);
        m = glm::rotate(m, glm::radians(rotate_deg.z), glm::dvec3(0, 0, 1));
        m = glm::rotate(m, glm::radians(rotate_deg.y), glm::dvec3(0, 1, 0));
        m = glm::rotate(m, glm::radians(rotate_deg.x), glm::dvec3(1, 0, 0));
        return glm::scale(m, scale);
    }

    int mesh(JsonFields& f) {
        const std::string path = f.required_file("file", dir);
        if (!f.ok()) return 0;
        if (auto it = mesh_of_file.find(path); it != mesh_of_file.end()) return it->second;
        auto loaded = load_obj(path);
        if (!loaded) {
            f.fail("file", loaded.error());
            return 0;
        }
        const int index = static_cast<int>(scene.meshes.size());
        scene.meshes.push_back(std::move(*loaded));
        mesh_of_file.emplace(path, index);
        return index;
    }

    void read_shapes(JsonFields& top) {
        const json* block = top.get("shapes");
        if (!block) return;
        if (!block->is_array()) {
            top.fail("shapes", fmt::format("expected an array of shapes, got {}",
                                           camera::describe_json(*block)));
            return;
        }
        for (size_t i = 0; i < block->size() && error.empty(); ++i) {
            JsonFields f((*block)[i], scene.file, fmt::format("shapes[{}]", i));
            const int type = f.choice("type", {"sphere", "quad", "plane", "mesh"}, -1);
            switch (type) {
                case 0: {
                    SphereShape s;
                    s.center = f.required_vec3("center");
                    s.radius = f.required_positive("radius");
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
                    p.point = f.vec3("point", p.point);
                    const glm::dvec3 n = f.vec3("normal", p.normal);
                    if (f.ok() && !(glm::length(n) > 0.0))
                        f.fail("normal", "must not be zero");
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
                    m.material = material(f);
                    scene.shapes.emplace_back(m);
                    break;
                }
                default:
                    break;
            }
            set_error(f.finish());
        }
    }

    void read_lights(JsonFields& top) {
        const json* block = top.get("lights");
        if (!block) return;
        if (!block->is_array()) {
            top.fail("lights", fmt::format("expected an array of lights, got {}",
                                           camera::describe_json(*block)));
            return;
        }
        bool environment = false;
        for (size_t i = 0; i < block->size() && error.empty(); ++i) {
            JsonFields f((*block)[i], scene.file, fmt::format("lights[{}]", i));
            const int type = f.choice("type", {"point", "quad", "sphere", "environment"}, -1);
            switch (type) {
                case 0: {
                    PointLight l;
                    l.position = f.required_vec3("position");
                    l.intensity = to_float(f.required_color("intensity", kInf));
                    scene.lights.emplace_back(l);
                    break;
                }
                case 1: {
                    QuadLight l;
                    parallelogram(f, l.corner, l.edge_u, l.edge_v);
                    l.radiance = to_float(f.required_color("radiance", kInf));
                    scene.lights.emplace_back(l);
                    break;
                }
                case 2: {
                    SphereLight l;
                    l.center = f.required_vec3("center");
                    l.radius = f.required_positive("radius");
                    l.radiance = to_float(f.required_color("radiance", kInf));
                    scene.lights.emplace_back(l);
                    break;
                }
                case 3: {
                    EnvironmentLight l;
                    l.radiance = to_float(f.required_color("radiance", kInf));
                    if (environment && f.ok())
                        f.fail("type", "only one environment light is allowed");
                    environment = true;
                    scene.lights.emplace_back(l);
                    break;
                }
                default:
                    break;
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
    r.dir = camera::scene_folder(file);

    // Unknown top-level keys first: a misspelt block name would otherwise go unnoticed.
    JsonFields top(root, file, "");
    for (const char* key :
         {"description", "camera", "film", "render", "materials", "shapes", "lights"})
        top.get(key);
    if (auto known = top.finish(); !known) return tl::unexpected(known.error());
    top.string("description", "");

    auto camera_film = camera::read_camera_film(root, file);
    if (!camera_film) return tl::unexpected(camera_film.error());
    r.scene.camera = camera_film->camera;
    r.scene.film = camera_film->film;
    JsonFields render_fields = top.object("render");
    r.scene.render.max_depth = render_fields.integer("max_depth", r.scene.render.max_depth, 0, 64);
    if (!r.set_error(render_fields.finish())) return tl::unexpected(r.error);
    if (!r.set_error(top.finish())) return tl::unexpected(r.error);

    r.read_materials(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    r.read_shapes(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    r.read_lights(top);
    if (!r.error.empty()) return tl::unexpected(r.error);
    if (!r.set_error(top.finish())) return tl::unexpected(r.error);
    return std::move(r.scene);
}

}  // namespace

tl::expected<Scene, std::string> parse_scene(std::string_view text, const std::string& file) {
    auto parsed = camera::parse_json(text, file);
    if (!parsed) return tl::unexpected(parsed.error());
    return read_scene(*parsed, file);
}

tl::expected<Scene, std::string> load_scene(const std::string& path) {
    auto parsed = camera::load_json(path);
    if (!parsed) return tl::unexpected(parsed.error());
    return read_scene(*parsed, path);
}

}  // namespace lensbake::render
