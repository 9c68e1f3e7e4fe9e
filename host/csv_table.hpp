// drydem host: CSV tables read strictly (scenes, bodies, platelet shapes): a header of
// exactly the expected columns in any order, one value a cell, errors naming file, line and
// column.
#pragma once
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>
#include "config.hpp"

namespace drydem {

inline std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(line);
  while (std::getline(is, cur, ',')) {
    auto b = cur.find_first_not_of(" \t\r"), e = cur.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? std::string() : cur.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

inline bool csv_blank(const std::string& line) { return line.find_first_not_of(" \t\r") == std::string::npos; }
inline bool csv_comment(const std::string& line) {
  const auto b = line.find_first_not_of(" \t\r");
  return b != std::string::npos && line[b] == '#';
}

// A CSV table with a header of exactly the given columns, in any order. A UTF-8 byte-order
// mark, blank lines and lines starting with '#' are skipped; a duplicate, unknown or missing
// column, and a row with more or fewer cells than the header, are errors naming the line and
// the column.
class CsvTable {
 public:
  CsvTable(const std::string& key, const std::string& path, std::vector<std::string> columns)
      : key_(key), path_(path), names_(std::move(columns)), in_(path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path_, ec)) throw ConfigError(key_ + ": '" + path_ + "' is a folder, not a CSV file");
    if (!in_) throw ConfigError(key_ + ": cannot open '" + path_ + "'");
    std::string line;
    bool found = false;
    while (std::getline(in_, line)) {
      ++lineno_;
      if (lineno_ == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
      if (csv_blank(line) || csv_comment(line)) continue;
      found = true;
      break;
    }
    if (!found) throw ConfigError(key_ + ": '" + path_ + "' is empty (no header line)");
    const auto header = split_csv(line);
    col_.assign(names_.size(), -1);
    for (std::size_t h = 0; h < header.size(); ++h) {
      std::size_t k = 0;
      while (k < names_.size() && names_[k] != header[h]) ++k;
      if (k == names_.size())
        throw ConfigError(where() + ": unknown column '" + header[h] + "' in the header (the columns are " + list() +
                          ")");
      if (col_[k] >= 0)
        throw ConfigError(where() + ": column '" + header[h] + "' appears twice in the header (cells " +
                          std::to_string(col_[k] + 1) + " and " + std::to_string(h + 1) + ")");
      col_[k] = static_cast<int>(h);
    }
    for (std::size_t k = 0; k < names_.size(); ++k)
      if (col_[k] < 0) throw ConfigError(where() + ": the header has no column '" + names_[k] + "' (needs " + list() + ")");
    width_ = header.size();
  }

  // The next data row; false at the end.
  bool next() {
    std::string line;
    while (std::getline(in_, line)) {
      ++lineno_;
      if (csv_blank(line) || csv_comment(line)) continue;
      cells_ = split_csv(line);
      if (cells_.size() != width_)
        throw ConfigError(where() + ": " + std::to_string(cells_.size()) + " cells, the header has " +
                          std::to_string(width_));
      return true;
    }
    return false;
  }
  const std::string& cell(std::size_t k) const { return cells_[static_cast<std::size_t>(col_[k])]; }
  std::string where() const { return key_ + ": " + path_ + ":" + std::to_string(lineno_); }
  std::string where(std::size_t k) const { return where() + ": column '" + names_[k] + "'"; }

  double real(std::size_t k) const {
    const std::string& t = cell(k);
    double v = 0;
    std::size_t pos = 0;
    try {
      v = std::stod(t, &pos);
    } catch (...) {
      pos = std::string::npos;
    }
    if (pos != t.size() || !std::isfinite(v)) throw ConfigError(where(k) + ": '" + t + "' is not a finite number");
    return v;
  }
  // A decimal integer, exactly: no rounding through a double, no overflow.
  std::int64_t integer(std::size_t k) const {
    const std::string& t = cell(k);
    std::int64_t v = 0;
    const char* b = t.data();
    if (!t.empty() && t[0] == '+') ++b;
    const auto r = std::from_chars(b, t.data() + t.size(), v);
    if (r.ec == std::errc::result_out_of_range)
      throw ConfigError(where(k) + ": " + t + " is outside the 64-bit integer range");
    if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size())
      throw ConfigError(where(k) + ": '" + t + "' is not an integer");
    return v;
  }

 private:
  std::string list() const {
    std::string l;
    for (const auto& n : names_) l += (l.empty() ? "" : ",") + n;
    return l;
  }
  std::string key_, path_;
  std::vector<std::string> names_;
  std::ifstream in_;
  std::vector<int> col_;
  std::vector<std::string> cells_;
  std::size_t width_ = 0, lineno_ = 0;
};

}  // namespace drydem
