// Helpers shared by the tests: a configuration with every term off, scenes built in code.
#pragma once
#include "drydem/constants.hpp"
#include <gtest/gtest.h>
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <system_error>
#include "config.hpp"
#include "engine.hpp"
#include "scene.hpp"

namespace drydem::test {

// Paths baked in at build time; the environment overrides them where the tests run on
// another machine (scripts/device-check).
inline std::string binary_path() {
  const char* e = std::getenv("DRYDEM_BINARY");
  return e && *e ? e : DRYDEM_BINARY;
}
inline std::string peer_data_path() {
  const char* e = std::getenv("DRYDEM_PEER_DATA");
  return e && *e ? e : DRYDEM_PEER_DATA;
}

// Scratch folders TMP/drydem-test-SUITE-PID, one set per test process (ctest runs each test in
// a process of its own). They are removed when the process's tests pass and kept, named on
// stderr, when one fails; DRYDEM_KEEP_TEST_FILES=1 keeps them always. scripts/test fails a
// passing suite that leaves one behind.
namespace detail {
inline std::set<std::filesystem::path>& scratch_roots() {
  static std::set<std::filesystem::path> roots;
  return roots;
}
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    const char* k = std::getenv("DRYDEM_KEEP_TEST_FILES");
    const bool keep = k != nullptr && *k != '\0' && std::string(k) != "0";
    const bool passed = ::testing::UnitTest::GetInstance()->Passed();
    for (const auto& d : scratch_roots()) {
      std::error_code ec;
      if (!std::filesystem::exists(d, ec)) continue;
      if (passed && !keep) {
        std::filesystem::remove_all(d, ec);
        if (ec) std::fprintf(stderr, "test files: could not remove %s: %s\n", d.c_str(), ec.message().c_str());
      } else {
        std::fprintf(stderr, "test files kept in %s\n", d.c_str());
      }
    }
  }
};
inline ::testing::Environment* const kScratchCleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);
}  // namespace detail

// TMP/drydem-test-SUITE-PID (not created): removed at the end of a passing test process.
inline std::filesystem::path scratch_root(const std::string& suite) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / ("drydem-test-" + suite + "-" + std::to_string(getpid()));
  detail::scratch_roots().insert(d);
  return d;
}

// An empty folder TMP/drydem-test-SUITE-PID/NAME (removed with its root: scratch_root).
inline std::filesystem::path scratch_dir(const std::string& suite, const std::string& name) {
  const std::filesystem::path d = scratch_root(suite) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

using drydem::kPi;   // drydem/constants.hpp
constexpr double kR = 0.25e-6;      // the paper's DEM radius, m
constexpr double kRho = 4000;       // kg/m^3

inline double sphere_mass(double R = kR, double rho = kRho) { return 4.0 / 3.0 * kPi * rho * R * R * R; }

// Every force term off, no box, a fixed tiny step: tests switch on what they check.
inline Config bare() {
  Config c;
  c.scene.kind = "file";
  c.box.periodic = false;
  c.gravity.enabled = false;
  c.fluid.drag = false;
  c.wall.enabled = false;
  c.bridge.enabled = false;
  c.material.friction = 0;
  c.material.rolling_friction = 0;
  c.material.contact_viscosity = 0;
  c.time.dt = 1e-11;
  c.neighbor.skin = 2e-8;
  c.run.progress = false;
  return c;
}

// bare() with the plate, gravity, friction, rolling resistance and normal damping at the
// material's usual values, and the adaptive step: a particle that settles on the plate.
inline Config on_the_plate(double gz = -9.81) {
  Config c = bare();
  c.wall.enabled = true;
  c.gravity.enabled = true;
  c.gravity.gz = gz;
  c.material.friction = 0.2;
  c.material.rolling_friction = 0.3e-3;
  c.material.contact_viscosity = 0.1;
  c.time.dt = 0;
  return c;
}

inline void add(Scene& s, double x, double y, double z, double vx = 0, double vy = 0, double vz = 0,
                double wx = 0, double wy = 0, double wz = 0, double R = kR) {
  const double v[10] = {x, y, z, vx, vy, vz, wx, wy, wz, R};
  s.push(static_cast<std::int64_t>(s.size()), -1, v);
}

// Random non-trivially overlapping packing in a box (periodic or not).
inline Scene random_packing(int n, double lx, double ly, double lz, unsigned seed, double rmin = 0.2e-6,
                            double rmax = 0.3e-6, double vscale = 0.01) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Scene s;
  for (int i = 0; i < n; ++i)
    add(s, lx * u(rng), ly * u(rng), lz * u(rng), vscale * (u(rng) - 0.5), vscale * (u(rng) - 0.5),
        vscale * (u(rng) - 0.5), 1e4 * (u(rng) - 0.5), 1e4 * (u(rng) - 0.5), 1e4 * (u(rng) - 0.5),
        rmin + (rmax - rmin) * u(rng));
  return s;
}

// Steps e until a contact has started and ended (or max_steps in all). overlap(snapshot) is
// > 0 in contact; the start and end times are interpolated linearly between steps (-1 where
// not reached). Also the largest overlap and the last snapshot.
struct ContactPass {
  double t_in = -1, t_out = -1, hmax = 0;
  Snapshot last;
};
template <class Overlap>
ContactPass pass_through_contact(Engine& e, Overlap overlap, long long max_steps) {
  ContactPass r;
  double h_prev = overlap(e.snapshot()), t_prev = e.time();
  while (r.t_out < 0 && e.steps() < max_steps) {
    e.step();
    r.last = e.snapshot();
    const double h = overlap(r.last);
    if (h_prev <= 0 && h > 0) r.t_in = t_prev + (e.time() - t_prev) * (-h_prev) / (h - h_prev);
    if (h_prev > 0 && h <= 0) r.t_out = t_prev + (e.time() - t_prev) * h_prev / (h_prev - h);
    r.hmax = std::max(r.hmax, h);
    h_prev = h;
    t_prev = e.time();
  }
  return r;
}

}  // namespace drydem::test
