#pragma once
// Dispersion of optical glass: the index of refraction as a function of wavelength.
//
// Two models (docs/spectral.md):
//  - Cauchy from n_d and the Abbe number V_d, for rows that give only those two numbers:
//    n(lambda) = A + B / lambda^2 with B = (n_d - 1) / (V_d (lambda_F^-2 - lambda_C^-2)) and
//    A = n_d - B / lambda_d^2, so that n(lambda_d) = n_d and n_F - n_C = (n_d - 1) / V_d, the
//    definition of V_d, hold exactly (up to rounding).
//  - Sellmeier (3 terms) from a small built-in catalogue of SCHOTT and OHARA glasses:
//    n^2(lambda) = 1 + sum_i B_i lambda^2 / (lambda^2 - C_i), lambda in micrometres. Optionally
//    offset by a constant so that n(lambda_d) equals a prescription's n_d (the row's d-line
//    design stays as written; the glass supplies the shape of the dispersion curve).
//
// Wavelengths are in nanometres, in air, as the glass makers tabulate them; the renderer's
// wavelengths are taken to be the same (air vs vacuum, 0.03 %, moves an index by 1e-5 to 3e-5).
//
// | function             | what                                                            |
// |----------------------|-----------------------------------------------------------------|
// | no_dispersion        | a constant index (air, rows without V_d)                        |
// | cauchy_from_abbe     | the Cauchy model through (n_d, V_d)                             |
// | sellmeier_dispersion | a catalogue glass, optionally offset to a row's n_d             |
// | index_at             | n(lambda) of a model                                            |
// | abbe_number          | V_d = (n_d - 1) / (n_F - n_C) of a model, evaluated             |
// | find_glass           | catalogue lookup by name, ignoring case; the error lists every  |
// |                      | known name                                                      |
// | glass_catalogue      | every catalogue entry, sorted by name                           |

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

namespace lensbake::optics {

// Fraunhofer lines as the glass catalogues define them, nm (SCHOTT, "Optical Glass" data
// sheets): F = hydrogen 486.1327, d = helium 587.5618, C = hydrogen 656.2725.
inline constexpr double lambda_F_nm = 486.1327;
inline constexpr double lambda_d_nm = 587.5618;
inline constexpr double lambda_C_nm = 656.2725;

// One glass of the built-in catalogue: Sellmeier coefficients and the catalogue's own n_d and
// V_d (which the coefficients must reproduce; tests/glass_test.cpp checks every entry).
struct SellmeierGlass {
    std::string_view name;          // maker's name, e.g. "N-BK7"
    std::array<double, 3> b{};      // B1..B3, dimensionless
    std::array<double, 3> c_um2{};  // C1..C3, micrometres squared
    double n_d = 0.0;               // catalogue n_d
    double v_d = 0.0;               // catalogue V_d
    std::string_view code;          // six-digit glass code, e.g. "517642"
};

enum class DispersionModel : std::uint8_t {
    none,       // constant index (air, the stop, rows with neither V_d nor a glass)
    cauchy,     // from n_d and V_d
    sellmeier,  // from a catalogue glass
};
const char* to_string(DispersionModel model);  // "none", "cauchy", "sellmeier"

// The dispersion of one medium: a plain value, cheap to copy and to evaluate.
struct Dispersion {
    DispersionModel model = DispersionModel::none;
    double n_d = 1.0;  // none: the index at every wavelength
    // cauchy: n = cauchy_a + cauchy_b_nm2 / lambda_nm^2
    double cauchy_a = 1.0;
    double cauchy_b_nm2 = 0.0;
    // sellmeier: n = sqrt(1 + sum b lambda^2 / (lambda^2 - c)) + offset (lambda in um)
    std::array<double, 3> b{};
    std::array<double, 3> c_um2{};
    double offset = 0.0;
};

// Constant index n at every wavelength.
Dispersion no_dispersion(double n);

// Cauchy model through n_d and V_d. Requires n_d > 1 and V_d > 0 (the parser guarantees it);
// other inputs give a constant index n_d.
Dispersion cauchy_from_abbe(double n_d, double v_d);

// A catalogue glass. With match_n_d > 0 the curve is shifted by a constant so that
// index_at(lambda_d) == match_n_d (up to rounding); 0 keeps the catalogue's own curve.
Dispersion sellmeier_dispersion(const SellmeierGlass& glass, double match_n_d = 0.0);

// Index of refraction at lambda_nm (> 0).
double index_at(const Dispersion& d, double lambda_nm);

// V_d = (n(d) - 1) / (n(F) - n(C)) of the model; +inf for a model without dispersion.
double abbe_number(const Dispersion& d);

// The catalogue's version: part of a spectral lens cache's key (cache/key.h), because a glass's
// coefficients change the rays while the lens file's bytes stay the same. Bump it whenever an
// entry is added, removed or changed.
inline constexpr std::uint32_t kGlassCatalogueVersion = 2;  // 2: four OHARA glasses

// The built-in catalogue, sorted by name.
std::span<const SellmeierGlass> glass_catalogue();

// Lookup by name, ignoring ASCII case ("n-bk7" finds N-BK7). Error: "unknown glass 'X' (known:
// F5, N-BAF10, ...)".
tl::expected<const SellmeierGlass*, std::string> find_glass(std::string_view name);

}  // namespace lensbake::optics
