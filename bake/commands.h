#pragma once
// The `bake` subcommands. Each lives in bake/<name>.cpp and registers itself on the app;
// its callback does the work and sets the process's exit code through `exit_code`.

#include <CLI/CLI.hpp>

namespace lensbake::bake {

void add_inspect_command(CLI::App& app, int& exit_code);
void add_trace_command(CLI::App& app, int& exit_code);
void add_diagram_command(CLI::App& app, int& exit_code);
void add_cache_command(CLI::App& app, int& exit_code);
void add_info_command(CLI::App& app, int& exit_code);

}  // namespace lensbake::bake
