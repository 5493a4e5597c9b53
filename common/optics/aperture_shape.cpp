#include "common/optics/aperture_shape.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstring>
#include <numbers>
#include <span>

#include <fmt/format.h>
#include <xxhash.h>

#include "common/config/input_file.h"

namespace lensbake::optics {

namespace {

using Error = tl::unexpected<std::string>;

constexpr double kPi = std::numbers::pi;

// --- PNG decoding (libpng's classic API: exact stored values, no transfer function) -----------

// Everything the decoder writes lives here, outside the frame that calls setjmp: a longjmp out
// of libpng then skips no destructor and leaves no object half-modified.
struct PngInput {
    const std::uint8_t* data = nullptr;
    std::size_t size = 0, at = 0;
    std::string error;
    png_uint_32 width = 0, height = 0;
    int channels = 0, bit_depth = 0;
    std::vector<std::uint8_t> pixels;
    std::vector<png_bytep> rows;
};

void png_read_bytes(png_structp png, png_bytep out, png_size_t n) {
    auto* in = static_cast<PngInput*>(png_get_io_ptr(png));
    if (n > in->size - in->at) png_error(png, "the file ends early (truncated)");
    std::memcpy(out, in->data + in->at, n);
    in->at += n;
}

void png_fail(png_structp png, png_const_charp message) {
    static_cast<PngInput*>(png_get_error_ptr(png))->error = message;
    png_longjmp(png, 1);
}

void png_ignore_warning(png_structp, png_const_charp) {}

// Decodes `in` to 8- or 16-bit samples, 1 to 4 channels. False with in.error on failure.
bool decode_png(PngInput& in) {
    png_structp png =
        png_create_read_struct(PNG_LIBPNG_VER_STRING, &in, png_fail, png_ignore_warning);
    if (!png) {
        in.error = "out of memory";
        return false;
    }
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_read_struct(&png, nullptr, nullptr);
        in.error = "out of memory";
        return false;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_read_struct(&png, &info, nullptr);
        return false;
    }
    png_set_read_fn(png, &in, png_read_bytes);
    png_read_info(png, info);
    int depth = 0, color_type = 0;
    png_get_IHDR(png, info, &in.width, &in.height, &depth, &color_type, nullptr, nullptr, nullptr);
    if (in.width != in.height || in.width > static_cast<png_uint_32>(kMaxMaskPixels)) {
        png_destroy_read_struct(&png, &info, nullptr);
        return true;  // the caller reports the size
    }
    if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
    if (color_type == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    in.channels = png_get_channels(png, info);
    in.bit_depth = png_get_bit_depth(png, info);
    const std::size_t row_bytes = png_get_rowbytes(png, info);
    in.pixels.resize(row_bytes * in.height);
    in.rows.resize(in.height);
    for (png_uint_32 y = 0; y < in.height; ++y) in.rows[y] = in.pixels.data() + y * row_bytes;
    png_read_image(png, in.rows.data());
    png_read_end(png, nullptr);
    png_destroy_read_struct(&png, &info, nullptr);
    return true;
}

// --- polygons -----------------------------------------------------------------------------------

struct PolygonGeometry {
    double apothem_mm = 0.0;     // a = R cos(pi / N): the straight edge's distance from the axis
    double half_chord_mm = 0.0;  // h = R sin(pi / N)
    double sagitta_mm = 0.0;     // s = roundness (R - a): the arc's bulge at the edge's middle
};

PolygonGeometry polygon_geometry(int blades, double roundness, double radius_mm) {
    PolygonGeometry g;
    g.apothem_mm = radius_mm * std::cos(kPi / blades);
    g.half_chord_mm = radius_mm * std::sin(kPi / blades);
    g.sagitta_mm = roundness * (radius_mm - g.apothem_mm);
    return g;
}

// x - sin x without cancellation for small x (the area of a thin circular segment)
double x_minus_sin(double x) {
    if (x < 0.1) {
        const double x2 = x * x;
        return x * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)));
    }
    return x - std::sin(x);
}

const char* polygon_name(int blades) {
    static constexpr const char* names[] = {"triangle",   "square",   "pentagon", "hexagon",
                                            "heptagon",   "octagon",  "nonagon",  "decagon",
                                            "hendecagon", "dodecagon"};
    return blades >= 3 && blades <= 12 ? names[blades - 3] : nullptr;
}

std::string number_text(double v) {
    return fmt::format("{:g}", v);
}

}  // namespace

// --- masks --------------------------------------------------------------------------------------

tl::expected<std::shared_ptr<const ApertureMask>, std::string> load_aperture_mask(
    const std::string& path) {
    const auto fail = [&](std::string_view message) {
        return Error(fmt::format("{}: {}", path, message));
    };
    // a regular file of at most kMaxMaskFileBytes (a FIFO or a device is refused unread)
    const auto read = config::read_input_file(path, kMaxMaskFileBytes, "mask file");
    if (!read) return Error(read.error());
    const std::string_view bytes_text = *read;
    const std::span<const std::uint8_t> bytes(
        reinterpret_cast<const std::uint8_t*>(bytes_text.data()), bytes_text.size());
    if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0)
        return fail("not a PNG file (a mask is a greyscale PNG image)");

    PngInput in;
    in.data = bytes.data();
    in.size = bytes.size();
    if (!decode_png(in)) return fail(fmt::format("cannot decode the PNG: {}", in.error));
    if (in.width != in.height)
        return fail(
            fmt::format("is {} x {} px: a mask must be square (it spans the stop's "
                        "circle's bounding square)",
                        in.width, in.height));
    if (in.width > static_cast<png_uint_32>(kMaxMaskPixels))
        return fail(fmt::format("is {} x {} px: at most {} px a side", in.width, in.height,
                                kMaxMaskPixels));
    if (in.width == 0 || in.channels < 1 || in.channels > 4 ||
        (in.bit_depth != 8 && in.bit_depth != 16))
        return fail("unsupported PNG layout");

    auto mask = std::make_shared<ApertureMask>();
    mask->size_px = static_cast<int>(in.width);
    mask->path = path;
    mask->content_hash = XXH64(bytes.data(), bytes.size(), 0);
    const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
    mask->transmission.resize(n);
    const int c = in.channels;
    const bool wide = in.bit_depth == 16;
    const double max = wide ? 65535.0 : 255.0;
    const bool alpha = c == 2 || c == 4;
    const int colours = alpha ? c - 1 : c;
    for (std::size_t i = 0; i < n; ++i) {
        const auto sample = [&](int k) {
            const std::size_t at =
                (i * static_cast<std::size_t>(c) + static_cast<std::size_t>(k)) * (wide ? 2u : 1u);
            // PNG stores 16-bit samples big-endian
            return wide ? static_cast<double>((in.pixels[at] << 8) | in.pixels[at + 1])
                        : static_cast<double>(in.pixels[at]);
        };
        double grey = 0.0;
        for (int k = 0; k < colours; ++k) grey += sample(k);
        double t = grey / (colours * max);
        if (alpha) t *= sample(c - 1) / max;
        mask->transmission[i] = static_cast<float>(std::clamp(t, 0.0, 1.0));
    }
    return std::shared_ptr<const ApertureMask>(std::move(mask));
}

double mask_transmission(const ApertureShape& a, double x_mm, double y_mm) {
    const double r = a.radius_mm;
    if (x_mm * x_mm + y_mm * y_mm > r * r) return 0.0;
    const ApertureMask& m = *a.shape.mask;
    // into the mask's frame (the lens's turned by the rotation), in units of R
    const double u = (a.cos_rotation * x_mm + a.sin_rotation * y_mm) / r;
    const double v = (-a.sin_rotation * x_mm + a.cos_rotation * y_mm) / r;
    // pixel coordinates, pixel centres at integers: column 0 at u = -1, row 0 at v = +1
    const int n = m.size_px;
    const double fx = std::clamp((u + 1.0) * 0.5 * n - 0.5, 0.0, n - 1.0);
    const double fy = std::clamp((1.0 - v) * 0.5 * n - 0.5, 0.0, n - 1.0);
    const int i0 = static_cast<int>(fx), j0 = static_cast<int>(fy);
    const int i1 = std::min(i0 + 1, n - 1), j1 = std::min(j0 + 1, n - 1);
    const double wx = fx - i0, wy = fy - j0;
    const auto at = [&](int i, int j) {
        return static_cast<double>(m.transmission[static_cast<std::size_t>(j) * n + i]);
    };
    return (1.0 - wy) * ((1.0 - wx) * at(i0, j0) + wx * at(i1, j0)) +
           wy * ((1.0 - wx) * at(i0, j1) + wx * at(i1, j1));
}

// --- shapes -------------------------------------------------------------------------------------

std::optional<std::string> stop_shape_problem(const StopShape& s) {
    if (!std::isfinite(s.rotation_deg))
        return fmt::format("rotation_deg={}: expected a finite number of degrees", s.rotation_deg);
    if (!std::isfinite(s.roundness) || s.roundness < 0.0 || s.roundness > 1.0)
        return fmt::format(
            "roundness={}: expected a number from 0 (straight blades) to 1 (the "
            "circle)",
            s.roundness);
    switch (s.kind) {
        case StopShapeKind::circle:
            if (s.blades != 0 || s.roundness != 0.0 || s.rotation_deg != 0.0 || s.mask)
                return std::string("a circular stop has no blades, roundness, rotation or mask");
            return std::nullopt;
        case StopShapeKind::polygon:
            if (s.blades < kMinBlades || s.blades > kMaxBlades)
                return fmt::format("blades={}: expected an integer from {} to {}", s.blades,
                                   kMinBlades, kMaxBlades);
            if (s.mask) return std::string("a bladed stop has no mask");
            return std::nullopt;
        case StopShapeKind::mask:
            if (!s.mask || s.mask->size_px <= 0) return std::string("mask: no mask image");
            if (s.blades != 0 || s.roundness != 0.0)
                return std::string("mask= and blades= (or roundness=) exclude each other");
            return std::nullopt;
    }
    return std::string("unknown stop shape");
}

tl::expected<ApertureShape, std::string> make_aperture_shape(const StopShape& shape,
                                                             double diameter_mm) {
    if (const auto problem = stop_shape_problem(shape)) return Error(*problem);
    if (!(diameter_mm > 0.0) || !std::isfinite(diameter_mm))
        return Error(fmt::format("the stop's diameter must be positive, got {}", diameter_mm));
    ApertureShape a;
    a.shape = shape;
    a.radius_mm = 0.5 * diameter_mm;
    switch (shape.kind) {
        case StopShapeKind::circle:
            a.circle = true;
            break;
        case StopShapeKind::polygon: {
            // the polygon repeats every 360 / N degrees: one rotation in [0, 360 / N) per shape,
            // so that equal shapes compile (and key caches) identically
            const double period_deg = 360.0 / shape.blades;
            double rotation = std::fmod(shape.rotation_deg, period_deg);
            if (rotation < 0.0) rotation += period_deg;
            if (rotation >= period_deg) rotation = 0.0;
            a.shape.rotation_deg = rotation;
            a.rotation_rad = rotation * kPi / 180.0;
            a.cos_rotation = std::cos(a.rotation_rad);
            a.sin_rotation = std::sin(a.rotation_rad);
            a.circle = shape.roundness >= 1.0;
            const PolygonGeometry g = polygon_geometry(shape.blades, shape.roundness, a.radius_mm);
            const double h = g.half_chord_mm, s = g.sagitta_mm;
            a.edge_mm = g.apothem_mm + s;
            a.kappa_per_mm = s > 0.0 ? s / (h * h + s * s) : 0.0;  // 1 / (2 rho), rho the arc's
            const double step = 2.0 * kPi / shape.blades;
            for (int k = 0; k < shape.blades; ++k) {
                const double angle = a.rotation_rad + (k + 0.5) * step;
                a.normal_x.push_back(std::cos(angle));
                a.normal_y.push_back(std::sin(angle));
            }
            break;
        }
        case StopShapeKind::mask: {
            double rotation = std::fmod(shape.rotation_deg, 360.0);
            if (rotation < 0.0) rotation += 360.0;
            if (rotation >= 360.0) rotation = 0.0;
            a.shape.rotation_deg = rotation;
            a.rotation_rad = rotation * kPi / 180.0;
            a.cos_rotation = std::cos(a.rotation_rad);
            a.sin_rotation = std::sin(a.rotation_rad);
            a.circle = false;
            break;
        }
    }
    return a;
}

double polygon_half_angle_rad(const ApertureShape& a, double rho_mm) {
    const int n = std::max(a.shape.blades, 1);
    const double half_period = kPi / n;
    if (a.shape.kind != StopShapeKind::polygon || a.circle)
        return rho_mm <= a.radius_mm ? half_period : -1.0;
    if (rho_mm <= 0.0) return half_period;
    // blade test in polar form: at angle gamma from the nearest edge's normal, inside when
    // cos(gamma) <= C(rho) = (e - kappa (rho^2 + e^2)) / (rho (1 - 2 kappa e)); gamma = pi / N
    // at a vertex, so the point is inside within pi / N - acos(C) of the nearest vertex
    const double e = a.edge_mm, kappa = a.kappa_per_mm;
    const double c = (e - kappa * (rho_mm * rho_mm + e * e)) / (rho_mm * (1.0 - 2.0 * kappa * e));
    return half_period - std::acos(std::clamp(c, -1.0, 1.0));
}

double open_area_fraction(const ApertureShape& a) {
    switch (a.shape.kind) {
        case StopShapeKind::circle:
            return 1.0;
        case StopShapeKind::polygon: {
            if (a.circle) return 1.0;
            const int n = a.shape.blades;
            const double r = a.radius_mm;
            const PolygonGeometry g = polygon_geometry(n, a.shape.roundness, r);
            // N triangles of the straight polygon (a h each) and N circular segments on them
            double segment = 0.0;
            const double h = g.half_chord_mm, s = g.sagitta_mm;
            if (s > 0.0) {
                const double rho = (h * h + s * s) / (2.0 * s);
                const double angle = 2.0 * std::asin(std::min(1.0, h / rho));  // the arc's
                segment = 0.5 * rho * rho * x_minus_sin(angle);
            }
            return n * (g.apothem_mm * h + segment) / (kPi * r * r);
        }
        case StopShapeKind::mask: {
            const int m = std::clamp(2 * a.shape.mask->size_px, 1024, kMaxMaskPixels);
            const double r = a.radius_mm, step = 2.0 * r / m;
            double sum = 0.0;
            for (int j = 0; j < m; ++j)
                for (int i = 0; i < m; ++i)
                    sum += mask_transmission(a, -r + (i + 0.5) * step, -r + (j + 0.5) * step);
            return sum * step * step / (kPi * r * r);
        }
    }
    return 1.0;
}

std::string describe(const StopShape& s) {
    switch (s.kind) {
        case StopShapeKind::circle:
            return "circle";
        case StopShapeKind::polygon: {
            const char* name = polygon_name(s.blades);
            std::string text = s.roundness == 0.0
                                   ? fmt::format("{}{}{} straight blades", name ? name : "",
                                                 name ? ": " : "", s.blades)
                                   : fmt::format("{} curved blades (roundness {})", s.blades,
                                                 number_text(s.roundness));
            return fmt::format("{}, rotated {} deg", text, number_text(s.rotation_deg));
        }
        case StopShapeKind::mask:
            return s.mask
                       ? fmt::format("mask {} ({} x {} px), rotated {} deg", s.mask->path,
                                     s.mask->size_px, s.mask->size_px, number_text(s.rotation_deg))
                       : std::string("mask (none loaded)");
    }
    return "?";
}

tl::expected<StopShape, std::string> apply_aperture_overrides(const StopShape& file_shape,
                                                              const ApertureOverrides& o) {
    StopShape out = file_shape;
    if (o.blades && !o.mask_path.empty())
        return Error("aperture_blades: give aperture_blades or aperture_mask, not both");
    if (o.roundness && !o.mask_path.empty())
        return Error("aperture_roundness: a mask has no blades to round");
    if (o.blades) {
        if (*o.blades < kMinBlades || *o.blades > kMaxBlades)
            return Error(fmt::format("aperture_blades: expected an integer from {} to {}, got {}",
                                     kMinBlades, kMaxBlades, *o.blades));
        if (file_shape.kind != StopShapeKind::polygon) out.rotation_deg = 0.0, out.roundness = 0.0;
        out.kind = StopShapeKind::polygon;
        out.blades = *o.blades;
        out.mask.reset();
    }
    if (!o.mask_path.empty()) {
        auto mask = load_aperture_mask(o.mask_path);
        if (!mask) return Error(fmt::format("aperture_mask: {}", mask.error()));
        if (file_shape.kind != StopShapeKind::mask) out.rotation_deg = 0.0;
        out.kind = StopShapeKind::mask;
        out.mask = std::move(*mask);
        out.blades = 0;
        out.roundness = 0.0;
    }
    if (o.roundness) {
        if (out.kind != StopShapeKind::polygon)
            return Error(
                fmt::format("aperture_roundness: the stop has no blades (the lens's stop "
                            "is {}); give aperture_blades too",
                            out.kind == StopShapeKind::circle ? "a circle" : "a mask"));
        if (!std::isfinite(*o.roundness) || *o.roundness < 0.0 || *o.roundness > 1.0)
            return Error(fmt::format(
                "aperture_roundness: expected a number from 0 (straight) to 1 (circle), got {}",
                *o.roundness));
        out.roundness = *o.roundness;
    }
    if (o.rotation_deg) {
        if (out.kind == StopShapeKind::circle)
            return Error(
                "aperture_rotation_deg: the stop is a circle, which has no rotation; give "
                "aperture_blades or aperture_mask too");
        if (!std::isfinite(*o.rotation_deg))
            return Error(fmt::format("aperture_rotation_deg: expected a finite number, got {}",
                                     *o.rotation_deg));
        out.rotation_deg = *o.rotation_deg;
    }
    if (const auto problem = stop_shape_problem(out)) return Error(*problem);
    return out;
}

}  // namespace lensbake::optics
