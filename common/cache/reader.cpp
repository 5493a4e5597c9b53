#include "common/cache/reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <span>

#include <fmt/format.h>
#include <zstd.h>

#include "common/cache/record_check.h"
#include "common/config/input_file.h"

namespace lensbake::cache {

namespace {

// Reads up to `size` bytes at `offset`; returns how many were read (< size only at end of file),
// or -1 on an I/O error.
std::int64_t read_at(int fd, std::uint8_t* data, std::size_t size, std::uint64_t offset) {
    std::size_t got = 0;
    while (got < size) {
        const ssize_t n = ::pread(fd, data + got, size - got, static_cast<off_t>(offset + got));
        if (n < 0) {
            if (errno == EINTR) continue;
            return -1;
        }
        if (n == 0) break;
        got += static_cast<std::size_t>(n);
    }
    return static_cast<std::int64_t>(got);
}

// A byte buffer that grows and is never cleared: what pread and zstd write into needs no zeros.
struct ScratchBytes {
    std::unique_ptr<std::uint8_t[]> data;
    std::size_t capacity = 0;
    std::uint8_t* get(std::size_t size) {
        if (size > capacity) {
            data.reset(new std::uint8_t[size]);  // uninitialised
            capacity = size;
        }
        return data.get();
    }
};

struct DCtxDeleter {
    void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};

// Limits on header fields that no real cache comes near; they keep a hostile header (with a
// valid checksum) from making the reader plan billions of chunks.
constexpr std::uint32_t kMaxResolution = 1u << 16;
constexpr std::uint32_t kMaxSpp = 1u << 24;
constexpr std::uint32_t kMaxBins = 1u << 26;
constexpr std::uint32_t kMaxBundle = 1u << 20;

bool finite_positive(double v) {
    return std::isfinite(v) && v > 0.0;
}

// Bytes [begin, end) of the header are all 0 (reserved fields).
bool reserved_zero(std::span<const std::uint8_t, kHeaderBytes> head, std::size_t begin,
                   std::size_t end) {
    return std::all_of(head.begin() + static_cast<std::ptrdiff_t>(begin),
                       head.begin() + static_cast<std::ptrdiff_t>(end),
                       [](std::uint8_t b) { return b == 0; });
}

// What decode_header does not keep: the header's own size, the reserved fields (0), and the
// lens name's padding (NULs after the name).
std::string check_header_bytes(std::span<const std::uint8_t, kHeaderBytes> head) {
    const std::uint32_t header_bytes = static_cast<std::uint32_t>(head[12]) | (head[13] << 8) |
                                       (head[14] << 16) |
                                       (static_cast<std::uint32_t>(head[15]) << 24);
    if (header_bytes != kHeaderBytes)
        return fmt::format("header_bytes {}, the format's header has {}", header_bytes,
                           kHeaderBytes);
    if (!reserved_zero(head, 164, 168) || !reserved_zero(head, 212, 216) ||
        !reserved_zero(head, 312, 504))
        return "reserved fields are not 0";
    const std::size_t name_begin = 56, name_end = name_begin + kLensNameBytes;
    std::size_t nul = name_begin;
    while (nul < name_end && head[nul] != 0) ++nul;
    if (nul == name_end || !reserved_zero(head, nul, name_end))
        return "the lens name is not NUL-padded";
    return {};
}

std::string check_header_fields(const CacheHeader& h) {
    const CacheKey& k = h.key;
    // pixel caches hold ray32 records, radial caches ray40 (with the stop crossing)
    if (h.record_format != record_format_of(k.layout) ||
        h.record_bytes != record_bytes_of(k.layout))
        return fmt::format("record format {} of {} bytes (the {} layout's is format {}, {} bytes)",
                           static_cast<std::uint32_t>(h.record_format), h.record_bytes,
                           camera::to_string(k.layout),
                           static_cast<std::uint32_t>(record_format_of(k.layout)),
                           record_bytes_of(k.layout));
    if (h.filter != RecordFilter::none && h.filter != RecordFilter::shuffle32)
        return fmt::format("unknown record filter {}", static_cast<std::uint32_t>(h.filter));
    if (h.codec != ChunkCodec::zstd)
        return fmt::format("unknown codec {}", static_cast<std::uint32_t>(h.codec));
    if (h.codec_level < ZSTD_minCLevel() || h.codec_level > ZSTD_maxCLevel())
        return fmt::format("zstd level {} out of range", h.codec_level);
    if (!finite_positive(k.sensor_width_mm) || !finite_positive(k.sensor_height_mm) ||
        !finite_positive(k.focus_m) || k.spp == 0 || k.spp > kMaxSpp)
        return "sensor, focus or sample count out of range";
    if (!std::isfinite(k.diaphragm_mm) || k.diaphragm_mm < 0.0 || !std::isfinite(h.sensor_z_mm) ||
        !std::isfinite(k.stop_rotation_deg) || !std::isfinite(k.stop_roundness) ||
        !std::isfinite(k.radial_bin_width_mm))
        return "a length or angle is not a finite number";
    switch (k.layout) {
        case camera::SamplePlan::pixel:
            if (k.width == 0 || k.height == 0 || k.width > kMaxResolution ||
                k.height > kMaxResolution || h.tile_size == 0 || h.tile_size > 4096 ||
                h.max_chunk_samples == 0 || h.first_pass_samples == 0 || h.pass_growth < 2)
                return "pixel layout fields out of range";
            break;
        case camera::SamplePlan::radial:
            if (!finite_positive(k.radial_bin_width_mm) || k.radial_bin_count == 0 ||
                k.radial_bin_count > kMaxBins || k.radial_bundle_size == 0 ||
                k.radial_bundle_size > kMaxBundle || h.bins_per_chunk == 0)
                return "radial layout fields out of range";
            break;
        default:
            return fmt::format("unknown layout {}", static_cast<std::uint32_t>(k.layout));
    }
    if (h.key_hash != cache_key_hash(k)) return "the key hash does not match the key fields";
    // The chunking is not in the key: it must be the one this format version gives the key
    // (make_header's), and the record count what the key says.
    const CacheHeader defaults;
    const bool radial = k.layout == camera::SamplePlan::radial;
    if (h.tile_size != defaults.tile_size || h.first_pass_samples != defaults.first_pass_samples ||
        h.pass_growth != defaults.pass_growth ||
        h.max_chunk_samples != defaults.max_chunk_samples ||
        h.bins_per_chunk != (radial ? radial_bins_per_chunk(k) : 0))
        return "the chunking (tile_size, first_pass_samples, pass_growth, max_chunk_samples, "
               "bins_per_chunk) is not this format version's";
    const std::uint64_t records = radial ? std::uint64_t{k.radial_bin_count} * k.radial_bundle_size
                                         : std::uint64_t{k.width} * k.height * k.spp;
    if (h.record_count != records)
        return fmt::format("{} records, the key has {}", h.record_count, records);
    if (h.index_offset != kHeaderBytes || h.index_bytes != h.chunk_count * kIndexEntryBytes)
        return "the index is not where the header says";
    if (h.chunk_count != planned_chunk_count(h))
        return fmt::format("{} chunks, the layout has {}", h.chunk_count, planned_chunk_count(h));
    if (h.file_bytes < h.index_offset + h.index_bytes) return "the file is shorter than its index";
    return {};
}

}  // namespace

CacheReader::~CacheReader() {
    if (fd_ >= 0) ::close(fd_);
}

tl::expected<std::unique_ptr<CacheReader>, std::string> CacheReader::open(const std::string& path) {
    const auto error = [&](std::string message) {
        return tl::unexpected(fmt::format("{}: {}", path, message));
    };
    std::unique_ptr<CacheReader> r(new CacheReader);
    r->path_ = path;
    // a FIFO or a device is refused before a byte is read (it could block, or never end)
    auto fd = config::open_regular_file(path, "lens cache");
    if (!fd) return tl::unexpected(fd.error());
    r->fd_ = *fd;
    struct stat st {};
    if (::fstat(r->fd_, &st) != 0)
        return error(fmt::format("cannot stat: {}", std::strerror(errno)));
    const std::uint64_t size = static_cast<std::uint64_t>(st.st_size);
    if (size == 0) return error("empty file (0 bytes): not a lens cache");

    // magic, version, header
    std::array<std::uint8_t, kHeaderBytes> head{};
    const std::int64_t got = read_at(r->fd_, head.data(), head.size(), 0);
    if (got < 0) return error(fmt::format("read failed: {}", std::strerror(errno)));
    const std::size_t have = static_cast<std::size_t>(got);
    if (std::memcmp(head.data(), kCacheMagic, std::min(have, sizeof kCacheMagic)) != 0)
        return error("not a lens cache (it does not start with the LBCACHE magic)");
    const auto truncated_header = [&] {
        return error(fmt::format("truncated: the file ends inside the header ({} of {} bytes)",
                                 have, kHeaderBytes));
    };
    if (have < 12) return truncated_header();
    const std::uint32_t version = static_cast<std::uint32_t>(head[8]) | (head[9] << 8) |
                                  (head[10] << 16) | (static_cast<std::uint32_t>(head[11]) << 24);
    if (version != kCacheFormatVersion)
        return error(
            fmt::format("format version {}, this build reads version {}: bake the cache "
                        "again",
                        version, kCacheFormatVersion));
    if (have < kHeaderBytes) return truncated_header();
    const std::span<const std::uint8_t, kHeaderBytes> head_span(head);
    if (stored_header_checksum(head_span) != computed_header_checksum(head_span))
        return error("header checksum mismatch: the header is corrupt");
    if (const std::string why = check_header_bytes(head_span); !why.empty())
        return error(fmt::format("inconsistent header: {}", why));
    r->header_ = decode_header(head_span);
    const CacheHeader& h = r->header_;
    if (const std::string why = check_header_fields(h); !why.empty())
        return error(fmt::format("inconsistent header: {}", why));

    // size
    if (size < h.file_bytes)
        return error(
            fmt::format("truncated: {} of {} bytes (an interrupted copy?)", size, h.file_bytes));
    if (size > h.file_bytes)
        return error(
            fmt::format("{} bytes after the end of the cache ({} bytes): not one whole "
                        "cache file",
                        size - h.file_bytes, h.file_bytes));

    // index
    std::vector<std::uint8_t> index(h.index_bytes);
    if (read_at(r->fd_, index.data(), index.size(), h.index_offset) !=
        static_cast<std::int64_t>(index.size()))
        return error("cannot read the chunk index");
    if (checksum(index) != h.index_checksum)
        return error("chunk index checksum mismatch: the index is corrupt");
    r->chunks_ = decode_index(index);
    const std::vector<ChunkEntry> plan = plan_chunks(h);
    std::uint64_t offset = h.index_offset + h.index_bytes;
    for (std::size_t i = 0; i < plan.size(); ++i) {
        const ChunkEntry& c = r->chunks_[i];
        const ChunkEntry& p = plan[i];
        if (c.first != p.first || c.last != p.last || c.sample_begin != p.sample_begin ||
            c.sample_end != p.sample_end || c.raw_bytes != p.raw_bytes)
            return error(
                fmt::format("inconsistent chunk index: chunk {} does not hold what the "
                            "layout puts there",
                            i));
        const std::uint64_t least =
            h.key.layout == camera::SamplePlan::pixel
                ? std::uint64_t{kFrameEntryBytes + 1} * chunk_pixels(h, c)  // table + frames
                : 1;
        if (c.offset != offset || c.compressed_bytes < least)
            return error(
                fmt::format("inconsistent chunk index: chunk {} is not where it belongs", i));
        offset += c.compressed_bytes;
    }
    if (offset != h.file_bytes)
        return error("inconsistent chunk index: the chunks do not end where the file does");
    return r;
}

std::string CacheReader::describe_chunk(std::size_t i) const {
    const ChunkEntry& c = chunks_[i];
    switch (header_.key.layout) {
        case camera::SamplePlan::pixel:
            return fmt::format("chunk {} (tile {}, samples {}-{})", i, c.first, c.sample_begin,
                               c.sample_end);
        case camera::SamplePlan::radial:
            return fmt::format("chunk {} (bins {}-{})", i, c.first, c.last);
    }
    return fmt::format("chunk {}", i);
}

std::string CacheReader::corrupt(std::size_t i) const {
    return fmt::format("{}: {}: checksum mismatch: the chunk is corrupt", path_, describe_chunk(i));
}

tl::expected<void, std::string> CacheReader::read_bytes(std::size_t i, std::uint8_t* bytes,
                                                        std::size_t size, std::uint64_t at) const {
    const std::int64_t got = read_at(fd_, bytes, size, chunks_[i].offset + at);
    if (got != static_cast<std::int64_t>(size))
        return tl::unexpected(fmt::format(
            "{}: {}: read failed{}", path_, describe_chunk(i),
            got < 0 ? fmt::format(": {}", std::strerror(errno)) : std::string(" (file shrank?)")));
    return {};
}

tl::expected<std::vector<PixelFrame>, std::string> CacheReader::checked_table(
    std::size_t i, std::span<const std::uint8_t> table) const {
    const ChunkEntry& c = chunks_[i];
    if (checksum(table) != c.checksum) return tl::unexpected(corrupt(i));
    std::vector<PixelFrame> frames = decode_frame_table(table);
    if (const std::string why = frame_table_problem(frames, c.compressed_bytes); !why.empty())
        return tl::unexpected(
            fmt::format("{}: {}: inconsistent frame table: {}", path_, describe_chunk(i), why));
    return frames;
}

tl::expected<const std::uint8_t*, std::string> CacheReader::read_compressed(
    std::size_t i, std::vector<PixelFrame>* frames) const {
    thread_local ScratchBytes scratch;
    const ChunkEntry& c = chunks_[i];
    std::uint8_t* bytes = scratch.get(c.compressed_bytes);
    if (auto ok = read_bytes(i, bytes, c.compressed_bytes, 0); !ok)
        return tl::unexpected(ok.error());
    if (header_.key.layout != camera::SamplePlan::pixel) {
        if (checksum(std::span<const std::uint8_t>(bytes, c.compressed_bytes)) != c.checksum)
            return tl::unexpected(corrupt(i));
        return bytes;
    }
    // the table (the index's checksum), then every frame (the table's checksums)
    const std::size_t table = std::size_t{kFrameEntryBytes} * chunk_pixels(header_, c);
    auto checked = checked_table(i, std::span<const std::uint8_t>(bytes, table));
    if (!checked) return tl::unexpected(checked.error());
    for (const PixelFrame& f : *checked)
        if (checksum(std::span<const std::uint8_t>(bytes + f.offset, f.bytes)) != f.checksum)
            return tl::unexpected(corrupt(i));
    if (frames) *frames = std::move(*checked);
    return bytes;
}

tl::expected<void, std::string> CacheReader::verify_chunk(std::size_t i) const {
    if (auto bytes = read_compressed(i, nullptr); !bytes) return tl::unexpected(bytes.error());
    return {};
}

tl::expected<void, std::string> CacheReader::decode_frame(std::size_t i, const std::uint8_t* frame,
                                                          std::size_t frame_bytes,
                                                          std::size_t count, std::size_t first,
                                                          void* out) const {
    thread_local ScratchBytes planes;
    thread_local std::unique_ptr<ZSTD_DCtx, DCtxDeleter> dctx{ZSTD_createDCtx()};
    const std::size_t raw_bytes = count * header_.record_bytes;
    const auto bad = [&](std::string why) {
        return tl::unexpected(
            fmt::format("{}: {}: does not decompress: {}", path_, describe_chunk(i), why));
    };
    const unsigned long long content = ZSTD_getFrameContentSize(frame, frame_bytes);
    if (content != raw_bytes)
        return bad(fmt::format("the frame holds {} bytes, the index says {}", content, raw_bytes));
    auto* records = reinterpret_cast<std::uint8_t*>(out);
    std::uint8_t* target =
        header_.filter == RecordFilter::shuffle32 ? planes.get(raw_bytes) : records;
    const std::size_t n = ZSTD_decompressDCtx(dctx.get(), target, raw_bytes, frame, frame_bytes);
    if (ZSTD_isError(n)) return bad(ZSTD_getErrorName(n));
    if (n != raw_bytes) return bad(fmt::format("{} bytes, expected {}", n, raw_bytes));
    if (header_.filter == RecordFilter::shuffle32)
        unshuffle_records(target, count, header_.record_bytes, records);
    // the checksum says these are the bytes written, not that a correct build wrote them
    if (auto checked = check_records(header_, records, count, first); !checked)
        return tl::unexpected(fmt::format("{}: {}: {}: not a ray a bake writes", path_,
                                          describe_chunk(i), checked.error()));
    return {};
}

tl::expected<void, std::string> CacheReader::read_chunk(std::size_t i, void* out) const {
    std::vector<PixelFrame> frames;
    const auto bytes = read_compressed(i, &frames);
    if (!bytes) return tl::unexpected(bytes.error());
    const ChunkEntry& c = chunks_[i];
    const std::size_t count = c.raw_bytes / header_.record_bytes;
    if (header_.key.layout != camera::SamplePlan::pixel)
        return decode_frame(i, *bytes, c.compressed_bytes, count, 0, out);
    const std::size_t per_pixel = count / frames.size();
    for (std::size_t p = 0; p < frames.size(); ++p)
        if (auto ok = decode_frame(
                i, *bytes + frames[p].offset, frames[p].bytes, per_pixel, p * per_pixel,
                static_cast<std::uint8_t*>(out) + p * per_pixel * header_.record_bytes);
            !ok)
            return ok;
    return {};
}

tl::expected<std::vector<PixelFrame>, std::string> CacheReader::read_frame_table(
    std::size_t i) const {
    thread_local ScratchBytes scratch;
    const std::size_t table = std::size_t{kFrameEntryBytes} * chunk_pixels(header_, chunks_[i]);
    std::uint8_t* bytes = scratch.get(table);
    if (auto ok = read_bytes(i, bytes, table, 0); !ok) return tl::unexpected(ok.error());
    return checked_table(i, std::span<const std::uint8_t>(bytes, table));
}

tl::expected<void, std::string> CacheReader::read_pixel(std::size_t i,
                                                        const std::vector<PixelFrame>& frames,
                                                        std::size_t pixel, void* out) const {
    thread_local ScratchBytes scratch;
    const PixelFrame& f = frames[pixel];
    std::uint8_t* bytes = scratch.get(f.bytes);
    if (auto ok = read_bytes(i, bytes, f.bytes, f.offset); !ok) return ok;
    return decode_pixel(i, frames, pixel, bytes, out);
}

tl::expected<void, std::string> CacheReader::read_chunk_bytes(std::size_t i, std::uint64_t offset,
                                                              std::size_t size,
                                                              std::uint8_t* out) const {
    if (offset > chunks_[i].compressed_bytes || size > chunks_[i].compressed_bytes - offset)
        return tl::unexpected(fmt::format("{}: {}: bytes {}-{} are not in the chunk", path_,
                                          describe_chunk(i), offset, offset + size));
    return read_bytes(i, out, size, offset);
}

tl::expected<void, std::string> CacheReader::decode_pixel(std::size_t i,
                                                          const std::vector<PixelFrame>& frames,
                                                          std::size_t pixel,
                                                          const std::uint8_t* frame,
                                                          void* out) const {
    const PixelFrame& f = frames[pixel];
    if (checksum(std::span<const std::uint8_t>(frame, f.bytes)) != f.checksum)
        return tl::unexpected(corrupt(i));
    const ChunkEntry& c = chunks_[i];
    const std::size_t per_pixel = c.sample_end - c.sample_begin;
    return decode_frame(i, frame, f.bytes, per_pixel, pixel * per_pixel, out);
}

}  // namespace lensbake::cache
