// Validation tier: the engine against analytic solutions (Hertz impact, restitution,
// Coulomb friction on an incline, rolling resistance, Richefeu bridges, Stokes drag).
#include <gtest/gtest.h>
#include <cmath>
#include <cstdio>
#include "contact_hertz.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {

constexpr bool kDouble = sizeof(Real) == 8;

struct Impact {
  double duration = 0, max_overlap = 0, v_after = 0;
};

// Two equal spheres head-on at relative speed v (or one sphere onto the plate), elastic
// unless eta > 0. Contact start and end are interpolated between steps.
Impact head_on(double v, double eta, bool plate, double steps_per_contact = 4000) {
  Config c = bare();
  c.material.contact_viscosity = eta;
  c.wall.enabled = plate;
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  const double m = sphere_mass();
  const double meff = plate ? m : m / 2, Reff = plate ? kR : kR / 2;
  const double k = 2.0 / 3.0 * E_eff * std::sqrt(Reff);
  const double hmax = std::pow(5 * meff * v * v / (4 * k), 0.4);
  c.time.dt = 2.94 * hmax / v / steps_per_contact;
  Scene s;
  const double gap = 2e-10;
  if (plate) {
    add(s, 5e-6, 5e-6, kR + gap, 0, 0, -v);
  } else {
    // Centred on x = 0: steps move a particle by ~1e-12 m, which a float position keeps only
    // near the origin.
    add(s, -kR - gap / 2, 5e-6, 5e-6, v / 2);
    add(s, kR + gap / 2, 5e-6, 5e-6, -v / 2);
  }
  Engine e(c, s);
  auto overlap = [&](const Snapshot& q) { return plate ? kR - q.z[0] : 2 * kR - (q.x[1] - q.x[0]); };
  const ContactPass p = pass_through_contact(e, overlap, static_cast<long long>(100 * steps_per_contact));
  EXPECT_GT(p.t_in, 0);
  EXPECT_GT(p.t_out, p.t_in);
  Impact out;
  out.max_overlap = p.hmax;
  out.v_after = plate ? p.last.vz[0] : p.last.vx[1] - p.last.vx[0];
  out.duration = p.t_out - p.t_in;
  return out;
}

double hertz_duration(double hmax, double v) {
  // t_c = 2 (h_max / v) int_0^1 (1 - x^(5/2))^(-1/2) dx = 2 (h_max / v) G(7/5) G(1/2) / G(9/10)
  return 2 * hmax / v * std::tgamma(1.4) * std::tgamma(0.5) / std::tgamma(0.9);
}

}  // namespace

TEST(HertzHeadOn, ContactTimeAndMaxOverlapMatchTheory) {
  const double v = 0.1, m = sphere_mass();
  const double E_eff = 1e7 / (1 - 0.0625);
  const double k = 2.0 / 3.0 * E_eff * std::sqrt(kR / 2);
  const double hmax = std::pow(5 * (m / 2) * v * v / (4 * k), 0.4);
  const Impact r = head_on(v, 0, false);
  EXPECT_NEAR(r.max_overlap / hmax, 1.0, 0.01) << "h_max " << r.max_overlap << " theory " << hmax;
  EXPECT_NEAR(r.duration / hertz_duration(hmax, v), 1.0, 0.01)
      << "t_c " << r.duration << " theory " << hertz_duration(hmax, v);
}

TEST(HertzHeadOn, ContactTimeAndMaxOverlapAgainstThePlateMatchTheory) {
  const double v = 0.05, m = sphere_mass();
  const double E_eff = 1e7 / (1 - 0.0625);
  const double k = 2.0 / 3.0 * E_eff * std::sqrt(kR);
  const double hmax = std::pow(5 * m * v * v / (4 * k), 0.4);
  const Impact r = head_on(v, 0, true);
  EXPECT_NEAR(r.max_overlap / hmax, 1.0, 0.01);
  EXPECT_NEAR(r.duration / hertz_duration(hmax, v), 1.0, 0.01);
}

TEST(Restitution, DecreasesMonotonicallyWithContactViscosity) {
  double prev = 2;
  for (double eta : {0.0, 0.002, 0.005, 0.01, 0.02}) {
    const Impact r = head_on(0.1, eta, false, 2000);
    const double e = r.v_after / 0.1;
    EXPECT_LT(e, prev) << "eta " << eta;
    EXPECT_GT(e, 0) << "eta " << eta;
    prev = e;
  }
}

namespace {

constexpr double kEtaDamped = 0.1;   // Pa s, the damped pair's contact viscosity

// The damped head-on pair of issue 18 and docs/model.md section 5: R = 0.25 um, rho = 4000,
// E = 1e7, nu = 0.25, eta_eff = 0.1 Pa s (or `eta`), 0.1 m/s, the step chosen by time.safety.
// `phase` in [0, 1) moves the start gap by that fraction of a step's travel, so the contact
// starts at a different point within a step.
Impact damped_head_on(double safety, double phase, double eta = kEtaDamped) {
  Config c = bare();
  c.material.contact_viscosity = eta;
  c.time.dt = 0;
  c.time.safety = safety;
  const double v = 0.1;
  Scene s0;
  add(s0, -kR - 1e-10, 5e-6, 5e-6, v / 2);
  add(s0, kR + 1e-10, 5e-6, 5e-6, -v / 2);
  const double dt = Engine(c, s0).dt();   // the step before contact, set by the contact bound
  const double gap = 2e-10 + phase * v * dt;
  Scene s;
  add(s, -kR - gap / 2, 5e-6, 5e-6, v / 2);
  add(s, kR + gap / 2, 5e-6, 5e-6, -v / 2);
  Engine e(c, s);
  auto overlap = [&](const Snapshot& q) { return 2 * kR - (q.x[1] - q.x[0]); };
  const ContactPass p = pass_through_contact(e, overlap, 1000000);
  EXPECT_GT(p.t_out, p.t_in);
  Impact out;
  out.duration = p.t_out - p.t_in;
  out.max_overlap = p.hmax;
  out.v_after = p.last.vx[1] - p.last.vx[0];
  return out;
}

// The same impact by brute force: m_eff h'' = -k h^(3/2) - eta sqrt(R_eff h) h' (the Hertz
// and viscous laws of MODEL.md section 2 in the pair's relative coordinate), RK4 with `n`
// steps per unit of the undamped contact time scale, the exit interpolated.
Impact damped_reference(int n, double eta = kEtaDamped) {
  const double v = 0.1, meff = sphere_mass() / 2, Reff = kR / 2;
  const double k = 2.0 / 3.0 * (1e7 / (1 - 0.0625)) * std::sqrt(Reff);
  const double hmax = std::pow(5 * meff * v * v / (4 * k), 0.4);
  const double dt = hmax / v / n;
  auto acc = [&](double h, double hd) {
    const double hp = h > 0 ? h : 0;
    return (-k * hp * std::sqrt(hp) - eta * std::sqrt(Reff * hp) * hd) / meff;
  };
  double h = 0, hd = v, t = 0, peak = 0;
  while (true) {
    const double k1h = hd, k1v = acc(h, hd);
    const double k2h = hd + 0.5 * dt * k1v, k2v = acc(h + 0.5 * dt * k1h, hd + 0.5 * dt * k1v);
    const double k3h = hd + 0.5 * dt * k2v, k3v = acc(h + 0.5 * dt * k2h, hd + 0.5 * dt * k2v);
    const double k4h = hd + dt * k3v, k4v = acc(h + dt * k3h, hd + dt * k3v);
    const double h1 = h + dt / 6 * (k1h + 2 * k2h + 2 * k3h + k4h);
    const double hd1 = hd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (h1 <= 0 && t > 0) {
      Impact out;
      out.duration = t + dt * h / (h - h1);
      out.max_overlap = peak;
      out.v_after = -hd1;   // separating: h' < 0
      return out;
    }
    h = h1; hd = hd1; t += dt; peak = std::max(peak, h);
  }
}

}  // namespace

TEST(Restitution, DampedContactTimeAndRestitutionConvergeAtSecondOrder) {
  // The reference is converged: halving its step changes t_c and e by under 1e-7.
  const Impact ref = damped_reference(200000), ref2 = damped_reference(100000);
  ASSERT_NEAR(ref2.duration / ref.duration, 1.0, 1e-7);
  ASSERT_NEAR(ref2.v_after / ref.v_after, 1.0, 1e-7);
  const double e_ref = ref.v_after / 0.1;
  ASSERT_GT(e_ref, 0.3);
  ASSERT_LT(e_ref, 0.9);   // a strongly damped impact (e = 0.6003): the damping decides it
  const Impact elastic_ref = damped_reference(200000, 0.0);
  // Each error is the mean over 16 start phases across a step: where a contact starts and
  // ends within a step scatters e by about 1e-2 at the default step (docs/model.md section 5),
  // which would otherwise hide the order. The same pair without damping, at the same steps and
  // phases, gives the contact-time error of the Verlet step alone.
  constexpr int kSteps = 4, kPhases = 16;
  const double safeties[kSteps] = {0.1, 0.05, 0.025, 0.0125};
  double err_t[kSteps], err_e[kSteps], err_t0[kSteps];
  for (int k = 0; k < kSteps; ++k) {
    double st = 0, se = 0, st0 = 0;
    for (int ph = 0; ph < kPhases; ++ph) {
      const Impact r = damped_head_on(safeties[k], (ph + 0.5) / kPhases);
      st += r.duration / ref.duration - 1;
      se += r.v_after / 0.1 - e_ref;
      st0 += damped_head_on(safeties[k], (ph + 0.5) / kPhases, 0.0).duration / elastic_ref.duration - 1;
    }
    err_t[k] = st / kPhases;
    err_e[k] = se / kPhases;
    err_t0[k] = st0 / kPhases;
    std::printf("safety %-6g t_c error %+.3e (undamped %+.3e)  e error %+.3e = %+.3f %% (e reference %.6f)\n",
                safeties[k], err_t[k], err_t0[k], err_e[k], 100 * err_e[k] / e_ref, e_ref);
  }
  // The default step (0.05): e within 0.3 % (the mid-step velocity alone missed it by 0.45 %,
  // the velocity predicted from the step's start by 1.7 %).
  EXPECT_LT(std::abs(err_e[1]) / e_ref, 3e-3);
  // t_c: within 0.5 %, and within 0.1 % of the undamped pair's error, which is the Verlet
  // step's on a Hertz contact about 14 steps long: the damping adds almost nothing to it.
  EXPECT_LT(std::abs(err_t[1]), 5e-3);
  EXPECT_LT(std::abs(err_t[1] - err_t0[1]), 1e-3);
  if (kDouble) {
    // Second order between every pair of steps, for e, t_c and the undamped t_c.
    for (int k = 0; k + 1 < kSteps; ++k) {
      const double orders[3] = {std::log2(std::abs(err_e[k] / err_e[k + 1])),
                                std::log2(std::abs(err_t[k] / err_t[k + 1])),
                                std::log2(std::abs(err_t0[k] / err_t0[k + 1]))};
      const char* names[3] = {"e", "t_c", "undamped t_c"};
      for (int q = 0; q < 3; ++q) {
        EXPECT_GT(orders[q], 1.7) << names[q] << ", safety " << safeties[k] << " to " << safeties[k + 1];
        EXPECT_LT(orders[q], 2.4) << names[q] << ", safety " << safeties[k] << " to " << safeties[k + 1];
      }
    }
  }
}

TEST(Restitution, ElasticImpactConservesEnergy) {
  // Velocity Verlet on the Hertz law with 4000 steps per contact: |e - 1| < 1e-5.
  const Impact r = head_on(0.1, 0, false);
  EXPECT_NEAR(r.v_after / 0.1, 1.0, kDouble ? 1e-5 : 1e-3);
}

namespace {

struct Incline {
  double dx = 0, vx = 0, accel = 0, spring_over_limit = 0, wy_min = 0;
};

// A sphere resting on the plate under gravity tilted by alpha (the plate's frame).
// Rolling resistance locks its rotation, so it behaves like a block.
Incline incline(double tan_alpha, double T) {
  Config c = on_the_plate();
  c.time.safety = 0.02;
  const double g = 1e3, a = std::atan(tan_alpha);
  c.gravity.gx = g * std::sin(a);
  c.gravity.gz = -g * std::cos(a);
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  const double m = sphere_mass();
  const double h_eq = std::pow(m * g * std::cos(a) / (2.0 / 3.0 * E_eff * std::sqrt(kR)), 2.0 / 3.0);
  Scene s;
  add(s, 5e-6, 5e-6, kR - h_eq);
  Engine e(c, s);
  Incline out;
  double v_half = 0, t_half = 0;
  bool half = false;
  while (e.time() < T) {
    e.step();
    if (!half && e.time() >= T / 2) {
      const Snapshot q = e.snapshot();
      v_half = q.vx[0];
      t_half = e.time();
      half = true;
    }
  }
  const Snapshot q = e.snapshot();
  out.dx = q.x[0] - 5e-6;
  out.vx = q.vx[0];
  out.accel = (q.vx[0] - v_half) / (e.time() - t_half);
  out.wy_min = q.wy[0];
  // Spring against the plate relative to the Coulomb limit mu m g cos(alpha).
  auto& st = e.store();
  st.wzx.pull(); st.wzy.pull(); st.wzz.pull();
  const double h = kR - q.z[0];
  const double kt = 8.0 / 3.0 * (c.material.youngs_modulus / (2 * (1 + c.material.poisson_ratio))) * std::sqrt(kR * h);
  const double z = std::sqrt(double(st.wzx[0]) * st.wzx[0] + double(st.wzy[0]) * st.wzy[0] + double(st.wzz[0]) * st.wzz[0]);
  out.spring_over_limit = kt * z / (c.material.friction * m * g * std::cos(a));
  return out;
}

}  // namespace

TEST(Friction, SphereOnInclineSticksBelowTheCoulombThreshold) {
  const double T = 1e-4;
  const Incline r = incline(0.15, T);
  // Sliding freely it would have moved 0.5 g sin(a) T^2 ~ 7e-7 m; stuck, only the spring's
  // elastic give (about m g sin(a) / k_t ~ 2e-12 m).
  EXPECT_LT(std::abs(r.dx), 1e-10);
  EXPECT_LT(r.spring_over_limit, 1.0);
}

TEST(Friction, SphereOnInclineSlidesAboveItWithCoulombDeceleration) {
  const double T = 1e-4, g = 1e3, a = std::atan(0.3);
  const Incline r = incline(0.3, T);
  const double theory = g * (std::sin(a) - 0.2 * std::cos(a));
  EXPECT_NEAR(r.accel / theory, 1.0, 0.01) << "measured " << r.accel << " theory " << theory;
  // While sliding the spring sits at the Coulomb limit.
  EXPECT_NEAR(r.spring_over_limit, 1.0, 0.01);
}

TEST(Rolling, RollingSphereIsBroughtToRestAndStaysAtRest) {
  Config c = on_the_plate(-1e3);
  const double m = sphere_mass();
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  const double h_eq = std::pow(m * 1e3 / (2.0 / 3.0 * E_eff * std::sqrt(kR)), 2.0 / 3.0);
  const double v0 = 0.005;
  Scene s;
  add(s, 5e-6, 5e-6, kR - h_eq, v0, 0, 0, 0, v0 / kR, 0);   // rolling without slip
  Engine e(c, s);
  double wy_min = 1e300, wy_prev = v0 / kR;
  bool reversed = false;
  while (e.time() < 2e-4) {
    e.step();
    const Snapshot q = e.snapshot();
    wy_min = std::min(wy_min, q.wy[0]);
    if (q.wy[0] * wy_prev < 0) reversed = true;
    if (q.wy[0] != 0) wy_prev = q.wy[0];
    ASSERT_TRUE(std::isfinite(q.wy[0]) && std::isfinite(q.vx[0]));
  }
  EXPECT_FALSE(reversed);
  EXPECT_GE(wy_min, 0.0);
  Snapshot q = e.snapshot();
  // Sliding with rotation locked, friction stops it after v0 / (mu g) = 2.5e-5 s. What is
  // left is the undamped tangential spring's oscillation: amplitude mu m g / k_t ~ 2.4e-12 m,
  // speed amplitude ~ 2e-5 m/s, so "at rest" is |v| < 1 % of v0 and x within 1e-11 m.
  EXPECT_LT(std::abs(q.vx[0]), 0.01 * v0);
  EXPECT_EQ(q.wy[0], 0.0);
  const double x_rest = q.x[0];
  double drift = 0;
  while (e.time() < 3e-4) {
    e.step();
    drift = std::max(drift, std::abs(e.snapshot().x[0] - x_rest));
  }
  q = e.snapshot();
  EXPECT_LT(drift, 1e-11);   // stays at rest
  EXPECT_EQ(q.wx[0], 0.0);
  EXPECT_EQ(q.wy[0], 0.0);
}

TEST(Rolling, NoNaNAtZeroAngularVelocity) {
  Config c = bare();
  c.wall.enabled = true;
  c.gravity.enabled = true;
  c.material.rolling_friction = 0.3e-3;
  c.material.friction = 0.2;
  c.time.dt = 1e-9;
  Scene s;
  add(s, 5e-6, 5e-6, kR * 0.999);
  Engine e(c, s);
  for (int i = 0; i < 100; ++i) e.step();
  const Snapshot q = e.snapshot();
  EXPECT_EQ(q.wx[0], 0.0);
  EXPECT_EQ(q.wy[0], 0.0);
  EXPECT_EQ(q.wz[0], 0.0);
  EXPECT_TRUE(std::isfinite(q.z[0]));
}

TEST(LiquidBridge, ForceAgainstSeparationEqualsRichefeu) {
  const double Ri = 0.25e-6, Rj = 0.4e-6;
  Config c = bare();
  c.bridge.enabled = true;
  c.fluid.medium = "air";
  const double Vb = c.bridge.volume, kappa = 2 * M_PI * c.bridge.surface_tension;
  const double lambda = 0.9 * std::sqrt(Vb * (Ri + Rj) / (2 * (Rj / Ri) * Ri * Rj));
  const double drupt = std::cbrt(Vb), kR_ = kappa * std::sqrt(Ri * Rj);
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  for (double delta : {-0.02 * Ri, -1e-12, 0.0, 0.1 * drupt, 0.5 * drupt, 0.98 * drupt, 1.02 * drupt, 3 * drupt}) {
    Scene s;
    add(s, 2e-6, 5e-6, 5e-6, 0, 0, 0, 0, 0, 0, Ri);
    add(s, 2e-6 + Ri + Rj + delta, 5e-6, 5e-6, 0, 0, 0, 0, 0, 0, Rj);
    Engine e(c, s);
    const Snapshot q = e.snapshot();
    // Force on the left particle along +x (towards the right one): attraction is positive.
    double expect = 0;
    if (delta < 0) {
      const double h = -delta;
      expect = kR_ - 2.0 / 3.0 * E_eff * std::sqrt(Ri * Rj / (Ri + Rj)) * std::pow(h, 1.5);
    } else if (delta <= drupt) {
      expect = kR_ * std::exp(-delta / lambda);
    }
    if (expect == 0) {
      EXPECT_EQ(q.fx[0], 0.0) << "delta " << delta;
    } else {
      EXPECT_NEAR(q.fx[0] / expect, 1.0, kDouble ? 1e-6 : 1e-3) << "delta " << delta;
    }
    EXPECT_EQ(q.fx[1], -q.fx[0]);
  }
}

TEST(LiquidBridge, ActsOnlyBetweenDriedParticles) {
  Config c = bare();
  c.bridge.enabled = true;
  c.fluid.medium = "water";   // all wet: no bridge
  Scene s;
  add(s, 2e-6, 5e-6, 5e-6);
  add(s, 2e-6 + 2 * kR + 1e-9, 5e-6, 5e-6);
  Engine wet(c, s);
  EXPECT_EQ(wet.snapshot().fx[0], 0.0);
  c.fluid.medium = "air";
  Engine dry(c, s);
  EXPECT_GT(dry.snapshot().fx[0], 0.0);
}

TEST(Drag, TerminalVelocityMatchesStokesWithStepsFarLongerThanRelaxation) {
  Config c = bare();
  c.gravity.enabled = true;
  c.fluid.drag = true;
  const double m = sphere_mass(), tau = m / (6 * kPi * c.fluid.viscosity_water * kR);
  c.time.dt = 10 * tau;
  Scene s;
  add(s, 5e-6, 5e-6, 5e-6);
  Engine e(c, s);
  for (int i = 0; i < 20; ++i) e.step();
  EXPECT_NEAR(e.snapshot().vz[0] / (-9.81 * tau), 1.0, kDouble ? 1e-9 : 1e-5);
}

TEST(Drag, VelocityDecaysExponentiallyAtAnyStep) {
  for (double ratio : {0.01, 1.0, 30.0}) {
    Config c = bare();
    c.fluid.drag = true;
    c.fluid.medium = "air";
    const double m = sphere_mass(), tau = m / (6 * kPi * c.fluid.viscosity_air * kR);
    c.time.dt = ratio * tau;
    Scene s;
    add(s, 5e-6, 5e-6, 5e-6, 1e-3, -2e-3, 0);
    Engine e(c, s);
    const int n = ratio < 1 ? 200 : (ratio > 10 ? 1 : 3);   // keep e^(-t/tau) a normal float
    for (int i = 0; i < n; ++i) e.step();
    const Snapshot q = e.snapshot();
    const double expect = std::exp(-e.time() / tau);
    EXPECT_NEAR(q.vx[0] / (1e-3 * expect), 1.0, kDouble ? 1e-9 : 1e-4) << "dt/tau " << ratio;
    EXPECT_NEAR(q.vy[0] / (-2e-3 * expect), 1.0, kDouble ? 1e-9 : 1e-4) << "dt/tau " << ratio;
  }
}

TEST(TimeStep, WithoutFrictionHertzAloneSetsTheContactBound) {
  // Two spheres at rest, apart: the contact bound at the overlap floor h_ref = 1e-3 R is
  // safety 2 pi sqrt(m_eff / k), k = E_eff sqrt(R_eff h_ref) without friction; with friction the
  // tangential spring's 3.5 (8/3) G_eff sqrt(R_eff h_ref) is larger by 3.5 (8/3) G/E (1 - nu^2)
  // = 3.5 at nu = 0.25, so the step is sqrt(3.5) = 1.87 times smaller.
  auto step_of = [](double mu) {
    Config c = bare();
    c.time.dt = 0;
    c.material.friction = mu;
    Scene s;
    add(s, 5e-6, 5e-6, 5e-6);
    add(s, 6e-6, 5e-6, 5e-6);
    Engine e(c, s);
    e.step();
    return std::make_pair(e.dt(), c);
  };
  const auto [dt0, c0] = step_of(0);
  const double Reff = kR / 2, meff = sphere_mass() / 2, h_ref = 1e-3 * kR;
  const double E_eff = c0.material.youngs_modulus / (1 - c0.material.poisson_ratio * c0.material.poisson_ratio);
  const double want = c0.time.safety * 2 * kPi * std::sqrt(meff / (E_eff * std::sqrt(Reff * h_ref)));
  EXPECT_NEAR(dt0 / want, 1.0, kDouble ? 1e-12 : 1e-5);
  const double dt1 = step_of(0.2).first;
  EXPECT_NEAR(dt0 / dt1, std::sqrt(3.5), kDouble ? 1e-12 : 1e-5);
}

TEST(TimeStep, ReportsTheActiveBoundAndStaysBoundedWithoutContacts) {
  Config c = bare();
  c.time.dt = 0;
  c.time.dt_max = 1e-7;
  Scene s;
  add(s, 5e-6, 5e-6, 5e-6);
  Engine e(c, s);
  for (int i = 0; i < 10; ++i) e.step();
  EXPECT_LE(e.dt(), 1e-7);
  EXPECT_GT(e.dt(), 0);
  // A free particle with no contacts: a_max = 0, the paper's rule is unbounded; the
  // contact bound (at the overlap floor) or the ceiling must hold.
  const auto& b = e.bound_counts();
  EXPECT_EQ(b[static_cast<int>(DtBound::Paper)], 0);
  EXPECT_EQ(b[static_cast<int>(DtBound::Fixed)], 0);
}
