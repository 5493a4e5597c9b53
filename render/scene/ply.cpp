#include "render/scene/ply.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <glm/geometric.hpp>

#include "common/config/input_file.h"
#include "common/config/printable.h"
#include "render/scene/text_fields.h"

namespace lensbake::render {

namespace {

// --- the header ---------------------------------------------------------------------------------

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
            for (const PlyElement& e : h.elements)
                if (e.name == fields[1])
                    return fail(h.lines, fmt::format("a second element {} (line {} has one)",
                                                     config::printable(fields[1]), e.line));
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

// The vertex property that feeds a mesh attribute: position, normal and uv components.
enum class Slot { none, x, y, z, nx, ny, nz, u, v };

Slot slot_of(std::string_view name) {
    static constexpr std::array<std::pair<std::string_view, Slot>, 12> kSlots{{
        {"x", Slot::x},
        {"y", Slot::y},
        {"z", Slot::z},
        {"nx", Slot::nx},
        {"ny", Slot::ny},
        {"nz", Slot::nz},
        {"u", Slot::u},
        {"v", Slot::v},
        {"s", Slot::u},
        {"t", Slot::v},
        {"texture_u", Slot::u},
        {"texture_v", Slot::v},
    }};
    for (const auto& [n, slot] : kSlots)
        if (n == name) return slot;
    return Slot::none;
}

// What the body holds for the mesh: vertex attributes and each face's corner indices.
struct PlyBody {
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::vec2> uvs;
    std::vector<std::uint32_t> corners;       // every face's indices, in order
    std::vector<std::uint32_t> face_offsets;  // face f: corners[face_offsets[f] .. [f + 1])
};

// Reads the body as the header describes it: every value present (and, in ASCII, a number of
// the property's kind), every face index naming a vertex. Errors name the element, its index
// and the property ("t.ply:14: face 0: vertex_indices: '1.5' is not a whole number"; binary
// files: no line).
class BodyReader {
public:
    BodyReader(std::string_view bytes, const PlyHeader& h, const std::string& path)
        : bytes_(bytes), h_(h), path_(path), pos_(h.body), line_(h.lines + 1) {}

    tl::expected<PlyBody, std::string> run() {
        PlyBody out;
        std::uint64_t vertices = 0;
        for (const PlyElement& e : h_.elements)
            if (e.name == "vertex") vertices = e.count;
        for (const PlyElement& e : h_.elements) {
            const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
            std::vector<Slot> slots;
            bool has_nx = false, has_ny = false, has_nz = false, has_u = false, has_v = false;
            for (const PlyProperty& p : e.properties) {
                slots.push_back(is_vertex && !p.count ? slot_of(p.name) : Slot::none);
                has_nx = has_nx || slots.back() == Slot::nx;
                has_ny = has_ny || slots.back() == Slot::ny;
                has_nz = has_nz || slots.back() == Slot::nz;
                has_u = has_u || slots.back() == Slot::u;
                has_v = has_v || slots.back() == Slot::v;
            }
            const bool uvs = has_u && has_v;
            const bool has_normal = has_nx && has_ny && has_nz;  // else area-weighted ones
            if (is_vertex) {
                out.positions.reserve(e.count);
                if (has_normal) out.normals.reserve(e.count);
                if (uvs) out.uvs.reserve(e.count);
            }
            if (is_face) out.face_offsets.push_back(0);
            bool face_list_read = false;  // the first index list of a face is its corners
            for (std::uint64_t i = 0; i < e.count; ++i) {
                glm::vec3 position(0.0f), normal(0.0f);
                glm::vec2 uv(0.0f);
                face_list_read = false;
                for (std::size_t k = 0; k < e.properties.size(); ++k) {
                    const PlyProperty& p = e.properties[k];
                    if (!p.count) {
                        const auto v = value(*p.type);
                        if (!v) return failure(e, i, p);
                        const auto f = static_cast<float>(*v);
                        switch (slots[k]) {
                            case Slot::x:
                                position.x = f;
                                break;
                            case Slot::y:
                                position.y = f;
                                break;
                            case Slot::z:
                                position.z = f;
                                break;
                            case Slot::nx:
                                normal.x = f;
                                break;
                            case Slot::ny:
                                normal.y = f;
                                break;
                            case Slot::nz:
                                normal.z = f;
                                break;
                            case Slot::u:
                                uv.x = f;
                                break;
                            case Slot::v:
                                uv.y = f;
                                break;
                            case Slot::none:
                                break;
                        }
                        continue;
                    }
                    const auto n = value(*p.count);
                    if (!n) return failure(e, i, p);
                    if (*n < 0)
                        return fail(fmt::format("{} {}: {}: a negative count", e.name, i, p.name));
                    const bool corners = is_face && is_index_list(p) && !face_list_read;
                    face_list_read = face_list_read || corners;
                    for (double c = 0; c < *n; ++c) {
                        const auto v = value(*p.type);
                        if (!v) return failure(e, i, p);
                        if (!corners) continue;
                        if (*v < 0 || *v >= static_cast<double>(vertices))
                            return fail(
                                fmt::format("face {}: refers to vertex {} (the file has "
                                            "{})",
                                            i, *v, vertices));
                        out.corners.push_back(static_cast<std::uint32_t>(*v));
                    }
                }
                // ASCII: one element a line, as every writer makes them; values left on the line
                // mean the header and the body disagree, and reading on would shift every value
                if (h_.format == PlyFormat::ascii && !at_line_end())
                    return fail(
                        fmt::format("{} {}: more values on its line than the header's {} "
                                    "properties",
                                    e.name, i, e.properties.size()));
                if (is_vertex) {
                    if (!std::isfinite(position.x) || !std::isfinite(position.y) ||
                        !std::isfinite(position.z))
                        return fail(fmt::format("vertex {}: its position is not finite", i));
                    out.positions.push_back(position);
                    if (has_normal) out.normals.push_back(normal);
                    if (uvs) out.uvs.push_back(uv);
                }
                if (is_face)
                    out.face_offsets.push_back(static_cast<std::uint32_t>(out.corners.size()));
            }
        }
        return out;
    }

private:
    std::optional<double> value(const ScalarType& t) {
        if (h_.format == PlyFormat::ascii) return ascii_value(t);
        if (bytes_.size() - pos_ < static_cast<std::size_t>(t.size)) return std::nullopt;
        unsigned char b[8];
        std::memcpy(b, bytes_.data() + pos_, static_cast<std::size_t>(t.size));
        pos_ += static_cast<std::size_t>(t.size);
        const bool swap =
            (h_.format == PlyFormat::big_endian) == (std::endian::native == std::endian::little);
        if (swap)
            std::reverse(b, b + std::min<std::size_t>(static_cast<std::size_t>(t.size), sizeof b));
        if (t.floating) {
            if (t.size == 4)
                return static_cast<double>(std::bit_cast<float>(load<std::uint32_t>(b)));
            return std::bit_cast<double>(load<std::uint64_t>(b));
        }
        switch (t.size) {
            case 1:
                return t.is_signed ? double(static_cast<std::int8_t>(b[0])) : double(b[0]);
            case 2:
                return t.is_signed ? double(static_cast<std::int16_t>(load<std::uint16_t>(b)))
                                   : double(load<std::uint16_t>(b));
            default:
                return t.is_signed ? double(static_cast<std::int32_t>(load<std::uint32_t>(b)))
                                   : double(load<std::uint32_t>(b));
        }
    }

    template <typename U>
    static U load(const unsigned char* b) {
        U u;
        std::memcpy(&u, b, sizeof(U));
        return u;
    }

    // Whether only blanks are left on the current line (or the file ends).
    bool at_line_end() const {
        std::size_t p = pos_;
        while (p < bytes_.size() && bytes_[p] != '\n' &&
               std::isspace(static_cast<unsigned char>(bytes_[p])))
            ++p;
        return p >= bytes_.size() || bytes_[p] == '\n';
    }

    std::optional<double> ascii_value(const ScalarType& t) {
        while (pos_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[pos_]))) {
            if (bytes_[pos_] == '\n') ++line_;
            ++pos_;
        }
        std::size_t end = pos_;
        while (end < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[end]))) ++end;
        const std::string_view token = bytes_.substr(pos_, end - pos_);
        if (token.empty()) return std::nullopt;
        token_ = token;
        double d = 0.0;
        if (t.floating) {
            const auto r = std::from_chars(token.data(), token.data() + token.size(), d);
            if (r.ec != std::errc() || r.ptr != token.data() + token.size()) {
                bad_token_ = true;
                return std::nullopt;
            }
        } else {
            std::int64_t v = 0;
            const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
            if (r.ec != std::errc() || r.ptr != token.data() + token.size()) {
                bad_token_ = true;
                return std::nullopt;
            }
            d = static_cast<double>(v);
        }
        pos_ = end;
        return d;
    }

    tl::expected<PlyBody, std::string> fail(std::string message) const {
        return tl::unexpected(
            fmt::format("{}: {}", at(path_, h_.format == PlyFormat::ascii ? line_ : 0), message));
    }

    tl::expected<PlyBody, std::string> failure(const PlyElement& e, std::uint64_t i,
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

tl::expected<PlyBody, std::string> read_file(std::string_view bytes, const std::string& path) {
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
    return BodyReader(bytes, h, path).run();
}

}  // namespace

std::string encode_ply(const std::vector<glm::vec3>& positions,
                       const std::vector<glm::uvec3>& triangles,
                       const std::vector<glm::vec3>& normals, const std::vector<glm::vec2>& uvs) {
    const bool with_normals = !normals.empty() && normals.size() == positions.size();
    const bool with_uvs = !uvs.empty() && uvs.size() == positions.size();
    std::string out = fmt::format(
        "ply\nformat binary_little_endian 1.0\ncomment written by "
        "lensbake\nelement vertex {}\nproperty float x\n"
        "property float y\nproperty float z\n",
        positions.size());
    if (with_normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
    if (with_uvs) out += "property float u\nproperty float v\n";
    out += fmt::format("element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
                       triangles.size());
    const auto put = [&out](auto value) {
        static_assert(std::endian::native == std::endian::little, "little-endian hosts only");
        char bytes[sizeof(value)];
        std::memcpy(bytes, &value, sizeof(value));
        out.append(bytes, sizeof(value));
    };
    for (std::size_t i = 0; i < positions.size(); ++i) {
        for (int k = 0; k < 3; ++k) put(positions[i][k]);
        if (with_normals)
            for (int k = 0; k < 3; ++k) put(normals[i][k]);
        if (with_uvs) put(uvs[i].x), put(uvs[i].y);
    }
    for (const glm::uvec3& t : triangles) {
        put(std::uint8_t{3});
        for (int k = 0; k < 3; ++k) put(static_cast<std::uint32_t>(t[k]));
    }
    return out;
}

bool is_ply_file(std::string_view path) {
    if (path.size() < 4) return false;
    std::string ext(path.substr(path.size() - 4));
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".ply";
}

tl::expected<TriangleMesh, std::string> parse_ply(std::string_view bytes, const std::string& path) {
    auto body = read_file(bytes, path);
    if (!body) return tl::unexpected(body.error());
    TriangleMesh mesh;
    mesh.path = path;
    mesh.positions = std::move(body->positions);
    mesh.uvs = std::move(body->uvs);
    std::vector<glm::dvec3> corners;
    std::vector<glm::uvec3> triangles;
    const std::vector<std::uint32_t>& index = body->corners;
    for (std::size_t f = 0; f + 1 < body->face_offsets.size(); ++f) {
        const std::uint32_t first = body->face_offsets[f],
                            count = body->face_offsets[f + 1] - first;
        if (count < 3) continue;  // points and lines carry no surface
        corners.resize(count);
        for (std::uint32_t k = 0; k < count; ++k)
            corners[k] = glm::dvec3(mesh.positions[index[first + k]]);
        if (auto ok = triangulate_face(corners, triangles); !ok)
            return tl::unexpected(fmt::format("{}: face {}: {}", path, f, ok.error()));
        for (const glm::uvec3& t : triangles)
            mesh.triangles.emplace_back(index[first + t.x], index[first + t.y], index[first + t.z]);
    }
    if (mesh.triangles.empty()) return tl::unexpected(fmt::format("{}: no triangles", path));
    if (!body->normals.empty()) {
        mesh.normals.reserve(body->normals.size());
        for (const glm::vec3& n : body->normals) mesh.normals.push_back(unit_normal(n));
        mesh.normals_from_file = true;
    } else {
        compute_vertex_normals(mesh);
    }
    return mesh;
}

tl::expected<TriangleMesh, std::string> load_ply(const std::string& path) {
    const auto bytes = config::read_input_file(path, config::kMaxMeshFileBytes, "mesh file");
    if (!bytes) return tl::unexpected(bytes.error());
    return parse_ply(*bytes, path);
}

}  // namespace lensbake::render
