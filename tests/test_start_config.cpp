// Start configuration: orientation tensors from the evolutionary fit, overlap-free
// placement and the filling fractions of the paper's composition grid.
#include <gtest/gtest.h>
#include <cstring>
#include <sys/wait.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include "diagnostics.hpp"
#include "start_config.hpp"
#include "test_util.hpp"

using namespace drydem;

namespace {

Config filament(double phi_pl, double phi_sp, double lz = 30e-6, unsigned seed = 1) {
  Config c;
  c.scene.kind = "filament";
  c.filament.lz = lz;
  c.filament.phi_platelets = phi_pl;
  c.filament.phi_spheres = phi_sp;
  c.filament.seed = seed;
  c.run.progress = false;
  return c;
}

void expect_error(const Eigen::Matrix3d& A, const std::string& words) {
  try {
    check_orientation_tensor(A, "bin 3");
    ADD_FAILURE() << "accepted an invalid tensor";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bin 3"), std::string::npos) << e.what();
  }
}

}  // namespace

// PolarNormal draws what std::normal_distribution draws from the same engine, to the bit
// (interleaved with other draws of the engine, as the fit interleaves its picks), and its
// values are standard normal: mean 0, variance 1 and P(|x| < 1) = 0.6827 within 4 standard
// errors of 1e6 draws.
TEST(OrientationFit, PolarNormalDrawsTheStandardLibrarysValues) {
  std::mt19937_64 a(7), b(7);
  std::normal_distribution<double> ref;
  PolarNormal fast;
  std::uniform_int_distribution<int> pick(0, 9);
  const int n = 1000000;
  int differ = 0, inside = 0;
  double sum = 0, sum2 = 0;
  for (int k = 0; k < n; ++k) {
    const double x = ref(a), y = fast(b);
    differ += std::memcmp(&x, &y, sizeof x) != 0;
    if (k % 3 == 0) EXPECT_EQ(pick(a), pick(b));
    sum += y;
    sum2 += y * y;
    inside += std::abs(y) < 1;
  }
  EXPECT_EQ(differ, 0);
  EXPECT_EQ(a(), b());   // the engines drew the same numbers
  const double mean = sum / n, var = sum2 / n - mean * mean;
  EXPECT_NEAR(mean, 0, 4 / std::sqrt(double(n)));
  EXPECT_NEAR(var, 1, 4 * std::sqrt(2.0 / n));
  const double p = 0.682689492137;
  EXPECT_NEAR(double(inside) / n, p, 4 * std::sqrt(p * (1 - p) / n));
}

TEST(OrientationFit, RefusesTensorsThatAreNotOrientationTensors) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity() / 3;
  A(0, 1) = 0.1;
  expect_error(A, "not symmetric");
  expect_error(Eigen::Matrix3d::Identity() / 2, "trace");
  Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
  B(0, 0) = 1.2;
  B(1, 1) = -0.2;
  expect_error(B, "semi-definite");
  EXPECT_NO_THROW(check_orientation_tensor(Eigen::Matrix3d::Identity() / 3, "iso"));
  // Through the configuration: a bin with a_xx + a_yy + a_zz != 1 is refused.
  Config c = filament(0.1, 0.1);
  c.filament.a_xx = {0.5};
  c.filament.a_yy = {0.3};
  c.filament.a_zz = {0.3};
  EXPECT_THROW(bin_targets(c), ConfigError);
}

TEST(OrientationFit, ReachesFrobenius1e3ForRandomValidTargets) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 30; ++trial) {
    Eigen::Matrix3d M;
    for (int k = 0; k < 9; ++k) M(k / 3, k % 3) = g(rng);
    Eigen::Matrix3d A = M * M.transpose();
    A /= A.trace();
    for (int n : {3, 12, 200}) {
      const OrientationFit f = fit_orientations(A, n, rng);
      EXPECT_LE(f.error, 1e-3) << "n " << n << " trial " << trial;
      EXPECT_NEAR((orientation_tensor(f.p) - A).norm(), f.error, 1e-9);   // the reported error is the real one
      for (const auto& p : f.p) EXPECT_NEAR(p.norm(), 1.0, 1e-12);
    }
  }
}

TEST(OrientationFit, IsotropicAndFullyAlignedTargets) {
  std::mt19937_64 rng(5);
  const OrientationFit iso = fit_orientations(Eigen::Matrix3d::Identity() / 3, 50, rng);
  EXPECT_LE((iso.achieved - Eigen::Matrix3d::Identity() / 3).norm(), 1e-3);
  Eigen::Matrix3d X = Eigen::Matrix3d::Zero();
  X(0, 0) = 1;
  const OrientationFit al = fit_orientations(X, 50, rng);
  EXPECT_NEAR(al.achieved(0, 0), 1.0, 1e-3);
  // The quaternion puts body x on p, whatever the spin.
  for (int k = 0; k < 20; ++k) {
    const Eigen::Quaterniond q = orientation_quaternion(iso.p[k], rng);
    EXPECT_LT((orientation_vector(q.w(), q.x(), q.y(), q.z()) - iso.p[k]).norm(), 1e-12);
  }
}

TEST(Filament, FillingFractionsAndTensorsOnThePapersGrid) {
  // phi_Pl 0 to 0.3, phi_Sp 0 to 0.4, total at most 0.6, in an 18 x 25 x 30 um RVE. Random
  // insertion of platelets jams near 0.2: phi_Pl = 0.3 is placed at a reduced size and
  // grown back (densify.hpp), then the spheres fill the space around the platelets.
  for (double pl : {0.0, 0.1, 0.2, 0.3})
    for (double sp : {0.0, 0.1, 0.2, 0.3, 0.4}) {
      if (pl + sp > 0.6 + 1e-9) continue;
      const Config c = filament(pl, sp);
      FilamentReport r;
      const Scene s = build_filament(c, &r);
      EXPECT_NEAR(r.phi_platelets, pl, 0.01) << pl << "/" << sp;
      EXPECT_NEAR(r.phi_spheres, sp, 0.01) << pl << "/" << sp;
      EXPECT_EQ(r.densified, pl > 0.25) << pl << "/" << sp;
      for (int b = 0; b < c.filament.bins; ++b) {
        EXPECT_EQ(r.bins[b].placed, r.bins[b].platelets) << "bin " << b + 1 << " keeps its platelets";
        if (r.bins[b].platelets >= 3) EXPECT_LE(r.bins[b].placed_error, 1e-3) << "bin tensor " << pl << "/" << sp;
      }
      // The engine's own contact search: no overlap at all from random insertion; after
      // densification none beyond filament.max_overlap (a fraction of the smaller radius).
      if (s.size() + s.bodies.size() > 0 && pl + sp > 0) {
        Engine e(c, s);
        if (r.densified) {
          EXPECT_LE(e.last_pair().max_overlap_ratio, c.filament.max_overlap * (1 + 1e-6)) << pl << "/" << sp;
          EXPECT_LE(r.densify.max_overlap, c.filament.max_overlap) << pl << "/" << sp;
          EXPECT_GT(r.densify.max_overlap, 0.0) << "a densified packing touches";
        } else {
          EXPECT_EQ(e.last_pair().max_overlap_ratio, 0.0) << pl << "/" << sp;
          EXPECT_EQ(e.last_pair().contacts, 0) << pl << "/" << sp;
        }
      }
    }
}

TEST(Filament, DensificationHoldsEveryPlateletsOrientationVector) {
  // Growth turns a platelet only about its own p: <p p> of every bin is the fitted one, and
  // p of each platelet is the one it was placed with (the same seed without the growth
  // would not place them, so compare with the fit: every p is a unit vector whose tensor per
  // bin equals the fit's achieved tensor to rounding).
  Config c = filament(0.3, 0.1);
  c.filament.max_overlap = 0.002;   // a tighter end than the default, still reached
  FilamentReport r;
  const Scene s = build_filament(c, &r);
  ASSERT_TRUE(r.densified);
  EXPECT_LT(r.densify.start_scale, 1.0);
  EXPECT_LE(r.densify.max_overlap, 0.002);
  std::vector<std::vector<Eigen::Vector3d>> per(c.filament.bins);
  for (const auto& b : s.bodies) {
    const double qn = std::sqrt(b.q[0] * b.q[0] + b.q[1] * b.q[1] + b.q[2] * b.q[2] + b.q[3] * b.q[3]);
    EXPECT_NEAR(qn, 1.0, 1e-12);
    const int bin = std::min(c.filament.bins - 1, int(b.z / (c.filament.lz / c.filament.bins)));
    per[bin].push_back(orientation_vector(b.q[0], b.q[1], b.q[2], b.q[3]));
  }
  for (int b = 0; b < c.filament.bins; ++b)
    EXPECT_LE((orientation_tensor(per[b]) - r.bins[b].achieved).norm(), 1e-12) << "bin " << b + 1;
  Engine e(c, s);
  EXPECT_LE(e.last_pair().max_overlap_ratio, 0.002 * (1 + 1e-6));
  // The same seed gives the same densified scene.
  const Scene t = build_filament(c);
  ASSERT_EQ(t.bodies.size(), s.bodies.size());
  for (std::size_t k = 0; k < s.bodies.size(); ++k) {
    EXPECT_EQ(t.bodies[k].x, s.bodies[k].x);
    EXPECT_EQ(t.bodies[k].q[2], s.bodies[k].q[2]);
  }
  EXPECT_EQ(t.x, s.x);
}

TEST(Filament, PlateletCentresLieInTheirBinsWithTheBinsTensor) {
  const Config c = filament(0.2, 0.1);
  FilamentReport r;
  const Scene s = build_filament(c, &r);
  const auto targets = bin_targets(c);
  std::vector<std::vector<Eigen::Vector3d>> per(c.filament.bins);
  for (const auto& b : s.bodies) {
    const int bin = std::min(c.filament.bins - 1, int(b.z / (c.filament.lz / c.filament.bins)));
    per[bin].push_back(orientation_vector(b.q[0], b.q[1], b.q[2], b.q[3]));
  }
  for (int b = 0; b < c.filament.bins; ++b) {
    EXPECT_EQ(int(per[b].size()), r.bins[b].platelets) << "bin " << b + 1;
    EXPECT_LE((orientation_tensor(per[b]) - targets[b]).norm(), 1e-3) << "bin " << b + 1;
  }
  // The default targets: outer bins most aligned with x, the centre least.
  EXPECT_GT(targets[0](0, 0), targets[3](0, 0));
  EXPECT_EQ(targets[0](0, 0), targets[6](0, 0));
}

TEST(Filament, SameSeedSameSceneOtherSeedOtherScene) {
  const Scene a = build_filament(filament(0.1, 0.2, 30e-6, 7));
  const Scene b = build_filament(filament(0.1, 0.2, 30e-6, 7));
  const Scene d = build_filament(filament(0.1, 0.2, 30e-6, 8));
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.bodies.size(), b.bodies.size());
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.z, b.z);
  for (std::size_t k = 0; k < a.bodies.size(); ++k) {
    EXPECT_EQ(a.bodies[k].x, b.bodies[k].x);
    EXPECT_EQ(a.bodies[k].q[1], b.bodies[k].q[1]);
  }
  EXPECT_NE(a.bodies[0].x, d.bodies[0].x);
}

TEST(Filament, ImpossibleRequestsFailEarlyWithAReason) {
  Config small = filament(0.1, 0.1);
  small.box.lx = 4e-6;   // narrower than a 6 um platelet
  try {
    build_filament(small);
    ADD_FAILURE() << "built a platelet wider than the box";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("more than the box"), std::string::npos) << e.what();
  }
  Config dense = filament(0.5, 0.3);
  EXPECT_THROW(validate(dense), ConfigError);   // beyond what the shapes can pack
  // Platelets that cannot pack with their orientations held (0.6 of aspect-ratio-12 discs,
  // 7 bins in a 30 um RVE): densification gives up with a message, not a silent shortfall.
  Config jam = filament(0.6, 0.0);
  jam.filament.densify_iterations = 3000;
  jam.filament.max_attempts = 2000;
  try {
    build_filament(jam);
    ADD_FAILURE() << "phi_Pl = 0.6 should not pack";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("densification stalled"), std::string::npos) << e.what();
  }
}

TEST(Filament, BuildSceneWritesAReportAndFilesThatRunAgain) {
  namespace fs = std::filesystem;
  const fs::path d = drydem::test::scratch_dir("start-config", "build-scene");
  std::ofstream(d / "c.toml") << "[scene]\nkind = \"filament\"\n[filament]\nlz = 15e-6\nphi_platelets = 0.1\n"
                                 "phi_spheres = 0.2\n[run]\nmax_steps = 3\nmax_time = 1\nprogress = false\n";
  auto sh = [](const std::string& cmd) {
    const int st = std::system((cmd + " > /dev/null 2>&1").c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  const std::string bin = drydem::test::binary_path();
  ASSERT_EQ(sh(bin + " build-scene " + (d / "c.toml").string() + " --out " + (d / "scene").string()), 0);
  for (const char* f : {"scene.h5", "scene.xdmf", "spheres.csv", "bodies.csv", "report.json", "config.toml"})
    EXPECT_TRUE(fs::exists(d / "scene" / f)) << f;
  const auto j = nlohmann::json::parse(std::ifstream(d / "scene" / "report.json"));
  EXPECT_NEAR(j["phi_platelets"]["achieved"].get<double>(), 0.1, 0.01);
  EXPECT_NEAR(j["phi_spheres"]["achieved"].get<double>(), 0.2, 0.01);
  EXPECT_EQ(j["worst_overlap_ratio"].get<double>(), 0.0);
  EXPECT_EQ(j["bins"].size(), 7u);
  // The written scene runs as a file scene with the same particles.
  ASSERT_EQ(sh(bin + " run " + (d / "c.toml").string() + " --scene.kind file --scene.file " +
               (d / "scene" / "spheres.csv").string() + " --scene.bodies_file " + (d / "scene" / "bodies.csv").string() +
               " --out " + (d / "run").string()),
            0);
  const auto r = nlohmann::json::parse(std::ifstream(d / "run" / "summary.json"));
  EXPECT_EQ(r["particles"].get<long long>(), j["dem_particles"].get<long long>());
  EXPECT_EQ(r["bodies"].get<int>(), j["platelets"].get<int>());
  // And `drydem run` builds a filament scene itself.
  ASSERT_EQ(sh(bin + " run " + (d / "c.toml").string() + " --out " + (d / "run2").string()), 0);
  const auto r2 = nlohmann::json::parse(std::ifstream(d / "run2" / "summary.json"));
  EXPECT_EQ(r2["particles"].get<long long>(), j["dem_particles"].get<long long>());
}

TEST(Filament, SpinAboutPDrawnUniformFlatOrInTheXzPlane) {
  // p is an in-plane axis of the disc, so <p p> leaves the turn about p free. "flat" turns the
  // normal n (body z) as close to lab z as p allows: n . e_z = sqrt(1 - p_z^2), the largest
  // value any n perpendicular to p can have; "xz" does the same toward y; "uniform" leaves n
  // uniform about p, so <|n . e_z|> is 2/pi times that bound (the mean of |cos| over a turn).
  std::mt19937_64 rng(11);
  const OrientationFit fit = fit_orientations(Eigen::Matrix3d::Identity() / 3, 400, rng);
  double uniform_ratio = 0, count = 0;
  for (const Eigen::Vector3d& p : fit.p) {
    for (const char* mode : {"flat", "xz"}) {
      const Eigen::Quaterniond q = orientation_quaternion(p, rng, mode);
      const Eigen::Vector3d n = q * Eigen::Vector3d::UnitZ();
      const int a = std::string(mode) == "flat" ? 2 : 1;
      EXPECT_LT((orientation_vector(q.w(), q.x(), q.y(), q.z()) - p).norm(), 1e-12) << mode;
      EXPECT_NEAR(n[a], std::sqrt(1 - p[a] * p[a]), 1e-9) << mode << " p = " << p.transpose();
    }
    const Eigen::Quaterniond q = orientation_quaternion(p, rng, "uniform");
    const double bound = std::sqrt(1 - p.z() * p.z());
    if (bound > 0.1) {
      uniform_ratio += std::abs((q * Eigen::Vector3d::UnitZ()).z()) / bound;
      count += 1;
    }
  }
  // 400 draws: the mean of |cos| has a standard error of 0.31 / sqrt(400) = 0.015.
  EXPECT_NEAR(uniform_ratio / count, 2 / M_PI, 0.05);
  // A filament built with "flat" keeps p's tensor and has every normal at the bound.
  Config c = filament(0.1, 0.0, 30e-6);
  c.platelet.spin = "flat";
  const Scene s = build_filament(c);
  ASSERT_GT(s.bodies.size(), 20u);
  for (const auto& b : s.bodies) {
    const Eigen::Quaterniond q(b.q[0], b.q[1], b.q[2], b.q[3]);
    const Eigen::Vector3d p = orientation_vector(b.q[0], b.q[1], b.q[2], b.q[3]);
    EXPECT_NEAR((q * Eigen::Vector3d::UnitZ()).z(), std::sqrt(1 - p.z() * p.z()), 1e-9);
  }
}

TEST(Filament, PlateletsTooTallForTheirBinsNameTheSmallestHeightThatBuilds) {
  // r_e = 12 (6 um discs) in the paper's 18 x 25 um cross-section, 10 um high, 7 bins: a bin
  // is 1.4 um, and the outer bins' tilted platelets do not fit between the plate and their
  // bin. The error names the first of 1.25^k x 10 um that builds (20 um builds: measured).
  Config c = filament(0.2, 0.3, 10e-6);
  c.filament.max_attempts = 5000;
  std::string msg;
  try {
    build_filament(c);
  } catch (const ConfigError& e) {
    msg = e.what();
  }
  ASSERT_NE(msg.find("does not fit"), std::string::npos) << msg;
  const auto at = msg.find("smallest height that builds with these settings is filament.lz = ");
  ASSERT_NE(at, std::string::npos) << msg;
  const double lz = std::stod(msg.substr(at + 65));
  EXPECT_GT(lz, 10e-6);
  EXPECT_LE(lz, 20e-6 * 1.0001);
  Config ok = c;
  ok.filament.lz = lz;
  EXPECT_NO_THROW(build_filament(ok));
  Config below = c;
  below.filament.lz = lz / 1.25;
  if (below.filament.lz > 10e-6 * 1.0001) EXPECT_THROW(build_filament(below), ConfigError);
}
