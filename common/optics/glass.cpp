#include "common/optics/glass.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace lensbake::optics {

namespace {

// The catalogue. Sellmeier coefficients, n_d, V_d and glass code of each glass as SCHOTT
// publishes them: SCHOTT Zemax catalogue 2017-01-20b ("formula 2" = 3-term Sellmeier; the same
// values as the SCHOTT optical glass data sheets), read from the public-domain (CC0) copy in the
// refractiveindex.info database, database/data-nk/glass/schott/<name>.yml. SCHOTT specifies the
// formula from 300-370 nm (per glass) to 2500 nm; below that (the grid starts at 360 nm) it is
// a smooth extrapolation over at most 10 nm.
//
// Chosen: the glasses the issue names (N-BK7, N-SF11), the common crown / flint pair of
// achromats (N-BK7 / N-SF5, N-BAF10), and one glass for each n_d of the shipped lenses that a
// SCHOTT glass matches to 3 decimals (lenses/*.lens say which row uses which).
//
// OHARA (S-...): OHARA Zemax catalogue 2017-11-30 (formula 2, as above; the same values as the
// OHARA glass data sheets), read from the same CC0 database, database/data-nk/glass/ohara/
// <name>.yml; n_d and V_d are that file's SPECS rounded to the data sheets' 5 and 2 decimals.
// Chosen: the lanthanum and titanium flints common in camera lenses and Zemax files, which match
// four glasses of the Canon RF 50 mm (US 2021/0263286 Example 1: 1.83481/42.7, 1.79952/42.2,
// 1.67270/32.1, 1.7340/51.5).
// clang-format off
constexpr SellmeierGlass kCatalogue[] = {
    // name      {B1, B2, B3}
    //           {C1, C2, C3} (um^2),                         n_d,     V_d,   code
    {"F5",     {1.3104463, 0.19603426, 0.96612977},
               {0.00958633048, 0.0457627627, 115.011883},      1.60342, 38.03, "603380"},
    {"N-BAF10",{1.5851495, 0.143559385, 1.08521269},
               {0.00926681282, 0.0424489805, 105.613573},      1.67003, 47.11, "670471"},
    {"N-BAK2", {1.01662154, 0.319903051, 0.937232995},
               {0.00592383763, 0.0203828415, 113.118417},      1.53996, 59.71, "540597"},
    {"N-BK7",  {1.03961212, 0.231792344, 1.01046945},
               {0.00600069867, 0.0200179144, 103.560653},      1.5168, 64.17, "517642"},
    {"N-KZFS4",{1.35055424, 0.197575506, 1.09962992},
               {0.0087628207, 0.0371767201, 90.3866994},       1.61336, 44.49, "613445"},
    {"N-KZFS5",{1.47460789, 0.193584488, 1.26589974},
               {0.00986143816, 0.0445477583, 106.436258},      1.65412, 39.7, "654397"},
    {"N-LAF3", {1.73155854, 0.150874455, 1.06586596},
               {0.00953833914, 0.0407887211, 98.0758545},      1.717, 47.96, "717480"},
    {"N-LAF34",{1.75836958, 0.313537785, 1.18925231},
               {0.00872810026, 0.0293020832, 85.1780644},      1.7725, 49.62, "773496"},
    {"N-LAK8", {1.33183167, 0.546623206, 1.19084015},
               {0.00620023871, 0.0216465439, 82.5827736},      1.713, 53.83, "713538"},
    {"N-PK51", {1.15610775, 0.153229344, 0.785618966},
               {0.00585597402, 0.0194072416, 140.537046},      1.52855, 76.98, "529770"},
    {"N-SF11", {1.73759695, 0.313747346, 1.89878101},
               {0.013188707, 0.0623068142, 155.23629},         1.78472, 25.68, "785257"},
    {"N-SF15", {1.57055634, 0.218987094, 1.50824017},
               {0.0116507014, 0.0597856897, 132.709339},       1.69892, 30.2, "699302"},
    {"N-SF5",  {1.52481889, 0.187085527, 1.42729015},
               {0.011254756, 0.0588995392, 129.141675},        1.67271, 32.25, "673323"},
    {"N-SF6",  {1.77931763, 0.338149866, 2.08734474},
               {0.0133714182, 0.0617533621, 174.01759},        1.80518, 25.36, "805254"},
    {"N-SK14", {0.936155374, 0.594052018, 1.04374583},
               {0.00461716525, 0.016885927, 103.736265},       1.60311, 60.6, "603606"},
    {"N-SK16", {1.34317774, 0.241144399, 0.994317969},
               {0.00704687339, 0.0229005, 92.7508526},         1.62041, 60.32, "620603"},
    {"S-LAH52",{1.85390925, 0.297925555, 1.39382086},
               {0.00955320687, 0.039381685, 102.706848},       1.79952, 42.23, "800422"},
    {"S-LAH55V",{1.97025325, 0.30489414, 1.39214665},
               {0.00991088134, 0.0383202295, 97.7785249},      1.83481, 42.73, "835427"},
    {"S-LAL59",{1.13962742, 0.805227838, 1.29488061},
               {0.00493294862, 0.020247996, 93.4746507},       1.734, 51.47, "734515"},
    {"S-TIM25",{1.50659233, 0.204786135, 1.92036668},
               {0.0109501562, 0.0574980285, 178.128535},       1.6727, 32.1, "673321"},
};
// clang-format on

bool iequal(std::string_view a, std::string_view b) {
    return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
               return std::tolower(static_cast<unsigned char>(x)) ==
                      std::tolower(static_cast<unsigned char>(y));
           });
}

// Sellmeier without the offset: n^2 = 1 + sum B lambda^2 / (lambda^2 - C), lambda in um.
double sellmeier_index(const std::array<double, 3>& b, const std::array<double, 3>& c_um2,
                       double lambda_nm) {
    const double l2 = (lambda_nm * 1e-3) * (lambda_nm * 1e-3);
    double n2 = 1.0;
    for (int i = 0; i < 3; ++i) n2 += b[i] * l2 / (l2 - c_um2[i]);
    return std::sqrt(n2);
}

}  // namespace

const char* to_string(DispersionModel model) {
    switch (model) {
        case DispersionModel::none:
            return "none";
        case DispersionModel::cauchy:
            return "cauchy";
        case DispersionModel::sellmeier:
            return "sellmeier";
    }
    return "?";
}

Dispersion no_dispersion(double n) {
    Dispersion d;
    d.model = DispersionModel::none;
    d.n_d = n;
    return d;
}

Dispersion cauchy_from_abbe(double n_d, double v_d) {
    if (!(n_d > 1.0) || !(v_d > 0.0) || !std::isfinite(n_d) || !std::isfinite(v_d))
        return no_dispersion(n_d);
    // n_F - n_C = B (lambda_F^-2 - lambda_C^-2) = (n_d - 1) / V_d
    const double inv2_f = 1.0 / (lambda_F_nm * lambda_F_nm);
    const double inv2_c = 1.0 / (lambda_C_nm * lambda_C_nm);
    const double inv2_d = 1.0 / (lambda_d_nm * lambda_d_nm);
    Dispersion d;
    d.model = DispersionModel::cauchy;
    d.n_d = n_d;
    d.cauchy_b_nm2 = (n_d - 1.0) / (v_d * (inv2_f - inv2_c));
    d.cauchy_a = n_d - d.cauchy_b_nm2 * inv2_d;
    return d;
}

Dispersion sellmeier_dispersion(const SellmeierGlass& glass, double match_n_d) {
    Dispersion d;
    d.model = DispersionModel::sellmeier;
    d.b = glass.b;
    d.c_um2 = glass.c_um2;
    const double n_at_d = sellmeier_index(glass.b, glass.c_um2, lambda_d_nm);
    d.offset = match_n_d > 0.0 ? match_n_d - n_at_d : 0.0;
    d.n_d = n_at_d + d.offset;
    return d;
}

double index_at(const Dispersion& d, double lambda_nm) {
    switch (d.model) {
        case DispersionModel::none:
            return d.n_d;
        case DispersionModel::cauchy:
            return d.cauchy_a + d.cauchy_b_nm2 / (lambda_nm * lambda_nm);
        case DispersionModel::sellmeier:
            return sellmeier_index(d.b, d.c_um2, lambda_nm) + d.offset;
    }
    return d.n_d;
}

double abbe_number(const Dispersion& d) {
    const double dn = index_at(d, lambda_F_nm) - index_at(d, lambda_C_nm);
    if (dn == 0.0) return std::numeric_limits<double>::infinity();
    return (index_at(d, lambda_d_nm) - 1.0) / dn;
}

std::span<const SellmeierGlass> glass_catalogue() {
    return kCatalogue;
}

tl::expected<const SellmeierGlass*, std::string> find_glass(std::string_view name) {
    for (const SellmeierGlass& g : kCatalogue)
        if (iequal(g.name, name)) return &g;
    std::string known;
    for (const SellmeierGlass& g : kCatalogue) {
        if (!known.empty()) known += ", ";
        known += g.name;
    }
    return tl::unexpected(fmt::format("unknown glass '{}' (known: {})", name, known));
}

}  // namespace lensbake::optics
