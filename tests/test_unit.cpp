// Unit tier: each contact evaluator against its formula, in seconds.
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <random>
#include "contact_bridge.hpp"
#include "contact_friction.hpp"
#include "contact_hertz.hpp"
#include "contact_rolling.hpp"
#include "contact_viscous.hpp"
#include "drag.hpp"
#include "exp_nonpositive.hpp"
#include "max_key.hpp"

using namespace drydem;

namespace {
// Tolerances scale with the build's precision.
constexpr double kEps = sizeof(Real) == 8 ? 1e-12 : 2e-6;
}

TEST(HertzLaw, StiffnessIsTheDerivativeOfTheForce) {
  const Real E = 1.0667e7, R = 1.25e-7;
  for (double h : {1e-10, 1e-9, 1e-8, 5e-8}) {
    const double dh = h * 1e-4;
    const double num = (hertz_force(E, R, Real(h + dh)) - hertz_force(E, R, Real(h - dh))) / (2 * dh);
    EXPECT_NEAR(num / hertz_stiffness(E, R, Real(h)), 1.0, sizeof(Real) == 8 ? 1e-6 : 5e-2);
    // f = (2/3) E sqrt(R) h^(3/2)
    EXPECT_NEAR(hertz_force(E, R, Real(h)) / (2.0 / 3.0 * E * std::sqrt(R) * std::pow(h, 1.5)), 1.0, kEps * 10);
  }
}

TEST(ViscousLaw, OpposesRelativeNormalVelocityAndScalesWithContactRadius) {
  const Real eta = 0.1, R = 1.25e-7, h = 1e-8;
  EXPECT_GT(viscous_normal_force(eta, R, h, Real(-0.1)), 0);   // approaching: pushed apart
  EXPECT_LT(viscous_normal_force(eta, R, h, Real(0.1)), 0);    // separating: held back
  // Units of a force: eta [Pa s] * sqrt(R h) [m] * v [m/s]; doubling h scales by sqrt(2).
  EXPECT_NEAR(viscous_normal_force(eta, R, 2 * h, Real(0.1)) / viscous_normal_force(eta, R, h, Real(0.1)),
              std::sqrt(2.0), kEps * 10);
  EXPECT_NEAR(viscous_normal_force(eta, R, h, Real(0.1)) / (-0.1 * std::sqrt(1.25e-7 * 1e-8) * 0.1), 1.0, 10 * kEps);
}

// damped_normal_force on a lone pair within one step: the pair started the step at overlap
// h_old with normal velocity v_old and force f_old, the first half kick gave the mid-step
// velocity vm and the prediction un, the drift the overlap h. The damping must then see
// exactly the velocity the second half kick will give, vm + (dt/2) im f: the damping is
// implicit, and the pair's own force change is in it (docs/model.md section 5).
TEST(ViscousLaw, ThePairCorrectionSeesTheVelocityTheSecondKickGives) {
  const Real E = 1.0667e7, eta = 0.1, R = 1.25e-7, dt = 7.7e-9;
  const Real im = 2 / 2.618e-16;   // two spheres of R = 0.25 um, rho = 4000
  const double tol = sizeof(Real) == 8 ? 1e-9 : 1e-3;
  for (double v_old : {-0.1, -0.03, 0.02, 0.08}) {   // approaching and separating
    const Real h_old = 1e-8;
    const Real f_old = hertz_force(E, R, h_old) - viscous_coefficient(eta, R, h_old) * Real(v_old);
    const Real vm = Real(v_old) + Real(0.5) * dt * im * f_old;
    const Real un = vm + Real(0.5) * dt * im * f_old;
    const Real h = h_old - dt * vm;
    ASSERT_GT(h, 0);
    const Real f = damped_normal_force(E, eta, R, h, un, vm, dt, im);
    const Real v_end = vm + Real(0.5) * dt * im * f;
    const Real v_seen = (hertz_force(E, R, h) - f) / viscous_coefficient(eta, R, h);
    EXPECT_NEAR(v_seen / v_end, 1.0, tol) << "v_old " << v_old;
    // un alone (the plain damping) misses it by the force change over the step: 3e-3 to 6e-3 m/s.
    EXPECT_GT(std::abs(un - v_end), 1e-3) << "v_old " << v_old;
  }
  // Outside a step (dt = 0) or between two constituents (im = 0): the plain damping with un.
  const Real h = 1e-8, un = -0.05;
  const Real plain = hertz_force(E, R, h) + viscous_normal_force(eta, R, h, un);
  EXPECT_NEAR(damped_normal_force(E, eta, R, h, un, Real(0.3), Real(0), im) / plain, 1.0, 10 * kEps);
  EXPECT_NEAR(damped_normal_force(E, eta, R, h, un, Real(0.3), dt, Real(0)) / plain, 1.0, 10 * kEps);
  // A contact that began within the step (h_old = h + dt vm <= 0) had no force at its start.
  const Real vm = -0.1, h_new = 0.5 * 0.1 * dt;
  const Real f = damped_normal_force(E, eta, R, h_new, vm, vm, dt, im);
  const Real v_end = vm + Real(0.5) * dt * im * f;
  EXPECT_NEAR((hertz_force(E, R, h_new) - f) / viscous_coefficient(eta, R, h_new) / v_end, 1.0, tol);
}

TEST(TangentialSpring, ElasticBelowTheCoulombLimit) {
  Vec3 zeta{0, 0, 0};
  const Vec3 n{0, 0, 1}, vt{1e-3, 0, 0};
  const Real kt = 2, fn = 1e-6, mu = 0.2, dt = 1e-9;
  const Vec3 ft = tangential_spring(zeta, n, vt, kt, fn, mu, dt);
  EXPECT_NEAR(zeta.x, 1e-12, 1e-12 * kEps);
  EXPECT_NEAR(ft.x, -kt * 1e-12, 2e-12 * kEps);
  EXPECT_EQ(ft.y, 0);
}

TEST(TangentialSpring, StopsAtTheCoulombLimitWhenSliding) {
  Vec3 zeta{0, 0, 0};
  const Vec3 n{0, 0, 1};
  const Real kt = 2, fn = 1e-6, mu = 0.2, dt = 1e-9;
  for (int k = 0; k < 100; ++k) {
    const Vec3 ft = tangential_spring(zeta, n, Vec3{3.0, -4.0, 0}, kt, fn, mu, dt);
    if (k > 50) {
      EXPECT_NEAR(norm(ft) / (mu * fn), 1.0, kEps * 10);
      EXPECT_NEAR(norm(zeta) * kt / (mu * fn), 1.0, kEps * 10);
      // The force opposes the sliding direction (3, -4)/5.
      EXPECT_NEAR(ft.x / norm(ft), -0.6, kEps * 10);
      EXPECT_NEAR(ft.y / norm(ft), 0.8, kEps * 10);
    }
  }
}

TEST(TangentialSpring, TurnsIntoTheTangentPlaneKeepingItsLength) {
  Vec3 zeta{1e-9, 0, 1e-9};   // partly along the new normal
  const Real len = norm(zeta);
  tangential_spring(zeta, Vec3{0, 0, 1}, Vec3{0, 0, 0}, 1.0, 1.0, 1.0, 1e-9);
  EXPECT_NEAR(norm(zeta) / len, 1.0, kEps * 10);
  EXPECT_NEAR(zeta.z, 0.0, 1e-9 * kEps);
}

TEST(TangentialSpring, NoForceWithoutCompressiveLoad) {
  Vec3 zeta{1e-9, 0, 0};
  const Vec3 ft = tangential_spring(zeta, Vec3{0, 0, 1}, Vec3{1, 0, 0}, 1.0, -1e-6, 0.2, 1e-9);
  EXPECT_EQ(norm(ft), 0);
  EXPECT_EQ(norm(zeta), 0);
}

TEST(TangentialSpring, PairSwapGivesTheExactNegative) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 1000; ++k) {
    Vec3 n{Real(u(rng)), Real(u(rng)), Real(u(rng))};
    n = (Real(1) / norm(n)) * n;
    Vec3 z1{Real(1e-9 * u(rng)), Real(1e-9 * u(rng)), Real(1e-9 * u(rng))};
    Vec3 z2 = -z1;
    const Vec3 vt{Real(u(rng)), Real(u(rng)), Real(u(rng))};
    const Vec3 f1 = tangential_spring(z1, n, vt, 1.5, 1e-6, 0.2, 1e-9);
    const Vec3 f2 = tangential_spring(z2, -n, -vt, 1.5, 1e-6, 0.2, 1e-9);
    ASSERT_EQ(f1.x, -f2.x);
    ASSERT_EQ(f1.y, -f2.y);
    ASSERT_EQ(f1.z, -f2.z);
    ASSERT_EQ(z1.x, -z2.x);
  }
}

TEST(Rolling, StopNeverReversesAndIsFiniteAtRest) {
  const Vec3 zero = rolling_stop(Vec3{0, 0, 0}, 1.0);
  EXPECT_EQ(zero.x, 0);
  EXPECT_EQ(zero.y, 0);
  EXPECT_EQ(zero.z, 0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 1000; ++k) {
    const Vec3 w{Real(u(rng)), Real(u(rng)), Real(u(rng))};
    const Real dw = Real(std::abs(u(rng)) * 2);
    const Vec3 r = rolling_stop(w, dw);
    ASSERT_GE(dot(r, w), 0);   // never reversed
    ASSERT_NEAR(norm(r), std::max<double>(0, norm(w) - dw), 10 * kEps);
  }
  EXPECT_EQ(rolling_limit(0.3e-3, -1.0), 0);   // tensile contact: no resistance
  EXPECT_NEAR(rolling_limit(0.3e-3, 2.0), 0.6e-3, 1e-3 * kEps);
}

// The integer keys of the vectorized max reductions (max_key.hpp) order non-negative values as
// the values themselves, from zero through the subnormals to infinity, come back bit for bit,
// and pass over NaN and negatives (key 0), as the compare they replace did.
TEST(MaxKey, OrdersNonNegativeValuesAndPassesOverNaN) {
  const Real v[] = {Real(0), std::numeric_limits<Real>::denorm_min(), std::numeric_limits<Real>::min(),
                    Real(1e-30), Real(0.5), Real(1), Real(1) + std::numeric_limits<Real>::epsilon(), Real(3e30),
                    std::numeric_limits<Real>::max(), std::numeric_limits<Real>::infinity()};
  for (std::size_t k = 0; k < std::size(v); ++k) {
    EXPECT_EQ(from_max_key(max_key(v[k])), v[k]) << k;
    if (k > 0) EXPECT_GT(max_key(v[k]), max_key(v[k - 1])) << k;
  }
  EXPECT_EQ(max_key(std::numeric_limits<Real>::quiet_NaN()), 0);
  EXPECT_EQ(max_key(-std::numeric_limits<Real>::quiet_NaN()), 0);
  EXPECT_EQ(max_key(Real(-1)), 0);
  EXPECT_EQ(max_key(-std::numeric_limits<Real>::infinity()), 0);
  // A max over keys is the max over the values, NaN left out.
  RealKey m = 0;
  for (Real x : {Real(2), std::numeric_limits<Real>::quiet_NaN(), Real(7), Real(3)}) m = max_key(x) > m ? max_key(x) : m;
  EXPECT_EQ(from_max_key(m), Real(7));
}

TEST(LiquidBridge, RichefeuLawAgainstSeparation) {
  const double Ri = 0.25e-6, Rj = 0.4e-6, Vb = 1e-20, gamma = 0.072;
  const double kappa = 2 * M_PI * gamma, Rg = std::sqrt(Ri * Rj), r = Rj / Ri;
  const double lambda = 0.9 * std::sqrt(Vb * (Ri + Rj) / (2 * r * Ri * Rj));
  const double drupt = std::cbrt(Vb);
  EXPECT_NEAR(bridge_lambda(Real(Ri), Real(Rj), Real(Vb)) / lambda, 1.0, 10 * kEps);
  EXPECT_NEAR(bridge_force(Real(kappa), Real(Ri), Real(Rj), Real(-1e-8), Real(Vb), Real(drupt)) / (-kappa * Rg), 1.0,
              10 * kEps);
  for (double f : {0.0, 0.1, 0.5, 0.9, 1.0}) {
    const double d = f * drupt;
    EXPECT_NEAR(bridge_force(Real(kappa), Real(Ri), Real(Rj), Real(d), Real(Vb), Real(drupt)) /
                    (-kappa * Rg * std::exp(-d / lambda)),
                1.0, 100 * kEps);
  }
  EXPECT_EQ(bridge_force(Real(kappa), Real(Ri), Real(Rj), Real(drupt * 1.001), Real(Vb), Real(drupt)), 0);
}

// A one-radius scene's pairs take the prefactor and decay length the engine computed once
// (ContactParams::bridge_kR1, bridge_inv_lambda1): the force is the law's to the bit, at contact,
// across the range and beyond the rupture distance.
TEST(LiquidBridge, OneRadiusConstantsGiveTheLawsForceToTheBit) {
  const Real R = Real(0.25e-6), Vb = Real(1e-20), kappa = Real(2 * M_PI * 0.072), drupt = Real(std::cbrt(1e-20));
  const Real kR = kappa * std::sqrt(R * R), inv_lambda = bridge_inv_lambda(R, R, Vb);
  for (double f : {-0.3, 0.0, 1e-6, 0.1, 0.37, 0.5, 0.9, 1.0, 1.001, 2.0}) {
    const Real d = Real(f) * drupt;
    EXPECT_EQ(bridge_force_of(kR, inv_lambda, d, drupt), bridge_force(kappa, R, R, d, Vb, drupt)) << f;
  }
}

// The inline e^x and e^x - 1 (x <= 0), double against long-double expl and expm1l and float
// against double std::exp and std::expm1, in units in the last place of the value nearest the
// reference: under 1 ulp and 2 ulp (the header's bound) over the whole normal range, the
// bridge's and drag's range [-2, 0], both sides of the switch at -ln(2)/2, and tiny arguments
// down to the smallest normal; and the edges: e^0 = 1, 0 below the smallest normal result, NaN
// through.
template <class T, class Ref>
void check_exp_nonpositive(T lowest_arg, int lowest_exponent) {
  const auto ulps = [](T got, Ref want) {
    const T w = T(want);
    const T ulp = std::nextafter(std::fabs(w), T(INFINITY)) - std::fabs(w);
    return double(std::fabs(Ref(got) - want) / Ref(ulp));
  };
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<T> wide(lowest_arg, 0), law(-2, 0), edge(T(-0.36), T(-0.33));
  double worst_exp = 0, worst_expm1 = 0;
  const auto at = [&](T x) {
    worst_exp = std::max(worst_exp, ulps(exp_nonpositive(x), std::exp(Ref(x))));
    worst_expm1 = std::max(worst_expm1, ulps(expm1_nonpositive(x), std::expm1(Ref(x))));
  };
  for (int k = 0; k < 100000; ++k) {
    at(wide(rng));
    at(law(rng));
    at(edge(rng));
    at(-std::ldexp(T(1) + T(k % 9) / 9, -(k % (lowest_exponent + 1))));
  }
  EXPECT_LT(worst_exp, 1.0);
  EXPECT_LT(worst_expm1, 2.0);
  EXPECT_GT(worst_exp, 0.0);   // the reference is wider: a zero would mean it was not
  EXPECT_EQ(exp_nonpositive(T(0)), T(1));
  EXPECT_EQ(exp_nonpositive(-T(0)), T(1));
  EXPECT_EQ(expm1_nonpositive(T(0)), T(0));
  EXPECT_GE(exp_nonpositive(lowest_arg), std::numeric_limits<T>::min());   // just above the cut: normal
  EXPECT_EQ(exp_nonpositive(lowest_arg - T(0.01)), T(0));
  EXPECT_EQ(exp_nonpositive(-T(INFINITY)), T(0));
  EXPECT_EQ(expm1_nonpositive(-T(INFINITY)), T(-1));
  EXPECT_TRUE(std::isnan(exp_nonpositive(T(NAN))));
  EXPECT_TRUE(std::isnan(expm1_nonpositive(T(NAN))));
}

TEST(Exp, NonpositiveArgumentsWithinOneAndTwoUlpOfAWiderReference) {
  check_exp_nonpositive<double, long double>(-708.39, 1070);
  check_exp_nonpositive<float, double>(-87.33f, 148);
}

TEST(Drag, ExactKickKeepsTerminalVelocityAndDecaysExponentially) {
  const Real gamma = Real(1.0 / 5.5e-8), a = -9.81;
  // Terminal velocity a / gamma is a fixed point for any step, even 100 relaxation times.
  for (double h : {1e-10, 5.5e-8, 5.5e-6})
    EXPECT_NEAR(drag_kick(a / gamma, a, gamma, Real(h)) / (a / gamma), 1.0, 10 * kEps);
  const Real v = drag_kick(1.0, 0.0, gamma, Real(2 * 5.5e-8));
  EXPECT_NEAR(v, std::exp(-2.0), 10 * kEps);
  EXPECT_EQ(drag_kick(1.0, 2.0, 0.0, 0.5), 2.0);   // no drag: plain kick
}
