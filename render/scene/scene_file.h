#pragma once
// Reading scene files (JSON, docs/scene-format.md) into a validated Scene. Unknown or misspelt
// keys, wrong types, out-of-range values, unknown material names and missing or unreadable
// files are errors "file: key.path: what was expected"; a Scene that comes back is complete
// (its meshes loaded, each file once).

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>
#include <tl/expected.hpp>

#include "render/scene/scene.h"

namespace lensbake::render {

tl::expected<Scene, std::string> load_scene(const std::string& path);

// `file` names the scene in messages and gives the folder relative paths start from.
tl::expected<Scene, std::string> parse_scene(std::string_view text, const std::string& file);

// A scene already parsed as JSON (an importer's, render/import/import.h); errors name `file` and
// the key.
tl::expected<Scene, std::string> parse_scene_json(const nlohmann::json& root,
                                                  const std::string& file);

}  // namespace lensbake::render
