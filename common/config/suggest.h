#pragma once
// "Did you mean": the closest of a set of valid names to a misspelt one, for scene keys and
// command-line options alike.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace lensbake::config {

// Edit distance (insertions, deletions, substitutions).
std::size_t edit_distance(std::string_view a, std::string_view b);

// The valid name closest to `word` when it is close enough to be a misspelling of it (an edit
// distance of at most max(2, |word| / 3), or one being a prefix of the other), else empty.
std::string closest_name(std::string_view word, const std::vector<std::string>& valid);

}  // namespace lensbake::config
