// drydem host: reading the configuration (host/config.cpp). Every key of Config is a CLI11 option
// --section.key and a TOML key section.key; only the commands that parse a command line include
// this (CLI11 is a large header), not the engine or the kernels.
#pragma once
#include <istream>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include "config.hpp"

namespace drydem {

// Registers every key on app (used by `run` and `info --scene`).
void add_config_options(CLI::App& app, Config& cfg);
// The TOML text of every key with its value (saved with each run).
std::string resolved_toml(const CLI::App& app);

// TOML 1.0 (toml++) read strictly into CLI11's options: [section] key = v becomes the option
// --section.key, a value of the wrong type, a key given twice, an array of tables or invalid
// TOML is an error naming the line and the column (CLI::ParseError).
class FlatToml : public CLI::ConfigTOML {
 public:
  explicit FlatToml(const CLI::App* app = nullptr) : app_(app) {}
  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override;

 private:
  const CLI::App* app_;
};

}  // namespace drydem
