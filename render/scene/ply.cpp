#include "render/scene/ply.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include <assimp/mesh.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>
#include <assimp/Importer.hpp>
#include <glm/geometric.hpp>

#include "common/config/input_file.h"
#include "common/config/printable.h"
#include "render/scene/text_fields.h"

namespace lensbake::render {

namespace {

// --- the header, read and checked before Assimp reads the file ----------------------------------

// PLY's scalar types.
struct ScalarType {
    std::string_view name;
    int size;
    bool floating;
    bool is_signed;
};

const ScalarType* scalar_type(std::string_view name) {
    static constexpr std::array<ScalarType, 16> kTypes{{
        {"char", 1, false, true},
        {"uchar", 1, false, false},
        {"int8", 1, false, true},
        {"uint8", 1, false, false},
        {"short", 2, false, true},
        {"ushort", 2, false, false},
        {"int16", 2, false, true},
        {"uint16", 2, false, false},
        {"int", 4, false, true},
        {"uint", 4, false, false},
        {"int32", 4, false, true},
        {"uint32", 4, false, false},
        {"float", 4, true, true},
        {"float32", 4, true, true},
        {"double", 8, true, true},
        {"float64", 8, true, true},
    }};
    for (const ScalarType& t : kTypes)
        if (t.name == name) return &t;
    return nullptr;
}

struct PlyProperty {
    std::string name;
    const ScalarType* type = nullptr;   // a scalar's type, or a list's item type
    const ScalarType* count = nullptr;  // a list's count type; nullptr: a scalar
};

struct PlyElement {
    std::string name;
    std::uint64_t count = 0;
    std::size_t line = 0;
    std::vector<PlyProperty> properties;
    bool has(std::string_view property) const {
        return std::any_of(properties.begin(), properties.end(),
                           [&](const PlyProperty& p) { return p.name == property && !p.count; });
    }
};

enum class PlyFormat { ascii, little_endian, big_endian };

struct PlyHeader {
    PlyFormat format = PlyFormat::ascii;
    std::vector<PlyElement> elements;
    std::size_t body = 0;  // the offset of the first byte after end_header
    std::size_t lines = 0;
};

bool is_index_list(const PlyProperty& p) {
    return p.count && (p.name == "vertex_indices" || p.name == "vertex_index");
}

std::string at(const std::string& path, std::size_t line) {
    return line ? fmt::format("{}:{}", path, line) : path;
}

tl::expected<PlyHeader, std::string> read_header(std::string_view bytes, const std::string& path) {
    const auto fail = [&](std::size_t line, std::string message) {
        return tl::unexpected(fmt::format("{}: {}", at(path, line), message));
    };
    PlyHeader h;
    std::string_view rest = bytes;
    bool format = false;
    bool ended = false;
    std::vector<std::string_view> fields;
    while (!ended) {
        const std::size_t end = rest.find('\n');
        if (end == std::string_view::npos) {
            if (h.lines == 0) return fail(0, "not a PLY file (its first line is not \"ply\")");
            return fail(0, "the header has no end_header line");
        }
        std::string_view line = rest.substr(0, end);
        rest.remove_prefix(end + 1);
        ++h.lines;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (h.lines == 1) {
            if (line != "ply") return fail(0, "not a PLY file (its first line is not \"ply\")");
            continue;
        }
        text::split_fields(line, fields);
        if (fields.empty()) continue;
        const std::string_view keyword = fields[0];
        if (keyword == "comment" || keyword == "obj_info") continue;
        if (keyword == "end_header") {
            ended = true;
        } else if (keyword == "format") {
            if (fields.size() != 3 || fields[2] != "1.0")
                return fail(h.lines,
                            "expected \"format ascii|binary_little_endian|"
                            "binary_big_endian 1.0\"");
            if (fields[1] == "binary_little_endian")
                h.format = PlyFormat::little_endian;
            else if (fields[1] == "binary_big_endian")
                h.format = PlyFormat::big_endian;
            else if (fields[1] != "ascii")
                return fail(h.lines,
                            fmt::format("unknown format {}", config::printable(fields[1])));
            format = true;
        } else if (keyword == "element") {
            std::uint64_t count = 0;
            if (fields.size() != 3 ||
                std::from_chars(fields[2].data(), fields[2].data() + fields[2].size(), count).ptr !=
                    fields[2].data() + fields[2].size())
                return fail(h.lines, "expected \"element NAME COUNT\"");
            if (count > kMaxPlyElementCount)
                return fail(h.lines,
                            fmt::format("element {}: {} is more than the {} elements lensbake "
                                        "reads",
                                        config::printable(fields[1]), count, kMaxPlyElementCount));
            h.elements.push_back({std::string(fields[1]), count, h.lines, {}});
        } else if (keyword == "property") {
            if (h.elements.empty()) return fail(h.lines, "a property before any element");
            PlyProperty p;
            if (fields.size() == 5 && fields[1] == "list") {
                p = {std::string(fields[4]), scalar_type(fields[3]), scalar_type(fields[2])};
                if (!p.count || p.count->floating || !p.type || p.type->floating)
                    return fail(h.lines, "a list property needs integer count and item types");
            } else if (fields.size() == 3 && scalar_type(fields[1])) {
                p = {std::string(fields[2]), scalar_type(fields[1]), nullptr};
            } else {
                return fail(h.lines,
                            "expected \"property TYPE NAME\" or \"property list "
                            "COUNT_TYPE ITEM_TYPE NAME\" with PLY's types");
            }
            h.elements.back().properties.push_back(std::move(p));
        } else {
            return fail(h.lines, fmt::format("unknown header line {}", config::printable(keyword)));
        }
    }
    if (!format) return fail(0, "the header has no format line");
    h.body = bytes.size() - rest.size();
    return h;
}

// Walks the body as the header describes it, without keeping anything: every value present
// (and, in ASCII, a number), every face index naming a vertex. What Assimp reads after this
// holds together; its loader does not check all of it (a truncated file reached an assertion).
class BodyWalk {
public:
    BodyWalk(std::string_view bytes, const PlyHeader& h, const std::string& path)
        : bytes_(bytes), h_(h), path_(path), pos_(h.body), line_(h.lines + 1) {}

    tl::expected<void, std::string> run() {
        std::uint64_t vertices = 0;
        for (const PlyElement& e : h_.elements)
            if (e.name == "vertex") vertices = e.count;
        for (const PlyElement& e : h_.elements) {
            for (std::uint64_t i = 0; i < e.count; ++i) {
                for (const PlyProperty& p : e.properties) {
                    if (!p.count) {
                        if (!value(*p.type)) return truncated(e, i, p);
                        continue;
                    }
                    const auto n = value(*p.count);
                    if (!n) return truncated(e, i, p);
                    if (*n < 0)
                        return fail(
                            fmt::format("{} {}: {} has a negative count", e.name, i, p.name));
                    const bool index_list = e.name == "face" && is_index_list(p);
                    for (std::int64_t k = 0; k < *n; ++k) {
                        const auto v = value(*p.type);
                        if (!v) return truncated(e, i, p);
                        if (index_list && (*v < 0 || static_cast<std::uint64_t>(*v) >= vertices))
                            return fail(
                                fmt::format("face {}: refers to vertex {} (the file has "
                                            "{})",
                                            i, *v, vertices));
                    }
                }
            }
        }
        return {};
    }

private:
    // The next value; for integer types the value itself, for floats 0 (only its presence and,
    // in ASCII, its form matter here).
    std::optional<std::int64_t> value(const ScalarType& t) {
        if (h_.format == PlyFormat::ascii) return ascii_value(t);
        if (bytes_.size() - pos_ < static_cast<std::size_t>(t.size)) return std::nullopt;
        const auto* b = reinterpret_cast<const unsigned char*>(bytes_.data() + pos_);
        pos_ += static_cast<std::size_t>(t.size);
        if (t.floating) return 0;
        std::uint64_t u = 0;
        for (int k = 0; k < t.size; ++k) {
            const int byte = h_.format == PlyFormat::big_endian ? k : t.size - 1 - k;
            u = (u << 8) | b[byte];
        }
        if (t.is_signed && t.size < 8 && (u >> (8 * t.size - 1)) != 0)
            return static_cast<std::int64_t>(u) - (std::int64_t{1} << (8 * t.size));
        return static_cast<std::int64_t>(u);
    }

    std::optional<std::int64_t> ascii_value(const ScalarType& t) {
        while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_]))) {
            if (bytes_[pos_] == '\n') ++line_;
            ++pos_;
        }
        std::size_t end = pos_;
        while (end < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[end]))) ++end;
        const std::string_view token = bytes_.substr(pos_, end - pos_);
        if (token.empty()) return std::nullopt;
        token_ = token;
        if (t.floating) {
            double d = 0.0;
            const auto r = std::from_chars(token.data(), token.data() + token.size(), d);
            if (r.ec != std::errc() || r.ptr != token.data() + token.size()) {
                bad_token_ = true;
                return std::nullopt;
            }
            pos_ = end;
            return 0;
        }
        std::int64_t v = 0;
        const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
        if (r.ec != std::errc() || r.ptr != token.data() + token.size()) {
            bad_token_ = true;
            return std::nullopt;
        }
        pos_ = end;
        return v;
    }

    tl::expected<void, std::string> fail(std::string message) const {
        return tl::unexpected(
            fmt::format("{}: {}", at(path_, h_.format == PlyFormat::ascii ? line_ : 0), message));
    }

    tl::expected<void, std::string> truncated(const PlyElement& e, std::uint64_t i,
                                              const PlyProperty& p) const {
        if (bad_token_)
            return fail(fmt::format("{} {}: {}: '{}' is not a {}", e.name, i, p.name,
                                    config::printable(token_),
                                    p.type->floating && !p.count ? "number" : "whole number"));
        return fail(
            fmt::format("the file ends inside {} {} of {} (its {}): truncated, or the "
                        "header's count is wrong",
                        e.name, i, e.count, p.name));
    }

    std::string_view bytes_;
    const PlyHeader& h_;
    const std::string& path_;
    std::size_t pos_;
    std::size_t line_;
    std::string_view token_;
    bool bad_token_ = false;
};

tl::expected<void, std::string> check_file(std::string_view bytes, const std::string& path) {
    auto header = read_header(bytes, path);
    if (!header) return tl::unexpected(header.error());
    const PlyHeader& h = *header;
    const auto fail = [&](std::size_t line, std::string message) {
        return tl::unexpected(fmt::format("{}: {}", at(path, line), message));
    };
    // Can the rest of the file hold what the header announces? Binary: every element at least its
    // scalars and list counts; ASCII: at least two characters (a digit and a separator) a value.
    // Checked before the walk, so that an absurd count is named as one.
    const std::uint64_t body = bytes.size() - h.body;
    std::uint64_t least = 0;
    for (const PlyElement& e : h.elements) {
        std::uint64_t per_element = 0;
        for (const PlyProperty& p : e.properties)
            per_element += h.format != PlyFormat::ascii
                               ? static_cast<std::uint64_t>((p.count ? p.count : p.type)->size)
                               : 2;
        least += e.count * std::max<std::uint64_t>(per_element, 1);
        if (least > body + 1)
            return fail(e.line, fmt::format("element {}: {} of them cannot fit in the {} bytes "
                                            "after the header (the file is truncated, or the count "
                                            "is wrong)",
                                            config::printable(e.name), e.count, body));
    }
    const auto vertex = std::find_if(h.elements.begin(), h.elements.end(),
                                     [](const PlyElement& e) { return e.name == "vertex"; });
    if (vertex == h.elements.end() || !vertex->has("x") || !vertex->has("y") || !vertex->has("z"))
        return fail(0, "no vertex element with x, y and z properties");
    const auto face = std::find_if(h.elements.begin(), h.elements.end(),
                                   [](const PlyElement& e) { return e.name == "face"; });
    if (face == h.elements.end() || face->count == 0 ||
        std::none_of(face->properties.begin(), face->properties.end(), is_index_list))
        return fail(0, "no triangles (no face element with a vertex_indices list: a point cloud?)");
    return BodyWalk(bytes, h, path).run();
}

}  // namespace

bool is_ply_file(std::string_view path) {
    if (path.size() < 4) return false;
    std::string ext(path.substr(path.size() - 4));
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".ply";
}

tl::expected<TriangleMesh, std::string> parse_ply(std::string_view bytes, const std::string& path) {
    if (auto ok = check_file(bytes, path); !ok) return tl::unexpected(ok.error());

    Assimp::Importer importer;
    // No post-processing but Assimp's own consistency check: polygons are triangulated here, as
    // OBJ faces are (Assimp's triangulation asserted on a face of a truncated file), and normals
    // are not generated: lensbake's area weighting is the one OBJ meshes get.
    const aiScene* ai = importer.ReadFileFromMemory(bytes.data(), bytes.size(),
                                                    aiProcess_ValidateDataStructure, "ply");
    if (!ai || (ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE))
        return tl::unexpected(fmt::format("{}: cannot read it as a PLY mesh: {}", path,
                                          config::printable(importer.GetErrorString())));

    TriangleMesh mesh;
    mesh.path = path;
    bool all_normals = true;
    bool all_uvs = true;
    for (unsigned m = 0; m < ai->mNumMeshes; ++m) {
        all_normals = all_normals && ai->mMeshes[m]->HasNormals();
        all_uvs = all_uvs && ai->mMeshes[m]->HasTextureCoords(0);
    }
    std::vector<glm::dvec3> corners;
    std::vector<glm::uvec3> triangles;
    for (unsigned m = 0; m < ai->mNumMeshes; ++m) {
        const aiMesh& in = *ai->mMeshes[m];
        const std::size_t first = mesh.positions.size();
        for (unsigned v = 0; v < in.mNumVertices; ++v) {
            const aiVector3D& p = in.mVertices[v];
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                return tl::unexpected(
                    fmt::format("{}: vertex {}: its position is not finite", path, first + v));
            mesh.positions.emplace_back(p.x, p.y, p.z);
            if (all_normals) {
                const glm::vec3 n(in.mNormals[v].x, in.mNormals[v].y, in.mNormals[v].z);
                const float len = glm::length(n);
                mesh.normals.push_back(len > 0.0f && std::isfinite(len) ? n / len
                                                                        : glm::vec3(0, 0, 1));
            }
            if (all_uvs)
                mesh.uvs.emplace_back(in.mTextureCoords[0][v].x, in.mTextureCoords[0][v].y);
        }
        for (unsigned f = 0; f < in.mNumFaces; ++f) {
            const aiFace& face = in.mFaces[f];
            if (face.mNumIndices < 3) continue;  // points and lines carry no surface
            corners.resize(face.mNumIndices);
            for (unsigned k = 0; k < face.mNumIndices; ++k) {
                if (face.mIndices[k] >= in.mNumVertices)
                    return tl::unexpected(
                        fmt::format("{}: face {}: refers to vertex {} (the file "
                                    "has {})",
                                    path, f, face.mIndices[k], in.mNumVertices));
                corners[k] = glm::dvec3(mesh.positions[first + face.mIndices[k]]);
            }
            if (auto ok = triangulate_face(corners, triangles); !ok)
                return tl::unexpected(fmt::format("{}: face {}: {}", path, f, ok.error()));
            for (const glm::uvec3& t : triangles)
                mesh.triangles.emplace_back(first + face.mIndices[t.x], first + face.mIndices[t.y],
                                            first + face.mIndices[t.z]);
        }
    }
    if (mesh.triangles.empty()) return tl::unexpected(fmt::format("{}: no triangles", path));
    if (all_normals)
        mesh.normals_from_file = true;
    else
        compute_vertex_normals(mesh);
    return mesh;
}

tl::expected<TriangleMesh, std::string> load_ply(const std::string& path) {
    const auto bytes = config::read_input_file(path, config::kMaxMeshFileBytes, "mesh file");
    if (!bytes) return tl::unexpected(bytes.error());
    return parse_ply(*bytes, path);
}

}  // namespace lensbake::render
