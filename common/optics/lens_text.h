#pragma once
// What the lens file readers share (lens_file.cpp: native and pbrt .dat; zemax.cpp: .zmx):
// "file:line: message" errors, blanks and trimming, and finite decimal numbers.

#include <charconv>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <system_error>

#include <fmt/format.h>
#include <tl/expected.hpp>

namespace lensbake::optics::lens_text {

inline std::string at_line(std::string_view file, int line, std::string_view message) {
    return fmt::format("{}:{}: {}", file, line, message);
}

// The next line of `text` from `begin` (moved past its '\n'), numbered from 1 in `number`, a
// CR before the '\n' dropped; false at the end of the text.
inline bool next_line(std::string_view text, std::size_t& begin, int& number,
                      std::string_view& line) {
    if (begin >= text.size()) return false;
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    line = text.substr(begin, end - begin);
    begin = end + 1;
    ++number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return true;
}

inline bool is_blank(char c) {
    return c == ' ' || c == '\t';
}

inline std::string_view trim(std::string_view s) {
    while (!s.empty() && is_blank(s.front())) s.remove_prefix(1);
    while (!s.empty() && is_blank(s.back())) s.remove_suffix(1);
    return s;
}

// A finite decimal number (Zemax writes "1.5E+000"). std::from_chars accepts "inf" and "nan",
// so the result is checked; it rejects a leading '+', which hand-written tables sometimes carry.
// `what` names the field in messages.
inline tl::expected<double, std::string> parse_number(std::string_view field,
                                                      std::string_view what) {
    std::string_view digits = field;
    if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-' && digits[1] != '+')
        digits.remove_prefix(1);
    double value = 0.0;
    const char* const last = digits.data() + digits.size();
    const auto [end, ec] = std::from_chars(digits.data(), last, value);
    if (ec == std::errc::result_out_of_range)
        return tl::unexpected(fmt::format("{}: '{}' is out of range", what, field));
    if (ec != std::errc() || end != last)
        return tl::unexpected(fmt::format("{}: expected a number, found '{}'", what, field));
    if (!std::isfinite(value))
        return tl::unexpected(fmt::format("{}: '{}' is not a finite number", what, field));
    return value;
}

}  // namespace lensbake::optics::lens_text
