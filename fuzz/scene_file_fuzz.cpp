// libFuzzer target for the scene file reader: feeds the bytes to parse_scene() as a scene file
// (JSON, docs/scene-format.md). Besides crashes, sanitizer reports and exceptions (parse_scene
// returns its errors; a throw ends in std::terminate at the throw site) it checks what the reader
// promises (render/scene/scene_file.h, render/scene/scene.h):
// - an error starts with the file name, and a "file:line:col:" error points inside the input;
// - a scene that parses holds only values the renderer can use: every position, direction and
//   size finite, and finite as the float the renderer hands to Embree; radii, the sensor, focus
//   and coefficients positive (or >= 0) where the format says so; a view frame that
//   normalises; colours in their ranges; material, mesh and grid references that exist.
// Parsing only: nothing per input builds an Embree device. Files the input names (meshes, VDB
// grids, lenses) are looked up as in any scene: beside the scene (the input is called
// "fuzz-input.json", so that is the current folder), then the project root; run it from the
// project root.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>
#include <variant>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "common/camera/camera_frame.h"
#include "common/optics/aperture_shape.h"
#include "render/scene/scene_file.h"

namespace {

using namespace lensbake::render;
using lensbake::camera::CameraConfig;
using lensbake::camera::FilmConfig;

constexpr std::string_view kFile = "fuzz-input.json";
constexpr float kFloatMax = std::numeric_limits<float>::max();

[[noreturn]] void broken(const char* what, const std::string& detail) {
    std::fprintf(stderr, "scene_file_fuzz: invariant broken: %s\n%s\n", what, detail.c_str());
    std::abort();
}

// --- value checks: `what` names the Scene field in the report ------------------------------------
// "float" checks are for values the renderer narrows to float (Embree's geometry and rays, the
// float records of render/scene/embree_scene.h, volume boxes); the rest stays double.

bool float_finite(double v) {
    return std::isfinite(v) && std::abs(v) <= kFloatMax;
}

void finite(double v, const char* what) {
    if (!std::isfinite(v)) broken("value not finite", what);
}

void finite(const glm::dvec3& v, const char* what) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
        broken("vector not finite", what);
}

void float_finite(const glm::dvec3& v, const char* what) {
    if (!float_finite(v.x) || !float_finite(v.y) || !float_finite(v.z))
        broken("vector not finite as a float", what);
}

void float_finite(const glm::vec3& v, const char* what) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
        broken("float vector not finite", what);
}

void positive(double v, const char* what) {
    if (!std::isfinite(v) || !(v > 0.0)) broken("value not finite and positive", what);
}

void in_range(double v, double lo, double hi, const char* what) {
    if (!(v >= lo && v <= hi)) broken("value out of range", what);
}

void color(const glm::vec3& c, float max, const char* what) {
    for (int i = 0; i < 3; ++i)
        if (!std::isfinite(c[i]) || !(c[i] >= 0.0f) || !(c[i] <= max))
            broken("colour not finite or out of range", what);
}

void unit(const glm::dvec3& n, const char* what) {
    finite(n, what);
    if (!(std::abs(glm::length(n) - 1.0) < 1e-6)) broken("not a unit vector", what);
}

void float_matrix(const glm::dmat4& m, const char* what) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!float_finite(m[c][r])) broken("matrix not finite as a float", what);
}

void index(int i, std::size_t size, const char* what) {
    if (i < 0 || static_cast<std::size_t>(i) >= size) broken("index out of range", what);
}

// A sphere as render/scene/embree_scene.cpp records it: float centre and radius, the radius squared
// in the intersection test, centre -/+ radius as its bounds.
void sphere(const glm::dvec3& center, double radius, const char* what) {
    float_finite(center, what);
    const float r = static_cast<float>(radius);
    if (!(r > 0.0f) || !std::isfinite(r * r)) broken("radius not positive, or r^2 overflows", what);
    float_finite(glm::vec3(center) - r, what);
    float_finite(glm::vec3(center) + r, what);
}

// A parallelogram as render/scene/embree_scene.cpp records it: float corner and edges, the four
// corners summed in float, the unit normal.
void parallelogram(const glm::dvec3& corner, const glm::dvec3& edge_u, const glm::dvec3& edge_v,
                   const char* what) {
    float_finite(corner, what);
    float_finite(edge_u, what);
    float_finite(edge_v, what);
    const glm::vec3 c(corner), u(edge_u), v(edge_v);
    float_finite(c + u, what);
    float_finite(c + v, what);
    float_finite(c + u + v, what);
    unit(glm::normalize(glm::cross(edge_u, edge_v)), what);
}

// --- the scene ----------------------------------------------------------------------------------

void check_camera(const CameraConfig& c, const FilmConfig& film) {
    float_finite(c.position_m, "camera.position_m");  // camera rays start near it, in float
    finite(c.look_at_m, "camera.look_at_m");
    finite(c.up, "camera.up");
    // the frame the renderer builds (common/camera/camera_frame.h)
    const lensbake::camera::CameraFrame frame =
        lensbake::camera::make_camera_frame(c.position_m, c.look_at_m, c.up, 0.0);
    for (int col = 0; col < 3; ++col) unit(frame.scene_from_camera[col], "camera frame");
    positive(c.focus_m, "camera.focus_m");
    positive(c.sensor_width_mm, "camera.sensor_width_mm");
    positive(c.sensor_height_mm, "camera.sensor_height_mm");
    if (c.aperture_mm) positive(*c.aperture_mm, "camera.aperture_mm");
    if (c.fstop) positive(*c.fstop, "camera.fstop");
    if (c.focal_length_mm) positive(*c.focal_length_mm, "camera.focal_length_mm");
    if (c.aperture.rotation_deg) finite(*c.aperture.rotation_deg, "camera.aperture.rotation_deg");
    if (c.aperture.roundness)
        in_range(*c.aperture.roundness, 0.0, 1.0, "camera.aperture.roundness");
    if (c.aperture.blades)
        in_range(*c.aperture.blades, lensbake::optics::kMinBlades, lensbake::optics::kMaxBlades,
                 "camera.aperture.blades");

    in_range(film.width, 1, 16384, "film.width");
    in_range(film.height, 1, 16384, "film.height");
    in_range(film.spp, 1, 1e6, "film.spp");
    finite(film.exposure_stops, "film.exposure_stops");
}

void check_optics(const MediumOptics& o) {
    if (!std::isfinite(o.sigma_t) || !(o.sigma_t >= 0.0f))
        broken("sigma_t not finite or negative", "MediumOptics::sigma_t");
    color(o.albedo, 1.0f, "volume optics.albedo");
    if (!(o.g > -1.0f && o.g < 1.0f)) broken("g outside (-1, 1)", "MediumOptics::g");
    if (o.phase == PhaseKind::isotropic && o.g != 0.0f)
        broken("isotropic phase with g != 0", "MediumOptics::g");
}

void check_scene(const Scene& s) {
    if (s.file != kFile) broken("Scene::file is not the name given", s.file);
    check_camera(s.camera, s.film);
    in_range(s.render.max_depth, 0, 64, "render.max_depth");

    for (const Material& m : s.materials) {
        color(m.albedo, 1.0f, "material.albedo");
        color(m.tint, 1.0f, "material.tint");
        color(m.albedo + m.tint, 1.0f, "material.albedo + tint");
        color(m.radiance, kFloatMax, "material.radiance");
        if (m.kind == MaterialKind::glossy) {
            if (!(m.roughness > 0.0f && m.roughness <= 1.0f))
                broken("roughness outside (0, 1]", "Material::roughness");
        }
        in_range(m.roughness, 0.0, 1.0, "Material::roughness");
        in_range(m.metallic, 0.0, 1.0, "Material::metallic");
        if (m.specular_albedo) broken("a table before the integrator", "Material::specular_albedo");
        if (m.kind == MaterialKind::principled && !(m.ior > 1.0f && m.ior <= 4.0f))
            broken("principled index outside (1, 4]", "Material::ior");
        if (m.kind == MaterialKind::dielectric && !(m.ior > 1.0f && m.ior <= 4.0f))
            broken("dielectric index outside (1, 4]", "Material::ior");
        if (m.kind == MaterialKind::conductor && !m.conductor_schlick) {
            color(m.eta, 20.0f, "material.eta");
            color(m.k, 20.0f, "material.k");
            if (!(m.eta.x > 0.0f && m.eta.y > 0.0f && m.eta.z > 0.0f))
                broken("conductor eta not positive", "Material::eta");
        }
    }

    for (const Shape& shape : s.shapes) {
        if (const auto* sp = std::get_if<SphereShape>(&shape)) {
            sphere(sp->center, sp->radius, "SphereShape");
            index(sp->material, s.materials.size(), "SphereShape::material");
        } else if (const auto* q = std::get_if<QuadShape>(&shape)) {
            parallelogram(q->corner, q->edge_u, q->edge_v, "QuadShape");
            index(q->material, s.materials.size(), "QuadShape::material");
        } else if (const auto* p = std::get_if<PlaneShape>(&shape)) {
            float_finite(p->point, "PlaneShape::point");
            unit(p->normal, "PlaneShape::normal");
            index(p->material, s.materials.size(), "PlaneShape::material");
        } else if (const auto* m = std::get_if<MeshShape>(&shape)) {
            index(m->mesh, s.meshes.size(), "MeshShape::mesh");
            float_matrix(m->scene_from_mesh, "MeshShape::scene_from_mesh");
            // the instance's normal matrix (render/scene/embree_scene.cpp), kept as a float mat3
            const glm::dmat3 normal_to_scene =
                glm::transpose(glm::inverse(glm::dmat3(m->scene_from_mesh)));
            float_matrix(glm::dmat4(normal_to_scene), "MeshShape: inverse transpose");
            index(m->material, s.materials.size(), "MeshShape::material");
            for (const int g : m->group_material)
                index(g, s.materials.size(), "MeshShape::group_material");
            if (!m->group_material.empty()) {
                const TriangleMesh& mesh = s.meshes[static_cast<std::size_t>(m->mesh)];
                if (m->group_material.size() != mesh.groups.size())
                    broken("a material per usemtl group", "MeshShape::group_material");
                for (const std::uint32_t g : mesh.triangle_group)
                    if (g >= mesh.groups.size()) broken("triangle group out of range", mesh.path);
            }
        }
    }

    for (const TriangleMesh& mesh : s.meshes) {
        for (const glm::vec3& p : mesh.positions) float_finite(p, "TriangleMesh::positions");
        if (mesh.normals.size() != mesh.positions.size())
            broken("not one normal per position", mesh.path);
        for (const glm::uvec3& t : mesh.triangles)
            if (t.x >= mesh.positions.size() || t.y >= mesh.positions.size() ||
                t.z >= mesh.positions.size())
                broken("triangle index out of range", mesh.path);
    }

    bool environment = false;
    for (const Light& light : s.lights) {
        if (const auto* p = std::get_if<PointLight>(&light)) {
            float_finite(p->position, "PointLight::position");  // shadow rays end there
            color(p->intensity, kFloatMax, "PointLight::intensity");
        } else if (const auto* q = std::get_if<QuadLight>(&light)) {
            parallelogram(q->corner, q->edge_u, q->edge_v, "QuadLight");
            color(q->radiance, kFloatMax, "QuadLight::radiance");
        } else if (const auto* sp = std::get_if<SphereLight>(&light)) {
            sphere(sp->center, sp->radius, "SphereLight");
            color(sp->radiance, kFloatMax, "SphereLight::radiance");
        } else if (const auto* e = std::get_if<EnvironmentLight>(&light)) {
            if (environment) broken("two environment lights", "Scene::lights");
            environment = true;
            color(e->radiance, kFloatMax, "EnvironmentLight::radiance");
        } else if (const auto* spot = std::get_if<SpotLight>(&light)) {
            float_finite(spot->position, "SpotLight::position");
            color(spot->intensity, kFloatMax, "SpotLight::intensity");
            if (std::abs(glm::length(spot->direction) - 1.0) > 1e-9)
                broken("direction not unit", "SpotLight::direction");
            in_range(spot->cone_deg, 0.0, 90.0, "SpotLight::cone_deg");
            in_range(spot->cone_delta_deg, 0.0, spot->cone_deg, "SpotLight::cone_delta_deg");
        } else if (const auto* sun = std::get_if<DistantLight>(&light)) {
            color(sun->irradiance, kFloatMax, "DistantLight::irradiance");
            if (std::abs(glm::length(sun->direction) - 1.0) > 1e-9)
                broken("direction not unit", "DistantLight::direction");
            in_range(sun->angle_deg, 0.0, 30.0, "DistantLight::angle_deg");
        }
    }

    for (const Volume& volume : s.volumes) {
        if (const auto* h = std::get_if<HomogeneousVolume>(&volume)) {
            check_optics(h->optics);
            if (h->bounded) {
                float_finite(h->box_min, "HomogeneousVolume::box_min");  // clipped in float
                float_finite(h->box_max, "HomogeneousVolume::box_max");
                if (!glm::all(glm::lessThan(h->box_min, h->box_max)))
                    broken("box min not below max", "HomogeneousVolume::box_min, box_max");
            }
        } else if (const auto* v = std::get_if<VdbVolume>(&volume)) {
            check_optics(v->optics);
            float_matrix(v->scene_from_world, "VdbVolume::scene_from_world");
            if (!v->density) broken("VdbVolume without its density grid", v->file);
            if ((v->emission == VolumeEmission::none) != !v->emission_data)
                broken("VdbVolume emission and its grid disagree", v->file);
            color(v->emission_scale, kFloatMax, "VdbVolume::emission");
            positive(v->temperature_scale, "VdbVolume::temperature_scale");
        }
    }
}

void check_error(std::string_view text, const std::string& e) {
    if (e.size() <= kFile.size() || e.compare(0, kFile.size(), kFile) != 0 ||
        e[kFile.size()] != ':')
        broken("error does not start with the file name", e);
    // "file:line:col: message" (JSON syntax): the line lies inside the input
    const char* after = e.c_str() + kFile.size() + 1;
    if (*after >= '0' && *after <= '9') {
        const long lines = 1 + std::count(text.begin(), text.end(), '\n');
        const long line = std::strtol(after, nullptr, 10);
        if (line < 1 || line > lines) broken("error names a line outside the input", e);
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto scene = parse_scene(text, std::string(kFile));
    if (!scene)
        check_error(text, scene.error());
    else
        check_scene(*scene);
    return 0;
}
