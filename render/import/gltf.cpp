#include "render/import/gltf.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <system_error>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <tiny_gltf.h>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/mat4x4.hpp>

#include "common/camera/camera_config.h"
#include "common/config/input_file.h"
#include "common/config/json_fields.h"
#include "common/config/printable.h"
#include "common/config/search_path.h"
#include "common/optics/lens_file.h"
#include "common/optics/paraxial.h"
#include "render/texture/texture_cache.h"

namespace lensbake::render {

struct GltfFile {
    std::string path;       // as given (messages, the native scene's file names)
    nlohmann::json json;    // the file's JSON (a .glb's JSON chunk), checked (check_json)
    tinygltf::Model model;  // images hold their encoded bytes (keep_encoded), not texels
};

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

constexpr int kMaxIndex = std::numeric_limits<int>::max();  // tinygltf's indices are int

// A JSON pointer's reference token: "~" as "~0", "/" as "~1" (RFC 6901).
std::string token(std::string_view key) {
    std::string out;
    for (const char c : key) {
        if (c == '~')
            out += "~0";
        else if (c == '/')
            out += "~1";
        else
            out += c;
    }
    return out;
}

std::string at(const std::string& pointer, std::string_view key) {
    return pointer + "/" + token(key);
}

std::string at(const std::string& pointer, std::size_t index) {
    return fmt::format("{}/{}", pointer, index);
}

std::string problem(const std::string& file, const std::string& pointer, std::string_view what) {
    return fmt::format("{}: {}: {}", config::printable(file), pointer.empty() ? "/" : pointer,
                       what);
}

// --- the JSON, checked before tinygltf reads it ------------------------------------------------

// What a key may hold (glTF 2.0's schema, for the keys lensbake or tinygltf reads).
enum class Kind { index, size, number, string, boolean, object, array, numbers, indices };

// Checks types, ranges and required keys of the properties lensbake reads, so that a wrong
// type is an error naming its pointer (tinygltf's own messages name none) and tinygltf is
// given only what its parser handles.
class JsonCheck {
public:
    explicit JsonCheck(const std::string& file) : file_(file) {}

    tl::expected<void, std::string> check(const json& root) {
        if (!root.is_object()) return tl::unexpected(problem(file_, "", "expected a JSON object"));
        // tinygltf reads extras and extensions into its Value recursively: a deep nesting would
        // overflow the stack there. glTF's own structure is 8 levels deep.
        if (nesting(root) > kMaxNesting)
            return tl::unexpected(
                problem(file_, "",
                        fmt::format("arrays and objects nested more than {} deep", kMaxNesting)));
        const json* asset = member(root, "", "asset", Kind::object, true);
        if (asset) {
            const json* version = member(*asset, "/asset", "version", Kind::string, true);
            if (version && !version->get<std::string>().starts_with("2."))
                fail("/asset/version", fmt::format("glTF {} is not supported (only 2.x)",
                                                   config::printable(version->get<std::string>())));
        }
        member(root, "", "scene", Kind::index, false);
        member(root, "", "extensionsUsed", Kind::array, false);
        if (const json* required = member(root, "", "extensionsRequired", Kind::array, false))
            for (std::size_t i = 0; i < required->size(); ++i)
                if (!(*required)[i].is_string())
                    fail(at("/extensionsRequired", i), "expected an extension's name");
        each(root, "scenes", [&](const json& o, const std::string& p) {
            member(o, p, "nodes", Kind::indices, false);
        });
        each(root, "nodes", [&](const json& o, const std::string& p) {
            for (const char* key : {"camera", "mesh", "skin"})
                member(o, p, key, Kind::index, false);
            member(o, p, "children", Kind::indices, false);
            member(o, p, "matrix", Kind::numbers, false, 16);
            member(o, p, "translation", Kind::numbers, false, 3);
            member(o, p, "rotation", Kind::numbers, false, 4);
            member(o, p, "scale", Kind::numbers, false, 3);
            if (const json* e = member(o, p, "extensions", Kind::object, false))
                if (const json* l =
                        member(*e, at(p, "extensions"), "KHR_lights_punctual", Kind::object, false))
                    member(*l, at(at(p, "extensions"), "KHR_lights_punctual"), "light", Kind::index,
                           true);
        });
        each(root, "meshes", [&](const json& o, const std::string& p) {
            const json* primitives = member(o, p, "primitives", Kind::array, true);
            if (!primitives) return;
            for (std::size_t i = 0; i < primitives->size() && error_.empty(); ++i) {
                const json& q = (*primitives)[i];
                const std::string qp = at(at(p, "primitives"), i);
                if (!q.is_object()) {
                    fail(qp, "expected an object");
                    return;
                }
                if (const json* a = member(q, qp, "attributes", Kind::object, true))
                    for (const auto& [name, value] : a->items())
                        if (!value.is_number_unsigned() || value.get<std::uint64_t>() > kMaxIndex)
                            fail(at(at(qp, "attributes"), name),
                                 fmt::format("expected an accessor's index, got {}",
                                             config::describe_json(value)));
                member(q, qp, "indices", Kind::index, false);
                member(q, qp, "material", Kind::index, false);
                if (const json* mode = member(q, qp, "mode", Kind::index, false))
                    if (mode->get<std::uint64_t>() > 6)
                        fail(at(qp, "mode"),
                             fmt::format("{} is not a primitive mode (0 to 6)", mode->dump()));
                member(q, qp, "targets", Kind::array, false);
            }
        });
        each(root, "accessors", [&](const json& o, const std::string& p) {
            member(o, p, "bufferView", Kind::index, false);
            member(o, p, "byteOffset", Kind::size, false);
            member(o, p, "componentType", Kind::index, true);
            member(o, p, "normalized", Kind::boolean, false);
            member(o, p, "count", Kind::size, true);
            member(o, p, "type", Kind::string, true);
            member(o, p, "min", Kind::numbers, false);
            member(o, p, "max", Kind::numbers, false);
            member(o, p, "sparse", Kind::object, false);
        });
        each(root, "bufferViews", [&](const json& o, const std::string& p) {
            member(o, p, "buffer", Kind::index, true);
            member(o, p, "byteOffset", Kind::size, false);
            member(o, p, "byteLength", Kind::size, true);
            member(o, p, "byteStride", Kind::size, false);
        });
        each(root, "buffers", [&](const json& o, const std::string& p) {
            member(o, p, "uri", Kind::string, false);
            member(o, p, "byteLength", Kind::size, true);
        });
        each(root, "images", [&](const json& o, const std::string& p) {
            member(o, p, "uri", Kind::string, false);
            member(o, p, "bufferView", Kind::index, false);
            member(o, p, "mimeType", Kind::string, false);
            if (o.contains("uri") == o.contains("bufferView"))
                fail(p, "an image needs a uri or a bufferView (one of them)");
        });
        each(root, "textures", [&](const json& o, const std::string& p) {
            member(o, p, "source", Kind::index, false);
            member(o, p, "sampler", Kind::index, false);
        });
        each(root, "samplers", [&](const json& o, const std::string& p) {
            for (const char* key : {"magFilter", "minFilter", "wrapS", "wrapT"})
                member(o, p, key, Kind::index, false);
        });
        each(root, "materials", [&](const json& o, const std::string& p) { material(o, p); });
        each(root, "cameras", [&](const json& o, const std::string& p) {
            const json* type = member(o, p, "type", Kind::string, true);
            if (const json* persp = member(o, p, "perspective", Kind::object, false)) {
                const std::string pp = at(p, "perspective");
                member(*persp, pp, "yfov", Kind::number, true);
                member(*persp, pp, "znear", Kind::number, true);
                member(*persp, pp, "zfar", Kind::number, false);
                member(*persp, pp, "aspectRatio", Kind::number, false);
            } else if (type && *type == "perspective") {
                fail(at(p, "perspective"), "missing (a perspective camera's yfov and znear)");
            }
            if (const json* ortho = member(o, p, "orthographic", Kind::object, false))
                for (const char* key : {"xmag", "ymag", "zfar", "znear"})
                    member(*ortho, at(p, "orthographic"), key, Kind::number, true);
        });
        if (const json* e = member(root, "", "extensions", Kind::object, false))
            if (const json* l =
                    member(*e, "/extensions", "KHR_lights_punctual", Kind::object, false)) {
                const std::string lp = "/extensions/KHR_lights_punctual";
                each(*l, "lights", lp, [&](const json& o, const std::string& p) {
                    member(o, p, "type", Kind::string, true);
                    member(o, p, "color", Kind::numbers, false, 3);
                    member(o, p, "intensity", Kind::number, false);
                    member(o, p, "range", Kind::number, false);
                    if (const json* s = member(o, p, "spot", Kind::object, false)) {
                        member(*s, at(p, "spot"), "innerConeAngle", Kind::number, false);
                        member(*s, at(p, "spot"), "outerConeAngle", Kind::number, false);
                    }
                });
            }
        for (const char* name : {"skins", "animations"}) member(root, "", name, Kind::array, false);
        if (!error_.empty()) return tl::unexpected(error_);
        return {};
    }

private:
    const std::string& file_;
    std::string error_;
    static constexpr std::size_t kMaxNesting = 64;

    // The deepest nesting of arrays and objects (without recursion); stops past kMaxNesting.
    static std::size_t nesting(const json& root) {
        std::size_t deepest = 0;
        std::vector<std::pair<const json*, std::size_t>> stack{{&root, 1}};
        while (!stack.empty()) {
            const auto [v, depth] = stack.back();
            stack.pop_back();
            deepest = std::max(deepest, depth);
            if (deepest > kMaxNesting) break;
            if (v->is_structured())
                for (const json& child : *v)
                    if (child.is_structured()) stack.emplace_back(&child, depth + 1);
        }
        return deepest;
    }

    void fail(const std::string& pointer, std::string_view what) {
        if (error_.empty()) error_ = problem(file_, pointer, what);
    }

    void texture_info(const json& o, const std::string& p, const char* key) {
        const json* t = member(o, p, key, Kind::object, false);
        if (!t) return;
        member(*t, at(p, key), "index", Kind::index, true);
        member(*t, at(p, key), "texCoord", Kind::index, false);
        member(*t, at(p, key), "scale", Kind::number, false);
        member(*t, at(p, key), "strength", Kind::number, false);
    }

    void material(const json& o, const std::string& p) {
        if (const json* pbr = member(o, p, "pbrMetallicRoughness", Kind::object, false)) {
            const std::string pp = at(p, "pbrMetallicRoughness");
            member(*pbr, pp, "baseColorFactor", Kind::numbers, false, 4);
            member(*pbr, pp, "metallicFactor", Kind::number, false);
            member(*pbr, pp, "roughnessFactor", Kind::number, false);
            texture_info(*pbr, pp, "baseColorTexture");
            texture_info(*pbr, pp, "metallicRoughnessTexture");
        }
        for (const char* key : {"normalTexture", "occlusionTexture", "emissiveTexture"})
            texture_info(o, p, key);
        member(o, p, "emissiveFactor", Kind::numbers, false, 3);
        member(o, p, "alphaMode", Kind::string, false);
        member(o, p, "alphaCutoff", Kind::number, false);
        member(o, p, "doubleSided", Kind::boolean, false);
        member(o, p, "name", Kind::string, false);
        if (const json* e = member(o, p, "extensions", Kind::object, false)) {
            const std::string ep = at(p, "extensions");
            if (const json* s =
                    member(*e, ep, "KHR_materials_emissive_strength", Kind::object, false))
                member(*s, at(ep, "KHR_materials_emissive_strength"), "emissiveStrength",
                       Kind::number, false);
            if (const json* s = member(*e, ep, "KHR_materials_ior", Kind::object, false))
                member(*s, at(ep, "KHR_materials_ior"), "ior", Kind::number, false);
        }
    }

    // Each element of the top-level array `name` (an array of objects when present).
    template <class F>
    void each(const json& parent, const char* name, F&& f) {
        each(parent, name, "", std::forward<F>(f));
    }
    template <class F>
    void each(const json& parent, const char* name, const std::string& parent_pointer, F&& f) {
        const json* a = member(parent, parent_pointer, name, Kind::array, false);
        if (!a) return;
        for (std::size_t i = 0; i < a->size() && error_.empty(); ++i) {
            const std::string p = at(at(parent_pointer, name), i);
            if (!(*a)[i].is_object())
                fail(p, fmt::format("expected an object, got {}", config::describe_json((*a)[i])));
            else
                f((*a)[i], p);
        }
    }

    // o[key] when it holds `kind` (`size` elements for an array of numbers, 0: any number);
    // nullptr when absent (an error when required) or of another kind.
    const json* member(const json& o, const std::string& p, const char* key, Kind kind,
                       bool required, std::size_t size = 0) {
        if (!error_.empty()) return nullptr;
        const auto it = o.find(key);
        if (it == o.end()) {
            if (required) fail(at(p, key), "missing");
            return nullptr;
        }
        const json& v = *it;
        const auto is_index = [](const json& x) {
            return x.is_number_unsigned() && x.get<std::uint64_t>() <= kMaxIndex;
        };
        const auto is_finite = [](const json& x) {
            return x.is_number() && std::isfinite(x.get<double>());
        };
        std::string expected;
        switch (kind) {
            case Kind::index:
                if (!is_index(v)) expected = "an index (an integer from 0 to 2^31 - 1)";
                break;
            case Kind::size:  // counts and byte offsets: below 2^53, exact in a double
                if (!v.is_number_unsigned() || v.get<std::uint64_t>() > (std::uint64_t{1} << 53))
                    expected = "an integer >= 0";
                break;
            case Kind::number:
                if (!is_finite(v)) expected = "a finite number";
                break;
            case Kind::string:
                if (!v.is_string()) expected = "a string";
                break;
            case Kind::boolean:
                if (!v.is_boolean()) expected = "true or false";
                break;
            case Kind::object:
                if (!v.is_object()) expected = "an object";
                break;
            case Kind::array:
                if (!v.is_array()) expected = "an array";
                break;
            case Kind::numbers:
                if (!v.is_array() || (size && v.size() != size) ||
                    !std::all_of(v.begin(), v.end(), is_finite))
                    expected = size ? fmt::format("an array of {} finite numbers", size)
                                    : std::string("an array of finite numbers");
                break;
            case Kind::indices:
                if (!v.is_array() || !std::all_of(v.begin(), v.end(), is_index))
                    expected = "an array of indices";
                break;
        }
        if (expected.empty()) return &v;
        fail(at(p, key), fmt::format("expected {}, got {}", expected, config::describe_json(v)));
        return nullptr;
    }
};

// --- buffers and images: their URIs, checked before tinygltf reads them
// ---------------------------

// The bytes a base64 text decodes to, or nullopt when it is not base64 (padded to a multiple of
// 4 characters).
std::optional<std::uint64_t> base64_size(std::string_view text) {
    if (text.size() % 4 != 0) return std::nullopt;
    std::size_t padding = 0;
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (c == '=') {
            if (i + 2 < text.size()) return std::nullopt;  // '=' only in the last two places
            ++padding;
        } else if (padding > 0 ||
                   !(std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/')) {
            return std::nullopt;
        }
    }
    return text.size() / 4 * 3 - padding;
}

// The media types of data URIs tinygltf 2.7.0 decodes (any other "data:" it would take for a
// file name).
constexpr std::array<std::string_view, 7> kDataUriTypes{"application/octet-stream",
                                                        "application/gltf-buffer",
                                                        "image/png",
                                                        "image/jpeg",
                                                        "image/bmp",
                                                        "image/gif",
                                                        "text/plain"};

// A URI's problem, or "": a data URI must be base64 of a type tinygltf decodes (and hold
// `bytes` bytes when given); a file must exist beside the glTF file (and be `bytes` long), and
// is refused when external files are not read.
std::string uri_problem(std::string_view uri, std::optional<std::uint64_t> bytes,
                        const std::string& path, bool external_files) {
    if (uri.starts_with("data:")) {
        const std::size_t comma = uri.find(',');
        const std::string_view type =
            uri.substr(5, comma == std::string_view::npos ? 0 : comma - 5);
        if (comma == std::string_view::npos || !type.ends_with(";base64"))
            return "a data URI must be base64 (data:TYPE;base64,...)";
        const std::string_view media = type.substr(0, type.size() - 7);
        if (std::find(kDataUriTypes.begin(), kDataUriTypes.end(), media) == kDataUriTypes.end())
            return fmt::format(
                "a data URI of type {} (readable: application/octet-stream, "
                "application/gltf-buffer, image/png, image/jpeg)",
                config::printable(media));
        const auto decoded = base64_size(uri.substr(comma + 1));
        if (!decoded) return "the data URI is not valid base64";
        if (bytes && *decoded != *bytes)
            return fmt::format("the data URI holds {} bytes, byteLength says {}", *decoded, *bytes);
        return "";
    }
    if (!external_files) return "external files are not read here (only data: URIs)";
    // tinygltf reads a file URI percent-decoded, relative to the glTF file's folder
    std::string name;
    for (std::size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '%' && i + 2 < uri.size() &&
            std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
            std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
            name += static_cast<char>(std::stoi(std::string(uri.substr(i + 1, 2)), nullptr, 16));
            i += 2;
        } else {
            name += uri[i];
        }
    }
    const fs::path file = fs::path(config::scene_folder(path)) / name;
    std::error_code ec;
    if (!fs::exists(file, ec))
        return fmt::format("cannot read \"{}\": no such file beside {}", config::printable(uri),
                           config::printable(path));
    if (!bytes) return "";
    auto size = config::check_input_file(file.string(), config::kMaxMeshFileBytes, "glTF buffer");
    if (!size) return size.error();
    if (*size != *bytes)
        return fmt::format("\"{}\" has {} bytes, byteLength says {}", config::printable(uri), *size,
                           *bytes);
    return "";
}

// Every buffer's and image's URI (JsonCheck has checked their types).
tl::expected<void, std::string> check_uris(const json& root, const std::string& path,
                                           bool external_files, bool glb) {
    if (const auto b = root.find("buffers"); b != root.end())
        for (std::size_t i = 0; i < b->size(); ++i) {
            const json& buffer = (*b)[i];
            const std::string p = at("/buffers", i);
            if (!buffer.contains("uri")) {
                if (!(glb && i == 0))
                    return tl::unexpected(
                        problem(path, p + "/uri",
                                "missing (only a .glb's first buffer, its BIN chunk, has none)"));
                continue;
            }
            const std::string problem_text =
                uri_problem(buffer["uri"].get<std::string>(),
                            buffer["byteLength"].get<std::uint64_t>(), path, external_files);
            if (!problem_text.empty())
                return tl::unexpected(problem(path, p + "/uri", problem_text));
        }
    if (const auto images = root.find("images"); images != root.end())
        for (std::size_t i = 0; i < images->size(); ++i)
            if ((*images)[i].contains("uri")) {
                const std::string problem_text = uri_problem((*images)[i]["uri"].get<std::string>(),
                                                             std::nullopt, path, external_files);
                if (!problem_text.empty())
                    return tl::unexpected(problem(path, at("/images", i) + "/uri", problem_text));
            }
    return {};
}

// --- .glb ---------------------------------------------------------------------------------------

std::uint32_t le32(std::string_view b, std::size_t at) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 8 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 16 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3])) << 24;
}

bool is_glb(std::string_view bytes) {
    return bytes.size() >= 4 && bytes.substr(0, 4) == "glTF";
}

// A .glb's JSON chunk, its header and chunk lengths checked against the bytes there are, so
// that a bad one is an error saying which length is wrong (tinygltf 2.7.0 checks them too, in
// 64 bits, with one message for all). `length` becomes the header's total length (bytes beyond
// it are ignored, as tinygltf ignores them).
tl::expected<std::string_view, std::string> glb_json(std::string_view bytes,
                                                     const std::string& file, std::size_t& length) {
    const auto bad = [&](std::string_view what) {
        return tl::unexpected(
            fmt::format("{}: not a valid .glb file: {}", config::printable(file), what));
    };
    if (bytes.size() < 20)
        return bad(fmt::format("{} bytes, fewer than the 12-byte header and a chunk header",
                               bytes.size()));
    if (const std::uint32_t version = le32(bytes, 4); version != 2)
        return bad(fmt::format("container version {} (only 2)", version));
    length = le32(bytes, 8);
    if (length > bytes.size())
        return bad(fmt::format("truncated: the header says {} bytes, the file has {}", length,
                               bytes.size()));
    const std::uint64_t json_length = le32(bytes, 12);
    if (le32(bytes, 16) != 0x4E4F534Au) return bad("the first chunk is not JSON");
    if (json_length == 0 || 20 + json_length > length)
        return bad(fmt::format("the JSON chunk's length {} does not fit the file's {} bytes",
                               json_length, length));
    const std::uint64_t rest = length - 20 - json_length;
    if (rest > 0) {
        if (rest < 8) return bad("a chunk header is truncated after the JSON chunk");
        const std::uint64_t bin_length = le32(bytes, 20 + json_length);
        if (le32(bytes, 24 + json_length) == 0x004E4942u && bin_length + 8 > rest)
            return bad(fmt::format("the BIN chunk's length {} does not fit the file's {} bytes",
                                   bin_length, length));
    }
    return bytes.substr(20, json_length);
}

// --- tinygltf's callbacks ------------------------------------------------------------------------

// Images are kept encoded: decoded when a texture names them (load_gltf_image), and only
// those. An image in a bufferView is read there by load_gltf_image, bounds checked (tinygltf
// 2.7.0 hands the callback &buffer.data[byteOffset] and byteLength without checking them
// against the buffer: the bytes are not touched here).
bool keep_encoded(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                  const unsigned char* bytes, int size, void*) {
    if (image->bufferView < 0 && bytes && size > 0) image->image.assign(bytes, bytes + size);
    return true;
}

struct FileAccess {
    bool allowed = true;
    std::string error;  // the first file that could not be read
};

bool file_exists(const std::string& path, void* user) {
    if (!static_cast<FileAccess*>(user)->allowed) return false;
    std::error_code ec;
    return fs::is_regular_file(path, ec);
}

std::string expand_path(const std::string& path, void*) {
    return path;  // no shell expansion (tinygltf's default may call wordexp)
}

bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user) {
    auto* access = static_cast<FileAccess*>(user);
    if (!access->allowed) {
        if (err) *err += "external files are not read here";
        return false;
    }
    auto bytes = config::read_input_file(path, config::kMaxMeshFileBytes, "glTF buffer or image");
    if (!bytes) {
        if (access->error.empty()) access->error = bytes.error();
        if (err) *err += bytes.error();
        return false;
    }
    out->assign(bytes->begin(), bytes->end());
    return true;
}

bool write_whole_file(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*) {
    if (err) *err += "lensbake writes no glTF files";
    return false;
}

// tinygltf's messages, one line of at most 300 characters (one may quote a data URI whole).
std::string one_line(std::string text) {
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    if (text.size() > 300) text = text.substr(0, 300) + "...";
    std::replace(text.begin(), text.end(), '\n', ';');
    return config::printable(text);
}

// --- accessors ---------------------------------------------------------------------------------

const char* component_type_name(int type) {
    switch (type) {
        case TINYGLTF_COMPONENT_TYPE_BYTE:
            return "BYTE (5120)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            return "UNSIGNED_BYTE (5121)";
        case TINYGLTF_COMPONENT_TYPE_SHORT:
            return "SHORT (5122)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
            return "UNSIGNED_SHORT (5123)";
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
            return "UNSIGNED_INT (5125)";
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
            return "FLOAT (5126)";
        default:
            return "an unknown component type";
    }
}

// What an accessor is read as: its type's component count and the component types allowed.
struct AccessorUse {
    const char* what;  // "POSITION", "indices" ...
    int components;
    std::vector<int> component_types;
    bool normalized_integers = false;  // integer types must be normalized (TEXCOORD_0)
};

const AccessorUse kPositionUse{"POSITION", 3, {TINYGLTF_COMPONENT_TYPE_FLOAT}};
const AccessorUse kNormalUse{"NORMAL", 3, {TINYGLTF_COMPONENT_TYPE_FLOAT}};
const AccessorUse kTexcoordUse{
    "TEXCOORD_0",
    2,
    {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
    true};
const AccessorUse kIndicesUse{
    "indices",
    1,
    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
     TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT}};

// An accessor's elements, every byte of them inside its buffer.
struct AccessorData {
    const unsigned char* bytes = nullptr;  // element 0
    std::size_t stride = 0;
    std::size_t count = 0;
    int component_type = 0;
    int component_bytes = 0;
    bool normalized = false;

    // Component c of element i, as a float (a normalized integer as the spec maps it).
    float value(std::size_t i, int c) const {
        const unsigned char* p = bytes + i * stride + static_cast<std::size_t>(c * component_bytes);
        switch (component_type) {
            case TINYGLTF_COMPONENT_TYPE_FLOAT: {
                float f;
                std::memcpy(&f, p, sizeof f);
                return f;
            }
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
                return static_cast<float>(*p) / 255.0f;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                std::uint16_t u;
                std::memcpy(&u, p, sizeof u);
                return static_cast<float>(u) / 65535.0f;
            }
            default:
                return 0.0f;
        }
    }

    // Element i of an index accessor.
    std::uint32_t index(std::size_t i) const {
        const unsigned char* p = bytes + i * stride;
        switch (component_type) {
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
                return *p;
            case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
                std::uint16_t u;
                std::memcpy(&u, p, sizeof u);
                return u;
            }
            default: {
                std::uint32_t u;
                std::memcpy(&u, p, sizeof u);
                return u;
            }
        }
    }
};

// The bytes of bufferViews[view], inside its buffer. `pointer` is where the view is named.
tl::expected<std::string_view, std::string> buffer_view_bytes(const GltfFile& g, int view,
                                                              const std::string& pointer) {
    const tinygltf::Model& m = g.model;
    if (view < 0 || static_cast<std::size_t>(view) >= m.bufferViews.size())
        return tl::unexpected(problem(g.path, pointer,
                                      fmt::format("bufferView {} does not exist (the file has {})",
                                                  view, m.bufferViews.size())));
    const tinygltf::BufferView& v = m.bufferViews[static_cast<std::size_t>(view)];
    const std::string vp = fmt::format("/bufferViews/{}", view);
    if (v.buffer < 0 || static_cast<std::size_t>(v.buffer) >= m.buffers.size())
        return tl::unexpected(problem(
            g.path, vp + "/buffer",
            fmt::format("buffer {} does not exist (the file has {})", v.buffer, m.buffers.size())));
    const tinygltf::Buffer& b = m.buffers[static_cast<std::size_t>(v.buffer)];
    const std::uint64_t size = b.data.size();
    if (static_cast<std::uint64_t>(v.byteOffset) > size ||
        static_cast<std::uint64_t>(v.byteLength) > size - v.byteOffset)
        return tl::unexpected(
            problem(g.path, vp + "/byteLength",
                    fmt::format("bytes {} to {} are beyond buffer {}, of {} bytes{}", v.byteOffset,
                                static_cast<std::uint64_t>(v.byteOffset) + v.byteLength, v.buffer,
                                size, size == 0 ? " (its data is missing)" : "")));
    return std::string_view(reinterpret_cast<const char*>(b.data.data()) + v.byteOffset,
                            v.byteLength);
}

// accessors[index], read as `use`; `pointer` is where the accessor is named.
tl::expected<AccessorData, std::string> accessor_data(const GltfFile& g, int index,
                                                      const std::string& pointer,
                                                      const AccessorUse& use) {
    const tinygltf::Model& m = g.model;
    if (index < 0 || static_cast<std::size_t>(index) >= m.accessors.size())
        return tl::unexpected(problem(g.path, pointer,
                                      fmt::format("accessor {} does not exist (the file has {})",
                                                  index, m.accessors.size())));
    const tinygltf::Accessor& a = m.accessors[static_cast<std::size_t>(index)];
    const std::string ap = fmt::format("/accessors/{}", index);
    const auto fail = [&](std::string_view key, std::string_view what) {
        return tl::unexpected(problem(g.path, key.empty() ? ap : at(ap, key), what));
    };
    if (a.sparse.isSparse)
        return fail("sparse", fmt::format("sparse accessors are not supported ({} of {})", use.what,
                                          pointer));
    if (tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type)) != use.components)
        return fail(
            "type",
            fmt::format("{} needs {} components ({}), the accessor has another "
                        "type",
                        use.what, use.components,
                        use.components == 1 ? "SCALAR" : fmt::format("VEC{}", use.components)));
    if (std::find(use.component_types.begin(), use.component_types.end(), a.componentType) ==
        use.component_types.end())
        return fail("componentType",
                    fmt::format("{} cannot be {}", use.what, component_type_name(a.componentType)));
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && use.normalized_integers &&
        !a.normalized)
        return fail("normalized", fmt::format("{} of integer type must be normalized", use.what));
    if (a.count == 0) return fail("count", "an accessor holds at least one element");
    AccessorData d;
    d.count = a.count;
    d.component_type = a.componentType;
    d.component_bytes =
        tinygltf::GetComponentSizeInBytes(static_cast<std::uint32_t>(a.componentType));
    d.normalized = a.normalized;
    const std::uint64_t element = static_cast<std::uint64_t>(d.component_bytes) * use.components;
    // without a bufferView every element is 0 (the base that sparse data overwrites): nothing to
    // draw, and its count bounded by no buffer
    if (a.bufferView < 0)
        return fail("bufferView", fmt::format("missing: an accessor of zeros (no bufferView) "
                                              "cannot hold {}",
                                              use.what));
    auto view = buffer_view_bytes(g, a.bufferView, at(ap, "bufferView"));
    if (!view) return tl::unexpected(view.error());
    const tinygltf::BufferView& v = m.bufferViews[static_cast<std::size_t>(a.bufferView)];
    const std::string vp = fmt::format("/bufferViews/{}", a.bufferView);
    std::uint64_t stride = element;
    if (v.byteStride != 0) {
        if (v.byteStride < element || v.byteStride > 252)
            return tl::unexpected(
                problem(g.path, vp + "/byteStride",
                        fmt::format("{} bytes (the {} of accessor {} take {}; at most 252)",
                                    v.byteStride, use.what, index, element)));
        stride = v.byteStride;
    }
    // the last element ends within the view (count < 2^53 and stride <= 252: no overflow)
    const std::uint64_t end = static_cast<std::uint64_t>(a.byteOffset) +
                              (static_cast<std::uint64_t>(a.count) - 1) * stride + element;
    if (static_cast<std::uint64_t>(a.byteOffset) > view->size() || end > view->size())
        return fail("count", fmt::format("{} elements of {} bytes, {} apart, from byte {}, need {} "
                                         "bytes: bufferView {} has {}",
                                         a.count, element, stride, a.byteOffset, end, a.bufferView,
                                         view->size()));
    d.bytes = reinterpret_cast<const unsigned char*>(view->data()) + a.byteOffset;
    d.stride = static_cast<std::size_t>(stride);
    return d;
}

int attribute(const tinygltf::Primitive& p, const char* name) {
    const auto it = p.attributes.find(name);
    return it == p.attributes.end() ? -1 : it->second;
}

const char* mode_name(int mode) {
    static constexpr std::array<const char*, 7> names{"POINTS",      "LINES",     "LINE_LOOP",
                                                      "LINE_STRIP",  "TRIANGLES", "TRIANGLE_STRIP",
                                                      "TRIANGLE_FAN"};
    return mode >= 0 && mode < 7 ? names[static_cast<std::size_t>(mode)] : "unknown";
}

bool triangle_mode(int mode) {
    return mode == TINYGLTF_MODE_TRIANGLES || mode == TINYGLTF_MODE_TRIANGLE_STRIP ||
           mode == TINYGLTF_MODE_TRIANGLE_FAN;
}

// The accessors of a primitive: POSITION, NORMAL and TEXCOORD_0 (count equal), indices.
struct PrimitiveData {
    AccessorData position, normal, texcoord, indices;
    bool has_normal = false, has_texcoord = false, indexed = false;
    std::size_t corners = 0;  // indices (or vertices) drawn
};

tl::expected<PrimitiveData, std::string> primitive_data(const GltfFile& g, int mesh,
                                                        int primitive) {
    const tinygltf::Model& m = g.model;
    if (mesh < 0 || static_cast<std::size_t>(mesh) >= m.meshes.size())
        return tl::unexpected(problem(
            g.path, "/meshes",
            fmt::format("mesh {} does not exist (the file has {})", mesh, m.meshes.size())));
    const auto& primitives = m.meshes[static_cast<std::size_t>(mesh)].primitives;
    const std::string mp = fmt::format("/meshes/{}/primitives", mesh);
    if (primitive < 0 || static_cast<std::size_t>(primitive) >= primitives.size())
        return tl::unexpected(problem(g.path, mp,
                                      fmt::format("primitive {} does not exist (the mesh has {})",
                                                  primitive, primitives.size())));
    const tinygltf::Primitive& p = primitives[static_cast<std::size_t>(primitive)];
    const std::string pp = at(mp, static_cast<std::size_t>(primitive));
    if (!triangle_mode(p.mode))
        return tl::unexpected(
            problem(g.path, pp + "/mode",
                    fmt::format("{} ({}): not triangles", mode_name(p.mode), p.mode)));
    PrimitiveData d;
    const int position = attribute(p, "POSITION");
    if (position < 0)
        return tl::unexpected(problem(g.path, pp + "/attributes/POSITION", "missing"));
    auto read = [&](int index, const char* name, const AccessorUse& use, AccessorData& out,
                    bool& has) -> tl::expected<void, std::string> {
        if (index < 0) return {};
        auto a = accessor_data(g, index, fmt::format("{}/attributes/{}", pp, name), use);
        if (!a) return tl::unexpected(a.error());
        out = *a;
        has = true;
        return {};
    };
    bool has_position = false;
    for (auto r :
         {read(position, "POSITION", kPositionUse, d.position, has_position),
          read(attribute(p, "NORMAL"), "NORMAL", kNormalUse, d.normal, d.has_normal),
          read(attribute(p, "TEXCOORD_0"), "TEXCOORD_0", kTexcoordUse, d.texcoord, d.has_texcoord)})
        if (!r) return tl::unexpected(r.error());
    const std::size_t vertices = d.position.count;
    if (vertices > std::numeric_limits<std::uint32_t>::max())
        return tl::unexpected(problem(g.path, fmt::format("/accessors/{}/count", position),
                                      "more than 2^32 - 1 vertices"));
    for (const auto& [name, index, a, has] :
         {std::tuple{"NORMAL", attribute(p, "NORMAL"), &d.normal, d.has_normal},
          std::tuple{"TEXCOORD_0", attribute(p, "TEXCOORD_0"), &d.texcoord, d.has_texcoord}})
        if (has && a->count != vertices)
            return tl::unexpected(problem(
                g.path, fmt::format("/accessors/{}/count", index),
                fmt::format("{} has {} elements, POSITION (accessor {}) {}: they must be equal",
                            name, a->count, position, vertices)));
    d.corners = vertices;
    if (p.indices >= 0) {
        auto a = accessor_data(g, p.indices, pp + "/indices", kIndicesUse);
        if (!a) return tl::unexpected(a.error());
        d.indices = *a;
        d.indexed = true;
        d.corners = a->count;
    }
    const std::size_t minimum = 3;
    if (d.corners < minimum || (p.mode == TINYGLTF_MODE_TRIANGLES && d.corners % 3 != 0))
        return tl::unexpected(problem(
            g.path,
            d.indexed ? fmt::format("/accessors/{}/count", p.indices)
                      : fmt::format("/accessors/{}/count", position),
            fmt::format("{} {}: {} needs {}", d.corners, d.indexed ? "indices" : "vertices",
                        mode_name(p.mode),
                        p.mode == TINYGLTF_MODE_TRIANGLES ? "a multiple of 3" : "at least 3")));
    return d;
}

// --- images ------------------------------------------------------------------------------------

// An image's encoded bytes: its URI's (kept by keep_encoded) or its bufferView's.
tl::expected<std::string_view, std::string> image_bytes(const GltfFile& g, int image) {
    const tinygltf::Model& m = g.model;
    if (image < 0 || static_cast<std::size_t>(image) >= m.images.size())
        return tl::unexpected(problem(
            g.path, "/images",
            fmt::format("image {} does not exist (the file has {})", image, m.images.size())));
    const tinygltf::Image& i = m.images[static_cast<std::size_t>(image)];
    const std::string ip = fmt::format("/images/{}", image);
    if (i.bufferView >= 0) return buffer_view_bytes(g, i.bufferView, ip + "/bufferView");
    if (i.image.empty())
        return tl::unexpected(
            problem(g.path, ip + "/uri",
                    fmt::format("cannot read \"{}\" (beside {}: a missing or unreadable file)",
                                config::printable(i.uri), config::printable(g.path))));
    return std::string_view(reinterpret_cast<const char*>(i.image.data()), i.image.size());
}

std::uint32_t be32(std::string_view b, std::size_t at) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) << 24 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 16 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 8 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3]));
}

// The pixel count an encoded PNG or JPEG declares (its IHDR, its first SOF segment); 0 when it
// is neither or declares none. Checked before decoding: stb_image would allocate what it says.
std::uint64_t declared_pixels(std::string_view b) {
    if (b.size() >= 24 && b.substr(0, 8) == "\x89PNG\r\n\x1a\n" && b.substr(12, 4) == "IHDR")
        return static_cast<std::uint64_t>(be32(b, 16)) * be32(b, 20);
    if (b.size() < 4 || static_cast<unsigned char>(b[0]) != 0xFF ||
        static_cast<unsigned char>(b[1]) != 0xD8)
        return 0;
    std::size_t p = 2;
    while (p + 4 <= b.size()) {
        if (static_cast<unsigned char>(b[p]) != 0xFF) return 0;
        const unsigned char marker = static_cast<unsigned char>(b[p + 1]);
        if (marker == 0xFF) {  // fill byte
            ++p;
            continue;
        }
        const std::size_t length = static_cast<std::size_t>(static_cast<unsigned char>(b[p + 2]))
                                       << 8 |
                                   static_cast<unsigned char>(b[p + 3]);
        const bool sof =
            marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
        if (sof && p + 9 <= b.size()) {
            const std::uint64_t h = static_cast<std::uint64_t>(static_cast<unsigned char>(b[p + 5]))
                                        << 8 |
                                    static_cast<unsigned char>(b[p + 6]);
            const std::uint64_t w = static_cast<std::uint64_t>(static_cast<unsigned char>(b[p + 7]))
                                        << 8 |
                                    static_cast<unsigned char>(b[p + 8]);
            return w * h;
        }
        p += 2 + length;
    }
    return 0;
}

// A PNG whose chunks each fit in its bytes (length, type, data, CRC), or not a PNG. stb_image
// grows its buffer to a chunk's declared length before it reads the chunk: a 2 GB IDAT length
// in a 69-byte file would allocate 2 GB.
bool png_chunks_fit(std::string_view b) {
    if (!(b.size() >= 8 && b.substr(0, 8) == "\x89PNG\r\n\x1a\n")) return true;
    for (std::size_t p = 8; p < b.size();) {
        if (b.size() - p < 12) return false;
        const std::uint64_t length = be32(b, p);
        if (length > b.size() - p - 12) return false;
        if (b.substr(p + 4, 4) == "IEND") return true;
        p += 12 + static_cast<std::size_t>(length);
    }
    return false;  // no IEND
}

bool png_or_jpeg(std::string_view b) {
    return (b.size() >= 8 && b.substr(0, 8) == "\x89PNG\r\n\x1a\n") ||
           (b.size() >= 3 && b.substr(0, 3) == "\xFF\xD8\xFF");
}

// --- the importer ------------------------------------------------------------------------------

// Extensions the importer maps (docs/import.md).
constexpr std::array<std::string_view, 3> kSupportedExtensions{
    "KHR_lights_punctual", "KHR_materials_emissive_strength", "KHR_materials_ior"};

bool supported_extension(std::string_view name) {
    return std::find(kSupportedExtensions.begin(), kSupportedExtensions.end(), name) !=
           kSupportedExtensions.end();
}

// 683 lm/W (the luminous efficacy of 555 nm light, the definition of the candela): glTF's
// candela and lux are read as W/sr and W/m^2 of the renderer's RGB radiometry by this factor.
constexpr double kLumensPerWatt = 683.0;

// The film made when no sidecar sets one: this many rows, the columns from the aspect ratio.
constexpr int kFilmHeight = 480;
constexpr double kDefaultAspect = 4.0 / 3.0;
// The camera made for a scene without one: this vertical field of view, looking down -z.
constexpr double kDefaultYfov = 0.6911;  // 39.6 degrees, Blender's default camera

glm::dmat4 local_matrix(const tinygltf::Node& n) {
    if (n.matrix.size() == 16) return glm::make_mat4(n.matrix.data());  // column-major, as glm
    glm::dmat4 m(1.0);
    if (n.translation.size() == 3)
        m = glm::translate(m, glm::dvec3(n.translation[0], n.translation[1], n.translation[2]));
    if (n.rotation.size() == 4) {
        const glm::dquat q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);  // w x y z
        const double length = glm::length(q);
        if (length > 0.0) m *= glm::mat4_cast(q / length);
    }
    if (n.scale.size() == 3) m = glm::scale(m, glm::dvec3(n.scale[0], n.scale[1], n.scale[2]));
    return m;
}

json row_major(const glm::dmat4& m) {
    json rows = json::array();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) rows.push_back(m[c][r]);
    return rows;
}

json vec3_json(const glm::dvec3& v) {
    return json::array({v.x, v.y, v.z});
}

// Merges `patch` over `target`, RFC 7386 style (objects key by key, null removes a key), except
// that arrays at the top level (shapes, lights, volumes) are appended to.
void merge_sidecar(json& target, const json& patch) {
    for (const auto& [key, value] : patch.items()) {
        if (value.is_array() && target.contains(key) && target[key].is_array()) {
            for (const json& v : value) target[key].push_back(v);
        } else if (value.is_null()) {
            target.erase(key);
        } else if (value.is_object() && target.contains(key) && target[key].is_object()) {
            target[key].merge_patch(value);
        } else {
            target[key] = value;
        }
    }
}

// The sidecar's file names (the native keys that name files) are relative to the glTF file's
// folder, as the sidecar sits beside it; written relative to `to` instead, so that a converted
// scene elsewhere finds them. A name that is absolute, or not found there (a lens the search
// path finds), is left as it is.
void rebase_file_names(json& v, const fs::path& from, const fs::path& to) {
    static constexpr std::array<std::string_view, 6> kFileKeys{
        "lens", "file", "texture", "map", "aperture_mask", "normal_map"};
    if (v.is_array()) {
        for (json& x : v) rebase_file_names(x, from, to);
        return;
    }
    if (!v.is_object()) return;
    for (auto& [key, value] : v.items()) {
        const bool names_file = value.is_string() && std::find(kFileKeys.begin(), kFileKeys.end(),
                                                               key) != kFileKeys.end();
        if (!names_file) {
            rebase_file_names(value, from, to);
            continue;
        }
        const fs::path name = value.get<std::string>();
        std::error_code ec;
        if (name.is_absolute() || !fs::exists(from / name, ec)) continue;
        const fs::path rebased = fs::relative(fs::absolute(from / name, ec), to, ec);
        if (!ec && !rebased.empty()) value = rebased.generic_string();
    }
}

class Importer {
public:
    Importer(const GltfFile& g, const ImportOptions& options) : g_(g), options_(options) {
        const std::string base = options.paths_relative_to.empty() ? config::scene_folder(g.path)
                                                                   : options.paths_relative_to;
        std::error_code ec;
        const fs::path relative =
            fs::relative(fs::absolute(g.path, ec), fs::absolute(base, ec), ec);
        file_ = ec || relative.empty() ? fs::absolute(g.path).lexically_normal().string()
                                       : relative.generic_string();
    }

    tl::expected<Imported, std::string> run() {
        out_.scene = json::object();
        out_.scene["description"] =
            fmt::format("imported from {}", fs::path(g_.path).filename().string());
        extensions();
        if (ok()) materials();
        if (ok()) walk();
        if (ok()) camera();
        if (!ok()) return tl::unexpected(error_);
        return std::move(out_);
    }

private:
    const GltfFile& g_;
    const ImportOptions& options_;
    std::string file_;  // the glTF file as the native scene names it
    Imported out_;
    std::set<std::string> noted_;
    std::string error_;
    std::vector<std::string> material_names_;  // per glTF material
    std::string default_material_;             // for primitives without one, made on first use
    std::vector<int> image_of_texture_;        // -1: a texture without a usable source
    glm::dvec3 bounds_lo_{std::numeric_limits<double>::max()}, bounds_hi_{-bounds_lo_};
    const tinygltf::Node* camera_node_ = nullptr;
    glm::dmat4 camera_world_{1.0};
    int camera_node_index_ = -1;

    bool ok() const { return error_.empty(); }

    void fail(const std::string& pointer, std::string_view what) {
        if (error_.empty()) error_ = problem(g_.path, pointer, what);
    }

    // What is dropped or approximated, each once (at the first pointer it applies to); an error
    // under options.strict.
    void note(const std::string& pointer, std::string_view what) {
        if (options_.strict) {
            fail(pointer, fmt::format("{} (strict import)", what));
            return;
        }
        if (noted_.insert(std::string(what)).second)
            out_.notes.push_back(problem(g_.path, pointer, what));
    }

    // An extension lensbake does not map, used at `pointer`: noted once, where extensionsUsed
    // lists it (or here, when that list leaves it out).
    void note_extension(const std::string& pointer, const std::string& name) {
        note(pointer, fmt::format("{} is not supported: what it adds is not rendered",
                                  config::printable(name)));
    }

    const json* json_at(const std::string& pointer) const {
        const json::json_pointer p(pointer);
        return g_.json.contains(p) ? &g_.json.at(p) : nullptr;
    }

    // extensionsRequired that lensbake does not map: an error; extensionsUsed: a note each.
    void extensions() {
        for (std::size_t i = 0; i < g_.model.extensionsRequired.size() && ok(); ++i) {
            const std::string& name = g_.model.extensionsRequired[i];
            if (!supported_extension(name))
                fail(at("/extensionsRequired", i),
                     fmt::format("the file requires {}, which lensbake does not support",
                                 config::printable(name)));
        }
        for (std::size_t i = 0; i < g_.model.extensionsUsed.size() && ok(); ++i) {
            const std::string& name = g_.model.extensionsUsed[i];
            if (!supported_extension(name)) note_extension(at("/extensionsUsed", i), name);
        }
    }

    // --- materials ---------------------------------------------------------------------------

    // The image a textureInfo names, or -1 (with a note) when its texture has none lensbake
    // reads.
    int texture_image(const tinygltf::Model& m, int texture, int tex_coord,
                      const std::string& pointer) {
        if (texture < 0 || static_cast<std::size_t>(texture) >= m.textures.size()) {
            fail(pointer + "/index", fmt::format("texture {} does not exist (the file has {})",
                                                 texture, m.textures.size()));
            return -1;
        }
        const tinygltf::Texture& t = m.textures[static_cast<std::size_t>(texture)];
        const std::string tp = fmt::format("/textures/{}", texture);
        if (tex_coord != 0)
            note(pointer + "/texCoord",
                 fmt::format("TEXCOORD_{} is not read: the texture is looked up at TEXCOORD_0",
                             tex_coord));
        if (const json* info = json_at(pointer); info && info->contains("extensions"))
            for (const auto& [name, value] : (*info)["extensions"].items())
                note_extension(pointer + "/extensions/" + token(name), name);
        if (t.sampler >= 0) {
            if (static_cast<std::size_t>(t.sampler) >= m.samplers.size()) {
                fail(tp + "/sampler", fmt::format("sampler {} does not exist (the file has {})",
                                                  t.sampler, m.samplers.size()));
                return -1;
            }
            const tinygltf::Sampler& s = m.samplers[static_cast<std::size_t>(t.sampler)];
            if (s.wrapS != TINYGLTF_TEXTURE_WRAP_REPEAT || s.wrapT != TINYGLTF_TEXTURE_WRAP_REPEAT)
                note(fmt::format("/samplers/{}", t.sampler),
                     "clamped and mirrored wrapping are rendered as repeat");
            if (s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST)
                note(fmt::format("/samplers/{}/magFilter", t.sampler),
                     "nearest filtering is rendered bilinear");
        }
        if (t.source < 0) {
            note(tp,
                 "the texture has no source lensbake reads (an extension's image format?): "
                 "dropped");
            return -1;
        }
        if (static_cast<std::size_t>(t.source) >= m.images.size()) {
            fail(tp + "/source", fmt::format("image {} does not exist (the file has {})", t.source,
                                             m.images.size()));
            return -1;
        }
        auto bytes = image_bytes(g_, t.source);
        if (!bytes) {
            error_ = error_.empty() ? bytes.error() : error_;
            return -1;
        }
        if (!png_or_jpeg(*bytes)) {
            fail(fmt::format("/images/{}", t.source),
                 "not a PNG or JPEG image (the formats lensbake decodes)");
            return -1;
        }
        return t.source;
    }

    // {"texture": FILE, "gltf_image": I, ...}
    json texture_json(int image) const { return json{{"texture", file_}, {"gltf_image", image}}; }

    static double clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

    void materials() {
        const tinygltf::Model& m = g_.model;
        json& block = out_.scene["materials"];
        block = json::object();
        for (std::size_t i = 0; i < m.materials.size() && ok(); ++i) {
            const tinygltf::Material& x = m.materials[i];
            const std::string p = at("/materials", i);
            std::string name =
                x.name.empty() ? fmt::format("material {}", i) : fmt::format("{} {}", i, x.name);
            material_names_.push_back(name);
            const tinygltf::PbrMetallicRoughness& pbr = x.pbrMetallicRoughness;
            const std::string pp = p + "/pbrMetallicRoughness";
            json mat{{"type", "principled"}};
            // base colour: the factor times the texture (native: the texture's scale)
            const glm::dvec3 base(clamp01(pbr.baseColorFactor[0]), clamp01(pbr.baseColorFactor[1]),
                                  clamp01(pbr.baseColorFactor[2]));
            const json base_value = vec3_json(base);
            if (pbr.baseColorTexture.index >= 0) {
                const int image =
                    texture_image(m, pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord,
                                  pp + "/baseColorTexture");
                if (image >= 0) {
                    json t = texture_json(image);
                    t["scale"] = base_value;
                    mat["base_color"] = t;
                } else {
                    mat["base_color"] = base_value;
                }
            } else {
                mat["base_color"] = base_value;
            }
            // metallic (B) and roughness (G) of one texture, times the factors
            const double metallic = clamp01(pbr.metallicFactor);
            const double roughness = clamp01(pbr.roughnessFactor);
            mat["metallic"] = metallic;
            mat["roughness"] = roughness;
            if (pbr.metallicRoughnessTexture.index >= 0) {
                const int image = texture_image(m, pbr.metallicRoughnessTexture.index,
                                                pbr.metallicRoughnessTexture.texCoord,
                                                pp + "/metallicRoughnessTexture");
                if (image >= 0) {
                    json t = texture_json(image);
                    t["channel"] = 2;
                    t["scale"] = metallic;
                    mat["metallic"] = t;
                    t["channel"] = 1;
                    t["scale"] = roughness;
                    mat["roughness"] = t;
                }
            }
            if (x.normalTexture.index >= 0) {
                const int image = texture_image(m, x.normalTexture.index, x.normalTexture.texCoord,
                                                p + "/normalTexture");
                if (image >= 0) mat["normal_map"] = texture_json(image);
                if (x.normalTexture.scale != 1.0)
                    note(p + "/normalTexture/scale",
                         fmt::format("a normal scale of {:g} is rendered as 1",
                                     x.normalTexture.scale));
            }
            if (x.occlusionTexture.index >= 0)
                note(p + "/occlusionTexture",
                     "ambient occlusion maps are not used (the renderer computes occlusion)");
            if (x.alphaMode != "OPAQUE")  // OPAQUE ignores alpha, as the renderer does
                note(p + "/alphaMode",
                     fmt::format("alphaMode {} is not rendered: the surface is opaque",
                                 config::printable(x.alphaMode)));
            if (!x.doubleSided)
                note(p + "/doubleSided", "single-sided materials are rendered two-sided");
            const json* ext = json_at(p + "/extensions");
            if (ext && ext->contains("KHR_materials_ior")) {
                const double ior = (*ext)["KHR_materials_ior"].value("ior", 1.5);
                if (ior > 1.0 && ior <= 4.0)
                    mat["ior"] = ior;
                else
                    note(p + "/extensions/KHR_materials_ior/ior",
                         fmt::format("an index of {:g} is outside (1, 4]: 1.5", ior));
            }
            if (ext)
                for (const auto& [extension, value] : ext->items())
                    if (!supported_extension(extension))
                        note_extension(p + "/extensions/" + token(extension), extension);
            // emission: the native emissive material (a glow over a diffuse base)
            double strength = 1.0;
            if (ext && ext->contains("KHR_materials_emissive_strength"))
                strength = (*ext)["KHR_materials_emissive_strength"].value("emissiveStrength", 1.0);
            const glm::dvec3 emission =
                glm::max(glm::dvec3(x.emissiveFactor[0], x.emissiveFactor[1], x.emissiveFactor[2]) *
                             strength,
                         glm::dvec3(0.0));
            if (std::max({emission.x, emission.y, emission.z}) > 0.0) {
                json glow{{"type", "emissive"},
                          {"radiance", vec3_json(emission)},
                          {"albedo", mat["base_color"]}};
                note(p + "/emissiveFactor",
                     "an emissive material is rendered as a glow over a diffuse base colour "
                     "(its metallic, roughness and normal map are dropped)");
                if (x.emissiveTexture.index >= 0)
                    note(p + "/emissiveTexture",
                         "emissive textures are not supported: the surface glows evenly at "
                         "emissiveFactor");
                mat = std::move(glow);
            }
            block[name] = std::move(mat);
        }
    }

    const std::string& material_of(int index) {
        if (index >= 0 && static_cast<std::size_t>(index) < material_names_.size())
            return material_names_[static_cast<std::size_t>(index)];
        if (default_material_.empty()) {
            default_material_ = "default";  // the spec's default: white, metallic 1, rough 1
            while (out_.scene["materials"].contains(default_material_)) default_material_ += "'";
            out_.scene["materials"][default_material_] = json{
                {"type", "principled"}, {"base_color", 1.0}, {"metallic", 1.0}, {"roughness", 1.0}};
        }
        return default_material_;
    }

    // --- the node hierarchy --------------------------------------------------------------------

    void walk() {
        const tinygltf::Model& m = g_.model;
        out_.scene["shapes"] = json::array();
        out_.scene["lights"] = json::array();
        if (m.scenes.empty()) {
            note("/scenes", "the file has no scene: nothing but the camera is imported");
            return;
        }
        const int scene = m.defaultScene >= 0 ? m.defaultScene : 0;
        if (static_cast<std::size_t>(scene) >= m.scenes.size()) {
            fail("/scene",
                 fmt::format("scene {} does not exist (the file has {})", scene, m.scenes.size()));
            return;
        }
        if (m.scenes.size() > 1)
            note("/scenes", fmt::format("only scene {} of {} is imported", scene, m.scenes.size()));
        // depth first without recursion; a node reached twice is a cycle or a second parent
        std::vector<char> reached(m.nodes.size(), 0);
        struct Visit {
            int node;
            glm::dmat4 parent;
            std::string pointer;  // where the node is named
        };
        std::vector<Visit> stack;
        const auto& roots = m.scenes[static_cast<std::size_t>(scene)].nodes;
        for (std::size_t i = roots.size(); i-- > 0;)
            stack.push_back(
                {roots[i], glm::dmat4(1.0), fmt::format("/scenes/{}/nodes/{}", scene, i)});
        while (!stack.empty() && ok()) {
            const Visit v = std::move(stack.back());
            stack.pop_back();
            if (v.node < 0 || static_cast<std::size_t>(v.node) >= m.nodes.size()) {
                fail(v.pointer, fmt::format("node {} does not exist (the file has {})", v.node,
                                            m.nodes.size()));
                return;
            }
            if (reached[static_cast<std::size_t>(v.node)]) {
                fail(v.pointer, fmt::format("node {} is reached twice: the nodes must form trees "
                                            "(a cycle, or a node with two parents)",
                                            v.node));
                return;
            }
            reached[static_cast<std::size_t>(v.node)] = 1;
            const tinygltf::Node& n = m.nodes[static_cast<std::size_t>(v.node)];
            const std::string np = fmt::format("/nodes/{}", v.node);
            const glm::dmat4 world = v.parent * local_matrix(n);
            node(n, v.node, np, world);
            for (std::size_t i = n.children.size(); i-- > 0;)
                stack.push_back({n.children[i], world, at(np + "/children", i)});
        }
    }

    void node(const tinygltf::Node& n, int index, const std::string& np, const glm::dmat4& world) {
        const tinygltf::Model& m = g_.model;
        if (n.skin >= 0) note(np + "/skin", "skins are not applied: the mesh in its bind pose");
        if (!n.weights.empty()) note(np + "/weights", "morph targets are not applied");
        // as the scene reader's transform.matrix: |det| against the columns' lengths
        const glm::dmat3 linear(world);
        const double columns =
            glm::length(linear[0]) * glm::length(linear[1]) * glm::length(linear[2]);
        const bool singular =
            !(std::abs(glm::determinant(linear)) > 1e-9 * columns && columns > 0.0);
        if (n.camera >= 0 && !camera_node_) {
            if (static_cast<std::size_t>(n.camera) >= m.cameras.size()) {
                fail(np + "/camera", fmt::format("camera {} does not exist (the file has {})",
                                                 n.camera, m.cameras.size()));
                return;
            }
            if (m.cameras[static_cast<std::size_t>(n.camera)].type != "perspective") {
                note(fmt::format("/cameras/{}/type", n.camera),
                     fmt::format(
                         "{} cameras are not supported: skipped",
                         config::printable(m.cameras[static_cast<std::size_t>(n.camera)].type)));
            } else {
                camera_node_ = &n;
                camera_world_ = world;
                camera_node_index_ = index;
            }
        } else if (n.camera >= 0) {
            note(np + "/camera",
                 "the scene has more than one camera: the first one reached "
                 "(depth first) is imported");
        }
        if (n.mesh >= 0) {
            if (static_cast<std::size_t>(n.mesh) >= m.meshes.size()) {
                fail(np + "/mesh", fmt::format("mesh {} does not exist (the file has {})", n.mesh,
                                               m.meshes.size()));
                return;
            }
            if (singular)
                note(np, "a node whose transform is singular (a scale of 0) is not imported");
            else
                mesh(n.mesh, world);
        }
        const json* light = json_at(np + "/extensions/KHR_lights_punctual/light");
        if (light && ok()) punctual_light(light->get<int>(), np, world);
    }

    void mesh(int index, const glm::dmat4& world) {
        const tinygltf::Mesh& mesh = g_.model.meshes[static_cast<std::size_t>(index)];
        const std::string mp = fmt::format("/meshes/{}", index);
        for (std::size_t i = 0; i < mesh.primitives.size() && ok(); ++i) {
            const tinygltf::Primitive& p = mesh.primitives[i];
            const std::string pp = at(mp + "/primitives", i);
            if (!triangle_mode(p.mode)) {
                note(pp + "/mode", fmt::format("{} primitives are not rendered (triangles only)",
                                               mode_name(p.mode)));
                continue;
            }
            if (!p.targets.empty()) note(pp + "/targets", "morph targets are not applied");
            const Box* box = primitive_box(index, static_cast<int>(i));
            if (!box) return;
            for (int corner = 0; corner < 8; ++corner) {
                const glm::dvec3 q(world * glm::dvec4(box->corner(corner), 1.0));
                bounds_lo_ = glm::min(bounds_lo_, q), bounds_hi_ = glm::max(bounds_hi_, q);
            }
            json shape{{"type", "mesh"},
                       {"file", file_},
                       {"gltf_mesh", index},
                       {"gltf_primitive", i},
                       {"material", material_of(p.material)}};
            if (world != glm::dmat4(1.0)) shape["transform"] = json{{"matrix", row_major(world)}};
            out_.scene["shapes"].push_back(std::move(shape));
        }
    }

    struct Box {
        glm::dvec3 lo, hi;
        glm::dvec3 corner(int i) const {
            return {i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z};
        }
    };
    std::map<std::pair<int, int>, Box> primitive_boxes_;  // (mesh, primitive) -> its box

    // A primitive's accessors checked (primitive_data) and the box of its vertices (for the
    // camera made when the file has none), once per primitive however many nodes instance it:
    // POSITION's min and max where the file gives them, else its vertices. nullptr: an error.
    const Box* primitive_box(int mesh, int primitive) {
        const auto key = std::make_pair(mesh, primitive);
        if (const auto it = primitive_boxes_.find(key); it != primitive_boxes_.end())
            return &it->second;
        auto data = primitive_data(g_, mesh, primitive);
        if (!data) {
            error_ = data.error();
            return nullptr;
        }
        const int position = attribute(g_.model.meshes[static_cast<std::size_t>(mesh)]
                                           .primitives[static_cast<std::size_t>(primitive)],
                                       "POSITION");
        const tinygltf::Accessor& a = g_.model.accessors[static_cast<std::size_t>(position)];
        Box box;
        if (a.minValues.size() == 3 && a.maxValues.size() == 3) {
            box.lo = glm::dvec3(a.minValues[0], a.minValues[1], a.minValues[2]);
            box.hi = glm::dvec3(a.maxValues[0], a.maxValues[1], a.maxValues[2]);
        } else {
            box.lo = glm::dvec3(std::numeric_limits<double>::max());
            box.hi = -box.lo;
            for (std::size_t i = 0; i < data->position.count; ++i) {
                const glm::dvec3 p(data->position.value(i, 0), data->position.value(i, 1),
                                   data->position.value(i, 2));
                box.lo = glm::min(box.lo, p), box.hi = glm::max(box.hi, p);
            }
        }
        return &primitive_boxes_.emplace(key, box).first->second;
    }

    // --- lights ----------------------------------------------------------------------------------

    void punctual_light(int index, const std::string& np, const glm::dmat4& world) {
        const std::string lp = fmt::format("/extensions/KHR_lights_punctual/lights/{}", index);
        const json* l = json_at(lp);
        if (!l) {
            fail(np + "/extensions/KHR_lights_punctual/light",
                 fmt::format("light {} does not exist", index));
            return;
        }
        const std::string type = l->value("type", "");
        glm::dvec3 color(1.0);
        if (l->contains("color"))
            for (int c = 0; c < 3; ++c)
                color[c] = (*l)["color"][static_cast<std::size_t>(c)].get<double>();
        const double intensity = l->value("intensity", 1.0);
        if (!(intensity >= 0.0) || glm::any(glm::lessThan(color, glm::dvec3(0.0)))) {
            fail(lp, "a light's color and intensity must not be negative");
            return;
        }
        if (l->contains("range")) note(lp + "/range", "a light's range is ignored (no cutoff)");
        const glm::dvec3 emission = color * intensity / kLumensPerWatt;
        const glm::dvec3 position(world[3]);
        const glm::dvec3 axis = glm::dvec3(world * glm::dvec4(0.0, 0.0, -1.0, 0.0));
        json light;
        if (type == "point") {
            light = {{"type", "point"},
                     {"position", vec3_json(position)},
                     {"intensity", vec3_json(emission)}};
        } else if (type == "spot") {
            const json spot = l->value("spot", json::object());
            const double inner = spot.value("innerConeAngle", 0.0);
            const double outer = spot.value("outerConeAngle", std::numbers::pi / 4.0);
            if (!(outer > 0.0 && outer <= std::numbers::pi / 2.0 && inner >= 0.0 &&
                  inner < outer)) {
                fail(lp + "/spot", "expected 0 <= innerConeAngle < outerConeAngle <= pi / 2");
                return;
            }
            if (!(glm::length(axis) > 0.0)) {
                note(np, "a spot light whose transform is singular is not imported");
                return;
            }
            light = {{"type", "spot"},
                     {"position", vec3_json(position)},
                     {"direction", vec3_json(glm::normalize(axis))},
                     {"intensity", vec3_json(emission)},
                     {"cone_deg", glm::degrees(outer)},
                     {"cone_delta_deg", glm::degrees(outer - inner)}};
            note(lp + "/spot",
                 "the spot's falloff between the cone angles is pbrt's smoothstep, "
                 "not glTF's");
        } else if (type == "directional") {
            if (!(glm::length(axis) > 0.0)) {
                note(np, "a directional light whose transform is singular is not imported");
                return;
            }
            light = {{"type", "distant"},
                     {"direction", vec3_json(-glm::normalize(axis))},
                     {"irradiance", vec3_json(emission)},
                     {"angle_deg", 0.0}};
        } else {
            note(lp + "/type",
                 fmt::format("light type {} is not supported: skipped", config::printable(type)));
            return;
        }
        out_.scene["lights"].push_back(std::move(light));
    }

    // --- the camera
    // --------------------------------------------------------------------------------

    // The sidecar NAME.lensbake.json beside NAME.gltf, if there is one.
    fs::path sidecar_path() const { return fs::path(g_.path).replace_extension(".lensbake.json"); }

    tl::expected<json, std::string> sidecar() const {
        const fs::path p = sidecar_path();
        std::error_code ec;
        if (!fs::exists(p, ec)) return json();
        auto loaded = config::load_json(p.string());
        if (!loaded) return tl::unexpected(loaded.error());
        if (!loaded->is_object())
            return tl::unexpected(
                fmt::format("{}: expected a JSON object of scene blocks", p.string()));
        return *loaded;
    }

    // The paraxial optics of the camera block's lens, if it names one (looked up as the scene
    // parser will: in the folder the scene's names are relative to, then the search path).
    tl::expected<std::optional<optics::GaussianOptics>, std::string> lens_optics(
        const json& c) const {
        if (!c.contains("lens") || !c["lens"].is_string()) return std::nullopt;
        const std::string given = c["lens"].get<std::string>();
        // the folder the native scene's names are relative to (its sidecar names rebased to it)
        const std::string folder = options_.paths_relative_to.empty()
                                       ? config::scene_folder(g_.path)
                                       : options_.paths_relative_to;
        const std::string path = config::resolve_scene_path(given, folder);
        if (path.empty())
            return tl::unexpected(
                fmt::format("camera.lens: file not found: \"{}\"", config::printable(given)));
        auto prescription = optics::load_lens(path);
        if (!prescription) return tl::unexpected(prescription.error());
        auto analysed = optics::analyze(*prescription);
        if (!analysed) return tl::unexpected(analysed.error());
        return *analysed;
    }

    // The sensor height that gives the camera block `c` the vertical field of view yfov: a
    // pinhole's exactly (its pinhole at the glTF camera's position); a thin or real lens's at
    // its focus plane, focus_m in front of the sensor, framed as the glTF camera at the
    // sensor's position frames it: sensor = |m| x the plane's height, m the magnification.
    tl::expected<double, std::string> sensor_height_mm(const json& c, double yfov) const {
        const double tan_half = std::tan(0.5 * yfov);
        const std::string type = c.value("type", "");
        auto lens = lens_optics(c);
        if (!lens) return tl::unexpected(lens.error());
        const double f_mm =
            *lens ? (*lens)->efl_mm : c.value("focal_length_mm", camera::kDefaultFocalLengthMm);
        if (type == "pinhole") return 2.0 * f_mm * tan_half;
        const double focus_m = c.value("focus_m", 2.0);
        if (!(focus_m > 0.0)) return tl::unexpected(std::string("camera.focus_m: not positive"));
        double magnification = 0.0;
        if (type == "realistic") {
            if (!*lens) return tl::unexpected(std::string("camera.lens: missing (realistic)"));
            auto focused = optics::focus(**lens, focus_m);
            if (!focused) return tl::unexpected(focused.error());
            magnification = std::abs(focused->magnification);
        } else {  // the thin lens: s_o + s_i = D, 1/s_o + 1/s_i = 1/f
            const double d_mm = 1000.0 * focus_m;
            if (!(d_mm >= 4.0 * f_mm))
                return tl::unexpected(
                    fmt::format("camera.focus_m: a thin lens of {:g} mm cannot focus at {:g} m",
                                f_mm, focus_m));
            const double s_i = 0.5 * (d_mm - std::sqrt(d_mm * d_mm - 4.0 * f_mm * d_mm));
            magnification = s_i / (d_mm - s_i);
        }
        return 2.0 * magnification * 1000.0 * focus_m * tan_half;
    }

    void camera() {
        auto patch = sidecar();
        if (!patch) {
            error_ = patch.error();
            return;
        }
        json& scene = out_.scene;
        glm::dvec3 eye(0.0), forward(0.0, 0.0, -1.0), up(0.0, 1.0, 0.0);
        double yfov = kDefaultYfov, aspect = kDefaultAspect;
        std::string aspect_pointer;  // where the camera's aspectRatio is, when it has one
        if (camera_node_) {
            const tinygltf::Camera& c =
                g_.model.cameras[static_cast<std::size_t>(camera_node_->camera)];
            const std::string cp = fmt::format("/cameras/{}/perspective", camera_node_->camera);
            yfov = c.perspective.yfov;
            if (!(yfov > 0.0 && yfov < std::numbers::pi)) {
                fail(cp + "/yfov",
                     fmt::format("{:g} radians is not a field of view in (0, pi)", yfov));
                return;
            }
            if (c.perspective.aspectRatio > 0.0) {
                aspect = c.perspective.aspectRatio;
                aspect_pointer = cp + "/aspectRatio";
            }
            eye = glm::dvec3(camera_world_[3]);
            forward = glm::dvec3(camera_world_ * glm::dvec4(0.0, 0.0, -1.0, 0.0));
            up = glm::dvec3(camera_world_ * glm::dvec4(0.0, 1.0, 0.0, 0.0));
            if (!(glm::length(glm::cross(forward, up)) > 0.0)) {
                fail(fmt::format("/nodes/{}", camera_node_index_),
                     "the camera node's transform is singular (no view direction)");
                return;
            }
            forward = glm::normalize(forward);
            up = glm::normalize(up);
        } else if (bounds_lo_.x <= bounds_hi_.x) {
            // no camera: looking down -z at the meshes' bounding sphere, which fills the height
            const glm::dvec3 center = 0.5 * (bounds_lo_ + bounds_hi_);
            const double radius = std::max(0.5 * glm::length(bounds_hi_ - bounds_lo_), 1e-3);
            eye = center + glm::dvec3(0.0, 0.0, radius / std::sin(0.5 * yfov));
            note("/cameras", "the scene has no camera: one looks down -z at the meshes");
        } else {
            note("/cameras",
                 "the scene has no camera and no meshes: a camera at the origin looks down -z");
        }
        scene["film"] =
            json{{"width", std::max(1, static_cast<int>(std::lround(kFilmHeight * aspect)))},
                 {"height", kFilmHeight}};
        scene["camera"] = options_.lens.empty()
                              ? json{{"type", "pinhole"}}
                              : json{{"type", "realistic"}, {"lens", options_.lens}};
        const bool placed = patch->is_object() && patch->contains("camera") &&
                            (*patch)["camera"].is_object() &&
                            (*patch)["camera"].contains("position");
        if (patch->is_object()) {
            json names = *patch;
            if (!options_.paths_relative_to.empty()) {
                std::error_code ec;
                rebase_file_names(names, fs::absolute(config::scene_folder(g_.path), ec),
                                  fs::absolute(options_.paths_relative_to, ec));
            }
            merge_sidecar(scene, names);
        }
        json& c = scene["camera"];
        const json& f = scene["film"];
        if (!c.is_object() || !f.is_object()) return;  // the scene parser says what is wrong
        const json width = f.value("width", json(200)), height = f.value("height", json(200));
        if (!width.is_number_integer() || !height.is_number_integer() || width.get<int>() < 1 ||
            height.get<int>() < 1)
            return;
        const double film_aspect = width.get<double>() / height.get<double>();
        if (!aspect_pointer.empty() && std::abs(film_aspect - aspect) > 1e-3 * aspect)
            note(aspect_pointer, fmt::format("the film ({} x {}) is not of the camera's aspect, "
                                             "{:g}: the vertical field of view is kept",
                                             width.get<int>(), height.get<int>(), aspect));
        if (!c.contains("sensor_mm")) {
            auto sensor_h = sensor_height_mm(c, yfov);
            if (!sensor_h) {  // named by the file that set the camera up
                error_ = fmt::format(
                    "{}: {}",
                    config::printable(patch->is_object() ? sidecar_path().string() : g_.path),
                    sensor_h.error());
                return;
            }
            c["sensor_mm"] = json::array({*sensor_h * film_aspect, *sensor_h});
            // a pinhole's sensor is its focal length behind the pinhole, the glTF camera
            if (c.value("type", "") == "pinhole" && !placed) {
                auto lens = lens_optics(c);
                const double f_mm = lens && *lens
                                        ? (*lens)->efl_mm
                                        : c.value("focal_length_mm", camera::kDefaultFocalLengthMm);
                eye -= forward * (f_mm * 1e-3);
            }
        }
        if (!c.contains("position")) c["position"] = vec3_json(eye);
        if (!c.contains("look_at")) c["look_at"] = vec3_json(eye + forward);
        if (!c.contains("up")) c["up"] = vec3_json(up);
    }
};

}  // namespace

tl::expected<std::shared_ptr<const GltfFile>, std::string> parse_gltf(std::string_view bytes,
                                                                      const std::string& path,
                                                                      bool external_files) {
    auto g = std::make_shared<GltfFile>();
    g->path = path;
    const bool binary = is_glb(bytes);
    std::string_view text = bytes;
    std::size_t length = bytes.size();
    if (binary) {
        auto chunk = glb_json(bytes, path, length);
        if (!chunk) return tl::unexpected(chunk.error());
        text = *chunk;
    }
    auto parsed = config::parse_json(text, path);
    if (!parsed) return tl::unexpected(parsed.error());
    g->json = std::move(*parsed);
    JsonCheck check(path);
    if (auto checked = check.check(g->json); !checked) return tl::unexpected(checked.error());
    if (auto uris = check_uris(g->json, path, external_files, binary); !uris)
        return tl::unexpected(uris.error());

    tinygltf::TinyGLTF loader;
    FileAccess access;
    access.allowed = external_files;
    loader.SetImageLoader(keep_encoded, nullptr);
    loader.SetFsCallbacks(tinygltf::FsCallbacks{file_exists, expand_path, read_whole_file,
                                                write_whole_file, &access});
    std::string err, warn;
    const std::string base_dir = config::scene_folder(path);
    if (length > std::numeric_limits<unsigned int>::max())
        return tl::unexpected(fmt::format("{}: larger than 4 GiB", config::printable(path)));
    const bool loaded =
        binary ? loader.LoadBinaryFromMemory(&g->model, &err, &warn,
                                             reinterpret_cast<const unsigned char*>(bytes.data()),
                                             static_cast<unsigned int>(length), base_dir)
               : loader.LoadASCIIFromString(&g->model, &err, &warn, text.data(),
                                            static_cast<unsigned int>(text.size()), base_dir);
    if (!loaded) {
        std::string why = !access.error.empty() ? access.error : one_line(err);
        if (why.empty()) why = one_line(warn);
        return tl::unexpected(fmt::format("{}: {}", config::printable(path),
                                          why.empty() ? "tinygltf could not read it" : why));
    }
    for (std::size_t i = 0; i < g->model.buffers.size(); ++i)
        if (g->model.buffers[i].data.size() < g->model.buffers[i].data.capacity() / 2)
            g->model.buffers[i].data.shrink_to_fit();
    return std::shared_ptr<const GltfFile>(std::move(g));
}

tl::expected<Imported, std::string> import_gltf_file(const GltfFile& file,
                                                     const ImportOptions& options) {
    return Importer(file, options).run();
}

tl::expected<Imported, std::string> import_gltf(const std::string& path,
                                                const ImportOptions& options) {
    auto bytes = config::read_input_file(path, config::kMaxMeshFileBytes, "glTF file");
    if (!bytes) return tl::unexpected(bytes.error());
    auto file = parse_gltf(*bytes, path, true);
    if (!file) return tl::unexpected(file.error());
    return import_gltf_file(**file, options);
}

tl::expected<TriangleMesh, std::string> load_gltf_primitive(const GltfFile& g, int mesh,
                                                            int primitive) {
    auto data = primitive_data(g, mesh, primitive);
    if (!data) return tl::unexpected(data.error());
    const PrimitiveData& d = *data;
    const int mode = g.model.meshes[static_cast<std::size_t>(mesh)]
                         .primitives[static_cast<std::size_t>(primitive)]
                         .mode;
    const int position_accessor = attribute(g.model.meshes[static_cast<std::size_t>(mesh)]
                                                .primitives[static_cast<std::size_t>(primitive)],
                                            "POSITION");
    TriangleMesh out;
    out.path = fmt::format("{}#/meshes/{}/primitives/{}", g.path, mesh, primitive);
    const std::size_t vertices = d.position.count;
    // the corners' vertex indices, checked
    const auto corner = [&](std::size_t i) -> std::uint32_t {
        return d.indexed ? d.indices.index(i) : static_cast<std::uint32_t>(i);
    };
    const std::size_t triangles = mode == TINYGLTF_MODE_TRIANGLES ? d.corners / 3 : d.corners - 2;
    out.triangles.reserve(triangles);
    for (std::size_t t = 0; t < triangles; ++t) {
        glm::uvec3 tri;
        if (mode == TINYGLTF_MODE_TRIANGLES)
            tri = {corner(3 * t), corner(3 * t + 1), corner(3 * t + 2)};
        else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP)  // every other one turned to keep winding
            tri = t % 2 == 0 ? glm::uvec3(corner(t), corner(t + 1), corner(t + 2))
                             : glm::uvec3(corner(t + 1), corner(t), corner(t + 2));
        else
            tri = {corner(t + 1), corner(t + 2), corner(0)};
        for (int k = 0; k < 3; ++k)
            if (tri[k] >= vertices)
                return tl::unexpected(problem(
                    g.path,
                    fmt::format("/accessors/{}",
                                g.model.meshes[static_cast<std::size_t>(mesh)]
                                    .primitives[static_cast<std::size_t>(primitive)]
                                    .indices),
                    fmt::format("an index is {}, beyond the {} vertices of POSITION (accessor {})",
                                tri[k], vertices, position_accessor)));
        out.triangles.push_back(tri);
    }
    out.positions.resize(vertices);
    for (std::size_t i = 0; i < vertices; ++i) {
        const glm::vec3 p(d.position.value(i, 0), d.position.value(i, 1), d.position.value(i, 2));
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
            return tl::unexpected(problem(g.path, fmt::format("/accessors/{}", position_accessor),
                                          fmt::format("vertex {} is not finite", i)));
        out.positions[i] = p;
    }
    if (d.has_texcoord) {
        out.uvs.resize(vertices);
        for (std::size_t i = 0; i < vertices; ++i)
            out.uvs[i] = uv_from_gltf({d.texcoord.value(i, 0), d.texcoord.value(i, 1)});
    }
    if (!d.has_normal) {
        // the spec's flat normals: every triangle gets its own three vertices
        TriangleMesh flat;
        flat.path = out.path;
        flat.positions.reserve(3 * out.triangles.size());
        for (const glm::uvec3& tri : out.triangles) {
            const std::uint32_t base = static_cast<std::uint32_t>(flat.positions.size());
            for (int k = 0; k < 3; ++k) {
                flat.positions.push_back(out.positions[tri[k]]);
                if (!out.uvs.empty()) flat.uvs.push_back(out.uvs[tri[k]]);
            }
            flat.triangles.emplace_back(base, base + 1, base + 2);
        }
        compute_vertex_normals(flat);
        return flat;
    }
    out.normals.resize(vertices);
    out.normals_from_file = true;
    std::vector<std::size_t> bad;  // normals that are zero or not finite: the computed ones
    for (std::size_t i = 0; i < vertices; ++i) {
        const glm::vec3 n(d.normal.value(i, 0), d.normal.value(i, 1), d.normal.value(i, 2));
        const float length = glm::length(n);
        if (std::isfinite(length) && length > 0.0f)
            out.normals[i] = unit_normal(n);
        else
            bad.push_back(i);
    }
    if (!bad.empty()) {
        TriangleMesh computed = out;
        compute_vertex_normals(computed);
        for (const std::size_t i : bad) out.normals[i] = computed.normals[i];
    }
    return out;
}

tl::expected<ImageTexture, std::string> load_gltf_image(const GltfFile& g, int image,
                                                        TextureDecoding decoding) {
    auto bytes = image_bytes(g, image);
    if (!bytes) return tl::unexpected(bytes.error());
    const std::string ip = fmt::format("/images/{}", image);
    if (!png_or_jpeg(*bytes))
        return tl::unexpected(
            problem(g.path, ip, "not a PNG or JPEG image (the formats lensbake decodes)"));
    if (!png_chunks_fit(*bytes))
        return tl::unexpected(problem(
            g.path, ip, "a truncated or corrupt PNG (a chunk runs past the end, or no IEND)"));
    if (declared_pixels(*bytes) > static_cast<std::uint64_t>(kMaxTextureTexels))
        return tl::unexpected(problem(g.path, ip,
                                      fmt::format("{} pixels: more than a texture may have ({})",
                                                  declared_pixels(*bytes), kMaxTextureTexels)));
    if (bytes->size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        return tl::unexpected(problem(g.path, ip, "an encoded image of more than 2 GiB"));
    // decoded as RGBA (tinygltf's option to keep the file's channels is a type of its
    // implementation, not of its header): grey comes back as equal R, G and B
    tinygltf::Image decoded;
    std::string err, warn;
    if (!tinygltf::LoadImageData(&decoded, image, &err, &warn, 0, 0,
                                 reinterpret_cast<const unsigned char*>(bytes->data()),
                                 static_cast<int>(bytes->size()), nullptr))
        return tl::unexpected(
            problem(g.path, ip, fmt::format("cannot decode it: {}", one_line(err))));
    const std::size_t samples = static_cast<std::size_t>(decoded.width) *
                                static_cast<std::size_t>(decoded.height) *
                                static_cast<std::size_t>(decoded.component);
    const std::size_t sample_bytes = decoded.bits == 16 ? 2 : 1;
    if (decoded.component < 1 || decoded.component > 4 ||
        decoded.image.size() != samples * sample_bytes)
        return tl::unexpected(problem(g.path, ip, "decoded to an unexpected layout"));
    std::vector<std::uint16_t> codes(samples);
    for (std::size_t i = 0; i < samples; ++i) {
        if (sample_bytes == 2) {
            std::uint16_t u;
            std::memcpy(&u, decoded.image.data() + 2 * i, 2);
            codes[i] = u;
        } else {
            codes[i] = static_cast<std::uint16_t>(decoded.image[i] * 257u);
        }
    }
    return make_coded_texture(decoded.width, decoded.height, decoded.component, codes, decoding,
                              fmt::format("{}#{}", g.path, ip));
}

tl::expected<std::shared_ptr<const GltfFile>, std::string> GltfFiles::load(
    const std::string& path) {
    const std::string k = file_key(path);
    if (const auto it = files_.find(k); it != files_.end()) return it->second;
    auto bytes = config::read_input_file(path, config::kMaxMeshFileBytes, "glTF file");
    if (!bytes) return tl::unexpected(bytes.error());
    auto file = parse_gltf(*bytes, path, true);
    if (!file) return tl::unexpected(file.error());
    files_.emplace(k, *file);
    return *file;
}

}  // namespace lensbake::render
