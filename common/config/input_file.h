#pragma once
// Opening the files a user names (scenes, lenses, meshes, aperture masks, volumes, caches) for
// reading: only a regular file is read. A FIFO or a device would block the reader or never end,
// so it is refused before a byte is read (a FIFO is opened without blocking, then refused), and
// no more than a documented maximum per kind of file is read:
//
// | kind          | at most   | constant                          | documented in            |
// |---------------|-----------|-----------------------------------|--------------------------|
// | scene file    | 64 MiB    | config::kMaxSceneFileBytes        | docs/scene-format.md     |
// | lens file     | 1 MiB     | optics::max_lens_file_bytes       | docs/lens-format.md      |
// | mesh (OBJ)    | 1 GiB     | config::kMaxMeshFileBytes         | docs/scene-format.md     |
// | aperture mask | 64 MiB    | optics::kMaxMaskFileBytes         | docs/lens-format.md      |
// | volume (VDB)  | 16 GiB    | config::kMaxVolumeFileBytes       | docs/scene-format.md     |
// | texture (EXR, | 4 GiB     | config::kMaxTextureFileBytes      | render/texture/          |
// | PFM)          |           | (a PNG: its pixel count)          | image_texture.h          |
// | lens cache    | any size  | (read in chunks, on demand)       | docs/cache-format.md     |
//
// Errors: "path: cannot open the lens file: No such file or directory", "path: not a regular
// file (a FIFO)", "path: larger than 1 MiB (1048577 bytes): too large for a lens file".

#include <cstdint>
#include <string>
#include <string_view>

#include <tl/expected.hpp>

namespace lensbake::config {

inline constexpr std::uint64_t kMaxSceneFileBytes = std::uint64_t{64} << 20;
inline constexpr std::uint64_t kMaxMeshFileBytes = std::uint64_t{1} << 30;
inline constexpr std::uint64_t kMaxVolumeFileBytes = std::uint64_t{16} << 30;
inline constexpr std::uint64_t kMaxTextureFileBytes = std::uint64_t{4} << 30;

// A size for messages: "64 MiB", "1 GiB", "512 bytes".
std::string byte_size_text(std::uint64_t bytes);

// Opens `path` read-only if it is a regular file; the caller owns the descriptor. `what` names
// the kind of file in messages ("scene file", "lens cache").
tl::expected<int, std::string> open_regular_file(const std::string& path, std::string_view what);

// Checks, without reading it, that `path` is a regular file of at most max_bytes (for libraries
// that open files by name themselves, as OpenVDB does); returns its size.
tl::expected<std::uint64_t, std::string> check_input_file(const std::string& path,
                                                          std::uint64_t max_bytes,
                                                          std::string_view what);

// Reads a regular file of at most max_bytes, whole (a file that grows past the limit while it
// is read is refused too).
tl::expected<std::string, std::string> read_input_file(const std::string& path,
                                                       std::uint64_t max_bytes,
                                                       std::string_view what);

}  // namespace lensbake::config
