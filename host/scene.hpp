// drydem host: scenes (particle sets) from CSV files or generators.
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "config.hpp"

namespace drydem {

// Particles in SI units, on the host, in file order.
struct Scene {
  std::vector<std::int64_t> id;
  std::vector<int> body;
  std::vector<double> x, y, z, vx, vy, vz, wx, wy, wz, radius;
  std::size_t size() const { return id.size(); }
  void push(std::int64_t i, int b, const double (&v)[10]);
};

// The CSV columns (header names); others are ignored. Throws ConfigError naming the
// file, line and column of a problem.
extern const char* const kSceneColumns[12];
Scene read_scene_csv(const std::string& path);
void write_scene_csv(const std::string& path, const Scene& s);
// Builds the scene a configuration describes (file, tiling, height cut, lattice).
Scene make_scene(const Config& cfg);

}  // namespace drydem
