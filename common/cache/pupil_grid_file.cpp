#include "common/cache/pupil_grid_file.h"

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <fcntl.h>
#include <unistd.h>

#include <fmt/format.h>
#include <xxhash.h>

#include "common/cache/bytes.h"
#include "common/cache/format.h"
#include "common/cache/key.h"
#include "common/cache/writer.h"
#include "common/color/wavelength_sampling.h"
#include "common/config/input_file.h"
#include "common/optics/trace.h"

namespace lensbake::cache {

namespace {

constexpr char kMagic[8] = {'L', 'B', 'G', 'R', 'I', 'D', 'S', '\0'};
constexpr std::uint64_t kMaxFileBytes = std::uint64_t{1} << 28;

// Reads little-endian fields from a span; `ok` turns false (and stays) past its end.
struct Reader {
    std::span<const std::uint8_t> bytes;
    std::size_t at = 0;
    bool ok = true;
    std::uint64_t get(int n) {
        if (!ok || bytes.size() - at < static_cast<std::size_t>(n)) {
            ok = false;
            return 0;
        }
        std::uint64_t v = 0;
        for (int i = 0; i < n; ++i) v |= std::uint64_t{bytes[at + i]} << (8 * i);
        at += static_cast<std::size_t>(n);
        return v;
    }
    std::uint32_t u32() { return static_cast<std::uint32_t>(get(4)); }
    std::uint64_t u64() { return get(8); }
    double f64() { return std::bit_cast<double>(get(8)); }
};

// The exact results of a few rays through the lens as set up (see the top of the header): from
// three sensor radii toward points across the sampling plane, at the d line and, for a spectral
// lens, at the ends of the probe wavelengths.
void put_tracer_probe(std::vector<std::uint8_t>& out, const camera::LiveLens& lens) {
    std::vector<int> bins{-1};
    if (lens.spectral)
        for (const double nm : {camera::kPupilWavelengthsNm[0], camera::kPupilWavelengthsNm[4]})
            bins.push_back(color::nearest_bin(nm));
    for (const int bin : bins) {
        optics::RayBatch batch;
        int n = 0;
        for (const double r : {0.0, 0.5, 1.0})
            for (const double q : {-0.45, -0.1, 0.2, 0.4}) {
                batch.ox[n] = r * lens.field_radius_mm;
                batch.oy[n] = 0.0;
                batch.oz[n] = lens.sensor_z_mm;
                batch.dx[n] = q * lens.probe_extent_mm - batch.ox[n];
                batch.dy[n] = 0.25 * q * lens.probe_extent_mm;
                batch.dz[n] = lens.sampling_plane_z_mm - lens.sensor_z_mm;
                batch.bin[n] = static_cast<std::int16_t>(std::max(bin, 0));
                ++n;
            }
        optics::trace_batch_to_object(lens.trace_lens, batch, n, optics::StopCrossing::report,
                                      bin >= 0 ? lens.spectral.get() : nullptr);
        for (int k = 0; k < n; ++k) {
            for (const double v : {batch.ox[k], batch.oy[k], batch.oz[k], batch.dx[k], batch.dy[k],
                                   batch.dz[k], batch.stop_x[k], batch.stop_y[k]})
                put_f64(out, v);
            put_u32(out, static_cast<std::uint32_t>(batch.reason[k]));
            put_u32(out, static_cast<std::uint32_t>(batch.blocked_at[k]));
        }
    }
}

std::string errno_text() {
    return std::strerror(errno);
}

bool write_all(int fd, const std::uint8_t* p, std::size_t size) {
    while (size > 0) {
        const ssize_t n = ::write(fd, p, size);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        p += n;
        size -= static_cast<std::size_t>(n);
    }
    return true;
}

}  // namespace

tl::expected<std::uint64_t, std::string> pupil_grid_key(const camera::LiveLens& lens) {
    // the lens cache's key, less what the grids do not depend on (resolution, samples, seed)
    auto key = make_cache_key(lens, 1, 0, camera::SamplePlan::pixel);
    if (!key) return tl::unexpected(key.error());
    key->width = key->height = 0;
    key->spp = 0;
    std::vector<std::uint8_t> bytes;
    put_u32(bytes, kPupilGridFileVersion);
    put_u64(bytes, cache_key_hash(*key));  // with the lens cache's format version
    for (const double v :
         {lens.sensor_z_mm, lens.sampling_plane_z_mm, lens.probe_extent_mm, lens.field_radius_mm})
        put_f64(bytes, v);
    put_u32(bytes, static_cast<std::uint32_t>(lens.bands.size()));
    put_u32(bytes, static_cast<std::uint32_t>(camera::shaped_band_count(lens)));
    put_tracer_probe(bytes, lens);
    return XXH3_64bits(bytes.data(), bytes.size());
}

std::string pupil_grid_file_name(const camera::LiveLens& lens, std::uint64_t key) {
    const std::string stem = std::filesystem::path(lens.setup.lens_path).stem().string();
    return fmt::format("{}-grids-{:016x}.lbg", stem.empty() ? "lens" : stem, key);
}

std::vector<std::uint8_t> encode_pupil_grids(const camera::LiveLens& lens, std::uint64_t key) {
    std::vector<std::uint8_t> payload;
    put_f64(payload, lens.weight_scale);
    put_u32(payload, static_cast<std::uint32_t>(lens.bands.size()));
    put_u32(payload, static_cast<std::uint32_t>(lens.shaped_bands.size()));
    for (const auto* grids : {&lens.bands, &lens.shaped_bands})
        for (const camera::PupilGrid& g : *grids) {
            for (const double v : {g.x0_mm, g.y0_mm, g.cell_w_mm, g.cell_h_mm, g.open_area_mm2})
                put_f64(payload, v);
            // the open cells, ascending, as runs of consecutive indices (a row of a grid is
            // mostly one run): the run count, then (first cell, length) per run, u16 each
            std::vector<std::uint16_t> runs;
            for (std::size_t c = 0; c < g.open_cells.size();) {
                std::size_t e = c + 1;
                while (e < g.open_cells.size() && g.open_cells[e] == g.open_cells[e - 1] + 1) ++e;
                runs.push_back(g.open_cells[c]);
                runs.push_back(static_cast<std::uint16_t>(e - c - 1));  // length - 1
                c = e;
            }
            put_u32(payload, static_cast<std::uint32_t>(runs.size() / 2));
            for (const std::uint16_t v : runs) {
                payload.push_back(static_cast<std::uint8_t>(v));
                payload.push_back(static_cast<std::uint8_t>(v >> 8));
            }
        }
    std::vector<std::uint8_t> out(kMagic, kMagic + sizeof kMagic);
    put_u32(out, kPupilGridFileVersion);
    put_u32(out, 0);
    put_u64(out, key);
    put_u64(out, payload.size());
    put_u64(out, checksum(payload));
    put_u64(out, checksum(out));
    out.insert(out.end(), payload.begin(), payload.end());
    return out;
}

tl::expected<void, std::string> decode_pupil_grids(std::span<const std::uint8_t> bytes,
                                                   std::uint64_t key, camera::LiveLens& lens) {
    using tl::unexpected;
    if (bytes.size() < kPupilGridHeaderBytes) return unexpected(std::string("truncated header"));
    if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
        return unexpected(std::string("not a pupil grid file"));
    Reader header{bytes.first(kPupilGridHeaderBytes), sizeof kMagic};
    const std::uint32_t version = header.u32();
    header.u32();
    const std::uint64_t file_key = header.u64(), payload_bytes = header.u64();
    const std::uint64_t payload_checksum = header.u64(), header_checksum = header.u64();
    if (header_checksum != checksum(bytes.first(kPupilGridHeaderBytes - 8)))
        return unexpected(std::string("header checksum mismatch"));
    if (version != kPupilGridFileVersion)
        return unexpected(fmt::format("format version {}, not {}", version, kPupilGridFileVersion));
    if (file_key != key) return unexpected(std::string("for another lens set-up (key)"));
    if (payload_bytes != bytes.size() - kPupilGridHeaderBytes)
        return unexpected(fmt::format("truncated or too long: {} payload bytes, header says {}",
                                      bytes.size() - kPupilGridHeaderBytes, payload_bytes));
    const std::span<const std::uint8_t> payload = bytes.subspan(kPupilGridHeaderBytes);
    if (checksum(payload) != payload_checksum)
        return unexpected(std::string("payload checksum mismatch"));

    // The checksums passed: what follows guards against a file that was written wrong.
    Reader in{payload};
    const double weight_scale = in.f64();
    const std::uint32_t band_count = in.u32(), shaped_count = in.u32();
    if (!in.ok || band_count != lens.bands.size() ||
        shaped_count != camera::shaped_band_count(lens))
        return unexpected(std::string("band counts do not match the lens"));
    if (!(weight_scale > 0.0) || !std::isfinite(weight_scale))
        return unexpected(std::string("implausible weight_scale"));
    std::vector<camera::PupilGrid> grids(std::size_t{band_count} + shaped_count);
    constexpr int kCells = camera::kPupilGridCells * camera::kPupilGridCells;
    for (camera::PupilGrid& g : grids) {
        g.x0_mm = in.f64(), g.y0_mm = in.f64();
        g.cell_w_mm = in.f64(), g.cell_h_mm = in.f64();
        g.open_area_mm2 = in.f64();
        const std::uint32_t runs = in.u32();
        if (!in.ok || runs > kCells || payload.size() - in.at < std::size_t{runs} * 4)
            return unexpected(std::string("truncated grid"));
        g.open_cells.reserve(kCells);
        for (std::uint32_t r = 0; r < runs; ++r) {
            const std::uint32_t first = static_cast<std::uint32_t>(in.get(2));
            const std::uint32_t last = first + static_cast<std::uint32_t>(in.get(2));
            if (last >= kCells || (!g.open_cells.empty() && first <= g.open_cells.back()))
                return unexpected(std::string("implausible grid cells"));
            for (std::uint32_t c = first; c <= last; ++c)
                g.open_cells.push_back(static_cast<std::uint16_t>(c));
        }
        g.open_cells.shrink_to_fit();
        for (const double v : {g.x0_mm, g.y0_mm, g.cell_w_mm, g.cell_h_mm, g.open_area_mm2})
            if (!std::isfinite(v)) return unexpected(std::string("implausible grid box"));
    }
    if (in.at != payload.size()) return unexpected(std::string("trailing bytes"));
    if (grids.front().open_cells.empty())
        return unexpected(std::string("no open cells at the sensor centre"));
    lens.weight_scale = weight_scale;
    lens.bands.assign(std::make_move_iterator(grids.begin()),
                      std::make_move_iterator(grids.begin() + band_count));
    lens.shaped_bands.assign(std::make_move_iterator(grids.begin() + band_count),
                             std::make_move_iterator(grids.end()));
    return {};
}

tl::expected<void, std::string> write_file_atomically(const std::string& path,
                                                      std::span<const std::uint8_t> bytes) {
    const std::string temp = temp_path_for(path);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) return tl::unexpected(fmt::format("{}: cannot create: {}", temp, errno_text()));
    const bool written = write_all(fd, bytes.data(), bytes.size());
    const std::string why = errno_text();
    if (::close(fd) != 0 || !written) {
        ::unlink(temp.c_str());
        return tl::unexpected(fmt::format("{}: write failed: {}", temp, why));
    }
    if (::rename(temp.c_str(), path.c_str()) != 0) {
        const std::string rename_why = errno_text();
        ::unlink(temp.c_str());
        return tl::unexpected(fmt::format("{}: cannot rename to {}: {}", temp, path, rename_why));
    }
    return {};
}

std::string pupil_grid_folder(const std::string& cache_folder) {
    const char* env = std::getenv("LENSBAKE_SETUP_CACHE");
    if (env && std::string(env) == "off") return {};
    return cache_folder;
}

tl::expected<PupilGridSetup, std::string> add_pupil_grids_remembered(camera::LiveLens& lens,
                                                                     const std::string& folder) {
    PupilGridSetup result;
    namespace fs = std::filesystem;
    std::error_code ec;
    std::uint64_t key = 0;
    if (!folder.empty() && fs::is_directory(folder, ec)) {
        if (auto k = pupil_grid_key(lens)) {
            key = *k;
            result.path = (fs::path(folder) / pupil_grid_file_name(lens, key)).string();
        } else {
            result.problem = k.error();
        }
    }
    if (!result.path.empty() && fs::exists(result.path, ec)) {
        // a regular file of at most kMaxFileBytes (a FIFO there would block the read)
        const auto text = config::read_input_file(result.path, kMaxFileBytes, "pupil grid file");
        if (text) {
            const auto* data = reinterpret_cast<const std::uint8_t*>(text->data());
            auto decoded =
                decode_pupil_grids(std::span<const std::uint8_t>(data, text->size()), key, lens);
            if (decoded) {
                result.from_file = true;
                return result;
            }
            result.problem = fmt::format("{}: {}", result.path, decoded.error());
        } else {
            result.problem = text.error();
        }
    }
    if (auto grids = camera::add_pupil_grids(lens); !grids) return tl::unexpected(grids.error());
    if (!result.path.empty()) {
        if (auto w = write_file_atomically(result.path, encode_pupil_grids(lens, key)))
            result.written = true;
        else if (result.problem.empty())
            result.problem = w.error();
    }
    return result;
}

}  // namespace lensbake::cache
