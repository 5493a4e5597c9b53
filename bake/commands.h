#pragma once
// The `bake` subcommands. Each lives in bake/<name>.cpp and registers itself on the app;
// its callback does the work and sets the process's exit code through `exit_code`.

#include <string>

#include <CLI/CLI.hpp>
#include <tl/expected.hpp>

#include "common/config/search_path.h"

namespace lensbake::bake {

void add_inspect_command(CLI::App& app, int& exit_code);
void add_trace_command(CLI::App& app, int& exit_code);
void add_diagram_command(CLI::App& app, int& exit_code);
void add_cache_command(CLI::App& app, int& exit_code);
void add_info_command(CLI::App& app, int& exit_code);
void add_convert_command(CLI::App& app, int& exit_code);

// Writes `text` to `path` through a temporary file in the same folder and a rename, so that a
// reader never sees a half-written file (bake/diagram.cpp).
tl::expected<void, std::string> write_atomically(const std::string& path, const std::string& text);

// A lens file named on the command line: the working folder, then the search path
// (docs/search-path.md); as given when it is nowhere, so that the reader's error names it.
inline std::string find_lens_file(const std::string& given) {
    const std::string found = config::resolve_data_path(given, ".");
    return found.empty() ? given : found;
}

}  // namespace lensbake::bake
