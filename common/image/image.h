#pragma once
// Float images: the renderer's film, reference images for the benchmark, and per-pixel
// auxiliary outputs (sample counts, variance estimates).
//
// | type          | pixel       | layout                                   |
// |---------------|-------------|------------------------------------------|
// | `Image`       | `glm::vec3` | linear RGB (Rec. 709 primaries)          |
// | `ScalarImage` | `float`     | one value per pixel (AOVs, heat maps)    |
//
// Both are plain aggregates: row-major, y down (row 0 is the top of the picture), index
// y * width + x. A valid image has width, height > 0 and exactly width * height pixels; the
// I/O and metric functions check that and return an error otherwise.

#include <cassert>
#include <cstddef>
#include <vector>

#include <glm/vec3.hpp>

namespace lensbake::image {

struct Image {
    int width = 0;
    int height = 0;
    std::vector<glm::vec3> pixels;  // row-major, y down, linear RGB

    std::size_t index(int x, int y) const {
        assert(x >= 0 && x < width && y >= 0 && y < height);
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
               static_cast<std::size_t>(x);
    }
    glm::vec3& at(int x, int y) { return pixels[index(x, y)]; }
    const glm::vec3& at(int x, int y) const { return pixels[index(x, y)]; }
};

struct ScalarImage {
    int width = 0;
    int height = 0;
    std::vector<float> values;  // row-major, y down

    std::size_t index(int x, int y) const {
        assert(x >= 0 && x < width && y >= 0 && y < height);
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
               static_cast<std::size_t>(x);
    }
    float& at(int x, int y) { return values[index(x, y)]; }
    const float& at(int x, int y) const { return values[index(x, y)]; }
};

// An axis-aligned block of pixels: columns [x, x + width), rows [y, y + height).
struct Rect {
    int x = 0;
    int y = 0;
    int width = 0;
    int height = 0;
};

inline std::size_t pixel_count(int width, int height) {
    return width > 0 && height > 0
               ? static_cast<std::size_t>(width) * static_cast<std::size_t>(height)
               : 0;
}

inline Image make_image(int width, int height, glm::vec3 fill = glm::vec3(0.0f)) {
    return Image{width, height, std::vector<glm::vec3>(pixel_count(width, height), fill)};
}

inline ScalarImage make_scalar_image(int width, int height, float fill = 0.0f) {
    return ScalarImage{width, height, std::vector<float>(pixel_count(width, height), fill)};
}

inline bool is_valid(const Image& im) {
    return im.width > 0 && im.height > 0 && im.pixels.size() == pixel_count(im.width, im.height);
}

inline bool is_valid(const ScalarImage& im) {
    return im.width > 0 && im.height > 0 && im.values.size() == pixel_count(im.width, im.height);
}

// A grey RGB image (r = g = b = value), e.g. to store an AOV in an EXR or PFM file.
inline Image to_rgb(const ScalarImage& im) {
    Image out{im.width, im.height, {}};
    out.pixels.reserve(im.values.size());
    for (float v : im.values) out.pixels.emplace_back(v);
    return out;
}

}  // namespace lensbake::image
