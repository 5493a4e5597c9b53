#pragma once
// A scene as the scene file describes it (docs/scene-format.md), validated: plain data, scene
// space in metres (right-handed, y up), colours linear RGB. Shapes and lights refer to
// materials and meshes by index. Nothing here knows Embree; embree_scene.h builds from it.

#include <string>
#include <variant>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/camera/camera_config.h"
#include "render/mesh.h"

namespace lensbake::render {

enum class MaterialKind { diffuse, mirror, glossy, emissive };

// One flat struct for every kind: the integrator reads it per hit without a visit.
struct Material {
    std::string name;
    MaterialKind kind = MaterialKind::diffuse;
    glm::vec3 albedo{0.0f};    // diffuse reflectance (diffuse; optional base of mirror/glossy)
    glm::vec3 tint{0.0f};      // specular reflectance (mirror, glossy)
    float roughness = 0.0f;    // glossy: GGX alpha = roughness^2
    glm::vec3 radiance{0.0f};  // emissive: W / (m^2 sr), both sides
    bool specular() const { return kind == MaterialKind::mirror || kind == MaterialKind::glossy; }
};

struct SphereShape {
    glm::dvec3 center{0.0};
    double radius = 1.0;
    int material = 0;
};

struct QuadShape {  // the parallelogram corner + a edge_u + b edge_v, a, b in [0, 1]
    glm::dvec3 corner{0.0};
    glm::dvec3 edge_u{1.0, 0.0, 0.0};
    glm::dvec3 edge_v{0.0, 1.0, 0.0};
    int material = 0;
};

struct PlaneShape {
    glm::dvec3 point{0.0};
    glm::dvec3 normal{0.0, 1.0, 0.0};  // unit
    int material = 0;
};

struct MeshShape {
    int mesh = 0;                     // index into Scene::meshes
    glm::dmat4 scene_from_mesh{1.0};  // translate * rotate * scale
    int material = 0;
};

using Shape = std::variant<SphereShape, QuadShape, PlaneShape, MeshShape>;

struct PointLight {
    glm::dvec3 position{0.0};
    glm::vec3 intensity{0.0f};  // W / sr
};

struct QuadLight {  // one-sided: emits toward cross(edge_u, edge_v)
    glm::dvec3 corner{0.0};
    glm::dvec3 edge_u{1.0, 0.0, 0.0};
    glm::dvec3 edge_v{0.0, 1.0, 0.0};
    glm::vec3 radiance{0.0f};  // W / (m^2 sr)
};

struct SphereLight {
    glm::dvec3 center{0.0};
    double radius = 1.0;
    glm::vec3 radiance{0.0f};
};

struct EnvironmentLight {
    glm::vec3 radiance{0.0f};  // constant, from every direction
};

using Light = std::variant<PointLight, QuadLight, SphereLight, EnvironmentLight>;

struct RenderSettings {
    int max_depth = 5;  // specular bounces (mirror / glossy reflection rays) per camera ray
};

struct Scene {
    std::string file;  // as given (for messages)
    std::string name;  // file name without folder and extension
    camera::CameraConfig camera;
    camera::FilmConfig film;
    RenderSettings render;
    std::vector<Material> materials;
    std::vector<Shape> shapes;
    std::vector<Light> lights;
    std::vector<TriangleMesh> meshes;  // each OBJ file once, however often it is used
};

}  // namespace lensbake::render
