#include "render/integrator/bsdf.h"

#include <tbb/parallel_for.h>

namespace lensbake::render::bsdf {

SpecularAlbedoTable make_specular_albedo_table(float ior) {
    // Midpoint quadrature over the visible-normal sample square: the estimator F(wo . m) G1(wi)
    // is smooth in the square's coordinates, so 32 x 32 points per entry keep it within 1e-3.
    constexpr int kSide = 32;
    constexpr int n = SpecularAlbedoTable::kSize;
    SpecularAlbedoTable table;
    table.ior = ior;
    // rows in parallel: 1M visible-normal samples take 40 ms of a render's set-up on one core;
    // each entry is its own sum, so the table is the same on any thread count
    tbb::parallel_for(0, n, [&](int j) {
        const float roughness = static_cast<float>(j) / (n - 1);
        const float alpha = std::max(roughness * roughness, kMinAlpha);
        for (int i = 0; i < n; ++i) {
            const float cos_o = std::max(static_cast<float>(i) / (n - 1), 1e-4f);
            const glm::vec3 wo(std::sqrt(1.0f - cos_o * cos_o), 0.0f, cos_o);
            double sum = 0.0;
            for (int a = 0; a < kSide; ++a)
                for (int b = 0; b < kSide; ++b) {
                    glm::vec3 wi, m;
                    const float g1 = sample_ggx(wo, alpha, (static_cast<float>(a) + 0.5f) / kSide,
                                                (static_cast<float>(b) + 0.5f) / kSide, wi, m);
                    if (g1 > 0.0f) sum += fresnel_dielectric(glm::dot(wo, m), ior) * g1;
                }
            table.values[j * n + i] = static_cast<float>(sum / (kSide * kSide));
        }
    });
    return table;
}

}  // namespace lensbake::render::bsdf
