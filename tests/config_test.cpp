// Reading what a user names (common/config): only regular files, never more than a kind's
// limit (input_file.h); JSON numbers that overflow a double (json_fields.h); text from files
// escaped before it is printed (printable.h).
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <catch2/catch.hpp>

#include "common/cache/reader.h"
#include "common/config/input_file.h"
#include "common/config/json_fields.h"
#include "common/config/printable.h"
#include "common/optics/aperture_shape.h"
#include "common/optics/lens_file.h"
#include "tests/fifo.h"
#include "tests/test_helpers.h"

using namespace lensbake;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    return testing::temp_dir_named("config");
}

std::string write_file(const std::string& name, const std::string& text) {
    const fs::path p = temp_dir() / name;
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
}

// The error a reader gives for `path`, or "(read)" when it reads it.
using Reader = std::function<std::string(const std::string& path)>;

template <class T>
std::string error_or_read(const tl::expected<T, std::string>& r) {
    return r ? std::string("(read)") : r.error();
}

struct NamedReader {
    const char* name;
    Reader read;
};

const NamedReader kReaders[] = {
    {"scene", [](const std::string& p) { return error_or_read(config::load_json(p)); }},
    {"lens", [](const std::string& p) { return error_or_read(optics::load_lens(p)); }},
    {"mask", [](const std::string& p) { return error_or_read(optics::load_aperture_mask(p)); }},
    {"cache", [](const std::string& p) { return error_or_read(cache::CacheReader::open(p)); }},
    {"check",
     [](const std::string& p) {
         return error_or_read(config::check_input_file(p, 1 << 20, "volume file"));
     }},
};

}  // namespace

TEST_CASE("input_file: every reader refuses a FIFO without blocking", "[config]") {
    const NamedReader& reader = GENERATE(from_range(std::begin(kReaders), std::end(kReaders)));
    CAPTURE(reader.name);
    const auto call = testing::call_on_fifo(
        temp_dir() / (std::string("fifo-") + reader.name + ".lens"), reader.read);
    REQUIRE(call.made);
    CHECK(call.in_time);
    CHECK_THAT(call.result, Contains("not a regular file (a FIFO)"));
}

TEST_CASE("input_file: every reader refuses a device and a directory", "[config]") {
    const NamedReader& reader = GENERATE(from_range(std::begin(kReaders), std::end(kReaders)));
    CAPTURE(reader.name);
    // /dev/zero never ends: a reader that read it would stop only at its limit. Through a link
    // named as the reader wants (a lens file's extension says its format).
    const fs::path zero = temp_dir() / (std::string("zero-") + reader.name + ".lens");
    fs::remove(zero);
    fs::create_symlink("/dev/zero", zero);
    CHECK_THAT(reader.read(zero.string()),
               Contains(zero.string() + ": not a regular file (a character device)"));
    const fs::path dir = temp_dir() / (std::string("dir-") + reader.name + ".lens");
    fs::create_directories(dir);
    CHECK_THAT(reader.read(dir.string()), Contains("not a regular file (a directory)"));
}

TEST_CASE("input_file: reads a regular file up to its limit, not a byte more", "[config]") {
    const std::size_t limit =
        GENERATE(std::size_t{0}, std::size_t{1}, std::size_t{4096}, std::size_t{100000});
    CAPTURE(limit);
    const std::string exact = write_file("exact", std::string(limit, 'x'));
    const auto read = config::read_input_file(exact, limit, "test file");
    REQUIRE(read);
    CHECK(read->size() == limit);
    const std::string over = write_file("over", std::string(limit + 1, 'x'));
    const auto refused = config::read_input_file(over, limit, "test file");
    REQUIRE_FALSE(refused);
    CHECK_THAT(refused.error(), Contains(over + ": larger than "));
    CHECK_THAT(refused.error(), Contains("too large for a test file"));
    const auto checked = config::check_input_file(over, limit, "test file");
    REQUIRE_FALSE(checked);
    CHECK(checked.error() == refused.error());
    const auto missing =
        config::read_input_file((temp_dir() / "missing").string(), 10, "lens file");
    REQUIRE_FALSE(missing);
    CHECK_THAT(missing.error(), Contains("missing: cannot open the lens file: No such file"));
}

TEST_CASE("input_file: limits print as units", "[config]") {
    CHECK(config::byte_size_text(config::kMaxSceneFileBytes) == "64 MiB");
    CHECK(config::byte_size_text(config::kMaxMeshFileBytes) == "1 GiB");
    CHECK(config::byte_size_text(optics::max_lens_file_bytes) == "1 MiB");
    CHECK(config::byte_size_text(1000) == "1000 bytes");
    CHECK(config::byte_size_text(1536) == "1536 bytes");
}

TEST_CASE("json_fields: a number that overflows a double names its place and key", "[config]") {
    struct Case {
        const char* text;
        const char* error;
    };
    const Case c = GENERATE(Case{R"({"film": {"exposure": 1e999}})",
                                 "s.json:1:23: film.exposure: number out of range: "
                                 "1e999"},
                            Case{"{\n  \"camera\": {\n    \"focus_m\": -2e400\n  }\n}",
                                 "s.json:3:16: camera.focus_m: number out of range: -2e400"},
                            Case{R"({"shapes": [{"center": [0, 0, 1e999]}]})",
                                 "s.json:1:31: shapes[0].center[2]: number out of range: 1e999"},
                            Case{R"({"lights": [1, {"a": [[5], 1E+999]}]})",
                                 "s.json:1:28: lights[1].a[1]: number out of range: 1E+999"},
                            Case{R"(1e999)", "s.json:1:1: number out of range: 1e999"});
    CAPTURE(c.text);
    const auto parsed = config::parse_json(c.text, "s.json");
    REQUIRE_FALSE(parsed);
    CHECK(parsed.error() == c.error);
    // the largest doubles still parse
    CHECK(config::parse_json(R"({"a": 1.7976931348623157e308, "b": -1e-400})", "s.json"));
}

TEST_CASE("json_fields: numbers in ranges, with readable bounds", "[config]") {
    const nlohmann::json j = nlohmann::json::parse(R"({"a": 5, "b": 0, "c": [1, 2, 3e7]})");
    config::JsonFields f(j, "s.json", "x");
    CHECK(f.number_in("a", 0.0, {0.0, 10.0, false, ""}) == 5.0);
    CHECK(f.ok());
    f.number_in("b", 1.0, {0.0, 1e6, true, "m"});
    CHECK_FALSE(f.ok());
    CHECK(f.finish().error() == "s.json: x.b: expected a number in (0, 1e6] m, got 0");
    config::JsonFields g(j, "s.json", "x");
    g.vec3_within("c", glm::dvec3(0.0), 1e6, "m");
    CHECK(g.finish().error() ==
          "s.json: x.c: expected [x, y, z] with |x|, |y|, |z| <= 1e6 m, got "
          "[1,2,30000000.0]");
    CHECK(config::number_text(1e-6) == "1e-6");
    CHECK(config::number_text(1e20) == "1e20");
    CHECK(config::number_text(0.25) == "0.25");
    CHECK(config::range_text({-64, 64, false, "stops"}) == "[-64, 64] stops");
}

TEST_CASE("printable: no control character survives", "[config]") {
    struct Case {
        std::string in, out;
    };
    const Case c = GENERATE(Case{"plain name-1.0", "plain name-1.0"},
                            Case{"\x1b[31mred\x1b[0m", "\\x1b[31mred\\x1b[0m"},
                            Case{"a\tb\nc\rd\\e", "a\\tb\\nc\\rd\\\\e"},
                            Case{std::string("nul\0x", 5), "nul\\x00x"}, Case{"\x7f", "\\x7f"},
                            Case{"\xc2\x9b"
                                 "2J",
                                 "\\u009b2J"},  // C1 CSI in UTF-8
                            Case{"caf\xc3\xa9 \xe2\x80\xa8", "caf\xc3\xa9 \\u2028"},
                            Case{"\xff\xc3", "\\xff\\xc3"},  // not UTF-8
                            Case{"\xe2\x82", "\\xe2\\x82"});
    CAPTURE(c.in);
    const std::string out = config::printable(c.in);
    CHECK(out == c.out);
    for (const char ch : out) CHECK((static_cast<unsigned char>(ch) >= 0x20 && ch != 0x7f));
}

TEST_CASE("json_fields: keys and values from the file are escaped in messages", "[config]") {
    const nlohmann::json j = nlohmann::json::parse("{\"\\u001b]0;title\\u0007\": 1}");
    config::JsonFields f(j, "s.json", "camera");
    const auto done = f.finish();
    REQUIRE_FALSE(done);
    CHECK(done.error() == "s.json: camera.\\x1b]0;title\\x07: unknown key");
    const auto dup = config::parse_json("{\"\\u001b\": 1, \"\\u001b\": 2}", "s.json");
    REQUIRE_FALSE(dup);
    CHECK(dup.error() == "s.json: duplicate key \"\\x1b\"");
}
