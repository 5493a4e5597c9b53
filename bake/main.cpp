// bake: inspect, trace and draw lenses; bake lens caches.
#include <cstdio>

#include "bake/commands.h"

int main(int argc, char** argv) {
    CLI::App app{"bake: lens analysis, exact lens tracing and lens caches"};
    app.require_subcommand(1);
    int exit_code = 0;
    lensbake::bake::add_inspect_command(app, exit_code);
    lensbake::bake::add_trace_command(app, exit_code);
    lensbake::bake::add_diagram_command(app, exit_code);
    lensbake::bake::add_cache_command(app, exit_code);
    lensbake::bake::add_info_command(app, exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    return exit_code;
}
