#include "render/scene/mesh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <optional>
#include <string_view>
#include <unordered_map>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "common/config/input_file.h"
#include "common/config/printable.h"
#include "render/scene/text_fields.h"

namespace lensbake::render {

namespace {

using text::parse_float;
using text::split_fields;

// --- reading the text ---------------------------------------------------------------------------

struct Corner {
    std::int64_t position = 0;   // 0-based, resolved; checked against the count at the end
    std::int64_t normal = -1;    // -1: none
    std::int64_t texcoord = -1;  // -1: none
};

struct Face {
    std::size_t first = 0;  // into ObjData::corners
    std::size_t count = 0;
    std::size_t line = 0;
    std::uint32_t group = 0;  // into ObjData::groups
};

struct ObjData {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<glm::vec2> texcoords;  // (u, v); a third coordinate w is dropped
    std::vector<Corner> corners;
    std::vector<Face> faces;
    std::vector<std::string> groups{""};      // usemtl names; "" before the first
    std::vector<std::size_t> group_lines{0};  // the line of each name's first usemtl
    std::vector<std::pair<std::string, std::size_t>> libraries;  // mtllib files and lines
    bool usemtl = false;
    std::uint32_t group = 0;
};

std::optional<std::int64_t> parse_index(std::string_view field) {
    if (!field.empty() && field.front() == '+') field.remove_prefix(1);
    std::int64_t value = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (ec != std::errc() || end != field.data() + field.size()) return std::nullopt;
    return value;
}

// An OBJ index (1-based, or negative: relative to the `count` elements defined so far) as a
// 0-based one; nullopt for 0 or below the first element. Positive indices are checked against
// the final count later (a file may list its faces before its vertices).
std::optional<std::int64_t> resolve_index(std::int64_t index, std::size_t count) {
    if (index > 0) return index - 1;
    if (index < 0 && -index <= static_cast<std::int64_t>(count))
        return static_cast<std::int64_t>(count) + index;
    return std::nullopt;
}

tl::expected<ObjData, std::string> parse_obj(std::string_view text, const std::string& path) {
    ObjData obj;
    std::vector<std::string_view> fields;
    std::size_t line_number = 0;
    std::size_t at = 0;
    std::string_view line;
    while (text::next_line(text, at, line_number, line)) {
        split_fields(line, fields);
        if (fields.empty()) continue;
        const auto fail = [&](std::string message) {
            return tl::unexpected(fmt::format("{}:{}: {}", path, line_number, message));
        };
        const std::string_view keyword = fields[0];
        const std::size_t values = fields.size() - 1;
        const auto numbers = [&](std::string_view what, std::size_t n,
                                 float* out) -> tl::expected<void, std::string> {
            for (std::size_t k = 0; k < n; ++k) {
                const auto v = parse_float(fields[k + 1]);
                if (!v)
                    return fail(fmt::format("{} field {}: '{}' is not a finite number", what, k + 1,
                                            config::printable(fields[k + 1])));
                if (out) out[k] = *v;
            }
            return {};
        };
        if (keyword == "v") {
            // x y z, optionally w (rational curves) or r g b (a common vertex colour extension)
            if (values != 3 && values != 4 && values != 6)
                return fail(fmt::format("a vertex (v) needs x y z, got {} field{}", values,
                                        values == 1 ? "" : "s"));
            float xyz[3];
            if (auto ok = numbers("vertex", 3, xyz); !ok) return tl::unexpected(ok.error());
            if (auto ok = numbers("vertex", values, nullptr); !ok)
                return tl::unexpected(ok.error());
            obj.positions.emplace_back(xyz[0], xyz[1], xyz[2]);
        } else if (keyword == "vn") {
            if (values != 3)
                return fail(fmt::format("a normal (vn) needs x y z, got {} field{}", values,
                                        values == 1 ? "" : "s"));
            float xyz[3];
            if (auto ok = numbers("normal", 3, xyz); !ok) return tl::unexpected(ok.error());
            obj.normals.emplace_back(xyz[0], xyz[1], xyz[2]);
        } else if (keyword == "vt") {
            if (values < 1 || values > 3)
                return fail(
                    fmt::format("a texture coordinate (vt) needs 1 to 3 numbers, got {}", values));
            float uvw[3] = {0.0f, 0.0f, 0.0f};  // v defaults to 0 (as w does)
            if (auto ok = numbers("texture coordinate", values, uvw); !ok)
                return tl::unexpected(ok.error());
            obj.texcoords.emplace_back(uvw[0], uvw[1]);
        } else if (keyword == "f") {
            if (values < 3)
                return fail(fmt::format("a face (f) needs at least 3 vertices, got {}", values));
            Face face{obj.corners.size(), values, line_number, obj.group};
            for (std::size_t k = 1; k <= values; ++k) {
                // v, v/vt, v//vn or v/vt/vn
                const std::string_view ref = fields[k];
                const std::size_t slash1 = ref.find('/');
                const std::size_t slash2 =
                    slash1 == std::string_view::npos ? slash1 : ref.find('/', slash1 + 1);
                const std::string_view v = ref.substr(0, slash1);
                const std::string_view vt =
                    slash1 == std::string_view::npos
                        ? std::string_view()
                        : ref.substr(slash1 + 1, slash2 == std::string_view::npos
                                                     ? std::string_view::npos
                                                     : slash2 - slash1 - 1);
                const std::string_view vn =
                    slash2 == std::string_view::npos ? std::string_view() : ref.substr(slash2 + 1);
                const auto bad = [&](std::string_view why) {
                    return fail(
                        fmt::format("face vertex {}: '{}' {}", k, config::printable(ref), why));
                };
                if (vn.find('/') != std::string_view::npos)
                    return bad("is not v, v/vt, v//vn or v/vt/vn");
                const auto iv = parse_index(v);
                if (!iv) return bad("has no integer vertex index");
                Corner corner;
                const auto p = resolve_index(*iv, obj.positions.size());
                if (!p)
                    return bad(
                        fmt::format("refers to vertex {} ({} defined so far; indices "
                                    "start at 1, negative ones count back)",
                                    *iv, obj.positions.size()));
                corner.position = *p;
                if (slash1 != std::string_view::npos && !vt.empty()) {
                    const auto it = parse_index(vt);
                    if (!it) return bad("has a texture index that is not an integer");
                    const auto t = resolve_index(*it, obj.texcoords.size());
                    if (!t || static_cast<std::size_t>(*t) >= obj.texcoords.size())
                        return bad(fmt::format("refers to texture coordinate {} ({} defined)", *it,
                                               obj.texcoords.size()));
                    corner.texcoord = *t;
                }
                if (slash2 != std::string_view::npos) {
                    const auto in = parse_index(vn);
                    if (!in) return bad("has a normal index that is not an integer");
                    const auto n = resolve_index(*in, obj.normals.size());
                    if (!n || static_cast<std::size_t>(*n) >= obj.normals.size())
                        return bad(fmt::format("refers to normal {} ({} defined)", *in,
                                               obj.normals.size()));
                    corner.normal = *n;
                }
                obj.corners.push_back(corner);
            }
            obj.faces.push_back(face);
        } else if (keyword == "usemtl") {
            if (values < 1) return fail("usemtl needs a material name");
            std::string name(line.substr(static_cast<std::size_t>(fields[1].data() - line.data())));
            while (!name.empty() && text::is_space(name.back())) name.pop_back();
            obj.usemtl = true;
            const auto known = std::find(obj.groups.begin(), obj.groups.end(), name);
            obj.group = static_cast<std::uint32_t>(known - obj.groups.begin());
            if (known == obj.groups.end()) {
                obj.groups.push_back(name);
                obj.group_lines.push_back(line_number);
            }
        } else if (keyword == "mtllib") {
            if (values < 1) return fail("mtllib needs a file name");
            for (std::size_t k = 1; k <= values; ++k)
                obj.libraries.emplace_back(std::string(fields[k]), line_number);
        }
        // anything else (o, g, s, l, p, free-form geometry) carries no triangles
    }
    // positive indices may point forward (to vertices listed after the face)
    for (const Face& face : obj.faces)
        for (std::size_t k = 0; k < face.count; ++k) {
            const std::int64_t p = obj.corners[face.first + k].position;
            if (p >= static_cast<std::int64_t>(obj.positions.size()))
                return tl::unexpected(
                    fmt::format("{}:{}: face vertex {}: refers to vertex {} (the file has {})",
                                path, face.line, k + 1, p + 1, obj.positions.size()));
        }
    if (obj.positions.size() > std::numeric_limits<std::uint32_t>::max())
        return tl::unexpected(fmt::format("{}: more than 2^32 - 1 vertices", path));
    return obj;
}

// A mesh vertex: a position with its normal and uv (0 where the mesh has none).
struct VertexKey {
    std::uint32_t position = 0, normal = 0, texcoord = 0;
    bool operator==(const VertexKey&) const = default;
};

struct VertexKeyHash {
    std::size_t operator()(const VertexKey& k) const {
        std::uint64_t h = (std::uint64_t{k.position} << 32) | k.normal;
        h ^= (std::uint64_t{k.texcoord} + 0x9e3779b97f4a7c15ull) * 0xbf58476d1ce4e5b9ull;
        return static_cast<std::size_t>(h ^ (h >> 31));
    }
};

// --- triangulation ------------------------------------------------------------------------------

// The face's vertices projected onto the plane of its Newell normal (the area-weighted normal
// of a polygon, defined for non-planar ones too).
std::vector<glm::dvec2> project_face(const std::vector<glm::dvec3>& p) {
    glm::dvec3 n(0.0);
    for (std::size_t i = 0; i < p.size(); ++i) {
        const glm::dvec3& a = p[i];
        const glm::dvec3& b = p[(i + 1) % p.size()];
        n += glm::dvec3((a.y - b.y) * (a.z + b.z), (a.z - b.z) * (a.x + b.x),
                        (a.x - b.x) * (a.y + b.y));
    }
    // drop the axis the normal is most aligned with; keep the orientation
    const glm::dvec3 m = glm::abs(n);
    const int drop = m.x >= m.y && m.x >= m.z ? 0 : (m.y >= m.z ? 1 : 2);
    const int u = (drop + 1) % 3, v = (drop + 2) % 3;
    const double sign = n[drop] < 0.0 ? -1.0 : 1.0;
    std::vector<glm::dvec2> q(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) q[i] = glm::dvec2(p[i][u], sign * p[i][v]);
    return q;
}

double cross2(const glm::dvec2& a, const glm::dvec2& b, const glm::dvec2& c) {
    return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

// Convex (after projection): every turn the same way, and the boundary turns once around (a
// pentagram turns the same way at every vertex, but twice around). Linear time. A turn within
// the rounding of float positions counts as straight: a circle of 200 000 vertices stored as
// floats wobbles by more than it turns.
bool is_convex(const std::vector<glm::dvec2>& q) {
    const std::size_t n = q.size();
    double scale = 0.0;
    for (const glm::dvec2& p : q) scale = std::max({scale, std::abs(p.x), std::abs(p.y)});
    const double noise = 4.0 * std::numeric_limits<float>::epsilon() * scale;
    bool left = false, right = false;
    double turning = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const glm::dvec2 e0 = q[(i + 1) % n] - q[i];
        const glm::dvec2 e1 = q[(i + 2) % n] - q[(i + 1) % n];
        const double c = e0.x * e1.y - e0.y * e1.x;
        // the cross product moves by about |e| * noise when a vertex moves by noise
        const double tolerance = noise * (glm::length(e0) + glm::length(e1));
        left |= c > tolerance;
        right |= c < -tolerance;
        turning += std::atan2(c, glm::dot(e0, e1));
    }
    return !(left && right) && std::abs(turning) < 3.0 * std::numbers::pi;
}

// Ear clipping of a simple polygon (q counterclockwise), quadratic to cubic time: only for
// faces of at most kMaxConcaveFaceVertices. Emits corner index triples (into the face).
void clip_ears(const std::vector<glm::dvec2>& q, std::vector<glm::uvec3>& out) {
    const std::size_t n = q.size();
    std::vector<std::uint32_t> prev(n), next(n);
    for (std::size_t i = 0; i < n; ++i) {
        prev[i] = static_cast<std::uint32_t>((i + n - 1) % n);
        next[i] = static_cast<std::uint32_t>((i + 1) % n);
    }
    const auto inside = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t p) {
        return cross2(q[a], q[b], q[p]) > 0.0 && cross2(q[b], q[c], q[p]) > 0.0 &&
               cross2(q[c], q[a], q[p]) > 0.0;
    };
    std::uint32_t v = 0;
    for (std::size_t left = n; left > 3; --left) {
        std::uint32_t ear = v;
        bool found = false;
        for (std::size_t tries = 0; tries < left && !found; ++tries, ear = next[ear]) {
            const std::uint32_t a = prev[ear], c = next[ear];
            if (!(cross2(q[a], q[ear], q[c]) > 0.0)) continue;  // reflex or flat
            bool empty = true;
            for (std::uint32_t p = next[c]; p != a && empty; p = next[p])
                empty = !inside(a, ear, c, p);
            if (empty) {
                found = true;
                break;
            }
        }
        if (!found) ear = v;  // degenerate (self-touching): clip anyway, so that it ends
        out.emplace_back(prev[ear], ear, next[ear]);
        next[prev[ear]] = next[ear];
        prev[next[ear]] = prev[ear];
        v = next[ear];
    }
    out.emplace_back(prev[v], v, next[v]);
}

}  // namespace

tl::expected<void, std::string> triangulate_face(const std::vector<glm::dvec3>& p,
                                                 std::vector<glm::uvec3>& out) {
    out.clear();
    const auto n = static_cast<std::uint32_t>(p.size());
    if (n == 3) {
        out.emplace_back(0, 1, 2);
    } else if (n == 4) {
        // split along the shorter diagonal (as tinyobjloader, which this project used before)
        const glm::dvec3 e02 = p[2] - p[0], e13 = p[3] - p[1];
        if (glm::dot(e02, e02) < glm::dot(e13, e13))
            out.emplace_back(0, 1, 2), out.emplace_back(0, 2, 3);
        else
            out.emplace_back(0, 1, 3), out.emplace_back(1, 2, 3);
    } else {
        std::vector<glm::dvec2> q = project_face(p);
        if (is_convex(q)) {
            for (std::uint32_t k = 1; k + 1 < n; ++k) out.emplace_back(0, k, k + 1);  // a fan
            return {};
        }
        if (n > kMaxConcaveFaceVertices)
            return tl::unexpected(fmt::format(
                "a face of {} vertices that is not convex (at most {} are triangulated; "
                "triangulate it in the modelling tool)",
                n, kMaxConcaveFaceVertices));
        double area2 = 0.0;
        for (std::uint32_t i = 0; i < n; ++i)
            area2 += q[i].x * q[(i + 1) % n].y - q[(i + 1) % n].x * q[i].y;
        if (area2 < 0.0)
            for (glm::dvec2& point : q) point.y = -point.y;  // counterclockwise for clip_ears
        clip_ears(q, out);
    }
    return {};
}

glm::vec3 unit_normal(const glm::vec3& n) {
    const float len = glm::length(n);
    if (len > 0.0f && std::isfinite(len)) {
        const glm::vec3 u = n / len;
        if (std::abs(glm::dot(u, u) - 1.0f) < 1e-4f) return u;
    }
    const glm::dvec3 d(n);
    const double dlen = glm::length(d);
    if (!(dlen > 0.0) || !std::isfinite(dlen)) return glm::vec3(0.0f, 0.0f, 1.0f);
    return glm::vec3(d / dlen);
}

void compute_vertex_normals(TriangleMesh& mesh) {
    mesh.normals.assign(mesh.positions.size(), glm::vec3(0.0f));
    for (const glm::uvec3& t : mesh.triangles) {
        const glm::vec3 a = mesh.positions[t.x], b = mesh.positions[t.y], c = mesh.positions[t.z];
        const glm::vec3 n = glm::cross(b - a, c - a);  // length = twice the area: area weighting
        mesh.normals[t.x] += n;
        mesh.normals[t.y] += n;
        mesh.normals[t.z] += n;
    }
    for (glm::vec3& n : mesh.normals) n = unit_normal(n);  // (0, 0, 1): unused, degenerate
    mesh.normals_from_file = false;
}

namespace {

// The OBJ file's material libraries (beside it), and every usemtl name checked against them;
// the first problem is kept in mesh.material_problem, not returned: only a shape that takes its
// materials from the file needs them.
void read_materials(const ObjData& obj, const std::string& path, TriangleMesh& mesh) {
    const std::filesystem::path folder = std::filesystem::path(path).parent_path();
    const auto problem = [&](std::string message) {
        if (mesh.material_problem.empty()) mesh.material_problem = std::move(message);
    };
    for (const auto& [file, line] : obj.libraries) {
        const std::filesystem::path lib = folder / file;
        auto loaded = load_mtl(lib.string());
        if (!loaded) {
            problem(fmt::format("{}:{}: mtllib {}: {}", path, line, config::printable(file),
                                loaded.error()));
            continue;
        }
        for (MtlMaterial& m : loaded->materials) mesh.materials.push_back(std::move(m));
        for (std::string& n : loaded->notes) mesh.material_notes.push_back(std::move(n));
    }
    for (std::size_t g = 1; g < obj.groups.size(); ++g) {
        const bool defined =
            std::any_of(mesh.materials.begin(), mesh.materials.end(),
                        [&](const MtlMaterial& m) { return m.name == obj.groups[g]; });
        if (!defined)
            problem(fmt::format("{}:{}: usemtl {}: no material library of this file defines it{}",
                                path, obj.group_lines[g], config::printable(obj.groups[g]),
                                obj.libraries.empty() ? " (it has no mtllib)" : ""));
    }
}

}  // namespace

tl::expected<TriangleMesh, std::string> load_obj(const std::string& path) {
    const auto text = config::read_input_file(path, config::kMaxMeshFileBytes, "mesh file");
    if (!text) return tl::unexpected(text.error());
    auto parsed = parse_obj(*text, path);
    if (!parsed) return tl::unexpected(parsed.error());
    const ObjData& obj = *parsed;

    // Do all face corners carry normals, texture coordinates? Only then are they used.
    bool all_normals = !obj.corners.empty();
    bool all_uvs = !obj.corners.empty();
    for (const Corner& c : obj.corners) {
        all_normals = all_normals && c.normal >= 0;
        all_uvs = all_uvs && c.texcoord >= 0;
    }
    // Vertices are split where one position carries different normals or uvs; without either,
    // a vertex is a position.
    const bool split = all_normals || all_uvs;

    TriangleMesh mesh;
    mesh.path = path;
    std::unordered_map<VertexKey, std::uint32_t, VertexKeyHash> vertex_of;
    std::vector<std::uint32_t> position_of;  // split: each vertex's position in the file
    if (!split) mesh.positions = obj.positions;
    const auto vertex = [&](const Corner& c) -> std::uint32_t {
        if (!split) return static_cast<std::uint32_t>(c.position);
        // one mesh vertex per distinct (position, normal, uv) triple
        const VertexKey key{static_cast<std::uint32_t>(c.position),
                            all_normals ? static_cast<std::uint32_t>(c.normal) : 0u,
                            all_uvs ? static_cast<std::uint32_t>(c.texcoord) : 0u};
        auto [it, inserted] =
            vertex_of.emplace(key, static_cast<std::uint32_t>(mesh.positions.size()));
        if (inserted) {
            mesh.positions.push_back(obj.positions[static_cast<std::size_t>(c.position)]);
            position_of.push_back(key.position);
            if (all_normals)
                mesh.normals.push_back(
                    unit_normal(obj.normals[static_cast<std::size_t>(c.normal)]));
            if (all_uvs) mesh.uvs.push_back(obj.texcoords[static_cast<std::size_t>(c.texcoord)]);
        }
        return it->second;
    };
    std::vector<glm::dvec3> points;
    std::vector<glm::uvec3> triangles;
    for (const Face& face : obj.faces) {
        points.resize(face.count);
        for (std::size_t k = 0; k < face.count; ++k)
            points[k] = glm::dvec3(
                obj.positions[static_cast<std::size_t>(obj.corners[face.first + k].position)]);
        if (auto ok = triangulate_face(points, triangles); !ok)
            return tl::unexpected(fmt::format("{}:{}: {}", path, face.line, ok.error()));
        for (const glm::uvec3& t : triangles)
            mesh.triangles.emplace_back(vertex(obj.corners[face.first + t.x]),
                                        vertex(obj.corners[face.first + t.y]),
                                        vertex(obj.corners[face.first + t.z]));
        if (obj.usemtl) mesh.triangle_group.resize(mesh.triangles.size(), face.group);
    }
    if (obj.usemtl) {
        mesh.groups = obj.groups;
        read_materials(obj, path, mesh);
    }
    if (mesh.triangles.empty()) return tl::unexpected(fmt::format("{}: no triangles", path));
    if (all_normals) {
        mesh.normals_from_file = true;
    } else if (!split) {
        compute_vertex_normals(mesh);
    } else {
        // Vertices split for their uvs alone share their position's normal: a seam in the
        // texture is no crease in the shading.
        TriangleMesh shape;
        shape.positions = obj.positions;
        shape.triangles.reserve(mesh.triangles.size());
        for (const glm::uvec3& t : mesh.triangles)
            shape.triangles.emplace_back(position_of[t.x], position_of[t.y], position_of[t.z]);
        compute_vertex_normals(shape);
        mesh.normals.resize(mesh.positions.size());
        for (std::size_t v = 0; v < mesh.positions.size(); ++v)
            mesh.normals[v] = shape.normals[position_of[v]];
    }
    return mesh;
}

}  // namespace lensbake::render
