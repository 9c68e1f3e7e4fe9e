#include "densify.hpp"
#include <omp.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include "config.hpp"

namespace drydem {

namespace {

double wrap(double x, double L) { return x - L * std::floor(x / L); }
double min_image(double d, double L) { return d - L * std::round(d / L); }

// The DEM particles of all objects (platelet constituents, then spheres) at scale s, in a
// uniform cell grid periodic in x and y. Rebuilt at every sweep: the objects move.
class Grid {
 public:
  void build(const std::vector<Eigen::Vector3d>& p, double lx, double ly, double cell) {
    lx_ = lx;
    ly_ = ly;
    nx_ = std::max(1, int(lx / cell));
    ny_ = std::max(1, int(ly / cell));
    zmin_ = 1e300;
    double zmax = -1e300;
    for (const auto& r : p) {
      zmin_ = std::min(zmin_, r.z());
      zmax = std::max(zmax, r.z());
    }
    cz_ = cell;
    nz_ = p.empty() ? 1 : int((zmax - zmin_) / cell) + 1;
    const std::size_t nc = std::size_t(nx_) * ny_ * nz_;
    start_.assign(nc + 1, 0);
    key_.resize(p.size());
    for (std::size_t k = 0; k < p.size(); ++k) {
      key_[k] = key(p[k]);
      ++start_[key_[k] + 1];
    }
    for (std::size_t c = 0; c < nc; ++c) start_[c + 1] += start_[c];
    idx_.resize(p.size());
    std::vector<std::size_t> cur(start_.begin(), start_.end() - 1);
    for (std::size_t k = 0; k < p.size(); ++k) idx_[cur[key_[k]]++] = int(k);
  }
  // Calls f(j) for every particle j in the 27 cells around r (each cell once, also when a
  // periodic direction has fewer than 3 cells).
  template <class F>
  void around(const Eigen::Vector3d& r, F&& f) const {
    int ix, iy, iz;
    coords(r, ix, iy, iz);
    int xs[3], ys[3], nxs = 0, nys = 0;
    if (nx_ >= 3) { xs[0] = (ix + nx_ - 1) % nx_; xs[1] = ix; xs[2] = (ix + 1) % nx_; nxs = 3; }
    else for (int x = 0; x < nx_; ++x) xs[nxs++] = x;
    if (ny_ >= 3) { ys[0] = (iy + ny_ - 1) % ny_; ys[1] = iy; ys[2] = (iy + 1) % ny_; nys = 3; }
    else for (int y = 0; y < ny_; ++y) ys[nys++] = y;
    for (int z = std::max(0, iz - 1); z <= std::min(nz_ - 1, iz + 1); ++z)
      for (int a = 0; a < nys; ++a)
        for (int b = 0; b < nxs; ++b) {
          const std::size_t c = (std::size_t(z) * ny_ + ys[a]) * nx_ + xs[b];
          for (std::size_t m = start_[c]; m < start_[c + 1]; ++m) f(idx_[m]);
        }
  }

 private:
  void coords(const Eigen::Vector3d& r, int& ix, int& iy, int& iz) const {
    ix = std::min(nx_ - 1, int(wrap(r.x(), lx_) / (lx_ / nx_)));
    iy = std::min(ny_ - 1, int(wrap(r.y(), ly_) / (ly_ / ny_)));
    iz = std::clamp(int((r.z() - zmin_) / cz_), 0, nz_ - 1);
  }
  std::size_t key(const Eigen::Vector3d& r) const {
    int ix, iy, iz;
    coords(r, ix, iy, iz);
    return (std::size_t(iz) * ny_ + iy) * nx_ + ix;
  }
  double lx_ = 0, ly_ = 0, zmin_ = 0, cz_ = 0;
  int nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::size_t> start_, key_;
  std::vector<int> idx_;
};

// The relaxation of one scene, from s0 to full size. Per DEM particle: its object, its offset
// from the object's centre at full size (lab frame; off0_ at the start, off_ after the
// platelet's spin about its p), its full radius. Objects are the platelets (0 .. P-1), then
// the spheres (P .. P+S-1).
class Densifier {
 public:
  explicit Densifier(DensifyObjects& o);
  DensifyReport run(double s0, double tol, long long max_iterations, bool log);

 private:
  double scale_of(int ob, double s) const { return ob < P_ && o_.platelets_full_size ? 1.0 : s; }
  Eigen::Vector3d& centre(int ob) { return ob < P_ ? o_.com[ob] : o_.sphere[ob - P_]; }
  const Eigen::Vector3d& centre(int ob) const { return ob < P_ ? o_.com[ob] : o_.sphere[ob - P_]; }
  std::size_t first(int ob) const { return ob < P_ ? std::size_t(ob) * m_ : std::size_t(P_) * m_ + (ob - P_); }
  std::size_t count(int ob) const { return ob < P_ ? std::size_t(m_) : std::size_t(1); }
  void set_spin(int b);
  void build_list(double s);
  bool list_valid(double s) const;
  double push_of(int ob, double s);
  void step(double worst);
  double sweep(double s, bool apply);
  long long relax(double s, double tol, long long max_iterations, DensifyReport& rep);
  [[noreturn]] void stalled(const char* why, double s, const DensifyReport& rep) const;

  DensifyObjects& o_;
  int P_, S_, nobj_, m_;
  std::size_t nc_;
  std::vector<int> owner_;
  std::vector<Eigen::Vector3d> off0_, off_, pos_;
  std::vector<double> rad_;
  std::vector<Eigen::Vector3d> axis_;   // p = R e_x of each platelet, held
  std::vector<double> spin_, spin_at_build_, spin_vel_, spin_move_;
  std::vector<double> gyration2_;       // mean squared distance from the axis p, full size
  double rmax_ = 0, reach_all_ = 0, rmin_all_ = 1e300, max_turn_ = 0;
  Grid grid_;
  std::vector<Eigen::Vector3d> move_, vel_, at_build_;
  // Candidate pairs per object (its particle, the other particle) within the contact
  // distance plus a skin, kept while no object has moved or turned, and no growth has
  // widened a pair, by more than the skin allows.
  std::vector<std::size_t> list_start_;
  std::vector<std::pair<int, int>> list_;
  double s_build_ = -1, skin_ = 0;
  double last_worst_ = 1e300;
  double worst_ = 0;                    // the last sweep's largest overlap ratio
};

Densifier::Densifier(DensifyObjects& o)
    : o_(o),
      P_(int(o.com.size())),
      S_(int(o.sphere.size())),
      nobj_(P_ + S_),
      m_((P_ > 0 && o.shape) ? int(o.shape->size()) : 0),
      nc_(std::size_t(P_) * m_ + S_),
      owner_(nc_),
      off0_(nc_, Eigen::Vector3d::Zero()),
      pos_(nc_),
      rad_(nc_),
      axis_(P_),
      spin_(P_, 0.0),
      spin_at_build_(P_, 0.0),
      spin_vel_(P_, 0.0),
      spin_move_(P_, 0.0),
      gyration2_(P_, 0.0),
      move_(nobj_),
      vel_(nobj_, Eigen::Vector3d::Zero()),
      at_build_(nobj_),
      list_start_(nobj_ + 1, 0) {
  for (int b = 0; b < P_; ++b) {
    axis_[b] = o.rot[b].col(0);   // p = R e_x
    for (int k = 0; k < m_; ++k) {
      const std::size_t c = std::size_t(b) * m_ + k;
      owner_[c] = b;
      off0_[c] = o.rot[b] * Eigen::Vector3d(o.shape->ox[k], o.shape->oy[k], o.shape->oz[k]);
      rad_[c] = o.shape->radius[k];
    }
  }
  for (int i = 0; i < S_; ++i) {
    owner_[std::size_t(P_) * m_ + i] = P_ + i;
    rad_[std::size_t(P_) * m_ + i] = o.sphere_radius;
  }
  off_ = off0_;
  for (int b = 0; b < P_; ++b) {
    for (int k = 0; k < m_; ++k) {
      const Eigen::Vector3d& l = off0_[std::size_t(b) * m_ + k];
      gyration2_[b] += (l - axis_[b] * axis_[b].dot(l)).squaredNorm() / m_;
    }
  }
  for (std::size_t c = 0; c < nc_; ++c) {
    rmax_ = std::max(rmax_, rad_[c]);
    reach_all_ = std::max(reach_all_, off_[c].norm() + rad_[c]);
    rmin_all_ = std::min(rmin_all_, rad_[c]);
  }
  max_turn_ = 0.1 * rmin_all_ / reach_all_;
}

// Rodrigues: off0 turned by spin[b] about axis[b].
void Densifier::set_spin(int b) {
  const double cs = std::cos(spin_[b]), sn = std::sin(spin_[b]);
  const Eigen::Vector3d& a = axis_[b];
  for (std::size_t c = first(b); c < first(b) + m_; ++c)
    off_[c] = off0_[c] * cs + a.cross(off0_[c]) * sn + a * a.dot(off0_[c]) * (1 - cs);
}

void Densifier::build_list(double s) {
  skin_ = 0.3 * s * rmin_all_;
  for (std::size_t c = 0; c < nc_; ++c) {
    const Eigen::Vector3d r = centre(owner_[c]) + scale_of(owner_[c], s) * off_[c];
    pos_[c] = Eigen::Vector3d(wrap(r.x(), o_.lx), wrap(r.y(), o_.ly), r.z());
  }
  grid_.build(pos_, o_.lx, o_.ly, 2 * rmax_ + skin_);
  std::vector<std::vector<std::pair<int, int>>> per(nobj_);
#pragma omp parallel for schedule(dynamic, 64)
  for (int ob = 0; ob < nobj_; ++ob) {
    const std::size_t c0 = first(ob), c1 = c0 + count(ob);
    for (std::size_t c = c0; c < c1; ++c)
      grid_.around(pos_[c], [&](int j) {
        if (owner_[j] == ob) return;
        const Eigen::Vector3d d(min_image(pos_[c].x() - pos_[j].x(), o_.lx),
                                min_image(pos_[c].y() - pos_[j].y(), o_.ly), pos_[c].z() - pos_[j].z());
        if (d.norm() < scale_of(ob, s) * rad_[c] + scale_of(owner_[j], s) * rad_[j] + skin_)
          per[ob].emplace_back(int(c), j);
      });
  }
  list_.clear();
  for (int ob = 0; ob < nobj_; ++ob) {
    list_start_[ob] = list_.size();
    list_.insert(list_.end(), per[ob].begin(), per[ob].end());
  }
  list_start_[nobj_] = list_.size();
  for (int ob = 0; ob < nobj_; ++ob) at_build_[ob] = centre(ob);
  spin_at_build_ = spin_;
  s_build_ = s;
}

bool Densifier::list_valid(double s) const {
  if (s_build_ < 0) return false;
  double dmax = 0;
  for (int ob = 0; ob < nobj_; ++ob) {
    Eigen::Vector3d d = centre(ob) - at_build_[ob];
    d.x() = min_image(d.x(), o_.lx);
    d.y() = min_image(d.y(), o_.ly);
    dmax = std::max(dmax, d.norm() + (ob < P_ ? std::abs(spin_[ob] - spin_at_build_[ob]) * reach_all_ : 0.0));
  }
  // Two particles closing in, each pushed out by growth, each radius grown.
  return 2 * dmax + 2 * (s - s_build_) * (reach_all_ + rmax_) < skin_;
}

// Object ob's move at scale s, into move_[ob] (and spin_move_[ob] for a platelet): the mean
// of the half overlaps of its contacts (the plate and the top push by the whole overlap),
// and for a platelet the turn about its p by the matching share of their moment. Returns
// its largest overlap ratio.
double Densifier::push_of(int ob, double s) {
  double worst = 0;
  Eigen::Vector3d push = Eigen::Vector3d::Zero();
  double moment = 0, lever2 = 0;
  int contacts = 0;
  const Eigen::Vector3d& xo = centre(ob);
  const double so = scale_of(ob, s);
  auto add = [&](std::size_t c, const Eigen::Vector3d& f) {
    push += f;
    ++contacts;
    if (ob < P_) {
      const Eigen::Vector3d l = so * off_[c];
      moment += l.cross(f).dot(axis_[ob]);
      lever2 += (l - axis_[ob] * axis_[ob].dot(l)).squaredNorm();
    }
  };
  for (std::size_t k = list_start_[ob]; k < list_start_[ob + 1]; ++k) {
    const auto [c, j] = list_[k];
    const double sj = scale_of(owner_[j], s);
    const Eigen::Vector3d ri = xo + so * off_[c], rj = centre(owner_[j]) + sj * off_[j];
    const Eigen::Vector3d d(min_image(ri.x() - rj.x(), o_.lx), min_image(ri.y() - rj.y(), o_.ly), ri.z() - rj.z());
    const double dist = d.norm(), h = so * rad_[c] + sj * rad_[j] - dist;
    if (h <= 0) continue;
    worst = std::max(worst, h / std::min(so * rad_[c], sj * rad_[j]));
    add(c, 0.5 * h * (dist > 1e-300 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::UnitZ()));
  }
  if (ob < P_)   // the plate and the top, for a platelet that can turn into them
    for (std::size_t c = first(ob); c < first(ob) + m_; ++c) {
      const double z = xo.z() + so * off_[c].z(), r = so * rad_[c];
      if (z < r) {
        worst = std::max(worst, (r - z) / r);
        add(c, Eigen::Vector3d(0, 0, r - z));
      } else if (z > o_.lz - r) {
        worst = std::max(worst, (z - o_.lz + r) / r);
        add(c, Eigen::Vector3d(0, 0, o_.lz - r - z));
      }
    }
  move_[ob] = contacts > 0 ? Eigen::Vector3d(push / contacts) : Eigen::Vector3d::Zero();
  // The turn: half the moment over the contacts' levers, with each lever at least the
  // platelet's own radius of gyration about p (a contact near the axis would turn it far),
  // and at most a tenth of the smallest radius at the rim.
  if (ob < P_) {
    const double l2 = std::max(lever2, contacts * so * so * gyration2_[ob]);
    spin_move_[ob] = l2 > 0 ? std::clamp(0.5 * moment / l2, -max_turn_, max_turn_) : 0.0;
  }
  return worst;
}

// Every object by its move plus a share of its previous move (a heavy-ball step, reset when
// the largest overlap grows); then each centre clamped to its range.
void Densifier::step(double worst) {
  const bool restart = worst > last_worst_;
  last_worst_ = worst;
  const double beta = restart ? 0.0 : 0.7;
  for (int ob = 0; ob < nobj_; ++ob) {
    Eigen::Vector3d& x = centre(ob);
    vel_[ob] = beta * vel_[ob] + move_[ob];
    const double zwant = x.z() + vel_[ob].z();
    x += vel_[ob];
    x.x() = wrap(x.x(), o_.lx);
    x.y() = wrap(x.y(), o_.ly);
    x.z() = ob < P_ ? std::clamp(x.z(), o_.zlo[ob], o_.zhi[ob]) : std::clamp(x.z(), o_.sphere_zlo, o_.sphere_zhi);
    if (x.z() != zwant) vel_[ob].z() = 0;   // stopped by its clamp
    if (ob < P_) {
      spin_vel_[ob] = beta * spin_vel_[ob] + spin_move_[ob];
      if (spin_vel_[ob] != 0) {
        spin_[ob] += spin_vel_[ob];
        set_spin(ob);
      }
    }
  }
}

// One sweep at scale s: the largest overlap ratio, and when `apply` every object moved.
double Densifier::sweep(double s, bool apply) {
  if (!list_valid(s)) build_list(s);
  double worst = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(max : worst)
  for (int ob = 0; ob < nobj_; ++ob) worst = std::max(worst, push_of(ob, s));
  if (apply) step(worst);
  return worst;
}

[[noreturn]] void Densifier::stalled(const char* why, double s, const DensifyReport& rep) const {
  char msg[400];
  std::snprintf(msg, sizeof msg,
                "filament: densification stalled at %.1f %% of full size (%s; overlaps up to %.3g radii after %lld "
                "sweeps): these filling fractions do not pack with these shapes and orientations; lower "
                "phi_platelets or phi_spheres, or raise filament.densify_iterations",
                100 * s, why, worst_, rep.iterations);
  throw ConfigError(msg);
}

// Sweeps at scale s until the largest overlap is below tol; returns the sweeps it took, or
// -1 when 200 sweeps have not lowered it by 1 % (the pushes balance: a local jam).
long long Densifier::relax(double s, double tol, long long max_iterations, DensifyReport& rep) {
  long long sweeps = 0, best_at = 0;
  double best = 1e300;
  while ((worst_ = sweep(s, true)) >= tol) {
    ++sweeps;
    if (++rep.iterations >= max_iterations) stalled("filament.densify_iterations reached", s, rep);
    if (worst_ < 0.99 * best) {
      best = worst_;
      best_at = sweeps;
    } else if (sweeps - best_at > 200) {
      return -1;
    }
  }
  return sweeps;
}

DensifyReport Densifier::run(double s0, double tol, long long max_iterations, bool log) {
  DensifyReport rep;
  rep.start_scale = s0;
  // A growth step moves an object's outermost particle by growth x its reach; keeping that
  // below a tenth of the smallest radius keeps new overlaps shallow, so no two platelets
  // grow through each other (their pushes would cancel).
  const double gmax = std::min(0.05, 0.1 * rmin_all_ / (o_.platelets_full_size ? o_.sphere_radius : reach_all_));
  double s = std::min(1.0, s0), growth = gmax;
  for (;;) {
    const long long sweeps = relax(s, tol, max_iterations, rep);
    if (sweeps < 0) {
      // Step back (every object shrinks about its centre, which relieves every overlap)
      // and grow again in smaller steps.
      growth *= 0.5;
      if (growth < 1e-4) stalled("no smaller growth step relaxes it", s, rep);
      s = std::max(0.5 * s0, s / (1 + 4 * growth));
      ++rep.backoffs;
      continue;
    }
    ++rep.stages;
    if (log && (rep.stages % 10 == 0 || s >= 1))
      std::fprintf(stderr, "drydem: densify: %5.1f %% of full size, %lld sweeps, overlap %.3g R\n", 100 * s,
                   rep.iterations, worst_);
    if (s >= 1) break;
    // Grow faster while the packing relaxes at once, slower where it resists.
    growth = sweeps > 100 ? 0.5 * growth : sweeps < 10 ? std::min(gmax, 1.5 * growth) : growth;
    s = std::min(1.0, s * (1 + growth));
  }
  rep.max_overlap = sweep(1.0, false);
  // The spins found, into the orientations: R <- R(p, spin) R keeps p = R e_x.
  for (int b = 0; b < P_; ++b) o_.rot[b] = Eigen::AngleAxisd(spin_[b], axis_[b]).toRotationMatrix() * o_.rot[b];
  return rep;
}

}  // namespace

DensifyReport densify(DensifyObjects& o, double s0, double tol, long long max_iterations, bool log) {
  const auto t0 = std::chrono::steady_clock::now();
  DensifyReport rep = Densifier(o).run(s0, tol, max_iterations, log);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace drydem
