// Binder bonds (kernels/contact_binder.hpp, docs/model.md section 12): the beam's normal
// frequency, the break at the strength, Newton's third law to the bit, a bitwise resume, and
// bonds only behind the drying front.
#include <gtest/gtest.h>
#include <cmath>
#include <random>
#include <vector>
#include "checkpoint.hpp"
#include "contact_binder.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {

constexpr double kGap = 25e-9;     // the start gap of a bonded pair, m (the reach is 50 nm)
constexpr double kEb = 1e9;        // bond modulus, Pa
constexpr double kLambda = 0.4;    // bond radius / particle radius

// Two particles in air (so dried from the start, where bonds form), no other force.
Config binder_config() {
  Config c = bare();
  c.fluid.medium = "air";
  c.binder.enabled = true;
  c.binder.bond_radius_ratio = kLambda;
  c.binder.youngs_modulus = kEb;
  c.material.youngs_modulus = 1e8;
  return c;
}

// The pair along x, its centres kGap further apart than touching, moving apart at vrel.
Scene pair_along_x(double vrel) {
  Scene s;
  const double d = 2 * kR + kGap;
  add(s, 3e-6 - d / 2, 3e-6, 3e-6, -vrel / 2);
  add(s, 3e-6 + d / 2, 3e-6, 3e-6, vrel / 2);
  return s;
}

double distance(const Snapshot& q) {
  const double dx = q.x[1] - q.x[0], dy = q.y[1] - q.y[0], dz = q.z[1] - q.z[0];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// k_n = E_b pi Rb^2 / L of the pair's bond.
double normal_stiffness(double L) {
  const double Rb = kLambda * kR;
  return kEb * kPi * Rb * Rb / L;
}

}  // namespace

TEST(BinderLaw, ThePairSwapGivesTheExactNegative) {
  // (i, j) and (j, i) see n, the contact-point velocity, w_i - w_j and the stored shear and
  // bending flipped; the force and the torques must come out exactly negated and swapped.
  BinderParams p;
  p.E = Real(kEb); p.G = Real(kEb / 2.6); p.radius_ratio = Real(kLambda); p.sigma_c = Real(1e12);
  p.tau_c = Real(1e12); p.eta = Real(0.1);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 100; ++trial) {
    Vec3 n{Real(u(rng)), Real(u(rng)), Real(u(rng))};
    n = (Real(1) / norm(n)) * n;
    const Real L = Real(2 * kR), d = Real(2 * kR * (1 + 0.01 * u(rng))), Rb = Real(kLambda * kR);
    const Vec3 li = -Real(kR) * n, lj = Real(kR) * n;
    const Vec3 vt{Real(u(rng)), Real(u(rng)), Real(u(rng))}, w{Real(1e4 * u(rng)), Real(1e4 * u(rng)), Real(1e4 * u(rng))};
    const Real un = Real(u(rng));
    Bond a;
    a.L = L;
    a.s = Vec3{Real(1e-9 * u(rng)), Real(1e-9 * u(rng)), Real(1e-9 * u(rng))};
    a.phi = Vec3{Real(1e-3 * u(rng)), Real(1e-3 * u(rng)), Real(1e-3 * u(rng))};
    a.twist = Real(1e-3 * u(rng));
    Bond b = a;
    b.s = -a.s;
    b.phi = -a.phi;
    const Real dt = Real(1e-10);
    const Real spin = Real(1e4 * u(rng));   // the pair's mean spin about n, seen from i
    const BondTerm ta = bond_term(a, p, Rb, d, n, li, lj, vt, w, spin, un, dt);
    const BondTerm tb = bond_term(b, p, Rb, d, -n, lj, li, -vt, -w, -spin, un, dt);
    ASSERT_FALSE(ta.broken);
    EXPECT_NE(ta.f.x, Real(0));
    EXPECT_EQ(ta.f.x, -tb.f.x); EXPECT_EQ(ta.f.y, -tb.f.y); EXPECT_EQ(ta.f.z, -tb.f.z);
    EXPECT_EQ(ta.ti.x, tb.tj.x); EXPECT_EQ(ta.ti.y, tb.tj.y); EXPECT_EQ(ta.ti.z, tb.tj.z);
    EXPECT_EQ(ta.tj.x, tb.ti.x); EXPECT_EQ(ta.tj.y, tb.ti.y); EXPECT_EQ(ta.tj.z, tb.ti.z);
    EXPECT_EQ(a.s.x, -b.s.x); EXPECT_EQ(a.phi.y, -b.phi.y); EXPECT_EQ(a.twist, b.twist);
  }
}

TEST(BinderLaw, ABondBendsAndTwistsByItsBeamStiffnesses) {
  // Held still with a pure relative rotation w for dt: phi_b = dt w_t, phi_t = dt w . n, and the
  // moments on i are -E_b I / L phi_b and -G_b J / L phi_t n, I = pi Rb^4 / 4, J = 2 I.
  BinderParams p;
  p.E = Real(kEb); p.G = Real(kEb / 2.6); p.radius_ratio = Real(kLambda); p.sigma_c = Real(1e12); p.tau_c = Real(1e12);
  const Vec3 n{0, 0, 1};
  const Real L = Real(2 * kR), Rb = Real(kLambda * kR), dt = Real(1e-9);
  Bond b;
  b.L = L;
  const Vec3 w{Real(1e3), Real(-2e3), Real(5e2)};
  const BondTerm t = bond_term(b, p, Rb, L, n, Vec3{0, 0, -Real(kR)}, Vec3{0, 0, Real(kR)}, Vec3{0, 0, 0}, w, 0, 0, dt);
  const double I = kPi * std::pow(kLambda * kR, 4) / 4, kb = kEb * I / (2 * kR), kt = kEb / 2.6 * 2 * I / (2 * kR);
  const double tol = sizeof(Real) == 8 ? 1e-12 : 1e-5;
  EXPECT_NEAR(double(t.ti.x), -kb * 1e3 * 1e-9, tol * kb * 1e-6);
  EXPECT_NEAR(double(t.ti.y), kb * 2e3 * 1e-9, tol * kb * 2e-6);
  EXPECT_NEAR(double(t.ti.z), -kt * 5e2 * 1e-9, tol * kt * 5e-7);
  EXPECT_EQ(double(t.f.x), 0.0);
  EXPECT_EQ(double(t.f.z), 0.0);
}

TEST(BinderLaw, TheDeformationTurnsWithThePairsSpinAboutItsAxis) {
  // A pair spinning together about n at Omega carries its bond's shear and bending along: after a
  // step they have turned about n by Omega dt (and no relative motion added anything).
  BinderParams p;
  p.E = Real(kEb); p.G = Real(kEb / 2.6); p.radius_ratio = Real(kLambda); p.sigma_c = Real(1e12); p.tau_c = Real(1e12);
  const Vec3 n{1, 0, 0};
  Bond b;
  b.L = Real(2 * kR);
  b.s = Vec3{0, Real(1e-9), 0};
  b.phi = Vec3{0, 0, Real(1e-3)};
  const Real omega = Real(1e7), dt = Real(1e-8);   // a turn of 0.1 rad
  bond_term(b, p, Real(kLambda * kR), Real(2 * kR), n, Vec3{-Real(kR), 0, 0}, Vec3{Real(kR), 0, 0}, Vec3{0, 0, 0},
            Vec3{0, 0, 0}, omega, 0, dt);
  const double tol = sizeof(Real) == 8 ? 1e-12 : 1e-6;
  EXPECT_NEAR(double(b.s.y), 1e-9 * std::cos(0.1), tol * 1e-9);
  EXPECT_NEAR(double(b.s.z), 1e-9 * std::sin(0.1), tol * 1e-9);
  EXPECT_NEAR(double(b.phi.y), -1e-3 * std::sin(0.1), tol * 1e-3);
  EXPECT_NEAR(double(b.phi.z), 1e-3 * std::cos(0.1), tol * 1e-3);
  EXPECT_EQ(double(b.s.x), 0.0);
}

TEST(Binder, ABondsStateTravelsAcrossNeighbourRebuildsExactly) {
  // A sheared, bent and twisted bond on a dumbbell that orbits about z (so the pair's order in
  // the cell-sorted arrays swaps, and a half list stores the pair under the other particle) and
  // spins about its axis: with a small skin the list is rebuilt about 80 times, with a large
  // one never; both must give the same motion to the bit.
  const double L = 2 * kR + kGap;
  const double omega = 2.0 / (L / 2);   // orbital speed 2 m/s
  for (const char* list : {"full", "half"}) {
    if (std::string(list) == "half" && !half_list_supported()) continue;
    Snapshot end[2];
    long long rebuilds[2] = {0, 0};
    int swaps = 0;
    for (int run = 0; run < 2; ++run) {
      Config c = binder_config();
      c.neighbor.list = list;
      c.binder.tensile_strength = c.binder.shear_strength = 1e8;   // far above what the orbit needs
      c.time.dt = 2e-11;
      c.neighbor.skin = run == 0 ? 2e-8 : 2e-6;
      c.box.periodic = true;   // centred on x = 0, the periodic seam, which is always a cell boundary
      c.box.lx = c.box.ly = 6e-6;
      Scene s;
      const double v = omega * L / 2, dv = 0.05, dw = 2e5, wx = 3e5;   // shear, bending, common spin about x
      add(s, c.box.lx - L / 2, 3e-6, 3e-6, 0, -v, dv, wx, dw, omega);
      add(s, L / 2, 3e-6, 3e-6, 0, v, -dv, wx, -dw, omega);
      Engine e(c, s);
      ASSERT_EQ(e.bonds(), 1);
      std::int64_t first = -1;
      for (int i = 0; i < 20000; ++i) {
        e.step();
        if (run == 0 && i % 50 == 0) {
          e.store().id.pull();
          if (first >= 0 && e.store().id[0] != first) ++swaps;
          first = e.store().id[0];
        }
      }
      ASSERT_EQ(e.bonds(), 1) << list;
      end[run] = e.snapshot();
      rebuilds[run] = e.rebuilds();
    }
    EXPECT_GT(rebuilds[0], 50) << list;
    EXPECT_LE(rebuilds[1], 1) << list;
    EXPECT_GT(swaps, 0) << list << ": the pair's order never swapped";
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(end[0].x[k], end[1].x[k]) << list;
      EXPECT_EQ(end[0].vy[k], end[1].vy[k]) << list;
      EXPECT_EQ(end[0].vz[k], end[1].vz[k]) << list;
      EXPECT_EQ(end[0].wx[k], end[1].wx[k]) << list;
      EXPECT_EQ(end[0].wy[k], end[1].wy[k]) << list;
    }
  }
}

TEST(Binder, ABondedPairOscillatesAtTheBeamsNormalFrequency) {
  // Stretch and compression of the bond alone (the pair never touches): the relative distance
  // oscillates about L at omega = sqrt(k_n / m_eff), k_n = E_b pi Rb^2 / L, m_eff = m / 2.
  const double L = 2 * kR + kGap;
  const double omega = std::sqrt(normal_stiffness(L) / (0.5 * sphere_mass()));
  const double amplitude = 1e-9;   // m, a twentieth of the stretch the bond breaks at
  Config c = binder_config();
  c.time.dt = 2 * kPi / omega / 1000;
  Engine e(c, pair_along_x(omega * amplitude));
  ASSERT_EQ(e.bonds(), 1);
  std::vector<double> up;   // the times the distance crosses L upwards
  double prev = distance(e.snapshot()) - L, t_prev = e.time();
  while (e.time() < 6.2 * 2 * kPi / omega) {
    e.step();
    const double x = distance(e.snapshot()) - L;
    if (prev < 0 && x >= 0) up.push_back(t_prev + (e.time() - t_prev) * (-prev) / (x - prev));
    prev = x;
    t_prev = e.time();
  }
  ASSERT_GE(up.size(), 5u);
  const double period = (up.back() - up.front()) / double(up.size() - 1);
  EXPECT_NEAR(period * omega / (2 * kPi), 1.0, 0.01) << "period " << period << " s";
  EXPECT_EQ(e.bonds(), 1);
  EXPECT_EQ(e.bonds_broken(), 0);
}

// The period of q(snapshot) from its upward zero crossings over `periods` expected periods.
template <class Q>
double measured_period(Engine& e, Q q, double expected, double periods = 6.2) {
  std::vector<double> up;
  double prev = q(e.snapshot()), t_prev = e.time();
  while (e.time() < periods * expected) {
    e.step();
    const double x = q(e.snapshot());
    if (prev < 0 && x >= 0) up.push_back(t_prev + (e.time() - t_prev) * (-prev) / (x - prev));
    prev = x;
    t_prev = e.time();
  }
  return up.size() < 3 ? -1 : (up.back() - up.front()) / double(up.size() - 1);
}

TEST(Binder, ABondedPairShearsBendsAndTwistsAtItsBeamFrequencies) {
  // The free pair's other modes, each excited alone with no net momentum or angular momentum
  // (two equal spheres, I = (2/5) m R^2, the bond's centre halfway):
  //  - bending (spins +w, -w about z): omega^2 = 2 k_b / I, k_b = E_b I_b / L;
  //  - twist (spins +w, -w about the axis): omega^2 = 2 k_t / I, k_t = G_b J_b / L;
  //  - shear (v +-u along y, both spinning at L m u / (2 I)): the bond point's shear
  //    s = 2 y + L theta with theta = L m y / (2 I), so omega^2 = (2 k_s / m)(1 + L^2 m / (4 I)),
  //    k_s = 12 E_b I_b / L^3.
  const double L = 2 * kR + kGap, m = sphere_mass(), I = 0.4 * m * kR * kR;
  const double Rb = kLambda * kR, Ib = kPi * std::pow(Rb, 4) / 4, Jb = 2 * Ib;
  const double nu = 0.3, Gb = kEb / (2 * (1 + nu));
  const double kb = kEb * Ib / L, kt = Gb * Jb / L, ks = 12 * kEb * Ib / (L * L * L);
  struct Mode { const char* name; double omega; };
  const Mode modes[] = {{"bending", std::sqrt(2 * kb / I)}, {"twist", std::sqrt(2 * kt / I)},
                        {"shear", std::sqrt(2 * ks / m * (1 + L * L * m / (4 * I)))}};
  for (const Mode& md : modes) {
    Config c = binder_config();
    c.binder.poisson_ratio = nu;
    const double T = 2 * kPi / md.omega;
    c.time.dt = T / 1000;
    const double amp = 1e-3;   // rad (bending, twist) or the shear's y / L
    Scene s;
    const std::string name = md.name;
    if (name == "bending") {
      add(s, 3e-6 - L / 2, 3e-6, 3e-6, 0, 0, 0, 0, 0, md.omega * amp);
      add(s, 3e-6 + L / 2, 3e-6, 3e-6, 0, 0, 0, 0, 0, -md.omega * amp);
    } else if (name == "twist") {
      add(s, 3e-6 - L / 2, 3e-6, 3e-6, 0, 0, 0, md.omega * amp, 0, 0);
      add(s, 3e-6 + L / 2, 3e-6, 3e-6, 0, 0, 0, -md.omega * amp, 0, 0);
    } else {
      const double u = md.omega * amp * L, w = L * m * u / (2 * I);
      add(s, 3e-6 - L / 2, 3e-6, 3e-6, 0, u, 0, 0, 0, w);
      add(s, 3e-6 + L / 2, 3e-6, 3e-6, 0, -u, 0, 0, 0, w);
    }
    Engine e(c, s);
    ASSERT_EQ(e.bonds(), 1) << name;
    const double period = name == "shear" ? measured_period(e, [](const Snapshot& q) { return q.vy[0]; }, T)
                          : name == "twist" ? measured_period(e, [](const Snapshot& q) { return q.wx[0]; }, T)
                                            : measured_period(e, [](const Snapshot& q) { return q.wz[0]; }, T);
    EXPECT_NEAR(period / T, 1.0, 0.01) << name << ": period " << period << " s, beam theory " << T << " s";
    EXPECT_EQ(e.bonds(), 1) << name;
  }
}

TEST(Binder, APairPulledApartBreaksAtTheTensileStrength) {
  // In pure tension sigma = E_b (d - L) / L: the bond breaks in the first step whose stretch
  // passes x_c = sigma_c L / E_b, and then exerts nothing.
  const double L = 2 * kR + kGap;
  Config c = binder_config();
  const double xc = c.binder.tensile_strength * L / kEb;
  const double omega = std::sqrt(normal_stiffness(L) / (0.5 * sphere_mass()));
  c.time.dt = 2 * kPi / omega / 2000;
  Engine e(c, pair_along_x(2 * omega * xc));   // twice the speed the bond can stop
  ASSERT_EQ(e.bonds(), 1);
  double last_bonded = 0, first_free = 0;
  for (int i = 0; i < 4000 && first_free == 0; ++i) {
    e.step();
    if (e.bonds() == 1) last_bonded = distance(e.snapshot()) - L;
    else first_free = distance(e.snapshot()) - L;
  }
  ASSERT_GT(first_free, 0.0) << "the bond never broke";
  const double tol = sizeof(Real) == 8 ? 1e-6 : 1e-3;   // d - L in float: 5e-7 m minus 5e-7 m
  EXPECT_LE(last_bonded, xc * (1 + tol));
  EXPECT_GT(first_free, xc * (1 - tol));
  EXPECT_LT(first_free - last_bonded, 0.05 * xc);   // the step's resolution
  EXPECT_EQ(e.bonds_broken(), 1);
  // Broken, it exerts nothing: the pair drifts apart at a constant speed.
  const Snapshot a = e.snapshot();
  for (int i = 0; i < 10; ++i) e.step();
  const Snapshot b = e.snapshot();
  EXPECT_EQ(a.vx[0], b.vx[0]);
  EXPECT_EQ(b.fx[0], 0.0);
  EXPECT_EQ(e.bonds(), 0);
}

TEST(Binder, BondForcesObeyNewtonsThirdLawToTheBit) {
  // A bonded pair with random velocities and spins: the forces are exact negatives (full and
  // half lists), and force and torque conserve angular momentum to rounding.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const char* list : {"full", "half"}) {
    if (std::string(list) == "half" && !half_list_supported()) continue;
    for (int trial = 0; trial < 10; ++trial) {
      Config c = binder_config();
      c.neighbor.list = list;
      c.material.contact_viscosity = 0.1;
      c.binder.tensile_strength = c.binder.shear_strength = 1e12;   // no break in this test
      Scene s;
      double dir[3] = {u(rng), u(rng), u(rng)};
      const double nd = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
      const double d = 2 * kR + kGap * std::abs(u(rng));
      add(s, 3e-6, 3e-6, 3e-6, 0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng), 1e6 * u(rng), 1e6 * u(rng), 1e6 * u(rng));
      add(s, 3e-6 + d * dir[0] / nd, 3e-6 + d * dir[1] / nd, 3e-6 + d * dir[2] / nd, 0.1 * u(rng), 0.1 * u(rng),
          0.1 * u(rng), 1e6 * u(rng), 1e6 * u(rng), 1e6 * u(rng));
      Engine e(c, s);
      ASSERT_EQ(e.bonds(), 1);
      for (int i = 0; i < 20; ++i) e.step();
      ASSERT_EQ(e.bonds(), 1);
      ParticleStore& st = e.store();
      for (auto* a : {&st.x, &st.y, &st.z, &st.fx, &st.fy, &st.fz, &st.tx, &st.ty, &st.tz}) a->pull();
      ASSERT_NE(st.fx[0], Real(0));
      EXPECT_EQ(st.fx[0], -st.fx[1]) << list;
      EXPECT_EQ(st.fy[0], -st.fy[1]) << list;
      EXPECT_EQ(st.fz[0], -st.fz[1]) << list;
      // Angular momentum about particle 0: (r_1 - r_0) x f_1 + t_0 + t_1 = 0.
      const double rx = st.x[1] - st.x[0], ry = st.y[1] - st.y[0], rz = st.z[1] - st.z[0];
      const double f1[3] = {st.fx[1], st.fy[1], st.fz[1]};
      const double L[3] = {ry * f1[2] - rz * f1[1] + st.tx[0] + st.tx[1], rz * f1[0] - rx * f1[2] + st.ty[0] + st.ty[1],
                           rx * f1[1] - ry * f1[0] + st.tz[0] + st.tz[1]};
      const double scale = std::abs(double(st.tx[0])) + std::abs(double(st.ty[0])) + std::abs(double(st.tz[0])) +
                           2 * kR * (std::abs(f1[0]) + std::abs(f1[1]) + std::abs(f1[2]));
      const double tol = sizeof(Real) == 8 ? 1e-12 : 1e-4;
      for (double l : L) EXPECT_LT(std::abs(l), tol * scale) << list;
    }
  }
}

TEST(Binder, AResumeWithBondsIsBitwise) {
  // A bonded packing in air, stepped, saved, and loaded into a fresh engine: both go on the same.
  Config c = binder_config();
  c.box.periodic = true;
  c.box.lx = c.box.ly = 4e-6;
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  c.binder.tensile_strength = 1e6;   // weak, so that bonds also break
  c.time.dt = 2e-11;
  const Scene s = random_packing(200, 4e-6, 4e-6, 3e-6, 8, 0.2e-6, 0.3e-6, 0.5);
  Engine a(c, s);
  EXPECT_GT(a.bonds(), 50);
  for (int i = 0; i < 200; ++i) a.step();
  Blob blob;
  a.save(blob);
  Engine b(c, s);
  BlobReader r(blob.bytes());
  b.load(r);
  for (int i = 0; i < 300; ++i) {
    a.step();
    b.step();
  }
  EXPECT_GT(a.bonds_broken(), 0);
  EXPECT_EQ(a.bonds(), b.bonds());
  EXPECT_EQ(a.bonds_broken(), b.bonds_broken());
  const Snapshot qa = a.snapshot(), qb = b.snapshot();
  for (std::size_t i = 0; i < qa.x.size(); ++i) {
    ASSERT_EQ(qa.x[i], qb.x[i]) << i;
    ASSERT_EQ(qa.vz[i], qb.vz[i]) << i;
    ASSERT_EQ(qa.wy[i], qb.wy[i]) << i;
  }
}

TEST(Binder, BondsFormOnlyBehindTheFrontAsItPasses) {
  // A simple cubic lattice, 30 nm gaps (within the 50 nm reach), nothing moving, under a front
  // at 10 m/s: at every moment the intact bonds are exactly the lattice's pairs with both
  // particles above the front (a horizontal pair bonds as its layer dries, a vertical pair as
  // its lower particle does), and every bond joins two dried particles.
  Config c = binder_config();
  c.fluid.medium = "water";
  c.drying.enabled = true;
  c.drying.front_speed = 10;
  c.box.periodic = true;
  const int m = 7, layers = 7;
  const double a = 2 * kR + 30e-9, z0 = 0.3e-6;
  c.box.lx = c.box.ly = m * a;
  c.time.dt = 5e-11;
  Scene s;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) add(s, (i + 0.5) * a, (j + 0.5) * a, z0 + k * a);
  Engine e(c, s);
  EXPECT_EQ(e.bonds(), 0);
  auto expected = [&](double front) {
    long long n = 0;
    for (int k = 0; k < layers; ++k) {
      if (!(z0 + k * a > front)) continue;
      n += 2 * m * m;                                  // the layer's own pairs (periodic)
      if (k + 1 < layers) n += m * m;                  // to the layer above, dried before
    }
    return n;
  };
  int checks = 0;
  while (e.front_z() > 0.1e-6) {
    for (int i = 0; i < 300; ++i) e.step();
    ParticleStore& st = e.store();
    NeighborList& nl = e.neighbors();
    st.z.pull();
    nl.nbr.pull(); nl.count.pull(); nl.flag.pull();
    const Index n = nl.n();
    for (Index i = 0; i < n; ++i)
      for (Index k = 0; k < nl.listed(i); ++k) {
        const Index slot = nl.slot(i, k);
        if (!(nl.flag[slot] & kFlagBond)) continue;
        ASSERT_GT(double(st.z[i]), e.front_z()) << "a bonded particle below the front";
        ASSERT_GT(double(st.z[nl.nbr[slot]]), e.front_z()) << "a bonded particle below the front";
      }
    EXPECT_EQ(e.bonds(), expected(e.front_z())) << "front at " << e.front_z() << " m";
    ++checks;
  }
  EXPECT_GT(checks, 5);
  EXPECT_EQ(e.bonds(), 3 * m * m * layers - m * m);
  EXPECT_EQ(e.bonds_broken(), 0);
}

TEST(Binder, AtDryingAPairThatComesWithinReachLaterNeverBonds) {
  // Two spheres in air (dried from the start), 120 nm apart, closing at 1 m/s: at_drying, the
  // bond could only form at the start, when they were beyond the reach; on_approach, it forms
  // as the gap falls below the reach.
  for (const char* forms : {"at_drying", "on_approach"}) {
    Config c = binder_config();
    c.binder.forms = forms;
    c.binder.tensile_strength = c.binder.shear_strength = 1e12;
    c.time.dt = 1e-11;
    Scene s;
    const double d = 2 * kR + 120e-9;
    add(s, 3e-6 - d / 2, 3e-6, 3e-6, 0.5);
    add(s, 3e-6 + d / 2, 3e-6, 3e-6, -0.5);
    Engine e(c, s);
    EXPECT_EQ(e.bonds(), 0);
    long long most = 0;
    double gap_at_bond = -1;
    for (int i = 0; i < 15000; ++i) {   // 150 ns: the gap closes by 150 nm
      e.step();
      if (e.bonds() > most) gap_at_bond = distance(e.snapshot()) - 2 * kR;
      most = std::max(most, e.bonds());
    }
    if (std::string(forms) == "at_drying") {
      EXPECT_EQ(most, 0);
    } else {
      EXPECT_EQ(most, 1);
      EXPECT_LT(gap_at_bond, c.binder.reach);
      EXPECT_GT(gap_at_bond, c.binder.reach - 1e-10);   // within the step it came within reach
    }
  }
}
