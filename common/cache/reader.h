#pragma once
// Reading a lens cache (format.h): open() checks the file before anything trusts it, in this
// order, each problem with its own message (prefixed "<path>: "):
//
// | problem                               | message starts with                                |
// |---------------------------------------|----------------------------------------------------|
// | cannot be opened                      | cannot open the lens cache                         |
// | a FIFO, a device, a directory         | not a regular file (refused before it is read)     |
// | 0 bytes                               | empty file                                         |
// | does not start with "LBCACHE\0"       | not a lens cache                                   |
// | ends inside the header                | truncated: the file ends inside the header         |
// | another format version                | format version N, this build reads version 3       |
// | header checksum fails                 | header checksum mismatch                           |
// | header fields contradict each other,  | inconsistent header                                |
// | or a reserved field is not 0          |                                                    |
// | shorter than the header says          | truncated: N of M bytes                            |
// | longer than the header says           | N bytes after the end of the cache                 |
// | index checksum fails                  | chunk index checksum mismatch                      |
// | index does not match the layout       | inconsistent chunk index                           |
// | a chunk's checksum fails (on read)    | chunk I (tile T, samples A-B): checksum mismatch   |
// | a pixel chunk's frame table does not  | chunk I (...): inconsistent frame table            |
// | fit its chunk (on read)               |                                                    |
// | a chunk does not decompress (on read) | chunk I (...): does not decompress                 |
// | a decoded record is not one a bake    | chunk I (...): record J: why: not a ray a bake     |
// | writes (record_check.h; on read)      | writes                                             |
//
// Whether the cache fits the camera is key_mismatch() (key.h) on header().key. Chunks are read
// with pread() on demand (nothing is mapped or read ahead); every read verifies the chunk's
// checksum. All const member functions are thread-safe.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/cache/format.h"
#include "common/camera/camera_ray.h"

namespace lensbake::cache {

class CacheReader {
public:
    static tl::expected<std::unique_ptr<CacheReader>, std::string> open(const std::string& path);
    ~CacheReader();
    CacheReader(const CacheReader&) = delete;
    CacheReader& operator=(const CacheReader&) = delete;

    const std::string& path() const { return path_; }
    const CacheHeader& header() const { return header_; }
    const std::vector<ChunkEntry>& chunks() const { return chunks_; }

    // "chunk 17 (tile 3, samples 16-64)" / "chunk 2 (bins 256-384)"
    std::string describe_chunk(std::size_t i) const;

    // Reads chunk i's bytes and checks their checksums (pixel layout: the frame table's, then
    // every frame's).
    tl::expected<void, std::string> verify_chunk(std::size_t i) const;
    // Reads, verifies, decompresses and unfilters chunk i into `out`: raw_bytes bytes of
    // records, camera::CameraRay (pixel layout) or camera::RadialEntry (radial layout).
    tl::expected<void, std::string> read_chunk(std::size_t i, void* out) const;

    // Pixel layout, one pixel at a time (a pass that samples a few pixels of a tile): chunk i's
    // frame table, checked; then pixel p's records (the chunk's samples of the p-th pixel of the
    // tile, row-major), read, verified, decompressed into `out` (sample_end - sample_begin
    // camera::CameraRay records). Errors name the record by its place in the chunk.
    tl::expected<std::vector<PixelFrame>, std::string> read_frame_table(std::size_t i) const;
    tl::expected<void, std::string> read_pixel(std::size_t i, const std::vector<PixelFrame>& frames,
                                               std::size_t pixel, void* out) const;
    // The same in two steps, so that one read serves several pixels: `size` bytes of chunk i
    // from `offset` (from the chunk's start) into `out`, unchecked; then pixel p's frame, found
    // in such bytes at `frame`, verified and decompressed into `out`.
    tl::expected<void, std::string> read_chunk_bytes(std::size_t i, std::uint64_t offset,
                                                     std::size_t size, std::uint8_t* out) const;
    tl::expected<void, std::string> decode_pixel(std::size_t i,
                                                 const std::vector<PixelFrame>& frames,
                                                 std::size_t pixel, const std::uint8_t* frame,
                                                 void* out) const;

private:
    CacheReader() = default;
    // Chunk i's compressed bytes, checked, in a per-thread buffer (valid until the thread's next
    // call); the pixel layout's frame table into `frames` when given.
    tl::expected<const std::uint8_t*, std::string> read_compressed(
        std::size_t i, std::vector<PixelFrame>* frames) const;
    // `size` bytes at `at` in chunk i.
    tl::expected<void, std::string> read_bytes(std::size_t i, std::uint8_t* bytes, std::size_t size,
                                               std::uint64_t at) const;
    // A pixel chunk's table bytes: checksum (the index's), decoded, consistent.
    tl::expected<std::vector<PixelFrame>, std::string> checked_table(
        std::size_t i, std::span<const std::uint8_t> table) const;
    // One zstd frame of `count` records into `out`, unfiltered and checked; `first`: the first
    // record's place in the chunk (for messages).
    tl::expected<void, std::string> decode_frame(std::size_t i, const std::uint8_t* frame,
                                                 std::size_t frame_bytes, std::size_t count,
                                                 std::size_t first, void* out) const;
    std::string corrupt(std::size_t i) const;  // "<path>: chunk i (...): checksum mismatch ..."

    int fd_ = -1;
    std::string path_;
    CacheHeader header_;
    std::vector<ChunkEntry> chunks_;
};

}  // namespace lensbake::cache
