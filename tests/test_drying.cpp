// The drying run (MODEL.md section 5): the front's position in time, the switch of drag and
// bridges when it passes a particle, and a small drying run that shrinks.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>
#include "engine.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {
constexpr bool kDouble = sizeof(Real) == 8;

// Drying on, a front at 1 m/s that passes height z0 at t_pass, a fixed step of 0.1 ns; every
// other term off.
Config front_passing(double z0, double t_pass) {
  Config c = bare();
  c.drying.enabled = true;
  c.drying.front_speed = 1.0;
  c.drying.front_start = z0 + c.drying.front_speed * t_pass;
  c.time.dt = 1e-10;
  return c;
}
}  // namespace

TEST(DryingFront, MovesDownAtItsSpeedAndStopsAtThePlate) {
  Config c = bare();
  c.drying.enabled = true;
  c.drying.front_start = 3e-6;
  c.drying.front_speed = 1.0;
  c.time.dt = 1e-9;
  Scene s;
  add(s, 5e-6, 5e-6, 1e-6);
  Engine e(c, s);
  EXPECT_EQ(e.front_z(), 3e-6);
  for (int k = 1; k <= 5000; ++k) {
    e.step();
    const double want = std::max(0.0, 3e-6 - 1.0 * e.time());
    ASSERT_NEAR(e.front_z(), want, 1e-20) << "step " << k;
  }
  EXPECT_EQ(e.front_z(), 0.0);   // at the plate after 3 us, and it stays there
  // Without drying.front_start, the front starts at the top of the particles.
  c.drying.front_start = -1;
  Engine top(c, s);
  EXPECT_DOUBLE_EQ(top.front_z(), 1e-6 + kR);
}

TEST(DryingFront, DragSwitchesFromWaterToAirWhenTheFrontPassesAParticle) {
  // One sphere moving along x at z0; the front passes it at t_pass. Its speed decays with
  // the water's relaxation time m / (6 pi eta_w R) before, with the air's after.
  const double z0 = 2e-6, t_pass = 1e-7;
  Config c = front_passing(z0, t_pass);
  c.fluid.drag = true;
  Scene s;
  add(s, 5e-6, 5e-6, z0, 1e-3, 0, 0);
  Engine e(c, s);
  const double m = sphere_mass();
  const double tw = m / (6 * kPi * c.fluid.viscosity_water * kR), ta = m / (6 * kPi * c.fluid.viscosity_air * kR);
  for (int k = 0; k < 800; ++k) e.step();   // 0.8 t_pass: still wet
  // 800 factors e^(-dt/tau) rounded in the build's precision.
  EXPECT_NEAR(e.snapshot().vx[0] / (1e-3 * std::exp(-e.time() / tw)), 1.0, kDouble ? 1e-6 : 3e-4);
  for (int k = 0; k < 2200; ++k) e.step();   // to 3 t_pass: dried at t_pass
  const double want = 1e-3 * std::exp(-t_pass / tw) * std::exp(-(e.time() - t_pass) / ta);
  // The switch happens at the step that first sees the particle above the front: within
  // one step (dt / tau_w = 2e-3) of t_pass.
  EXPECT_NEAR(e.snapshot().vx[0] / want, 1.0, 5e-3);
  // Had it stayed wet, it would be e^(-2 t_pass / tau_w) ~ 0.03 times slower.
  EXPECT_GT(e.snapshot().vx[0], 10 * 1e-3 * std::exp(-e.time() / tw));
}

TEST(DryingFront, BridgesActOnlyOnceBothParticlesAreAboveTheFront) {
  // Two spheres side by side within a bridge's reach, and a third below them. The front
  // passes the pair at t_pass; the bridge between them acts from then on, and never between
  // a dried sphere and the wet one below.
  const double z0 = 2e-6, t_pass = 1e-8;
  Config c = front_passing(z0, t_pass);
  c.bridge.enabled = true;
  Scene s;
  add(s, 5e-6, 5e-6, z0);
  add(s, 5e-6 + 2 * kR + 2e-8, 5e-6, z0);
  add(s, 5e-6, 5e-6, z0 - 2 * kR - 2e-8);   // wet until the front is 0.52 um lower
  Engine e(c, s);
  for (int k = 0; k < 99; ++k) {
    e.step();
    const Snapshot q = e.snapshot();
    ASSERT_EQ(q.fx[0], 0.0) << "a bridge before the front passed, t = " << e.time();
    ASSERT_EQ(q.fz[0], 0.0);
  }
  for (int k = 0; k < 5; ++k) e.step();   // now above the front
  const Snapshot q = e.snapshot();
  EXPECT_GT(q.fx[0], 0.0) << "pulled towards its neighbour";
  EXPECT_EQ(q.fx[1], -q.fx[0]);
  EXPECT_EQ(q.fz[0], 0.0) << "no bridge to the wet sphere below";
  EXPECT_EQ(q.fz[2], 0.0);
}

TEST(DryingFront, WithOneDriedPairsADriedSphereBridgesToTheWetOneBelow) {
  // The same three spheres with bridge.pairs = "one_dried": once the pair is above the front,
  // the dried sphere 0 also pulls the wet sphere 2 below it, with the force of the same law
  // at the same gap (so |fz| = fx, to the 1e-5 by which the gaps change in five steps); the
  // wet spheres 2 and 3 never bridge.
  const double z0 = 2e-6, t_pass = 1e-8;
  Config c = front_passing(z0, t_pass);
  c.bridge.enabled = true;
  c.bridge.pairs = "one_dried";
  Scene s;
  add(s, 5e-6, 5e-6, z0);
  add(s, 5e-6 + 2 * kR + 2e-8, 5e-6, z0);
  add(s, 5e-6, 5e-6, z0 - 2 * kR - 2e-8);
  add(s, 5e-6, 5e-6, z0 - 4 * kR - 4e-8);   // wet, below sphere 2 at the same gap
  Engine e(c, s);
  for (int k = 0; k < 99; ++k) {
    e.step();
    const Snapshot q = e.snapshot();
    ASSERT_EQ(q.fx[0], 0.0) << "a bridge before the front passed, t = " << e.time();
    ASSERT_EQ(q.fz[3], 0.0) << "a bridge between two wet spheres";
  }
  for (int k = 0; k < 5; ++k) e.step();   // now above the front
  const Snapshot q = e.snapshot();
  ASSERT_GT(q.fx[0], 0.0);
  EXPECT_NEAR(-q.fz[0], q.fx[0], 1e-3 * q.fx[0]) << "pulled down to the wet sphere as hard as sideways";
  EXPECT_NEAR(q.fz[2], q.fx[0], 1e-3 * q.fx[0]) << "and the wet sphere pulled up";
  EXPECT_EQ(q.fz[3], 0.0) << "no bridge between the two wet spheres";
}

namespace {
// Six layers of 8 x 8 spheres, touching in plane, 0.1 um apart between layers, E = 1e8 Pa, run
// through the CLI with configs/spheres.toml and the extra arguments; returns summary.json.
nlohmann::json layer_stack_run(const std::string& name, const std::string& args) {
  namespace fs = std::filesystem;
  const fs::path d = drydem::test::scratch_dir("drying", name);
  const double R = 0.25e-6, a = 2 * R * 1.001, dz = 2 * R + 0.1e-6;
  {
    std::ofstream csv(d / "layers.csv");
    csv << "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n";
    csv.precision(17);
    int id = 0;
    for (int l = 0; l < 6; ++l)
      for (int j = 0; j < 8; ++j)
        for (int i = 0; i < 8; ++i)
          csv << id++ << ",-1," << (i + 0.5) * a << ',' << (j + 0.5) * a << ',' << R * 1.001 + l * dz
              << ",0,0,0,0,0,0," << R << '\n';
  }
  std::ostringstream box;   // all digits: the lattice fills the periodic box exactly
  box.precision(17);
  box << " --box.lx " << 8 * a << " --box.ly " << 8 * a;
  const std::string cmd = binary_path() + " run " + std::string(DRYDEM_SOURCE_DIR) + "/configs/spheres.toml" +
                          " --scene.kind file --scene.file " + (d / "layers.csv").string() + box.str() +
                          " --material.youngs_modulus 1e8 " + args +
                          " --run.progress false --out " + (d / "run").string() + " > /dev/null 2>&1";
  const int st = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << cmd;
  nlohmann::json j;
  if (fs::exists(d / "run" / "summary.json")) j = nlohmann::json::parse(std::ifstream(d / "run" / "summary.json"));
  fs::remove_all(d);
  return j;
}
}  // namespace

TEST(DryingRun, ASmallDryingRunShrinksAndItsSummaryIsConsistent) {
  // A front so fast (50 m/s) that the stack dries before its layers ring: the bridges pull the
  // layers together. (With a slow front and bridges only between dried particles, the dried
  // crust bounces off the water-damped wet spheres below and rises; docs/model.md, "the dried
  // crust lifts off, and what holds it down".)
  const auto j = layer_stack_run("dry", "--drying.front_speed 50 --run.max_time 2e-6");
  ASSERT_TRUE(j.contains("diagnostics"));
  const auto& dg = j["diagnostics"];
  const double S = dg["shrinkage"].get<double>(), dphi = dg["delta_phi"].get<double>();
  EXPECT_GT(S, 0.05) << "the filament shrinks";
  EXPECT_GT(dphi, 0.02) << "and gets denser";
  // S and phi from the same heights: phi H is the solid volume over the area at both ends.
  const double h0 = dg["height_start_m"].get<double>(), h1 = dg["height_end_m"].get<double>();
  EXPECT_NEAR(S, (h0 - h1) / h0, 1e-12);
  EXPECT_NEAR(dg["phi_end"].get<double>() * h1, dg["phi_start"].get<double>() * h0, 1e-12 * h0);
  EXPECT_EQ(j["status"], "completed");
}

TEST(DryingRun, WithBridgesToTheWetPasteASlowFrontShrinksTheStack) {
  // The same stack under a front 50 times slower (1 m/s, 3.6 us to the plate, the layers ring
  // many times on the way): with bridge.pairs = "one_dried" the dried layers stay held to the
  // wet ones and the stack shrinks. The perfect lattice makes S sensitive to every rounding, so
  // one run is a sample, not the result: S was 0.04 to 0.28 over time.safety 0.03 to 0.07 and 1
  // or 2 threads (with "both_dried" -0.40 to +0.20, docs/model.md). Three steps: each shrinks
  // and densifies, and on average by more than any "both_dried" run has shown.
  double S_sum = 0, dphi_sum = 0;
  for (const char* safety : {"0.03", "0.05", "0.07"}) {
    const auto j = layer_stack_run(std::string("dry-slow-") + safety, std::string("--drying.front_speed 1 --run.max_time 5e-6 "
                                   "--bridge.pairs one_dried --time.safety ") + safety);
    ASSERT_TRUE(j.contains("diagnostics")) << "time.safety " << safety;
    const double S = j["diagnostics"]["shrinkage"].get<double>(), dphi = j["diagnostics"]["delta_phi"].get<double>();
    EXPECT_GT(S, 0.02) << "time.safety " << safety;
    EXPECT_GT(dphi, 0.01) << "time.safety " << safety;
    S_sum += S;
    dphi_sum += dphi;
  }
  EXPECT_GT(S_sum / 3, 0.08);
  EXPECT_GT(dphi_sum / 3, 0.04);
}
