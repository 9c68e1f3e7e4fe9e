// drydem host: scenes (particle sets) from CSV files or generators.
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "config.hpp"
#include "shapes.hpp"

namespace drydem {

// A rigid body's start: its shape (index into Scene::shapes), centre of mass, orientation
// (Hamilton quaternion body -> lab, scalar first), velocity and angular velocity (lab).
struct BodyInit {
  int shape = 0;
  double x = 0, y = 0, z = 0;
  double q[4] = {1, 0, 0, 0};
  double v[3] = {0, 0, 0};
  double w[3] = {0, 0, 0};
};

// Free spheres in SI units, on the host, in file order, and rigid bodies.
struct Scene {
  // The periodic box the scene fills when it differs from box.lx, box.ly (a tiled file
  // scene: tile_x box.lx by tile_y box.ly); 0: the configuration's box.
  double lx = 0, ly = 0;
  std::vector<Shape> shapes;
  std::vector<BodyInit> bodies;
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
// Bodies from a CSV with columns x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz (all of shape 0).
std::vector<BodyInit> read_bodies_csv(const std::string& path);

}  // namespace drydem
