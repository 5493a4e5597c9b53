#pragma once
// Camera space -> scene space. Camera space is lens space (mm, optical axis z, object toward -z,
// the sensor plane at z = sensor_z_mm); scene space is metres, right-handed, y up.
//
// The camera's position is the SENSOR CENTRE; R maps camera +x to right = normalize(cross(
// forward, up)), +y to true up = cross(right, forward) and -z to forward, so
//     p_scene = position + R ((p_mm - (0, 0, sensor_z_mm)) * 1e-3),   d_scene = R d.
// R is a rotation (no mirror): the image keeps its handedness.

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace lensbake::camera {

struct CameraFrame {
    glm::dvec3 position_m{0.0};         // sensor centre in scene space
    glm::dmat3 scene_from_camera{1.0};  // columns: right, up, -forward
    double sensor_z_mm = 0.0;
};

// The view must not be degenerate (look_at != position, up not parallel to the view);
// camera_config's check_camera_film() says so to the user before this is called.
inline CameraFrame make_camera_frame(const glm::dvec3& position_m, const glm::dvec3& look_at_m,
                                     const glm::dvec3& up, double sensor_z_mm) {
    const glm::dvec3 forward = glm::normalize(look_at_m - position_m);
    const glm::dvec3 right = glm::normalize(glm::cross(forward, up));
    const glm::dvec3 true_up = glm::cross(right, forward);
    return CameraFrame{position_m, glm::dmat3(right, true_up, -forward), sensor_z_mm};
}

inline glm::dvec3 point_to_scene(const CameraFrame& frame, const glm::dvec3& p_mm) {
    return frame.position_m +
           frame.scene_from_camera * ((p_mm - glm::dvec3(0.0, 0.0, frame.sensor_z_mm)) * 1e-3);
}

inline glm::dvec3 direction_to_scene(const CameraFrame& frame, const glm::dvec3& d) {
    return frame.scene_from_camera * d;
}

}  // namespace lensbake::camera
