// The pbrt-v4 importer (render/import/pbrt.h; docs/import.md, "pbrt-v4 scenes").
//
// One pass over the token stream of the scene and its Include files: directives update pbrt's
// graphics state (the current transform, material, area light) and append native JSON as they
// go. Errors unwind by an exception of this file's own (Failure), caught at the entry point and
// returned: the parser is recursive (Include) and every getter may fail, so threading an
// expected<> through each would bury the format in plumbing.

#include "render/import/pbrt.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/matrix.hpp>

#include "common/config/input_file.h"
#include "common/config/printable.h"
#include "common/config/scene_limits.h"
#include "common/config/suggest.h"
#include "common/image/image_io.h"
#include "common/optics/lens_file.h"
#include "common/optics/lens_text.h"
#include "common/optics/prescription.h"
#include "render/scene/text_fields.h"
#include "render/volume/blackbody.h"

namespace lensbake::render {

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

constexpr int kMaxIncludeDepth = 32;          // nested Include / Import files
constexpr std::size_t kMaxNesting = 1 << 16;  // AttributeBegin inside AttributeBegin ...
constexpr std::size_t kMaxShapes = 1 << 22;   // native shapes (instances multiply them)
constexpr int kMaxResolution = 16384;         // the native film's bound
constexpr double kMaxSamples = 1e6;
constexpr int kMaxDepth = 64;      // the native render.max_depth bound
constexpr int kDiskSegments = 64;  // a disk or cylinder is tessellated into this many sectors

struct Failure {
    std::string message;
};

// A place in a source file: which file (Importer::sources_) and line.
struct Location {
    int source = 0;
    int line = 0;
};

struct Token {
    std::string text;  // unescaped for quoted strings
    bool quoted = false;
    Location where;
    bool is(std::string_view s) const { return !quoted && text == s; }
};

// One parameter of a directive: `"type name" value` or `"type name" [values]`.
struct Param {
    std::string type, name;
    std::vector<double> numbers;
    std::vector<std::string> strings;
    std::vector<bool> bools;
    Location where;
    bool used = false;
};

// The numeric parameter types (pbrt-v4's and pbrt-v3's spellings).
const std::set<std::string, std::less<>> kNumericTypes = {
    "integer", "float", "point2", "vector2", "point3", "vector3",   "normal3",
    "normal",  "point", "vector", "color",   "rgb",    "blackbody", "xyz"};
const std::set<std::string, std::less<>> kStringTypes = {"string", "texture"};

// pbrt-v4's named metal spectra (src/pbrt/util/spectrum.cpp, the Ag, Al, Au and Cu tables),
// sampled at 650, 550 and 450 nm (linear interpolation of pbrt's own samples) for R, G and B.
struct NamedMetal {
    const char* eta_name;
    const char* k_name;
    glm::dvec3 eta, k;
};
constexpr std::array<NamedMetal, 4> kNamedMetals = {{
    {"metal-Ag-eta", "metal-Ag-k", {0.1394, 0.1248, 0.1517}, {4.1288, 3.3396, 2.4704}},
    {"metal-Al-eta", "metal-Al-k", {1.4748, 0.9586, 0.6180}, {7.7941, 6.6870, 5.4694}},
    {"metal-Au-eta", "metal-Au-k", {0.1678, 0.3504, 1.5085}, {3.1378, 2.7141, 1.8788}},
    {"metal-Cu-eta", "metal-Cu-k", {0.2166, 0.9582, 1.1658}, {3.6377, 2.5771, 2.3939}},
}};

json vec_json(const glm::dvec3& v) {
    return json::array({v.x, v.y, v.z});
}

// A colour as the native format writes it: one number for a grey, else [r, g, b].
json color_json(const glm::dvec3& c) {
    if (c.x == c.y && c.y == c.z) return c.x;
    return vec_json(c);
}

// Row-major, as the native transform.matrix is written.
json matrix_json(const glm::dmat4& m) {
    json rows = json::array();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) rows.push_back(m[c][r]);
    return rows;
}

glm::dvec3 point(const glm::dmat4& m, const glm::dvec3& p) {
    return glm::dvec3(m * glm::dvec4(p, 1.0));
}

glm::dvec3 vector(const glm::dmat4& m, const glm::dvec3& v) {
    return glm::dvec3(m * glm::dvec4(v, 0.0));
}

// The linear sRGB of a sampled spectrum (wavelength, value pairs) seen under equal energy,
// normalised so that a constant spectrum of 1 is white 1.
glm::dvec3 spectrum_rgb(const std::vector<double>& pairs) {
    glm::dvec3 xyz(0.0);
    double y_white = 0.0;
    for (int nm = 360; nm <= 830; ++nm) {
        double value = 0.0;
        const std::size_t n = pairs.size() / 2;
        if (n == 1) value = pairs[1];
        for (std::size_t i = 0; i + 1 < n; ++i) {
            const double l0 = pairs[2 * i], l1 = pairs[2 * i + 2];
            if (nm >= l0 && nm <= l1 && l1 > l0) {
                const double t = (nm - l0) / (l1 - l0);
                value = pairs[2 * i + 1] * (1.0 - t) + pairs[2 * i + 3] * t;
                break;
            }
        }
        if (n > 1 && nm < pairs[0]) value = pairs[1];
        if (n > 1 && nm > pairs[2 * n - 2]) value = pairs[2 * n - 1];
        const glm::dvec3 bar = cie_xyz_bar(nm);
        xyz += bar * value;
        y_white += bar.y;
    }
    // sRGB's white is D65; equal energy is close enough for the approximation this is
    const glm::dvec3 white = glm::dvec3(xyz_to_linear_srgb(glm::dvec3(1.0)));
    return glm::dvec3(xyz_to_linear_srgb(xyz / y_white)) / white;
}

// pbrt-v4's blackbody: a colour of luminance 1 (its spectrum is normalised, then its
// photometric power divided out).
glm::dvec3 blackbody_rgb(double kelvin) {
    const glm::dvec3 xyz = blackbody_xyz(kelvin);
    if (!(xyz.y > 0.0)) return glm::dvec3(0.0);
    return glm::dvec3(xyz_to_linear_srgb(xyz / xyz.y));
}

// pbrt-v3's RoughnessToAlpha (a fit in log roughness); pbrt-v4's is sqrt.
double v3_roughness_to_alpha(double r) {
    const double x = std::log(std::max(r, 1e-3));
    return 1.62142 + 0.819955 * x + 0.1734 * x * x + 0.0171201 * x * x * x +
           0.000640711 * x * x * x * x;
}

// A triangle mesh in pbrt's object space, as the native top-level "meshes" holds it.
struct MeshData {
    std::vector<double> positions;  // x, y, z, ...
    std::vector<std::int64_t> indices;
    std::vector<double> normals;
    std::vector<double> uvs;
};

// A shape kept for an ObjectBegin block: what ObjectInstance places.
struct InstanceShape {
    std::string mesh;     // a "meshes" name, or empty for a sphere
    std::string file;     // plymesh: the mesh file
    double radius = 0.0;  // a sphere
    std::string material;
    glm::dmat4 instance_from_object{1.0};
    Location where;
};

struct ObjectDefinition {
    std::vector<InstanceShape> shapes;
    Location where;
};

struct AreaLight {
    glm::dvec3 radiance{0.0};
    bool two_sided = false;
};

struct GraphicsState {
    glm::dmat4 ctm{1.0};  // pbrt: the current transform (world from object)
    bool reverse_orientation = false;
    // a native material name, "named:NAME" (resolved at the end), the interface marker, or
    // empty: pbrt's default
    std::string material;
    std::optional<AreaLight> area_light;
};

// A named texture: a constant or an image.
struct TextureInfo {
    bool image = false;
    glm::dvec3 value{1.0};  // constant (or the image's scale)
    std::string file;       // native path
    std::string decoding;   // "srgb" or "linear"
    bool supported = true;
};

class Importer {
public:
    Importer(const std::string& file, const ImportOptions& options) : options_(options) {
        main_dir_ = fs::absolute(fs::path(file)).parent_path();
        if (options.paths_relative_to.empty())
            relative_to_ = main_dir_;
        else
            relative_to_ = fs::absolute(fs::path(options.paths_relative_to));
    }

    Imported run(std::string_view text, const std::string& file) {
        push_source(std::string(text), file);
        while (!frames_.empty()) {
            Token t;
            if (!next(t)) {
                include_chain_.pop_back();
                frames_.pop_back();
                continue;
            }
            directive(t);
        }
        finish();
        return std::move(out_);
    }

private:
    // --- sources and tokens ----------------------------------------------------------------

    struct Source {
        std::string name;  // as messages print it
        std::string text;
    };
    struct Frame {
        int source = 0;
        std::size_t at = 0;
        int line = 1;
    };

    std::string where_text(const Location& l) const {
        return fmt::format("{}:{}", config::printable(sources_[l.source].name), l.line);
    }

    [[noreturn]] void fail(const Location& l, const std::string& message) const {
        throw Failure{fmt::format("{}: {}", where_text(l), message)};
    }

    void push_source(std::string text, const std::string& name) {
        if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a UTF-8 byte order mark
        sources_.push_back({name, std::move(text)});
        frames_.push_back({static_cast<int>(sources_.size()) - 1, 0, 1});
        std::error_code ec;
        fs::path canonical = fs::weakly_canonical(fs::absolute(fs::path(name)), ec);
        include_chain_.push_back(ec ? fs::path(name) : canonical);
    }

    Location here() const {
        const Frame& f = frames_.back();
        return {f.source, f.line};
    }

    // The next token of the current file; false at its end.
    bool next(Token& t) {
        if (peeked_) {
            t = std::move(*peeked_);
            peeked_.reset();
            return true;
        }
        Frame& f = frames_.back();
        const std::string& s = sources_[f.source].text;
        for (;;) {
            while (f.at < s.size() && (text::is_space(s[f.at]) || s[f.at] == '\n')) {
                if (s[f.at] == '\n') ++f.line;
                ++f.at;
            }
            if (f.at >= s.size()) return false;
            if (s[f.at] != '#') break;
            while (f.at < s.size() && s[f.at] != '\n') ++f.at;
        }
        t = Token{};
        t.where = here();
        const char c = s[f.at];
        if (c == '[' || c == ']') {
            t.text = std::string(1, c);
            ++f.at;
            return true;
        }
        if (c == '"') {
            t.quoted = true;
            ++f.at;
            for (;;) {
                if (f.at >= s.size() || s[f.at] == '\n')
                    fail(t.where, "a string is not closed (a \" is missing)");
                char ch = s[f.at++];
                if (ch == '"') break;
                if (ch == '\\' && f.at < s.size()) {
                    const char e = s[f.at++];
                    switch (e) {
                        case 'n':
                            ch = '\n';
                            break;
                        case 't':
                            ch = '\t';
                            break;
                        case 'b':
                            ch = '\b';
                            break;
                        case 'f':
                            ch = '\f';
                            break;
                        case 'r':
                            ch = '\r';
                            break;
                        default:
                            ch = e;
                            break;
                    }
                }
                t.text += ch;
            }
            return true;
        }
        const std::size_t start = f.at;
        while (f.at < s.size() && !text::is_space(s[f.at]) && s[f.at] != '\n' && s[f.at] != '"' &&
               s[f.at] != '[' && s[f.at] != ']' && s[f.at] != '#')
            ++f.at;
        t.text = s.substr(start, f.at - start);
        return true;
    }

    const Token* peek() {
        if (!peeked_) {
            Token t;
            if (!next(t)) return nullptr;
            peeked_ = std::move(t);
        }
        return &*peeked_;
    }

    static bool is_number(const Token& t) {
        return !t.quoted && !t.text.empty() &&
               (std::isdigit(static_cast<unsigned char>(t.text[0])) || t.text[0] == '-' ||
                t.text[0] == '+' || t.text[0] == '.');
    }

    double number_of(const Token& t, std::string_view what) {
        const auto v = t.quoted ? tl::unexpected(std::string())
                                : optics::lens_text::parse_number(t.text, what);
        if (!v) fail(t.where, fmt::format("{}: expected a finite number, got {}", what, shown(t)));
        return *v;
    }

    // A parameter's number: parsed in place when it is a plain finite decimal (a mesh has
    // millions), through number_of, which words the error, otherwise.
    double plain_number(const Token& t, std::string_view directive, const std::string& param) {
        double value = 0.0;
        const char* const last = t.text.data() + t.text.size();
        const auto [end, ec] = std::from_chars(t.text.data(), last, value);
        if (ec == std::errc() && end == last && std::isfinite(value)) return value;
        return number_of(t, fmt::format("{}: parameter \"{}\"", directive, param));
    }

    static std::string shown(const Token& t) {
        return t.quoted ? fmt::format("\"{}\"", config::printable(t.text))
                        : fmt::format("'{}'", config::printable(t.text));
    }

    Token expect_token(std::string_view directive) {
        Token t;
        if (!next(t)) fail(here(), fmt::format("the file ends in the middle of {}", directive));
        return t;
    }

    double read_number(std::string_view directive) {
        return number_of(expect_token(directive), directive);
    }

    std::string read_string(std::string_view directive) {
        const Token t = expect_token(directive);
        if (!t.quoted)
            fail(t.where, fmt::format("{}: expected a quoted string, got {}", directive, shown(t)));
        return t.text;
    }

    // n numbers, bare or in brackets (Transform, ConcatTransform).
    std::vector<double> read_numbers(std::string_view directive, std::size_t n) {
        std::vector<double> v;
        const bool bracket = peek() && peek()->is("[");
        if (bracket) expect_token(directive);
        while (v.size() < n) v.push_back(read_number(directive));
        if (bracket) {
            const Token t = expect_token(directive);
            if (!t.is("]"))
                fail(t.where, fmt::format("{}: expected ']' after {} numbers, got {}", directive, n,
                                          shown(t)));
        }
        return v;
    }

    // The parameter list after a directive's own arguments: "type name" value pairs, up to the
    // next directive (or the end of the file).
    std::vector<Param> read_params(std::string_view directive) {
        std::vector<Param> params;
        while (const Token* p = peek()) {
            if (!p->quoted) break;
            Token decl = expect_token(directive);
            std::vector<std::string_view> words;
            text::split_fields(decl.text, words);
            if (words.size() != 2)
                fail(decl.where, fmt::format("{}: expected a parameter \"type name\", got {}",
                                             directive, shown(decl)));
            Param param;
            param.type = std::string(words[0]);
            param.name = std::string(words[1]);
            param.where = decl.where;
            if (param.type == "point") param.type = "point3";
            if (param.type == "vector") param.type = "vector3";
            if (param.type == "normal") param.type = "normal3";
            if (param.type == "color") param.type = "rgb";
            const bool numeric = kNumericTypes.count(param.type) > 0;
            const bool stringy = kStringTypes.count(param.type) > 0;
            const bool spectrum = param.type == "spectrum";
            const bool boolean = param.type == "bool";
            if (!numeric && !stringy && !spectrum && !boolean)
                fail(decl.where,
                     fmt::format("{}: parameter \"{}\" has an unknown type \"{}\"", directive,
                                 config::printable(param.name), config::printable(param.type)));
            for (const Param& other : params)
                if (other.name == param.name)
                    fail(decl.where, fmt::format("{}: parameter \"{}\" is given twice", directive,
                                                 config::printable(param.name)));
            std::vector<Token> values;
            const Token* v = peek();
            if (!v)
                fail(decl.where, fmt::format("{}: parameter \"{}\" has no value (the file ends)",
                                             directive, config::printable(param.name)));
            if (v->is("[")) {
                const Location open = v->where;
                expect_token(directive);
                for (;;) {
                    Token t;
                    if (!next(t))
                        fail(open, fmt::format("{}: parameter \"{}\": '[' is never closed (the "
                                               "file ends)",
                                               directive, config::printable(param.name)));
                    if (t.is("]")) break;
                    if (t.is("["))
                        fail(t.where, fmt::format("{}: parameter \"{}\": '[' inside a list",
                                                  directive, config::printable(param.name)));
                    values.push_back(std::move(t));
                }
            } else {
                values.push_back(expect_token(directive));
            }
            for (const Token& t : values) {
                const bool bool_word = !t.quoted && (t.text == "true" || t.text == "false");
                if (boolean && (bool_word || (t.quoted && (t.text == "true" || t.text == "false"))))
                    param.bools.push_back(t.text == "true");
                else if (!t.quoted && (numeric || spectrum))
                    param.numbers.push_back(plain_number(t, directive, param.name));
                else if (t.quoted && (stringy || spectrum))
                    param.strings.push_back(t.text);
                else
                    fail(t.where,
                         fmt::format("{}: parameter \"{} {}\": {} is not a{} value", directive,
                                     config::printable(param.type), config::printable(param.name),
                                     shown(t),
                                     param.type == "integer" ? "n integer" : " " + param.type));
            }
            if (param.type == "integer")
                for (const double x : param.numbers)
                    if (x != std::floor(x))
                        fail(decl.where, fmt::format("{}: parameter \"integer {}\": {} is not an "
                                                     "integer",
                                                     directive, config::printable(param.name), x));
            if (spectrum && !param.strings.empty() && !param.numbers.empty())
                fail(decl.where, fmt::format("{}: parameter \"spectrum {}\": either a name or "
                                             "(wavelength, value) pairs",
                                             directive, config::printable(param.name)));
            params.push_back(std::move(param));
        }
        return params;
    }

    // Skips a directive lensbake does not read: its arguments and parameters.
    void skip_arguments() {
        while (const Token* p = peek()) {
            if (!p->quoted && !p->is("[") && !p->is("]") && !is_number(*p) && p->text != "true" &&
                p->text != "false")
                break;
            Token t;
            next(t);
        }
    }

    // --- notes ------------------------------------------------------------------------------

    // What is dropped or approximated, once per `key` (the first place it happens).
    void note(const Location& l, const std::string& key, const std::string& message) {
        if (options_.strict) fail(l, message + " (an error: strict import)");
        auto [it, fresh] = note_index_.emplace(key, out_.notes.size());
        if (fresh) {
            out_.notes.push_back(fmt::format("{}: {}", where_text(l), message));
            note_count_.push_back(1);
        } else {
            ++note_count_[it->second];
        }
    }

    // Notes every parameter a directive did not read.
    void unused(const std::vector<Param>& params, const std::string& what) {
        for (const Param& p : params)
            if (!p.used)
                note(p.where, what + ":" + p.name,
                     fmt::format("{}: parameter \"{} {}\" is not supported (ignored)", what,
                                 config::printable(p.type), config::printable(p.name)));
    }

    // --- parameters ---------------------------------------------------------------------------

    Param* find(std::vector<Param>& params, std::string_view name) {
        for (Param& p : params)
            if (p.name == name) {
                p.used = true;
                return &p;
            }
        return nullptr;
    }

    [[noreturn]] void wrong_type(const Param& p, std::string_view expected) {
        fail(p.where,
             fmt::format("parameter \"{}\": expected {}, got \"{} {}\"", config::printable(p.name),
                         expected, config::printable(p.type), config::printable(p.name)));
    }

    [[noreturn]] void wrong_count(const Param& p, std::string_view expected) {
        fail(p.where, fmt::format("parameter \"{} {}\": expected {}, got {} values",
                                  config::printable(p.type), config::printable(p.name), expected,
                                  p.numbers.size() + p.strings.size() + p.bools.size()));
    }

    double one_float(std::vector<Param>& params, std::string_view name, double fallback) {
        Param* p = find(params, name);
        if (!p) return fallback;
        if (p->type != "float") wrong_type(*p, "a float");
        if (p->numbers.size() != 1) wrong_count(*p, "one number");
        return p->numbers[0];
    }

    long long one_int(std::vector<Param>& params, std::string_view name, long long fallback) {
        Param* p = find(params, name);
        if (!p) return fallback;
        if (p->type != "integer") wrong_type(*p, "an integer");
        if (p->numbers.size() != 1) wrong_count(*p, "one integer");
        return static_cast<long long>(std::clamp(p->numbers[0], -9e18, 9e18));
    }

    bool one_bool(std::vector<Param>& params, std::string_view name, bool fallback) {
        Param* p = find(params, name);
        if (!p) return fallback;
        if (p->type != "bool") wrong_type(*p, "a bool");
        if (p->bools.size() != 1) wrong_count(*p, "one bool");
        return p->bools[0];
    }

    std::optional<std::string> one_string(std::vector<Param>& params, std::string_view name) {
        Param* p = find(params, name);
        if (!p) return std::nullopt;
        if (p->type != "string") wrong_type(*p, "a string");
        if (p->strings.size() != 1) wrong_count(*p, "one string");
        return p->strings[0];
    }

    const Param* vectors(std::vector<Param>& params, std::string_view name,
                         std::initializer_list<std::string_view> types, std::size_t arity) {
        Param* p = find(params, name);
        if (!p) return nullptr;
        if (std::find(types.begin(), types.end(), p->type) == types.end())
            wrong_type(*p, fmt::format("a {}", *types.begin()));
        if (p->numbers.size() % arity != 0)
            wrong_count(*p, fmt::format("a multiple of {} numbers", arity));
        return p;
    }

    std::optional<glm::dvec3> one_point(std::vector<Param>& params, std::string_view name) {
        const Param* p = vectors(params, name, {"point3", "vector3", "normal3"}, 3);
        if (!p) return std::nullopt;
        if (p->numbers.size() != 3) wrong_count(*p, "3 numbers");
        return glm::dvec3(p->numbers[0], p->numbers[1], p->numbers[2]);
    }

    // A spectrum parameter as RGB: rgb, blackbody, a named spectrum or (lambda, value) pairs.
    std::optional<glm::dvec3> spectrum(std::vector<Param>& params, std::string_view name,
                                       const std::string& what, bool illuminant) {
        Param* p = find(params, name);
        if (!p) return std::nullopt;
        if (p->type == "rgb") {
            if (p->numbers.size() != 3) wrong_count(*p, "3 numbers (r, g, b)");
            return glm::dvec3(p->numbers[0], p->numbers[1], p->numbers[2]);
        }
        if (p->type == "float" && p->numbers.size() == 1) return glm::dvec3(p->numbers[0]);
        if (p->type == "blackbody") {
            // pbrt-v4: [T]; pbrt-v3: [T scale]
            if (p->numbers.empty() || p->numbers.size() > 2)
                wrong_count(*p, "a temperature in K (and, pbrt-v3, a scale)");
            if (!(p->numbers[0] > 0.0 && p->numbers[0] <= config::kMaxTemperature_K))
                fail(p->where, fmt::format("parameter \"blackbody {}\": {} K is not a temperature "
                                           "in (0, 1e6]",
                                           config::printable(p->name), p->numbers[0]));
            return blackbody_rgb(p->numbers[0]) * (p->numbers.size() == 2 ? p->numbers[1] : 1.0);
        }
        if (p->type == "spectrum") {
            if (!p->strings.empty()) {
                if (p->strings.size() != 1) wrong_count(*p, "one spectrum name");
                const std::string& s = p->strings[0];
                if (illuminant && s.rfind("stdillum-", 0) == 0) {
                    if (s != "stdillum-D65")
                        note(p->where, "illuminant:" + s,
                             fmt::format("{}: the illuminant \"{}\" is rendered white (as D65)",
                                         what, config::printable(s)));
                    return glm::dvec3(1.0);
                }
                note(p->where, "spectrum:" + s,
                     fmt::format("{}: the spectrum \"{}\" is not known to lensbake: 1 is used",
                                 what, config::printable(s)));
                return glm::dvec3(1.0);
            }
            if (p->numbers.size() < 2 || p->numbers.size() % 2 != 0)
                wrong_count(*p, "(wavelength in nm, value) pairs");
            for (std::size_t i = 2; i < p->numbers.size(); i += 2)
                if (!(p->numbers[i] > p->numbers[i - 2]))
                    fail(p->where, fmt::format("parameter \"spectrum {}\": the wavelengths must "
                                               "increase",
                                               config::printable(p->name)));
            note(p->where, "spectrum-samples:" + what,
                 fmt::format("{}: a sampled spectrum is rendered as its RGB colour", what));
            return spectrum_rgb(p->numbers);
        }
        wrong_type(*p, "a spectrum (rgb, spectrum or blackbody)");
    }

    // A radiance or intensity: a spectrum >= 0, times "scale".
    glm::dvec3 emission(std::vector<Param>& params, std::string_view name, const std::string& what,
                        const Location& where) {
        const glm::dvec3 value = spectrum(params, name, what, true).value_or(glm::dvec3(1.0)) *
                                 one_float(params, "scale", 1.0);
        for (int c = 0; c < 3; ++c)
            if (!(value[c] >= 0.0 && value[c] <= config::kMaxEmission))
                fail(where, fmt::format("{}: the emission ({:g}, {:g}, {:g}) must be within "
                                        "[0, 1e20] in every channel",
                                        what, value.x, value.y, value.z));
        return value;
    }

    // --- paths ------------------------------------------------------------------------------

    // A name that goes into the native scene's JSON, whose strings are UTF-8.
    void require_utf8(const Location& l, const std::string& name) const {
        try {
            (void)json(name).dump();
        } catch (const json::exception&) {
            fail(l, fmt::format("the file name \"{}\" is not UTF-8", config::printable(name)));
        }
    }

    // A file named by the scene: found beside the main file (pbrt's search directory).
    fs::path resolve(const std::string& name) const {
        const fs::path p(name);
        return (p.is_absolute() ? p : main_dir_ / p).lexically_normal();
    }

    // `path` as the native scene names it: relative to options.paths_relative_to.
    std::string native_path(const fs::path& path) const {
        const fs::path rel = path.lexically_relative(relative_to_);
        return rel.empty() ? path.string() : rel.generic_string();
    }

    // A referenced file that must exist (a regular file); the native path.
    std::string existing_file(const Location& l, const std::string& name, std::string_view what,
                              std::uint64_t max_bytes) {
        require_utf8(l, name);
        const fs::path p = resolve(name);
        if (auto ok = config::check_input_file(p.string(), max_bytes, what); !ok)
            fail(l, ok.error());
        return native_path(p);
    }

    // --- transforms -------------------------------------------------------------------------

    void apply(const glm::dmat4& t) {
        if (end_time_only_) return;
        state_.ctm = state_.ctm * t;
    }

    // The mirror that turns pbrt's left-handed world into the native right-handed one while
    // keeping the camera's image: decided when the world begins (the camera is known then).
    glm::dmat4 mirror_ = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 1.0, -1.0));

    glm::dmat4 native_from_object(const glm::dmat4& ctm) const { return mirror_ * ctm; }

    void check_point(const Location& l, const glm::dvec3& p, std::string_view what) {
        for (int c = 0; c < 3; ++c)
            if (!(std::abs(p[c]) <= config::kMaxCoordinate_m))
                fail(l, fmt::format("{} lies at ({:g}, {:g}, {:g}): beyond |x|, |y|, |z| <= 1e6 "
                                    "(1 pbrt unit is 1 m)",
                                    what, p.x, p.y, p.z));
    }

    glm::dvec3 unit_direction(const Location& l, const glm::dvec3& d, std::string_view what) {
        const double length = glm::length(d);
        if (!(length > 1e-12) || !std::isfinite(length))
            fail(l, fmt::format("{}: the direction is zero (or not finite)", what));
        return d / length;
    }

    // --- directives -------------------------------------------------------------------------

    void directive(const Token& t) {
        if (t.quoted || t.is("[") || t.is("]") || is_number(t))
            fail(t.where, fmt::format("expected a directive, got {}", shown(t)));
        const std::string& d = t.text;
        const Location l = t.where;
        if (d == "Translate") {
            const std::vector<double> v = read_numbers(d, 3);
            apply(glm::translate(glm::dmat4(1.0), glm::dvec3(v[0], v[1], v[2])));
        } else if (d == "Scale") {
            const std::vector<double> v = read_numbers(d, 3);
            apply(glm::scale(glm::dmat4(1.0), glm::dvec3(v[0], v[1], v[2])));
        } else if (d == "Rotate") {
            const std::vector<double> v = read_numbers(d, 4);
            const glm::dvec3 axis(v[1], v[2], v[3]);
            if (!(glm::length(axis) > 0.0)) fail(l, "Rotate: the axis is zero");
            // pbrt's Rotate is the Rodrigues matrix, the same as glm's
            apply(glm::rotate(glm::dmat4(1.0), glm::radians(v[0]), glm::normalize(axis)));
        } else if (d == "LookAt") {
            const std::vector<double> v = read_numbers(d, 9);
            apply(look_at(l, {v[0], v[1], v[2]}, {v[3], v[4], v[5]}, {v[6], v[7], v[8]}));
        } else if (d == "Transform" || d == "ConcatTransform") {
            const std::vector<double> v = read_numbers(d, 16);
            // the 16 numbers are column by column (pbrt transposes what it reads row by row)
            const glm::dmat4 m = glm::make_mat4(v.data());
            if (m[0][3] != 0.0 || m[1][3] != 0.0 || m[2][3] != 0.0 || m[3][3] != 1.0)
                fail(l, fmt::format("{}: a projective matrix (its last row is not 0 0 0 1) is "
                                    "not supported",
                                    d));
            if (d == "Transform") {
                if (!end_time_only_) state_.ctm = m;
            } else {
                apply(m);
            }
        } else if (d == "Identity") {
            if (!end_time_only_) state_.ctm = glm::dmat4(1.0);
        } else if (d == "CoordinateSystem") {
            named_systems_[read_string(d)] = state_.ctm;
        } else if (d == "CoordSysTransform") {
            const std::string name = read_string(d);
            const auto it = named_systems_.find(name);
            if (it == named_systems_.end())
                fail(l, fmt::format("CoordSysTransform: no coordinate system \"{}\" is defined",
                                    config::printable(name)));
            state_.ctm = it->second;
        } else if (d == "ActiveTransform") {
            const Token which = expect_token(d);
            if (which.is("StartTime") || which.is("All")) {
                end_time_only_ = false;
            } else if (which.is("EndTime")) {
                end_time_only_ = true;
                note(l, "motion",
                     "ActiveTransform EndTime: motion blur is not supported; the "
                     "start time's transforms are used");
            } else {
                fail(which.where, fmt::format("ActiveTransform: expected StartTime, EndTime or "
                                              "All, got {}",
                                              shown(which)));
            }
        } else if (d == "ReverseOrientation") {
            state_.reverse_orientation = !state_.reverse_orientation;
        } else if (d == "AttributeBegin" || d == "TransformBegin") {
            if (d == "TransformBegin")
                note(l, "TransformBegin", "TransformBegin/End (pbrt-v3) read as a transform scope");
            if (stack_.size() >= kMaxNesting)
                fail(l, fmt::format("{}: more than {} nested scopes", d, kMaxNesting));
            stack_.push_back({state_, d == "TransformBegin", l, end_time_only_});
        } else if (d == "AttributeEnd" || d == "TransformEnd") {
            if (stack_.empty()) fail(l, fmt::format("{} without a matching begin", d));
            const bool transform_only = d == "TransformEnd";
            if (stack_.back().transform_only != transform_only)
                fail(l,
                     fmt::format("{} closes {} at {}", d,
                                 stack_.back().transform_only ? "TransformBegin" : "AttributeBegin",
                                 where_text(stack_.back().where)));
            if (transform_only)
                state_.ctm = stack_.back().state.ctm;
            else
                state_ = stack_.back().state;
            end_time_only_ = stack_.back().end_time_only;
            stack_.pop_back();
        } else if (d == "Include" || d == "Import") {
            include(l, read_string(d));
        } else if (d == "WorldBegin") {
            world_begin(l);
        } else if (d == "Accelerator") {
            skip_arguments();  // how pbrt builds its BVH: nothing of the image, but not read
            note(l, d, "Accelerator is not used (lensbake builds its own BVH)");
        } else if (d == "WorldEnd") {
            // pbrt-v3's end of the scene; pbrt-v4 ends with the file
        } else if (d == "Camera") {
            camera(l);
        } else if (d == "Film") {
            film(l);
        } else if (d == "Sampler") {
            sampler(l);
        } else if (d == "Integrator") {
            integrator(l);
        } else if (d == "Shape") {
            shape(l);
        } else if (d == "Material") {
            const std::string type = read_string(d);
            std::vector<Param> params = read_params(d);
            if (!in_world_) fail(l, "Material before WorldBegin");
            const json m = material(l, type, params);
            state_.material = m.is_null() ? std::string(kInterface) : add_material(m, l);
        } else if (d == "MakeNamedMaterial") {
            make_named_material(l);
        } else if (d == "NamedMaterial") {
            const std::string name = read_string(d);
            if (!in_world_) fail(l, "NamedMaterial before WorldBegin");
            state_.material = "named:" + name;
            named_material_uses_.emplace(name, l);
        } else if (d == "Texture") {
            texture(l);
        } else if (d == "LightSource") {
            light(l);
        } else if (d == "AreaLightSource") {
            area_light(l);
        } else if (d == "ObjectBegin") {
            const std::string name = read_string(d);
            if (!in_world_) fail(l, "ObjectBegin before WorldBegin");
            if (current_object_) fail(l, "ObjectBegin inside another ObjectBegin");
            if (objects_.count(name))
                fail(l, fmt::format("ObjectBegin: the object \"{}\" is defined twice (first at "
                                    "{})",
                                    config::printable(name), where_text(objects_[name].where)));
            stack_.push_back({state_, false, l, end_time_only_});
            objects_[name].where = l;
            current_object_ = name;
        } else if (d == "ObjectEnd") {
            if (!current_object_) fail(l, "ObjectEnd without ObjectBegin");
            current_object_.reset();
            if (stack_.empty()) fail(l, "ObjectEnd without a matching begin");
            state_ = stack_.back().state;
            stack_.pop_back();
        } else if (d == "ObjectInstance") {
            object_instance(l, read_string(d));
        } else if (d == "MakeNamedMedium" || d == "MediumInterface" || d == "Attribute" ||
                   d == "Option" || d == "ColorSpace" || d == "PixelFilter" ||
                   d == "TransformTimes") {
            skip_arguments();
            note(l, d, fmt::format("{} is not supported (ignored)", d));
        } else {
            static const std::vector<std::string> kDirectives = {"Accelerator",
                                                                 "ActiveTransform",
                                                                 "AreaLightSource",
                                                                 "Attribute",
                                                                 "AttributeBegin",
                                                                 "AttributeEnd",
                                                                 "Camera",
                                                                 "ColorSpace",
                                                                 "ConcatTransform",
                                                                 "CoordinateSystem",
                                                                 "CoordSysTransform",
                                                                 "Film",
                                                                 "Identity",
                                                                 "Import",
                                                                 "Include",
                                                                 "Integrator",
                                                                 "LightSource",
                                                                 "LookAt",
                                                                 "MakeNamedMaterial",
                                                                 "MakeNamedMedium",
                                                                 "Material",
                                                                 "MediumInterface",
                                                                 "NamedMaterial",
                                                                 "ObjectBegin",
                                                                 "ObjectEnd",
                                                                 "ObjectInstance",
                                                                 "Option",
                                                                 "PixelFilter",
                                                                 "ReverseOrientation",
                                                                 "Rotate",
                                                                 "Sampler",
                                                                 "Scale",
                                                                 "Shape",
                                                                 "Texture",
                                                                 "Transform",
                                                                 "TransformBegin",
                                                                 "TransformEnd",
                                                                 "TransformTimes",
                                                                 "Translate",
                                                                 "WorldBegin",
                                                                 "WorldEnd"};
            const std::string close = config::closest_name(d, kDirectives);
            fail(l, fmt::format("unknown directive '{}'{}", config::printable(d),
                                close.empty() ? "" : fmt::format(" (did you mean '{}'?)", close)));
        }
    }

    glm::dmat4 look_at(const Location& l, const glm::dvec3& eye, const glm::dvec3& target,
                       const glm::dvec3& up) {
        const glm::dvec3 to = target - eye;
        if (!(glm::length(to) > 0.0)) fail(l, "LookAt: the eye and the look-at point are the same");
        if (!(glm::length(up) > 0.0)) fail(l, "LookAt: the up vector is zero");
        const glm::dvec3 dir = glm::normalize(to);
        const glm::dvec3 right_unnormalised = glm::cross(glm::normalize(up), dir);
        if (!(glm::length(right_unnormalised) > 1e-9))
            fail(l, "LookAt: the up vector is parallel to the viewing direction");
        // pbrt-v4's LookAt: camera +x = cross(up, dir), +y = cross(dir, right), +z = dir
        const glm::dvec3 right = glm::normalize(right_unnormalised);
        const glm::dvec3 new_up = glm::cross(dir, right);
        glm::dmat4 world_from_camera(1.0);
        world_from_camera[0] = glm::dvec4(right, 0.0);
        world_from_camera[1] = glm::dvec4(new_up, 0.0);
        world_from_camera[2] = glm::dvec4(dir, 0.0);
        world_from_camera[3] = glm::dvec4(eye, 1.0);
        return glm::inverse(world_from_camera);
    }

    void include(const Location& l, const std::string& name) {
        if (frames_.size() >= static_cast<std::size_t>(kMaxIncludeDepth))
            fail(l, fmt::format("Include: more than {} nested files", kMaxIncludeDepth));
        const fs::path path = resolve(name);
        std::error_code ec;
        const fs::path canonical = fs::weakly_canonical(path, ec);
        const fs::path key = ec ? path : canonical;
        for (std::size_t i = 0; i < include_chain_.size(); ++i)
            if (include_chain_[i] == key) {
                std::string chain;
                for (std::size_t j = i; j < include_chain_.size(); ++j)
                    chain +=
                        config::printable(include_chain_[j].filename().string()) + " includes ";
                chain += config::printable(key.filename().string());
                fail(l, fmt::format("Include cycle: {}", chain));
            }
        auto text =
            config::read_input_file(path.string(), config::kMaxSceneFileBytes, "pbrt scene file");
        if (!text)
            fail(l, fmt::format("Include \"{}\": {}", config::printable(name), text.error()));
        if (peeked_) fail(l, "internal: a token was left over before Include");
        push_source(std::move(*text), path.string());
    }

    // --- the options block: camera, film, sampler, integrator --------------------------------

    void world_begin(const Location& l) {
        if (in_world_) fail(l, "WorldBegin twice");
        in_world_ = true;
        // camera +x must stay on the image's right: the native frame (right = forward x up) is
        // right-handed, so the world is mirrored unless the camera's transform already is
        const double det = glm::determinant(glm::dmat3(world_from_camera_));
        mirror_ =
            det > 0.0 ? glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 1.0, -1.0)) : glm::dmat4(1.0);
        state_.ctm = glm::dmat4(1.0);
        named_systems_["world"] = glm::dmat4(1.0);
        if (!stack_.empty()) fail(l, "WorldBegin inside AttributeBegin");
    }

    void camera(const Location& l) {
        camera_type_ = read_string("Camera");
        camera_params_ = read_params("Camera");
        camera_where_ = l;
        if (in_world_) fail(l, "Camera after WorldBegin");
        if (camera_seen_) fail(l, "a second Camera");
        camera_seen_ = true;
        world_from_camera_ = glm::inverse(state_.ctm);
        if (!std::isfinite(glm::determinant(state_.ctm)) ||
            !(std::abs(glm::determinant(state_.ctm)) > 1e-300))
            fail(l, "Camera: the current transform is singular");
        named_systems_["camera"] = world_from_camera_;
    }

    void film(const Location& l) {
        const std::string type = read_string("Film");
        std::vector<Param> params = read_params("Film");
        if (in_world_) fail(l, "Film after WorldBegin");
        if (type != "rgb" && type != "image" && type != "gbuffer" && type != "spectral")
            fail(l, fmt::format("Film: unknown type \"{}\" (pbrt has rgb, gbuffer, spectral; "
                                "pbrt-v3 image)",
                                config::printable(type)));
        if (type != "rgb" && type != "image")
            note(l, "Film:" + type,
                 fmt::format("Film \"{}\": rendered as an RGB film", config::printable(type)));
        const long long w = one_int(params, "xresolution", 1280);
        const long long h = one_int(params, "yresolution", 720);
        for (const auto& [key, value] : {std::pair{"xresolution", w}, {"yresolution", h}})
            if (value < 1 || value > kMaxResolution)
                fail(find(params, key)->where, fmt::format("Film: {} {} is not in [1, {}] pixels",
                                                           key, value, kMaxResolution));
        width_ = static_cast<int>(w);
        height_ = static_cast<int>(h);
        diagonal_mm_ = one_float(params, "diagonal", 35.0);
        if (!(diagonal_mm_ > 0.0 && diagonal_mm_ <= 1e5))
            fail(find(params, "diagonal")->where,
                 fmt::format("Film: diagonal {:g} mm is not in (0, 1e5] mm", diagonal_mm_));
        if (auto name = one_string(params, "filename"))
            note(find(params, "filename")->where, "Film:filename",
                 fmt::format("Film: filename \"{}\" is ignored (render --out names the output)",
                             config::printable(*name)));
        unused(params, "Film");
    }

    void sampler(const Location& l) {
        const std::string type = read_string("Sampler");
        std::vector<Param> params = read_params("Sampler");
        if (in_world_) fail(l, "Sampler after WorldBegin");
        const long long spp = one_int(params, "pixelsamples", 16);
        if (spp < 1 || static_cast<double>(spp) > kMaxSamples)
            fail(l, fmt::format("Sampler: pixelsamples {} is not in [1, 1e6]", spp));
        spp_ = static_cast<int>(spp);
        if (Param* seed = find(params, "seed")) {
            if (seed->type != "integer" || seed->numbers.size() != 1)
                wrong_type(*seed, "one integer");
            if (!(seed->numbers[0] >= 0.0 && seed->numbers[0] < 9e15))
                fail(seed->where, "Sampler: seed must be an integer >= 0");
            seed_ = static_cast<long long>(seed->numbers[0]);
        }
        note(l, "Sampler",
             fmt::format("Sampler \"{}\": lensbake's own sampler is used (its pixelsamples and "
                         "seed are read)",
                         config::printable(type)));
        unused(params, "Sampler");
    }

    void integrator(const Location& l) {
        const std::string type = read_string("Integrator");
        std::vector<Param> params = read_params("Integrator");
        if (in_world_) fail(l, "Integrator after WorldBegin");
        long long depth = one_int(params, "maxdepth", 5);
        if (depth < 0) fail(l, fmt::format("Integrator: maxdepth {} is negative", depth));
        if (depth > kMaxDepth) {
            note(l, "maxdepth",
                 fmt::format("Integrator: maxdepth {} is rendered as {}", depth, kMaxDepth));
            depth = kMaxDepth;
        }
        max_depth_ = static_cast<int>(depth);
        if (type == "path" || type == "volpath") {
            integrator_ = "path";
        } else if (type == "whitted") {
            integrator_ = "whitted";
        } else {
            integrator_ = "path";
            note(l, "Integrator:" + type,
                 fmt::format("Integrator \"{}\": rendered with the path tracer",
                             config::printable(type)));
        }
        unused(params, "Integrator");
    }

    // --- materials and textures -------------------------------------------------------------

    static constexpr std::string_view kInterface = "\x01interface";

    // A native material's name: one per distinct material.
    std::string add_material(const json& m, const Location& l) {
        const std::string key = m.dump();
        if (auto it = material_of_content_.find(key); it != material_of_content_.end())
            return it->second;
        std::string name = fmt::format(
            "{}:{}", config::printable(fs::path(sources_[l.source].name).filename().string()),
            l.line);
        while (materials_.contains(name)) name += "'";
        materials_[name] = m;
        material_of_content_[key] = name;
        return name;
    }

    void make_named_material(const Location& l) {
        const std::string name = read_string("MakeNamedMaterial");
        std::vector<Param> params = read_params("MakeNamedMaterial");
        if (!in_world_) fail(l, "MakeNamedMaterial before WorldBegin");
        const std::optional<std::string> type = one_string(params, "type");
        if (!type)
            fail(l, fmt::format("MakeNamedMaterial \"{}\": no \"string type\"",
                                config::printable(name)));
        if (named_materials_.count(name))
            fail(l,
                 fmt::format("MakeNamedMaterial: \"{}\" is defined twice (first at {})",
                             config::printable(name), where_text(named_materials_[name].second)));
        const json m = material(l, *type, params);
        named_materials_[name] = {m.is_null() ? std::string(kInterface) : add_material(m, l), l};
    }

    // A colour parameter of a material: a constant (clamped to [0, 1]) or an image texture.
    json reflectance(std::vector<Param>& params, std::string_view name, double fallback,
                     const std::string& what) {
        Param* p = find(params, name);
        if (!p) return fallback;
        if (p->type == "texture") {
            if (p->strings.size() != 1) wrong_count(*p, "one texture name");
            return texture_value(*p, spectrum_textures_, what, true);
        }
        p->used = false;
        glm::dvec3 c = *spectrum(params, name, what, false);
        const glm::dvec3 clamped = glm::clamp(c, 0.0, 1.0);
        if (clamped != c)
            note(p->where, what + ":clamp:" + p->name,
                 fmt::format("{}: {} ({:g}, {:g}, {:g}) clamped to [0, 1]", what, p->name, c.x, c.y,
                             c.z));
        return color_json(clamped);
    }

    json texture_value(const Param& p, const std::map<std::string, TextureInfo>& textures,
                       const std::string& what, bool colour) {
        const auto it = textures.find(p.strings[0]);
        if (it == textures.end())
            fail(p.where,
                 fmt::format("{}: no {} texture \"{}\" is defined", what,
                             colour ? "spectrum" : "float", config::printable(p.strings[0])));
        const TextureInfo& t = it->second;
        if (!t.supported) return colour ? json(0.5) : json(0.5);
        const glm::dvec3 v = glm::clamp(t.value, 0.0, 1.0);
        if (!t.image) return colour ? color_json(v) : json(v.x);
        json ref = {{"texture", t.file}, {"decoding", t.decoding}};
        if (v != glm::dvec3(1.0)) ref["scale"] = colour ? color_json(v) : json(v.x);
        return ref;
    }

    // pbrt's roughness parameters as the native roughness (GGX alpha = roughness^2).
    json roughness(std::vector<Param>& params, const std::string& what, double fallback, bool v3) {
        const bool remap = one_bool(params, "remaproughness", true);
        Param* u = find(params, "uroughness");
        Param* v = find(params, "vroughness");
        Param* r = find(params, "roughness");
        const auto value = [&](Param* p) -> json {
            if (!p) return fallback;
            if (p->type == "texture") {
                if (p->strings.size() != 1) wrong_count(*p, "one texture name");
                const json t = texture_value(*p, float_textures_, what, false);
                if (t.is_object())
                    note(p->where, what + ":roughness-texture",
                         fmt::format("{}: a roughness image's texels are used as the native "
                                     "roughness (alpha = texel^2), without pbrt's remapping",
                                     what));
                return t;
            }
            if (p->type != "float") wrong_type(*p, "a float or a float texture");
            if (p->numbers.size() != 1) wrong_count(*p, "one number");
            return p->numbers[0];
        };
        const json ju = value(u ? u : r), jv = (u || v) ? value(v ? v : r) : ju;
        const Param* given = u ? u : v ? v : r;  // where messages point
        if (!ju.is_number() || !jv.is_number()) return ju.is_number() ? jv : ju;
        const double ru = ju.get<double>(), rv = jv.get<double>();
        if (ru < 0.0 || rv < 0.0)
            fail(given->where, fmt::format("{}: roughness must not be negative", what));
        const auto alpha_of = [&](double x) {
            if (!remap) return x;
            return v3 ? v3_roughness_to_alpha(x) : std::sqrt(x);
        };
        const double au = std::max(alpha_of(ru), 0.0), av = std::max(alpha_of(rv), 0.0);
        if (au != av)
            note(given->where, what + ":anisotropic",
                 fmt::format("{}: anisotropic roughness (alpha {:g} and {:g}) is rendered "
                             "isotropic, alpha sqrt(au av)",
                             what, au, av));
        const double alpha = std::sqrt(au * av);
        return std::min(std::sqrt(alpha), 1.0);
    }

    double eta(std::vector<Param>& params, const std::string& what, double fallback) {
        Param* p = find(params, "eta");
        if (!p) p = find(params, "index");  // pbrt-v3's glass
        if (!p) return fallback;
        if (p->type == "float" && p->numbers.size() == 1) {
            const double e = p->numbers[0];
            if (e == 1.0) return e;
            if (!(e > 1.0 && e <= 4.0))
                fail(p->where, fmt::format("{}: eta {:g} is not in (1, 4] (the native glass "
                                           "and coat indices)",
                                           what, e));
            return e;
        }
        if (p->type == "spectrum") {
            note(p->where, what + ":dispersion",
                 fmt::format("{}: a spectral eta (dispersion) is rendered as 1.5 (scene "
                             "glass has one index)",
                             what));
            return 1.5;
        }
        wrong_type(*p, "a float");
    }

    // A native material from pbrt's Material / MakeNamedMaterial; null for "interface".
    json material(const Location& l, const std::string& type, std::vector<Param>& params) {
        const std::string what = fmt::format("material \"{}\"", config::printable(type));
        json m;
        if (type == "diffuse" || type == "matte") {
            m = {
                {"type", "diffuse"},
                {"albedo", reflectance(params, type == "matte" ? "Kd" : "reflectance", 0.5, what)}};
            if (type == "matte" && one_float(params, "sigma", 0.0) != 0.0)
                note(find(params, "sigma")->where, "matte:sigma",
                     "material \"matte\": Oren-Nayar sigma is rendered as Lambertian");
        } else if (type == "coateddiffuse") {
            m = {{"type", "principled"},
                 {"metallic", 0},
                 {"base_color", reflectance(params, "reflectance", 0.5, what)},
                 {"roughness", roughness(params, what, 0.0, false)}};
            const double e = eta(params, what, 1.5);
            m["ior"] = e > 1.0 ? e : 1.5;
            for (const char* key : {"thickness", "albedo", "g", "maxdepth", "nsamples"})
                if (Param* p = find(params, key))
                    note(p->where, std::string("coateddiffuse:") + key,
                         fmt::format("material \"coateddiffuse\": {} is not modelled (the "
                                     "principled layer has no thickness or medium)",
                                     key));
        } else if (type == "conductor" || type == "metal") {
            m = {{"type", "conductor"}};
            const bool v3 = type == "metal";
            if (find(params, "reflectance")) {
                find(params, "reflectance")->used = false;
                m["color"] = reflectance(params, "reflectance", 1.0, what);
                if (!m["color"].is_number() && !m["color"].is_array())
                    fail(l, fmt::format("{}: a reflectance texture is not supported for "
                                        "conductors",
                                        what));
            } else {
                const auto [eta_c, k_c] = metal_index(params, what);
                m["eta"] = vec_json(eta_c);
                m["k"] = vec_json(k_c);
            }
            m["roughness"] = roughness(params, what, v3 ? 0.01 : 0.0, v3);
        } else if (type == "dielectric" || type == "glass" || type == "thindielectric") {
            if (type == "thindielectric")
                note(l, "thindielectric",
                     "material \"thindielectric\": rendered as glass (a refracting dielectric)");
            const double e = eta(params, what, 1.5);
            if (e == 1.0) {
                note(l, what + ":eta1",
                     fmt::format("{}: eta 1 (an index-matched surface) is "
                                 "rendered with 1.001",
                                 what));
            }
            m = {{"type", "dielectric"}, {"ior", std::max(e, 1.001)}};
            if (type == "glass") {
                for (const char* key : {"Kr", "Kt"})
                    if (Param* p = find(params, key))
                        note(p->where, std::string("glass:") + key,
                             fmt::format("material \"glass\": {} is not applied", key));
                m["roughness"] = roughness(params, what, 0.0, true);
            } else {
                m["roughness"] = roughness(params, what, 0.0, false);
            }
        } else if (type == "mirror") {
            m = {{"type", "mirror"}, {"tint", reflectance(params, "Kr", 0.9, what)}};
            if (!m["tint"].is_number() && !m["tint"].is_array())
                fail(l, "material \"mirror\": a Kr texture is not supported");
        } else if (type == "plastic" || type == "substrate") {
            // pbrt-v3's diffuse base under a glossy dielectric: the principled layer (ior 1.5)
            const bool plastic = type == "plastic";
            m = {{"type", "principled"},
                 {"metallic", 0},
                 {"base_color", reflectance(params, "Kd", plastic ? 0.25 : 0.5, what)},
                 {"roughness", roughness(params, what, 0.1, true)},
                 {"ior", 1.5}};
            if (Param* p = find(params, "Ks"))
                note(p->where, type + ":Ks",
                     fmt::format("{}: Ks is not applied (the layer reflects by its Fresnel, ior "
                                 "1.5)",
                                 what));
        } else if (type == "coatedconductor") {
            note(l, "coatedconductor",
                 "material \"coatedconductor\": rendered as its conductor (the coat is not "
                 "modelled)");
            m = {{"type", "conductor"}};
            std::vector<Param> conductor;
            for (Param& p : params)
                if (p.name.rfind("conductor.", 0) == 0 || p.name == "reflectance") {
                    p.used = true;
                    Param c = p;
                    c.used = false;
                    if (c.name != "reflectance") c.name = c.name.substr(10);
                    conductor.push_back(std::move(c));
                }
            if (find(conductor, "reflectance")) {
                find(conductor, "reflectance")->used = false;
                m["color"] = reflectance(conductor, "reflectance", 1.0, what);
                if (!m["color"].is_number() && !m["color"].is_array())
                    fail(l, fmt::format("{}: a reflectance texture is not supported for "
                                        "conductors",
                                        what));
            } else {
                const auto [eta_c, k_c] = metal_index(conductor, what);
                m["eta"] = vec_json(eta_c);
                m["k"] = vec_json(k_c);
            }
            m["roughness"] = roughness(conductor, what, 0.0, false);
            unused(conductor, what);
            for (const char* key :
                 {"interface.roughness", "interface.uroughness", "interface.vroughness",
                  "interface.eta", "thickness", "albedo", "g", "maxdepth", "nsamples"})
                if (Param* p = find(params, key))
                    note(p->where, std::string("coatedconductor:") + key,
                         fmt::format("{}: {} is not modelled", what, key));
        } else if (type == "interface") {
            note(l, "interface",
                 "the \"interface\" material (a medium boundary): its shapes are left out");
            return nullptr;
        } else {
            // pbrt-v4's other materials and pbrt-v3's
            static const std::set<std::string> kKnown = {
                "diffusetransmission", "hair",   "measured", "mix",         "subsurface", "uber",
                "translucent",         "disney", "fourier",  "kdsubsurface"};
            if (!kKnown.count(type))
                fail(l, fmt::format("unknown material type \"{}\"", config::printable(type)));
            note(l, "material:" + type,
                 fmt::format("{} is not supported: rendered diffuse, albedo 0.5", what));
            for (Param& p : params) p.used = true;
            return json{{"type", "diffuse"}, {"albedo", 0.5}};
        }
        for (const char* key : {"normalmap", "displacement"})
            if (Param* p = find(params, key))
                note(p->where, std::string("material:") + key,
                     fmt::format("{}: {} is not applied", what, key));
        unused(params, what);
        return m;
    }

    // A conductor's eta and k: pbrt's named metals, RGB values, or copper by default.
    std::pair<glm::dvec3, glm::dvec3> metal_index(std::vector<Param>& params,
                                                  const std::string& what) {
        glm::dvec3 result[2] = {kNamedMetals[3].eta, kNamedMetals[3].k};  // pbrt's default: Cu
        const char* names[2] = {"eta", "k"};
        for (int i = 0; i < 2; ++i) {
            Param* p = find(params, names[i]);
            if (!p) continue;
            if (p->type == "spectrum" && p->strings.size() == 1) {
                bool found = false;
                for (const NamedMetal& metal : kNamedMetals)
                    if (p->strings[0] == (i == 0 ? metal.eta_name : metal.k_name)) {
                        result[i] = i == 0 ? metal.eta : metal.k;
                        found = true;
                    }
                if (!found)
                    fail(
                        p->where,
                        fmt::format("{}: the spectrum \"{}\" is not one lensbake knows (metal-Ag-, "
                                    "metal-Al-, metal-Au-, metal-Cu- eta and k); give \"rgb {}\"",
                                    what, config::printable(p->strings[0]), names[i]));
                continue;
            }
            p->used = false;
            result[i] = *spectrum(params, names[i], what, false);
        }
        for (int c = 0; c < 3; ++c)
            if (!(result[0][c] > 0.0 && result[0][c] <= 20.0 && result[1][c] >= 0.0 &&
                  result[1][c] <= 20.0))
                fail(find(params, "eta") ? find(params, "eta")->where
                     : find(params, "k") ? find(params, "k")->where
                                         : here(),
                     fmt::format("{}: eta must be in (0, 20] and k in [0, 20] in every channel",
                                 what));
        return {result[0], result[1]};
    }

    void texture(const Location& l) {
        const std::string name = read_string("Texture");
        const std::string kind = read_string("Texture");
        const std::string type = read_string("Texture");
        std::vector<Param> params = read_params("Texture");
        const bool colour = kind == "spectrum" || kind == "color";
        if (!colour && kind != "float")
            fail(l, fmt::format("Texture \"{}\": expected \"spectrum\" or \"float\", got \"{}\"",
                                config::printable(name), config::printable(kind)));
        const std::string what =
            fmt::format("Texture \"{}\" \"{}\"", config::printable(name), config::printable(type));
        TextureInfo t;
        if (type == "imagemap") {
            const std::optional<std::string> file = one_string(params, "filename");
            if (!file) fail(l, fmt::format("{}: no \"string filename\"", what));
            std::string ext = fs::path(*file).extension().string();
            std::transform(ext.begin(), ext.end(), ext.begin(),
                           [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
            if (ext != ".png" && ext != ".exr" && ext != ".pfm")
                fail(find(params, "filename")->where,
                     fmt::format("{}: \"{}\" is not a PNG, EXR or PFM image", what,
                                 config::printable(*file)));
            t.image = true;
            t.file = existing_file(find(params, "filename")->where, *file, "texture",
                                   config::kMaxTextureFileBytes);
            const std::string encoding =
                one_string(params, "encoding").value_or(ext == ".png" ? "sRGB" : "linear");
            if (encoding == "linear") {
                t.decoding = "linear";
            } else {
                t.decoding = "srgb";
                if (encoding != "sRGB")
                    note(find(params, "encoding")->where, "encoding:" + encoding,
                         fmt::format("{}: encoding \"{}\" is decoded as sRGB", what,
                                     config::printable(encoding)));
            }
            t.value = glm::dvec3(one_float(params, "scale", 1.0));
            if (one_bool(params, "invert", false))
                fail(find(params, "invert")->where,
                     fmt::format("{}: invert is not supported", what));
            const std::optional<std::string> wrap = one_string(params, "wrap");
            if (wrap && *wrap != "repeat")
                note(find(params, "wrap")->where, "wrap",
                     fmt::format("{}: wrap \"{}\": textures repeat", what,
                                 config::printable(*wrap)));
            for (const char* key :
                 {"filter", "maxanisotropy", "mapping", "uscale", "vscale", "udelta", "vdelta"})
                if (Param* p = find(params, key))
                    note(p->where, std::string("Texture:") + key,
                         fmt::format("{}: {} is not applied (bilinear lookup of the mesh's uv)",
                                     what, key));
        } else if (type == "constant") {
            if (colour)
                t.value = spectrum(params, "value", what, false).value_or(glm::dvec3(1.0));
            else
                t.value = glm::dvec3(one_float(params, "value", 1.0));
        } else {
            t.supported = false;
            note(l, "Texture:" + type, fmt::format("{} is not supported: its uses take 0.5", what));
            for (Param& p : params) p.used = true;
        }
        unused(params, what);
        (colour ? spectrum_textures_ : float_textures_)[name] = t;
    }

    // The material a shape gets: the current one (pbrt's default: diffuse 0.5).
    std::string current_material(const Location& l) {
        if (state_.material.empty()) return add_material({{"type", "diffuse"}, {"albedo", 0.5}}, l);
        return state_.material;
    }

    // --- lights -----------------------------------------------------------------------------

    void light(const Location& l) {
        const std::string type = read_string("LightSource");
        std::vector<Param> params = read_params("LightSource");
        if (!in_world_) fail(l, "LightSource before WorldBegin");
        const std::string what = fmt::format("LightSource \"{}\"", config::printable(type));
        const glm::dmat4 m = native_from_object(state_.ctm);
        json light;
        if (type == "point") {
            glm::dvec3 intensity = emission(params, "I", what, l);
            const double power = one_float(params, "power", -1.0);
            if (power > 0.0) intensity *= power / (4.0 * M_PI);
            const glm::dvec3 from = point(m, one_point(params, "from").value_or(glm::dvec3(0.0)));
            check_point(l, from, what);
            light = {{"type", "point"},
                     {"position", vec_json(from)},
                     {"intensity", color_json(intensity)}};
        } else if (type == "spot") {
            glm::dvec3 intensity = emission(params, "I", what, l);
            const glm::dvec3 from_p = one_point(params, "from").value_or(glm::dvec3(0.0));
            const glm::dvec3 to_p = one_point(params, "to").value_or(glm::dvec3(0.0, 0.0, 1.0));
            double cone = one_float(params, "coneangle", 30.0);
            double delta = one_float(params, "conedelta", 5.0);
            if (!(cone > 0.0 && cone <= 90.0))
                fail(l, fmt::format("{}: coneangle {:g} is not in (0, 90] degrees", what, cone));
            if (!(delta >= 0.0)) fail(l, fmt::format("{}: conedelta is negative", what));
            if (delta > cone) {
                note(l, "spot:delta",
                     fmt::format("{}: conedelta {:g} is wider than the cone: "
                                 "{:g}",
                                 what, delta, cone));
                delta = cone;
            }
            const double power = one_float(params, "power", -1.0);
            if (power > 0.0) {
                // pbrt-v4: the smoothstep falloff's solid angle
                const double cos_end = std::cos(glm::radians(cone));
                const double cos_start = std::cos(glm::radians(cone - delta));
                intensity *=
                    power / (2.0 * M_PI * ((1.0 - cos_start) + (cos_start - cos_end) / 2.0));
            }
            const glm::dvec3 from = point(m, from_p);
            check_point(l, from, what);
            light = {{"type", "spot"},
                     {"position", vec_json(from)},
                     {"direction", vec_json(unit_direction(l, vector(m, to_p - from_p), what))},
                     {"intensity", color_json(intensity)},
                     {"cone_deg", cone},
                     {"cone_delta_deg", delta}};
        } else if (type == "distant") {
            glm::dvec3 irradiance = emission(params, "L", what, l);
            const double illuminance = one_float(params, "illuminance", -1.0);
            // pbrt-v4 multiplies by it: its photometric normalisation sees only the colour
            // space's illuminant, not the RGB (lights.cpp, "we currently don't")
            if (illuminance > 0.0) irradiance *= illuminance;
            const glm::dvec3 from_p = one_point(params, "from").value_or(glm::dvec3(0.0));
            const glm::dvec3 to_p = one_point(params, "to").value_or(glm::dvec3(0.0, 0.0, 1.0));
            // the native direction points toward the light: from - to
            light = {{"type", "distant"},
                     {"direction", vec_json(unit_direction(l, vector(m, from_p - to_p), what))},
                     {"irradiance", color_json(irradiance)},
                     {"angle_deg", 0}};
        } else if (type == "infinite") {
            light = infinite(l, params, what, m);
        } else if (type == "goniometric" || type == "projection") {
            note(l, "light:" + type, fmt::format("{} is not supported (ignored)", what));
            for (Param& p : params) p.used = true;
            return;
        } else {
            fail(l, fmt::format("unknown light type \"{}\"", config::printable(type)));
        }
        unused(params, what);
        lights_.push_back(std::move(light));
    }

    // An infinite light: a constant radiance, or a lat-long image (pbrt-v3's maps) as the
    // native environment map turned about +y. pbrt-v4's square, equal-area octahedral maps are
    // refused: the native map is lat-long, and resampling one into the other is left to tools.
    json infinite(const Location& l, std::vector<Param>& params, const std::string& what,
                  const glm::dmat4& m) {
        if (has_environment_) fail(l, fmt::format("{}: a second infinite light", what));
        has_environment_ = true;
        if (Param* p = find(params, "illuminance"))
            note(p->where, "infinite:illuminance",
                 fmt::format("{}: illuminance is not applied", what));
        if (Param* p = find(params, "portal"))
            note(p->where, "infinite:portal", fmt::format("{}: portal is not used", what));
        const glm::dvec3 radiance = emission(params, "L", what, l);
        const std::optional<std::string> file = one_string(params, "filename");
        if (!file) return {{"type", "environment"}, {"radiance", color_json(radiance)}};

        const Location at = find(params, "filename")->where;
        const std::string native =
            existing_file(at, *file, "environment map", config::kMaxTextureFileBytes);
        auto image = image::read_image(resolve(*file).string());
        if (!image) fail(at, fmt::format("{}: {}", what, image.error()));
        if (image->width == image->height)
            fail(at, fmt::format("{}: \"{}\" is square: pbrt-v4's equal-area octahedral "
                                 "environment, which lensbake does not convert (its environment "
                                 "map is lat-long, 2:1); convert it to a lat-long image, or give "
                                 "\"rgb L\"",
                                 what, config::printable(*file)));
        if (image->width != 2 * image->height)
            fail(at, fmt::format("{}: \"{}\" is {} x {}: neither square (pbrt-v4's "
                                 "octahedral map) nor 2:1 (a lat-long map)",
                                 what, config::printable(*file), image->width, image->height));
        note(at, "infinite:latlong",
             fmt::format("{}: the 2:1 image is read as pbrt-v3's lat-long map", what));
        // pbrt-v3 looks the map up at (phi / 2 pi, theta / pi) of the light-space direction w, +z
        // its zenith; the native map at d = (-w.y, w.z, w.x), +y its zenith. What must remain
        // of the light's transform (times the mirror) is a turn about +y: native rotate_deg.
        glm::dmat3 light(m);
        for (int c = 0; c < 3; ++c) light[c] = glm::normalize(light[c]);
        const glm::dmat3 w_from_d(glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1), glm::dvec3(1, 0, 0));
        const glm::dmat3 turn = light * w_from_d;
        const double angle = std::atan2(turn[2][0], turn[0][0]);
        const glm::dmat3 expected(glm::rotate(glm::dmat4(1.0), angle, glm::dvec3(0, 1, 0)));
        for (int c = 0; c < 3; ++c)
            if (!(glm::length(turn[c] - expected[c]) <= 1e-6))
                fail(l, fmt::format("{}: its transform tilts the map's zenith away from the "
                                    "scene's vertical (a lat-long map in the native scene turns "
                                    "about +y only)",
                                    what));
        json j = {{"type", "environment"}, {"map", native}, {"rotate_deg", glm::degrees(angle)}};
        if (radiance.x != radiance.y || radiance.y != radiance.z)
            note(l, "infinite:tint",
                 fmt::format("{}: L's colour is not applied to the map (its mean is)", what));
        const double scale = (radiance.x + radiance.y + radiance.z) / 3.0;
        if (scale != 1.0) j["scale"] = scale;
        return j;
    }

    void area_light(const Location& l) {
        const std::string type = read_string("AreaLightSource");
        std::vector<Param> params = read_params("AreaLightSource");
        if (!in_world_) fail(l, "AreaLightSource before WorldBegin");
        if (type != "diffuse")
            fail(l, fmt::format("AreaLightSource: unknown type \"{}\" (pbrt has diffuse)",
                                config::printable(type)));
        AreaLight a;
        a.radiance = emission(params, "L", "AreaLightSource \"diffuse\"", l);
        a.two_sided = one_bool(params, "twosided", false);
        if (Param* p = find(params, "power"))
            note(p->where, "area:power", "AreaLightSource: power is not applied (L is)");
        if (Param* p = find(params, "filename"))
            note(p->where, "area:filename", "AreaLightSource: an emission image is not applied");
        unused(params, "AreaLightSource \"diffuse\"");
        state_.area_light = a;
    }

    // The material of a shape that glows: emissive, with the diffuse albedo of its material.
    std::string emissive_material(const Location& l, const std::string& base, bool one_sided,
                                  std::string_view shape) {
        const AreaLight& a = *state_.area_light;
        json m = {{"type", "emissive"}, {"radiance", color_json(a.radiance)}};
        std::string native = base;
        if (base.rfind("named:", 0) == 0) {
            const auto named = named_materials_.find(base.substr(6));
            if (named != named_materials_.end()) native = named->second.first;
        }
        if (const auto it = materials_.find(native);
            it != materials_.end() && (*it)["type"] == "diffuse" && !(*it)["albedo"].is_object())
            m["albedo"] = (*it)["albedo"];
        if (one_sided && !a.two_sided)
            note(l, "area:one-sided",
                 fmt::format("AreaLightSource on a {}: pbrt emits on the side its normal faces; "
                             "the native emissive surface glows on both",
                             shape));
        return add_material(m, l);
    }

    // --- shapes -----------------------------------------------------------------------------

    void shape(const Location& l) {
        const std::string type = read_string("Shape");
        std::vector<Param> params = read_params("Shape");
        if (!in_world_) fail(l, "Shape before WorldBegin");
        const std::string what = fmt::format("Shape \"{}\"", config::printable(type));
        for (const char* key : {"alpha", "emissionfilename"})
            if (Param* p = find(params, key))
                note(p->where, std::string("Shape:") + key,
                     fmt::format("{}: {} is not applied", what, key));

        InstanceShape s;
        s.where = l;
        MeshData mesh;
        bool is_mesh = true;
        if (type == "sphere") {
            is_mesh = false;
            s.radius = one_float(params, "radius", 1.0);
            if (!(s.radius > 0.0))
                fail(l, fmt::format("{}: radius {:g} is not positive", what, s.radius));
            const double zmin = one_float(params, "zmin", -s.radius);
            const double zmax = one_float(params, "zmax", s.radius);
            const double phimax = one_float(params, "phimax", 360.0);
            if (zmin > -s.radius || zmax < s.radius || phimax < 360.0)
                fail(l, fmt::format("{}: a partial sphere (zmin, zmax, phimax) is not supported",
                                    what));
        } else if (type == "trianglemesh" || type == "loopsubdiv") {
            if (type == "loopsubdiv")
                note(l, "loopsubdiv",
                     "Shape \"loopsubdiv\": its control mesh is rendered "
                     "without subdivision");
            triangle_mesh(params, what, l, mesh);
            if (type == "loopsubdiv") one_int(params, "levels", 3);
        } else if (type == "bilinearmesh") {
            bilinear_mesh(params, what, l, mesh);
        } else if (type == "disk" || type == "cylinder") {
            round_mesh(params, type, what, l, mesh);
        } else if (type == "plymesh") {
            const std::optional<std::string> file = one_string(params, "filename");
            if (!file) fail(l, fmt::format("{}: no \"string filename\"", what));
            s.file = existing_file(find(params, "filename")->where, *file, "mesh",
                                   config::kMaxMeshFileBytes);
            for (const char* key : {"displacement", "edgelength"})
                if (Param* p = find(params, key))
                    note(p->where, std::string("plymesh:") + key,
                         fmt::format("{}: {} is not applied", what, key));
        } else if (type == "curve" || type == "cone" || type == "paraboloid" ||
                   type == "hyperboloid" || type == "heightfield" || type == "nurbs") {
            note(l, "Shape:" + type, fmt::format("{} is not supported (left out)", what));
            return;
        } else {
            fail(l, fmt::format("unknown shape type \"{}\"", config::printable(type)));
        }
        unused(params, what);

        if (state_.material == kInterface) return;  // noted where the material was made

        s.material = current_material(l);
        if (state_.reverse_orientation && !is_mesh)
            note(l, "reverse:sphere",
                 "ReverseOrientation on a sphere is not applied (its normal points outward)");
        if (state_.reverse_orientation && is_mesh && s.file.empty()) {
            for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3)
                std::swap(mesh.indices[i + 1], mesh.indices[i + 2]);
            for (double& n : mesh.normals) n = -n;
        }
        if (state_.reverse_orientation && !s.file.empty())
            note(l, "reverse:ply", "ReverseOrientation on a plymesh is not applied");
        if (state_.area_light && !state_.area_light->two_sided && !current_object_ && is_mesh &&
            s.file.empty()) {
            // one parallelogram glowing on one side: the native quad light, exactly
            if (std::optional<json> quad = quad_light(l, mesh)) {
                lights_.push_back(std::move(*quad));
                return;
            }
        }
        if (is_mesh && s.file.empty()) {
            s.mesh = fmt::format("mesh{}", meshes_.size());
            json j = {{"positions", mesh.positions}, {"indices", mesh.indices}};
            if (!mesh.normals.empty()) j["normals"] = mesh.normals;
            if (!mesh.uvs.empty()) j["uvs"] = mesh.uvs;
            meshes_[s.mesh] = std::move(j);
        }
        s.instance_from_object = state_.ctm;
        if (current_object_) {
            if (state_.area_light)
                note(l, "instance:area",
                     "an area light inside ObjectBegin is not applied (as in "
                     "pbrt)");
            objects_[*current_object_].shapes.push_back(std::move(s));
            return;
        }
        if (state_.area_light) s.material = emissive_material(l, s.material, is_mesh, type);
        place(s, glm::dmat4(1.0));
    }

    // A mesh of two triangles that make one parallelogram, lit by a one-sided area light, as a
    // native quad light emitting toward pbrt's surface normal (the winding's, turned toward N
    // where the mesh has normals); nothing when the mesh is anything else.
    std::optional<json> quad_light(const Location& l, const MeshData& mesh) {
        if (mesh.positions.size() != 12 || mesh.indices.size() != 6) return std::nullopt;
        const auto p = [&](std::int64_t i) {
            return glm::dvec3(mesh.positions[3 * i], mesh.positions[3 * i + 1],
                              mesh.positions[3 * i + 2]);
        };
        const std::int64_t* t0 = mesh.indices.data();
        const std::int64_t* t1 = t0 + 3;
        // the diagonal: the two vertices both triangles share
        std::vector<std::int64_t> shared;
        for (int i = 0; i < 3; ++i)
            if (std::find(t1, t1 + 3, t0[i]) != t1 + 3) shared.push_back(t0[i]);
        if (shared.size() != 2) return std::nullopt;
        std::int64_t c = -1, d = -1;
        for (int i = 0; i < 3; ++i) {
            if (std::find(shared.begin(), shared.end(), t0[i]) == shared.end()) c = t0[i];
            if (std::find(shared.begin(), shared.end(), t1[i]) == shared.end()) d = t1[i];
        }
        if (c < 0 || d < 0 || c == d) return std::nullopt;
        const glm::dvec3 a = p(shared[0]), b = p(shared[1]), pc = p(c), pd = p(d);
        const double size = glm::length(a - pc) + glm::length(b - pc);
        if (!(glm::length(pc + pd - a - b) <= 1e-9 * size)) return std::nullopt;
        const auto normal = [&](const std::int64_t* t) {
            return glm::cross(p(t[1]) - p(t[0]), p(t[2]) - p(t[0]));
        };
        glm::dvec3 n = normal(t0);
        if (!(glm::dot(n, normal(t1)) > 0.0)) return std::nullopt;  // wound both ways
        if (!mesh.normals.empty()) {
            const glm::dvec3 shading(mesh.normals[3 * t0[0]], mesh.normals[3 * t0[0] + 1],
                                     mesh.normals[3 * t0[0] + 2]);
            if (glm::dot(n, shading) < 0.0) n = -n;
        }
        const glm::dmat4 m = native_from_object(state_.ctm);
        const glm::dvec3 corner = point(m, pc);
        glm::dvec3 edge_u = vector(m, a - pc), edge_v = vector(m, b - pc);
        const glm::dvec3 n_native = glm::transpose(glm::inverse(glm::dmat3(m))) * n;
        if (glm::dot(glm::cross(edge_u, edge_v), n_native) < 0.0) std::swap(edge_u, edge_v);
        check_point(l, corner, "the area light's corner");
        for (const glm::dvec3& e : {edge_u, edge_v})
            if (!(glm::length(e) >= config::kMinLength_m && glm::length(e) <= config::kMaxLength_m))
                fail(l, "the area light's quad has an edge outside [1e-6, 1e6] m");
        return json{{"type", "quad"},
                    {"corner", vec_json(corner)},
                    {"edge_u", vec_json(edge_u)},
                    {"edge_v", vec_json(edge_v)},
                    {"radiance", color_json(state_.area_light->radiance)}};
    }

    // A shape into the native "shapes": world = instance_to_world * its own transform.
    void place(const InstanceShape& s, const glm::dmat4& world_from_instance) {
        if (shapes_.size() >= kMaxShapes)
            fail(s.where,
                 fmt::format("more than {} shapes (instances count once each)", kMaxShapes));
        const glm::dmat4 m = native_from_object(world_from_instance * s.instance_from_object);
        if (s.mesh.empty() && s.file.empty()) {
            // a sphere stays a sphere under a similarity (rotation, mirror, uniform scale)
            const glm::dmat3 a(m);
            const double scale = glm::length(a[0]);
            const double tol = 1e-5 * scale;
            if (!(std::abs(glm::length(a[1]) - scale) <= tol &&
                  std::abs(glm::length(a[2]) - scale) <= tol &&
                  std::abs(glm::dot(a[0], a[1])) <= tol * scale &&
                  std::abs(glm::dot(a[0], a[2])) <= tol * scale &&
                  std::abs(glm::dot(a[1], a[2])) <= tol * scale))
                fail(s.where,
                     "Shape \"sphere\": under a non-uniform scale or shear (an "
                     "ellipsoid) it is not supported: scale it uniformly or give a mesh");
            const glm::dvec3 center = point(m, glm::dvec3(0.0));
            check_point(s.where, center, "the sphere's centre");
            const double radius = s.radius * scale;
            if (!(radius >= config::kMinLength_m && radius <= config::kMaxLength_m))
                fail(s.where, fmt::format("Shape \"sphere\": its radius in the scene, {:g} m, is "
                                          "not in [1e-6, 1e6] m",
                                          radius));
            shapes_.push_back({{"type", "sphere"},
                               {"center", vec_json(center)},
                               {"radius", radius},
                               {"material", s.material}});
            return;
        }
        const double det = glm::determinant(glm::dmat3(m));
        if (!(std::abs(det) > 1e-300) || !std::isfinite(det))
            fail(s.where, "the shape's transform is singular (it flattens the shape)");
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 3; ++r)
                if (!(std::abs(m[c][r]) <= config::kMaxCoordinate_m))
                    fail(s.where, "the shape's transform has an element beyond 1e6");
        json shape = {{"type", "mesh"},
                      {"material", s.material},
                      {"transform", {{"matrix", matrix_json(m)}}}};
        if (s.file.empty())
            shape["mesh"] = s.mesh;
        else
            shape["file"] = s.file;
        shapes_.push_back(std::move(shape));
    }

    void object_instance(const Location& l, const std::string& name) {
        if (!in_world_) fail(l, "ObjectInstance before WorldBegin");
        if (current_object_) fail(l, "ObjectInstance inside ObjectBegin");
        const auto it = objects_.find(name);
        if (it == objects_.end())
            fail(l, fmt::format("ObjectInstance: no object \"{}\" is defined",
                                config::printable(name)));
        for (const InstanceShape& s : it->second.shapes) place(s, state_.ctm);
    }

    // Vertex arrays shared by the mesh shapes: P, N, uv; checked against the vertex count.
    void vertex_arrays(std::vector<Param>& params, const std::string& what, const Location& l,
                       MeshData& mesh) {
        const Param* p = vectors(params, "P", {"point3"}, 3);
        if (!p || p->numbers.empty()) fail(l, fmt::format("{}: no \"point3 P\"", what));
        mesh.positions = p->numbers;
        const std::size_t n = mesh.positions.size() / 3;
        if (const Param* normals = vectors(params, "N", {"normal3"}, 3)) {
            if (normals->numbers.size() != mesh.positions.size())
                fail(normals->where, fmt::format("{}: {} normals for {} vertices", what,
                                                 normals->numbers.size() / 3, n));
            mesh.normals = normals->numbers;
        }
        const Param* uv = vectors(params, "uv", {"point2", "float"}, 2);
        if (!uv) uv = vectors(params, "st", {"point2", "float"}, 2);  // pbrt-v3
        if (uv) {
            if (uv->numbers.size() != 2 * n)
                fail(uv->where,
                     fmt::format("{}: {} uvs for {} vertices", what, uv->numbers.size() / 2, n));
            mesh.uvs = uv->numbers;
        }
        if (Param* s = find(params, "S"))
            note(s->where, "mesh:S", fmt::format("{}: tangents S are not used", what));
        if (Param* f = find(params, "faceIndices"))
            note(f->where, "mesh:faceIndices", fmt::format("{}: faceIndices are not used", what));
    }

    void check_indices(const Param* p, const MeshData& mesh, const std::string& what) {
        const std::size_t n = mesh.positions.size() / 3;
        for (const std::int64_t i : mesh.indices)
            if (i < 0 || static_cast<std::size_t>(i) >= n)
                fail(p->where, fmt::format("{}: index {} is out of range (there are {} vertices)",
                                           what, i, n));
    }

    void triangle_mesh(std::vector<Param>& params, const std::string& what, const Location& l,
                       MeshData& mesh) {
        vertex_arrays(params, what, l, mesh);
        const Param* p = vectors(params, "indices", {"integer"}, 1);
        if (!p) {
            if (mesh.positions.size() != 9)
                fail(l, fmt::format("{}: no \"integer indices\" (only a single triangle of 3 "
                                    "vertices may leave them out)",
                                    what));
            mesh.indices = {0, 1, 2};
            return;
        }
        if (p->numbers.empty() || p->numbers.size() % 3 != 0)
            fail(p->where,
                 fmt::format("{}: {} indices is not a multiple of 3", what, p->numbers.size()));
        for (const double x : p->numbers)
            mesh.indices.push_back(static_cast<std::int64_t>(std::clamp(x, -1.0, 9e18)));
        check_indices(p, mesh, what);
    }

    // Bilinear patches (p00, p10, p01, p11) as two triangles each, keeping the patch's normal
    // cross(p10 - p00, p01 - p00); a patch that is not flat is approximated.
    void bilinear_mesh(std::vector<Param>& params, const std::string& what, const Location& l,
                       MeshData& mesh) {
        vertex_arrays(params, what, l, mesh);
        const Param* p = vectors(params, "indices", {"integer"}, 1);
        std::vector<std::int64_t> quads;
        if (!p) {
            if (mesh.positions.size() != 12)
                fail(l, fmt::format("{}: no \"integer indices\" (only a single patch of 4 "
                                    "vertices may leave them out)",
                                    what));
            quads = {0, 1, 2, 3};
        } else {
            if (p->numbers.empty() || p->numbers.size() % 4 != 0)
                fail(p->where,
                     fmt::format("{}: {} indices is not a multiple of 4", what, p->numbers.size()));
            for (const double x : p->numbers)
                quads.push_back(static_cast<std::int64_t>(std::clamp(x, -1.0, 9e18)));
        }
        for (std::size_t q = 0; q < quads.size(); q += 4)
            for (const int k : {0, 1, 3, 0, 3, 2}) mesh.indices.push_back(quads[q + k]);
        check_indices(p, mesh, what);
    }

    // A disk (height, radius, innerradius, phimax) or cylinder (radius, zmin, zmax, phimax),
    // tessellated about z into kDiskSegments sectors per full turn.
    void round_mesh(std::vector<Param>& params, const std::string& type, const std::string& what,
                    const Location& l, MeshData& mesh) {
        const bool disk = type == "disk";
        const double radius = one_float(params, "radius", 1.0);
        const double phimax = std::clamp(one_float(params, "phimax", 360.0), 0.0, 360.0);
        if (!(radius > 0.0)) fail(l, fmt::format("{}: radius {:g} is not positive", what, radius));
        if (!(phimax > 0.0)) fail(l, fmt::format("{}: phimax must be positive", what));
        const double inner = disk ? one_float(params, "innerradius", 0.0) : 0.0;
        const double height = disk ? one_float(params, "height", 0.0) : 0.0;
        const double zmin = disk ? 0.0 : one_float(params, "zmin", -1.0);
        const double zmax = disk ? 0.0 : one_float(params, "zmax", 1.0);
        if (!(inner >= 0.0 && inner < radius))
            fail(l, fmt::format("{}: innerradius must be in [0, radius)", what));
        if (!disk && !(zmax != zmin)) fail(l, fmt::format("{}: zmin equals zmax", what));
        note(l, "tessellated:" + type,
             fmt::format("{}: tessellated into {} sectors per turn", what, kDiskSegments));
        const int sectors = std::max(1, static_cast<int>(std::ceil(kDiskSegments * phimax / 360)));
        for (int i = 0; i <= sectors; ++i) {
            const double phi = glm::radians(phimax) * i / sectors;
            const double c = std::cos(phi), s = std::sin(phi);
            // each step: the outer (disk) or lower (cylinder) vertex, then the other
            const double r1 = disk ? inner : radius;
            const double z0 = disk ? height : zmin, z1 = disk ? height : zmax;
            for (const auto& [r, z] : {std::pair{radius, z0}, {r1, z1}}) {
                mesh.positions.insert(mesh.positions.end(), {r * c, r * s, z});
                if (disk)
                    mesh.normals.insert(mesh.normals.end(), {0.0, 0.0, 1.0});
                else
                    mesh.normals.insert(mesh.normals.end(), {c, s, 0.0});
            }
            if (i == 0) continue;
            // wound so that the disk faces +z (pbrt's disk normal) and the cylinder outward; a
            // full disk's second triangle would have no area (its inner vertices are the centre)
            const std::int64_t a = 2 * (i - 1), b = a + 1, c2 = a + 2, d = a + 3;
            mesh.indices.insert(mesh.indices.end(), {a, c2, d});
            if (!(disk && inner == 0.0)) mesh.indices.insert(mesh.indices.end(), {a, d, b});
        }
        if (!disk && zmax < zmin)
            for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3)
                std::swap(mesh.indices[i + 1], mesh.indices[i + 2]);
    }

    // --- the end: the camera and the scene --------------------------------------------------

    void finish() {
        if (!stack_.empty())
            note(stack_.back().where, "unclosed", "AttributeBegin is never closed");
        if (current_object_) fail(objects_[*current_object_].where, "ObjectBegin is never closed");
        for (const auto& [name, where] : named_material_uses_)
            if (!named_materials_.count(name))
                fail(where, fmt::format("NamedMaterial \"{}\" is never defined (MakeNamedMaterial)",
                                        config::printable(name)));
        // "named:X" references to their native names
        for (json& shape : shapes_) {
            const std::string m = shape["material"];
            if (m.rfind("named:", 0) != 0) continue;
            shape["material"] = named_materials_[m.substr(6)].first;
        }
        json shapes = json::array();  // without those of the interface material (noted)
        for (json& shape : shapes_)
            if (shape["material"] != std::string(kInterface)) shapes.push_back(std::move(shape));

        json& scene = out_.scene;
        scene["description"] =
            fmt::format("imported from {} (pbrt)", config::printable(sources_[0].name));
        scene["camera"] = native_camera();
        scene["film"] = {{"width", width_}, {"height", height_}, {"spp", spp_}};
        if (seed_) scene["film"]["seed"] = *seed_;
        scene["render"] = {{"integrator", integrator_}, {"max_depth", max_depth_}};
        // emissive materials of named ones (area lights under NamedMaterial) resolved above
        scene["materials"] = materials_;
        if (!meshes_.empty()) scene["meshes"] = meshes_;
        scene["shapes"] = std::move(shapes);
        scene["lights"] = lights_;
        for (std::size_t i = 0; i < out_.notes.size(); ++i)
            if (note_count_[i] > 1) out_.notes[i] += fmt::format(" ({} times)", note_count_[i]);
    }

    json native_camera() {
        const Location l = camera_where_;
        std::vector<Param>& params = camera_params_;
        const std::string what = fmt::format("Camera \"{}\"", config::printable(camera_type_));
        // the sensor: pbrt's film diagonal at the film's aspect
        const double aspect = static_cast<double>(height_) / width_;
        const double sensor_w = std::sqrt(diagonal_mm_ * diagonal_mm_ / (1.0 + aspect * aspect));
        const double sensor_h = sensor_w * aspect;
        const double short_mm = std::min(sensor_w, sensor_h);

        const glm::dmat4 w = mirror_ * world_from_camera_;
        const glm::dvec3 eye = point(w, glm::dvec3(0.0));
        const glm::dvec3 forward = unit_direction(l, vector(w, glm::dvec3(0.0, 0.0, 1.0)), what);
        const glm::dvec3 up = unit_direction(l, vector(w, glm::dvec3(0.0, 1.0, 0.0)), what);
        const glm::dmat3 frame(glm::normalize(vector(w, glm::dvec3(1.0, 0.0, 0.0))), up, forward);
        if (std::abs(glm::dot(frame[0], frame[1])) > 1e-6 ||
            std::abs(glm::dot(frame[0], frame[2])) > 1e-6 ||
            std::abs(glm::dot(frame[1], frame[2])) > 1e-6)
            note(l, "camera:shear",
                 fmt::format("{}: the camera transform shears; its view "
                             "direction and up are used",
                             what));
        json c = {{"sensor_mm", {sensor_w, sensor_h}}};
        glm::dvec3 position = eye;  // the sensor's centre
        if (camera_type_ == "perspective") {
            const double fov = one_float(params, "fov", 90.0);
            if (!(fov > 0.0 && fov < 180.0))
                fail(l, fmt::format("{}: fov {:g} is not in (0, 180) degrees", what, fov));
            // pbrt's fov spans the shorter image axis
            const double sensor_distance_mm = short_mm / 2.0 / std::tan(glm::radians(fov) / 2.0);
            const double lens_radius = one_float(params, "lensradius", 0.0);
            const double focus = one_float(params, "focaldistance", 1e6);
            // the pinhole (or thin lens) is at pbrt's camera position; the sensor behind it
            position = eye - forward * (sensor_distance_mm * 1e-3);
            if (lens_radius > 0.0) {
                if (!(focus > 0.0))
                    fail(l, fmt::format("{}: focaldistance must be positive", what));
                const double s_o_mm = focus * 1e3, s_i_mm = sensor_distance_mm;
                c["type"] = "thinlens";
                c["focal_length_mm"] = 1.0 / (1.0 / s_o_mm + 1.0 / s_i_mm);
                c["aperture_mm"] = 2.0 * lens_radius * 1e3;
                c["focus_m"] = focus + s_i_mm * 1e-3;
            } else {
                c["type"] = "pinhole";
                c["focal_length_mm"] = sensor_distance_mm;
                find(params, "focaldistance");
            }
        } else if (camera_type_ == "realistic") {
            const std::optional<std::string> lens = one_string(params, "lensfile");
            if (!lens) fail(l, fmt::format("{}: no \"string lensfile\"", what));
            c["type"] = "realistic";
            c["lens"] = existing_file(find(params, "lensfile")->where, *lens, "lens file",
                                      std::uint64_t{1} << 20);
            double aperture = one_float(params, "aperturediameter", 1.0);
            if (!(aperture > 0.0))
                fail(l, fmt::format("{}: aperturediameter must be positive", what));
            // pbrt clamps the diaphragm to the lens file's stop; so does the import
            const Location lens_at = find(params, "lensfile")->where;
            auto prescription = optics::load_lens(resolve(*lens).string());
            if (!prescription) fail(lens_at, prescription.error());
            if (const auto stop = optics::diaphragm_index(*prescription)) {
                const double widest = prescription->surfaces[*stop].aperture_diameter_mm;
                if (aperture > widest) {
                    note(find(params, "aperturediameter")->where, "realistic:clamped",
                         fmt::format("{}: aperturediameter {:g} mm is wider than the lens's "
                                     "stop: {:g} mm (as pbrt clamps it)",
                                     what, aperture, widest));
                    aperture = widest;
                }
            }
            c["aperture_mm"] = aperture;
            const double focus = one_float(params, "focusdistance", 10.0);
            if (!(focus > 0.0 && focus <= config::kMaxFocus_m))
                fail(l, fmt::format("{}: focusdistance {:g} is not in (0, 1e6] m", what, focus));
            c["focus_m"] = focus;  // both from the film / sensor plane
            if (Param* p = find(params, "aperture"))
                note(p->where, "realistic:aperture",
                     fmt::format("{}: the aperture image or shape is not applied (set the "
                                 "native aperture_blades or aperture_mask)",
                                 what));
        } else {
            fail(l, fmt::format("{}: not supported (lensbake has perspective and realistic "
                                "cameras)",
                                what));
        }
        for (const char* key : {"shutteropen", "shutterclose", "screenwindow", "frameaspectratio"})
            if (Param* p = find(params, key))
                note(p->where, std::string("Camera:") + key,
                     fmt::format("{}: {} is not applied", what, key));
        unused(params, what);
        check_point(l, position, "the camera");
        c["position"] = vec_json(position);
        c["look_at"] = vec_json(position + forward);
        c["up"] = vec_json(up);
        return c;
    }

    // --- state ------------------------------------------------------------------------------

    struct Saved {
        GraphicsState state;
        bool transform_only = false;
        Location where;
        bool end_time_only = false;
    };

    const ImportOptions& options_;
    fs::path main_dir_, relative_to_;
    std::deque<Source> sources_;
    std::vector<Frame> frames_;
    std::vector<fs::path> include_chain_;
    std::optional<Token> peeked_;
    Imported out_;
    std::map<std::string, std::size_t> note_index_;
    std::vector<int> note_count_;

    GraphicsState state_;
    std::vector<Saved> stack_;
    bool end_time_only_ = false;
    std::map<std::string, glm::dmat4> named_systems_;
    bool in_world_ = false;

    bool camera_seen_ = false;
    std::string camera_type_ = "perspective";
    std::vector<Param> camera_params_;
    Location camera_where_;
    glm::dmat4 world_from_camera_{1.0};
    int width_ = 1280, height_ = 720, spp_ = 16, max_depth_ = 5;
    std::optional<long long> seed_;
    double diagonal_mm_ = 35.0;
    std::string integrator_ = "path";

    json materials_ = json::object();
    std::map<std::string, std::string> material_of_content_;
    std::map<std::string, std::pair<std::string, Location>> named_materials_;
    std::map<std::string, Location> named_material_uses_;
    std::map<std::string, TextureInfo> spectrum_textures_, float_textures_;
    json meshes_ = json::object();
    std::vector<json> shapes_;
    json lights_ = json::array();
    bool has_environment_ = false;
    std::map<std::string, ObjectDefinition> objects_;
    std::optional<std::string> current_object_;
};

}  // namespace

tl::expected<Imported, std::string> import_pbrt_text(std::string_view text, const std::string& file,
                                                     const ImportOptions& options) {
    try {
        Importer importer(file, options);
        return importer.run(text, file);
    } catch (const Failure& f) {
        return tl::unexpected(f.message);
    }
}

tl::expected<Imported, std::string> import_pbrt(const std::string& path,
                                                const ImportOptions& options) {
    auto text = config::read_input_file(path, config::kMaxSceneFileBytes, "pbrt scene file");
    if (!text) return tl::unexpected(text.error());
    return import_pbrt_text(*text, path, options);
}

}  // namespace lensbake::render
