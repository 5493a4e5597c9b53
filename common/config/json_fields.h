#pragma once
// Reading JSON configuration (scene files) with the key path in every message: "scene.json:
// shapes[3].radius: expected a positive number, got -1". Types and ranges are checked, unknown
// keys are rejected with the closest valid key suggested, and relative file paths resolve
// against the scene file's folder. The camera's blocks (camera/camera_config.h) and the
// renderer's scene reader both read through it.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>
#include <tl/expected.hpp>

#include "common/config/names.h"

namespace lensbake::config {

// Parses JSON text; errors: "file:line:col: message", and duplicate keys in an object.
tl::expected<nlohmann::json, std::string> parse_json(std::string_view text, std::string_view file);

// Reads and parses a JSON file; errors as parse_json's, or "path: cannot open the scene file".
tl::expected<nlohmann::json, std::string> load_json(const std::string& path);

// A short description of a JSON value for messages: numbers and strings as written, "an array",
// "an object", "null", "true"/"false".
std::string describe_json(const nlohmann::json& value);

// A JSON number that is finite (JSON has no inf or NaN, but a number beyond double's range
// would read as one).
bool is_finite_number(const nlohmann::json& value);

// A closed interval [lo, hi] (or (lo, hi] when lo_open) for messages and checks; `unit` follows
// it in messages ("expected a number in (0, 1e6] m, got 1e+300").
struct Range {
    double lo = 0.0;
    double hi = 0.0;
    bool lo_open = false;
    std::string_view unit;
    bool contains(double v) const { return (lo_open ? v > lo : v >= lo) && v <= hi; }
};
// "[1e-6, 1e6] m", "(0, 1e6] m"; numbers as %g without "+" and leading zeros in the exponent.
std::string range_text(const Range& range);
std::string number_text(double value);

// Reads one JSON object. Every accessor marks its key as known; the first problem is kept and
// later reads return their defaults. finish() reports that problem, or keys nobody asked for
// (misspelt keys) with the closest known key; those come first when the problem is a missing
// key (often the misspelt one).
class JsonFields {
public:
    JsonFields(const nlohmann::json& value, std::string file, std::string path);

    // The value of `key` (nullptr when absent); marks the key as known.
    const nlohmann::json* get(std::string_view key);
    bool has(std::string_view key) const { return object_ && object_->contains(key); }

    double number(std::string_view key, double fallback);
    double positive(std::string_view key, double fallback);
    std::optional<double> optional_positive(std::string_view key);
    double required_positive(std::string_view key);
    double fraction(std::string_view key, double fallback);  // in [0, 1]
    // A number within `range`.
    double number_in(std::string_view key, double fallback, const Range& range);
    std::optional<double> optional_number_in(std::string_view key, const Range& range);
    double required_number_in(std::string_view key, const Range& range);
    int integer(std::string_view key, int fallback, int min, int max);
    std::uint64_t unsigned_integer(std::string_view key, std::uint64_t fallback);
    std::string string(std::string_view key, std::string_view fallback);
    std::string required_string(std::string_view key);
    // One of `choices`; returns its index (fallback when absent, -1 when required and absent).
    int choice(std::string_view key, const std::vector<std::string_view>& choices, int fallback);
    // One of a name table's values (names.h); `fallback` when absent, nullopt (and a "missing"
    // problem) when there is no fallback and the key is absent, or on a wrong value.
    template <class E, std::size_t N>
    std::optional<E> choice(std::string_view key, const NameTable<E, N>& table,
                            std::type_identity_t<std::optional<E>> fallback) {
        int fallback_index = -1;
        for (std::size_t i = 0; i < N; ++i)
            if (fallback && table[i].value == *fallback) fallback_index = static_cast<int>(i);
        const int index = choice(key, names(table), fallback_index);
        if (index < 0) return std::nullopt;
        return table[static_cast<std::size_t>(index)].value;
    }
    glm::dvec3 vec3(std::string_view key, glm::dvec3 fallback);
    glm::dvec3 required_vec3(std::string_view key);
    // [x, y, z] with every |component| <= max_abs (`unit` in messages).
    glm::dvec3 vec3_within(std::string_view key, glm::dvec3 fallback, double max_abs,
                           std::string_view unit);
    glm::dvec3 required_vec3_within(std::string_view key, double max_abs, std::string_view unit);
    // A colour: one number (grey) or [r, g, b]; every component in [0, max].
    glm::dvec3 color(std::string_view key, glm::dvec3 fallback, double max);
    glm::dvec3 required_color(std::string_view key, double max);
    // A file path: resolved against the scene file's folder, then the project root.
    std::string required_file(std::string_view key, const std::string& scene_dir);
    // A nested object (the returned reader is invalid when the key is absent or not an object).
    JsonFields object(std::string_view key);

    // Records a problem with `key` (or with the object itself when key is empty), unless one is
    // recorded already.
    void fail(std::string_view key, std::string_view message);
    std::string key_path(std::string_view key) const;
    bool ok() const { return error_.empty(); }
    bool valid() const { return object_ != nullptr; }

    // The first problem (unknown keys first when it is a missing key).
    tl::expected<void, std::string> finish() const;

    const std::string& file() const { return file_; }
    const std::string& path() const { return path_; }

private:
    const nlohmann::json* object_ = nullptr;
    std::string file_;
    std::string path_;
    std::vector<std::string> known_;
    std::string error_;
    bool missing_ = false;  // error_ is a missing key: unknown keys are reported before it
    void fail_missing(std::string_view key, std::string_view message);
};

// The folder a scene file's relative paths start from ("." for a bare file name).
std::string scene_folder(const std::string& scene_file);

// Resolves a path from a scene file: absolute paths as they are, relative ones against the scene
// file's folder and then the search path (search_path.h). Empty when no such file exists.
std::string resolve_scene_path(const std::string& path, const std::string& scene_dir);

}  // namespace lensbake::config
