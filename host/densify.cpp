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

}  // namespace

DensifyReport densify(DensifyObjects& o, double s0, double tol, long long max_iterations, bool log) {
  const auto t0 = std::chrono::steady_clock::now();
  const int P = int(o.com.size()), S = int(o.sphere.size()), nobj = P + S;
  const int m = (P > 0 && o.shape) ? int(o.shape->size()) : 0;
  const std::size_t nc = std::size_t(P) * m + S;
  // Per DEM particle: its object, its offset from the object's centre at full size (lab
  // frame; off0 at the start, off after the platelet's spin about its p), its full radius.
  std::vector<int> owner(nc);
  std::vector<Eigen::Vector3d> off0(nc, Eigen::Vector3d::Zero()), off, pos(nc);
  std::vector<double> rad(nc);
  std::vector<Eigen::Vector3d> axis(P);
  std::vector<double> spin(P, 0.0), spin_at_build(P, 0.0), spin_vel(P, 0.0), spin_move(P, 0.0);
  for (int b = 0; b < P; ++b) {
    axis[b] = o.rot[b].col(0);   // p = R e_x
    for (int k = 0; k < m; ++k) {
      const std::size_t c = std::size_t(b) * m + k;
      owner[c] = b;
      off0[c] = o.rot[b] * Eigen::Vector3d(o.shape->ox[k], o.shape->oy[k], o.shape->oz[k]);
      rad[c] = o.shape->radius[k];
    }
  }
  for (int i = 0; i < S; ++i) {
    owner[std::size_t(P) * m + i] = P + i;
    rad[std::size_t(P) * m + i] = o.sphere_radius;
  }
  off = off0;
  std::vector<double> gyration2(P, 0.0);   // mean squared distance from the axis p, full size
  for (int b = 0; b < P; ++b) {
    for (int k = 0; k < m; ++k) {
      const Eigen::Vector3d& l = off0[std::size_t(b) * m + k];
      gyration2[b] += (l - axis[b] * axis[b].dot(l)).squaredNorm() / m;
    }
  }
  double rmax = 0, reach_all = 0, rmin_all = 1e300;
  for (std::size_t c = 0; c < nc; ++c) {
    rmax = std::max(rmax, rad[c]);
    reach_all = std::max(reach_all, off[c].norm() + rad[c]);
    rmin_all = std::min(rmin_all, rad[c]);
  }
  const double max_turn = 0.1 * rmin_all / reach_all;
  // Platelets held at full size while only the spheres grow (the second phase).
  auto scale_of = [&](int ob, double s) { return ob < P && o.platelets_full_size ? 1.0 : s; };
  auto centre = [&](int ob) -> Eigen::Vector3d& { return ob < P ? o.com[ob] : o.sphere[ob - P]; };
  auto first = [&](int ob) { return ob < P ? std::size_t(ob) * m : std::size_t(P) * m + (ob - P); };
  auto count = [&](int ob) { return ob < P ? std::size_t(m) : std::size_t(1); };
  auto set_spin = [&](int b) {   // Rodrigues: off0 turned by spin[b] about axis[b]
    const double cs = std::cos(spin[b]), sn = std::sin(spin[b]);
    const Eigen::Vector3d& a = axis[b];
    for (std::size_t c = first(b); c < first(b) + m; ++c)
      off[c] = off0[c] * cs + a.cross(off0[c]) * sn + a * a.dot(off0[c]) * (1 - cs);
  };

  Grid grid;
  std::vector<Eigen::Vector3d> move(nobj), vel(nobj, Eigen::Vector3d::Zero()), at_build(nobj);
  // Candidate pairs per object (its particle, the other particle) within the contact
  // distance plus a skin, kept while no object has moved or turned, and no growth has
  // widened a pair, by more than the skin allows.
  std::vector<std::size_t> list_start(nobj + 1, 0);
  std::vector<std::pair<int, int>> list;
  double s_build = -1, skin = 0;
  auto build_list = [&](double s) {
    skin = 0.3 * s * rmin_all;
    for (std::size_t c = 0; c < nc; ++c) {
      const Eigen::Vector3d r = centre(owner[c]) + scale_of(owner[c], s) * off[c];
      pos[c] = Eigen::Vector3d(wrap(r.x(), o.lx), wrap(r.y(), o.ly), r.z());
    }
    grid.build(pos, o.lx, o.ly, 2 * rmax + skin);
    std::vector<std::vector<std::pair<int, int>>> per(nobj);
#pragma omp parallel for schedule(dynamic, 64)
    for (int ob = 0; ob < nobj; ++ob) {
      const std::size_t c0 = first(ob), c1 = c0 + count(ob);
      for (std::size_t c = c0; c < c1; ++c)
        grid.around(pos[c], [&](int j) {
          if (owner[j] == ob) return;
          const Eigen::Vector3d d(min_image(pos[c].x() - pos[j].x(), o.lx), min_image(pos[c].y() - pos[j].y(), o.ly),
                                  pos[c].z() - pos[j].z());
          if (d.norm() < scale_of(ob, s) * rad[c] + scale_of(owner[j], s) * rad[j] + skin)
            per[ob].emplace_back(int(c), j);
        });
    }
    list.clear();
    for (int ob = 0; ob < nobj; ++ob) {
      list_start[ob] = list.size();
      list.insert(list.end(), per[ob].begin(), per[ob].end());
    }
    list_start[nobj] = list.size();
    for (int ob = 0; ob < nobj; ++ob) at_build[ob] = centre(ob);
    spin_at_build = spin;
    s_build = s;
  };
  auto list_valid = [&](double s) {
    if (s_build < 0) return false;
    double dmax = 0;
    for (int ob = 0; ob < nobj; ++ob) {
      Eigen::Vector3d d = centre(ob) - at_build[ob];
      d.x() = min_image(d.x(), o.lx);
      d.y() = min_image(d.y(), o.ly);
      dmax = std::max(dmax, d.norm() + (ob < P ? std::abs(spin[ob] - spin_at_build[ob]) * reach_all : 0.0));
    }
    // Two particles closing in, each pushed out by growth, each radius grown.
    return 2 * dmax + 2 * (s - s_build) * (reach_all + rmax) < skin;
  };

  // One sweep at scale s: measures the largest overlap ratio and, when `apply`, moves every
  // object by the mean of the half overlaps of its contacts (the plate and the top push
  // by the whole overlap) and turns a platelet about its p by the matching share of their
  // moment, plus a share of its previous move (a heavy-ball step, reset when the largest
  // overlap grows); then clamps each centre to its range.
  double last_worst = 1e300;
  auto sweep = [&](double s, bool apply) {
    if (!list_valid(s)) build_list(s);
    double worst = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(max : worst)
    for (int ob = 0; ob < nobj; ++ob) {
      Eigen::Vector3d push = Eigen::Vector3d::Zero();
      double moment = 0, lever2 = 0;
      int contacts = 0;
      const Eigen::Vector3d& xo = centre(ob);
      const double so = scale_of(ob, s);
      auto add = [&](std::size_t c, const Eigen::Vector3d& f) {
        push += f;
        ++contacts;
        if (ob < P) {
          const Eigen::Vector3d l = so * off[c];
          moment += l.cross(f).dot(axis[ob]);
          lever2 += (l - axis[ob] * axis[ob].dot(l)).squaredNorm();
        }
      };
      for (std::size_t k = list_start[ob]; k < list_start[ob + 1]; ++k) {
        const auto [c, j] = list[k];
        const double sj = scale_of(owner[j], s);
        const Eigen::Vector3d ri = xo + so * off[c], rj = centre(owner[j]) + sj * off[j];
        const Eigen::Vector3d d(min_image(ri.x() - rj.x(), o.lx), min_image(ri.y() - rj.y(), o.ly), ri.z() - rj.z());
        const double dist = d.norm(), h = so * rad[c] + sj * rad[j] - dist;
        if (h <= 0) continue;
        worst = std::max(worst, h / std::min(so * rad[c], sj * rad[j]));
        add(c, 0.5 * h * (dist > 1e-300 ? Eigen::Vector3d(d / dist) : Eigen::Vector3d::UnitZ()));
      }
      if (ob < P)   // the plate and the top, for a platelet that can turn into them
        for (std::size_t c = first(ob); c < first(ob) + m; ++c) {
          const double z = xo.z() + so * off[c].z(), r = so * rad[c];
          if (z < r) {
            worst = std::max(worst, (r - z) / r);
            add(c, Eigen::Vector3d(0, 0, r - z));
          } else if (z > o.lz - r) {
            worst = std::max(worst, (z - o.lz + r) / r);
            add(c, Eigen::Vector3d(0, 0, o.lz - r - z));
          }
        }
      move[ob] = contacts > 0 ? Eigen::Vector3d(push / contacts) : Eigen::Vector3d::Zero();
      // The turn: half the moment over the contacts' levers, with each lever at least the
      // platelet's own radius of gyration about p (a contact near the axis would turn it
      // far), and at most a tenth of the smallest radius at the rim.
      if (ob < P) {
        const double l2 = std::max(lever2, contacts * so * so * gyration2[ob]);
        spin_move[ob] = l2 > 0 ? std::clamp(0.5 * moment / l2, -max_turn, max_turn) : 0.0;
      }
    }
    if (apply) {
      const bool restart = worst > last_worst;
      last_worst = worst;
      const double beta = restart ? 0.0 : 0.7;
      for (int ob = 0; ob < nobj; ++ob) {
        Eigen::Vector3d& x = centre(ob);
        vel[ob] = beta * vel[ob] + move[ob];
        const double zwant = x.z() + vel[ob].z();
        x += vel[ob];
        x.x() = wrap(x.x(), o.lx);
        x.y() = wrap(x.y(), o.ly);
        x.z() = ob < P ? std::clamp(x.z(), o.zlo[ob], o.zhi[ob]) : std::clamp(x.z(), o.sphere_zlo, o.sphere_zhi);
        if (x.z() != zwant) vel[ob].z() = 0;   // stopped by its clamp
        if (ob < P) {
          spin_vel[ob] = beta * spin_vel[ob] + spin_move[ob];
          if (spin_vel[ob] != 0) {
            spin[ob] += spin_vel[ob];
            set_spin(ob);
          }
        }
      }
    }
    return worst;
  };

  DensifyReport rep;
  rep.start_scale = s0;
  // A growth step moves an object's outermost particle by growth x its reach; keeping that
  // below a tenth of the smallest radius keeps new overlaps shallow, so no two platelets
  // grow through each other (their pushes would cancel).
  const double gmax = std::min(0.05, 0.1 * rmin_all / (o.platelets_full_size ? o.sphere_radius : reach_all));
  double s = std::min(1.0, s0), growth = gmax, worst = 0;
  auto stalled = [&](const char* why) {
    char msg[400];
    std::snprintf(msg, sizeof msg,
                  "filament: densification stalled at %.1f %% of full size (%s; overlaps up to %.3g radii after %lld "
                  "sweeps): these filling fractions do not pack with these shapes and orientations; lower "
                  "phi_platelets or phi_spheres, or raise filament.densify_iterations",
                  100 * s, why, worst, rep.iterations);
    throw ConfigError(msg);
  };
  for (;;) {
    long long sweeps = 0, best_at = 0;
    double best = 1e300;
    bool stuck = false;
    while ((worst = sweep(s, true)) >= tol) {
      ++sweeps;
      if (++rep.iterations >= max_iterations) stalled("filament.densify_iterations reached");
      if (worst < 0.99 * best) {
        best = worst;
        best_at = sweeps;
      } else if (sweeps - best_at > 200) {
        stuck = true;   // the pushes balance: a local jam
        break;
      }
    }
    if (stuck) {
      // Step back (every object shrinks about its centre, which relieves every overlap)
      // and grow again in smaller steps.
      growth *= 0.5;
      if (growth < 1e-4) stalled("no smaller growth step relaxes it");
      s = std::max(0.5 * s0, s / (1 + 4 * growth));
      ++rep.backoffs;
      continue;
    }
    ++rep.stages;
    if (log && (rep.stages % 10 == 0 || s >= 1))
      std::fprintf(stderr, "drydem: densify: %5.1f %% of full size, %lld sweeps, overlap %.3g R\n", 100 * s,
                   rep.iterations, worst);
    if (s >= 1) break;
    // Grow faster while the packing relaxes at once, slower where it resists.
    growth = sweeps > 100 ? 0.5 * growth : sweeps < 10 ? std::min(gmax, 1.5 * growth) : growth;
    s = std::min(1.0, s * (1 + growth));
  }
  rep.max_overlap = sweep(1.0, false);
  // The spins found, into the orientations: R <- R(p, spin) R keeps p = R e_x.
  for (int b = 0; b < P; ++b) o.rot[b] = Eigen::AngleAxisd(spin[b], axis[b]).toRotationMatrix() * o.rot[b];
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace drydem
