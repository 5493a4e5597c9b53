#pragma once
// Blackbody emission for temperature grids: Planck's spectral radiance B(lambda, T) projected on
// the CIE 1931 colour matching functions (the analytic multi-lobe fits of Wyman, Sloan and
// Shirley 2013, within about 1 % of the tables) and turned into linear sRGB (D65). Y is
// integral B ybar dlambda over 360..830 nm, in W/(m^2 sr): luminance / (683 lm/W).
//
// Volumes evaluate it through a table (BlackbodyTable) made once per render.

#include <algorithm>
#include <cmath>
#include <vector>

#include <glm/vec3.hpp>

namespace lensbake::render {

namespace blackbody_detail {
// piecewise Gaussian lobe of the colour matching function fits
inline double lobe(double lambda_nm, double mu, double sigma_lo, double sigma_hi) {
    const double t = (lambda_nm - mu) / (lambda_nm < mu ? sigma_lo : sigma_hi);
    return std::exp(-0.5 * t * t);
}
}  // namespace blackbody_detail

// CIE 1931 2-degree colour matching functions (Wyman et al. 2013, multi-lobe fit).
inline glm::dvec3 cie_xyz_bar(double lambda_nm) {
    using blackbody_detail::lobe;
    return {
        1.056 * lobe(lambda_nm, 599.8, 37.9, 31.0) + 0.362 * lobe(lambda_nm, 442.0, 16.0, 26.7) -
            0.065 * lobe(lambda_nm, 501.1, 20.4, 26.2),
        0.821 * lobe(lambda_nm, 568.8, 46.9, 40.5) + 0.286 * lobe(lambda_nm, 530.9, 16.3, 31.1),
        1.217 * lobe(lambda_nm, 437.0, 11.8, 36.0) + 0.681 * lobe(lambda_nm, 459.0, 26.0, 13.8)};
}

// Planck: B = 2 h c^2 / lambda^5 / (exp(h c / (lambda k T)) - 1), W / (m^2 sr nm).
inline double planck_per_nm(double lambda_nm, double kelvin) {
    constexpr double c1 = 1.191042972e-16;  // 2 h c^2, W m^2 / sr
    constexpr double c2 = 1.438776877e-2;   // h c / k, m K
    const double lambda_m = lambda_nm * 1e-9;
    const double x = c2 / (lambda_m * kelvin);
    if (x > 700.0) return 0.0;  // exp overflows; B is 0 to double precision
    return c1 / (std::pow(lambda_m, 5.0) * std::expm1(x)) * 1e-9;
}

// CIE XYZ of a blackbody at `kelvin`: 1 nm steps over 360..830 nm.
inline glm::dvec3 blackbody_xyz(double kelvin) {
    glm::dvec3 xyz(0.0);
    if (!(kelvin > 0.0)) return xyz;
    for (int nm = 360; nm <= 830; ++nm) xyz += cie_xyz_bar(nm) * planck_per_nm(nm, kelvin);
    return xyz;
}

// Linear sRGB (D65 white) of CIE XYZ; colours outside the gamut are clipped at 0.
inline glm::vec3 xyz_to_linear_srgb(const glm::dvec3& c) {
    const glm::dvec3 rgb(3.2404542 * c.x - 1.5371385 * c.y - 0.4985314 * c.z,
                         -0.9692660 * c.x + 1.8760108 * c.y + 0.0415560 * c.z,
                         0.0556434 * c.x - 0.2040259 * c.y + 1.0572252 * c.z);
    return glm::vec3(glm::max(rgb, glm::dvec3(0.0)));
}

inline glm::vec3 blackbody_rgb(double kelvin) {
    return xyz_to_linear_srgb(blackbody_xyz(kelvin));
}

// blackbody_rgb at 1024 temperatures over [0, max_kelvin], interpolated linearly.
struct BlackbodyTable {
    float max_kelvin = 0.0f;
    std::vector<glm::vec3> rgb;

    static BlackbodyTable make(float max_kelvin) {
        BlackbodyTable t;
        t.max_kelvin = std::max(max_kelvin, 1.0f);
        t.rgb.resize(1024);
        for (std::size_t i = 0; i < t.rgb.size(); ++i)
            t.rgb[i] = blackbody_rgb(static_cast<double>(t.max_kelvin) * static_cast<double>(i) /
                                     static_cast<double>(t.rgb.size() - 1));
        return t;
    }
    glm::vec3 at(float kelvin) const {
        const float x =
            std::clamp(kelvin / max_kelvin, 0.0f, 1.0f) * static_cast<float>(rgb.size() - 1);
        const std::size_t i = std::min(static_cast<std::size_t>(x), rgb.size() - 2);
        const float f = x - static_cast<float>(i);
        return rgb[i] * (1.0f - f) + rgb[i + 1] * f;
    }
};

}  // namespace lensbake::render
