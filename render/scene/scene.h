#pragma once
// A scene as the scene file describes it (docs/scene-format.md), validated: plain data, scene
// space in metres (right-handed, y up), colours linear RGB. Shapes and lights refer to
// materials and meshes by index. Nothing here knows Embree; embree_scene.h builds from it.
// Nothing here knows OpenVDB either: a VDB volume holds its grids as render/volume/grid.h's
// opaque VolumeGrid.

#include <memory>
#include <string>
#include <variant>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "common/camera/camera_config.h"
#include "common/config/names.h"
#include "render/scene/mesh.h"

namespace lensbake::render {

struct ImageTexture;  // render/texture/image_texture.h

enum class MaterialKind { diffuse, mirror, glossy, emissive, dielectric, conductor, principled };

inline constexpr config::NameTable<MaterialKind, 7> kMaterialKindNames{{
    {MaterialKind::diffuse, "diffuse"},
    {MaterialKind::mirror, "mirror"},
    {MaterialKind::glossy, "glossy"},
    {MaterialKind::emissive, "emissive"},
    {MaterialKind::dielectric, "dielectric"},
    {MaterialKind::conductor, "conductor"},
    {MaterialKind::principled, "principled"},
}};

struct SpecularAlbedoTable;  // render/integrator/bsdf.h

// One flat struct for every kind: the integrator reads it per hit without a visit
// (render/integrator/bsdf.h says what each kind does with light).
struct Material {
    std::string name;
    MaterialKind kind = MaterialKind::diffuse;
    glm::vec3 albedo{0.0f};    // diffuse reflectance (diffuse; optional base of mirror, glossy and
                               // emissive)
    glm::vec3 tint{0.0f};      // mirror, glossy: specular reflectance; dielectric: transmittance;
                               // conductor with conductor_schlick: reflectance at normal incidence
    float roughness = 0.0f;    // glossy, conductor: GGX alpha = roughness^2 (conductor: 0 smooth)
    glm::vec3 radiance{0.0f};  // emissive: W / (m^2 sr), both sides
    float ior = 1.5f;          // dielectric: index of refraction inside (outside: 1)
    glm::vec3 eta{0.0f}, k{0.0f};    // conductor: complex index eta + i k per channel
    bool conductor_schlick = false;  // conductor: Schlick's Fresnel from tint, not eta and k
    // principled (glTF's metallic-roughness): base colour in albedo, roughness, ior (of the
    // dielectric specular layer), and how metallic it is
    float metallic = 0.0f;
    // principled: the directional albedo of its specular layer (set by the integrator, which
    // owns the table; null in a scene as read)
    const SpecularAlbedoTable* specular_albedo = nullptr;
    // Image textures (indices into Scene::textures, -1: none), looked up at a hit's uv:
    // albedo_map times albedo (the diffuse reflectance; principled: the base colour), and
    // roughness and metallic from one channel of theirs; normal_map: a tangent-space normal map
    // (render/integrator/textures.h).
    int albedo_map = -1;
    int roughness_map = -1, roughness_channel = 0;
    int metallic_map = -1, metallic_channel = 0;
    int normal_map = -1;
    bool textured() const {
        return albedo_map >= 0 || roughness_map >= 0 || metallic_map >= 0 || normal_map >= 0;
    }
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
    // the OBJ file's own materials (its usemtl groups, TriangleMesh::groups) as scene materials;
    // empty: `material` for every face
    std::vector<int> group_material;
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

struct EnvironmentMap;  // render/texture/environment_map.h

// How an environment map is sampled for direct light: by its luminance (importance sampling),
// cosine-weighted about the normal as a constant environment is, or uniformly over the sphere
// (the last two to compare with the first).
enum class EnvironmentSampling { luminance, cosine, uniform };

inline constexpr config::NameTable<EnvironmentSampling, 3> kEnvironmentSamplingNames{{
    {EnvironmentSampling::luminance, "luminance"},
    {EnvironmentSampling::cosine, "cosine"},
    {EnvironmentSampling::uniform, "uniform"},
}};

struct EnvironmentLight {
    glm::vec3 radiance{0.0f};  // constant, from every direction (no map)
    // or a lat-long HDR image (radiance = its texels times scale), turned rotate_deg about +y
    std::string map_file;
    std::shared_ptr<const EnvironmentMap> map;
    float scale = 1.0f;
    double rotate_deg = 0.0;
    EnvironmentSampling sampling = EnvironmentSampling::luminance;
};

// A point light that shines in a cone: pbrt's spot light (intensity on the axis, a smoothstep
// falloff from cone - cone_delta to cone, zero beyond).
struct SpotLight {
    glm::dvec3 position{0.0};
    glm::dvec3 direction{0.0, -1.0, 0.0};  // unit: the cone's axis
    glm::vec3 intensity{0.0f};             // W / sr on the axis
    double cone_deg = 30.0;                // half-angle where the light ends
    double cone_delta_deg = 5.0;           // width of the falloff inside it
};

// Light from far away (the sun): a disc of angular diameter angle_deg around `direction`, of
// uniform radiance, that gives `irradiance` to a surface facing it; angle 0: a direction only.
struct DistantLight {
    glm::dvec3 direction{0.0, 1.0, 0.0};  // unit: toward the light
    glm::vec3 irradiance{0.0f};           // W / m^2 on a surface facing it
    double angle_deg = 0.53;              // the disc's angular diameter
};

using Light =
    std::variant<PointLight, QuadLight, SphereLight, EnvironmentLight, SpotLight, DistantLight>;

// --- participating media (docs/scene-format.md, "volumes") --------------------------------------

enum class PhaseKind { isotropic, henyey_greenstein };

inline constexpr config::NameTable<PhaseKind, 2> kPhaseKindNames{{
    {PhaseKind::isotropic, "isotropic"},
    {PhaseKind::henyey_greenstein, "henyey_greenstein"},
}};

// What a medium does at a point of unit density. Extinction is grey (one free-flight distance
// serves all three channels); the scattered fraction sigma_s / sigma_t is a colour.
struct MediumOptics {
    float sigma_t = 0.0f;    // extinction, 1/m (a grid: per unit of its value)
    glm::vec3 albedo{0.0f};  // sigma_s / sigma_t per channel, in [0, 1]
    PhaseKind phase = PhaseKind::isotropic;
    float g = 0.0f;  // Henyey-Greenstein mean cosine, (-1, 1); 0 for isotropic
};

// Homogeneous fog in an axis-aligned box, or filling the whole scene (camera included).
struct HomogeneousVolume {
    MediumOptics optics;
    bool bounded = false;
    glm::dvec3 box_min{0.0}, box_max{0.0};  // scene space, when bounded
};

struct VolumeGrid;  // render/volume/grid.h: a float grid of a .vdb file, with its majorants

enum class VolumeEmission { none, grid, temperature };

// A density grid from an OpenVDB file: sigma_t(x) = optics.sigma_t * density(x); emission adds
// sigma_a(x) L_e(x), L_e = emission_scale * emission(x) (a grid) or * blackbody(temperature).
struct VdbVolume {
    std::string file;  // resolved .vdb path
    std::string grid;  // the density grid's name
    MediumOptics optics;
    glm::dmat4 scene_from_world{1.0};  // the scene's transform of the file's world space
    std::shared_ptr<const VolumeGrid> density;
    VolumeEmission emission = VolumeEmission::none;
    std::string emission_grid;                        // its name (emission or temperature)
    std::shared_ptr<const VolumeGrid> emission_data;  // null when emission == none
    glm::vec3 emission_scale{1.0f};  // grid: W/(m^2 sr) per unit; temperature: times blackbody
    float temperature_scale = 1.0f;  // kelvin per unit of the temperature grid
};

using Volume = std::variant<HomogeneousVolume, VdbVolume>;

// Light transport (render/integrator/integrator.h): Whitted-style (the paper's) or path tracing.
enum class IntegratorKind { whitted, path };

inline constexpr config::NameTable<IntegratorKind, 2> kIntegratorKindNames{{
    {IntegratorKind::whitted, "whitted"},
    {IntegratorKind::path, "path"},
}};

struct RenderSettings {
    IntegratorKind integrator = IntegratorKind::whitted;
    // whitted: specular bounces (mirror, glossy, glass reflection rays) per camera ray;
    // path: scattering events per path (pbrt's maxdepth: 1 is direct light only)
    int max_depth = 5;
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
    std::vector<std::shared_ptr<const ImageTexture>> textures;  // each (file, decoding) once
    std::vector<std::string> notes;  // what the scene's files had that is not used (file:line)
    std::vector<Volume> volumes;     // participating media; empty: none (no volume code runs)
};

}  // namespace lensbake::render
