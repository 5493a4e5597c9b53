#pragma once
// The lens cache file format (docs/cache-format.md describes it byte by byte):
//
//   header (kHeaderBytes, with its own XXH64) | chunk index (kIndexEntryBytes per chunk, its
//   XXH64 in the header) | chunks (each one zstd frame, XXH64 of its bytes in the index)
//
// All integers and floats little-endian. A chunk holds the records of
//   pixel layout: one image tile (tile_size^2 pixels, clipped at the image's edge) and one range
//                 of samples: the passes [0,16), [16,64), [64,256), [256,1024) ... (each 4x the
//                 previous, truncated at spp), passes longer than max_chunk_samples cut into
//                 pieces of that many; records pixel by pixel (row-major in the tile), samples
//                 ascending. Each pixel's records are a zstd frame of their own, so that a pass
//                 which samples a few pixels of a tile reads and decompresses only theirs: the
//                 chunk is a frame table (kFrameEntryBytes per pixel: where its frame starts,
//                 its size, XXH64 of its bytes), then the frames in pixel order; the index's
//                 checksum is the table's;
//   radial layout: a range of radial bins, one zstd frame; records bin by bin, entries
//                  ascending.
// Records, float32: pixel layout ray32 (32 bytes: origin x y z, direction x y z, weight,
// wavelength nm, 0 = RGB), exactly a camera::CameraRay; radial layout ray40 (40 bytes: the same
// ray, then where it crossed the stop, x y mm), exactly a camera::RadialEntry. With the shuffle
// filter, a chunk's N records of B bytes are stored as B byte planes of N bytes each (byte k of
// every record, then byte k + 1 ...) before zstd.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <tl/expected.hpp>

#include "common/cache/key.h"
#include "common/camera/camera_ray.h"
#include "common/camera/tiles.h"

namespace lensbake::cache {

inline constexpr char kCacheMagic[8] = {'L', 'B', 'C', 'A', 'C', 'H', 'E', '\0'};
// 2: radial records carry their stop crossing (ray40); pixel keys carry the stop's shape
// 3: pixel chunks hold one zstd frame per pixel, behind a frame table
inline constexpr std::uint32_t kCacheFormatVersion = 3;
inline constexpr std::uint32_t kHeaderBytes = 512;
inline constexpr std::uint32_t kIndexEntryBytes = 48;
inline constexpr std::uint32_t kFrameEntryBytes = 16;               // pixel chunks: one per pixel
inline constexpr std::uint32_t kRecordBytes = 32;                   // pixel layout (ray32)
inline constexpr std::uint32_t kRadialRecordBytes = 40;             // radial layout (ray40)
inline constexpr std::uint32_t kCacheTileSize = camera::kTileSize;  // a chunk: one image tile
inline constexpr std::uint32_t kFirstPassSamples = 16;
inline constexpr std::uint32_t kPassGrowth = 4;
inline constexpr std::uint32_t kMaxChunkSamples = 256;  // pixel chunks: <= 2 MiB raw
inline constexpr std::uint64_t kRadialChunkTargetBytes = 1u << 20;
inline constexpr std::size_t kLensNameBytes = 64;

static_assert(sizeof(camera::CameraRay) == kRecordBytes, "a record is one CameraRay");
static_assert(sizeof(camera::RadialEntry) == kRadialRecordBytes, "one RadialEntry");

// ray32: camera::CameraRay (pixel layout); ray40: camera::RadialEntry (radial layout)
enum class RecordFormat : std::uint32_t { ray32 = 1, ray40 = 2 };
RecordFormat record_format_of(camera::SamplePlan layout);
std::uint32_t record_bytes_of(camera::SamplePlan layout);
enum class RecordFilter : std::uint32_t { none = 0, shuffle32 = 1 };
enum class ChunkCodec : std::uint32_t { zstd = 1 };

const char* to_string(RecordFilter filter);  // "none", "shuffle32"

struct CacheHeader {
    std::uint32_t format_version = kCacheFormatVersion;
    RecordFormat record_format = RecordFormat::ray32;
    std::uint32_t record_bytes = kRecordBytes;
    RecordFilter filter = RecordFilter::shuffle32;
    ChunkCodec codec = ChunkCodec::zstd;
    std::int32_t codec_level = 0;
    std::uint64_t key_hash = 0;  // cache_key_hash(key)
    CacheKey key;                // key.layout is the file's layout
    // chunking
    std::uint32_t tile_size = kCacheTileSize;              // pixel layout
    std::uint32_t first_pass_samples = kFirstPassSamples;  // pixel layout
    std::uint32_t pass_growth = kPassGrowth;               // pixel layout
    std::uint32_t max_chunk_samples = kMaxChunkSamples;    // pixel layout
    std::uint32_t bins_per_chunk = 0;                      // radial layout
    double sensor_z_mm = 0.0;  // the focused sensor plane (informational)
    // counts and places
    std::uint64_t record_count = 0;
    std::uint64_t chunk_count = 0;
    std::uint64_t index_offset = kHeaderBytes;
    std::uint64_t index_bytes = 0;
    std::uint64_t index_checksum = 0;  // XXH64 of the index bytes
    std::uint64_t file_bytes = 0;      // the whole file
};

struct ChunkEntry {
    std::uint64_t offset = 0;  // from the start of the file
    std::uint64_t compressed_bytes = 0;
    std::uint64_t raw_bytes = 0;     // records * 32
    std::uint32_t first = 0;         // pixel: tile index; radial: first bin
    std::uint32_t last = 0;          // pixel: tile + 1; radial: one past the last bin
    std::uint32_t sample_begin = 0;  // pixel: first sample; radial: 0
    std::uint32_t sample_end = 0;    // pixel: one past the last sample; radial: bundle size
    std::uint64_t checksum = 0;      // XXH64 of the compressed bytes (pixel: of the frame table)
};

// A pixel chunk's frame table entry: pixel p's records, one zstd frame at bytes [offset, offset +
// bytes) of the chunk (offset from the chunk's start).
struct PixelFrame {
    std::uint32_t offset = 0;
    std::uint32_t bytes = 0;
    std::uint64_t checksum = 0;  // XXH64 of the frame's bytes
};

struct SampleRange {
    std::uint32_t begin = 0, end = 0;
};

// The pixel layout's passes for spp samples: [0,16), [16,64), [64,256) ... truncated at spp.
std::vector<SampleRange> sample_passes(std::uint32_t spp, std::uint32_t first = kFirstPassSamples,
                                       std::uint32_t growth = kPassGrowth);

// A header for `key` with the chunking of this format version, its chunks' ranges and sizes
// (offsets, compressed sizes and checksums left 0), and the header's counts filled in.
CacheHeader make_header(const CacheKey& key, RecordFilter filter, int level, double sensor_z_mm);
std::vector<ChunkEntry> plan_chunks(const CacheHeader& header);
// The radial layout's bins per chunk: max(1, floor(1 MiB / (bundle size x 40 bytes))).
std::uint32_t radial_bins_per_chunk(const CacheKey& key);
// plan_chunks(header).size(), without building the list (a reader checks it before trusting it).
std::uint64_t planned_chunk_count(const CacheHeader& header);

// Pixels of the pixel layout's tile `tile`: [x0, x1) x [y0, y1).
struct TileRect {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};
TileRect tile_rect(const CacheHeader& header, std::uint32_t tile);
std::uint32_t tile_count(const CacheHeader& header);
// The pixels of a pixel chunk (its tile's, clipped at the image's edge): its frame table's length.
std::uint32_t chunk_pixels(const CacheHeader& header, const ChunkEntry& chunk);

// A pixel chunk's frame table: kFrameEntryBytes per pixel (u32 offset, u32 bytes, u64 XXH64).
void encode_frame_table(const std::vector<PixelFrame>& frames, std::uint8_t* out);
std::vector<PixelFrame> decode_frame_table(std::span<const std::uint8_t> bytes);
// Why `frames` is not the table of a chunk of `chunk_bytes` bytes (the frames follow the table
// and each other without gaps, none empty, the last ends with the chunk), or "".
std::string frame_table_problem(const std::vector<PixelFrame>& frames, std::uint64_t chunk_bytes);

// Byte layouts. encode_header computes and stores the header checksum.
std::vector<std::uint8_t> encode_header(const CacheHeader& header);
std::vector<std::uint8_t> encode_index(const std::vector<ChunkEntry>& chunks);
// Decoding checks nothing but sizes; the reader validates.
CacheHeader decode_header(std::span<const std::uint8_t, kHeaderBytes> bytes);
std::uint64_t stored_header_checksum(std::span<const std::uint8_t, kHeaderBytes> bytes);
std::uint64_t computed_header_checksum(std::span<const std::uint8_t, kHeaderBytes> bytes);
std::vector<ChunkEntry> decode_index(std::span<const std::uint8_t> bytes);

std::uint64_t checksum(std::span<const std::uint8_t> bytes);  // XXH64, seed 0

// The shuffle filter: N records of 32 bytes <-> 32 planes of N bytes.
void shuffle_records(const std::uint8_t* records, std::size_t count, std::uint8_t* planes);
void unshuffle_records(const std::uint8_t* planes, std::size_t count, std::uint8_t* records);
// ... of record_bytes bytes (32: the functions above; 40: radial records).
void shuffle_records(const std::uint8_t* records, std::size_t count, std::size_t record_bytes,
                     std::uint8_t* planes);
void unshuffle_records(const std::uint8_t* planes, std::size_t count, std::size_t record_bytes,
                       std::uint8_t* records);

}  // namespace lensbake::cache
