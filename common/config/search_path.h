#pragma once
// Where lensbake looks for the files a scene or a command line names by a relative path (lens
// files, aperture masks, meshes, volumes) and where lens caches go.
//
// A relative path is looked for, in order:
//   1. the folder it is relative to (the scene file's folder; the working folder for options)
//   2. each folder of LENSBAKE_LENS_PATH (colon-separated) and of --lens-path, in that order
//   3. the data folder: <prefix>/share/lensbake for an installed binary, else the source tree
//      the binary was built from (so that "lenses/double-gauss-50mm.lens" works anywhere)
// Lens caches: --cache-dir, else LENSBAKE_CACHE_DIR, else caches/ in the source tree for a
// build-tree binary, $XDG_CACHE_HOME/lensbake (~/.cache/lensbake) for an installed one.

#include <string>
#include <vector>

namespace lensbake::config {

// The folders of step 2, then the data folder (step 3).
std::vector<std::string> search_folders();

// Sets the command line's --lens-path folders (colon-separated), searched after the
// environment's. Called once, by main(), before anything is looked up.
void set_lens_path_option(const std::string& folders);

// Sets the command line's --cache-dir. Called once, by main().
void set_cache_dir_option(const std::string& folder);

// The data folder (step 3).
const std::string& data_folder();

// Resolves `path`: absolute paths as they are, relative ones as above. Empty when no regular
// file of that name exists.
std::string resolve_data_path(const std::string& path, const std::string& first_folder);

// "scenes/, /opt/lenses, /usr/share/lensbake": the folders resolve_data_path tries, for
// messages.
std::string describe_search_path(const std::string& first_folder);

// The absolute path of a program beside the running one ("bake" beside "render"), or just its
// name when it is not there (then it is looked for on PATH).
std::string sibling_program(const std::string& name);

// Where lens caches are written and looked for.
std::string cache_folder();

}  // namespace lensbake::config
