// drydem host: the start configuration of a filament RVE (MODEL.md section 6): per-bin
// platelet orientations from an evolutionary fit to target orientation tensors, platelets
// placed first without overlap, spheres filling the space left.
#pragma once
#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>
#include <vector>
#include "densify.hpp"
#include "scene.hpp"

namespace drydem {

// Throws ConfigError naming `what` unless A is a valid orientation tensor: symmetric,
// trace 1, positive semi-definite (tolerance 1e-9).
void check_orientation_tensor(const Eigen::Matrix3d& A, const std::string& what);

struct OrientationFit {
  std::vector<Eigen::Vector3d> p;   // unit orientation vectors
  Eigen::Matrix3d achieved = Eigen::Matrix3d::Zero();
  double error = 0;                 // Frobenius norm of achieved - target
  long long iterations = 0;
};

// std::normal_distribution<double>(0, 1) as libstdc++ draws it from a 64-bit engine, value
// for value: Marsaglia's polar method over generate_canonical, which for a 64-bit engine is one
// draw over 2^64. The library's generate_canonical takes a long-double logarithm at every draw
// to find how many draws it needs (one): the demo's start configuration took 5.0 s with it,
// 0.9 s without. test_start_config.cpp holds the two equal.
class PolarNormal {
 public:
  double operator()(std::mt19937_64& rng) {
    if (has_saved_) {
      has_saved_ = false;
      return saved_ * 1.0 + 0.0;   // the library's scaling by stddev and mean, kept for -0.0
    }
    double x, y, r2;
    do {
      x = 2.0 * canonical(rng) - 1.0;
      y = 2.0 * canonical(rng) - 1.0;
      r2 = x * x + y * y;
    } while (r2 > 1.0 || r2 == 0.0);
    const double mult = std::sqrt(-2 * std::log(r2) / r2);
    saved_ = x * mult;
    has_saved_ = true;
    return y * mult * 1.0 + 0.0;
  }

 private:
  static double canonical(std::mt19937_64& rng) {
    static_assert(std::mt19937_64::min() == 0 && std::mt19937_64::max() == ~0ULL, "a 64-bit engine");
    const double v = double(rng()) / 18446744073709551616.0;   // / 2^64, exact
    return v >= 1.0 ? std::nextafter(1.0, 0.0) : v;
  }
  double saved_ = 0;
  bool has_saved_ = false;
};

// A (1+1) evolution strategy on n unit vectors: mutate one vector at a time, keep the
// mutation when the Frobenius error of <p p> against the target does not grow, adapt the
// mutation width by the 1/5 success rule. Stops below `tolerance`. Any valid target is
// reachable exactly with n >= 3 (Schur-Horn); fewer vectors fit what they can.
OrientationFit fit_orientations(const Eigen::Matrix3d& target, int n, std::mt19937_64& rng,
                                double tolerance = 1e-4, long long max_iterations = 2000000);

// A quaternion (w, x, y, z) that turns body x onto p, with a random spin about p.
// spin: "uniform" (a random turn about p), "flat" (the normal as close to z as p allows) or
// "xz" (as close to y: the disc in the x-z plane as far as p allows); platelet.spin.
Eigen::Quaterniond orientation_quaternion(const Eigen::Vector3d& p, std::mt19937_64& rng,
                                          const std::string& spin = "uniform");

struct BinReport {
  int platelets = 0;
  Eigen::Matrix3d target = Eigen::Matrix3d::Zero(), achieved = Eigen::Matrix3d::Zero();
  double fit_error = 0, placed_error = 0;   // of the fit, and of the platelets as placed (final)
  int placed = 0;                           // platelets whose centre ends in this bin
};

struct FilamentReport {
  double lx = 0, ly = 0, lz = 0;
  int platelets = 0;
  long long spheres = 0, dem_particles = 0, platelet_particles = 0;
  double phi_platelets_target = 0, phi_spheres_target = 0, phi_platelets = 0, phi_spheres = 0;
  double platelet_volume = 0;   // of one platelet, m^3 (the solid disc)
  double seconds = 0;
  bool densified = false;       // placed at a reduced size and grown back (densify.hpp)
  DensifyReport densify;
  std::vector<BinReport> bins;
};

// Builds the scene of a `scene.kind = "filament"` configuration. Throws ConfigError for an
// impossible request (a box smaller than a platelet, a filling fraction that random
// insertion cannot reach).
Scene build_filament(const Config& cfg, FilamentReport* report = nullptr);

// The per-bin targets of a configuration (validated).
std::vector<Eigen::Matrix3d> bin_targets(const Config& cfg);

}  // namespace drydem
