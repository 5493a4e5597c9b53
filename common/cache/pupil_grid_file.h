#pragma once
// The live camera's pupil grids, remembered between runs: what camera::add_pupil_grids computes
// (bands, shaped_bands, weight_scale; 0.05-0.5 s of tracing) is kept in a small file in the
// cache folder, so that the next set-up of the same lens reads it instead (about a millisecond).
// The file holds exactly the values add_pupil_grids computed, so live rays, and images, are the
// same bit for bit whether the grids were read or computed.
//
// File: <cache folder>/<lens-stem>-grids-<16 hex digits of the key>.lbg, little-endian:
// | bytes | field            | what                                                              |
// |-------|------------------|-------------------------------------------------------------------|
// | 8     | magic            | "LBGRIDS\0"                                                       |
// | 4     | version          | kPupilGridFileVersion                                             |
// | 4     | reserved         | 0                                                                 |
// | 8     | key              | pupil_grid_key of the lens set-up                                 |
// | 8     | payload_bytes    | bytes after the header                                            |
// | 8     | payload_checksum | XXH64 of the payload                                              |
// | 8     | header_checksum  | XXH64 of the 40 bytes before it                                   |
// payload: weight_scale (f64), band count, shaped band count (u32 each), then per grid (bands,
// then shaped bands) x0, y0, cell_w, cell_h, open_area (f64 each, mm / mm^2), then its open cells
// (ascending) as runs of consecutive cell indices: the run count (u32), then per run its first
// cell and its length - 1 (u16 each). About 35 KB for a lens, 0.3 MB with a polygon stop.
//
// The key (XXH3-64) covers everything that fixes the grids: the lens cache's key fields that do
// (cache::make_cache_key: the lens file's content, sensor size, focus, the diaphragm after
// --aperture-mm / --fstop, the stop's shape after overrides, spectral and the glass catalogue's
// version; not the resolution, samples or seed, which the grids do not depend on), the lens cache
// format version, kPupilGridFileVersion (bump it when the grid algorithm changes), and the exact
// results of a few rays traced through the lens as set up (so that a change to the lens parser
// or the tracer makes older files miss even when nobody bumps a version).
//
// A file that is missing, truncated, corrupt (a checksum), for another key, of another version or
// implausible is not used: the grids are computed and the file written again. Writes go to
// <path>.tmp-<pid> and are renamed into place, so that a reader never sees half a file; a folder
// that is missing or read-only only means that nothing is remembered (no error). The folder is
// never created. LENSBAKE_SETUP_CACHE=off in the environment turns the files off (nothing read,
// nothing written; the test suite sets it).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/camera/live_lens.h"

namespace lensbake::cache {

inline constexpr std::uint32_t kPupilGridFileVersion = 1;
inline constexpr std::size_t kPupilGridHeaderBytes = 48;

// The key of the grids of `lens` (from camera::make_lens_optics). Reads the lens file again to
// hash its content (errors: it cannot be read).
tl::expected<std::uint64_t, std::string> pupil_grid_key(const camera::LiveLens& lens);

// "<lens-stem>-grids-<16 hex digits>.lbg"
std::string pupil_grid_file_name(const camera::LiveLens& lens, std::uint64_t key);

// The file's bytes for the grids of `lens` (after add_pupil_grids).
std::vector<std::uint8_t> encode_pupil_grids(const camera::LiveLens& lens, std::uint64_t key);

// Fills bands, shaped_bands and weight_scale of `lens` (from make_lens_optics) from a file's
// bytes; an error says why they cannot be used (then `lens` is unchanged).
tl::expected<void, std::string> decode_pupil_grids(std::span<const std::uint8_t> bytes,
                                                   std::uint64_t key, camera::LiveLens& lens);

// Writes `bytes` to `path` through a temporary file and a rename.
tl::expected<void, std::string> write_file_atomically(const std::string& path,
                                                      std::span<const std::uint8_t> bytes);

// Where the files go: "" when LENSBAKE_SETUP_CACHE=off, else `cache_folder` (the lens caches').
std::string pupil_grid_folder(const std::string& cache_folder);

struct PupilGridSetup {
    bool from_file = false;  // read from `path` (else computed)
    bool written = false;    // computed and written to `path`
    std::string path;        // "" without a folder
    std::string problem;     // why a file at `path` was not used or not written ("" = none)
};

// camera::add_pupil_grids, remembered in `folder` ("" = not remembered): reads the file of this
// lens set-up when it is there and valid, else computes the grids and writes the file. Errors:
// add_pupil_grids's only (file problems are in the result's `problem`).
tl::expected<PupilGridSetup, std::string> add_pupil_grids_remembered(camera::LiveLens& lens,
                                                                     const std::string& folder);

}  // namespace lensbake::cache
