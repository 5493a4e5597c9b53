#include "common/config/search_path.h"

#include <cstdlib>
#include <filesystem>
#include <string_view>

namespace lensbake::config {

namespace fs = std::filesystem;

namespace {

std::string& lens_path_option() {
    static std::string folders;
    return folders;
}

std::string& cache_dir_option() {
    static std::string folder;
    return folder;
}

void append_folders(std::vector<std::string>& out, std::string_view list) {
    while (!list.empty()) {
        const std::size_t colon = list.find(':');
        const std::string_view folder = list.substr(0, colon);
        if (!folder.empty()) out.emplace_back(folder);
        if (colon == std::string_view::npos) break;
        list.remove_prefix(colon + 1);
    }
}

// The running executable's folder, empty when /proc does not tell.
fs::path executable_folder() {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    return ec ? fs::path() : exe.parent_path();
}

// An installed binary: <prefix>/bin/render beside <prefix>/share/lensbake/lenses.
fs::path installed_data_folder() {
    const fs::path bin = executable_folder();
    if (bin.empty()) return {};
    const fs::path share = bin.parent_path() / "share" / "lensbake";
    std::error_code ec;
    return fs::is_directory(share / "lenses", ec) ? share.lexically_normal() : fs::path();
}

}  // namespace

const std::string& data_folder() {
    static const std::string folder = [] {
        const fs::path installed = installed_data_folder();
        return installed.empty() ? std::string(LENSBAKE_SOURCE_DIR) : installed.string();
    }();
    return folder;
}

void set_lens_path_option(const std::string& folders) {
    lens_path_option() = folders;
}

void set_cache_dir_option(const std::string& folder) {
    cache_dir_option() = folder;
}

std::vector<std::string> search_folders() {
    std::vector<std::string> folders;
    if (const char* env = std::getenv("LENSBAKE_LENS_PATH")) append_folders(folders, env);
    append_folders(folders, lens_path_option());
    folders.push_back(data_folder());
    return folders;
}

std::string resolve_data_path(const std::string& path, const std::string& first_folder) {
    std::error_code ec;
    const fs::path p(path);
    if (path.empty()) return {};
    if (p.is_absolute()) return fs::is_regular_file(p, ec) ? path : std::string();
    std::vector<std::string> folders{first_folder};
    for (std::string& folder : search_folders()) folders.push_back(std::move(folder));
    for (const std::string& folder : folders) {
        const fs::path candidate = fs::path(folder) / p;
        if (fs::is_regular_file(candidate, ec)) return candidate.lexically_normal().string();
    }
    return {};
}

std::string describe_search_path(const std::string& first_folder) {
    std::string text = first_folder == "." ? std::string("the working folder") : first_folder;
    for (const std::string& folder : search_folders()) text += ", " + folder;
    return text;
}

std::string sibling_program(const std::string& name) {
    const fs::path bin = executable_folder();
    std::error_code ec;
    if (!bin.empty() && fs::is_regular_file(bin / name, ec)) return (bin / name).string();
    return name;
}

std::string cache_folder() {
    if (!cache_dir_option().empty()) return cache_dir_option();
    if (const char* env = std::getenv("LENSBAKE_CACHE_DIR"); env && *env) return env;
    if (data_folder() == LENSBAKE_SOURCE_DIR) return std::string(LENSBAKE_SOURCE_DIR) + "/caches";
    if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
        return (fs::path(xdg) / "lensbake").string();
    if (const char* home = std::getenv("HOME"); home && *home)
        return (fs::path(home) / ".cache" / "lensbake").string();
    std::error_code ec;
    return (fs::temp_directory_path(ec) / "lensbake-caches").string();
}

}  // namespace lensbake::config
