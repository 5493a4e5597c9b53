#pragma once
// The conventions every lensbake command line follows (`bake` and `render`, with subcommands):
// - exit status 0 for success, --help and --version; 1 for every usage error;
// - a misspelt option or subcommand gets "did you mean" with the closest valid name;
// - --version prints "lensbake VERSION";
// - values are checked by the validators below, whose messages say what they expect in words
//   ("expected a positive number, got -1"), never as a range of DBL_MAX digits.

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace lensbake::config {

// "lensbake 0.1.0".
std::string version_text();

// Adds --version to `app` (the top-level app of a program).
void add_version_flag(CLI::App& app);

// Parses the command line. Returns nullopt when the program is to go on, or the exit status:
// 0 after --help or --version (printed), 1 after a usage error (printed to stderr as
// "PROGRAM: message", with a did-you-mean line for an unknown option or subcommand).
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv,
                                      const std::string& program);

// `text` quoted for a POSIX shell when it needs quoting (spaces, quotes, $ ...).
std::string shell_quote(const std::string& text);

// --- validators -------------------------------------------------------------------------------
CLI::Validator positive_number(bool allow_infinity = false);  // > 0 (and finite unless allowed)
CLI::Validator non_negative_number();                         // >= 0, finite
CLI::Validator finite_number();
CLI::Validator fraction();     // 0 .. 1
CLI::Validator seed_number();  // 0 .. 2^64 - 1, digits only (-1 is refused, not wrapped)

}  // namespace lensbake::config
