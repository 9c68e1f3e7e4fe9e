// drydem host: "did you mean ...?" for mistyped subcommands, options and configuration keys.
// One distance for all of them: the optimal string alignment form of Damerau-Levenshtein
// (insertions, deletions, substitutions and swaps of two neighbouring characters, each 1),
// case-insensitive, since a swap ("materail") is the commonest slip of the fingers.
#pragma once
#include <algorithm>
#include <cctype>
#include <string>
#include <string_view>
#include <vector>

namespace drydem {

// Edits that turn a into b (optimal string alignment: no substring is edited twice).
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  auto eq = [](char x, char y) {
    return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
  };
  // Three rows of the (n + 1) x (m + 1) table: the swap looks two rows back.
  std::vector<std::size_t> back(m + 1), prev(m + 1), cur(m + 1);
  for (std::size_t j = 0; j <= m; ++j) prev[j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = eq(a[i - 1], b[j - 1]) ? 0 : 1;
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost});
      if (i > 1 && j > 1 && eq(a[i - 1], b[j - 2]) && eq(a[i - 2], b[j - 1]))
        cur[j] = std::min(cur[j], back[j - 2] + 1);
    }
    std::swap(back, prev);
    std::swap(prev, cur);
  }
  return prev[m];
}

// The most edits a suggestion may be away: a third of the word, at least 1 and at most 3, so a
// short word is not "corrected" into an unrelated one ("info" is not a typo of "run").
inline std::size_t suggestion_threshold(std::string_view word) {
  return std::clamp<std::size_t>(word.size() / 3, 1, 3);
}

// The candidates nearest to word within the threshold, in their order; none when nothing is
// near. A key given without its section or under the wrong one ("--density",
// "--bridge.density") also finds "material.density": the part after the last dot is compared
// on its own too, and counts as near when it is (nearly) exact.
inline std::vector<std::string> nearest(std::string_view word, const std::vector<std::string>& candidates) {
  auto key_part = [](std::string_view s) {
    const auto dot = s.rfind('.');
    return dot == std::string_view::npos ? s : s.substr(dot + 1);
  };
  std::vector<std::string> best;
  std::size_t best_d = suggestion_threshold(word) + 1;
  for (const auto& c : candidates) {
    if (c == word) continue;
    std::size_t d = edit_distance(word, c);
    const std::string_view wk = key_part(word), ck = key_part(c);
    if (wk.size() >= 4 && ck.size() != c.size() && edit_distance(wk, ck) <= (wk.size() >= 8 ? 1u : 0u))
      d = std::min(d, suggestion_threshold(word));
    if (d < best_d) {
      best_d = d;
      best.clear();
    }
    if (d == best_d && std::find(best.begin(), best.end(), c) == best.end()) best.push_back(c);
  }
  return best;
}

// "; did you mean 'X'?" ("'X' or 'Y'", at most three), each with prefix (the dashes of an
// option), or "" when nothing is near.
inline std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates,
                                const std::string& prefix = "") {
  const std::vector<std::string> s = nearest(word, candidates);
  if (s.empty()) return std::string();
  std::string out = "; did you mean ";
  const std::size_t n = std::min<std::size_t>(s.size(), 3);
  for (std::size_t k = 0; k < n; ++k)
    out += (k == 0 ? "" : k + 1 == n ? " or " : ", ") + ("'" + prefix + s[k] + "'");
  return out + "?";
}

}  // namespace drydem
