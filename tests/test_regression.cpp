// Regression against a stored reference: a small filament RVE with every term of the drying
// run (Hertz, damping, friction, rolling, bridges to the wet paste, drag in water and air,
// gravity, the plate, platelets, the moving front) for 2000 steps at a fixed step (1 us). The
// positions and forces of every DEM particle are compared with tests/data/regression_filament.csv,
// written once by the OFF double build (DRYDEM_WRITE_REFERENCE=PATH writes it again). This is
// the host-equals-device check that runs without a GPU: the X86 build (full neighbour list, the
// emulated device) and the float build must stay within their precision's tolerance, and a
// failure prints the worst entries.
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>
#include "drydem/offload.hpp"
#include "scene.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {

constexpr bool kDouble = sizeof(Real) == 8;

Config regression_config() {
  Config c;
  c.scene.kind = "filament";
  c.box.lx = 7e-6;
  c.box.ly = 7e-6;
  c.filament.lz = 5e-6;
  c.filament.bins = 3;
  c.platelet.aspect_ratio = 5;
  c.filament.phi_platelets = 0.2;
  c.filament.phi_spheres = 0.3;
  c.filament.seed = 3;
  c.material.youngs_modulus = 1e8;
  c.bridge.pairs = "one_dried";
  c.drying.front_speed = 4.0;     // the front dries the top 4 um within the 2000 steps
  c.drying.front_start = -1;
  c.drying.enabled = true;
  c.time.dt = 5e-10;
  c.run.progress = false;
  return c;
}

struct Row {
  double x, y, z, fx, fy, fz;
};

// The state after 400 steps (key: id) and after 2000 (key: id + kLater).
constexpr std::int64_t kLater = 1000000000;

std::map<std::int64_t, Row> run_once(const Config& c) {
  Engine e(c, make_scene(c));
  std::map<std::int64_t, Row> out;
  for (int s = 1; s <= 2000; ++s) {
    e.step();
    if (s == 400 || s == 2000) {
      const Snapshot q = e.snapshot();
      for (std::size_t i = 0; i < q.id.size(); ++i)
        out[q.id[i] + (s == 2000 ? kLater : 0)] = {q.x[i], q.y[i], q.z[i], q.fx[i], q.fy[i], q.fz[i]};
    }
  }
  return out;
}

// The distance in x and y across the periodic box (a particle may be wrapped in one run only).
double image(double d, double L) { return std::abs(d - L * std::round(d / L)); }

}  // namespace

TEST(Regression, FilamentRveMatchesTheStoredReferenceWithinThePrecision) {
  const Config c = regression_config();
  const auto got = run_once(c);
  const std::string ref_path = std::string(DRYDEM_SOURCE_DIR) + "/tests/data/regression_filament.csv";
  if (const char* w = std::getenv("DRYDEM_WRITE_REFERENCE")) {
    ASSERT_TRUE(kDouble) << "write the reference from a double build";
    std::ofstream f(w);
    f << "# tests/test_regression.cpp: regression_config() after 400 steps (id) and 2000 steps (id + 1e9), OFF "
         "double build\nid,x,y,z,fx,fy,fz\n";
    char line[256];
    for (const auto& [id, r] : got) {
      std::snprintf(line, sizeof line, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", static_cast<long long>(id), r.x,
                    r.y, r.z, r.fx, r.fy, r.fz);
      f << line;
    }
    GTEST_SKIP() << "wrote " << w;
  }
  std::ifstream f(ref_path);
  ASSERT_TRUE(f) << "no reference at " << ref_path;
  std::map<std::int64_t, Row> ref;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'i') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream in(line);
    long long id;
    Row r;
    in >> id >> r.x >> r.y >> r.z >> r.fx >> r.fy >> r.fz;
    ref[id] = r;
  }
  ASSERT_EQ(ref.size(), got.size());
  // Scales: positions against the DEM radius, forces against the largest reference force.
  double fmax = 0;
  for (const auto& [id, r] : ref)
    if (kDouble || id < kLater) fmax = std::max({fmax, std::abs(r.fx), std::abs(r.fy), std::abs(r.fz)});
  struct Worst {
    double err;
    long long id;
    const char* what;
  };
  std::vector<Worst> worst;
  double max_dx = 0, max_df = 0;
  for (const auto& [id, r] : ref) {
    auto it = got.find(id);
    ASSERT_NE(it, got.end()) << "particle " << id << " is missing";
    const Row& g = it->second;
    // Float follows double only until the first contacts and bridges form a step apart: here
    // its largest force differs by 5e-5 of the largest force after 400 steps (the bridges of
    // the first dried layers act from step 300), 3.5e-3 after 600 and 0.5 after 2000 (measured).
    // So float is compared after 400 steps, double after 400 and 2000.
    if (!kDouble && id >= kLater) continue;
    const double dx = std::max({image(g.x - r.x, c.box.lx), image(g.y - r.y, c.box.ly), std::abs(g.z - r.z)}) / kR;
    const double df = std::max({std::abs(g.fx - r.fx), std::abs(g.fy - r.fy), std::abs(g.fz - r.fz)}) / fmax;
    max_dx = std::max(max_dx, dx);
    max_df = std::max(max_df, df);
    worst.push_back({dx, id, "position / R"});
    worst.push_back({df, id, "force / max force"});
  }
  // Double: the host's half list against the device's full list sums in another order, and
  // the differences grow through the contacts over 2000 steps: measured 5e-13 R and 5e-13 of the
  // largest force between the two lists on the host (the next test).
  const double tol_x = kDouble ? 1e-9 : 1e-4, tol_f = kDouble ? 1e-7 : 2e-3;
  if (max_dx > tol_x || max_df > tol_f) {
    std::sort(worst.begin(), worst.end(), [](const Worst& a, const Worst& b) { return a.err > b.err; });
    std::string msg;
    for (std::size_t k = 0; k < std::min<std::size_t>(8, worst.size()); ++k)
      msg += "  particle " + std::to_string(worst[k].id) + ": " + worst[k].what + " " + std::to_string(worst[k].err) +
             "\n";
    ADD_FAILURE() << "largest position error " << max_dx << " R (tolerance " << tol_x << "), force " << max_df
                  << " of the largest (tolerance " << tol_f << "); the worst entries:\n"
                  << msg;
  }
  std::printf("regression: %zu particle states, largest errors %.3g R and %.3g of the largest force\n", ref.size(), max_dx,
              max_df);
}

TEST(Regression, TheHalfAndTheFullListAgreeOnTheHost) {
  if (kOffload) GTEST_SKIP() << "the half list is host-only";
  Config half = regression_config(), full = regression_config();
  half.neighbor.list = "half";
  full.neighbor.list = "full";
  const auto a = run_once(half), b = run_once(full);
  ASSERT_EQ(a.size(), b.size());
  double dx = 0, df = 0, fmax = 0;
  for (const auto& [id, r] : a) {
    const Row& g = b.at(id);
    if (!kDouble && id >= kLater) continue;
    dx = std::max({dx, image(g.x - r.x, half.box.lx), image(g.y - r.y, half.box.ly), std::abs(g.z - r.z)});
    df = std::max({df, std::abs(g.fx - r.fx), std::abs(g.fy - r.fy), std::abs(g.fz - r.fz)});
    fmax = std::max({fmax, std::abs(r.fx), std::abs(r.fy), std::abs(r.fz)});
  }
  std::printf("regression: half against full list, largest differences %.3g R and %.3g of the largest force\n",
              dx / kR, df / fmax);
  EXPECT_LT(dx / kR, kDouble ? 1e-9 : 1e-4);
  EXPECT_LT(df / fmax, kDouble ? 1e-7 : 2e-3);
  EXPECT_GT(df, 0.0) << "the two lists sum in another order; bitwise equal forces would mean one list ran twice";
}
