#pragma once
// Text for SVG (and any XML): the five characters that would end or open markup, escaped.
// Shared by the lens diagram (bake diagram) and the benchmark's plots (render bench).

#include <string>
#include <string_view>

namespace lensbake::image {

inline std::string xml_escape(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (char c : text) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

}  // namespace lensbake::image
