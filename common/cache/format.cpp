#include "common/cache/format.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <xxhash.h>

namespace lensbake::cache {

static_assert(std::endian::native == std::endian::little,
              "records are stored as the CameraRay bytes: a little-endian host is assumed");

namespace {

// Byte offsets in the header (docs/cache-format.md has the same table).
namespace at {
constexpr size_t magic = 0, format_version = 8, header_bytes = 12, layout = 16, record_format = 20,
                 record_bytes = 24, filter = 28, codec = 32, codec_level = 36, key_hash = 40,
                 lens_content_hash = 48, lens_name = 56, sensor_width_mm = 120,
                 sensor_height_mm = 128, width = 136, height = 140, focus_m = 144,
                 diaphragm_mm = 152, spp = 160, seed = 168, radial_bin_width_mm = 176,
                 radial_bin_count = 184, radial_bundle_size = 188, tile_size = 192,
                 first_pass_samples = 196, pass_growth = 200, max_chunk_samples = 204,
                 bins_per_chunk = 208, sensor_z_mm = 216, record_count = 224, chunk_count = 232,
                 index_offset = 240, index_bytes = 248, index_checksum = 256, file_bytes = 264,
                 stop_kind = 272, stop_blades = 276, stop_rotation_deg = 280, stop_roundness = 288,
                 stop_mask_hash = 296, spectral = 304, glass_catalogue_version = 308,
                 header_checksum = 504;
}  // namespace at
static_assert(at::header_checksum + 8 == kHeaderBytes);

void put_u32(std::uint8_t* p, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_f64(std::uint8_t* p, double v) {
    put_u64(p, std::bit_cast<std::uint64_t>(v));
}
std::uint32_t get_u32(const std::uint8_t* p) {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= std::uint32_t{p[i]} << (8 * i);
    return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= std::uint64_t{p[i]} << (8 * i);
    return v;
}
double get_f64(const std::uint8_t* p) {
    return std::bit_cast<double>(get_u64(p));
}

}  // namespace

const char* to_string(RecordFilter filter) {
    switch (filter) {
        case RecordFilter::none:
            return "none";
        case RecordFilter::shuffle32:
            return "shuffle32";
    }
    return "?";
}

std::vector<SampleRange> sample_passes(std::uint32_t spp, std::uint32_t first,
                                       std::uint32_t growth) {
    std::vector<SampleRange> passes;
    std::uint64_t begin = 0, end = std::max<std::uint32_t>(first, 1);
    while (begin < spp) {
        passes.push_back({static_cast<std::uint32_t>(begin),
                          static_cast<std::uint32_t>(std::min<std::uint64_t>(end, spp))});
        begin = end;
        end *= std::max<std::uint32_t>(growth, 2);
    }
    return passes;
}

RecordFormat record_format_of(camera::SamplePlan layout) {
    return layout == camera::SamplePlan::radial ? RecordFormat::ray40 : RecordFormat::ray32;
}

std::uint32_t record_bytes_of(camera::SamplePlan layout) {
    return layout == camera::SamplePlan::radial ? kRadialRecordBytes : kRecordBytes;
}

std::uint32_t radial_bins_per_chunk(const CacheKey& key) {
    const std::uint64_t bin_bytes =
        std::uint64_t{key.radial_bundle_size} * record_bytes_of(camera::SamplePlan::radial);
    return static_cast<std::uint32_t>(std::max<std::uint64_t>(
        1, kRadialChunkTargetBytes / std::max<std::uint64_t>(bin_bytes, 1)));
}

CacheHeader make_header(const CacheKey& key, RecordFilter filter, int level, double sensor_z_mm) {
    CacheHeader h;
    h.record_format = record_format_of(key.layout);
    h.record_bytes = record_bytes_of(key.layout);
    h.filter = filter;
    h.codec_level = level;
    h.key = key;
    h.key_hash = cache_key_hash(key);
    h.sensor_z_mm = sensor_z_mm;
    if (key.layout == camera::SamplePlan::radial) h.bins_per_chunk = radial_bins_per_chunk(key);
    const std::vector<ChunkEntry> chunks = plan_chunks(h);
    h.chunk_count = chunks.size();
    h.record_count = 0;
    for (const ChunkEntry& c : chunks) h.record_count += c.raw_bytes / h.record_bytes;
    h.index_offset = kHeaderBytes;
    h.index_bytes = h.chunk_count * kIndexEntryBytes;
    return h;
}

std::uint32_t tile_count(const CacheHeader& h) {
    const std::uint32_t t = std::max<std::uint32_t>(h.tile_size, 1);
    return ((h.key.width + t - 1) / t) * ((h.key.height + t - 1) / t);
}

TileRect tile_rect(const CacheHeader& h, std::uint32_t tile) {
    const std::uint32_t t = std::max<std::uint32_t>(h.tile_size, 1);
    const std::uint32_t tiles_x = (h.key.width + t - 1) / t;
    TileRect r;
    r.x0 = static_cast<int>((tile % tiles_x) * t);
    r.y0 = static_cast<int>((tile / tiles_x) * t);
    r.x1 = std::min(static_cast<int>(h.key.width), r.x0 + static_cast<int>(t));
    r.y1 = std::min(static_cast<int>(h.key.height), r.y0 + static_cast<int>(t));
    return r;
}

std::uint32_t chunk_pixels(const CacheHeader& h, const ChunkEntry& chunk) {
    const TileRect r = tile_rect(h, chunk.first);
    return static_cast<std::uint32_t>((r.x1 - r.x0) * (r.y1 - r.y0));
}

void encode_frame_table(const std::vector<PixelFrame>& frames, std::uint8_t* out) {
    for (const PixelFrame& f : frames) {
        put_u32(out, f.offset);
        put_u32(out + 4, f.bytes);
        put_u64(out + 8, f.checksum);
        out += kFrameEntryBytes;
    }
}

std::vector<PixelFrame> decode_frame_table(std::span<const std::uint8_t> bytes) {
    std::vector<PixelFrame> frames(bytes.size() / kFrameEntryBytes);
    const std::uint8_t* p = bytes.data();
    for (PixelFrame& f : frames) {
        f.offset = get_u32(p);
        f.bytes = get_u32(p + 4);
        f.checksum = get_u64(p + 8);
        p += kFrameEntryBytes;
    }
    return frames;
}

std::string frame_table_problem(const std::vector<PixelFrame>& frames, std::uint64_t chunk_bytes) {
    std::uint64_t at = std::uint64_t{kFrameEntryBytes} * frames.size();
    for (std::size_t p = 0; p < frames.size(); ++p) {
        if (frames[p].offset != at || frames[p].bytes == 0)
            return "pixel " + std::to_string(p) + "'s frame is not where it belongs";
        at += frames[p].bytes;
    }
    if (at != chunk_bytes) return "the frames do not end where the chunk does";
    return {};
}

namespace {

// The pixel layout's sample ranges: passes, long ones cut into pieces of max_chunk_samples.
std::vector<SampleRange> chunk_sample_ranges(const CacheHeader& h) {
    std::vector<SampleRange> ranges;
    const std::uint32_t piece = std::max<std::uint32_t>(h.max_chunk_samples, 1);
    for (const SampleRange& pass : sample_passes(h.key.spp, h.first_pass_samples, h.pass_growth))
        for (std::uint32_t b = pass.begin; b < pass.end; b += std::min(piece, pass.end - b))
            ranges.push_back({b, std::min(pass.end, b + piece)});
    return ranges;
}

}  // namespace

std::uint64_t planned_chunk_count(const CacheHeader& h) {
    switch (h.key.layout) {
        case camera::SamplePlan::pixel:
            return std::uint64_t{tile_count(h)} * chunk_sample_ranges(h).size();
        case camera::SamplePlan::radial: {
            const std::uint64_t per = std::max<std::uint32_t>(h.bins_per_chunk, 1);
            return (h.key.radial_bin_count + per - 1) / per;
        }
    }
    return 0;
}

std::vector<ChunkEntry> plan_chunks(const CacheHeader& h) {
    std::vector<ChunkEntry> chunks;
    switch (h.key.layout) {
        case camera::SamplePlan::pixel: {
            const std::vector<SampleRange> ranges = chunk_sample_ranges(h);
            const std::uint32_t tiles = tile_count(h);
            for (std::uint32_t tile = 0; tile < tiles; ++tile) {
                const TileRect r = tile_rect(h, tile);
                const std::uint64_t pixels =
                    static_cast<std::uint64_t>(r.x1 - r.x0) * (r.y1 - r.y0);
                for (const SampleRange& s : ranges) {
                    ChunkEntry c;
                    c.first = tile;
                    c.last = tile + 1;
                    c.sample_begin = s.begin;
                    c.sample_end = s.end;
                    c.raw_bytes = pixels * (s.end - s.begin) * record_bytes_of(h.key.layout);
                    chunks.push_back(c);
                }
            }
            break;
        }
        case camera::SamplePlan::radial: {
            const std::uint32_t per = std::max<std::uint32_t>(h.bins_per_chunk, 1);
            for (std::uint32_t b = 0; b < h.key.radial_bin_count;
                 b += std::min(per, h.key.radial_bin_count - b)) {
                ChunkEntry c;
                c.first = b;
                c.last = std::min(h.key.radial_bin_count, b + per);
                c.sample_begin = 0;
                c.sample_end = h.key.radial_bundle_size;
                c.raw_bytes = std::uint64_t{c.last - c.first} * h.key.radial_bundle_size *
                              record_bytes_of(h.key.layout);
                chunks.push_back(c);
            }
            break;
        }
    }
    return chunks;
}

std::vector<std::uint8_t> encode_header(const CacheHeader& h) {
    std::vector<std::uint8_t> out(kHeaderBytes, 0);
    std::uint8_t* p = out.data();
    std::memcpy(p + at::magic, kCacheMagic, sizeof kCacheMagic);
    put_u32(p + at::format_version, h.format_version);
    put_u32(p + at::header_bytes, kHeaderBytes);
    put_u32(p + at::layout, static_cast<std::uint32_t>(h.key.layout));
    put_u32(p + at::record_format, static_cast<std::uint32_t>(h.record_format));
    put_u32(p + at::record_bytes, h.record_bytes);
    put_u32(p + at::filter, static_cast<std::uint32_t>(h.filter));
    put_u32(p + at::codec, static_cast<std::uint32_t>(h.codec));
    put_u32(p + at::codec_level, static_cast<std::uint32_t>(h.codec_level));
    put_u64(p + at::key_hash, h.key_hash);
    put_u64(p + at::lens_content_hash, h.key.lens_content_hash);
    std::memcpy(p + at::lens_name, h.key.lens_name.data(),
                std::min(h.key.lens_name.size(), kLensNameBytes - 1));
    put_f64(p + at::sensor_width_mm, h.key.sensor_width_mm);
    put_f64(p + at::sensor_height_mm, h.key.sensor_height_mm);
    put_u32(p + at::width, h.key.width);
    put_u32(p + at::height, h.key.height);
    put_f64(p + at::focus_m, h.key.focus_m);
    put_f64(p + at::diaphragm_mm, h.key.diaphragm_mm);
    put_u32(p + at::spp, h.key.spp);
    put_u64(p + at::seed, h.key.seed);
    put_f64(p + at::radial_bin_width_mm, h.key.radial_bin_width_mm);
    put_u32(p + at::radial_bin_count, h.key.radial_bin_count);
    put_u32(p + at::radial_bundle_size, h.key.radial_bundle_size);
    put_u32(p + at::tile_size, h.tile_size);
    put_u32(p + at::first_pass_samples, h.first_pass_samples);
    put_u32(p + at::pass_growth, h.pass_growth);
    put_u32(p + at::max_chunk_samples, h.max_chunk_samples);
    put_u32(p + at::bins_per_chunk, h.bins_per_chunk);
    put_f64(p + at::sensor_z_mm, h.sensor_z_mm);
    put_u64(p + at::record_count, h.record_count);
    put_u64(p + at::chunk_count, h.chunk_count);
    put_u64(p + at::index_offset, h.index_offset);
    put_u64(p + at::index_bytes, h.index_bytes);
    put_u64(p + at::index_checksum, h.index_checksum);
    put_u64(p + at::file_bytes, h.file_bytes);
    put_u32(p + at::stop_kind, h.key.stop_kind);
    put_u32(p + at::stop_blades, h.key.stop_blades);
    put_f64(p + at::stop_rotation_deg, h.key.stop_rotation_deg);
    put_f64(p + at::stop_roundness, h.key.stop_roundness);
    put_u64(p + at::stop_mask_hash, h.key.stop_mask_hash);
    put_u32(p + at::spectral, h.key.spectral);
    put_u32(p + at::glass_catalogue_version, h.key.glass_catalogue_version);
    put_u64(p + at::header_checksum, XXH64(p, at::header_checksum, 0));
    return out;
}

CacheHeader decode_header(std::span<const std::uint8_t, kHeaderBytes> bytes) {
    const std::uint8_t* p = bytes.data();
    CacheHeader h;
    h.format_version = get_u32(p + at::format_version);
    h.key.layout = static_cast<camera::SamplePlan>(get_u32(p + at::layout));
    h.record_format = static_cast<RecordFormat>(get_u32(p + at::record_format));
    h.record_bytes = get_u32(p + at::record_bytes);
    h.filter = static_cast<RecordFilter>(get_u32(p + at::filter));
    h.codec = static_cast<ChunkCodec>(get_u32(p + at::codec));
    h.codec_level = static_cast<std::int32_t>(get_u32(p + at::codec_level));
    h.key_hash = get_u64(p + at::key_hash);
    h.key.lens_content_hash = get_u64(p + at::lens_content_hash);
    const char* name = reinterpret_cast<const char*>(p + at::lens_name);
    h.key.lens_name.assign(name, strnlen(name, kLensNameBytes));
    h.key.sensor_width_mm = get_f64(p + at::sensor_width_mm);
    h.key.sensor_height_mm = get_f64(p + at::sensor_height_mm);
    h.key.width = get_u32(p + at::width);
    h.key.height = get_u32(p + at::height);
    h.key.focus_m = get_f64(p + at::focus_m);
    h.key.diaphragm_mm = get_f64(p + at::diaphragm_mm);
    h.key.spp = get_u32(p + at::spp);
    h.key.seed = get_u64(p + at::seed);
    h.key.radial_bin_width_mm = get_f64(p + at::radial_bin_width_mm);
    h.key.radial_bin_count = get_u32(p + at::radial_bin_count);
    h.key.radial_bundle_size = get_u32(p + at::radial_bundle_size);
    h.tile_size = get_u32(p + at::tile_size);
    h.first_pass_samples = get_u32(p + at::first_pass_samples);
    h.pass_growth = get_u32(p + at::pass_growth);
    h.max_chunk_samples = get_u32(p + at::max_chunk_samples);
    h.bins_per_chunk = get_u32(p + at::bins_per_chunk);
    h.sensor_z_mm = get_f64(p + at::sensor_z_mm);
    h.record_count = get_u64(p + at::record_count);
    h.chunk_count = get_u64(p + at::chunk_count);
    h.index_offset = get_u64(p + at::index_offset);
    h.index_bytes = get_u64(p + at::index_bytes);
    h.index_checksum = get_u64(p + at::index_checksum);
    h.file_bytes = get_u64(p + at::file_bytes);
    h.key.stop_kind = get_u32(p + at::stop_kind);
    h.key.stop_blades = get_u32(p + at::stop_blades);
    h.key.stop_rotation_deg = get_f64(p + at::stop_rotation_deg);
    h.key.stop_roundness = get_f64(p + at::stop_roundness);
    h.key.stop_mask_hash = get_u64(p + at::stop_mask_hash);
    h.key.spectral = get_u32(p + at::spectral);
    h.key.glass_catalogue_version = get_u32(p + at::glass_catalogue_version);
    return h;
}

std::uint64_t stored_header_checksum(std::span<const std::uint8_t, kHeaderBytes> bytes) {
    return get_u64(bytes.data() + at::header_checksum);
}

std::uint64_t computed_header_checksum(std::span<const std::uint8_t, kHeaderBytes> bytes) {
    return XXH64(bytes.data(), at::header_checksum, 0);
}

std::vector<std::uint8_t> encode_index(const std::vector<ChunkEntry>& chunks) {
    std::vector<std::uint8_t> out(chunks.size() * kIndexEntryBytes, 0);
    for (size_t i = 0; i < chunks.size(); ++i) {
        std::uint8_t* p = out.data() + i * kIndexEntryBytes;
        const ChunkEntry& c = chunks[i];
        put_u64(p + 0, c.offset);
        put_u64(p + 8, c.compressed_bytes);
        put_u64(p + 16, c.raw_bytes);
        put_u32(p + 24, c.first);
        put_u32(p + 28, c.last);
        put_u32(p + 32, c.sample_begin);
        put_u32(p + 36, c.sample_end);
        put_u64(p + 40, c.checksum);
    }
    return out;
}

std::vector<ChunkEntry> decode_index(std::span<const std::uint8_t> bytes) {
    std::vector<ChunkEntry> chunks(bytes.size() / kIndexEntryBytes);
    for (size_t i = 0; i < chunks.size(); ++i) {
        const std::uint8_t* p = bytes.data() + i * kIndexEntryBytes;
        ChunkEntry& c = chunks[i];
        c.offset = get_u64(p + 0);
        c.compressed_bytes = get_u64(p + 8);
        c.raw_bytes = get_u64(p + 16);
        c.first = get_u32(p + 24);
        c.last = get_u32(p + 28);
        c.sample_begin = get_u32(p + 32);
        c.sample_end = get_u32(p + 36);
        c.checksum = get_u64(p + 40);
    }
    return chunks;
}

std::uint64_t checksum(std::span<const std::uint8_t> bytes) {
    return XXH64(bytes.data(), bytes.size(), 0);
}

// Both directions go through a 32 x 16 byte tile: the 32 planes are a power-of-two stride
// apart in typical chunks, and touching them one byte at a time thrashes the cache (the tile's
// speed-up is in docs/BENCHMARKS.md, the read path).
namespace {
constexpr std::size_t kTile = 16;
}

void shuffle_records(const std::uint8_t* records, std::size_t count, std::uint8_t* planes) {
    alignas(64) std::uint8_t tile[kRecordBytes][kTile];
    std::size_t i0 = 0;
    for (; i0 + kTile <= count; i0 += kTile) {
        const std::uint8_t* in = records + i0 * kRecordBytes;
        for (std::size_t r = 0; r < kTile; ++r)
            for (std::size_t k = 0; k < kRecordBytes; ++k) tile[k][r] = in[r * kRecordBytes + k];
        for (std::size_t k = 0; k < kRecordBytes; ++k)
            std::memcpy(planes + k * count + i0, tile[k], kTile);
    }
    for (std::size_t i = i0; i < count; ++i)
        for (std::size_t k = 0; k < kRecordBytes; ++k)
            planes[k * count + i] = records[i * kRecordBytes + k];
}

#if defined(__SSE2__)
namespace {
// Bytes [0, 16) of records 0..15 from 16 planes (rows[k] + 0..15 = byte k of those records): a
// 16 x 16 byte transpose in four rounds of unpacks (8, 16, 32, 64 bits), then one store per
// record. With the other 16 planes into bytes [16, 32) it unshuffles 16 records at ~4x the
// tile loop's rate.
void transpose_16x16(const std::uint8_t* plane0, std::size_t plane_stride, std::uint8_t* out) {
    __m128i a[16], b[16], c[16], d[16];
    for (int k = 0; k < 16; ++k)
        a[k] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(plane0 + k * plane_stride));
    // b[j], b[8 + j]: 16-bit lane r = bytes 2j, 2j + 1 of record r, 8 + r
    for (int j = 0; j < 8; ++j) {
        b[j] = _mm_unpacklo_epi8(a[2 * j], a[2 * j + 1]);
        b[8 + j] = _mm_unpackhi_epi8(a[2 * j], a[2 * j + 1]);
    }
    // c[8h + 4q + m]: 32-bit lane r = bytes 4m .. 4m + 3 of record 8h + 4q + r
    for (int h = 0; h < 2; ++h)
        for (int m = 0; m < 4; ++m) {
            c[8 * h + m] = _mm_unpacklo_epi16(b[8 * h + 2 * m], b[8 * h + 2 * m + 1]);
            c[8 * h + 4 + m] = _mm_unpackhi_epi16(b[8 * h + 2 * m], b[8 * h + 2 * m + 1]);
        }
    for (int g = 0; g < 16; g += 4) {
        // 64-bit lane r: d[g] bytes 0..7 of record g + r, d[g + 1] of record g + 2 + r,
        // d[g + 2] bytes 8..15 of record g + r, d[g + 3] of record g + 2 + r
        d[g] = _mm_unpacklo_epi32(c[g], c[g + 1]);
        d[g + 1] = _mm_unpackhi_epi32(c[g], c[g + 1]);
        d[g + 2] = _mm_unpacklo_epi32(c[g + 2], c[g + 3]);
        d[g + 3] = _mm_unpackhi_epi32(c[g + 2], c[g + 3]);
        auto* o = reinterpret_cast<__m128i*>(out);
        constexpr std::size_t step = kRecordBytes / sizeof(__m128i);  // 2 vectors per record
        _mm_storeu_si128(o + (g + 0) * step, _mm_unpacklo_epi64(d[g], d[g + 2]));
        _mm_storeu_si128(o + (g + 1) * step, _mm_unpackhi_epi64(d[g], d[g + 2]));
        _mm_storeu_si128(o + (g + 2) * step, _mm_unpacklo_epi64(d[g + 1], d[g + 3]));
        _mm_storeu_si128(o + (g + 3) * step, _mm_unpackhi_epi64(d[g + 1], d[g + 3]));
    }
}
}  // namespace
#endif

void unshuffle_records(const std::uint8_t* planes, std::size_t count, std::uint8_t* records) {
    std::size_t i0 = 0;
#if defined(__SSE2__)
    for (; i0 + 16 <= count; i0 += 16) {
        transpose_16x16(planes + i0, count, records + i0 * kRecordBytes);
        transpose_16x16(planes + 16 * count + i0, count, records + i0 * kRecordBytes + 16);
    }
#else
    alignas(64) std::uint8_t tile[kRecordBytes][kTile];
    for (; i0 + kTile <= count; i0 += kTile) {
        for (std::size_t k = 0; k < kRecordBytes; ++k)
            std::memcpy(tile[k], planes + k * count + i0, kTile);
        std::uint8_t* out = records + i0 * kRecordBytes;
        for (std::size_t r = 0; r < kTile; ++r)
            for (std::size_t k = 0; k < kRecordBytes; ++k) out[r * kRecordBytes + k] = tile[k][r];
    }
#endif
    for (std::size_t i = i0; i < count; ++i)
        for (std::size_t k = 0; k < kRecordBytes; ++k)
            records[i * kRecordBytes + k] = planes[k * count + i];
}

// Records of any size (radial: 40 bytes), through a tile of 16 records as above; 32-byte
// records take the functions above.
void shuffle_records(const std::uint8_t* records, std::size_t count, std::size_t record_bytes,
                     std::uint8_t* planes) {
    if (record_bytes == kRecordBytes) return shuffle_records(records, count, planes);
    std::vector<std::uint8_t> tile(record_bytes * kTile);
    std::size_t i0 = 0;
    for (; i0 + kTile <= count; i0 += kTile) {
        const std::uint8_t* in = records + i0 * record_bytes;
        for (std::size_t r = 0; r < kTile; ++r)
            for (std::size_t k = 0; k < record_bytes; ++k)
                tile[k * kTile + r] = in[r * record_bytes + k];
        for (std::size_t k = 0; k < record_bytes; ++k)
            std::memcpy(planes + k * count + i0, tile.data() + k * kTile, kTile);
    }
    for (std::size_t i = i0; i < count; ++i)
        for (std::size_t k = 0; k < record_bytes; ++k)
            planes[k * count + i] = records[i * record_bytes + k];
}

void unshuffle_records(const std::uint8_t* planes, std::size_t count, std::size_t record_bytes,
                       std::uint8_t* records) {
    if (record_bytes == kRecordBytes) return unshuffle_records(planes, count, records);
    std::vector<std::uint8_t> tile(record_bytes * kTile);
    std::size_t i0 = 0;
    for (; i0 + kTile <= count; i0 += kTile) {
        for (std::size_t k = 0; k < record_bytes; ++k)
            std::memcpy(tile.data() + k * kTile, planes + k * count + i0, kTile);
        std::uint8_t* out = records + i0 * record_bytes;
        for (std::size_t r = 0; r < kTile; ++r)
            for (std::size_t k = 0; k < record_bytes; ++k)
                out[r * record_bytes + k] = tile[k * kTile + r];
    }
    for (std::size_t i = i0; i < count; ++i)
        for (std::size_t k = 0; k < record_bytes; ++k)
            records[i * record_bytes + k] = planes[k * count + i];
}

}  // namespace lensbake::cache
