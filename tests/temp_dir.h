#pragma once
// A scratch folder of the test process's own (/tmp/lensbake-NAME-PID), made on first use and
// removed when the process exits. One NAME per test executable.

#include <filesystem>
#include <string_view>
#include <system_error>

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

}  // namespace lensbake::testing
