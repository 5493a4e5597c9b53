#pragma once
// Text from a file (a lens name in a cache header, a key or a material name in a scene file, a
// field of an OBJ line), made safe to print: control characters and bytes that are not UTF-8
// come out as escapes, so that no escape sequence in a file reaches the terminal. Printable
// ASCII and valid UTF-8 pass unchanged, except the C1 controls U+0080..U+009F (some terminals
// act on them) and U+2028/U+2029.
//
// | input                     | output             |
// |---------------------------|--------------------|
// | tab, line feed, CR        | \t  \n  \r         |
// | backslash                 | \\                 |
// | other C0 controls, DEL    | \x1b, \x7f ...     |
// | C1 controls, U+2028/2029  | \u009b, \u2028 ... |
// | a byte that is not UTF-8  | \xff ...           |

#include <string>
#include <string_view>

namespace lensbake::config {

std::string printable(std::string_view text);

}  // namespace lensbake::config
