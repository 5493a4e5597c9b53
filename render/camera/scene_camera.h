#pragma once
// The camera a render uses: one of the three camera models of common/camera, made from the
// scene's camera and film blocks (after the command line's overrides), and its frame.
//
// When the camera block names a lens but asks for a thin lens or a pinhole (or the command
// line does), the focal length is the lens's paraxial EFL and the thin lens's f-number the
// lens's (at its diaphragm setting: aperture_mm or the file's); fstop overrides it.
//
// The realistic camera's rays come from a LensSource (render/camera/lens_source.h): the lens traced
// live in the pixel or radial sample plan, or a baked lens cache, as `lens_options` ask
// (render --cache, --plan). Only the realistic camera has a lens to cache: a pinhole or thin
// lens ignores both options, with a note when they were given.

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <tl/expected.hpp>

#include "common/camera/camera_config.h"
#include "common/camera/camera_frame.h"
#include "common/camera/pinhole_camera.h"
#include "common/camera/thin_lens_camera.h"
#include "render/camera/lens_source.h"

namespace lensbake::render {

struct SceneCamera {
    std::variant<camera::PinholeCamera, camera::ThinLensCamera, LensSource> model;
    camera::CameraFrame frame;
    std::string mode;         // for the summary: "pinhole", "thinlens", "realistic live", ...
    std::string description;  // focal length, f-number, focus
    std::vector<std::string> notes;  // print once before rendering: the cache chosen or not, ...
    bool realistic() const { return std::holds_alternative<LensSource>(model); }
    // its rays carry wavelengths (a dispersive lens with spectral on: the renderer's spectral
    // film, render/frame/renderer.h)
    bool spectral() const {
        const LensSource* s = std::get_if<LensSource>(&model);
        return s && s->live && s->live->spectral;
    }
};

// Errors name the scene file and the camera key: "file: camera.lens: lens.lens:4: ...". Cache
// problems are notes, not errors. The default lens_options trace the lens live, pixel plan.
tl::expected<SceneCamera, std::string> make_scene_camera(
    const camera::CameraConfig& config, const camera::FilmConfig& film, std::string_view file,
    const LensSourceOptions& lens_options = {});

// The summary line's cache field: lens_cache_summary() for the realistic camera, "n/a" else.
std::string cache_summary(const SceneCamera& camera);

// After a render: true when it must be done again (complete_lens_for_rerender, lens_source.h:
// the cache failed mid-render while the lens had no pupil grids; they are built now).
tl::expected<bool, std::string> prepare_rerender(SceneCamera& camera);

// Before a pass (no thread rendering): the pixels it samples (`live`, film width x height); a
// pixel cache reads just theirs (lens_source.h).
void plan_camera_pass(const SceneCamera& camera, const std::vector<std::uint8_t>& live);

// Camera-space rays for samples [begin, begin + count) of pixel (x, y).
inline void camera_rays(const SceneCamera& c, std::uint64_t seed, int x, int y, std::uint32_t begin,
                        int count, camera::CameraRay* out) {
    switch (c.model.index()) {
        case 0:
            camera::pinhole_rays(std::get<0>(c.model), seed, x, y, begin, count, out);
            break;
        case 1:
            camera::thin_lens_rays(std::get<1>(c.model), seed, x, y, begin, count, out);
            break;
        default:
            lens_source_rays(std::get<2>(c.model), seed, x, y, begin, count, out);
            break;
    }
}

}  // namespace lensbake::render
