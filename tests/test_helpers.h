#pragma once
// Helpers the tests share:
// - temp_dir_named: a scratch folder of the test process's own (/tmp/lensbake-NAME-PID), made on
//   first use and removed when the process exits. One NAME per test executable.
// - run_command: runs a shell command line, returns its exit status and its stdout + stderr.
// - read_bytes / write_bytes: a file's bytes; write_bytes rewrites the file in place (the same
//   inode: an open reader sees the new bytes).

#include <sys/wait.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <unistd.h>

namespace lensbake::testing {

inline std::filesystem::path temp_dir_named(std::string_view name) {
    struct TempDir {
        std::filesystem::path path;
        explicit TempDir(std::string_view n)
            : path(std::filesystem::temp_directory_path() /
                   fmt::format("lensbake-{}-{}", n, ::getpid())) {
            std::filesystem::create_directories(path);
        }
        ~TempDir() {
            std::error_code ec;
            std::filesystem::remove_all(path, ec);
        }
    };
    static const TempDir dir(name);
    return dir.path;
}

struct CommandResult {
    int exit_code = -1;  // -1: killed by a signal (a crash), or not run
    std::string output;  // stdout and stderr together
};

// `command` through the shell, its stderr joined to its stdout.
inline CommandResult run_command(const std::string& command) {
    CommandResult r;
    FILE* pipe = popen((command + " 2>&1").c_str(), "r");
    if (!pipe) return r;
    char buf[512];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) r.output.append(buf, n);
    const int status = pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

inline std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void write_bytes(const std::filesystem::path& p, const std::vector<std::uint8_t>& bytes) {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
}

}  // namespace lensbake::testing
