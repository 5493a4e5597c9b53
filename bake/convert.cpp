// `bake convert LENS --out OUT.lens`: reads a lens file of any format lensbake reads (.lens, pbrt
// .dat, Zemax .zmx: optics/lens_file.h, optics/zemax.h) and writes it as a native .lens file
// (optics/lens_writer.h), with a comment naming the file it came from. The written file reads
// back to the same prescription.
//
// | argument      | unit | default  | meaning                                          |
// |---------------|------|----------|--------------------------------------------------|
// | LENS          |      | required | lens file to read (looked up as --lens is)       |
// | --out, -o     |      | required | .lens file to write (through a rename)           |
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "bake/commands.h"
#include "common/optics/lens_file.h"
#include "common/optics/lens_writer.h"

namespace lensbake::bake {

namespace {

struct ConvertArgs {
    std::string lens_path;
    std::string out_path;
};

tl::expected<void, std::string> run_convert(const ConvertArgs& args) {
    std::string ext = std::filesystem::path(args.out_path).extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ext != ".lens")
        return tl::unexpected(fmt::format(
            "--out: {}: bake convert writes lensbake's native format: give a .lens file name",
            args.out_path));
    const std::string in_path = find_lens_file(args.lens_path);
    const auto lens = optics::load_lens(in_path);
    if (!lens) return tl::unexpected(lens.error());
    const auto text = optics::lens_file_text(
        *lens, fmt::format("converted by bake convert from {}",
                           std::filesystem::path(in_path).filename().string()));
    if (!text) return tl::unexpected(text.error());
    // the file must mean what the input meant: read it back before it replaces anything
    const auto back = optics::parse_lens(*text, optics::LensFormat::native, args.out_path);
    if (!back)
        return tl::unexpected(
            fmt::format("the converted lens does not read back: {}", back.error()));
    return write_atomically(args.out_path, *text);
}

}  // namespace

void add_convert_command(CLI::App& app, int& exit_code) {
    auto args = std::make_shared<ConvertArgs>();
    CLI::App* cmd = app.add_subcommand(
        "convert", "Write a lens file (.lens, pbrt .dat, Zemax .zmx) as a native .lens file");
    cmd->add_option("lens", args->lens_path, "Lens file (.lens, pbrt .dat or Zemax .zmx)")
        ->required();
    cmd->add_option("--out,-o", args->out_path, ".lens file to write")->required();
    cmd->callback([args, &exit_code] {
        const auto done = run_convert(*args);
        if (!done) {
            fmt::print(stderr, "bake convert: {}\n", done.error());
            exit_code = 1;
        }
    });
}

}  // namespace lensbake::bake
