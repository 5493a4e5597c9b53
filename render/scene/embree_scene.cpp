#include "render/scene/embree_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "render/scene/orthonormal_basis.h"

namespace lensbake::render {

namespace {

// Half the size of the box an infinite plane is bounded by: far beyond any scene in metres,
// small enough for float bounds.
constexpr float kPlaneExtent_m = 1.0e5f;

constexpr float kPi = 3.14159265358979323846f;

const char* error_name(RTCError code) {
    switch (code) {
        case RTC_ERROR_NONE:
            return "no error";
        case RTC_ERROR_UNKNOWN:
            return "unknown error";
        case RTC_ERROR_INVALID_ARGUMENT:
            return "invalid argument";
        case RTC_ERROR_INVALID_OPERATION:
            return "invalid operation";
        case RTC_ERROR_OUT_OF_MEMORY:
            return "out of memory";
        case RTC_ERROR_UNSUPPORTED_CPU:
            return "unsupported CPU";
        case RTC_ERROR_CANCELLED:
            return "cancelled";
    }
    return "error";
}

// --- user geometry: exact spheres and infinite planes ------------------------------------------
// Each kind gives bounds(record), hit(record, o, d, t_near, t_far) (t, or NaN for none) and
// normal(record, p); one pair of intersect / occluded callbacks serves both.

constexpr float kNoHit = std::numeric_limits<float>::quiet_NaN();

struct SphereKind {
    using Record = SphereRecord;
    static RTCBounds bounds(const SphereRecord& s) {
        return {s.center.x - s.radius, s.center.y - s.radius, s.center.z - s.radius, 0.0f,
                s.center.x + s.radius, s.center.y + s.radius, s.center.z + s.radius, 0.0f};
    }
    // Nearest root of |o + t d - c| = r in (t_near, t_far). The formulation of Haines et al.,
    // "Precision improvements for ray/sphere intersection" (Ray Tracing Gems, ch. 7): the
    // discriminant from the distance of the centre to the line, no cancellation in b^2 - ac.
    static float hit(const SphereRecord& s, const glm::vec3& o, const glm::vec3& d, float t_near,
                     float t_far) {
        const glm::vec3 f = o - s.center;
        const float a = glm::dot(d, d);
        const float b = -glm::dot(f, d);
        const glm::vec3 l = f + (b / a) * d;  // the line's closest approach to the centre
        const float r2 = s.radius * s.radius;
        const float discriminant = r2 - glm::dot(l, l);
        if (!(discriminant >= 0.0f)) return kNoHit;
        const float c = glm::dot(f, f) - r2;
        const float q = b + std::copysign(std::sqrt(a * discriminant), b);
        const float t0 = q != 0.0f ? c / q : 0.0f;
        const float t1 = q / a;
        const float t_lo = std::min(t0, t1), t_hi = std::max(t0, t1);
        if (t_lo > t_near && t_lo < t_far) return t_lo;
        if (t_hi > t_near && t_hi < t_far) return t_hi;
        return kNoHit;
    }
    static glm::vec3 normal(const SphereRecord& s, const glm::vec3& p) { return p - s.center; }
};

struct PlaneKind {
    using Record = PlaneRecord;
    // a cube around the point, flat along an axis the plane is perpendicular to
    static RTCBounds bounds(const PlaneRecord& p) {
        float lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
            const float extent = std::abs(p.normal[a]) == 1.0f ? 0.0f : kPlaneExtent_m;
            lo[a] = p.point[a] - extent;
            hi[a] = p.point[a] + extent;
        }
        return {lo[0], lo[1], lo[2], 0.0f, hi[0], hi[1], hi[2], 0.0f};
    }
    static float hit(const PlaneRecord& p, const glm::vec3& o, const glm::vec3& d, float t_near,
                     float t_far) {
        const float denom = glm::dot(p.normal, d);
        if (denom == 0.0f) return kNoHit;
        const float t = glm::dot(p.normal, p.point - o) / denom;
        return t > t_near && t < t_far ? t : kNoHit;
    }
    static glm::vec3 normal(const PlaneRecord& p, const glm::vec3&) { return p.normal; }
};

template <class Kind>
void user_bounds(const RTCBoundsFunctionArguments* args) {
    const auto* records = static_cast<const typename Kind::Record*>(args->geometryUserPtr);
    *args->bounds_o = Kind::bounds(records[args->primID]);
}

// Ray i of an N-wide Embree ray (N = 1 for single rays, up to 16 for packets).
inline glm::vec3 origin(RTCRayN* rays, unsigned n, unsigned i) {
    return {RTCRayN_org_x(rays, n, i), RTCRayN_org_y(rays, n, i), RTCRayN_org_z(rays, n, i)};
}
inline glm::vec3 direction(RTCRayN* rays, unsigned n, unsigned i) {
    return {RTCRayN_dir_x(rays, n, i), RTCRayN_dir_y(rays, n, i), RTCRayN_dir_z(rays, n, i)};
}

template <class Kind>
void user_intersect(const RTCIntersectFunctionNArguments* args) {
    const auto& record =
        static_cast<const typename Kind::Record*>(args->geometryUserPtr)[args->primID];
    const unsigned n = args->N;
    RTCRayN* rays = RTCRayHitN_RayN(args->rayhit, n);
    RTCHitN* hits = RTCRayHitN_HitN(args->rayhit, n);
    for (unsigned i = 0; i < n; ++i) {
        if (args->valid[i] != -1) continue;
        const glm::vec3 o = origin(rays, n, i), d = direction(rays, n, i);
        float& t_far = RTCRayN_tfar(rays, n, i);
        const float t = Kind::hit(record, o, d, RTCRayN_tnear(rays, n, i), t_far);
        if (!(t == t)) continue;
        t_far = t;
        const glm::vec3 ng = Kind::normal(record, o + t * d);
        RTCHitN_Ng_x(hits, n, i) = ng.x;
        RTCHitN_Ng_y(hits, n, i) = ng.y;
        RTCHitN_Ng_z(hits, n, i) = ng.z;
        RTCHitN_u(hits, n, i) = 0.0f;
        RTCHitN_v(hits, n, i) = 0.0f;
        RTCHitN_primID(hits, n, i) = args->primID;
        RTCHitN_geomID(hits, n, i) = args->geomID;
        RTCHitN_instID(hits, n, i, 0) = args->context->instID[0];
    }
}

template <class Kind>
void user_occluded(const RTCOccludedFunctionNArguments* args) {
    const auto& record =
        static_cast<const typename Kind::Record*>(args->geometryUserPtr)[args->primID];
    const unsigned n = args->N;
    RTCRayN* rays = args->ray;
    for (unsigned i = 0; i < n; ++i) {
        if (args->valid[i] != -1) continue;
        float& t_far = RTCRayN_tfar(rays, n, i);
        const float t = Kind::hit(record, origin(rays, n, i), direction(rays, n, i),
                                  RTCRayN_tnear(rays, n, i), t_far);
        if (t == t) t_far = -std::numeric_limits<float>::infinity();
    }
}

// One user geometry with a primitive per record (records must stay where they are).
template <class Kind>
void attach_user_geometry(RTCDevice device, RTCScene scene, unsigned geom_id,
                          std::vector<typename Kind::Record>& records) {
    if (records.empty()) return;
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(records.size()));
    rtcSetGeometryUserData(g, records.data());
    rtcSetGeometryBoundsFunction(g, user_bounds<Kind>, nullptr);
    rtcSetGeometryIntersectFunction(g, user_intersect<Kind>);
    rtcSetGeometryOccludedFunction(g, user_occluded<Kind>);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(scene, g, geom_id);
    rtcReleaseGeometry(g);
}

// atan2(y, x) in [-pi, pi], within 1e-7 rad: the odd polynomial of Abramowitz and Stegun
// 4.4.49 (|error| <= 2e-8 on [0, 1]) at min / max of |x|, |y|, then the octant; one division and
// no branch the compiler must keep. The sphere's uv takes two per hit: std::atan2f and
// std::acosf made a sphere's surface() 5 to 10 times slower (4.6 -> 24 to 53 ns).
inline float fast_atan2(float y, float x) {
    constexpr float kHalfPi = 1.57079632679490f, kPi_ = 3.14159265358979f;
    const float ax = std::abs(x), ay = std::abs(y);
    const float hi = std::max(ax, ay), lo = std::min(ax, ay);
    const float t = hi > 0.0f ? lo / hi : 0.0f;  // in [0, 1]
    const float z = t * t;
    float p = 0.0028662257f;
    p = p * z - 0.0161657367f;
    p = p * z + 0.0429096138f;
    p = p * z - 0.0752896400f;
    p = p * z + 0.1065626393f;
    p = p * z - 0.1420889944f;
    p = p * z + 0.1999355085f;
    p = p * z - 0.3333314528f;
    float a = p * z * t + t;
    a = ay > ax ? kHalfPi - a : a;  // atan(hi / lo) = pi / 2 - atan(lo / hi)
    a = x < 0.0f ? kPi_ - a : a;
    return std::copysign(a, y);
}

inline glm::vec3 any_tangent(const glm::vec3& n) {
    glm::vec3 t, b;
    basis(n, t, b);
    return t;
}

// v's part perpendicular to the unit n, normalised; false where there is none to speak of.
inline bool orthogonal_unit(const glm::vec3& v, const glm::vec3& n, glm::vec3& out) {
    const glm::vec3 w = v - glm::dot(v, n) * n;
    const float len2 = glm::dot(w, w);
    if (!(len2 > 1e-12f * glm::dot(v, v)) || !std::isfinite(len2)) return false;
    out = w / std::sqrt(len2);
    return true;
}

QuadRecord quad_record(const glm::dvec3& corner, const glm::dvec3& edge_u, const glm::dvec3& edge_v,
                       int material, int light) {
    return {glm::vec3(corner), glm::vec3(edge_u),
            glm::vec3(edge_v), glm::vec3(glm::normalize(glm::cross(edge_u, edge_v))),
            material,          light};
}

}  // namespace

void record_device_error(void* user, RTCError code, const char* message) {
    auto* self = static_cast<EmbreeScene*>(user);
    std::lock_guard<std::mutex> lock(self->errors_mutex_);
    self->errors_.push_back(
        fmt::format("Embree: {}: {}", error_name(code), message ? message : ""));
}

std::string EmbreeScene::errors() const {
    std::lock_guard<std::mutex> lock(errors_mutex_);
    std::string all;
    for (const std::string& e : errors_) all += (all.empty() ? "" : "; ") + e;
    return all;
}

EmbreeScene::~EmbreeScene() {
    if (scene_) rtcReleaseScene(scene_);
    for (RTCScene s : mesh_scenes_) rtcReleaseScene(s);
    if (device_) rtcReleaseDevice(device_);
}

tl::expected<std::unique_ptr<EmbreeScene>, std::string> EmbreeScene::build(const Scene& scene,
                                                                           int threads) {
    std::unique_ptr<EmbreeScene> es(new EmbreeScene());
    const std::string config = threads > 0 ? fmt::format("threads={}", threads) : std::string();
    es->device_ = rtcNewDevice(config.c_str());
    if (!es->device_)
        return tl::unexpected(fmt::format("Embree: cannot create a device: {}",
                                          error_name(rtcGetDeviceError(nullptr))));
    rtcSetDeviceErrorFunction(es->device_, record_device_error, es.get());
    es->scene_ = rtcNewScene(es->device_);

    // Records: shapes first, then the lights that are surfaces.
    for (const Shape& shape : scene.shapes) {
        if (const auto* s = std::get_if<SphereShape>(&shape)) {
            es->spheres.push_back(
                {glm::vec3(s->center), static_cast<float>(s->radius), s->material, -1});
        } else if (const auto* q = std::get_if<QuadShape>(&shape)) {
            es->quads.push_back(quad_record(q->corner, q->edge_u, q->edge_v, q->material, -1));
        } else if (const auto* p = std::get_if<PlaneShape>(&shape)) {
            es->planes.push_back({glm::vec3(p->point), glm::vec3(p->normal), p->material});
        }
    }
    for (size_t i = 0; i < scene.lights.size(); ++i) {
        const int light = static_cast<int>(i);
        if (const auto* s = std::get_if<SphereLight>(&scene.lights[i])) {
            es->spheres.push_back({glm::vec3(s->center), static_cast<float>(s->radius), -1, light});
        } else if (const auto* q = std::get_if<QuadLight>(&scene.lights[i])) {
            es->quads.push_back(quad_record(q->corner, q->edge_u, q->edge_v, -1, light));
        }
    }

    RTCDevice device = es->device_;
    attach_user_geometry<SphereKind>(device, es->scene_, kSphereGeometry, es->spheres);
    if (!es->quads.empty()) {
        RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_QUAD);
        auto* vertices = static_cast<float*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                    3 * sizeof(float), 4 * es->quads.size()));
        auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
            g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT4, 4 * sizeof(unsigned), es->quads.size()));
        if (vertices && indices) {
            for (size_t i = 0; i < es->quads.size(); ++i) {
                const QuadRecord& q = es->quads[i];
                const glm::vec3 corners[4] = {q.corner, q.corner + q.edge_u,
                                              q.corner + q.edge_u + q.edge_v, q.corner + q.edge_v};
                for (int k = 0; k < 4; ++k)
                    for (int a = 0; a < 3; ++a) vertices[12 * i + 3 * k + a] = corners[k][a];
                for (int k = 0; k < 4; ++k) indices[4 * i + k] = static_cast<unsigned>(4 * i + k);
            }
        }
        rtcCommitGeometry(g);
        rtcAttachGeometryByID(es->scene_, g, kQuadGeometry);
        rtcReleaseGeometry(g);
    }
    attach_user_geometry<PlaneKind>(device, es->scene_, kPlaneGeometry, es->planes);

    // Meshes: one triangle scene per OBJ file, instanced once per shape that uses it.
    for (const TriangleMesh& mesh : scene.meshes) {
        RTCScene ms = rtcNewScene(device);
        rtcSetSceneBuildQuality(ms, RTC_BUILD_QUALITY_HIGH);
        RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
        rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_HIGH);
        auto* vertices = static_cast<float*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                    3 * sizeof(float), mesh.positions.size()));
        auto* indices = static_cast<unsigned*>(
            rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                    3 * sizeof(unsigned), mesh.triangles.size()));
        if (vertices && indices) {
            for (size_t i = 0; i < mesh.positions.size(); ++i)
                for (int a = 0; a < 3; ++a) vertices[3 * i + a] = mesh.positions[i][a];
            for (size_t i = 0; i < mesh.triangles.size(); ++i)
                for (int a = 0; a < 3; ++a) indices[3 * i + a] = mesh.triangles[i][a];
        }
        rtcCommitGeometry(g);
        rtcAttachGeometry(ms, g);
        rtcReleaseGeometry(g);
        rtcCommitScene(ms);
        es->mesh_scenes_.push_back(ms);
    }
    unsigned next_instance = kFirstInstance;
    for (const Shape& shape : scene.shapes) {
        const auto* m = std::get_if<MeshShape>(&shape);
        if (!m) continue;
        RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
        rtcSetGeometryInstancedScene(g, es->mesh_scenes_[m->mesh]);
        float xfm[12];  // 3x4, column major: the linear part's columns, then the translation
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 3; ++r)
                xfm[3 * c + r] = static_cast<float>(m->scene_from_mesh[c][r]);
        rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
        rtcCommitGeometry(g);
        rtcAttachGeometryByID(es->scene_, g, next_instance++);
        rtcReleaseGeometry(g);
        const glm::dmat3 linear(m->scene_from_mesh);
        es->instances.push_back({&scene.meshes[m->mesh], m->material,
                                 m->group_material.empty() ? nullptr : &m->group_material,
                                 glm::mat3(glm::transpose(glm::inverse(linear))),
                                 glm::mat3(linear)});
    }
    rtcCommitScene(es->scene_);
    if (std::string e = es->errors(); !e.empty()) return tl::unexpected(e);
    return es;
}

SurfaceHit EmbreeScene::surface(const glm::vec3& o, const glm::vec3& d, float t, unsigned geom_id,
                                unsigned prim_id, unsigned inst_id, float u, float v) const {
    SurfaceHit h;
    h.p = o + t * d;
    if (inst_id != RTC_INVALID_GEOMETRY_ID) {
        const InstanceRecord& inst = instances[inst_id - kFirstInstance];
        const TriangleMesh& mesh = *inst.mesh;
        const glm::uvec3 tri = mesh.triangles[prim_id];
        const glm::vec3 a = mesh.positions[tri.x], b = mesh.positions[tri.y],
                        c = mesh.positions[tri.z];
        h.n_geometric = glm::normalize(inst.normal_to_scene * glm::cross(b - a, c - a));
        // barycentric interpolation: Embree's p = (1 - u - v) a + u b + v c
        const glm::vec3 n = (1.0f - u - v) * mesh.normals[tri.x] + u * mesh.normals[tri.y] +
                            v * mesh.normals[tri.z];
        const glm::vec3 ns = inst.normal_to_scene * n;
        const float len = glm::length(ns);
        h.n_shading = len > 0.0f ? ns / len : h.n_geometric;
        h.material = inst.group_material ? (*inst.group_material)[mesh.triangle_group[prim_id]]
                                         : inst.material;
        if (mesh.uvs.empty()) {
            h.dpdu = any_tangent(h.n_shading);
            return h;
        }
        const glm::vec2 ta = mesh.uvs[tri.x], tb = mesh.uvs[tri.y], tc = mesh.uvs[tri.z];
        h.uv = (1.0f - u - v) * ta + u * tb + v * tc;
        // dp/du, dp/dv of the triangle: [e1 e2] = [dpdu dpdv] [d1 d2], solved by Cramer's rule
        // (times det, whose sign is kept)
        const glm::vec2 d1 = tb - ta, d2 = tc - ta;
        const glm::vec3 e1 = b - a, e2 = c - a;
        const float det = d1.x * d2.y - d1.y * d2.x;
        const float s = det < 0.0f ? -1.0f : 1.0f;
        const glm::vec3 dpdu = inst.tangent_to_scene * (s * (d2.y * e1 - d1.y * e2));
        const glm::vec3 dpdv = inst.tangent_to_scene * (s * (d1.x * e2 - d2.x * e1));
        if (det != 0.0f && orthogonal_unit(dpdu, h.n_shading, h.dpdu)) {
            h.bitangent_sign =
                glm::dot(glm::cross(h.n_shading, h.dpdu), dpdv) < 0.0f ? -1.0f : 1.0f;
        } else {
            h.dpdu = any_tangent(h.n_shading);  // degenerate uvs
        }
        return h;
    }
    switch (geom_id) {
        case kSphereGeometry: {
            const SphereRecord& s = spheres[prim_id];
            const glm::vec3 n = glm::normalize(h.p - s.center);
            h.p = s.center + s.radius * n;  // back onto the surface: better offsets
            h.n_geometric = h.n_shading = n;
            if (!sphere_texture_coordinates) {
                h.dpdu = any_tangent(n);
            } else {
                // theta = atan2(sin, cos), not acos(n.y): accurate near the poles too
                const float sin_theta = std::sqrt(n.x * n.x + n.z * n.z);
                h.uv = glm::vec2(0.5f + fast_atan2(n.x, n.z) * (0.5f / kPi),
                                 1.0f - fast_atan2(sin_theta, n.y) * (1.0f / kPi));
                h.dpdu = sin_theta > 1e-6f ? glm::vec3(n.z, 0.0f, -n.x) * (1.0f / sin_theta)
                                           : any_tangent(n);
            }
            h.material = s.material;
            h.light = s.light;
            break;
        }
        case kQuadGeometry: {
            const QuadRecord& q = quads[prim_id];
            h.n_geometric = h.n_shading = q.normal;
            h.uv = glm::vec2(u, v);  // Embree's quad parameters: p = corner + u edge_u + v edge_v
            h.dpdu = glm::normalize(q.edge_u);
            h.material = q.material;
            h.light = q.light;
            break;
        }
        case kPlaneGeometry: {
            const PlaneRecord& p = planes[prim_id];
            h.n_geometric = h.n_shading = p.normal;
            glm::vec3 axis_u, axis_v;
            basis(p.normal, axis_u, axis_v);
            const glm::vec3 r = h.p - p.point;
            h.uv = glm::vec2(glm::dot(r, axis_u), glm::dot(r, axis_v));
            h.dpdu = axis_u;
            h.material = p.material;
            break;
        }
        default:
            break;
    }
    return h;
}

}  // namespace lensbake::render
