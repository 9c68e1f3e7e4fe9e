// Stiff and extreme cases (docs/stability.md): each run stays finite with bounded energy, or
// stops with an error that names the cause.
#include <gtest/gtest.h>
#include <cmath>
#include "shapes.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {

constexpr bool kDouble = sizeof(Real) == 8;

struct Collision {
  double duration = 0, e = 0, hmax = 0;
  long long steps = 0;
};

// Two spheres head-on at relative speed v with the adaptive step; periodic: across x = 0.
Collision collide(double E, double v, bool across_boundary) {
  Config c = bare();
  c.material.youngs_modulus = E;
  c.time.dt = 0;
  c.time.safety = 0.005;
  c.time.dt_max = 1e-6;
  Scene s;
  // Centred on x = 0 (also in the open box): a float position resolves the tiny steps of a
  // stiff contact only near the origin.
  const double gap = 1e-9, x0 = 0.0;
  if (across_boundary) {
    c.box.periodic = true;
    c.box.lx = c.box.ly = 6e-6;
  }
  add(s, x0 - kR - gap / 2 + (across_boundary ? c.box.lx : 0.0), 3e-6, 3e-6, v / 2);
  add(s, x0 + kR + gap / 2, 3e-6, 3e-6, -v / 2);
  Engine e(c, s);
  auto overlap = [&](const Snapshot& q) {
    double d = q.x[1] - q.x[0];
    if (across_boundary) d -= c.box.lx * std::round(d / c.box.lx);
    return 2 * kR - std::abs(d);
  };
  const ContactPass p = pass_through_contact(e, overlap, 2000000);
  Collision r;
  r.hmax = p.hmax;
  r.e = std::abs(p.last.vx[1] - p.last.vx[0]) / v;
  r.duration = p.t_out - p.t_in;
  r.steps = e.steps();
  return r;
}

double hertz_time(double E, double v) {
  const double E_eff = E / (1 - 0.0625), m = sphere_mass() / 2;
  const double k = 2.0 / 3.0 * E_eff * std::sqrt(kR / 2);
  const double hmax = std::pow(5 * m * v * v / (4 * k), 0.4);
  return 2 * hmax / v * std::tgamma(1.4) * std::tgamma(0.5) / std::tgamma(0.9);
}

}  // namespace

TEST(Stability, YoungsModulusFromThePapersToAluminasWithTheStepAdapting) {
  for (double E : {1e7, 1e9, 4e11}) {
    const Collision r = collide(E, 0.1, false);
    EXPECT_NEAR(r.duration / hertz_time(E, 0.1), 1.0, 0.02) << "E " << E;
    EXPECT_NEAR(r.e, 1.0, kDouble ? 1e-3 : 1e-2) << "E " << E;
  }
}

TEST(Stability, HeadOnAtTenMetresPerSecondStaysElastic) {
  // h_max = 0.54 R: far beyond Hertz's small-strain range, but the law is conservative and
  // the step follows the impact overlap.
  const Collision r = collide(1e7, 10.0, false);
  EXPECT_LT(r.hmax, 2 * kR);
  EXPECT_NEAR(r.e, 1.0, 1e-2);
  EXPECT_NEAR(r.duration / hertz_time(1e7, 10.0), 1.0, 0.02);
}

TEST(Stability, CollisionAcrossThePeriodicBoundaryEqualsOneInsideTheBox) {
  const Collision a = collide(1e7, 1.0, true), b = collide(1e7, 1.0, false);
  EXPECT_NEAR(a.duration / b.duration, 1.0, 1e-3);
  EXPECT_NEAR(a.e, b.e, 1e-3);
}

TEST(Stability, ParticlesCrossingTheBoxInOneStepAreWrapped) {
  Config c = bare();
  c.box.periodic = true;
  c.box.lx = c.box.ly = 6e-6;
  c.time.dt = 1e-6;
  Scene s;
  add(s, 5.9e-6, 3e-6, 3e-6, 4.2, -5.0, 0);   // 0.7 and 0.83 of the box per step
  add(s, 1e-6, 1e-6, 1e-6);
  Engine e(c, s);
  for (int i = 0; i < 20; ++i) {
    e.step();
    const Snapshot q = e.snapshot();
    ASSERT_GE(q.x[0], 0);
    ASSERT_LT(q.x[0], c.box.lx);
    ASSERT_GE(q.y[0], 0);
    ASSERT_LT(q.y[0], c.box.ly);
  }
  const Snapshot q = e.snapshot();
  const double x = std::fmod(5.9e-6 + 4.2 * 20e-6, 6e-6), y = std::fmod(3e-6 - 5.0 * 20e-6 + 100 * 6e-6, 6e-6);
  const double tol = kDouble ? 1e-14 : 2e-11;   // 20 wraps of a float coordinate
  EXPECT_NEAR(q.x[0], x, tol);
  EXPECT_NEAR(q.y[0], y, tol);
}

TEST(Stability, StartWithTenPercentOverlapsRelaxesWithoutBlowingUp) {
  // A cubic lattice squeezed so that every neighbour overlaps by 10 % of the radius; with
  // damping the kinetic energy can never exceed the stored elastic energy.
  Config c = bare();
  c.material.contact_viscosity = 0.1;
  c.material.friction = 0.2;
  c.time.dt = 0;
  const double a = 2 * kR * 0.95;   // h = 0.1 R
  Scene s;
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 6; ++j)
      for (int i = 0; i < 6; ++i) add(s, 2e-6 + i * a, 2e-6 + j * a, 2e-6 + k * a);
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  const double h = 2 * kR - a, pairs = 3 * 5 * 36;
  const double elastic = pairs * 2.0 / 5.0 * (2.0 / 3.0 * E_eff * std::sqrt(kR / 2)) * std::pow(h, 2.5);
  Engine e(c, s);
  double kmax = 0;
  for (int i = 0; i < 3000; ++i) {
    e.step();
    kmax = std::max(kmax, double(e.last_kick().kinetic));
  }
  EXPECT_GT(kmax, 0);
  EXPECT_LE(kmax, elastic);
  EXPECT_LT(e.last_pair().max_overlap_ratio, 0.1);   // relaxing
}

TEST(Stability, DensePackingAtSixtyFourPercentRunsFinite) {
  // FCC at phi = 0.64 (neighbours 5 % apart) with random velocities, friction and the plate.
  Config c = on_the_plate();
  c.box.periodic = true;
  const double d = 2 * kR * std::cbrt(0.7405 / 0.64), a = d * std::sqrt(2.0);
  const int n = 6;
  c.box.lx = c.box.ly = n * a;
  Scene s;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& b : basis)
          add(s, (i + b[0]) * a, (j + b[1]) * a, kR * 1.01 + (k + b[2]) * a, 0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng));
  Engine e(c, s);
  const double k0 = e.last_kick().kinetic;
  double kmax = 0;
  for (int i = 0; i < 2000; ++i) {
    e.step();
    kmax = std::max(kmax, double(e.last_kick().kinetic));
  }
  // Gravity adds at most m g (fall of the stack) ~ 1e-20 J a particle; no energy from nowhere.
  EXPECT_LE(kmax, k0 * 1.01 + 1e-18 * s.size());
  EXPECT_TRUE(std::isfinite(e.last_kick().kinetic));
}

TEST(Stability, PlateletOfAspectRatioFiftyLandsFlat) {
  const Shape sh = make_platelet(50, 1, kR, kRho);
  EXPECT_GT(sh.size(), 1500u);   // D = 25 um
  Config c = bare();
  c.box.periodic = true;
  c.box.lx = c.box.ly = 40e-6;
  c.gravity.enabled = true;
  c.gravity.gz = -1e3;
  c.wall.enabled = true;
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  c.fluid.drag = true;
  c.fluid.medium = "air";
  c.time.dt = 0;
  Scene s;
  s.shapes.push_back(sh);
  BodyInit b;
  b.x = b.y = 20e-6;
  const double tilt = 0.01;
  b.z = kR + 0.02e-6 + sh.diameter / 2 * std::sin(tilt);   // the low edge 20 nm above the plate
  b.q[0] = std::cos(tilt / 2);
  b.q[1] = std::sin(tilt / 2);
  s.bodies.push_back(b);
  Engine e(c, s);
  while (e.time() < 5e-5) e.step();
  const Snapshot q = e.snapshot();
  EXPECT_TRUE(std::isfinite(q.bz[0]));
  const double speed = std::sqrt(q.bvx[0] * q.bvx[0] + q.bvy[0] * q.bvy[0] + q.bvz[0] * q.bvz[0]);
  EXPECT_LT(speed, 1e-4);
  for (std::size_t i = 0; i < q.z.size(); ++i) ASSERT_GT(q.z[i], 0.9 * kR) << "constituent through the plate";
}

TEST(Stability, ZeroAndHugeBridgeVolumes) {
  Config c = bare();
  c.bridge.enabled = true;
  c.fluid.medium = "air";
  c.bridge.volume = 0;   // no bridge at all: the bridge-free kernel runs
  Scene s;
  add(s, 2e-6, 2e-6, 2e-6);
  add(s, 2e-6 + 2 * kR + 1e-9, 2e-6, 2e-6);
  {
    Engine e(c, s);
    EXPECT_FALSE(e.features().bridges);
    EXPECT_EQ(e.snapshot().fx[0], 0.0);
  }
  // V_b = 1e-15 m^3: a rupture distance of 10 um, wider than a small periodic box: refused
  // with the reason.
  c.bridge.volume = 1e-15;
  c.box.periodic = true;
  c.box.lx = c.box.ly = 18e-6;
  try {
    Engine e(c, s);
    ADD_FAILURE() << "accepted a cutoff wider than half the box";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("box.lx/box.ly"), std::string::npos) << err.what();
  }
  // In an open box it runs: every pair within 10 um attracts, the step adapts, it stays finite.
  c.box.periodic = false;
  Engine e(c, s);
  for (int i = 0; i < 200; ++i) e.step();
  EXPECT_TRUE(std::isfinite(e.snapshot().x[0]));
  EXPECT_GT(e.snapshot().fx[0], 0.0);
}
