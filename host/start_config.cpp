#include "start_config.hpp"
#include "drydem/constants.hpp"
#include "densify.hpp"
#include "diagnostics.hpp"
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <unordered_map>

namespace drydem {

namespace {

std::string fmt_matrix(const Eigen::Matrix3d& A) {
  char b[256];
  std::snprintf(b, sizeof b, "[[%.4g, %.4g, %.4g], [%.4g, %.4g, %.4g], [%.4g, %.4g, %.4g]]", A(0, 0), A(0, 1),
                A(0, 2), A(1, 0), A(1, 1), A(1, 2), A(2, 0), A(2, 1), A(2, 2));
  return b;
}

double min_image(double d, double L) { return d - L * std::round(d / L); }

// Uniform grid of DEM particle centres, periodic in x and y, for overlap queries.
class Occupancy {
 public:
  Occupancy(double lx, double ly, double lz, double cell) : lx_(lx), ly_(ly) {
    nx_ = std::max(1, int(lx / cell));
    ny_ = std::max(1, int(ly / cell));
    nz_ = std::max(1, int(lz / cell) + 1);
    cx_ = lx / nx_;
    cy_ = ly / ny_;
    cz_ = cell;
    cells_.resize(std::size_t(nx_) * ny_ * nz_);
  }
  void add(const Eigen::Vector3d& r, double R) {
    pts_.push_back(r);
    rad_.push_back(R);
    cells_[key(r)].push_back(int(pts_.size()) - 1);
  }
  // Largest overlap (2 R_sum - distance, > 0) of a sphere at r with radius R, 0 if none;
  // stops early once it exceeds `stop`.
  double overlap(const Eigen::Vector3d& r, double R, double stop = 1e300) const {
    int ix, iy, iz;
    coords(r, ix, iy, iz);
    double worst = 0;
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = iz + dz;
      if (z < 0 || z >= nz_) continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = ((ix + dx) % nx_ + nx_) % nx_, y = ((iy + dy) % ny_ + ny_) % ny_;
          for (int j : cells_[(std::size_t(z) * ny_ + y) * nx_ + x]) {
            const Eigen::Vector3d d(min_image(r.x() - pts_[j].x(), lx_), min_image(r.y() - pts_[j].y(), ly_),
                                    r.z() - pts_[j].z());
            const double h = R + rad_[j] - d.norm();
            if (h > worst) {
              worst = h;
              if (worst > stop) return worst;
            }
          }
        }
    }
    return worst;
  }
  std::size_t size() const { return pts_.size(); }

 private:
  void coords(const Eigen::Vector3d& r, int& ix, int& iy, int& iz) const {
    const double x = r.x() - lx_ * std::floor(r.x() / lx_), y = r.y() - ly_ * std::floor(r.y() / ly_);
    ix = std::min(nx_ - 1, int(x / cx_));
    iy = std::min(ny_ - 1, int(y / cy_));
    iz = std::clamp(int(r.z() / cz_), 0, nz_ - 1);
  }
  std::size_t key(const Eigen::Vector3d& r) const {
    int ix, iy, iz;
    coords(r, ix, iy, iz);
    return (std::size_t(iz) * ny_ + iy) * nx_ + ix;
  }
  double lx_, ly_, cx_ = 0, cy_ = 0, cz_ = 0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::vector<int>> cells_;
  std::vector<Eigen::Vector3d> pts_;
  std::vector<double> rad_;
};

}  // namespace

void check_orientation_tensor(const Eigen::Matrix3d& A, const std::string& what) {
  const double asym = (A - A.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-9) throw ConfigError(what + ": not symmetric " + fmt_matrix(A));
  if (std::abs(A.trace() - 1) > 1e-9) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", A.trace());
    throw ConfigError(what + ": the trace is " + b + ", an orientation tensor has trace 1 " + fmt_matrix(A));
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  if (es.eigenvalues().minCoeff() < -1e-9) {
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", es.eigenvalues().minCoeff());
    throw ConfigError(what + ": not positive semi-definite (eigenvalue " + b + ") " + fmt_matrix(A));
  }
}

OrientationFit fit_orientations(const Eigen::Matrix3d& target, int n, std::mt19937_64& rng, double tolerance,
                                long long max_iterations) {
  OrientationFit f;
  if (n <= 0) return f;
  PolarNormal g;   // std::normal_distribution's values, faster
  std::uniform_int_distribution<int> pick(0, n - 1);
  f.p.resize(n);
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  for (auto& p : f.p) {
    p = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    A += p * p.transpose() / n;
  }
  double err = (A - target).norm(), sigma = 0.5;
  long long it = 0, accepted = 0, window = 0;
  for (; it < max_iterations && err > tolerance; ++it) {
    const int k = pick(rng);
    const Eigen::Vector3d q = (f.p[k] + sigma * Eigen::Vector3d(g(rng), g(rng), g(rng))).normalized();
    const Eigen::Matrix3d B = A + (q * q.transpose() - f.p[k] * f.p[k].transpose()) / n;
    const double e = (B - target).norm();
    ++window;
    if (e <= err) {
      f.p[k] = q;
      A = B;
      err = e;
      ++accepted;
    }
    if (window == 50) {   // 1/5 success rule on the mutation width
      sigma *= accepted * 5 > window ? 1.5 : 0.7;
      sigma = std::clamp(sigma, 1e-7, 1.0);
      window = accepted = 0;
      // Refresh the running tensor now and then against rounding drift.
      A.setZero();
      for (const auto& p : f.p) A += p * p.transpose() / n;
      err = (A - target).norm();
    }
  }
  f.achieved = A;
  f.error = err;
  f.iterations = it;
  return f;
}

Eigen::Quaterniond orientation_quaternion(const Eigen::Vector3d& p, std::mt19937_64& rng, const std::string& spin) {
  const Eigen::Vector3d pn = p.normalized();
  const Eigen::Quaterniond align = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), pn);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  double angle = u(rng);   // drawn in every mode, so the random stream is the same for all of them
  if (spin != "uniform") {
    // The normal (body z) as close to the lab axis a as p allows: a's part perpendicular to p.
    // The turn about p that takes align's normal there; p parallel to a leaves the draw uniform.
    const Eigen::Vector3d a = spin == "flat" ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d want = a - a.dot(pn) * pn;
    if (want.norm() > 1e-9) {
      const Eigen::Vector3d m0 = align * Eigen::Vector3d::UnitZ(), w = want.normalized();
      angle = std::atan2(pn.dot(m0.cross(w)), m0.dot(w));
    }
  }
  // Spin about p (body x) first, then align: p stays R(q) e_x.
  return (align * Eigen::Quaterniond(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()))).normalized();
}

std::vector<Eigen::Matrix3d> bin_targets(const Config& c) {
  const int nb = c.filament.bins;
  auto entry = [&](const std::vector<double>& v, const char* key, int b, double fallback) {
    if (v.empty()) return fallback;
    if (int(v.size()) == 1) return v[0];
    if (int(v.size()) != nb)
      throw ConfigError(std::string("filament.") + key + ": give 1 or filament.bins = " + std::to_string(nb) +
                        " values, got " + std::to_string(v.size()));
    return v[b];
  };
  std::vector<Eigen::Matrix3d> out;
  for (int b = 0; b < nb; ++b) {
    // Default: outer bins most aligned with x, the centre least, platelets in the x-z plane.
    const double t = nb > 1 ? std::abs(2.0 * b / (nb - 1) - 1) : 0;   // 1 at the outer bins, 0 at the centre
    const double axx = entry(c.filament.a_xx, "a_xx", b, 0.6 + 0.25 * t);
    const double ayy = entry(c.filament.a_yy, "a_yy", b, 0.05);
    const double azz = entry(c.filament.a_zz, "a_zz", b, 1 - axx - ayy);
    Eigen::Matrix3d A;
    A << axx, entry(c.filament.a_xy, "a_xy", b, 0), entry(c.filament.a_xz, "a_xz", b, 0), entry(c.filament.a_xy, "a_xy", b, 0), ayy,
        entry(c.filament.a_yz, "a_yz", b, 0), entry(c.filament.a_xz, "a_xz", b, 0), entry(c.filament.a_yz, "a_yz", b, 0), azz;
    check_orientation_tensor(A, "filament.a_* of bin " + std::to_string(b + 1));
    out.push_back(A);
  }
  return out;
}

namespace {

// Placements at a scale s: every length of the objects times s, the counts of the
// full-size target. The plate and the top are checked at full size, so growing back to
// s = 1 never pushes an object through them.
struct Placement {
  std::vector<BodyInit> bodies;
  std::vector<int> bin;                 // of each platelet
  std::vector<Eigen::Vector3d> spheres;
  std::string error;                    // empty: placed
};

// The platelets' particles (at scale s) in an occupancy grid.
Occupancy occupancy(const Config& c, const Shape& sh, const std::vector<BodyInit>& bodies, double s) {
  Occupancy occ(c.box.lx, c.box.ly, c.filament.lz, 2 * std::max(c.platelet.radius, c.filament.sphere_radius));
  for (const auto& b : bodies) {
    const Eigen::Matrix3d Rm = Eigen::Quaterniond(b.q[0], b.q[1], b.q[2], b.q[3]).toRotationMatrix();
    for (std::size_t i = 0; i < sh.size(); ++i)
      occ.add(Eigen::Vector3d(b.x, b.y, b.z) + s * (Rm * Eigen::Vector3d(sh.ox[i], sh.oy[i], sh.oz[i])),
              s * sh.radius[i]);
  }
  return occ;
}

void place_platelets(const Config& c, const Shape& sh, double s, const std::vector<int>& order,
                     const std::vector<OrientationFit>& fits, std::mt19937_64& rng, Placement& out) {
  const double lx = c.box.lx, ly = c.box.ly, lz = c.filament.lz, hb = lz / c.filament.bins;
  std::uniform_real_distribution<double> u(0, 1);
  Occupancy occ(lx, ly, lz, 2 * std::max(c.platelet.radius, c.filament.sphere_radius));
  for (int b : order) {
    const OrientationFit& fit = fits[b];
    for (std::size_t k = 0; k < fit.p.size(); ++k) {
      std::vector<Eigen::Vector3d> cons(sh.size());
      bool ok = false;
      for (int attempt = 0; attempt < c.filament.max_attempts && !ok; ++attempt) {
        // platelet.spin = "uniform": a new spin about p at every try; it leaves <p p> alone and
        // lets a platelet turn flat where the plate or the top is near.
        const Eigen::Quaterniond q = orientation_quaternion(fit.p[k], rng, c.platelet.spin);
        const Eigen::Matrix3d Rm = q.toRotationMatrix();
        const Eigen::Vector3d com(lx * u(rng), ly * u(rng), hb * (b + u(rng)));
        ok = true;
        for (std::size_t i = 0; i < sh.size() && ok; ++i) {
          const Eigen::Vector3d d = Rm * Eigen::Vector3d(sh.ox[i], sh.oy[i], sh.oz[i]);
          cons[i] = com + s * d;
          if (com.z() + d.z() < sh.radius[i] || com.z() + d.z() > lz - sh.radius[i]) ok = false;
          else if (occ.overlap(cons[i], s * sh.radius[i], 0) > 0) ok = false;
        }
        if (ok) {
          BodyInit bi;
          bi.x = com.x(); bi.y = com.y(); bi.z = com.z();
          bi.q[0] = q.w(); bi.q[1] = q.x(); bi.q[2] = q.y(); bi.q[3] = q.z();
          out.bodies.push_back(bi);
          out.bin.push_back(b);
          for (std::size_t i = 0; i < sh.size(); ++i) occ.add(cons[i], s * sh.radius[i]);
        }
      }
      if (!ok) {
        char m[320];
        std::snprintf(m, sizeof m,
                      "filament.phi_platelets: platelet %zu of bin %d does not fit without overlap after %d random "
                      "tries at %.0f %% of full size (%zu platelets placed)",
                      k + 1, b + 1, c.filament.max_attempts, 100 * s, out.bodies.size());
        out.error = m;
        return;
      }
    }
  }
}

// Spheres of radius s Rs on the sites of an FCC lattice (nearest distance 2 s Rs (1 + 1e-3),
// periodic in x and y) clear of the platelets (at their scale s_pl), a random choice of
// as many as phi_Sp asks.
void place_spheres(const Config& c, const Shape& sh, double s_pl, double s, long long want, std::mt19937_64& rng,
                   Placement& out) {
  const double lx = c.box.lx, ly = c.box.ly, lz = c.filament.lz, Rs = c.filament.sphere_radius;
  const Occupancy occ = occupancy(c, sh, out.bodies, s_pl);
  const double d = 2 * s * Rs * 1.001, a = d * std::sqrt(2.0);
  const int nx = std::max(1, int(lx / a)), ny = std::max(1, int(ly / a));
  const double ax = lx / nx, ay = ly / ny;
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  out.spheres.clear();
  for (int k = 0; Rs + k * a <= lz - Rs; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        for (const auto& bs : basis) {
          const Eigen::Vector3d pnt((i + bs[0] + 0.25) * ax, (j + bs[1] + 0.25) * ay, Rs + (k + bs[2]) * a);
          if (pnt.z() > lz - Rs) continue;
          if (occ.overlap(pnt, s * Rs * 1.0005, 0) > 0) continue;
          out.spheres.push_back(pnt);
        }
  if (want > static_cast<long long>(out.spheres.size())) {
    char m[320];
    std::snprintf(m, sizeof m,
                  "filament.phi_spheres: %lld spheres asked, but only %zu lattice sites are clear of the platelets at "
                  "%.0f %% of full size",
                  want, out.spheres.size(), 100 * s);
    out.error = m;
    return;
  }
  std::shuffle(out.spheres.begin(), out.spheres.end(), rng);
  out.spheres.resize(static_cast<std::size_t>(want));
}

// The platelets do not fit at any reduced size: build_filament looks for a height that works.
struct PlateletsDoNotFit : ConfigError {
  using ConfigError::ConfigError;
};

Scene build_filament_once(const Config& c, FilamentReport* rep);

}  // namespace

Scene build_filament(const Config& c, FilamentReport* rep) {
  try {
    return build_filament_once(c, rep);
  } catch (const PlateletsDoNotFit& e) {
    // Thin bins leave a tilted platelet no room between the plate or the top and its bin:
    // try taller RVEs (the same seed, bins and composition) and name the first that builds.
    Config t = c;
    t.run.progress = false;
    std::string tried;
    char h[32] = "";
    for (int k = 1; k <= 6; ++k) {
      t.filament.lz = c.filament.lz * std::pow(1.25, k);
      std::snprintf(h, sizeof h, "%.3g", t.filament.lz);
      tried += (k > 1 ? ", " : "") + std::string(h);
      try {
        build_filament_once(t, nullptr);
      } catch (const PlateletsDoNotFit&) {
        continue;
      } catch (const ConfigError&) {
        break;   // the platelets fit there, something else does not
      }
      char m[200];
      std::snprintf(m, sizeof m,
                    "; the smallest height that builds with these settings is filament.lz = %s m (tried %s m), or "
                    "use fewer filament.bins (taller bins)",
                    h, tried.c_str());
      throw ConfigError(e.what() + std::string(m));
    }
    throw ConfigError(e.what() + std::string("; no filament.lz up to ") + h +
                      " m builds either: the composition does not pack at this cross-section");
  }
}

namespace {

Scene build_filament_once(const Config& c, FilamentReport* rep) {
  const auto t0 = std::chrono::steady_clock::now();
  const double lx = c.box.lx, ly = c.box.ly, lz = c.filament.lz, R = c.platelet.radius, Rs = c.filament.sphere_radius;
  const std::vector<Eigen::Matrix3d> targets = bin_targets(c);
  Scene s;
  const Shape sh = c.platelet.shape_file.empty() ? make_platelet(c.platelet.aspect_ratio, c.platelet.layers, R, c.material.density)
                                        : read_shape_csv(c.platelet.shape_file, c.material.density);
  const double vpl = sh.mass / c.material.density;   // the solid disc's volume (or the spheres' for a CSV shape)
  double reach = 0;
  for (std::size_t k = 0; k < sh.size(); ++k)
    reach = std::max(reach, std::sqrt(sh.ox[k] * sh.ox[k] + sh.oy[k] * sh.oy[k] + sh.oz[k] * sh.oz[k]) + sh.radius[k]);
  if (c.filament.phi_platelets > 0 && (2 * reach > std::min(lx, ly) || 2 * reach > lz)) {
    char m[256];
    std::snprintf(m, sizeof m, "filament: a platelet spans %.4g m, more than the box (%.4g x %.4g x %.4g m)", 2 * reach,
                  lx, ly, lz);
    throw ConfigError(m);
  }
  const double V = lx * ly * lz, hb = lz / c.filament.bins, vsp = sphere_volume(Rs);
  std::mt19937_64 rng(c.filament.seed);
  FilamentReport r;
  r.lx = lx; r.ly = ly; r.lz = lz;
  r.phi_platelets_target = c.filament.phi_platelets;
  r.phi_spheres_target = c.filament.phi_spheres;
  r.platelet_volume = vpl;
  if (c.filament.phi_platelets > 0) s.shapes.push_back(sh);
  const long long total_pl = std::llround(c.filament.phi_platelets * V / vpl);
  const long long want_sp = std::llround(c.filament.phi_spheres * V / vsp);
  // The orientations of each bin, fitted once; outer bins are placed first, since the plate
  // and the top leave them the least room.
  std::vector<int> order;
  for (int lo = 0, hi = c.filament.bins - 1; lo <= hi; ++lo, --hi) {
    order.push_back(lo);
    if (hi != lo) order.push_back(hi);
  }
  r.bins.resize(c.filament.bins);
  std::vector<OrientationFit> fits(c.filament.bins);
  for (int b : order) {
    BinReport& br = r.bins[b];
    br.target = targets[b];
    br.platelets = int(total_pl * (b + 1) / c.filament.bins - total_pl * b / c.filament.bins);
    fits[b] = fit_orientations(targets[b], br.platelets, rng);
    // Any valid target is reachable with three or more platelets: not reaching 1e-3 is a failure.
    if (br.platelets >= 3 && fits[b].error > 1e-3) {
      char m[200];
      std::snprintf(m, sizeof m, "filament: the orientation fit of bin %d stopped at a Frobenius error of %.3g (> 1e-3)",
                    b + 1, fits[b].error);
      throw ConfigError(m);
    }
    br.fit_error = fits[b].error;
    br.achieved = fits[b].achieved;
  }
  // Full size first. Where random insertion jams, place at a reduced size and grow back
  // (densify.hpp): the platelets first, alone; then the spheres around the full-size
  // platelets. Each try continues the same random stream: the same seed, the same scene.
  auto densify_phase = [&](Placement& pl, double scale, bool platelets_full) {
    DensifyObjects o;
    o.lx = lx;
    o.ly = ly;
    o.lz = lz;
    o.shape = &sh;
    o.platelets_full_size = platelets_full;
    for (std::size_t k = 0; k < pl.bodies.size(); ++k) {
      const BodyInit& b = pl.bodies[k];
      o.com.emplace_back(b.x, b.y, b.z);
      o.rot.push_back(Eigen::Quaterniond(b.q[0], b.q[1], b.q[2], b.q[3]).toRotationMatrix());
      // The centre stays in its bin: each bin keeps its platelets, so its tensor. (The plate
      // and the top meet the particles as contacts.)
      o.zlo.push_back(hb * pl.bin[k]);
      o.zhi.push_back(hb * (pl.bin[k] + 1) * (1 - 1e-12));
    }
    o.sphere = pl.spheres;
    o.sphere_radius = Rs;
    o.sphere_zlo = Rs;
    o.sphere_zhi = lz - Rs;
    const DensifyReport d = densify(o, scale, c.filament.max_overlap,
                                    c.filament.densify_iterations - r.densify.iterations, c.run.progress);
    for (std::size_t k = 0; k < pl.bodies.size(); ++k) {
      BodyInit& b = pl.bodies[k];
      b.x = o.com[k].x();
      b.y = o.com[k].y();
      b.z = o.com[k].z();
      const Eigen::Quaterniond q(o.rot[k]);
      b.q[0] = q.w(); b.q[1] = q.x(); b.q[2] = q.y(); b.q[3] = q.z();
    }
    pl.spheres = o.sphere;
    r.densified = true;
    r.densify.start_scale = std::min(r.densify.start_scale, d.start_scale);
    r.densify.stages += d.stages;
    r.densify.iterations += d.iterations;
    r.densify.backoffs += d.backoffs;
    r.densify.max_overlap = d.max_overlap;
    r.densify.seconds += d.seconds;
  };
  auto give_up = [&](const Placement& pl, bool platelets) {
    char m[600];
    std::snprintf(m, sizeof m, "%s; phi_Pl = %.3g with phi_Sp = %.3g does not pack even from there", pl.error.c_str(),
                  c.filament.phi_platelets, c.filament.phi_spheres);
    if (platelets) throw PlateletsDoNotFit(m);
    throw ConfigError(m);
  };
  auto say = [&](const Placement& pl, double next) {
    if (c.run.progress)
      std::fprintf(stderr, "drydem: random insertion jams (%s); placing at %.0f %% of full size to grow back\n",
                   pl.error.c_str(), 100 * next);
  };
  Placement pl;
  double s_pl = 1;
  for (int attempt = 0;; ++attempt) {
    pl = Placement();
    place_platelets(c, sh, s_pl, order, fits, rng, pl);
    if (pl.error.empty()) break;
    if (attempt == 7) give_up(pl, true);
    s_pl *= 0.9;
    say(pl, s_pl);
  }
  if (s_pl < 1) densify_phase(pl, s_pl, false);
  double s_sp = 1;
  for (int attempt = 0;; ++attempt) {
    place_spheres(c, sh, 1.0, s_sp, want_sp, rng, pl);
    if (pl.error.empty()) break;
    if (attempt == 7) give_up(pl, false);
    s_sp *= 0.9;
    say(pl, s_sp);
    pl.error.clear();
  }
  if (s_sp < 1) densify_phase(pl, s_sp, true);
  s.bodies = pl.bodies;
  std::vector<std::vector<Eigen::Vector3d>> per_bin(c.filament.bins);
  for (const auto& b : s.bodies)
    per_bin[std::min(c.filament.bins - 1, int(b.z / hb))].push_back(orientation_vector(b.q[0], b.q[1], b.q[2], b.q[3]));
  for (int b = 0; b < c.filament.bins; ++b) {
    r.bins[b].placed_error = (orientation_tensor(per_bin[b]) - targets[b]).norm();
    r.bins[b].placed = int(per_bin[b].size());
  }
  std::sort(pl.spheres.begin(), pl.spheres.end(), [](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
    return p.z() < q.z() || (p.z() == q.z() && (p.y() < q.y() || (p.y() == q.y() && p.x() < q.x())));
  });
  for (const auto& p : pl.spheres) {
    const double v[10] = {p.x(), p.y(), p.z(), 0, 0, 0, 0, 0, 0, Rs};
    s.push(static_cast<std::int64_t>(s.size()), -1, v);
  }
  r.platelets = int(s.bodies.size());
  r.spheres = static_cast<long long>(s.size());
  r.platelet_particles = static_cast<long long>(s.bodies.size() * sh.size());
  r.dem_particles = r.spheres + r.platelet_particles;
  r.phi_platelets = r.platelets * vpl / V;
  r.phi_spheres = r.spheres * vsp / V;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (rep) *rep = r;
  return s;
}

}  // namespace

}  // namespace drydem
