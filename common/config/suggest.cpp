#include "common/config/suggest.h"

#include <algorithm>
#include <limits>

namespace lensbake::config {

std::size_t edit_distance(std::string_view a, std::string_view b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
        std::size_t diagonal = row[0];
        row[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t up = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
            diagonal = up;
        }
    }
    return row[b.size()];
}

std::string closest_name(std::string_view word, const std::vector<std::string>& valid) {
    std::string best;
    std::size_t best_distance = std::numeric_limits<std::size_t>::max();
    for (const std::string& name : valid) {
        const std::size_t d = edit_distance(word, name);
        if (d < best_distance) best_distance = d, best = name;
    }
    // a prefix ("rotate" for "rotate_deg") counts as close
    for (const std::string& name : valid)
        if (best_distance > 2 && word.size() >= 3 &&
            (name.starts_with(word) || word.starts_with(name)))
            best_distance = 0, best = name;
    if (!best.empty() && best_distance <= std::max<std::size_t>(2, word.size() / 3)) return best;
    return {};
}

}  // namespace lensbake::config
