#include "common/config/printable.h"

#include <cstdint>

#include <fmt/format.h>

namespace lensbake::config {

namespace {

// The length of the valid UTF-8 sequence at text[i] (2 to 4), its code point in `cp`; 0 when
// the bytes there are not one (overlong forms, surrogates and code points above U+10FFFF are
// not).
std::size_t utf8_sequence(std::string_view text, std::size_t i, std::uint32_t& cp) {
    const auto byte = [&](std::size_t k) { return static_cast<std::uint8_t>(text[k]); };
    const std::uint8_t c = byte(i);
    std::size_t length = 0;
    std::uint8_t second_lo = 0x80, second_hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF) {
        length = 2, cp = c & 0x1Fu;
    } else if (c >= 0xE0 && c <= 0xEF) {
        length = 3, cp = c & 0x0Fu;
        if (c == 0xE0) second_lo = 0xA0;
        if (c == 0xED) second_hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
        length = 4, cp = c & 0x07u;
        if (c == 0xF0) second_lo = 0x90;
        if (c == 0xF4) second_hi = 0x8F;
    } else {
        return 0;
    }
    if (i + length > text.size()) return 0;
    if (byte(i + 1) < second_lo || byte(i + 1) > second_hi) return 0;
    for (std::size_t k = 1; k < length; ++k) {
        if ((byte(i + k) & 0xC0) != 0x80) return 0;
        cp = (cp << 6) | (byte(i + k) & 0x3Fu);
    }
    return length;
}

}  // namespace

std::string printable(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (std::size_t i = 0; i < text.size();) {
        const auto c = static_cast<std::uint8_t>(text[i]);
        if (c >= 0x20 && c < 0x7F) {
            if (c == '\\') out += '\\';
            out += static_cast<char>(c);
            ++i;
        } else if (c == '\t') {
            out += "\\t", ++i;
        } else if (c == '\n') {
            out += "\\n", ++i;
        } else if (c == '\r') {
            out += "\\r", ++i;
        } else if (c < 0x80) {
            out += fmt::format("\\x{:02x}", c), ++i;
        } else {
            std::uint32_t cp = 0;
            const std::size_t length = utf8_sequence(text, i, cp);
            if (length == 0) {
                out += fmt::format("\\x{:02x}", c), ++i;
            } else if (cp <= 0x9F || cp == 0x2028 || cp == 0x2029) {
                out += fmt::format("\\u{:04x}", cp), i += length;
            } else {
                out.append(text.substr(i, length)), i += length;
            }
        }
    }
    return out;
}

}  // namespace lensbake::config
