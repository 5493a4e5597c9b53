#pragma once
// What the renderer's tests (tests/render_*_test.cpp) share: a scene rendered as `render`
// renders it, with the scene's own camera and film, a failure failing the test.

#include <utility>

#include <catch2/catch.hpp>

#include "common/image/image.h"
#include "render/camera/scene_camera.h"
#include "render/frame/renderer.h"
#include "render/scene/scene.h"

namespace lensbake::testing {

inline image::Image render_scene_image(const render::Scene& scene, int threads = 2) {
    auto camera = render::make_scene_camera(scene.camera, scene.film, scene.file, {});
    INFO((camera ? std::string() : camera.error()));
    REQUIRE(camera);
    render::RenderOptions options;
    options.threads = threads;
    auto rendered = render::render(scene, *camera, options);
    INFO((rendered ? std::string() : rendered.error()));
    REQUIRE(rendered);
    return std::move(rendered->image);
}

}  // namespace lensbake::testing
