#pragma once
// Reading lens prescriptions: pbrt `.dat` files (radius, thickness, ior, aperture; ior 0 marks
// the stop), the paper's column order (radius, aperture, ior, distance) when a `.dat` file
// declares it, and lensbake's native `.lens` format (docs/lens-format.md).
//
// Every parser validates what it reads and reports the first problem as
// "file:line: message"; a Prescription that comes back is valid (see prescription.h).

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

#include "common/optics/prescription.h"

namespace lensbake::optics {

enum class LensFormat { pbrt_dat, native };

// Limits that keep a broken or hostile file cheap to reject (the fuzzer feeds anything).
inline constexpr std::size_t max_lens_file_bytes = 1 << 20;  // 1 MiB
inline constexpr std::size_t max_lens_line_bytes = 4096;
inline constexpr std::size_t max_lens_surfaces = 256;
// Largest |radius|, thickness and aperture accepted, mm (1 km): sums of lengths stay finite.
inline constexpr double max_lens_length_mm = 1e6;
// Largest index of refraction accepted (germanium, the densest common optical material, is ~4).
inline constexpr double max_lens_index = 5.0;
// Thinnest glass allowed anywhere inside the common aperture of two neighbouring surfaces, mm.
inline constexpr double min_glass_edge_mm = 1e-3;

// Parses lens text. `name_for_messages` is the file name used in error messages.
tl::expected<Prescription, std::string> parse_lens(std::string_view text, LensFormat format,
                                                   std::string_view name_for_messages);

// Reads a lens file; the format follows the extension, case ignored (.dat = pbrt/paper, .lens =
// native, .zmx = Zemax: optics/zemax.h).
tl::expected<Prescription, std::string> load_lens(const std::string& path);

// Why `text` is not a lens file's text (UTF-8, an optional byte order mark, no NUL or control
// characters other than tab, LF and CRLF), with the 1-based line of the first offending byte in
// `line`; nullopt when it is text. The readers of other formats (optics/zemax.h) share it.
std::optional<std::string> lens_text_problem(std::string_view text, int& line);

// Validates a prescription built in code (the parsers call this too). Errors name the row's
// file line when it has one.
tl::expected<void, std::string> validate(const Prescription& p);

}  // namespace lensbake::optics
