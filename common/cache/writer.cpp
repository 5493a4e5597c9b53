#include "common/cache/writer.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include <fmt/format.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>
#include <zstd.h>

#include "common/cache/chunk_rays.h"

namespace lensbake::cache {

namespace {

struct CompressedChunk {
    std::size_t index = 0;
    std::vector<std::uint8_t> bytes;
    std::uint64_t checksum = 0;
    std::string error;
};

struct CCtxDeleter {
    void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};

// Per-thread scratch: the chunk's records (pixel or radial), the filtered bytes, a zstd context.
struct Scratch {
    std::vector<camera::CameraRay> rays;
    std::vector<camera::RadialEntry> entries;
    std::vector<std::uint8_t> filtered;
    std::unique_ptr<ZSTD_CCtx, CCtxDeleter> cctx{ZSTD_createCCtx()};
};

std::string errno_text() {
    return std::strerror(errno);
}

bool write_all(int fd, const std::uint8_t* data, std::size_t size, std::uint64_t offset) {
    while (size > 0) {
        const ssize_t n = ::pwrite(fd, data, size, static_cast<off_t>(offset));
        if (n < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        data += n;
        size -= static_cast<std::size_t>(n);
        offset += static_cast<std::uint64_t>(n);
    }
    return true;
}

// Temporary files of earlier bakes of `path` whose process is gone (killed bakes): removed, so
// that they do not pile up. A live process's file is left alone (another bake of the same key).
void remove_stale_temps(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path target(path);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    const std::string prefix = target.filename().string() + ".tmp-";
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind(prefix, 0) != 0) continue;
        const std::string digits = name.substr(prefix.size());
        if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
        const long pid = std::strtol(digits.c_str(), nullptr, 10);
        if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH))
            fs::remove(e.path(), ec);
    }
}

// Filters (shuffle) and compresses `count` records of `record_bytes` at `raw`, appending one
// zstd frame to `out`; returns its size.
tl::expected<std::size_t, std::string> compress_frame(Scratch& s, const CacheHeader& header,
                                                      const std::uint8_t* raw, std::size_t count,
                                                      int level, std::vector<std::uint8_t>& out) {
    const std::size_t raw_bytes = count * header.record_bytes;
    const std::uint8_t* input = raw;
    if (header.filter == RecordFilter::shuffle32) {
        s.filtered.resize(raw_bytes);
        shuffle_records(raw, count, header.record_bytes, s.filtered.data());
        input = s.filtered.data();
    }
    const std::size_t at = out.size();
    out.resize(at + ZSTD_compressBound(raw_bytes));
    const std::size_t n =
        ZSTD_compressCCtx(s.cctx.get(), out.data() + at, out.size() - at, input, raw_bytes, level);
    if (ZSTD_isError(n)) return tl::unexpected(fmt::format("zstd: {}", ZSTD_getErrorName(n)));
    out.resize(at + n);
    return n;
}

// A chunk's bytes and index checksum (format.h): the radial layout one frame; the pixel layout
// a frame table, then one frame per pixel.
tl::expected<void, std::string> compress_chunk(Scratch& s, const CacheHeader& header,
                                               const ChunkEntry& c, const std::uint8_t* raw,
                                               std::size_t count, int level, CompressedChunk& out) {
    out.bytes.clear();
    if (header.key.layout != camera::SamplePlan::pixel) {
        if (auto n = compress_frame(s, header, raw, count, level, out.bytes); !n)
            return tl::unexpected(n.error());
        out.checksum = checksum(out.bytes);
        return {};
    }
    const std::uint32_t pixels = chunk_pixels(header, c);
    const std::size_t per_pixel = count / pixels;  // the chunk's samples
    std::vector<PixelFrame> frames(pixels);
    const std::size_t table = std::size_t{kFrameEntryBytes} * pixels;
    out.bytes.resize(table);
    for (std::uint32_t p = 0; p < pixels; ++p) {
        const std::size_t at = out.bytes.size();
        auto n = compress_frame(s, header, raw + p * per_pixel * header.record_bytes, per_pixel,
                                level, out.bytes);
        if (!n) return tl::unexpected(n.error());
        if (out.bytes.size() > std::numeric_limits<std::uint32_t>::max())
            return tl::unexpected(std::string("a pixel chunk over 4 GiB"));
        frames[p].offset = static_cast<std::uint32_t>(at);
        frames[p].bytes = static_cast<std::uint32_t>(*n);
        frames[p].checksum = checksum(std::span<const std::uint8_t>(out.bytes.data() + at, *n));
    }
    encode_frame_table(frames, out.bytes.data());
    out.checksum = checksum(std::span<const std::uint8_t>(out.bytes.data(), table));
    return {};
}

}  // namespace

std::string temp_path_for(const std::string& path) {
    return fmt::format("{}.tmp-{}", path, static_cast<long>(::getpid()));
}

tl::expected<BakeResult, std::string> write_cache_file(CacheHeader header,
                                                       const ChunkProducer& produce,
                                                       const std::string& path,
                                                       const BakeOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    {
        // The rename at the end replaces whatever is at `path`: only ever a regular file (never
        // a device such as /dev/null, a directory or a socket).
        std::error_code ec;
        const auto status = std::filesystem::status(path, ec);
        if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
            return tl::unexpected(
                fmt::format("{}: exists and is not a regular file; not replacing it", path));
    }
    std::vector<ChunkEntry> chunks = plan_chunks(header);
    header.chunk_count = chunks.size();
    header.index_offset = kHeaderBytes;
    header.index_bytes = chunks.size() * kIndexEntryBytes;
    header.codec_level = options.zstd_level;
    header.filter = options.filter;

    remove_stale_temps(path);
    const std::string temp = temp_path_for(path);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return tl::unexpected(fmt::format("{}: cannot create: {}", temp, errno_text()));
    const auto fail = [&](std::string message) -> tl::expected<BakeResult, std::string> {
        ::close(fd);
        ::unlink(temp.c_str());
        return tl::unexpected(std::move(message));
    };

    // trace + compress in parallel, write in index order
    std::uint64_t offset = header.index_offset + header.index_bytes;
    std::string error;
    std::atomic<bool> stop{false};
    std::size_t next = 0, done = 0;
    tbb::enumerable_thread_specific<Scratch> scratch;
    const std::size_t tokens =
        2 * static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
    try {
        tbb::parallel_pipeline(
            tokens,
            tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                                [&](tbb::flow_control& fc) -> std::size_t {
                                                    if (next == chunks.size() || stop.load()) {
                                                        fc.stop();
                                                        return 0;
                                                    }
                                                    return next++;
                                                }) &
                tbb::make_filter<std::size_t, std::shared_ptr<CompressedChunk>>(
                    tbb::filter_mode::parallel,
                    [&](std::size_t i) {
                        auto out = std::make_shared<CompressedChunk>();
                        out->index = i;
                        if (stop.load()) return out;
                        Scratch& s = scratch.local();
                        const ChunkEntry& c = chunks[i];
                        const std::size_t count = c.raw_bytes / header.record_bytes;
                        const std::uint8_t* raw = nullptr;
                        if (header.record_format == RecordFormat::ray40) {
                            s.entries.resize(count);
                            produce(c, s.entries.data());
                            raw = reinterpret_cast<const std::uint8_t*>(s.entries.data());
                        } else {
                            s.rays.resize(count);
                            produce(c, s.rays.data());
                            raw = reinterpret_cast<const std::uint8_t*>(s.rays.data());
                        }
                        if (auto ok =
                                compress_chunk(s, header, c, raw, count, options.zstd_level, *out);
                            !ok)
                            out->error = ok.error();
                        return out;
                    }) &
                tbb::make_filter<std::shared_ptr<CompressedChunk>, void>(
                    tbb::filter_mode::serial_in_order,
                    [&](const std::shared_ptr<CompressedChunk>& c) {
                        if (stop.load()) return;
                        if (!c->error.empty()) {
                            error = c->error;
                            stop = true;
                            return;
                        }
                        if (!write_all(fd, c->bytes.data(), c->bytes.size(), offset)) {
                            error = fmt::format("{}: write failed: {}", temp, errno_text());
                            stop = true;
                            return;
                        }
                        ChunkEntry& e = chunks[c->index];
                        e.offset = offset;
                        e.compressed_bytes = c->bytes.size();
                        e.checksum = c->checksum;
                        offset += c->bytes.size();
                        ++done;
                        if (options.on_progress && !options.on_progress(done, chunks.size())) {
                            error = "cancelled";
                            stop = true;
                        }
                    }));
    } catch (const std::exception& e) {
        return fail(fmt::format("{}: bake failed: {}", temp, e.what()));
    }
    if (!error.empty()) return fail(error);

    // index, then header, then flush and rename
    const std::vector<std::uint8_t> index = encode_index(chunks);
    header.index_checksum = checksum(index);
    header.file_bytes = offset;
    const std::vector<std::uint8_t> head = encode_header(header);
    if (!write_all(fd, index.data(), index.size(), header.index_offset) ||
        !write_all(fd, head.data(), head.size(), 0))
        return fail(fmt::format("{}: write failed: {}", temp, errno_text()));
    if (::fsync(fd) != 0) return fail(fmt::format("{}: fsync failed: {}", temp, errno_text()));
    if (::close(fd) != 0) {
        ::unlink(temp.c_str());
        return tl::unexpected(fmt::format("{}: close failed: {}", temp, errno_text()));
    }
    if (::rename(temp.c_str(), path.c_str()) != 0) {
        const std::string why = errno_text();
        ::unlink(temp.c_str());
        return tl::unexpected(fmt::format("{}: cannot rename to {}: {}", temp, path, why));
    }

    BakeResult result;
    result.path = path;
    result.header = header;
    result.raw_bytes = header.record_count * header.record_bytes;
    result.file_bytes = header.file_bytes;
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
}

tl::expected<BakeResult, std::string> bake_cache(const camera::LiveLens& lens, const CacheKey& key,
                                                 const std::string& path,
                                                 const BakeOptions& options) {
    const CacheHeader header =
        make_header(key, options.filter, options.zstd_level, lens.sensor_z_mm);
    return write_cache_file(
        header,
        [&](const ChunkEntry& chunk, void* out) { trace_chunk_rays(lens, header, chunk, out); },
        path, options);
}

}  // namespace lensbake::cache
