#pragma once
// Writing a prescription as a native `.lens` file (docs/lens-format.md), so that a lens read from
// another format (optics/zemax.h) can be kept, edited and shipped in lensbake's own format.
//
// Numbers are written in the shortest form that reads back to the same double, so that
// parse_lens(lens_file_text(p), LensFormat::native, ...) gives back p's rows exactly (radius,
// thickness, n_d, V_d, aperture, conic, A4 ... A16, glass, the stop's blade shape). A stop with
// an image mask cannot be written (the mask's file is not part of the prescription).

#include <string>
#include <string_view>

#include <tl/expected.hpp>

#include "common/optics/prescription.h"

namespace lensbake::optics {

// The native file's text. `comment` (may hold several lines) is written as '#' comment lines at
// the top, e.g. "converted by bake convert-lens from design.zmx".
tl::expected<std::string, std::string> lens_file_text(const Prescription& p,
                                                      std::string_view comment);

}  // namespace lensbake::optics
