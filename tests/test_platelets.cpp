// Rigid platelets: the shape generator, Omelyan's quaternion integrator against torque-free
// tops, the body reduction against a brute-force sum, drag and the plate on bodies.
#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include "drydem/offload.hpp"
#include "quaternion.hpp"
#include "diagnostics.hpp"
#include "shapes.hpp"
#include "test_util.hpp"

using namespace drydem;
using namespace drydem::test;

namespace {

constexpr bool kDouble = sizeof(Real) == 8;

// A body of one constituent with the given principal inertia: a free top.
Shape top_shape(double i1, double i2, double i3) {
  Shape s;
  s.name = "top";
  s.ox = {0}; s.oy = {0}; s.oz = {0}; s.radius = {kR};
  s.mass = sphere_mass();
  s.inertia = {i1, i2, i3};
  return s;
}

Scene one_body(const Shape& sh, double x, double y, double z, const double q[4], const double w[3] = nullptr,
               const double v[3] = nullptr) {
  Scene s;
  s.shapes.push_back(sh);
  BodyInit b;
  b.x = x; b.y = y; b.z = z;
  for (int k = 0; k < 4; ++k) b.q[k] = q[k];
  for (int k = 0; k < 3; ++k) {
    b.w[k] = w ? w[k] : 0;
    b.v[k] = v ? v[k] : 0;
  }
  s.bodies.push_back(b);
  return s;
}

Eigen::Quaterniond body_quat(const Snapshot& q, int k) { return Eigen::Quaterniond(q.bqw[k], q.bqx[k], q.bqy[k], q.bqz[k]); }

}  // namespace

TEST(PlateletShape, DiscMassInertiaAndDefaultCount) {
  const double R = 0.25e-6, rho = 4000;
  const Shape s = make_platelet(12, 1, R, rho);
  // The default platelet (r_e = 12, one layer, R = 0.25 um): D = 6 um, t = 0.5 um.
  EXPECT_EQ(s.size(), 109u) << "the default platelet's DEM particle count changed";
  const double D = 6e-6, t = 0.5e-6, m = rho * M_PI * D * D * t / 4;
  EXPECT_NEAR(s.mass / m, 1.0, 1e-12);
  EXPECT_NEAR(s.inertia[2] / (m * D * D / 8), 1.0, 1e-12);
  EXPECT_NEAR(s.inertia[0] / (m * (3 * D * D / 4 + t * t) / 12), 1.0, 1e-12);
  EXPECT_EQ(s.inertia[0], s.inertia[1]);
  // A lattice of touching particles: nearest neighbours exactly 2R apart, centroid at 0.
  double cx = 0, cy = 0, dmin = 1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    cx += s.ox[i];
    cy += s.oy[i];
    EXPECT_LE(std::hypot(s.ox[i], s.oy[i]), D / 2 - R + 1e-15);
    for (std::size_t j = i + 1; j < s.size(); ++j)
      dmin = std::min(dmin, std::sqrt(std::pow(s.ox[i] - s.ox[j], 2) + std::pow(s.oy[i] - s.oy[j], 2) +
                                      std::pow(s.oz[i] - s.oz[j], 2)));
  }
  EXPECT_NEAR(dmin, 2 * R, 1e-18);
  EXPECT_NEAR(cx, 0, 1e-18);
  EXPECT_NEAR(cy, 0, 1e-18);
  // Two layers: thickness 2 R layers, twice the particles of a disc twice as wide... per layer.
  const Shape s2 = make_platelet(5, 2, R, rho);
  EXPECT_NEAR(s2.thickness, 1e-6, 1e-18);
  EXPECT_NEAR(s2.diameter, 5e-6, 1e-18);
  EXPECT_EQ(s2.size() % 2, 0u);
}

TEST(PlateletShape, ShapeFromSpheresIsInItsPrincipalFrame) {
  // An L-shaped rod of spheres: inertia from the spheres with the parallel-axis theorem.
  const Shape s = shape_from_spheres({0, 1e-6, 2e-6, 0}, {0, 0, 0, 1e-6}, {0, 0, 0, 0}, {kR, kR, kR, kR}, kRho, "L");
  double cx = 0, cy = 0, ixy = 0;
  const double m = sphere_mass();
  for (std::size_t i = 0; i < s.size(); ++i) {
    cx += s.ox[i];
    cy += s.oy[i];
    ixy += -m * s.ox[i] * s.oy[i];
  }
  EXPECT_NEAR(cx, 0, 1e-18);
  EXPECT_NEAR(cy, 0, 1e-18);
  EXPECT_NEAR(ixy / s.inertia[2], 0, 1e-12);   // no product of inertia in the principal frame
  EXPECT_NEAR(s.mass / (4 * m), 1, 1e-12);
  EXPECT_LE(s.inertia[0], s.inertia[1]);
  EXPECT_LE(s.inertia[1], s.inertia[2]);
}

TEST(Orientation, OrientationVectorEqualsThePapersEquation12) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g;
  for (int k = 0; k < 1000; ++k) {
    Quat q{Real(g(rng)), Real(g(rng)), Real(g(rng)), Real(g(rng))};
    q = normalized(q);
    const Vec3 p = rotate(q, Vec3{1, 0, 0});
    // Omelyan's (xi, eta, zeta, chi) = (-y, x, z, w), the mapping in kernels/quaternion.hpp.
    const double xi = -q.y, eta = q.x, zeta = q.z, chi = q.w;
    const double p12[3] = {-xi * xi + eta * eta - zeta * zeta + chi * chi, 2 * (zeta * chi - xi * eta),
                           2 * (eta * zeta + xi * chi)};
    const double tol = kDouble ? 1e-14 : 1e-6;
    ASSERT_NEAR(p.x, p12[0], tol);
    ASSERT_NEAR(p.y, p12[1], tol);
    ASSERT_NEAR(p.z, p12[2], tol);
    // And the rotation agrees with Eigen's.
    const Eigen::Vector3d e = Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix() * Eigen::Vector3d::UnitX();
    ASSERT_NEAR(p.x, e.x(), tol);
    ASSERT_NEAR(p.z, e.z(), tol);
  }
}

TEST(SymmetricTop, PrecessesAtTheAnalyticRate) {
  // Torque-free symmetric top, I1 = I2 = I, I3 = 2 I. In the body frame omega turns about the
  // symmetry axis at Omega = omega3 (I3 - I1) / I1; in the lab the symmetry axis turns about
  // L at |L| / I1.
  const double I = 1e-26, I3 = 2e-26, w1 = 3e4, w3 = 1e4;
  Config c = bare();
  c.time.dt = 1e-3 / std::hypot(w1, w3);   // |omega| dt = 1e-3
  const double q0[4] = {1, 0, 0, 0}, w[3] = {w1, 0, w3};
  Engine e(c, one_body(top_shape(I, I, I3), 5e-6, 5e-6, 5e-6, q0, w));
  const Eigen::Vector3d L(I * w1, 0, I3 * w3);
  const Eigen::Vector3d Lh = L.normalized();
  // Track the angle of the symmetry axis about L.
  const Eigen::Vector3d u = (Eigen::Vector3d::UnitZ() - Lh * Lh.z()).normalized(), v = Lh.cross(u);
  double phase = 0, last = 0;
  const int steps = 20000;
  for (int s = 0; s < steps; ++s) {
    e.step();
    if (s % 10 == 9 || s == steps - 1) {
      const Snapshot q = e.snapshot();
      const Eigen::Vector3d a = body_quat(q, 0).toRotationMatrix() * Eigen::Vector3d::UnitZ();
      const double ang = std::atan2(a.dot(v), a.dot(u));
      double d = ang - last;
      while (d > M_PI) d -= 2 * M_PI;
      while (d < -M_PI) d += 2 * M_PI;
      phase += d;
      last = ang;
    }
  }
  const double expect = L.norm() / I * e.time();
  EXPECT_NEAR(phase / expect, 1.0, kDouble ? 1e-5 : 1e-3) << "phase " << phase << " expected " << expect;
  // Body-frame omega: its angle about e3 advances at Omega.
  const Snapshot q = e.snapshot();
  const Eigen::Vector3d wl(q.bwx[0], q.bwy[0], q.bwz[0]);
  const Eigen::Vector3d wb = body_quat(q, 0).toRotationMatrix().transpose() * wl;
  const double Omega = w3 * (I3 - I) / I;
  const double ang = std::atan2(wb.y(), wb.x());
  double want = std::fmod(Omega * e.time(), 2 * M_PI);
  if (want > M_PI) want -= 2 * M_PI;
  double diff = std::remainder(ang - want, 2 * M_PI);
  EXPECT_LT(std::abs(diff), kDouble ? 1e-3 : 1e-2) << "body-frame precession angle " << ang << " expected " << want;
  EXPECT_NEAR(wb.z(), w3, kDouble ? 1e-6 * w3 : 1e-3 * w3);
}

namespace {

struct TopRun {
  double max_energy_error = 0, max_L_error = 0;
};

TopRun asymmetric_top(double wdt, int steps) {
  const double I1 = 1e-26, I2 = 2e-26, I3 = 3e-26;
  const double w[3] = {2e4, 1e3, 1.5e4};   // near the unstable middle axis: a hard case
  const double wn = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  Config c = bare();
  c.time.dt = wdt / wn;
  const double q0[4] = {0.9, 0.1, -0.3, 0.2};
  Engine e(c, one_body(top_shape(I1, I2, I3), 5e-6, 5e-6, 5e-6, q0, w));
  auto energy_L = [&](double& E, Eigen::Vector3d& L) {
    auto& b = e.bodies();
    b.lx.pull(); b.ly.pull(); b.lz.pull(); b.qw.pull(); b.qx.pull(); b.qy.pull(); b.qz.pull();
    L = Eigen::Vector3d(b.lx[0], b.ly[0], b.lz[0]);
    const Eigen::Matrix3d R = Eigen::Quaterniond(b.qw[0], b.qx[0], b.qy[0], b.qz[0]).toRotationMatrix();
    const Eigen::Vector3d lb = R.transpose() * L;
    E = 0.5 * (lb.x() * lb.x() / I1 + lb.y() * lb.y() / I2 + lb.z() * lb.z() / I3);
  };
  // The angular momentum as the constituents carry it: their angular velocity omega (what the
  // contact and drag laws see) through the lab inertia R I R^T. The stored L is untouched
  // without torque, so comparing L with itself could not fail; this compares the engine's
  // omega = R I^-1 R^T L with L.
  auto L_from_omega = [&]() {
    auto& b = e.bodies();
    auto& p = e.store();
    p.wx.pull(); p.wy.pull(); p.wz.pull();
    b.qw.pull(); b.qx.pull(); b.qy.pull(); b.qz.pull();
    const Eigen::Matrix3d R = Eigen::Quaterniond(b.qw[0], b.qx[0], b.qy[0], b.qz[0]).toRotationMatrix();
    const Eigen::Vector3d w(p.wx[0], p.wy[0], p.wz[0]);
    return Eigen::Vector3d(R * Eigen::Vector3d(I1, I2, I3).asDiagonal() * R.transpose() * w);
  };
  double E0;
  Eigen::Vector3d L0;
  energy_L(E0, L0);
  TopRun r;
  for (int s = 1; s <= steps; ++s) {
    e.step();
    if (s % 100 == 0) {
      double E;
      Eigen::Vector3d L;
      energy_L(E, L);
      r.max_energy_error = std::max(r.max_energy_error, std::abs(E / E0 - 1));
      r.max_L_error = std::max(r.max_L_error, (L_from_omega() - L0).norm() / L0.norm());
    }
  }
  return r;
}

}  // namespace

TEST(AsymmetricTop, ConservesEnergyAndAngularMomentumOverManySteps) {
  // 1e5 steps on the host; the emulated device launches are slow, so it runs 2e4.
  const int steps = kOffload ? 20000 : 100000;
  const TopRun r = asymmetric_top(0.01, steps);
  // Torque-free: omega must carry L unchanged. The round trip L -> omega -> L through R I^-1 R^T
  // and back rounds at about 20 epsilon (float: measured 1.3e-6).
  EXPECT_LT(r.max_L_error, kDouble ? 1e-13 : 1e-5);
  EXPECT_LT(r.max_energy_error, kDouble ? 2e-5 : 1e-3) << "relative energy error " << r.max_energy_error;
}

TEST(AsymmetricTop, EnergyErrorFallsWithTheSquareOfTheStep) {
  if (!kDouble) GTEST_SKIP() << "float rounding hides the truncation error";
  // Same simulated time, steps of omega dt = 0.04 and 0.02: a second-order scheme's energy
  // error falls by about 4.
  const TopRun a = asymmetric_top(0.04, 2500), b = asymmetric_top(0.02, 5000);
  const double ratio = a.max_energy_error / b.max_energy_error;
  EXPECT_GT(ratio, 3.0) << a.max_energy_error << " vs " << b.max_energy_error;
  EXPECT_LT(ratio, 5.5) << a.max_energy_error << " vs " << b.max_energy_error;
}

namespace {

// A flat default platelet and a few spheres pressed onto it.
Scene platelet_with_spheres(double tilt) {
  const Shape sh = make_platelet(8, 1, kR, kRho);
  const double q[4] = {std::cos(tilt / 2), std::sin(tilt / 2), 0, 0};
  Scene s = one_body(sh, 5e-6, 5e-6, 4e-6, q);
  s.shapes[0] = sh;
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1.5e-6, 1.5e-6);
  for (int k = 0; k < 12; ++k) {
    // Just above the platelet's plane, overlapping a constituent or two.
    const Eigen::Vector3d off(u(rng), u(rng), (k % 2 ? 1 : -1) * 1.9 * kR);
    const Eigen::Vector3d r = Eigen::Vector3d(5e-6, 5e-6, 4e-6) +
                              Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix() * off;
    add(s, r.x(), r.y(), r.z(), 0.01 * u(rng) / 1.5e-6, 0, 0);
  }
  return s;
}

}  // namespace

TEST(RigidReduce, EqualsABruteForceSumOverConstituents) {
  Config c = bare();
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  c.material.rolling_friction = 0.3e-3;
  c.time.dt = 1e-10;
  Engine e(c, platelet_with_spheres(0.3));
  for (int i = 0; i < 20; ++i) e.step();
  e.compute_forces();
  auto& st = e.store();
  st.pull_all();
  auto& b = e.bodies();
  b.pull_all();
  const Eigen::Matrix3d R = Eigen::Quaterniond(b.qw[0], b.qx[0], b.qy[0], b.qz[0]).toRotationMatrix();
  Eigen::Vector3d F = Eigen::Vector3d::Zero(), T = Eigen::Vector3d::Zero();
  double Fabs = 0, Tabs = 0, L = 0;
  int members = 0;
  for (Index i = 0; i < e.size(); ++i) {
    if (st.body[i] != 0) continue;
    ++members;
    const Eigen::Vector3d f(st.fx[i], st.fy[i], st.fz[i]), t(st.tx[i], st.ty[i], st.tz[i]);
    const Eigen::Vector3d d = R * Eigen::Vector3d(st.ox[i], st.oy[i], st.oz[i]);
    F += f;
    T += d.cross(f) + t;
    Fabs += f.norm();
    Tabs += d.cross(f).norm() + t.norm();
    L += st.roll[i];
  }
  EXPECT_EQ(members, static_cast<int>(make_platelet(8, 1, kR, kRho).size()));
  ASSERT_GT(Fabs, 0);
  const double tol = kDouble ? 1e-12 : 1e-5;
  EXPECT_NEAR(b.fx[0], F.x(), tol * Fabs);
  EXPECT_NEAR(b.fz[0], F.z(), tol * Fabs);
  EXPECT_NEAR(b.tx[0], T.x(), tol * Tabs);
  EXPECT_NEAR(b.ty[0], T.y(), tol * Tabs);
  EXPECT_NEAR(b.tz[0], T.z(), tol * Tabs);
  EXPECT_NEAR(b.roll[0], L, tol * (L + 1e-30));
}

TEST(Platelet, TerminalVelocityUnderDragAndGravityWithoutSpuriousSpin) {
  // Drag acts on each of the N constituents: C = N 6 pi eta R, v_terminal = m g / C. The
  // constituents are symmetric about the centre, so a tilted platelet gets no torque.
  const Shape sh = make_platelet(12, 1, kR, kRho);
  Config c = bare();
  c.gravity.enabled = true;
  c.fluid.drag = true;
  c.time.dt = 0;
  const double tilt = 0.6;
  const double q[4] = {std::cos(tilt / 2), 0, std::sin(tilt / 2), 0};
  Engine e(c, one_body(sh, 5e-6, 5e-6, 50e-6, q));
  const double C = sh.size() * 6 * kPi * c.fluid.viscosity_water * kR, tau = sh.mass / C;
  while (e.time() < 30 * tau) e.step();
  const Snapshot s = e.snapshot();
  const double vt = sh.mass * 9.81 / C;
  EXPECT_NEAR(s.bvz[0] / -vt, 1.0, kDouble ? 1e-9 : 1e-4);
  EXPECT_NEAR(s.bvx[0], 0, 1e-12 * vt);
  const double spin = std::sqrt(s.bwx[0] * s.bwx[0] + s.bwy[0] * s.bwy[0] + s.bwz[0] * s.bwz[0]);
  EXPECT_LT(spin * sh.diameter, (kDouble ? 1e-9 : 1e-4) * vt) << "spurious spin " << spin << " rad/s";
  // Explicit drag on bodies keeps dt below half the relaxation time.
  EXPECT_LE(e.dt(), 0.5 * tau * (1 + 1e-12));
}

TEST(Platelet, DroppedFlatComesToRestFlatOnThePlate) {
  const Shape sh = make_platelet(8, 1, kR, kRho);
  Config c = on_the_plate(-1e3);
  c.fluid.drag = true;
  c.fluid.medium = "air";
  const double q[4] = {1, 0, 0, 0};
  const double v[3] = {2e-4, 0, 0};
  Engine e(c, one_body(sh, 5e-6, 5e-6, kR + 0.05e-6, q, nullptr, v));
  while (e.time() < 1e-4) e.step();
  const Snapshot s = e.snapshot();
  // At rest: speed far below the impact speed sqrt(2 g h) = 0.01 m/s.
  const double speed = std::sqrt(s.bvx[0] * s.bvx[0] + s.bvy[0] * s.bvy[0] + s.bvz[0] * s.bvz[0]);
  EXPECT_LT(speed, 1e-5);
  // Flat: the normal is vertical to 1e-6 rad.
  const Eigen::Vector3d nrm = body_quat(s, 0).toRotationMatrix() * Eigen::Vector3d::UnitZ();
  EXPECT_GT(std::abs(nrm.z()), 1 - 1e-12);
  // No constituent inside the plate beyond the Hertz overlap of its share of the weight.
  const double share = sh.mass * 1e3 / sh.size();
  const double E_eff = 1e7 / (1 - 0.0625);
  const double h_eq = std::pow(share / (2.0 / 3.0 * E_eff * std::sqrt(kR)), 2.0 / 3.0);
  for (std::size_t i = 0; i < s.z.size(); ++i) {
    EXPECT_GT(s.z[i] - s.radius[i], -3 * h_eq) << "constituent " << s.id[i];
    EXPECT_LT(s.z[i] - s.radius[i], 0.0) << "constituent " << s.id[i] << " not touching the plate";
  }
}

TEST(Platelet, ConstituentsOfOneBodyNeverInteract) {
  // Constituents 1.5 R apart overlap their neighbours by 0.5 R: alone, the body feels nothing.
  Shape sh = shape_from_spheres({-1.5 * kR, 0, 1.5 * kR, 0}, {0, 0, 0, 1.5 * kR}, {0, 0, 0, 0}, {kR, kR, kR, kR},
                                kRho, "overlapping");
  Config c = bare();
  c.material.friction = 0.2;
  c.material.contact_viscosity = 0.1;
  const double q[4] = {1, 0, 0, 0};
  {
    Engine e(c, one_body(sh, 5e-6, 5e-6, 5e-6, q));
    const Snapshot s = e.snapshot();
    for (std::size_t i = 0; i < s.fx.size(); ++i) {
      EXPECT_EQ(s.fx[i], 0.0);
      EXPECT_EQ(s.fz[i], 0.0);
    }
    EXPECT_EQ(e.last_pair().contacts, 0);
  }
  // Two such bodies pressed together: only pairs across the bodies act, and the body force
  // equals the Hertz sum over those pairs (friction off, at rest).
  c.material.friction = 0;
  Scene s = one_body(sh, 5e-6, 5e-6, 5e-6, q);
  BodyInit b2 = s.bodies[0];
  b2.z = 5e-6 + 1.8 * kR;
  s.bodies.push_back(b2);
  Engine e(c, s);
  auto& st = e.store();
  auto& nl = e.neighbors();
  st.pull_all();
  nl.nbr.pull();
  nl.count.pull();
  for (Index i = 0; i < e.size(); ++i)
    for (Index k = 0; k < nl.listed(i); ++k) ASSERT_NE(st.body[nl.nbr[nl.slot(i, k)]], st.body[i]);
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  double fz = 0;
  for (Index i = 0; i < e.size(); ++i)
    for (Index j = 0; j < e.size(); ++j) {
      if (st.body[i] != 0 || st.body[j] != 1) continue;
      const double dx = st.x[i] - st.x[j], dy = st.y[i] - st.y[j], dz = st.z[i] - st.z[j];
      const double h = 2 * kR - std::sqrt(dx * dx + dy * dy + dz * dz);
      if (h > 0) fz += 2.0 / 3.0 * E_eff * std::sqrt(kR / 2) * std::pow(h, 1.5) * dz / (2 * kR - h);
    }
  auto& bs = e.bodies();
  bs.pull_all();
  ASSERT_LT(fz, 0);   // body 0 is below body 1: pushed down
  EXPECT_NEAR(bs.fz[0] / fz, 1.0, kDouble ? 1e-12 : 1e-5);
  EXPECT_EQ(bs.fz[1], -bs.fz[0]);
}

TEST(Orientation, TensorOfIsotropicAndAlignedSets) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> iso, aligned;
  for (int k = 0; k < 200000; ++k) {
    const Eigen::Vector3d p = orientation_vector(g(rng), g(rng), g(rng), g(rng));
    EXPECT_NEAR(p.norm(), 1.0, 1e-12);
    iso.push_back(p);
    aligned.push_back(orientation_vector(1, 0, 0, g(rng) * 1e-9));   // about e_x, a tiny turn about z
  }
  const Eigen::Matrix3d A = orientation_tensor(iso);
  EXPECT_NEAR(A.trace(), 1.0, 1e-12);
  // Uniform random rotations: A = I / 3 up to sampling noise (sd ~ 0.3 / sqrt(N) ~ 7e-4).
  EXPECT_LT((A - Eigen::Matrix3d::Identity() / 3).cwiseAbs().maxCoeff(), 4e-3);
  EXPECT_NEAR(orientation_tensor(aligned)(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(polar_angle_deg(Eigen::Vector3d(1, 0, 0)), 90.0, 1e-12);
  EXPECT_NEAR(polar_angle_deg(Eigen::Vector3d(0, 0, -1)), 0.0, 1e-12);
}

TEST(Platelet, RollingResistanceStopsASpinWithoutReversingIt) {
  // A platelet lying on the plate, spinning about its normal: the resistance (mu_roll times
  // the plate's normal force, against omega) brings it to rest and never turns it back.
  const Shape sh = make_platelet(8, 1, kR, kRho);
  Config c = bare();
  c.wall.enabled = true;
  c.gravity.enabled = true;
  c.gravity.gz = -1e3;
  c.material.rolling_friction = 1e-8;   // small, so that the stop takes many steps (0.3e-3 m stops it in one)
  c.material.contact_viscosity = 0.1;
  c.time.dt = 0;
  const double q[4] = {1, 0, 0, 0}, w[3] = {0, 0, 200.0};
  const double E_eff = c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio);
  const double h_eq = std::pow(sh.mass * 1e3 / sh.size() / (2.0 / 3.0 * E_eff * std::sqrt(kR)), 2.0 / 3.0);
  Engine e(c, one_body(sh, 5e-6, 5e-6, kR - h_eq, q, w));
  double prev = 200, t_stop = -1;
  while (e.time() < 1e-4) {
    e.step();
    if (e.steps() % 50 && t_stop < 0) continue;
    const Snapshot s = e.snapshot();
    ASSERT_GE(s.bwz[0], -1e-9) << "spin reversed at t = " << e.time();
    ASSERT_LE(s.bwz[0], prev + 1e-9);
    if (t_stop < 0 && std::abs(s.bwz[0]) < 1e-6 * 200) t_stop = e.time();
    prev = s.bwz[0];
  }
  // Deceleration bound: mu_roll m g / I_z; the spin stops within the time that predicts.
  const double decel = c.material.rolling_friction * sh.mass * 1e3 / sh.inertia[2];
  ASSERT_GT(t_stop, 0) << "never stopped";
  EXPECT_LT(t_stop, 1.5 * 200 / decel);
  EXPECT_GT(t_stop, 0.5 * 200 / decel);
}
