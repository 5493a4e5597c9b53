// `bake diagram LENS --out lens.svg [--focus M] [--rays N]`: the lens's layout drawing (true
// element profiles, stop, sensor, exactly traced ray fans) as SVG; see optics/lens_diagram.h.
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <system_error>

#include <unistd.h>

#include <fmt/format.h>

#include "bake/commands.h"
#include "common/optics/lens_diagram.h"
#include "common/optics/lens_file.h"

namespace lensbake::bake {

namespace {

struct DiagramArgs {
    std::string lens_path;
    std::string out_path;
    std::optional<double> focus_m;
    int rays = 11;
};

tl::expected<void, std::string> run_diagram(const DiagramArgs& args) {
    // the diagram is SVG: a .png (or any other) name would hold SVG text under a wrong name
    std::string ext = std::filesystem::path(args.out_path).extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext != ".svg")
        return tl::unexpected(
            fmt::format("--out: {}: the diagram is SVG: give a .svg file name", args.out_path));
    const auto lens = optics::load_lens(find_lens_file(args.lens_path));
    if (!lens) return tl::unexpected(lens.error());
    optics::DiagramOptions options;
    options.focus_m = args.focus_m;
    options.rays_per_fan = args.rays;
    const auto svg = optics::lens_diagram_svg(*lens, options);
    if (!svg) return tl::unexpected(svg.error());
    return write_atomically(args.out_path, *svg);
}

}  // namespace

tl::expected<void, std::string> write_atomically(const std::string& path, const std::string& text) {
    const std::string tmp = fmt::format("{}.tmp{}", path, static_cast<long>(getpid()));
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f)
            return tl::unexpected(fmt::format("{}: cannot write: {}", tmp, std::strerror(errno)));
        f.write(text.data(), static_cast<std::streamsize>(text.size()));
        f.close();
        if (!f) {
            std::error_code ignored;
            std::filesystem::remove(tmp, ignored);
            return tl::unexpected(fmt::format("{}: write failed", tmp));
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
        std::error_code ignored;
        std::filesystem::remove(tmp, ignored);
        return tl::unexpected(fmt::format("{}: cannot rename to {}: {}", tmp, path, ec.message()));
    }
    return {};
}

void add_diagram_command(CLI::App& app, int& exit_code) {
    auto args = std::make_shared<DiagramArgs>();
    CLI::App* cmd = app.add_subcommand(
        "diagram", "Draw the lens as a layout diagram (SVG): elements, stop, sensor, ray fans");
    cmd->add_option("lens", args->lens_path, "Lens file (.lens, pbrt .dat or Zemax .zmx)")
        ->required();
    cmd->add_option("--out,-o", args->out_path, "SVG file to write")->required();
    cmd->add_option("--focus", args->focus_m,
                    "Focus distance from the sensor plane, metres (default: infinity)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--rays", args->rays, "Rays per fan (default 11)")->check(CLI::Range(1, 1000));
    cmd->callback([args, &exit_code] {
        const auto done = run_diagram(*args);
        if (!done) {
            fmt::print(stderr, "bake diagram: {}\n", done.error());
            exit_code = 1;
        }
    });
}

}  // namespace lensbake::bake
