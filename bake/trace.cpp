// `bake trace LENS`: exact trace of rays read from stdin through every surface of the lens, last
// to first (optics/trace.h).
//
// Input, one ray per line, lens space (mm), starting on the sensor side:
//     ox oy oz dx dy dz        (dz < 0; the direction need not be normalised)
// Blank lines and lines whose first non-blank character is '#' are skipped.
// Output, one line per ray, in input order:
//     ox oy oz dx dy dz        the ray leaving the first surface: origin on it, unit direction,
//                              17 significant digits (round-trips a double exactly)
//     blocked INDEX REASON     0-based surface row that stopped it; aperture | tir | miss |
//     not_converged error                    the line was malformed (the reason goes to stderr with
//     its line
//                              number; the exit code is then 1, the other lines still run)
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <tl/expected.hpp>

#include "bake/commands.h"
#include "common/optics/lens_file.h"
#include "common/optics/trace.h"

namespace lensbake::bake {

namespace {

bool is_blank(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// The whitespace-separated fields of a line.
std::vector<std::string_view> fields_of(std::string_view line) {
    std::vector<std::string_view> fields;
    size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && is_blank(line[i])) ++i;
        const size_t begin = i;
        while (i < line.size() && !is_blank(line[i])) ++i;
        if (i > begin) fields.push_back(line.substr(begin, i - begin));
    }
    return fields;
}

tl::expected<double, std::string> parse_number(std::string_view field, const char* name) {
    std::string_view digits = field;
    if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') digits.remove_prefix(1);
    double value = 0.0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec == std::errc::result_out_of_range)
        return tl::unexpected(fmt::format("{} '{}' is out of range for a double", name, field));
    if (ec != std::errc() || end != digits.data() + digits.size())
        return tl::unexpected(fmt::format("{} '{}' is not a number", name, field));
    if (!std::isfinite(value))
        return tl::unexpected(fmt::format("{} '{}' is not finite", name, field));
    return value;
}

// One ray line, validated. Errors name what is wrong, without the "stdin:N:" prefix.
tl::expected<optics::LensRay<double>, std::string> parse_ray(
    const std::vector<std::string_view>& fields) {
    static constexpr const char* kNames[6] = {"ox", "oy", "oz", "dx", "dy", "dz"};
    if (fields.size() != 6)
        return tl::unexpected(
            fmt::format("expected 6 numbers (ox oy oz dx dy dz), got {}", fields.size()));
    double v[6];
    for (int k = 0; k < 6; ++k) {
        const auto x = parse_number(fields[k], kNames[k]);
        if (!x) return tl::unexpected(x.error());
        v[k] = *x;
    }
    if (!(v[5] < 0.0))
        return tl::unexpected(fmt::format(
            "dz must be < 0 (rays travel from the sensor toward the object), got {}", fields[5]));
    // |d|^2 must neither underflow to 0 nor overflow: the tracer divides by |d|
    const double length_sq = v[3] * v[3] + v[4] * v[4] + v[5] * v[5];
    if (!(length_sq > 0.0) || !std::isfinite(length_sq))
        return tl::unexpected(
            std::string("the direction's length is 0 or not finite in double precision"));
    optics::LensRay<double> ray;
    ray.o = {v[0], v[1], v[2]};
    ray.d = {v[3], v[4], v[5]};
    return ray;
}

// Reads stdin line by line through a large buffer (std::getline on a stream is several times
// slower for millions of short lines).
class LineReader {
public:
    explicit LineReader(std::FILE* f) : file_(f), buffer_(1 << 20) {}

    // The next line without its '\n'; false at the end of input.
    bool next(std::string& line) {
        line.clear();
        for (;;) {
            if (pos_ == end_) {
                if (eof_) return !line.empty();
                end_ = std::fread(buffer_.data(), 1, buffer_.size(), file_);
                pos_ = 0;
                if (end_ == 0) {
                    eof_ = true;
                    return !line.empty();
                }
            }
            const char* begin = buffer_.data() + pos_;
            const void* nl = std::memchr(begin, '\n', end_ - pos_);
            if (nl) {
                const size_t n = static_cast<const char*>(nl) - begin;
                line.append(begin, n);
                pos_ += n + 1;
                return true;
            }
            line.append(begin, end_ - pos_);
            pos_ = end_;
        }
    }

    bool failed() const { return std::ferror(file_) != 0; }

private:
    std::FILE* file_;
    std::vector<char> buffer_;
    size_t pos_ = 0, end_ = 0;
    bool eof_ = false;
};

// Rays are traced a chunk at a time, through the batched tracer (identical results to the
// scalar one), and printed in input order with the error lines in between.
class Tracer {
public:
    explicit Tracer(const optics::TraceLens<double>& lens) : lens_(lens) {}

    void add_ray(const optics::LensRay<double>& ray) {
        order_.push_back(static_cast<int>(rays_.size()));
        rays_.push_back(ray);
        if (order_.size() >= kChunk) flush();
    }
    void add_error() {
        order_.push_back(kErrorLine);
        if (order_.size() >= kChunk) flush();
    }

    // Traces what is pending and writes it to stdout; false once a write to stdout failed.
    bool flush() {
        results_.resize(rays_.size());
        for (size_t begin = 0; begin < rays_.size(); begin += optics::kTraceBatch) {
            const int count =
                static_cast<int>(std::min<size_t>(optics::kTraceBatch, rays_.size() - begin));
            for (int l = 0; l < count; ++l) optics::set_lane(batch_, l, rays_[begin + l]);
            optics::trace_batch_to_object(lens_, batch_, count);
            for (int l = 0; l < count; ++l) results_[begin + l] = optics::lane_result(batch_, l);
        }
        fmt::memory_buffer text;
        for (const int k : order_) {
            if (k == kErrorLine) {
                fmt::format_to(std::back_inserter(text), "error\n");
                continue;
            }
            const auto& r = results_[k];
            if (r.passed()) {
                fmt::format_to(std::back_inserter(text),
                               "{:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n", r.ray.o.x,
                               r.ray.o.y, r.ray.o.z, r.ray.d.x, r.ray.d.y, r.ray.d.z);
            } else {
                fmt::format_to(std::back_inserter(text), "blocked {} {}\n", r.blocked_at,
                               optics::to_string(r.reason));
            }
        }
        order_.clear();
        rays_.clear();
        ok_ = ok_ && std::fwrite(text.data(), 1, text.size(), stdout) == text.size();
        return ok_;
    }
    bool ok() const { return ok_; }

private:
    static constexpr size_t kChunk = 8192;
    static constexpr int kErrorLine = -1;
    const optics::TraceLens<double>& lens_;
    std::vector<int> order_;  // per pending output line: index into rays_, or kErrorLine
    std::vector<optics::LensRay<double>> rays_;
    std::vector<optics::TraceResult<double>> results_;
    optics::RayBatch batch_;
    bool ok_ = true;
};

// Exit code: 0, or 1 when the lens could not be read, a line was malformed or output failed.
int run_trace(const std::string& lens_path) {
    const auto lens = optics::load_lens(find_lens_file(lens_path));
    if (!lens) {
        fmt::print(stderr, "bake trace: {}\n", lens.error());
        return 1;
    }
    const auto trace_lens = optics::make_trace_lens<double>(*lens);
    Tracer tracer(trace_lens);
    LineReader reader(stdin);
    std::string line;
    int line_number = 0;
    int bad_lines = 0;
    while (tracer.ok() && reader.next(line)) {
        ++line_number;
        const auto fields = fields_of(line);
        if (fields.empty() || fields[0].front() == '#') continue;
        const auto ray = parse_ray(fields);
        if (ray) {
            tracer.add_ray(*ray);
        } else {
            // flush first, so that stderr and stdout stay in step when both go to a terminal
            tracer.flush();
            std::fflush(stdout);
            fmt::print(stderr, "bake trace: stdin:{}: {}\n", line_number, ray.error());
            tracer.add_error();
            ++bad_lines;
        }
    }
    const bool output_ok = tracer.flush() && std::fflush(stdout) == 0;
    if (reader.failed()) {
        fmt::print(stderr, "bake trace: stdin: read error: {}\n", std::strerror(errno));
        return 1;
    }
    if (!output_ok) {
        fmt::print(stderr, "bake trace: stdout: write error: {}\n", std::strerror(errno));
        return 1;
    }
    return bad_lines > 0 ? 1 : 0;
}

}  // namespace

void add_trace_command(CLI::App& app, int& exit_code) {
    auto lens_path = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand(
        "trace",
        "Trace rays read from stdin (ox oy oz dx dy dz per line, lens space mm, dz < 0) exactly "
        "through the lens; print each ray leaving the first surface, or 'blocked INDEX REASON'");
    cmd->add_option("lens", *lens_path, "Lens file (.lens, pbrt .dat or Zemax .zmx)")->required();
    cmd->callback([lens_path, &exit_code] { exit_code = run_trace(*lens_path); });
}

}  // namespace lensbake::bake
