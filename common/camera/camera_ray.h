#pragma once
// What every camera (realistic lens live, realistic lens from a cache, thin lens, pinhole)
// hands the renderer: rays in CAMERA SPACE, which is lens space (docs/design.md): millimetres,
// optical axis z, the lens's first vertex at z = 0, object space toward -z, the sensor plane at
// z = sensor_z_mm > 0. The camera frame (camera_frame.h) maps camera space to scene space.

#include <cstdint>

#include <glm/vec3.hpp>

namespace lensbake::camera {

struct CameraRay {
    glm::vec3 o_mm{0.0f};        // origin, camera space, mm (on the front element for real lenses)
    glm::vec3 d{0.0f};           // unit direction, camera space, toward the object (d.z < 0)
    float weight = 0.0f;         // radiometric weight; 0 = the lens blocked this sample
    float wavelength_nm = 0.0f;  // 0 = RGB (no wavelength); room for spectral lenses
};

}  // namespace lensbake::camera
