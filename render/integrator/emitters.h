#pragma once
// Emissive surfaces as area lights for the path integrator (path.cpp): every sphere, quad and
// mesh shape whose material is emissive (render/scene/scene.h) and glows (radiance > 0) is an
// emitter. Planes are infinite and are left to BSDF sampling.
//
// Next-event estimation takes one emitter per vertex, chosen with probability in proportion to
// its power (luminance of the radiance times the area), and one point on it: a sphere by the
// cone it subtends (from outside; from inside it is left to BSDF sampling), a quad uniformly in
// area, a mesh uniformly in area (a triangle by its area, then a point in it). Emissive
// materials glow on both sides, so emitters do too. Scene space; the records are the Embree
// scene's (render/scene/embree_scene.h), so a hit names its emitter by its primitive.

#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "render/scene/embree_scene.h"
#include "render/scene/scene.h"

namespace lensbake::render {

struct Emitter {
    enum class Kind : std::uint8_t { sphere, quad, triangles };
    Kind kind = Kind::sphere;
    glm::vec3 position{0.0f};  // sphere: centre; quad: corner
    glm::vec3 edge_u{0.0f}, edge_v{0.0f};
    float radius = 0.0f;
    float area = 0.0f;  // m^2: the whole surface (a sphere's 4 pi r^2; a mesh's triangles)
    glm::vec3 radiance{0.0f};
    std::uint32_t first = 0, count = 0;  // triangles: EmitterSet::triangles[first, first + count)
};

struct EmitterTriangle {
    glm::vec3 p0{0.0f}, e1{0.0f}, e2{0.0f};  // scene space: p0 + a e1 + b e2
};

struct EmitterSet {
    std::vector<Emitter> emitters;
    std::vector<float> pmf;  // probability of choosing each emitter (by power)
    std::vector<float> cdf;  // running sum of pmf; the last is 1
    std::vector<EmitterTriangle> triangles;
    std::vector<float> triangle_cdf;  // per emitter's range: running area fraction, last 1
    // the Embree scene's records (embree_scene.h) -> emitter index, or -1
    std::vector<int> sphere_emitter, quad_emitter;
    // per instance: (scene material, emitter) for each glowing material of its triangles
    std::vector<std::vector<std::pair<int, int>>> instance_emitter;
    bool empty() const { return emitters.empty(); }
};

EmitterSet make_emitters(const Scene& scene, const EmbreeScene& geometry);

// The emitter a surface hit lies on (Embree's ids and the hit's material), or -1.
int emitter_of(const EmitterSet& set, unsigned geom_id, unsigned prim_id, unsigned inst_id,
               int hit_material);

struct EmitterSample {
    glm::vec3 wi{0.0f};
    glm::vec3 target{0.0f};
    glm::vec3 value{0.0f};  // L / pdf, the choice of the emitter included
    float pdf = 0.0f;       // per steradian, the choice included
    bool valid = false;
};

// One emitter sample seen from p: u_choice picks the emitter (and, rescaled, a mesh's
// triangle), u0, u1 the point.
EmitterSample sample_emitters(const EmitterSet& set, const glm::vec3& p, float u_choice, float u0,
                              float u1);

// The pdf (per steradian, the choice included) with which sample_emitters would have found
// direction d from `from`, meeting emitter `e` at distance t where its unit geometric normal is
// n_l.
float emitter_pdf(const EmitterSet& set, int e, const glm::vec3& from, const glm::vec3& d, float t,
                  const glm::vec3& n_l);

}  // namespace lensbake::render
