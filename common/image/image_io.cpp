#include "common/image/image_io.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <new>
#include <optional>
#include <string_view>
#include <system_error>
#include <vector>

#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <IexBaseExc.h>
#include <ImathBox.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <fmt/format.h>
#include <half.h>
#include <png.h>

#include "common/config/input_file.h"
#include "common/image/srgb.h"

namespace lensbake::image {
namespace {

namespace fs = std::filesystem;
using Status = tl::expected<void, std::string>;

// The EXR slices and PFM rows address pixels as packed float triples.
static_assert(sizeof(glm::vec3) == 3 * sizeof(float));

enum class Format { exr, pfm, png };

std::optional<Format> format_of(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".exr") return Format::exr;
    if (ext == ".pfm") return Format::pfm;
    if (ext == ".png") return Format::png;
    return std::nullopt;
}

std::string extension_of(const std::string& path) {
    const std::string ext = fs::path(path).extension().string();
    return ext.empty() ? "(none)" : "\"" + ext + "\"";
}

// strerror() is not thread-safe; the generic category gives the same text.
std::string errno_text(int err) {
    return std::generic_category().message(err);
}

tl::unexpected<std::string> fail(const std::string& path, const std::string& what) {
    return tl::unexpected(fmt::format("{}: {}", path, what));
}

// --- temporary file, then rename ----------------------------------------------------------

// A name in the target's directory (rename is atomic only within one file system), unique
// per process and call, hidden so that globbing *.exr does not pick up a half-written file.
std::string temporary_path_for(const std::string& path) {
    static std::atomic<unsigned> counter{0};
    const fs::path target(path);
    const std::string name = fmt::format(".{}.tmp-{}-{}", target.filename().string(),
                                         static_cast<long>(::getpid()), counter++);
    return (target.parent_path() / name).string();
}

// Runs `write(temporary)`, renames the temporary over `path` when it succeeded, and removes
// the temporary whenever anything failed.
Status write_via_temporary(const std::string& path,
                           const std::function<Status(const std::string&)>& write) {
    const std::string temporary = temporary_path_for(path);
    Status status = write(temporary);
    if (status) {
        std::error_code ec;
        fs::rename(temporary, path, ec);
        if (ec) status = fail(path, "cannot move the finished file into place: " + ec.message());
    }
    if (!status) {
        std::error_code ignored;
        fs::remove(temporary, ignored);
    }
    return status;
}

// Closes `file`, folding a flush/close failure into `err` (the first error wins).
void close_file(std::FILE* file, int& err) {
    if (std::fflush(file) != 0 && err == 0) err = errno ? errno : EIO;
    if (std::fclose(file) != 0 && err == 0) err = errno ? errno : EIO;
}

// --- PFM ------------------------------------------------------------------------------------

void put_u32_le(std::uint32_t v, unsigned char* out) {
    for (int i = 0; i < 4; ++i) out[i] = static_cast<unsigned char>(v >> (8 * i));
}

float load_float(const unsigned char* in, bool little_endian) {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) {
        const int shift = little_endian ? 8 * i : 8 * (3 - i);
        v |= std::uint32_t{in[i]} << shift;
    }
    float f;
    std::memcpy(&f, &v, sizeof f);
    return f;
}

// Binary PFM: "PF\n<width> <height>\n<scale>\n", scale < 0 = little-endian, then float RGB
// rows from the BOTTOM of the picture to the top.
Status write_pfm(const std::string& file, const std::string& path, const Image& im) {
    std::FILE* f = std::fopen(file.c_str(), "wb");
    if (!f) return fail(path, "cannot create file: " + errno_text(errno));

    int err = 0;
    const std::string header = fmt::format("PF\n{} {}\n-1.0\n", im.width, im.height);
    if (std::fwrite(header.data(), 1, header.size(), f) != header.size()) err = errno ? errno : EIO;

    std::vector<unsigned char> row(static_cast<std::size_t>(im.width) * 12);
    for (int y = im.height - 1; y >= 0 && err == 0; --y) {
        for (int x = 0; x < im.width; ++x) {
            const glm::vec3& p = im.at(x, y);
            for (int c = 0; c < 3; ++c) {
                std::uint32_t bits;
                std::memcpy(&bits, &p[c], sizeof bits);
                put_u32_le(bits, &row[static_cast<std::size_t>(x) * 12 + 4 * c]);
            }
        }
        if (std::fwrite(row.data(), 1, row.size(), f) != row.size()) err = errno ? errno : EIO;
    }
    close_file(f, err);
    if (err != 0) return fail(path, "write failed: " + errno_text(err));
    return {};
}

tl::expected<std::vector<unsigned char>, std::string> read_whole_file(const std::string& path) {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return fail(path, "cannot open: " + errno_text(errno));
    std::vector<unsigned char> bytes;
    unsigned char buffer[1 << 16];
    std::size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0)
        bytes.insert(bytes.end(), buffer, buffer + n);
    const bool read_error = std::ferror(f) != 0;
    const int err = errno;
    std::fclose(f);
    if (read_error) return fail(path, "read failed: " + errno_text(err));
    return bytes;
}

bool is_pfm_space(unsigned char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

tl::expected<Image, std::string> read_pfm(const std::string& path) {
    auto file = read_whole_file(path);
    if (!file) return tl::unexpected(file.error());
    const std::vector<unsigned char>& b = *file;
    const std::size_t n = b.size();

    if (n < 3 || b[0] != 'P' || (b[1] != 'F' && b[1] != 'f') || !is_pfm_space(b[2]))
        return fail(path, "not a PFM file (it must start with \"PF\" or \"Pf\")");
    const int channels = b[1] == 'F' ? 3 : 1;

    std::size_t pos = 2;
    auto next_token = [&]() -> std::string_view {
        while (pos < n && is_pfm_space(b[pos])) ++pos;
        const std::size_t start = pos;
        while (pos < n && !is_pfm_space(b[pos])) ++pos;
        return {reinterpret_cast<const char*>(b.data()) + start, pos - start};
    };
    auto parse_size = [&](const char* what) -> tl::expected<int, std::string> {
        const std::string_view token = next_token();
        if (token.empty()) return fail(path, fmt::format("PFM header ends before the {}", what));
        int value = 0;
        const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
        if (ec != std::errc() || end != token.data() + token.size() || value <= 0)
            return fail(path, fmt::format("PFM header: invalid {} \"{}\"", what, token));
        return value;
    };

    const auto width = parse_size("width");
    if (!width) return tl::unexpected(width.error());
    const auto height = parse_size("height");
    if (!height) return tl::unexpected(height.error());

    const std::string_view scale_token = next_token();
    if (scale_token.empty()) return fail(path, "PFM header ends before the scale");
    double scale = 0.0;
    const auto [scale_end, scale_ec] =
        std::from_chars(scale_token.data(), scale_token.data() + scale_token.size(), scale);
    if (scale_ec != std::errc() || scale_end != scale_token.data() + scale_token.size() ||
        !std::isfinite(scale) || scale == 0.0)
        return fail(path, fmt::format("PFM header: invalid scale \"{}\"", scale_token));
    // exactly one whitespace byte separates the header from the binary data
    if (pos >= n) return fail(path, "truncated: the PFM header is not followed by pixel data");
    ++pos;
    const bool little_endian = scale < 0.0;  // |scale| is a brightness hint; values are kept

    const std::size_t w = static_cast<std::size_t>(*width);
    const std::size_t h = static_cast<std::size_t>(*height);
    const std::size_t bytes_per_pixel = 4 * static_cast<std::size_t>(channels);
    const std::size_t available = n - pos;
    if (w * h > available / bytes_per_pixel)  // (w, h < 2^31: w * h does not overflow)
        return fail(path, fmt::format("truncated: a {}x{} PFM needs {} bytes of pixel data, the "
                                      "file has {}",
                                      w, h, w * h * bytes_per_pixel, available));
    if (w * h * bytes_per_pixel != available)
        return fail(path, fmt::format("corrupt: {} bytes after the pixel data of a {}x{} PFM",
                                      available - w * h * bytes_per_pixel, w, h));

    Image im = make_image(*width, *height);
    const unsigned char* data = b.data() + pos;
    for (int row = 0; row < im.height; ++row) {
        const int y = im.height - 1 - row;  // rows are stored bottom to top
        for (int x = 0; x < im.width; ++x) {
            glm::vec3& p = im.at(x, y);
            if (channels == 3) {
                for (int c = 0; c < 3; ++c) p[c] = load_float(data + 4 * c, little_endian);
            } else {
                p = glm::vec3(load_float(data, little_endian));
            }
            data += bytes_per_pixel;
        }
    }
    return im;
}

// --- EXR ------------------------------------------------------------------------------------

// An OpenEXR output stream over stdio that remembers the first I/O error. OutputFile writes its
// scan-line offset table in its destructor and swallows any error there, so the caller must
// ask this stream afterwards whether everything reached the file.
class StdioOStream final : public Imf::OStream {
public:
    StdioOStream(std::FILE* file, const char* name) : Imf::OStream(name), file_(file) {}

    void write(const char c[], int n) override {
        const std::size_t count = static_cast<std::size_t>(n);
        if (std::fwrite(c, 1, count, file_) != count) raise();
    }
    uint64_t tellp() override {
        const off_t p = ftello(file_);
        if (p < 0) raise();
        return static_cast<uint64_t>(p);
    }
    void seekp(uint64_t pos) override {
        if (fseeko(file_, static_cast<off_t>(pos), SEEK_SET) != 0) raise();
    }
    int error() const { return error_; }

private:
    [[noreturn]] void raise() {
        if (error_ == 0) error_ = errno ? errno : EIO;
        throw Iex::IoExc(errno_text(error_));
    }

    std::FILE* file_;
    int error_ = 0;
};

Status write_exr(const std::string& file, const std::string& path, const Image& im,
                 ExrPixelType pixel_type) {
    std::FILE* f = std::fopen(file.c_str(), "wb");
    if (!f) return fail(path, "cannot create file: " + errno_text(errno));

    std::string exr_error;
    int err = 0;
    {
        StdioOStream stream(f, file.c_str());
        try {
            Imf::Header header(im.width, im.height);
            header.compression() = Imf::ZIP_COMPRESSION;  // lossless
            // OpenEXR converts pixel types when reading, not when writing: a HALF channel
            // needs a half frame buffer, filled here (round to nearest, overflow -> infinity)
            const bool use_half = pixel_type == ExrPixelType::half16;
            std::vector<Imath::half> halves;
            if (use_half) {
                halves.reserve(im.pixels.size() * 3);
                for (const glm::vec3& p : im.pixels)
                    for (int c = 0; c < 3; ++c) halves.emplace_back(p[c]);
            }
            const Imf::PixelType type = use_half ? Imf::HALF : Imf::FLOAT;
            const char* base = use_half ? reinterpret_cast<const char*>(halves.data())
                                        : reinterpret_cast<const char*>(im.pixels.data());
            const std::size_t channel_size = use_half ? sizeof(Imath::half) : sizeof(float);
            const std::size_t x_stride = 3 * channel_size;
            const std::size_t y_stride = x_stride * static_cast<std::size_t>(im.width);
            const char* const names[3] = {"R", "G", "B"};
            Imf::FrameBuffer frame;
            for (int c = 0; c < 3; ++c) {
                header.channels().insert(names[c], Imf::Channel(type));
                frame.insert(names[c], Imf::Slice::Make(type, base + c * channel_size,
                                                        header.dataWindow(), x_stride, y_stride));
            }
            Imf::OutputFile out(stream, header);
            out.setFrameBuffer(frame);
            out.writePixels(im.height);
        } catch (const std::exception& e) {
            exr_error = e.what();
        }
        err = stream.error();
    }
    close_file(f, err);
    if (err != 0) return fail(path, "write failed: " + errno_text(err));
    if (!exr_error.empty()) return fail(path, "cannot write EXR: " + exr_error);
    return {};
}

tl::expected<Image, std::string> read_exr(const std::string& path) {
    // OpenEXR's own message for a missing file is wordier; check readability first
    if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
        std::fclose(f);
    } else {
        return fail(path, "cannot open: " + errno_text(errno));
    }
    try {
        Imf::InputFile file(path.c_str());
        const Imath::Box2i window = file.header().dataWindow();
        const std::int64_t w = std::int64_t{window.max.x} - window.min.x + 1;
        const std::int64_t h = std::int64_t{window.max.y} - window.min.y + 1;
        if (w <= 0 || h <= 0 || w * h > kMaxReadPixels)
            return fail(path,
                        fmt::format("EXR data window {}x{} is empty or implausibly large", w, h));

        const Imf::ChannelList& channels = file.header().channels();
        auto full_resolution = [&](const char* name) {
            const Imf::Channel* c = channels.findChannel(name);
            return c && c->xSampling == 1 && c->ySampling == 1;
        };
        if (!full_resolution("R") || !full_resolution("G") || !full_resolution("B")) {
            std::string names;
            for (auto it = channels.begin(); it != channels.end(); ++it)
                names += fmt::format("{}{}", names.empty() ? "" : ", ", it.name());
            return fail(path, fmt::format("EXR lacks full-resolution R, G and B channels (it has: "
                                          "{})",
                                          names.empty() ? "none" : names));
        }

        Image im = make_image(static_cast<int>(w), static_cast<int>(h));
        Imf::FrameBuffer frame;
        char* base = reinterpret_cast<char*>(im.pixels.data());  // OpenEXR writes through it
        const std::size_t x_stride = sizeof(glm::vec3);
        const std::size_t y_stride = x_stride * static_cast<std::size_t>(w);
        const char* const names[3] = {"R", "G", "B"};
        for (int c = 0; c < 3; ++c)
            frame.insert(names[c], Imf::Slice::Make(Imf::FLOAT, base + c * sizeof(float), window,
                                                    x_stride, y_stride));
        file.setFrameBuffer(frame);
        file.readPixels(window.min.y, window.max.y);
        return im;
    } catch (const std::exception& e) {
        return fail(path, fmt::format("cannot read EXR: {}", e.what()));
    }
}

// --- PNG ------------------------------------------------------------------------------------

Status write_png(const std::string& file, const std::string& path, const Image& im,
                 float exposure_stops) {
    const float scale = std::exp2(exposure_stops);  // exposure in stops: value * 2^stops
    std::vector<png_byte> bytes(im.pixels.size() * 3);
    for (std::size_t i = 0; i < im.pixels.size(); ++i)
        for (int c = 0; c < 3; ++c)
            bytes[3 * i + static_cast<std::size_t>(c)] = linear_to_srgb8(im.pixels[i][c] * scale);

    // libpng's simplified API: errors come back as a message, no setjmp; it writes an sRGB
    // chunk for 8-bit data and removes its file when it fails.
    png_image png;
    std::memset(&png, 0, sizeof png);
    png.version = PNG_IMAGE_VERSION;
    png.width = static_cast<png_uint_32>(im.width);
    png.height = static_cast<png_uint_32>(im.height);
    png.format = PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&png, file.c_str(), 0, bytes.data(), 0, nullptr)) {
        const std::string message = png.message;
        png_image_free(&png);
        return fail(path, "cannot write PNG: " + message);
    }
    return {};
}

// --- PNG reading ----------------------------------------------------------------------------
// libpng reports errors by longjmp to a setjmp in its caller. Only the two functions that call
// setjmp (png_begin_read, png_finish_read) are jumped to, and they and every frame a longjmp
// leaves (libpng's own C code) hold nothing with a destructor: the C++ objects (the pixel
// buffer, the row pointers, the guard that destroys libpng's structs) live in read_png_file,
// which calls them and which no longjmp crosses.

struct PngReadState {
    png_structp png = nullptr;
    png_infop info = nullptr;
    std::FILE* file = nullptr;
    char message[256] = {};  // libpng's error, or ours ("truncated ...")
    char warning[256] = {};  // its last warning: "Invalid IHDR data" comes after the reason
};

[[noreturn]] void png_on_error(png_structp png, png_const_charp message) {
    auto* state = static_cast<PngReadState*>(png_get_error_ptr(png));
    std::snprintf(state->message, sizeof state->message, "%s", message ? message : "error");
    png_longjmp(png, 1);
}

// Not printed (a known-incorrect iCCP profile is common and harmless); kept for the error.
void png_on_warning(png_structp png, png_const_charp message) {
    auto* state = static_cast<PngReadState*>(png_get_error_ptr(png));
    std::snprintf(state->warning, sizeof state->warning, "%s", message ? message : "");
}

std::string png_error_text(const PngReadState& s) {
    return s.warning[0]
               ? fmt::format("cannot read PNG: {} (after the warning: {})", s.message, s.warning)
               : fmt::format("cannot read PNG: {}", s.message);
}

void png_read_from_file(png_structp png, png_bytep data, png_size_t length) {
    auto* state = static_cast<PngReadState*>(png_get_io_ptr(png));
    if (std::fread(data, 1, length, state->file) != length)
        png_error(png, std::ferror(state->file) ? "read error" : "truncated: the file ends early");
}

struct PngHeader {
    png_uint_32 width = 0, height = 0;
    int file_bit_depth = 0, colour_type = 0, channels = 0;
};

// Reads the chunks up to the image data and sets up the transformations to 16-bit samples.
bool png_begin_read(PngReadState& s, PngHeader& h) {
    if (setjmp(png_jmpbuf(s.png))) return false;
    png_set_read_fn(s.png, &s, png_read_from_file);
    png_set_sig_bytes(s.png, 8);
    png_read_info(s.png, s.info);
    int interlace = 0;
    png_get_IHDR(s.png, s.info, &h.width, &h.height, &h.file_bit_depth, &h.colour_type, &interlace,
                 nullptr, nullptr);
    // palette -> RGB, grey of 1, 2 or 4 bits -> 8, a tRNS chunk -> an alpha channel; then every
    // sample to 16 bits (c -> c * 257), in the machine's byte order
    png_set_expand(s.png);
    png_set_expand_16(s.png);
    if (std::endian::native == std::endian::little) png_set_swap(s.png);
    png_set_interlace_handling(s.png);
    png_read_update_info(s.png, s.info);
    h.channels = png_get_channels(s.png, s.info);
    return true;
}

bool png_finish_read(PngReadState& s, png_bytepp rows) {
    if (setjmp(png_jmpbuf(s.png))) return false;
    png_read_image(s.png, rows);
    png_read_end(s.png, nullptr);  // the chunks after the image data, up to IEND
    return true;
}

tl::expected<PngSamples, std::string> read_png_file(const std::string& path) {
    const auto fd = config::open_regular_file(path, "PNG file");
    if (!fd) return tl::unexpected(fd.error());
    struct stat st {};
    const std::uint64_t file_bytes =
        ::fstat(*fd, &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : 0;
    std::FILE* file = ::fdopen(*fd, "rb");
    if (!file) {
        const int err = errno;
        ::close(*fd);
        return fail(path, "cannot open: " + errno_text(err));
    }
    PngReadState state;
    state.file = file;
    struct Guard {  // destroys what libpng allocated, and closes the file
        PngReadState& s;
        ~Guard() {
            if (s.png) png_destroy_read_struct(&s.png, s.info ? &s.info : nullptr, nullptr);
            std::fclose(s.file);
        }
    } guard{state};

    png_byte signature[8] = {};
    const std::size_t got = std::fread(signature, 1, sizeof signature, file);
    if (got == 0) return fail(path, "not a PNG file (it is empty)");
    if (got < sizeof signature || png_sig_cmp(signature, 0, sizeof signature) != 0)
        return fail(path, "not a PNG file (no PNG signature)");

    state.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state, png_on_error, png_on_warning);
    if (state.png) state.info = png_create_info_struct(state.png);
    if (!state.png || !state.info) return fail(path, "cannot read PNG: out of memory");

    PngHeader h;
    if (!png_begin_read(state, h)) return fail(path, png_error_text(state));
    const std::uint64_t pixels = std::uint64_t{h.width} * h.height;
    if (pixels > static_cast<std::uint64_t>(kMaxReadPixels))
        return fail(path, fmt::format("PNG of {}x{} pixels: more than the {} pixels (2^28) an "
                                      "image may have",
                                      h.width, h.height, kMaxReadPixels));
    // Deflate compresses by at most 1032:1, so a file far smaller than its filtered rows over
    // 1032 is cut short: refused before the pixels are allocated.
    const int file_channels = h.colour_type == PNG_COLOR_TYPE_PALETTE      ? 1
                              : h.colour_type == PNG_COLOR_TYPE_GRAY       ? 1
                              : h.colour_type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
                              : h.colour_type == PNG_COLOR_TYPE_RGB        ? 3
                                                                           : 4;
    const std::uint64_t row_bytes =
        (std::uint64_t{h.width} * file_channels * h.file_bit_depth + 7) / 8 + 1;
    if (file_bytes > 0 && row_bytes * h.height / 1032 > file_bytes)
        return fail(path, fmt::format("truncated: a {}x{} PNG needs at least {} bytes of "
                                      "compressed data, the file has {}",
                                      h.width, h.height, row_bytes * h.height / 1032, file_bytes));

    PngSamples out;
    out.width = static_cast<int>(h.width);
    out.height = static_cast<int>(h.height);
    out.channels = h.channels;
    out.file_bit_depth = h.file_bit_depth;
    const std::size_t row_samples = static_cast<std::size_t>(h.width) * h.channels;
    std::vector<png_bytep> rows;
    try {
        out.samples.resize(row_samples * h.height);
        rows.resize(h.height);
    } catch (const std::bad_alloc&) {
        return fail(path, fmt::format("cannot read PNG: out of memory for {}x{} pixels", h.width,
                                      h.height));
    }
    for (png_uint_32 y = 0; y < h.height; ++y)
        rows[y] = reinterpret_cast<png_bytep>(out.samples.data() + y * row_samples);
    if (!png_finish_read(state, rows.data())) return fail(path, png_error_text(state));
    return out;
}

}  // namespace

tl::expected<PngSamples, std::string> read_png(const std::string& path) {
    return read_png_file(path);
}

tl::expected<void, std::string> write_image(const std::string& path, const Image& image,
                                            const WriteOptions& options) {
    const std::optional<Format> format = format_of(path);
    if (!format)
        return fail(path, fmt::format("unknown image extension {} (supported: .exr, .pfm, .png)",
                                      extension_of(path)));
    if (!is_valid(image))
        return fail(path, fmt::format("cannot write an invalid image ({}x{} with {} pixels)",
                                      image.width, image.height, image.pixels.size()));
    if (!std::isfinite(options.exposure_stops)) return fail(path, "exposure_stops must be finite");

    return write_via_temporary(path, [&](const std::string& temporary) -> Status {
        switch (*format) {
            case Format::exr:
                return write_exr(temporary, path, image, options.exr_pixel_type);
            case Format::pfm:
                return write_pfm(temporary, path, image);
            case Format::png:
                return write_png(temporary, path, image, options.exposure_stops);
        }
        return fail(path, "unhandled image format");  // unreachable: the switch is complete
    });
}

tl::expected<Image, std::string> read_image(const std::string& path) {
    const std::optional<Format> format = format_of(path);
    if (!format)
        return fail(path, fmt::format("cannot read images with extension {} (read_image "
                                      "supports: .exr, .pfm, .png)",
                                      extension_of(path)));
    switch (*format) {
        case Format::exr:
            return read_exr(path);
        case Format::pfm:
            return read_pfm(path);
        case Format::png: {
            auto png = read_png_file(path);
            if (!png) return tl::unexpected(png.error());
            // the sRGB EOTF on every colour sample; grey becomes grey RGB, alpha is dropped
            std::vector<float> decode(65536);
            for (std::size_t c = 0; c < decode.size(); ++c)
                decode[c] = srgb_to_linear(static_cast<float>(static_cast<double>(c) / 65535.0));
            Image im = make_image(png->width, png->height);
            const std::size_t n = static_cast<std::size_t>(png->channels);
            const bool grey = png->channels <= 2;
            for (std::size_t i = 0; i < im.pixels.size(); ++i) {
                const std::uint16_t* s = png->samples.data() + i * n;
                im.pixels[i] = grey ? glm::vec3(decode[s[0]])
                                    : glm::vec3(decode[s[0]], decode[s[1]], decode[s[2]]);
            }
            return im;
        }
    }
    return fail(path, "unhandled image format");  // unreachable: the switch is complete
}

}  // namespace lensbake::image
