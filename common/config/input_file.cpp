#include "common/config/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace lensbake::config {

namespace {

const char* file_type_text(mode_t mode) {
    if (S_ISFIFO(mode)) return "a FIFO";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISDIR(mode)) return "a directory";
    if (S_ISSOCK(mode)) return "a socket";
    return "not a plain file";
}

std::string too_large(const std::string& path, std::uint64_t size, std::uint64_t max_bytes,
                      std::string_view what) {
    return fmt::format("{}: larger than {} ({} bytes or more): too large for a {}", path,
                       byte_size_text(max_bytes), size, what);
}

struct Descriptor {
    int fd = -1;
    ~Descriptor() {
        if (fd >= 0) ::close(fd);
    }
};

}  // namespace

std::string byte_size_text(std::uint64_t bytes) {
    constexpr const char* units[] = {"bytes", "KiB", "MiB", "GiB", "TiB"};
    int unit = 0;
    std::uint64_t value = bytes;
    while (unit < 4 && value >= 1024 && value % 1024 == 0) value /= 1024, ++unit;
    return fmt::format("{} {}", value, units[unit]);
}

tl::expected<int, std::string> open_regular_file(const std::string& path, std::string_view what) {
    // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer. It changes
    // nothing for a regular file.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0)
        return tl::unexpected(
            fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(errno)));
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        const int err = errno;
        ::close(fd);
        return tl::unexpected(
            fmt::format("{}: cannot stat the {}: {}", path, what, std::strerror(err)));
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        return tl::unexpected(fmt::format("{}: not a regular file ({}): cannot read it as a {}",
                                          path, file_type_text(st.st_mode), what));
    }
    return fd;
}

tl::expected<std::uint64_t, std::string> check_input_file(const std::string& path,
                                                          std::uint64_t max_bytes,
                                                          std::string_view what) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        return tl::unexpected(
            fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(errno)));
    if (!S_ISREG(st.st_mode))
        return tl::unexpected(fmt::format("{}: not a regular file ({}): cannot read it as a {}",
                                          path, file_type_text(st.st_mode), what));
    const auto size = static_cast<std::uint64_t>(st.st_size);
    if (size > max_bytes) return tl::unexpected(too_large(path, size, max_bytes, what));
    return size;
}

tl::expected<std::string, std::string> read_input_file(const std::string& path,
                                                       std::uint64_t max_bytes,
                                                       std::string_view what) {
    auto opened = open_regular_file(path, what);
    if (!opened) return tl::unexpected(opened.error());
    Descriptor file{*opened};
    struct stat st {};
    if (::fstat(file.fd, &st) != 0)
        return tl::unexpected(
            fmt::format("{}: cannot stat the {}: {}", path, what, std::strerror(errno)));
    const auto size = static_cast<std::uint64_t>(st.st_size);
    if (size > max_bytes) return tl::unexpected(too_large(path, size, max_bytes, what));
    // Read to the end, but never more than one byte past the limit: the file may have grown.
    std::string text(static_cast<std::size_t>(size) + 1, '\0');
    std::size_t got = 0;
    for (;;) {
        if (got == text.size()) {
            if (text.size() > max_bytes) break;
            text.resize(static_cast<std::size_t>(
                std::min<std::uint64_t>(max_bytes + 1, 2 * std::uint64_t{text.size()} + 4096)));
        }
        const ssize_t n = ::read(file.fd, text.data() + got, text.size() - got);
        if (n < 0) {
            if (errno == EINTR) continue;
            return tl::unexpected(
                fmt::format("{}: cannot read the {}: {}", path, what, std::strerror(errno)));
        }
        if (n == 0) break;
        got += static_cast<std::size_t>(n);
    }
    if (got > max_bytes) return tl::unexpected(too_large(path, got, max_bytes, what));
    text.resize(got);
    return text;
}

}  // namespace lensbake::config
