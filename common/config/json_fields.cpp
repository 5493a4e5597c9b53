#include "common/config/json_fields.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "common/config/search_path.h"
#include "common/config/suggest.h"

namespace lensbake::config {

namespace {

using json = nlohmann::json;

// Line and column (1-based) of a byte offset.
std::pair<size_t, size_t> line_col(std::string_view text, size_t byte) {
    size_t line = 1, col = 1;
    for (size_t i = 0; i < std::min(byte, text.size()); ++i) {
        if (text[i] == '\n') {
            ++line;
            col = 1;
        } else {
            ++col;
        }
    }
    return {line, col};
}

bool is_finite_number(const json& v) {
    return v.is_number() && std::isfinite(v.get<double>());
}

}  // namespace

// --- parsing ------------------------------------------------------------------------------------

tl::expected<json, std::string> parse_json(std::string_view text, std::string_view file) {
    // Duplicate keys: nlohmann keeps the last silently; a scene must not be half-understood.
    std::vector<std::vector<std::string>> keys_per_depth;
    std::string duplicate;
    const json::parser_callback_t check = [&](int depth, json::parse_event_t event, json& parsed) {
        const size_t d = static_cast<size_t>(depth);
        if (event == json::parse_event_t::object_start) {
            if (keys_per_depth.size() <= d + 1) keys_per_depth.resize(d + 2);
            keys_per_depth[d + 1].clear();
        } else if (event == json::parse_event_t::key && duplicate.empty()) {
            if (keys_per_depth.size() <= d) keys_per_depth.resize(d + 1);
            auto& keys = keys_per_depth[d];
            const std::string key = parsed.get<std::string>();
            if (std::find(keys.begin(), keys.end(), key) != keys.end()) duplicate = key;
            keys.push_back(key);
        }
        return true;
    };
    try {
        json value = json::parse(text.begin(), text.end(), check);
        if (!duplicate.empty())
            return tl::unexpected(fmt::format("{}: duplicate key \"{}\"", file, duplicate));
        return value;
    } catch (const json::parse_error& e) {
        const auto [line, col] = line_col(text, e.byte > 0 ? e.byte - 1 : 0);
        // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ..."
        std::string what = e.what();
        const size_t colon = what.find(": ");
        if (colon != std::string::npos) what = what.substr(colon + 2);
        return tl::unexpected(fmt::format("{}:{}:{}: {}", file, line, col, what));
    }
}

tl::expected<json, std::string> load_json(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return tl::unexpected(fmt::format("{}: cannot open the scene file", path));
    std::ostringstream text;
    text << in.rdbuf();
    return parse_json(text.str(), path);
}

std::string describe_json(const json& value) {
    if (value.is_null()) return "null";
    if (value.is_boolean()) return value.get<bool>() ? "true" : "false";
    if (value.is_array()) return "an array";
    if (value.is_object()) return "an object";
    std::string text = value.dump();
    if (text.size() > 40) text = text.substr(0, 37) + "...";
    return text;
}

std::string scene_folder(const std::string& scene_file) {
    const std::string dir = std::filesystem::path(scene_file).parent_path().string();
    return dir.empty() ? std::string(".") : dir;
}

std::string resolve_scene_path(const std::string& path, const std::string& scene_dir) {
    return resolve_data_path(path, scene_dir);
}

// --- JsonFields ---------------------------------------------------------------------------------

JsonFields::JsonFields(const json& value, std::string file, std::string path)
    : file_(std::move(file)), path_(std::move(path)) {
    if (value.is_object())
        object_ = &value;
    else
        error_ = fmt::format("{}: {}: expected an object, got {}", file_,
                             path_.empty() ? "(top level)" : path_, describe_json(value));
}

std::string JsonFields::key_path(std::string_view key) const {
    if (path_.empty()) return std::string(key);
    if (key.empty()) return path_;
    return fmt::format("{}.{}", path_, key);
}

void JsonFields::fail(std::string_view key, std::string_view message) {
    if (!error_.empty()) return;
    error_ = fmt::format("{}: {}: {}", file_,
                         key.empty() && path_.empty() ? "(top level)" : key_path(key), message);
}

void JsonFields::fail_missing(std::string_view key, std::string_view message) {
    if (error_.empty()) missing_ = true;
    fail(key, message);
}

const json* JsonFields::get(std::string_view key) {
    if (std::find(known_.begin(), known_.end(), key) == known_.end()) known_.emplace_back(key);
    if (!object_) return nullptr;
    const auto it = object_->find(key);
    return it == object_->end() ? nullptr : &*it;
}

double JsonFields::number(std::string_view key, double fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!is_finite_number(*v)) {
        fail(key, fmt::format("expected a number, got {}", describe_json(*v)));
        return fallback;
    }
    return v->get<double>();
}

double JsonFields::positive(std::string_view key, double fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!is_finite_number(*v) || !(v->get<double>() > 0.0)) {
        fail(key, fmt::format("expected a positive number, got {}", describe_json(*v)));
        return fallback;
    }
    return v->get<double>();
}

std::optional<double> JsonFields::optional_positive(std::string_view key) {
    if (!has(key)) {
        get(key);
        return std::nullopt;
    }
    return positive(key, 1.0);
}

double JsonFields::required_positive(std::string_view key) {
    if (!has(key)) {
        get(key);
        fail_missing(key, "missing (expected a positive number)");
        return 1.0;
    }
    return positive(key, 1.0);
}

double JsonFields::fraction(std::string_view key, double fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!is_finite_number(*v) || v->get<double>() < 0.0 || v->get<double>() > 1.0) {
        fail(key, fmt::format("expected a number in [0, 1], got {}", describe_json(*v)));
        return fallback;
    }
    return v->get<double>();
}

int JsonFields::integer(std::string_view key, int fallback, int min, int max) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_number_integer() || v->get<double>() < min || v->get<double>() > max) {
        fail(key,
             fmt::format("expected an integer in [{}, {}], got {}", min, max, describe_json(*v)));
        return fallback;
    }
    return v->get<int>();
}

std::uint64_t JsonFields::unsigned_integer(std::string_view key, std::uint64_t fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_number_unsigned()) {
        fail(key, fmt::format("expected a non-negative integer, got {}", describe_json(*v)));
        return fallback;
    }
    return v->get<std::uint64_t>();
}

std::string JsonFields::string(std::string_view key, std::string_view fallback) {
    const json* v = get(key);
    if (!v) return std::string(fallback);
    if (!v->is_string()) {
        fail(key, fmt::format("expected a string, got {}", describe_json(*v)));
        return std::string(fallback);
    }
    return v->get<std::string>();
}

std::string JsonFields::required_string(std::string_view key) {
    if (!has(key)) {
        get(key);
        fail_missing(key, "missing (expected a string)");
        return {};
    }
    return string(key, "");
}

int JsonFields::choice(std::string_view key, const std::vector<std::string_view>& choices,
                       int fallback) {
    std::string names;
    for (size_t i = 0; i < choices.size(); ++i)
        names += fmt::format("{}{}", i == 0 ? "" : (i + 1 == choices.size() ? " or " : ", "),
                             choices[i]);
    const json* v = get(key);
    if (!v) {
        if (fallback < 0) {
            fail_missing(key, fmt::format("missing (expected {})", names));
        }
        return fallback;
    }
    if (v->is_string()) {
        const std::string s = v->get<std::string>();
        for (size_t i = 0; i < choices.size(); ++i)
            if (s == choices[i]) return static_cast<int>(i);
    }
    fail(key, fmt::format("expected {}, got {}", names, describe_json(*v)));
    return fallback;
}

glm::dvec3 JsonFields::vec3(std::string_view key, glm::dvec3 fallback) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!v->is_array() || v->size() != 3 || !is_finite_number((*v)[0]) ||
        !is_finite_number((*v)[1]) || !is_finite_number((*v)[2])) {
        fail(key, fmt::format("expected [x, y, z] (3 numbers), got {}", describe_json(*v)));
        return fallback;
    }
    return {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
}

glm::dvec3 JsonFields::required_vec3(std::string_view key) {
    if (!has(key)) {
        get(key);
        fail_missing(key, "missing (expected [x, y, z])");
        return glm::dvec3(0.0);
    }
    return vec3(key, glm::dvec3(0.0));
}

glm::dvec3 JsonFields::color(std::string_view key, glm::dvec3 fallback, double max) {
    const json* v = get(key);
    if (!v) return fallback;
    const auto in_range = [&](const json& c) {
        return is_finite_number(c) && c.get<double>() >= 0.0 && c.get<double>() <= max;
    };
    const std::string range =
        std::isinf(max) ? std::string("non-negative") : fmt::format("in [0, {}]", max);
    if (in_range(*v)) return glm::dvec3(v->get<double>());
    if (v->is_array() && v->size() == 3 && in_range((*v)[0]) && in_range((*v)[1]) &&
        in_range((*v)[2]))
        return {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
    fail(key, fmt::format("expected a colour: one number or [r, g, b], {}, got {}", range,
                          v->is_array() ? v->dump() : describe_json(*v)));
    return fallback;
}

glm::dvec3 JsonFields::required_color(std::string_view key, double max) {
    if (!has(key)) {
        get(key);
        fail_missing(key, "missing (expected a colour: one number or [r, g, b])");
        return glm::dvec3(0.0);
    }
    return color(key, glm::dvec3(0.0), max);
}

std::string JsonFields::required_file(std::string_view key, const std::string& scene_dir) {
    const std::string path = required_string(key);
    if (path.empty()) {
        if (has(key)) fail(key, "expected a file name, got an empty string");
        return {};
    }
    std::string resolved = resolve_scene_path(path, scene_dir);
    if (resolved.empty())
        fail(key, fmt::format("file not found: \"{}\" (looked in {})", path,
                              describe_search_path(scene_dir)));
    return resolved;
}

JsonFields JsonFields::object(std::string_view key) {
    static const json absent;  // null: the nested reader is invalid and reports nothing
    const json* v = get(key);
    JsonFields nested(v ? *v : absent, file_, key_path(key));
    if (v && !nested.valid())
        fail(key, fmt::format("expected an object, got {}", describe_json(*v)));
    if (!v) nested.error_.clear();
    return nested;
}

tl::expected<void, std::string> JsonFields::finish() const {
    // A wrong value is reported as it is; a missing key is often a misspelt one, so unknown
    // keys go first then.
    if (!error_.empty() && !missing_) return tl::unexpected(error_);
    if (object_) {
        for (const auto& [key, value] : object_->items()) {
            if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
            std::string hint;
            if (const std::string best = closest_name(key, known_); !best.empty()) {
                hint = fmt::format(" (did you mean \"{}\"?)", best);
            } else if (!known_.empty()) {
                std::string all;
                for (const std::string& k : known_) all += (all.empty() ? "" : ", ") + k;
                hint = fmt::format(" (valid keys: {})", all);
            }
            return tl::unexpected(fmt::format("{}: {}: unknown key{}", file_, key_path(key), hint));
        }
    }
    if (!error_.empty()) return tl::unexpected(error_);
    return {};
}

}  // namespace lensbake::config
