#include "common/config/cli.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <fmt/format.h>

#include "common/config/suggest.h"

namespace lensbake::config {

namespace {

// The number `text` spells, or nullopt when it is not one number (trailing text, empty).
std::optional<double> parse_number(const std::string& text) {
    if (text.empty()) return std::nullopt;
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (end == text.c_str() || *end != '\0') return std::nullopt;
    return value;  // 1e999 parses as inf: the checks refuse it where inf is not allowed
}

// The deepest subcommand the command line chose (the app itself when none).
const CLI::App* chosen_app(const CLI::App& app) {
    const CLI::App* at = &app;
    for (;;) {
        const auto chosen = at->get_subcommands();
        if (chosen.empty()) return at;
        at = chosen.front();
    }
}

// "did you mean --focus?" for the first unexpected argument that looks like a misspelling of
// one of the chosen (sub)command's options or subcommands.
std::string did_you_mean(const CLI::App& app) {
    const CLI::App* at = chosen_app(app);
    std::vector<std::string> names;
    for (const CLI::Option* option : at->get_options()) {
        for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
        for (const std::string& name : option->get_snames()) names.push_back("-" + name);
    }
    std::vector<std::string> subcommands;
    for (const CLI::App* sub : at->get_subcommands({})) subcommands.push_back(sub->get_name());
    for (const std::string& arg : app.remaining(true)) {
        if (arg.starts_with("-")) {
            const std::string word = arg.substr(0, arg.find('='));
            if (const std::string best = closest_name(word, names); !best.empty())
                return fmt::format("did you mean {}?", best);
        } else if (const std::string best = closest_name(arg, subcommands); !best.empty()) {
            return fmt::format("did you mean {}?", best);
        }
    }
    return {};
}

}  // namespace

std::string version_text() {
    return "lensbake " LENSBAKE_VERSION;
}

void add_version_flag(CLI::App& app) {
    app.add_flag_callback(
        "--version", [] { throw CLI::CallForVersion(version_text(), 0); },
        "print the version and exit");
}

std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv,
                                      const std::string& program) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        fmt::print("{}\n", e.what());
        return 0;
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);
        std::string message = e.what();
        if (dynamic_cast<const CLI::ExtrasError*>(&e)) {  // CLI11 lists them in reverse order
            const std::vector<std::string> extras = app.remaining(true);
            const auto option =
                std::find_if(extras.begin(), extras.end(),
                             [](const std::string& a) { return a.starts_with("-"); });
            if (option != extras.end())
                message = fmt::format("unknown option {}", option->substr(0, option->find('=')));
            else if (!extras.empty())
                message = fmt::format("unexpected argument \"{}\"", extras.front());
        }
        fmt::print(stderr, "{}: {}\n", program, message);
        if (const std::string hint = did_you_mean(app); !hint.empty())
            fmt::print(stderr, "{}: {}\n", program, hint);
        const CLI::App* at = chosen_app(app);
        fmt::print(stderr, "{}: run '{}{} --help' for the options\n", program, program,
                   at == &app ? std::string() : " " + at->get_name());
        return 1;
    }
    return std::nullopt;
}

std::string shell_quote(const std::string& text) {
    if (!text.empty() && text.find_first_of(" \t\n'\"$\\`;&|<>()*?[]#~") == std::string::npos)
        return text;
    std::string quoted = "'";
    for (char ch : text) quoted += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
    return quoted + "'";
}

CLI::Validator positive_number(bool allow_infinity) {
    return CLI::Validator(
        [allow_infinity](std::string& text) -> std::string {
            const auto v = parse_number(text);
            if (v && !std::isnan(*v) && *v > 0.0 && (allow_infinity || std::isfinite(*v)))
                return {};
            return fmt::format("expected a positive number{}, got \"{}\"",
                               allow_infinity ? " or inf" : "", text);
        },
        allow_infinity ? "POSITIVE or inf" : "POSITIVE");
}

CLI::Validator non_negative_number() {
    return CLI::Validator(
        [](std::string& text) -> std::string {
            const auto v = parse_number(text);
            if (v && std::isfinite(*v) && *v >= 0.0) return {};
            return fmt::format("expected a number >= 0, got \"{}\"", text);
        },
        "NUMBER >= 0");
}

CLI::Validator finite_number() {
    return CLI::Validator(
        [](std::string& text) -> std::string {
            const auto v = parse_number(text);
            if (v && std::isfinite(*v)) return {};
            return fmt::format("expected a finite number, got \"{}\"", text);
        },
        "NUMBER");
}

CLI::Validator fraction() {
    return CLI::Validator(
        [](std::string& text) -> std::string {
            const auto v = parse_number(text);
            if (v && *v >= 0.0 && *v <= 1.0) return {};
            return fmt::format("expected a number from 0 to 1, got \"{}\"", text);
        },
        "0..1");
}

CLI::Validator seed_number() {
    return CLI::Validator(
        [](std::string& text) -> std::string {
            const bool digits = !text.empty() && text.size() <= 20 &&
                                text.find_first_not_of("0123456789") == std::string::npos;
            if (digits) {
                errno = 0;
                (void)std::strtoull(text.c_str(), nullptr, 10);
                if (errno == 0) return {};
            }
            return fmt::format("expected an integer from 0 to 18446744073709551615, got \"{}\"",
                               text);
        },
        "0..2^64-1");
}

}  // namespace lensbake::config
