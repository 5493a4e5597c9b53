// `bake info CACHE [--decompress]`: what a lens cache holds (docs/cache-format.md): format
// version, key fields, layout, sample and chunk counts, sizes, and whether every checksum
// verifies. With --decompress every chunk is also decompressed on one thread, which checks it
// fully and measures the decompression throughput of one core. Exit code 1 when the file is not
// a valid cache or any chunk fails.
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bake/commands.h"
#include "common/cache/reader.h"
#include "common/config/printable.h"

namespace lensbake::bake {

namespace {

struct InfoArgs {
    std::string path;
    bool decompress = false;
};

int run_info(const InfoArgs& args) {
    auto opened = cache::CacheReader::open(args.path);
    if (!opened) {
        fmt::print(stderr, "bake info: {}\n", opened.error());
        return 1;
    }
    const cache::CacheReader& r = **opened;
    const cache::CacheHeader& h = r.header();
    const cache::CacheKey& k = h.key;
    const auto row = [](std::string_view name, const std::string& value) {
        fmt::print("  {:<20} {}\n", name, value);
    };
    fmt::print("{}\n", r.path());
    row("format version", fmt::format("{}", h.format_version));
    row("layout", std::string(camera::to_string(k.layout)));
    row("key hash", fmt::format("{:016x}", h.key_hash));
    // the name is the cache file's: escaped, so that no escape sequence reaches the terminal
    row("lens", fmt::format("{} (content xxh64 {:016x})", config::printable(k.lens_name),
                            k.lens_content_hash));
    row("sensor", fmt::format("{} x {} mm", k.sensor_width_mm, k.sensor_height_mm));
    if (k.layout == camera::SamplePlan::pixel)
        row("resolution", fmt::format("{} x {} px", k.width, k.height));
    row("focus", fmt::format("{} m (sensor at z = {:.4f} mm)", k.focus_m, h.sensor_z_mm));
    row("diaphragm",
        k.diaphragm_mm > 0.0 ? fmt::format("{} mm", k.diaphragm_mm) : std::string("none"));
    row("samples per pixel", fmt::format("{}", k.spp));
    row("seed", fmt::format("{}", k.seed));
    row("wavelengths", k.spectral != 0 ? fmt::format("one per ray (spectral; glass catalogue "
                                                     "version {})",
                                                     k.glass_catalogue_version)
                                       : std::string("none (RGB)"));
    switch (k.layout) {
        case camera::SamplePlan::pixel: {
            std::string passes;
            for (const cache::SampleRange& p :
                 cache::sample_passes(k.spp, h.first_pass_samples, h.pass_growth))
                passes += fmt::format("{}[{},{})", passes.empty() ? "" : " ", p.begin, p.end);
            row("tiles",
                fmt::format("{} of {}x{} px", cache::tile_count(h), h.tile_size, h.tile_size));
            row("sample passes",
                fmt::format("{} (chunks of at most {} samples)", passes, h.max_chunk_samples));
            break;
        }
        case camera::SamplePlan::radial:
            row("radial bins", fmt::format("{} of {:g} um, {} rays each, {} bins per chunk",
                                           k.radial_bin_count, k.radial_bin_width_mm * 1000.0,
                                           k.radial_bundle_size, h.bins_per_chunk));
            break;
    }
    row("stop shape",
        k.layout == camera::SamplePlan::radial
            ? std::string("any: each record carries its stop crossing, the camera tests its shape")
        : k.stop_mask_hash != 0 ? fmt::format("{} (mask content xxh64 {:016x})",
                                              cache::stop_shape_text(k), k.stop_mask_hash)
                                : cache::stop_shape_text(k));
    row("records",
        fmt::format("{} of {} bytes (origin, direction, weight, wavelength{}; float32)",
                    h.record_count, h.record_bytes,
                    h.record_format == cache::RecordFormat::ray40 ? ", stop crossing x y" : ""));
    row("chunks", fmt::format("{}", h.chunk_count));
    const double raw = static_cast<double>(h.record_count) * h.record_bytes;
    row("compression",
        fmt::format("zstd level {}, filter {}", h.codec_level, cache::to_string(h.filter)));
    row("size",
        fmt::format("{} bytes on disk, {} raw: {:.3f}x, {:.2f} bytes per ray", h.file_bytes,
                    static_cast<std::uint64_t>(raw), raw / static_cast<double>(h.file_bytes),
                    static_cast<double>(h.file_bytes) / static_cast<double>(h.record_count)));
    row("header checksum", "ok");
    row("index checksum", "ok");

    // every chunk
    std::size_t bad = 0;
    std::vector<std::uint64_t> records;  // raw_bytes of records (a multiple of 8)
    double seconds = 0.0;
    std::uint64_t raw_done = 0;
    for (std::size_t i = 0; i < r.chunks().size(); ++i) {
        tl::expected<void, std::string> ok;
        if (args.decompress) {
            records.resize((r.chunks()[i].raw_bytes + 7) / 8);
            const auto t0 = std::chrono::steady_clock::now();
            ok = r.read_chunk(i, records.data());
            seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            raw_done += r.chunks()[i].raw_bytes;
        } else {
            ok = r.verify_chunk(i);
        }
        if (!ok) {
            if (bad < 10) fmt::print("  FAIL {}\n", ok.error());
            ++bad;
        }
    }
    row("chunk checksums", bad == 0 ? fmt::format("all {} ok{}", r.chunks().size(),
                                                  args.decompress ? ", all decompress" : "")
                                    : fmt::format("{} of {} FAIL", bad, r.chunks().size()));
    if (args.decompress && seconds > 0.0)
        row("decompression",
            fmt::format("{:.1f} MB/s raw, {:.1f} M rays/s on one core (read + "
                        "checksum + zstd + unshuffle)",
                        static_cast<double>(raw_done) / seconds / 1e6,
                        static_cast<double>(raw_done) / h.record_bytes / seconds / 1e6));
    return bad == 0 ? 0 : 1;
}

}  // namespace

void add_info_command(CLI::App& app, int& exit_code) {
    auto args = std::make_shared<InfoArgs>();
    CLI::App* cmd =
        app.add_subcommand("info", "What a lens cache holds, and whether every checksum verifies");
    cmd->add_option("cache", args->path, "Lens cache file (.lbc)")->required();
    cmd->add_flag("--decompress", args->decompress,
                  "Also decompress every chunk (one thread) and report the throughput");
    cmd->callback([args, &exit_code] {
        try {
            exit_code = run_info(*args);
        } catch (const std::exception& e) {
            fmt::print(stderr, "bake info: internal error: {}\n", e.what());
            exit_code = 1;
        }
    });
}

}  // namespace lensbake::bake
