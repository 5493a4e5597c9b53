#include "common/config/json_fields.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "common/config/input_file.h"
#include "common/config/printable.h"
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

// Finds where parsing stops and the key path it stopped in: nlohmann's DOM parser throws
// out_of_range (406, a number like 1e999 that overflows a double) without a position, but its
// SAX interface reports one. Run only after the DOM parse failed so.
class ErrorLocator final : public json::json_sax_t {
public:
    std::size_t byte = 0;
    std::string token;
    std::string key_path() const {
        std::string path;
        for (const Level& level : levels_) {
            if (level.array)
                path += fmt::format("[{}]", level.index);
            else if (!level.key.empty())
                path += (path.empty() ? "" : ".") + level.key;
        }
        return path;
    }

    bool null() override { return value(); }
    bool boolean(bool) override { return value(); }
    bool number_integer(number_integer_t) override { return value(); }
    bool number_unsigned(number_unsigned_t) override { return value(); }
    bool number_float(number_float_t, const string_t&) override { return value(); }
    bool string(string_t&) override { return value(); }
    bool binary(binary_t&) override { return value(); }
    bool start_object(std::size_t) override {
        begin_value();
        levels_.push_back({false, -1, {}});
        return true;
    }
    bool key(string_t& key) override {
        levels_.back().key = key;
        return true;
    }
    bool end_object() override {
        levels_.pop_back();
        return true;
    }
    bool start_array(std::size_t) override {
        begin_value();
        levels_.push_back({true, -1, {}});
        return true;
    }
    bool end_array() override {
        levels_.pop_back();
        return true;
    }
    bool parse_error(std::size_t position, const std::string& last_token,
                     const nlohmann::detail::exception&) override {
        byte = position;
        token = last_token;
        begin_value();  // the value that failed is the next element of an array
        return false;
    }

private:
    struct Level {
        bool array = false;
        long index = -1;
        std::string key;
    };
    std::vector<Level> levels_;
    bool value() {
        begin_value();
        return true;
    }
    void begin_value() {
        if (!levels_.empty() && levels_.back().array) ++levels_.back().index;
    }
};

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
            return tl::unexpected(
                fmt::format("{}: duplicate key \"{}\"", file, printable(duplicate)));
        return value;
    } catch (const json::parse_error& e) {
        const auto [line, col] = line_col(text, e.byte > 0 ? e.byte - 1 : 0);
        // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5: ..."
        std::string what = e.what();
        const size_t colon = what.find(": ");
        if (colon != std::string::npos) what = what.substr(colon + 2);
        return tl::unexpected(fmt::format("{}:{}:{}: {}", file, line, col, printable(what)));
    } catch (const json::out_of_range&) {
        // 406: a number that overflows a double (1e999); name where it is and its key
        ErrorLocator locate;
        json::sax_parse(text.begin(), text.end(), &locate);
        const size_t start =
            locate.byte >= locate.token.size() ? locate.byte - locate.token.size() : locate.byte;
        const auto [line, col] = line_col(text, start);
        const std::string key = locate.key_path();
        return tl::unexpected(fmt::format("{}:{}:{}: {}{}number out of range: {}", file, line, col,
                                          printable(key), key.empty() ? "" : ": ",
                                          printable(locate.token)));
    } catch (const json::exception& e) {
        return tl::unexpected(fmt::format("{}: {}", file, printable(e.what())));
    }
}

tl::expected<json, std::string> load_json(const std::string& path) {
    const auto text = read_input_file(path, kMaxSceneFileBytes, "scene file");
    if (!text) return tl::unexpected(text.error());
    return parse_json(*text, path);
}

bool is_finite_number(const json& value) {
    return value.is_number() && std::isfinite(value.get<double>());
}

std::string describe_json(const json& value) {
    if (value.is_null()) return "null";
    if (value.is_boolean()) return value.get<bool>() ? "true" : "false";
    if (value.is_array()) return "an array";
    if (value.is_object()) return "an object";
    // dump() escapes C0 controls in strings; printable() the rest (C1 controls)
    std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
    if (text.size() > 40) text = text.substr(0, 37) + "...";
    return printable(text);
}

std::string scene_folder(const std::string& scene_file) {
    const std::string dir = std::filesystem::path(scene_file).parent_path().string();
    return dir.empty() ? std::string(".") : dir;
}

std::string resolve_scene_path(const std::string& path, const std::string& scene_dir) {
    return resolve_data_path(path, scene_dir);
}

std::string number_text(double value) {
    std::string text = fmt::format("{:g}", value);
    // 1e+06 -> 1e6, 1e-06 -> 1e-6
    if (const size_t e = text.find('e'); e != std::string::npos) {
        std::string exponent = text.substr(e + 1);
        const bool negative = !exponent.empty() && exponent[0] == '-';
        if (!exponent.empty() && (exponent[0] == '+' || exponent[0] == '-')) exponent.erase(0, 1);
        while (exponent.size() > 1 && exponent[0] == '0') exponent.erase(0, 1);
        text = text.substr(0, e + 1) + (negative ? "-" : "") + exponent;
    }
    return text;
}

std::string range_text(const Range& range) {
    return fmt::format("{}{}, {}]{}{}", range.lo_open ? "(" : "[", number_text(range.lo),
                       number_text(range.hi), range.unit.empty() ? "" : " ", range.unit);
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
    // keys come from the file: escaped, so that no escape sequence reaches the terminal
    if (path_.empty()) return printable(key);
    if (key.empty()) return path_;
    return fmt::format("{}.{}", path_, printable(key));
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

double JsonFields::number_in(std::string_view key, double fallback, const Range& range) {
    const json* v = get(key);
    if (!v) return fallback;
    if (!is_finite_number(*v) || !range.contains(v->get<double>())) {
        fail(key,
             fmt::format("expected a number in {}, got {}", range_text(range), describe_json(*v)));
        return fallback;
    }
    return v->get<double>();
}

std::optional<double> JsonFields::optional_number_in(std::string_view key, const Range& range) {
    if (!has(key)) {
        get(key);
        return std::nullopt;
    }
    return number_in(key, range.hi, range);
}

double JsonFields::required_number_in(std::string_view key, const Range& range) {
    if (!has(key)) {
        get(key);
        fail_missing(key, fmt::format("missing (expected a number in {})", range_text(range)));
        return range.hi;
    }
    return number_in(key, range.hi, range);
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

glm::dvec3 JsonFields::vec3_within(std::string_view key, glm::dvec3 fallback, double max_abs,
                                   std::string_view unit) {
    const json* v = get(key);
    if (!v) return fallback;
    const auto within = [&](const json& c) {
        return is_finite_number(c) && std::abs(c.get<double>()) <= max_abs;
    };
    if (!v->is_array() || v->size() != 3 || !within((*v)[0]) || !within((*v)[1]) ||
        !within((*v)[2])) {
        fail(key, fmt::format("expected [x, y, z] with |x|, |y|, |z| <= {}{}{}, got {}",
                              number_text(max_abs), unit.empty() ? "" : " ", unit,
                              v->is_array() ? printable(v->dump()) : describe_json(*v)));
        return fallback;
    }
    return {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
}

glm::dvec3 JsonFields::required_vec3_within(std::string_view key, double max_abs,
                                            std::string_view unit) {
    if (!has(key)) {
        get(key);
        fail_missing(key, "missing (expected [x, y, z])");
        return glm::dvec3(0.0);
    }
    return vec3_within(key, glm::dvec3(0.0), max_abs, unit);
}

glm::dvec3 JsonFields::color(std::string_view key, glm::dvec3 fallback, double max) {
    const json* v = get(key);
    if (!v) return fallback;
    const auto in_range = [&](const json& c) {
        return is_finite_number(c) && c.get<double>() >= 0.0 && c.get<double>() <= max;
    };
    const std::string range =
        std::isinf(max) ? std::string("non-negative") : fmt::format("in [0, {}]", number_text(max));
    if (in_range(*v)) return glm::dvec3(v->get<double>());
    if (v->is_array() && v->size() == 3 && in_range((*v)[0]) && in_range((*v)[1]) &&
        in_range((*v)[2]))
        return {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
    fail(key, fmt::format("expected a colour: one number or [r, g, b], {}, got {}", range,
                          v->is_array() ? printable(v->dump()) : describe_json(*v)));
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
        fail(key, fmt::format("file not found: \"{}\" (looked in {})", printable(path),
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
