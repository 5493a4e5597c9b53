#pragma once
// The image's tiles: squares of kTileSize x kTileSize pixels, in rows from the top left. The
// renderer schedules its work by them and a pixel-layout lens cache stores one chunk per tile
// (docs/cache-format.md), so that a tile's rays are one read; both use this one constant.

namespace lensbake::camera {

inline constexpr int kTileSize = 16;

}  // namespace lensbake::camera
