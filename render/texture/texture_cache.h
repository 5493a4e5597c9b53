#pragma once
// The textures of a scene, each read once: every material that names the same image file with
// the same decoding shares one ImageTexture. The scene reader loads through it while it reads
// the scene (one thread; the cache is not thread-safe); rendering only reads the textures.
//
// Keys: the path made absolute and canonical where it exists (std::filesystem::
// weakly_canonical: "a/../t.png", "./t.png" and a symbolic link to t.png are one file), and
// the decoding (and, for an image inside a file, its index). EXR and PFM files are linear whatever
// the decoding asks, so both decodings of one share a texture; a PNG read as srgb and as linear is
// two. A failed load is not remembered: asking again reads the file again.

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include <tl/expected.hpp>

#include "render/texture/image_texture.h"

namespace lensbake::render {

// The key a file is cached under: `path` made absolute and canonical where it exists, so that
// two spellings of one file (and a symbolic link to it) are one key; `path` itself when that
// fails. The glTF files of a scene load are kept by it too (render/import/gltf.h).
std::string file_key(const std::string& path);

class TextureCache {
public:
    // The texture of `path` (resolved by the caller, e.g. against the scene file's folder),
    // read on the first request; errors as load_image_texture's.
    tl::expected<std::shared_ptr<const ImageTexture>, std::string> load(const std::string& path,
                                                                        TextureDecoding decoding);

    // An image inside another file (a glTF file's images[image]), decoded by `read` on the first
    // request; keyed by (path, image, decoding).
    tl::expected<std::shared_ptr<const ImageTexture>, std::string> load_embedded(
        const std::string& path, int image, TextureDecoding decoding,
        const std::function<tl::expected<ImageTexture, std::string>()>& read);

    // Textures held.
    std::size_t size() const { return textures_.size(); }

private:
    // (path, image inside it or -1 for the whole file, decoding)
    std::map<std::tuple<std::string, int, TextureDecoding>, std::shared_ptr<const ImageTexture>>
        textures_;
};

}  // namespace lensbake::render
