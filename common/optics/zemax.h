#pragma once
// Reading lens prescriptions from Zemax (OpticStudio) sequential `.zmx` files, as lens-design
// collections and patent transcriptions serve them (docs/import.md, "Zemax .zmx").
//
// | input            | what is read                                                          |
// |------------------|-----------------------------------------------------------------------|
// | encoding         | UTF-8 / ASCII (a BOM allowed), UTF-16 LE or BE (BOM, or detected from |
// |                  | the NUL bytes of ASCII text); LF or CRLF                              |
// | MODE             | SEQ only (NSC, non-sequential, is refused)                            |
// | NAME             | the prescription's name                                               |
// | UNIT             | MM as is; CM, IN, METER converted to mm; anything else refused        |
// | SURF n           | one surface block per surface, n = 0 (object), 1, 2, ... (image last) |
// | TYPE             | STANDARD, EVENASPH; every other type refused                          |
// | CURV, CONI       | curvature (1 / radius, 0 = plane), conic constant                     |
// | PARM i (EVENASPH)| i = 1: r^2 (refused unless 0), 2 ... 8: A4 ... A16                   |
// | DISZ             | thickness to the next surface (INFINITY: the object surface only)     |
// | GLAS             | catalogue glass (optics/glass.h), model glass (n_d, V_d on the line), |
// |                  | pickup; MIRROR refused                                                |
// | DIAM, CLAP       | semi-diameter (doubled: lensbake's aperture is a diameter)            |
// | STOP             | the aperture stop: must be a plane with air on both sides             |
//
// The object surface (SURF 0) and the image surface (the last) are not rows: the last lens
// surface's DISZ is the distance to the sensor. Every error is "file:line: message"; a
// Prescription that comes back has passed validate() (optics/lens_file.h).

#include <cstddef>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

#include "common/optics/prescription.h"

namespace lensbake::optics {

// Limits: a .zmx carries much besides the surfaces (fields, wavelengths, merit function,
// tolerances) and UTF-16 doubles its size; still small enough to reject a hostile file cheaply.
inline constexpr std::size_t max_zemax_file_bytes = std::size_t{8} << 20;  // 8 MiB
inline constexpr std::size_t max_zemax_line_bytes = 16384;                 // after decoding
// SURF blocks: the lens's rows plus the object and image surfaces.
inline constexpr std::size_t max_zemax_surfaces = 256 + 2;

// The bytes of a .zmx file as UTF-8: UTF-16 LE/BE (with a BOM, or ASCII text with every other
// byte NUL) converted, a UTF-8 BOM dropped. Errors name the line: "f.zmx:3: invalid UTF-16 ...".
tl::expected<std::string, std::string> zemax_text_as_utf8(std::string_view bytes,
                                                          std::string_view name_for_messages);

// Parses a .zmx file's bytes; `name_for_messages` is the file name used in error messages and
// in the prescription's source ("Zemax file NAME").
tl::expected<Prescription, std::string> parse_zemax(std::string_view bytes,
                                                    std::string_view name_for_messages);

}  // namespace lensbake::optics
