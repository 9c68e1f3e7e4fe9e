// drydem host: densification of a start configuration by particle growth (MODEL.md section 6).
// The scene is placed at a reduced size s0 < 1 (every length of every object times s0, the
// counts of the full-size target), then grown back to full size in small steps; after each
// step the overlaps are relaxed geometrically: every object moves by the mean of the half
// overlaps of its contacts, a platelet also turns about its own orientation vector p (so p,
// and every bin's orientation tensor, stay exactly as fitted), and every object's centre
// stays in its clamp range (a sphere between the plate and the top, a platelet in its bin;
// a platelet's particles meet the plate and the top as contacts). No friction, no dynamics: the packing it reaches is that of frictionless
// objects pushed apart, and it ends with every overlap below `tolerance` x the smaller radius.
#pragma once
#include <Eigen/Dense>
#include <vector>
#include "shapes.hpp"

namespace drydem {

struct DensifyObjects {
  double lx = 0, ly = 0, lz = 0;           // periodic lengths; the height (plate at 0, top at lz), m
  // Platelets: centre of mass, rotation body -> lab (p = R e_x is held; the spin about p is
  // free and comes back in rot), clamp range of the centre's z (its bin).
  const Shape* shape = nullptr;
  std::vector<Eigen::Vector3d> com;
  std::vector<Eigen::Matrix3d> rot;
  std::vector<double> zlo, zhi;
  bool platelets_full_size = false;        // only the spheres grow from s0
  // Spheres: centres, one radius, clamp range [sphere_zlo, sphere_zhi].
  std::vector<Eigen::Vector3d> sphere;
  double sphere_radius = 0, sphere_zlo = 0, sphere_zhi = 0;
};

struct DensifyReport {
  double start_scale = 1;       // s0
  int stages = 0;               // growth steps
  long long iterations = 0;     // relaxation sweeps in all
  int backoffs = 0;             // local jams relieved by a step back in size
  double max_overlap = 0;       // largest overlap at the end / the smaller radius of the pair
  double seconds = 0;
};

// Grows the objects from `s0` to full size and relaxes them, in place. Throws ConfigError
// when the relaxation stalls (the composition does not pack with these shapes and
// orientations) after `max_iterations` sweeps. `log` prints one line per stage to stderr.
DensifyReport densify(DensifyObjects& obj, double s0, double tolerance, long long max_iterations, bool log);

}  // namespace drydem
