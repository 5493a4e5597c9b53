#include "render/scene/mtl.h"

#include <filesystem>
#include <set>
#include <string_view>

#include <fmt/format.h>

#include "common/config/input_file.h"
#include "common/config/printable.h"
#include "render/scene/text_fields.h"

namespace lensbake::render {

namespace {

// The largest .mtl file read: a library of thousands of materials is a few hundred kB.
constexpr std::uint64_t kMaxMtlFileBytes = std::uint64_t{64} << 20;

}  // namespace

tl::expected<MtlLibrary, std::string> load_mtl(const std::string& path) {
    const auto text = config::read_input_file(path, kMaxMtlFileBytes, "material library");
    if (!text) return tl::unexpected(text.error());
    const std::filesystem::path folder = std::filesystem::path(path).parent_path();
    MtlLibrary lib;
    std::set<std::string> noted;  // keywords already listed as skipped
    std::vector<std::string_view> fields;
    std::size_t line_number = 0;
    const std::string_view all(*text);
    std::size_t at = 0;
    std::string_view line;
    while (text::next_line(all, at, line_number, line)) {
        text::split_fields(line, fields);
        if (fields.empty()) continue;
        const auto fail = [&](const std::string& message) {
            return tl::unexpected(fmt::format("{}:{}: {}", path, line_number, message));
        };
        const auto note = [&](const std::string& message) {
            lib.notes.push_back(fmt::format("{}:{}: {}", path, line_number, message));
        };
        const std::string keyword(fields[0]);
        if (keyword == "newmtl") {
            if (fields.size() < 2) return fail("newmtl needs a name");
            MtlMaterial m;
            m.name =
                std::string(line.substr(static_cast<std::size_t>(fields[1].data() - line.data())));
            while (!m.name.empty() && text::is_space(m.name.back())) m.name.pop_back();
            m.file = path;
            m.line = line_number;
            for (const MtlMaterial& other : lib.materials)
                if (other.name == m.name)
                    return fail(fmt::format("material \"{}\" is defined twice (first at line {})",
                                            config::printable(m.name), other.line));
            lib.materials.push_back(std::move(m));
            continue;
        }
        if (lib.materials.empty())
            return fail(fmt::format("'{}' before any newmtl", config::printable(keyword)));
        MtlMaterial& m = lib.materials.back();
        // one number in [lo, hi]
        const auto number = [&](float lo, float hi) -> tl::expected<float, std::string> {
            if (fields.size() != 2)
                return fail(
                    fmt::format("{} takes one number, got {} fields", keyword, fields.size() - 1));
            const auto v = text::parse_float(fields[1]);
            if (!v || *v < lo || *v > hi)
                return fail(fmt::format("{}: '{}' is not a number in [{:g}, {:g}]", keyword,
                                        config::printable(fields[1]), lo, hi));
            return *v;
        };
        // a colour: r, or r g b, each in [0, 1] (`spectral` and `xyz` forms are refused)
        const auto colour = [&]() -> tl::expected<glm::vec3, std::string> {
            if (fields.size() != 2 && fields.size() != 4)
                return fail(fmt::format("{} takes r or r g b (numbers in [0, 1]), got {} fields",
                                        keyword, fields.size() - 1));
            glm::vec3 c;
            for (std::size_t k = 0; k < 3; ++k) {
                const std::string_view field = fields[fields.size() == 2 ? 1 : k + 1];
                const auto v = text::parse_float(field);
                if (!v || *v < 0.0f || *v > 1.0f)
                    return fail(fmt::format("{}: '{}' is not a number in [0, 1]", keyword,
                                            config::printable(field)));
                c[static_cast<int>(k)] = *v;
            }
            return c;
        };
        // a map: options (skipped, noted), then the file name, resolved against the folder
        const auto map = [&]() -> tl::expected<std::string, std::string> {
            if (fields.size() < 2) return fail(fmt::format("{} needs a file name", keyword));
            if (fields.size() > 2)
                note(fmt::format("{}: options before the file name are not applied ({})", keyword,
                                 config::printable(std::string(line.substr(
                                     static_cast<std::size_t>(fields[1].data() - line.data()),
                                     static_cast<std::size_t>(fields[fields.size() - 2].data() +
                                                              fields[fields.size() - 2].size() -
                                                              fields[1].data()))))));
            const std::filesystem::path file(std::string(fields.back()));
            const std::filesystem::path resolved = file.is_absolute() ? file : folder / file;
            std::error_code ec;
            if (!std::filesystem::is_regular_file(resolved, ec))
                return fail(fmt::format("{}: file not found: {}", keyword,
                                        config::printable(resolved.string())));
            return resolved.string();
        };
        tl::expected<void, std::string> ok;
        const auto set = [&](auto&& value, auto& target) {
            if (!value) {
                ok = tl::unexpected(value.error());
                return;
            }
            target = *value;
        };
        if (keyword == "Kd") {
            set(colour(), m.kd);
        } else if (keyword == "Ks") {
            set(colour(), m.ks);
        } else if (keyword == "Ke") {
            // emission may exceed 1
            if (fields.size() != 2 && fields.size() != 4) return fail("Ke takes r or r g b");
            for (std::size_t k = 0; k < 3; ++k) {
                const std::string_view field = fields[fields.size() == 2 ? 1 : k + 1];
                const auto v = text::parse_float(field);
                if (!v || *v < 0.0f || *v > 1e6f)
                    return fail(fmt::format("Ke: '{}' is not a number in [0, 1e6]",
                                            config::printable(field)));
                m.ke[static_cast<int>(k)] = *v;
            }
        } else if (keyword == "Tf") {
            set(colour(), m.tf);
        } else if (keyword == "Ns") {
            set(number(0.0f, 1e4f), m.ns);
        } else if (keyword == "Ni") {
            set(number(0.0f, 10.0f), m.ni);
        } else if (keyword == "d") {
            set(number(0.0f, 1.0f), m.d);
        } else if (keyword == "Tr") {
            float tr = 0.0f;
            set(number(0.0f, 1.0f), tr);
            m.d = 1.0f - tr;
        } else if (keyword == "illum") {
            float illum = 0.0f;
            set(number(0.0f, 10.0f), illum);
            if (ok && illum != static_cast<float>(static_cast<int>(illum)))
                return fail("illum takes an integer 0..10");
            m.illum = static_cast<int>(illum);
        } else if (keyword == "Pr") {
            set(number(0.0f, 1.0f), m.pr);
        } else if (keyword == "Pm") {
            set(number(0.0f, 1.0f), m.pm);
        } else if (keyword == "map_Kd") {
            set(map(), m.map_kd);
        } else if (keyword == "norm") {
            set(map(), m.norm);
        } else if (keyword == "map_Bump" || keyword == "bump") {
            set(map(), m.bump);
            m.bump_line = line_number;
        } else if (keyword == "map_Pr") {
            set(map(), m.map_pr);
        } else if (keyword == "map_Pm") {
            set(map(), m.map_pm);
        } else if (noted.insert(keyword).second) {
            note(fmt::format("'{}' is not used (docs/import.md, \"OBJ materials\")",
                             config::printable(keyword)));
        }
        if (!ok) return tl::unexpected(ok.error());
    }
    return lib;
}

}  // namespace lensbake::render
