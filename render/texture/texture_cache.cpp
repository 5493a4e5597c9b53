#include "render/texture/texture_cache.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

namespace lensbake::render {

namespace {

namespace fs = std::filesystem;

bool always_linear(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".exr" || ext == ".pfm";
}

}  // namespace

std::string file_key(const std::string& path) {
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(fs::absolute(path, ec), ec);
    return ec ? path : canonical.string();
}

tl::expected<std::shared_ptr<const ImageTexture>, std::string> TextureCache::load(
    const std::string& path, TextureDecoding decoding) {
    if (always_linear(path)) decoding = TextureDecoding::linear;
    return load_embedded(path, -1, decoding, [&] { return load_image_texture(path, decoding); });
}

tl::expected<std::shared_ptr<const ImageTexture>, std::string> TextureCache::load_embedded(
    const std::string& path, int image, TextureDecoding decoding,
    const std::function<tl::expected<ImageTexture, std::string>()>& read) {
    const auto key = std::make_tuple(file_key(path), image, decoding);
    if (const auto it = textures_.find(key); it != textures_.end()) return it->second;
    auto texture = read();
    if (!texture) return tl::unexpected(texture.error());
    auto shared = std::make_shared<const ImageTexture>(std::move(*texture));
    textures_.emplace(key, shared);
    return shared;
}

}  // namespace lensbake::render
