// bake: inspect, trace, draw and convert lenses; bake lens caches.
#include <cstdio>

#include "bake/commands.h"
#include "common/config/cli.h"

int main(int argc, char** argv) {
    CLI::App app{"bake: lens analysis, exact lens tracing and lens caches"};
    app.require_subcommand(1);
    lensbake::config::add_version_flag(app);
    int exit_code = 0;
    lensbake::bake::add_inspect_command(app, exit_code);
    lensbake::bake::add_trace_command(app, exit_code);
    lensbake::bake::add_diagram_command(app, exit_code);
    lensbake::bake::add_cache_command(app, exit_code);
    lensbake::bake::add_info_command(app, exit_code);
    lensbake::bake::add_convert_command(app, exit_code);
    if (const auto done = lensbake::config::parse_command_line(app, argc, argv, "bake"))
        return *done;
    return exit_code;
}
