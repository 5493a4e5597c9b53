#pragma once
// The Embree scene of a render: one device and one top-level scene, built from a Scene.
//
// Geometry ids in the top-level scene:
// | id       | Embree geometry            | primitives                                   |
// |----------|----------------------------|----------------------------------------------|
// | 0        | user (exact spheres)       | sphere shapes, then sphere lights            |
// | 1        | quads                      | quad shapes, then quad lights                |
// | 2        | user (infinite planes)     | plane shapes                                 |
// | 3 + k    | instance                   | mesh shape k; each OBJ file is one triangle  |
// |          |                            | scene, built once and instanced              |
// Empty kinds are left out. Every device error (the error callback is set right after the
// device is created) is collected; build() and errors() report them.
//
// Texture coordinates and tangents of a SurfaceHit (uv in OBJ's convention, v up: render/
// texture/image_texture.h), for textures and normal maps:
// | surface      | uv                                          | dpdu (unit, along +u)          |
// |--------------|---------------------------------------------|--------------------------------|
// | sphere       | lat-long of n = (p - centre) / r: u = 0.5 + | (n.z, 0, -n.x) normalised (the |
// |              | atan2(n.x, n.z) / 2 pi, v = 1 - theta / pi, | east); at a pole any tangent   |
// |              | theta from +y: u = 0.5 faces +z, grows      |                                |
// |              | toward +x (an image seen unmirrored from    |                                |
// |              | outside), the seam at -z, v = 1 at the top  |                                |
// | quad         | (a, b) of p = corner + a edge_u + b edge_v  | edge_u normalised              |
// | plane        | metres along t and b, (t, b, normal) the    | t                              |
// |              | right-handed basis of the normal (Duff et   |                                |
// |              | al. 2017), from the plane's point: a        |                                |
// |              | repeating texture tiles every metre; a      |                                |
// |              | floor (normal +y) has t = +x, b = -z        |                                |
// | mesh with uv | the vertices' uvs, interpolated             | the triangle's dp/du (from its |
// |              |                                             | positions and uvs), scene      |
// |              |                                             | space, orthogonalised against  |
// |              |                                             | n_shading                      |
// | mesh without | (0, 0)                                      | any tangent                    |
// dpdu is always a unit vector perpendicular to n_shading (any one where the uvs of a triangle
// are degenerate); dp/dv lies on the side of bitangent_sign * cross(n_shading, dpdu) (-1 where a
// mesh's uvs are mirrored), as glTF's tangent.w. Only a mesh with uvs pays for its uvs and
// tangents per hit; without them the tangent is a few multiplications. A sphere's uv costs two
// arctangents per hit, which sphere_texture_coordinates = false saves.

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <tl/expected.hpp>

#include "render/scene/scene.h"

namespace lensbake::render {

inline constexpr unsigned kSphereGeometry = 0;
inline constexpr unsigned kQuadGeometry = 1;
inline constexpr unsigned kPlaneGeometry = 2;
inline constexpr unsigned kFirstInstance = 3;

struct SphereRecord {
    glm::vec3 center{0.0f};
    float radius = 1.0f;
    int material = -1;  // -1 for a light's sphere
    int light = -1;     // index into Scene::lights, or -1
};

struct QuadRecord {
    glm::vec3 corner{0.0f}, edge_u{0.0f}, edge_v{0.0f};
    glm::vec3 normal{0.0f};  // unit cross(edge_u, edge_v): a quad light's emitting side
    int material = -1;
    int light = -1;
};

struct PlaneRecord {
    glm::vec3 point{0.0f};
    glm::vec3 normal{0.0f, 1.0f, 0.0f};
    int material = 0;
};

struct InstanceRecord {
    const TriangleMesh* mesh = nullptr;
    int material = 0;
    const std::vector<int>* group_material = nullptr;  // per usemtl group (MeshShape); null: one
    glm::mat3 normal_to_scene{1.0f};                   // inverse transpose of the linear part
    glm::mat3 tangent_to_scene{1.0f};                  // the linear part (tangents: dp/du)
};

// Where a ray hit and what is there, in scene space.
struct SurfaceHit {
    glm::vec3 p{0.0f};
    glm::vec3 n_geometric{0.0f};       // unit, the surface's own orientation (not flipped)
    glm::vec3 n_shading{0.0f};         // unit; interpolated on meshes
    glm::vec2 uv{0.0f};                // texture coordinates (table above)
    glm::vec3 dpdu{1.0f, 0.0f, 0.0f};  // unit, perpendicular to n_shading, along +u
    float bitangent_sign = 1.0f;       // dp/dv on the side of sign * cross(n_shading, dpdu)
    int material = -1;                 // -1: a light's surface
    int light = -1;                    // the emitting light, or -1
};

class EmbreeScene {
public:
    // `threads` limits Embree's build threads (0 = all). `scene` must outlive the result.
    static tl::expected<std::unique_ptr<EmbreeScene>, std::string> build(const Scene& scene,
                                                                         int threads);
    ~EmbreeScene();
    EmbreeScene(const EmbreeScene&) = delete;
    EmbreeScene& operator=(const EmbreeScene&) = delete;

    RTCScene handle() const { return scene_; }

    // Device errors since the device was created ("" if none).
    std::string errors() const;

    // The surface at the hit of a ray o + t d (Embree's hit ids and barycentrics).
    SurfaceHit surface(const glm::vec3& o, const glm::vec3& d, float t, unsigned geom_id,
                       unsigned prim_id, unsigned inst_id, float u, float v) const;

    // false: spheres skip their lat-long uv and its tangent (uv (0, 0), dpdu any tangent).
    // The two arctangents cost a sphere-lit scene about 3 % of its render time (fig12-spheres,
    // pinhole); a scene whose materials read no texture and no normal map turns them off.
    bool sphere_texture_coordinates = true;

    std::vector<SphereRecord> spheres;
    std::vector<QuadRecord> quads;
    std::vector<PlaneRecord> planes;
    std::vector<InstanceRecord> instances;

private:
    EmbreeScene() = default;
    RTCDevice device_ = nullptr;
    RTCScene scene_ = nullptr;
    std::vector<RTCScene> mesh_scenes_;
    mutable std::mutex errors_mutex_;
    std::vector<std::string> errors_;
    friend void record_device_error(void*, RTCError, const char*);
};

}  // namespace lensbake::render
