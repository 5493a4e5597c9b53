#pragma once
// PNG files the tests write themselves, with libpng's low-level writer (every colour type, bit
// depth, palette, tRNS and interlacing the reader must handle), and files built chunk by chunk
// (with correct CRCs) to claim what no writer would: zero or absurd dimensions, a cut stream.
//
// - write_png_samples(path, spec): 0 on success, else a message.
// - png_chunk(type, data): one chunk (length, type, data, CRC-32), appended to a signature.

#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <png.h>

namespace lensbake::testing {

struct PngSpec {
    int width = 1;
    int height = 1;
    int colour_type = PNG_COLOR_TYPE_RGB;  // PNG_COLOR_TYPE_*
    int bit_depth = 8;
    // Row-major, y down, the file's channels interleaved (indices for a palette), each sample
    // a value below 2^bit_depth.
    std::vector<std::uint16_t> samples;
    std::vector<png_color> palette;       // PNG_COLOR_TYPE_PALETTE
    std::vector<png_byte> palette_alpha;  // tRNS for a palette (empty: none)
    bool interlaced = false;              // Adam7
};

inline PngSpec png_spec(int width, int height, int colour_type, int bit_depth,
                        std::vector<std::uint16_t> samples, std::vector<png_color> palette = {},
                        std::vector<png_byte> palette_alpha = {}) {
    PngSpec s;
    s.width = width;
    s.height = height;
    s.colour_type = colour_type;
    s.bit_depth = bit_depth;
    s.samples = std::move(samples);
    s.palette = std::move(palette);
    s.palette_alpha = std::move(palette_alpha);
    return s;
}

namespace detail {

inline int file_channels(int colour_type) {
    switch (colour_type) {
        case PNG_COLOR_TYPE_GRAY:
        case PNG_COLOR_TYPE_PALETTE:
            return 1;
        case PNG_COLOR_TYPE_GRAY_ALPHA:
            return 2;
        case PNG_COLOR_TYPE_RGB:
            return 3;
        default:
            return 4;
    }
}

// Packs a row of samples at the file's bit depth (big-endian for 16 bits, MSB first below 8).
inline std::vector<png_byte> pack_row(const PngSpec& s, int y) {
    const int n = s.width * file_channels(s.colour_type);
    std::vector<png_byte> row((static_cast<std::size_t>(n) * s.bit_depth + 7) / 8, 0);
    for (int i = 0; i < n; ++i) {
        const std::uint16_t v = s.samples[static_cast<std::size_t>(y) * n + i];
        if (s.bit_depth == 16) {
            row[2 * i] = static_cast<png_byte>(v >> 8);
            row[2 * i + 1] = static_cast<png_byte>(v & 0xff);
        } else if (s.bit_depth == 8) {
            row[i] = static_cast<png_byte>(v);
        } else {
            const int bit = i * s.bit_depth;
            row[bit / 8] |= static_cast<png_byte>(v << (8 - s.bit_depth - bit % 8));
        }
    }
    return row;
}

// The setjmp frame holds only plain data; the rows are built by the caller.
inline bool write_rows(std::FILE* f, const PngSpec& s, png_bytepp rows) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    if (!png) return false;
    png_infop info = png_create_info_struct(png);
    if (!info || setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, static_cast<png_uint_32>(s.width), static_cast<png_uint_32>(s.height),
                 s.bit_depth, s.colour_type,
                 s.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (!s.palette.empty())
        png_set_PLTE(png, info, s.palette.data(), static_cast<int>(s.palette.size()));
    if (!s.palette_alpha.empty())
        png_set_tRNS(png, info, s.palette_alpha.data(), static_cast<int>(s.palette_alpha.size()),
                     nullptr);
    png_write_info(png, info);
    if (s.interlaced) png_set_interlace_handling(png);
    png_write_image(png, rows);
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

}  // namespace detail

inline std::string write_png_samples(const std::string& path, const PngSpec& s) {
    std::vector<std::vector<png_byte>> packed;
    std::vector<png_bytep> rows;
    for (int y = 0; y < s.height; ++y) packed.push_back(detail::pack_row(s, y));
    for (auto& r : packed) rows.push_back(r.data());
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) return "cannot create " + path;
    const bool ok = detail::write_rows(f, s, rows.data());
    std::fclose(f);
    return ok ? "" : "libpng failed to write " + path;
}

inline std::uint32_t crc32_png(const std::uint8_t* p, std::size_t n, std::uint32_t crc = 0) {
    crc = ~crc;
    for (std::size_t i = 0; i < n; ++i) {
        crc ^= p[i];
        for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

inline void put_u32_be(std::vector<std::uint8_t>& out, std::uint32_t v) {
    for (int i = 3; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

inline std::vector<std::uint8_t> png_signature() {
    return {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
}

inline void png_chunk(std::vector<std::uint8_t>& out, const char (&type)[5],
                      const std::vector<std::uint8_t>& data) {
    put_u32_be(out, static_cast<std::uint32_t>(data.size()));
    std::vector<std::uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    out.insert(out.end(), body.begin(), body.end());
    put_u32_be(out, crc32_png(body.data(), body.size()));
}

// IHDR data: width, height, depth, colour type, no interlace.
inline std::vector<std::uint8_t> ihdr(std::uint32_t width, std::uint32_t height, int depth = 8,
                                      int colour_type = PNG_COLOR_TYPE_GRAY) {
    std::vector<std::uint8_t> d;
    put_u32_be(d, width);
    put_u32_be(d, height);
    d.push_back(static_cast<std::uint8_t>(depth));
    d.push_back(static_cast<std::uint8_t>(colour_type));
    d.push_back(0);
    d.push_back(0);
    d.push_back(0);
    return d;
}

}  // namespace lensbake::testing
