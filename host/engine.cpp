#include "engine.hpp"
#include "drydem/constants.hpp"
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>
#include <numeric>
#include <Eigen/Geometry>
#include "contact_binder.hpp"
#include "contact_bridge.hpp"
#include "drag.hpp"

namespace drydem {

namespace {
// Front positions that mean "everything wet" / "everything dry" in either precision.
constexpr double kFar = 1e30;

// The step's reductions over spheres and bodies together.
void merge(KickOut& a, const KickOut& b) {
  a.a_max = std::max(a.a_max, b.a_max);
  a.v_max = std::max(a.v_max, b.v_max);
  a.kinetic += b.kinetic;
  a.nonfinite += b.nonfinite;
}

// Neighbour slots per particle for a build where a particle had `need`: an eighth more and 2,
// the room a packing's densest particle needs to gain neighbours between rebuilds before the
// list grows (a build again: rare, as a packing densifies slowly).
Index slots_for(Index need) { return need + need / 8 + 2; }

// Two-level rebuilds engage at the first rebuild this few steps after the one before, and back
// off for a while where an outer list serves fewer rebuilds than kMinServed (Engine::rebuild).
constexpr long long kEngageSteps = 32;
constexpr long long kMinServed = 2, kFirstBackoff = 8, kMaxBackoff = 256;
}  // namespace

const char* dt_bound_name(DtBound b) {
  switch (b) {
    case DtBound::Fixed: return "fixed";
    case DtBound::Paper: return "paper";
    case DtBound::Contact: return "contact";
    case DtBound::Damping: return "damping";
    case DtBound::Ceiling: return "ceiling";
    case DtBound::Drag: return "drag";
    default: return "?";
  }
}

const char* stage_name(Stage s) {
  switch (s) {
    case Stage::Drift: return "drift";
    case Stage::Rebuild: return "rebuild";
    case Stage::Pairs: return "pairs";
    case Stage::Bodies: return "bodies";
    case Stage::Kick: return "kick";
    default: return "?";
  }
}

void NeighborList::allocate(Index n, Index max_nb) {
  // Slots are addressed in 32-bit Index arithmetic (nb_slot: k * n + i, i * max_nb + k).
  if (static_cast<long long>(n) * max_nb > 2147483647LL)
    throw ConfigError("scene: " + std::to_string(n) + " particles x " + std::to_string(max_nb) +
                      " neighbour slots exceed the 32-bit slot index (2^31); split the scene or lower the density");
  n_ = n;
  max_nb_ = max_nb;
  const auto slots = static_cast<std::size_t>(n) * static_cast<std::size_t>(max_nb);
  nbr.assign(slots, 0);
  count.assign(static_cast<std::size_t>(n), 0);
  row.assign(static_cast<std::size_t>(n), 0);
  unpack_rows();
  const auto hist = history ? slots : 0;
  zx.assign(hist, 0); zy.assign(hist, 0); zz.assign(hist, 0);
  flag.assign(hist, 0);
  for (auto* a : {&bl, &bsx, &bsy, &bsz, &bpx, &bpy, &bpz, &btw}) a->assign(bonds ? slots : 0, 0);
}

void NeighborList::unpack_rows() {
  Index* r = row.host_for_overwrite();
  for (Index i = 0; i < n_; ++i) r[i] = i * max_nb_;
  row.push();
}

NeighborView NeighborList::view() const {
  NeighborView v;
  v.n = n_; v.max_nb = max_nb_;
  v.half = half;
  v.nbr = nbr.device(); v.count = count.device(); v.row = row.device();
  v.zx = history ? zx.device() : nullptr; v.zy = history ? zy.device() : nullptr;
  v.zz = history ? zz.device() : nullptr;
  v.flag = history ? flag.device() : nullptr;
  if (bonds) {
    v.bl = bl.device(); v.bsx = bsx.device(); v.bsy = bsy.device(); v.bsz = bsz.device();
    v.bpx = bpx.device(); v.bpy = bpy.device(); v.bpz = bpz.device(); v.btw = btw.device();
  }
  return v;
}

void HistoryPack::reserve(Index entries, bool bonds) {
  // Grown with a quarter to spare; cut back once it holds more than twice what it needs.
  if (entries <= capacity_ && bonds == bonds_ && capacity_ <= 2 * entries + 1024) return;
  capacity_ = entries + entries / 4 + 64;
  bonds_ = bonds;
  const auto m = static_cast<std::size_t>(capacity_);
  nbr_.assign(m, 0);
  zx_.assign(m, 0); zy_.assign(m, 0); zz_.assign(m, 0);
  flag_.assign(m, 0);
  for (auto* a : {&bl_, &bsx_, &bsy_, &bsz_, &bpx_, &bpy_, &bpz_, &btw_}) a->assign(bonds ? m : 0, 0);
}

void HistoryPack::pack(const NeighborList& nl) {
  const Index n = nl.n();
  if (n_ != n || start_.size() == 0) {
    n_ = n;
    cnt_.assign(static_cast<std::size_t>(n), 0);
    start_.assign(static_cast<std::size_t>(n) + 1, 0);
  }
  if (block_sums_.size() == 0) block_sums_.assign(kScanBlocks, 0);
  half_ = nl.half;
  const NeighborView v = nl.view();
  entries_ = history_count(v, cnt_.device());
  exclusive_scan(cnt_.device(), start_.device(), n, block_sums_.device(), kScanBlocks);
  reserve(entries_, nl.bonds);
  history_pack(v, view());
}

HistoryView HistoryPack::view() const {
  HistoryView v;
  v.n = n_;
  v.half = half_;
  v.start = start_.device(); v.nbr = nbr_.device();
  v.inv = cnt_.device();   // the counts are scanned into start before the carry needs it
  v.zx = zx_.device(); v.zy = zy_.device(); v.zz = zz_.device();
  v.flag = flag_.device();
  if (bonds_) {
    v.bl = bl_.device(); v.bsx = bsx_.device(); v.bsy = bsy_.device(); v.bsz = bsz_.device();
    v.bpx = bpx_.device(); v.bpy = bpy_.device(); v.bpz = bpz_.device(); v.btw = btw_.device();
  }
  return v;
}

std::size_t HistoryPack::bytes() const {
  return cnt_.bytes() + start_.bytes() + block_sums_.bytes() + nbr_.bytes() + 3 * zx_.bytes() + flag_.bytes() +
         8 * bl_.bytes();
}

Engine::Engine(const Config& config, const Scene& sc) : cfg_(config) {
  if (sc.lx > 0) cfg_.box.lx = sc.lx;   // a tiled scene fills a larger box
  if (sc.ly > 0) cfg_.box.ly = sc.ly;
  feat_ = drydem::features(cfg_);
  cp_ = contact_params(cfg_);
  box_.lx = Real(cfg_.box.lx); box_.ly = Real(cfg_.box.ly);
  box_.periodic_x = box_.periodic_y = cfg_.box.periodic;
  const Index n = count_particles(sc);
  const Index nsph = static_cast<Index>(sc.size());
  feat_.bodies = !sc.bodies.empty();
  store_.resize(n);
  double ztop = load_spheres(sc);
  // Free spheres of one radius have one mass: the kicks take their drag once a viscosity.
  // rmin_ and rmax_ are the free spheres' here; the bodies' constituents join them below.
  if (nsph > 0 && rmin_ == rmax_) {
    drag_r1_ = store_.radius[0];
    drag_im1_ = store_.inv_mass[0];
  }
  if (feat_.bodies) setup_bodies(sc, nsph);
  check_bodies_fit(sc);
  ztop = std::max(ztop, bodies_top(sc));
  mmin_ = sphere_mass(cfg_.material.density, rmin_);
  if (rmin_ == rmax_) {   // one radius: its pairs' effective radius and bridge constants, once
    const Real R = Real(rmin_);
    cp_.r1 = R;
    cp_.reff1 = R * R / (R + R);   // as pair_term computes a.R * Rj / (a.R + Rj)
    cp_.bridge_kR1 = bridge_prefactor(cp_.kappa, R, R);
    cp_.bridge_inv_lambda1 = bridge_inv_lambda(R, R, cp_.bridge_volume);
  }
  check_derived(sc);
  extra_cut_ = neighbor_extra_cutoff(cfg_, rmax_);
  front_start_ = cfg_.drying.front_start >= 0 ? cfg_.drying.front_start : ztop;
  check_box_and_list();
  to_device(n);
  first_evaluation();
}

// The DEM particles of the scene (free spheres and the bodies' constituents), checked: a free
// particle may not name a body, a body must name a shape, and Index is 32-bit.
Index Engine::count_particles(const Scene& sc) const {
  for (std::size_t i = 0; i < sc.size(); ++i)
    if (sc.body[i] != -1)
      throw ConfigError("scene: particle " + std::to_string(sc.id[i]) +
                        " has body != -1; bodies are given as Scene::bodies with their shape");
  long long total = static_cast<long long>(sc.size());
  for (const auto& b : sc.bodies) {
    if (b.shape < 0 || b.shape >= static_cast<int>(sc.shapes.size())) throw ConfigError("scene: a body refers to a missing shape");
    total += static_cast<long long>(sc.shapes[b.shape].size());
  }
  // Index is 32-bit (include/drydem/types.hpp).
  if (total > 2147483647LL) throw ConfigError("scene: " + std::to_string(total) + " DEM particles, more than 2^31");
  return static_cast<Index>(total);
}

// The free spheres into the store (wrapped into a periodic box), with their mass and inertia;
// sets rmin_ and rmax_ from them and returns the top of the highest.
double Engine::load_spheres(const Scene& sc) {
  const Config& cfg = cfg_;
  const Index nsph = static_cast<Index>(sc.size());
  rmin_ = std::numeric_limits<double>::max();
  rmax_ = 0;
  double ztop = -std::numeric_limits<double>::max();
  for (Index i = 0; i < nsph; ++i) {
    const double R = sc.radius[i];
    const double m = sphere_mass(cfg.material.density, R);
    store_.x[i] = Real(sc.x[i]); store_.y[i] = Real(sc.y[i]); store_.z[i] = Real(sc.z[i]);
    store_.vx[i] = Real(sc.vx[i]); store_.vy[i] = Real(sc.vy[i]); store_.vz[i] = Real(sc.vz[i]);
    store_.wx[i] = Real(sc.wx[i]); store_.wy[i] = Real(sc.wy[i]); store_.wz[i] = Real(sc.wz[i]);
    store_.radius[i] = Real(R);
    store_.inv_mass[i] = Real(1.0 / m);
    store_.inv_inertia[i] = Real(1.0 / (0.4 * m * R * R));
    store_.id[i] = sc.id[i];
    store_.body[i] = sc.body[i];
    if (cfg.box.periodic) {   // wrap into the box
      store_.x[i] = Real(sc.x[i] - cfg.box.lx * std::floor(sc.x[i] / cfg.box.lx));
      store_.y[i] = Real(sc.y[i] - cfg.box.ly * std::floor(sc.y[i] / cfg.box.ly));
      if (store_.x[i] >= Real(cfg.box.lx)) store_.x[i] = 0;
      if (store_.y[i] >= Real(cfg.box.ly)) store_.y[i] = 0;
    }
    rmin_ = std::min(rmin_, R);
    rmax_ = std::max(rmax_, R);
    ztop = std::max(ztop, sc.z[i] + R);
  }
  return ztop;
}

// A body wider than the box would meet its own periodic image, which no pair rule sees; the
// constituents' radii join rmin_ and rmax_.
void Engine::check_bodies_fit(const Scene& sc) {
  const Config& cfg = cfg_;
  for (const auto& sh : sc.shapes) {
    double reach = 0, rc = 0;
    for (std::size_t k = 0; k < sh.size(); ++k) {
      reach = std::max(reach, std::sqrt(sh.ox[k] * sh.ox[k] + sh.oy[k] * sh.oy[k] + sh.oz[k] * sh.oz[k]));
      rc = std::max(rc, sh.radius[k]);
    }
    if (cfg.box.periodic && 2 * reach + 2 * rc + cfg.neighbor.skin > std::min(cfg.box.lx, cfg.box.ly)) {
      char msg[400];
      std::snprintf(msg, sizeof msg,
                    "box.lx/box.ly: a body of shape %s with its neighbour skin spans more than the periodic box "
                    "(its extent %.4g m + neighbor.skin %.4g m > the smaller side %.4g m)",
                    sh.name.c_str(), 2 * reach + 2 * rc, cfg.neighbor.skin, std::min(cfg.box.lx, cfg.box.ly));
      throw ConfigError(msg);
    }
  }
  for (const auto& sh : sc.shapes)
    for (std::size_t k = 0; k < sh.size(); ++k) {
      rmin_ = std::min(rmin_, sh.radius[k]);
      rmax_ = std::max(rmax_, sh.radius[k]);
    }
}

// The top of the highest body (its centre plus its farthest constituent's surface).
double Engine::bodies_top(const Scene& sc) const {
  double ztop = -std::numeric_limits<double>::max();
  for (const auto& b : sc.bodies) {
    const auto& sh = sc.shapes[b.shape];
    double r = 0;
    for (std::size_t k = 0; k < sh.size(); ++k)
      r = std::max(r, std::sqrt(sh.ox[k] * sh.ox[k] + sh.oy[k] * sh.oy[k] + sh.oz[k] * sh.oz[k]) + sh.radius[k]);
    ztop = std::max(ztop, b.z + r);
  }
  return ztop;
}

// The periodic box must hold twice the neighbour reach; a half list needs the host.
void Engine::check_box_and_list() {
  const Config& cfg = cfg_;
  const double reach = 2 * rmax_ + extra_cut_ + cfg.neighbor.skin;
  if (cfg.box.periodic && (cfg.box.lx < 2 * reach || cfg.box.ly < 2 * reach))
  {
    char m[256];
    std::snprintf(m, sizeof m,
                  "box.lx/box.ly: the periodic box (%.4g x %.4g m) must be at least %.4g m, twice the neighbour reach "
                  "(largest diameter + bridge rupture distance or binder reach + skin = %.4g m)",
                  cfg.box.lx, cfg.box.ly, 2 * reach, reach);
    throw ConfigError(m);
  }
  if (cfg.neighbor.list == "half" && !half_list_supported())
    throw ConfigError("neighbor.list: \"half\" needs the host backend; this build offloads (use full or auto)");
  nl_.half = cfg.neighbor.list == "half" || (cfg.neighbor.list == "auto" && half_list_supported());
  outer_.half = nl_.half;   // two-level rebuilds' outer list: the same kind, its slots only
  outer_.history = false;
  nl_.bonds = feat_.binder;
}

// The state to the device, the bodies' maps and constituents, the neighbour lists allocated.
void Engine::to_device(Index n) {
  const Config& cfg = cfg_;
  store_.push_all();
  if (feat_.bodies) {
    bodies_.push_all();
    body_key_.assign(n, 0);
    body_count_.assign(static_cast<std::size_t>(bodies_.size()) + 1, 0);
    body_cursor_.assign(static_cast<std::size_t>(bodies_.size()) + 1, 0);
    bodies_.members.assign(n, 0);
    place_constituents(feat_, store_.view(), bodies_.view(), box_, evaluation_params());
  }
  nl_.allocate(n, cfg.neighbor.max_neighbors);
  block_sums_.assign(kScanBlocks, 0);
}

// The first list, forces and a kick of zero length (a_max, v_max, energy), checked finite; the
// first step.
void Engine::first_evaluation() {
  const Config& cfg = cfg_;
  rebuild();
  compute_forces();
  const StepParams s0 = evaluation_params();   // a kick of zero length measures a_max, v_max, energy
  kick_ = kick(feat_, store_.view(), s0);
  if (feat_.bodies) {
    merge(kick_, body_kick(feat_, bodies_.view(), s0));
  }
  if (kick_.nonfinite > 0) {
    // Name the first particle (or body) and the quantity, as a run's failure would.
    try {
      check_finite();
    } catch (const NonFiniteError& e) {
      throw ConfigError(std::string("scene: the start state is not finite: ") + e.what() +
                        " (check material.density, material.youngs_modulus and the scene's radii and velocities)");
    }
  }
  if (!std::isfinite(kick_.kinetic) || !std::isfinite(kick_.a_max) || !std::isfinite(kick_.v_max)) {
    char m[400];
    std::snprintf(m, sizeof m,
                  "scene: the start state's kinetic energy (%g J), largest acceleration (%g m/s^2) or speed (%g m/s) "
                  "is not finite in %s precision: material.density = %g kg/m^3 and the radii %g to %g m give masses "
                  "of %g to %g kg",
                  double(kick_.kinetic), double(kick_.a_max), double(kick_.v_max), sizeof(Real) == 8 ? "double" : "float",
                  cfg.material.density, rmin_, rmax_, mmin_, sphere_mass(cfg.material.density, rmax_));
    throw ConfigError(m);
  }
  choose_dt();
}

// Masses, inertias and the contact stiffness of the extreme radii must be finite, non-zero
// numbers in the build's precision, with their inverses: else name the keys that made them.
void Engine::check_derived(const Scene& sc) {
  auto bad = [](double v) {
    const Real r = Real(v), inv = Real(1.0 / v);
    return !(std::isfinite(v) && v > 0 && std::isfinite(r) && r > 0 && std::isfinite(inv) && inv > 0 &&
             std::isfinite(double(r) * double(r)));
  };
  for (const double R : {rmin_, rmax_}) {
    const double m = sphere_mass(cfg_.material.density, R), I = 0.4 * m * R * R;
    const double k = double(cp_.E_eff) * std::sqrt(R / 2);   // Hertz stiffness scale of two such spheres, N/m^1.5
    const char* what = bad(m) ? "mass" : bad(I) ? "moment of inertia" : bad(k) ? "Hertz stiffness" : nullptr;
    if (!what) continue;
    char msg[400];
    std::snprintf(msg, sizeof msg,
                  "material.density = %g kg/m^3, material.youngs_modulus = %g Pa and the radius %g m give a %s "
                  "(mass %g kg, inertia %g kg m^2, stiffness %g N/m^1.5) that is not a finite, non-zero %s number "
                  "with a finite inverse",
                  cfg_.material.density, cfg_.material.youngs_modulus, R, what, m, I, k, sizeof(Real) == 8 ? "double" : "float");
    throw ConfigError(msg);
  }
  for (const auto& sh : sc.shapes)
    if (bad(sh.mass) || bad(sh.inertia[0]) || bad(sh.inertia[1]) || bad(sh.inertia[2]))
      throw ConfigError("material.density = " + std::to_string(cfg_.material.density) + " kg/m^3 gives platelet shape " + sh.name +
                        " a mass or inertia that is not a finite, non-zero number");
}

double Engine::front_z() const {
  if (cfg_.drying.enabled) return std::max(0.0, front_start_ - cfg_.drying.front_speed * time_);
  return cfg_.fluid.medium == "air" ? -kFar : kFar;
}

StepParams Engine::evaluation_params() const {
  StepParams s = step_params();
  s.dt = 0;
  // Binder bonds at drying: the start is the drying of what starts dried (the evaluation of the
  // start state, before the first step).
  if (steps_ == 0) s.dry_window = Real(kFar);
  return s;
}

StepParams Engine::step_params() const {
  StepParams s;
  s.dt = Real(dt_);
  s.front_z = Real(front_z());
  s.gx = Real(cfg_.gravity.gx); s.gy = Real(cfg_.gravity.gy); s.gz = Real(cfg_.gravity.gz);
  s.eta_wet = Real(cfg_.fluid.viscosity_water);
  s.eta_dry = Real(cfg_.fluid.viscosity_air);
  s.drag_r1 = drag_r1_;
  s.drag_im1 = drag_im1_;
  // Binder bonds at drying: what dried within this step lies at most this far above the front
  // (the front moved by front_speed dt, the particle by at most v_max dt).
  s.dry_window = Real(2 * ((cfg_.drying.enabled ? cfg_.drying.front_speed : 0.0) + double(kick_.v_max)) * dt_);
  return s;
}

// The largest half skin a particle gets: skin_max_ratio times half the skin, less where a
// periodic box would not hold twice the largest reach (never less than half the skin: the
// configuration check asks the box to hold that).
double Engine::half_skin_cap() const {
  const double skin = cfg_.neighbor.skin;
  double h = 0.5 * cfg_.neighbor.skin_max_ratio * skin;
  if (cfg_.box.periodic) h = std::min(h, 0.5 * (0.5 * std::min(cfg_.box.lx, cfg_.box.ly) - 2 * rmax_ - extra_cut_));
  return std::max(h, 0.5 * skin);
}

// The margin M = (outer_ratio - 1) skin / 2 the outer list adds to every half skin.
double Engine::outer_margin() const {
  const double skin = cfg_.neighbor.skin;
  return 0.5 * (cfg_.neighbor.outer_ratio * skin - skin);
}

// The outer list's largest reach where no half skin exceeds hs_max.
double Engine::outer_reach(double hs_max) const { return 2 * rmax_ + extra_cut_ + 2 * (hs_max + outer_margin()); }

void Engine::rebuild() {
  const Index n = store_.size();
  const double skin = cfg_.neighbor.skin;
  // Each particle's skin for this build: twice what it would move in neighbor.skin_steps steps
  // at the rate it moved since the last build, within [skin, skin_max_ratio skin] and what a
  // periodic box leaves (half_skin_cap). The particles that closed the last list get skins that
  // outlast more steps; the slow ones, and those that only rattle in place, keep the list short.
  // The list holds while no two particles' displacements exceed their half skins' sum
  // (skin_overrun). The first build gives every particle the skin.
  const double life = time_ - build_time_;   // since the last build (none yet: every skin is the skin)
  const double factor = build_time_ >= 0 && life > 0 ? cfg_.neighbor.skin_steps * dt_ / life : 0.0;
  const double hs_max = set_half_skins(store_.view(), box_, Real(0.5 * skin), Real(half_skin_cap()), Real(factor));
  build_time_ = time_;
  const double cell_in = 2 * rmax_ + extra_cut_ + 2 * hs_max;   // the list's largest reach
  // The bridges' and bonds' reach only where a pair can be dried before the next rebuild: the
  // front may fall by a margin of four cells (then step() rebuilds), a particle rise by a skin.
  // Below, wet pairs are listed at contact reach, as in a scene without bridges.
  const double above = extra_cut_ > 0 ? front_z() - 4 * cell_in : -kFar;
  // Two-level rebuilds (engage_two_level): an outer list is built from the cells with each
  // particle's half skin widened by a margin M = (skin_out - skin) / 2 (hso_i = hs_i + M), and a
  // rebuild lists the pairs in reach of its candidates, far fewer than the cells' (the same
  // pairs: a pair within reach + hs'_i + hs'_j now, with the new half skins hs', was within
  // reach + hs'_i + hs'_j + U_i + U_j at the outer build (U: the displacements since), so in the
  // outer list while no two particles' U_i + hs'_i - hso_i add up to more than 0, and the outer
  // list gave the extra reach from at or below this build's extra_above). The cells are searched
  // again, and the store reordered, once either no longer holds.
  // Where the outer lists run out within kMinServed rebuilds (particles that each step move
  // a good part of the outer skin), the rebuilds back off to one level for kFirstBackoff
  // rebuilds, doubling up to kMaxBackoff while they keep running out.
  const double margin = outer_margin();
  const double reach_out = outer_reach(hs_max);
  bool two = outer_on_;   // this rebuild: two levels
  if (two && backoff_ > 0) {
    --backoff_;
    two = false;
    outer_valid_ = false;
  }
  bool full = !two || !outer_valid_ || outer_.n() != n;
  if (two && xo_.size() != static_cast<std::size_t>(n)) {
    for (auto* a : {&xo_, &yo_, &zo_, &hso_}) a->assign(n, 0);
    full = true;
  }
  // The store's view with the outer build's positions as x0 (which the outer build writes, and
  // the displacements since it are taken from) and its half skins.
  const auto outer_view = [&] {
    ParticleView po = store_.view();
    po.x0 = xo_.device(); po.y0 = yo_.device(); po.z0 = zo_.device();
    po.hs = hso_.device();
    return po;
  };
  if (!full) {
    const Real over = skin_overrun(outer_view(), box_, store_.hs.device());
    full = !(over <= Real(0)) || above < outer_above_;   // a non-finite displacement too
    if (full && served_ < kMinServed) {   // it ran out: back off
      backoff_ = next_backoff_;
      next_backoff_ = std::min(2 * next_backoff_, kMaxBackoff);
      two = false;
    } else if (full) {
      next_backoff_ = kFirstBackoff;
    }
    if (full) outer_valid_ = false;
  }
  if (full) {
    Real zlo_r = 0, zhi_r = 0;
    z_range(store_.view(), &zlo_r, &zhi_r);
    const double zlo = zlo_r, zhi = zhi_r;
    const double cell = two ? reach_out : cell_in;   // the search's reach
    cells_.sort(store_.view(), cell_grid_for(cell, zlo, zhi, n, cfg_.box.periodic, cfg_.box.lx, cfg_.box.ly));
    store_.reorder(cells_.order());
  }
  // The current list's history, packed (indices before the reorder): the list is then free
  // for the new build.
  history_.pack(nl_);
  if (full && two) {
    const Index ow = outer_need_ > 0 ? slots_for(outer_need_) : Index(cfg_.neighbor.max_neighbors);
    if (outer_.n() != n || outer_.max_nb() < ow || outer_.max_nb() > ow + ow / 2) outer_.allocate(n, ow);
    // The extra reach from four cells lower than this build's: the front may fall that far
    // before the cells are searched again.
    outer_above_ = extra_cut_ > 0 ? above - 4 * cell_in : -kFar;
    widen_half_skins(store_.hs.device(), hso_.device(), Real(margin), n);
    for (;;) {
      const Index need = neighbor_build(outer_view(), cells_.view(), box_, outer_.view(), Real(2 * (hs_max + margin)),
                                        Real(extra_cut_), Real(outer_above_));
      outer_need_ = need;
      if (need <= outer_.max_nb()) break;
      outer_.allocate(n, slots_for(need));
    }
    outer_valid_ = true;
    served_ = 0;
    ++outer_builds_;
  }
  if (full) ++cell_searches_;
  else ++served_;
  // Slots per particle: what the last build needed and a little more (slots_for; the first takes
  // neighbor.max_neighbors). A list grows on overflow and is cut back once it holds more than
  // half as much again as that, so a dense start or a guess does not keep the memory.
  const Index want = last_need_ > 0 ? slots_for(last_need_) : Index(cfg_.neighbor.max_neighbors);
  if (nl_.n() != n || nl_.max_nb() < want || nl_.max_nb() > want + want / 2) nl_.allocate(n, want);
  extra_above_ = above;
  for (;;) {
    const Index need = two ? neighbor_filter(store_.view(), outer_.view(), box_, nl_.view(), Real(2 * hs_max),
                                             Real(extra_cut_), Real(extra_above_))
                           : neighbor_build(store_.view(), cells_.view(), box_, nl_.view(), Real(2 * hs_max),
                                            Real(extra_cut_), Real(extra_above_));
    last_need_ = need;
    if (need <= nl_.max_nb()) break;
    nl_.allocate(n, slots_for(need));   // overflow: grow and build again
  }
  half_list_split(nl_.view(), &half_buffers_);   // the threads' shares of the new list
  carry_history(nl_.view(), history_.view(), full ? cells_.order() : nullptr);
  if (full && feat_.bodies) update_members();
  ++rebuilds_;
}

// Two-level rebuilds engage at the first rebuild the particles' motion brings within
// kEngageSteps of the one before (not at one the front or a caller asks for), where the outer
// skin exceeds the skin and a periodic box holds the outer reach twice.
void Engine::engage_two_level() {
  const double reach_out = outer_reach(half_skin_cap());
  if (!outer_on_ && outer_margin() > 0 && last_rebuild_step_ >= 0 && steps_ - last_rebuild_step_ < kEngageSteps &&
      (!cfg_.box.periodic || (cfg_.box.lx >= 2 * reach_out && cfg_.box.ly >= 2 * reach_out)))
    outer_on_ = true;
  last_rebuild_step_ = steps_;
}

void Engine::update_members() {
  // The body -> constituents map in current indices: the same count, scan and scatter as
  // the cells, keyed by body (spheres in the last bin).
  const Index nb = bodies_.size();
  body_keys(store_.view(), nb, body_key_.device());
  // Only the body bins are put in id order; the last bin (the spheres) is never read.
  bin_sort(body_key_.device(), store_.id.device(), store_.size(), nb + 1, body_count_.device(),
           bodies_.member_start.device(), body_cursor_.device(), bodies_.members.device(), block_sums_.device(),
           kScanBlocks, nb);
}

void Engine::setup_bodies(const Scene& sc, Index first) {
  const Index nb = static_cast<Index>(sc.bodies.size());
  bodies_.resize(nb);
  std::int64_t next_id = 0;
  for (auto i : sc.id) next_id = std::max<std::int64_t>(next_id, i + 1);
  Index i = first;
  double dt_drag = std::numeric_limits<double>::max();
  const double eta = std::max(cfg_.fluid.viscosity_water, cfg_.fluid.viscosity_air);
  for (Index k = 0; k < nb; ++k) {
    const BodyInit& b = sc.bodies[k];
    const Shape& sh = sc.shapes[b.shape];
    const Eigen::Quaterniond q(b.q[0], b.q[1], b.q[2], b.q[3]);
    const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
    const Eigen::Vector3d I(sh.inertia[0], sh.inertia[1], sh.inertia[2]);
    // L = R I R^T omega (lab frame).
    const Eigen::Vector3d L = R * I.asDiagonal() * (R.transpose() * Eigen::Vector3d(b.w[0], b.w[1], b.w[2]));
    bodies_.x[k] = Real(b.x); bodies_.y[k] = Real(b.y); bodies_.z[k] = Real(b.z);
    if (cfg_.box.periodic) {
      bodies_.x[k] = Real(b.x - cfg_.box.lx * std::floor(b.x / cfg_.box.lx));
      bodies_.y[k] = Real(b.y - cfg_.box.ly * std::floor(b.y / cfg_.box.ly));
    }
    bodies_.vx[k] = Real(b.v[0]); bodies_.vy[k] = Real(b.v[1]); bodies_.vz[k] = Real(b.v[2]);
    const Eigen::Quaterniond qn = q.normalized();
    bodies_.qw[k] = Real(qn.w()); bodies_.qx[k] = Real(qn.x()); bodies_.qy[k] = Real(qn.y()); bodies_.qz[k] = Real(qn.z());
    bodies_.lx[k] = Real(L.x()); bodies_.ly[k] = Real(L.y()); bodies_.lz[k] = Real(L.z());
    bodies_.ix[k] = Real(I.x()); bodies_.iy[k] = Real(I.y()); bodies_.iz[k] = Real(I.z());
    bodies_.inv_mass[k] = Real(1.0 / sh.mass);
    double rmax = 0, drag = 0, drag_rot = 0;
    for (std::size_t c = 0; c < sh.size(); ++c, ++i) {
      const double Rc = sh.radius[c];
      const double m = sphere_mass(cfg_.material.density, Rc);
      const double d2 = sh.ox[c] * sh.ox[c] + sh.oy[c] * sh.oy[c] + sh.oz[c] * sh.oz[c];
      rmax = std::max(rmax, std::sqrt(d2));
      drag += stokes_coefficient(eta, Rc);
      drag_rot += stokes_coefficient(eta, Rc) * d2;
      store_.radius[i] = Real(Rc);
      store_.inv_mass[i] = Real(1.0 / m);
      store_.inv_inertia[i] = Real(1.0 / (0.4 * m * Rc * Rc));
      store_.ox[i] = Real(sh.ox[c]); store_.oy[i] = Real(sh.oy[c]); store_.oz[i] = Real(sh.oz[c]);
      store_.id[i] = next_id++;
      store_.body[i] = k;
    }
    bodies_.rmax[k] = Real(rmax);
    // Drag on bodies is explicit (summed over constituents): keep the step below half the
    // translational and rotational relaxation times m / C and I_min / (sum c_i d_i^2).
    if (cfg_.fluid.drag && drag > 0) {
      dt_drag = std::min(dt_drag, 0.5 * sh.mass / drag);
      if (drag_rot > 0) dt_drag = std::min(dt_drag, 0.5 * I.minCoeff() / drag_rot);
    }
  }
  dt_drag_bodies_ = dt_drag;
}

void Engine::compute_forces() {
  const StepParams s = evaluation_params();
  predict_current(store_.view());   // and the damping sees the velocity itself
  pair_ = pair_forces(feat_, store_.view(), nl_.view(), box_, cp_, s, &half_buffers_);
  bonds_broken_ += pair_.bonds_broken / 2;
  if (feat_.bodies) rigid_reduce(feat_, store_.view(), bodies_.view(), s);
}

void Engine::choose_dt() {
  if (cfg_.time.dt > 0) {
    dt_ = cfg_.time.dt;
    last_bound_ = DtBound::Fixed;
    // Used as given, but compared with what the adaptive step would be (reported, and
    // warned about by drydem run when it is larger).
    DtBound which = DtBound::Ceiling;
    const double a = adaptive_dt(which);
    if (a > 0 && std::isfinite(a) && cfg_.time.dt / a > fixed_ratio_) {
      fixed_ratio_ = cfg_.time.dt / a;
      fixed_ratio_bound_ = which;
      fixed_ratio_step_ = steps_;
    }
    return;
  }
  DtBound which = DtBound::Ceiling;
  const double best = adaptive_dt(which);
  if (!(best > 0) || !std::isfinite(best))
    throw NonFiniteError("the time step became " + std::to_string(best) + " s at step " + std::to_string(steps_) +
                             " (a_max = " + std::to_string(kick_.a_max) + " m/s^2)", steps_, -1);
  dt_ = best;
  last_bound_ = which;
}

double Engine::adaptive_dt(DtBound& which) const {
  double best = cfg_.time.dt_max;
  which = DtBound::Ceiling;
  if (cfg_.time.paper_rule && kick_.a_max > 0) {
    const double d = std::sqrt(rmin_ / kick_.a_max);
    if (d < best) { best = d; which = DtBound::Paper; }
  }
  // Contact bound: the stiffest contact the next step can see, from the largest current
  // overlap, the overlap of a head-on impact at twice the fastest speed, and a floor.
  const double E_eff = cp_.E_eff, G_eff = cp_.G_eff;
  const double Reff = 0.5 * rmin_, meff = 0.5 * mmin_;
  const double vrel = 2 * kick_.v_max;
  // Head-on impact at vrel: (1/2) m v^2 = (4/15) E_eff sqrt(R) h^(5/2) for f = (2/3) E_eff sqrt(R) h^(3/2).
  const double h_imp = std::pow(15.0 * meff * vrel * vrel / (8.0 * E_eff * std::sqrt(Reff)), 0.4);
  const double h_ref = std::max({double(pair_.max_overlap_ratio) * rmin_, h_imp, 1e-3 * rmin_});
  // Tangential springs also drive rotation: effective inverse mass (1 + R^2 m / I) / m = 3.5 / m.
  // Without friction there is no tangential spring, and Hertz alone sets the bound.
  const double k_t = feat_.friction ? 3.5 * (8.0 / 3.0) * G_eff * std::sqrt(Reff * h_ref) : 0.0;
  double k = std::max(E_eff * std::sqrt(Reff * h_ref), k_t);
  if (feat_.bridges) {
    const double lambda = bridge_lambda(Real(rmin_), Real(rmin_), cp_.bridge_volume);
    if (lambda > 0) k += cp_.kappa * rmin_ / lambda;
  }
  // Once there are bonds: one in parallel with the contact, between two of the smallest
  // particles, as short as the shortest intact bond (its rest length over its smaller radius) or
  // a bond formed now at the largest overlap, whichever is shorter (at least R_min). A bond
  // formed in a step enters the bound of the next (it starts at rest length, exerting nothing).
  if (feat_.binder && pair_.bonds > 0) {
    const double ratio = std::max(1.0, std::min(double(pair_.bond_length_min), 2.0 - double(pair_.max_overlap_ratio)));
    k += bond_step_stiffness(cp_.binder, Real(rmin_), Real(ratio * rmin_));
  }
  const double period = 2 * kPi * std::sqrt(meff / k);
  const double d_contact = cfg_.time.safety * period;
  if (d_contact < best) { best = d_contact; which = DtBound::Contact; }
  const double c = cp_.eta_contact * std::sqrt(Reff * h_ref) +
                   (feat_.binder && pair_.bonds > 0 ? cp_.eta_contact * cp_.binder.radius_ratio * rmin_ : 0.0);
  if (c > 0) {
    // Explicit damping with the predicted velocity (kernels/integrate.cpp) is stable for
    // c dt / m < 1 (without the prediction, < 2); keep a margin scaled with the safety.
    const double d_damp = std::min(25 * cfg_.time.safety, 0.5) * meff / c;
    if (d_damp < best) { best = d_damp; which = DtBound::Damping; }
  }
  if (feat_.bodies && cfg_.fluid.drag && dt_drag_bodies_ < best) { best = dt_drag_bodies_; which = DtBound::Drag; }
  return best;
}

void Engine::step() {
  // Each stage's wall time goes to stage_s_ (the kernels return when they are done, on the
  // device too, so a clock read between them times them).
  using Clock = std::chrono::steady_clock;
  auto t = Clock::now();
  auto lap = [&](Stage st) {
    const auto now = Clock::now();
    stage_s_[static_cast<int>(st)] += std::chrono::duration<double>(now - t).count();
    t = now;
  };
  const StepParams s0 = step_params();
  Real disp2 = kick_drift(feat_, store_.view(), box_, s0);
  lap(Stage::Drift);
  if (feat_.bodies) {
    body_kick_drift(feat_, bodies_.view(), box_, s0);
    const Real d = place_constituents(feat_, store_.view(), bodies_.view(), box_, s0);
    disp2 = std::isfinite(double(d)) && d <= disp2 ? disp2 : d;
    lap(Stage::Bodies);
  }
  time_ += dt_;
  // Rebuild once two particles together may have closed their skins: the two largest excesses
  // of a displacement since the last build over its particle's half skin add up to more than 0
  // (a pair was listed within reach + hs_i + hs_j, and its distance changed by at most the sum
  // of its two displacements). The drift returns the largest max(0, u_i^2 - hs_i^2), so a step
  // where no particle passed its half skin pays nothing more. A non-finite displacement skips
  // it: the kick below finds the bad particle and stops the run.
  if (std::isfinite(double(disp2)) && disp2 > Real(0)) {
    if (skin_overrun(store_.view(), box_) > Real(0)) {
      engage_two_level();
      rebuild();
    }
    lap(Stage::Rebuild);
  }
  if (front_z() < extra_above_) {   // the front passed the list's wet region: widen it
    rebuild();
    lap(Stage::Rebuild);
  }
  const StepParams s1 = step_params();   // the front at the new time
  pair_ = pair_forces(feat_, store_.view(), nl_.view(), box_, cp_, s1, &half_buffers_);
  bonds_broken_ += pair_.bonds_broken / 2;
  lap(Stage::Pairs);
  if (feat_.bodies) {
    rigid_reduce(feat_, store_.view(), bodies_.view(), s1);
    lap(Stage::Bodies);
  }
  kick_ = kick(feat_, store_.view(), s1);
  if (feat_.bodies) {
    merge(kick_, body_kick(feat_, bodies_.view(), s1));
  }
  ++steps_;
  ++bound_counts_[static_cast<int>(last_bound_)];
  if (kick_.nonfinite > 0) check_finite();
  choose_dt();
  lap(Stage::Kick);
}

void Engine::check_finite() {
  store_.pull_all();
  const Index n = store_.size();
  for (Index i = 0; i < n; ++i) {
    // The kernel's test, in the kernel's precision (kernels/integrate.cpp, state_finite).
    const Real im = store_.inv_mass[i];
    const Real g = feat_.gravity ? Real(1) : Real(0);
    const Real ax = store_.fx[i] * im + g * Real(cfg_.gravity.gx), ay = store_.fy[i] * im + g * Real(cfg_.gravity.gy),
               az = store_.fz[i] * im + g * Real(cfg_.gravity.gz);
    const Real a2 = ax * ax + ay * ay + az * az;
    const Real v2 = store_.vx[i] * store_.vx[i] + store_.vy[i] * store_.vy[i] + store_.vz[i] * store_.vz[i];
    const Real w2 = store_.wx[i] * store_.wx[i] + store_.wy[i] * store_.wy[i] + store_.wz[i] * store_.wz[i];
    const Real q[] = {store_.x[i], store_.y[i], store_.z[i], store_.fx[i], store_.fy[i], store_.fz[i], a2, v2, w2};
    for (Real v : q)
      if (!std::isfinite(v)) {
        char msg[512];
        std::snprintf(msg, sizeof msg,
                      "particle %lld has a non-finite state at step %lld (t = %.6g s): position (%.6g, %.6g, %.6g) m, "
                      "velocity (%.6g, %.6g, %.6g) m/s, force (%.6g, %.6g, %.6g) N",
                      static_cast<long long>(store_.id[i]), steps_, time_, double(store_.x[i]), double(store_.y[i]),
                      double(store_.z[i]), double(store_.vx[i]), double(store_.vy[i]), double(store_.vz[i]),
                      double(store_.fx[i]), double(store_.fy[i]), double(store_.fz[i]));
        throw NonFiniteError(msg, steps_, store_.id[i]);
      }
  }
  if (feat_.bodies) {
    bodies_.pull_all();
    for (Index k = 0; k < bodies_.size(); ++k) {
      const Real q[] = {bodies_.x[k], bodies_.y[k], bodies_.z[k], bodies_.vx[k], bodies_.vy[k], bodies_.vz[k],
                        bodies_.lx[k], bodies_.ly[k], bodies_.lz[k], bodies_.qw[k], bodies_.fx[k], bodies_.fz[k]};
      for (Real v : q)
        if (!std::isfinite(v)) {
          char msg[512];
          std::snprintf(msg, sizeof msg,
                        "body %d has a non-finite state at step %lld (t = %.6g s): centre (%.6g, %.6g, %.6g) m, "
                        "force (%.6g, %.6g, %.6g) N",
                        int(k), steps_, time_, double(bodies_.x[k]), double(bodies_.y[k]), double(bodies_.z[k]),
                        double(bodies_.fx[k]), double(bodies_.fy[k]), double(bodies_.fz[k]));
          throw NonFiniteError(msg, steps_, -1);
        }
    }
  }
  throw NonFiniteError("a non-finite state at step " + std::to_string(steps_), steps_, -1);
}

Snapshot Engine::snapshot() {
  store_.pull_state();
  store_.fx.pull(); store_.fy.pull(); store_.fz.pull();
  store_.id.pull(); store_.body.pull(); store_.radius.pull();
  const Index n = store_.size();
  std::vector<Index> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](Index a, Index b) { return store_.id[a] < store_.id[b]; });
  Snapshot s;
  s.time = time_;
  auto take = [&](std::vector<double>& dst, const DeviceArray<Real>& src) {
    dst.resize(n);
    for (Index k = 0; k < n; ++k) dst[k] = src[idx[k]];
  };
  take(s.x, store_.x); take(s.y, store_.y); take(s.z, store_.z);
  take(s.vx, store_.vx); take(s.vy, store_.vy); take(s.vz, store_.vz);
  take(s.wx, store_.wx); take(s.wy, store_.wy); take(s.wz, store_.wz);
  take(s.fx, store_.fx); take(s.fy, store_.fy); take(s.fz, store_.fz);
  take(s.radius, store_.radius);
  s.id.resize(n); s.body.resize(n);
  for (Index k = 0; k < n; ++k) { s.id[k] = store_.id[idx[k]]; s.body[k] = store_.body[idx[k]]; }
  if (feat_.binder) {
    // A full list holds each bond in both particles' slots, a half list in one of them.
    nl_.nbr.pull(); nl_.count.pull(); nl_.flag.pull();
    std::vector<std::int64_t> intact(n, 0), broken(n, 0);
    for (Index i = 0; i < n; ++i)
      for (Index k = 0; k < nl_.listed(i); ++k) {
        const Index slot = nl_.slot(i, k), j = nl_.nbr[slot];
        const std::uint8_t fl = nl_.flag[slot];
        for (auto [bit, cnt] : {std::pair{kFlagBond, &intact}, std::pair{kFlagBondBroken, &broken}})
          if (fl & bit) {
            ++(*cnt)[i];
            if (nl_.half) ++(*cnt)[j];
          }
      }
    s.bonds.resize(n); s.bonds_broken.resize(n);
    for (Index k = 0; k < n; ++k) { s.bonds[k] = intact[idx[k]]; s.bonds_broken[k] = broken[idx[k]]; }
  }
  if (feat_.bodies) {
    bodies_.pull_all();
    const Index nb = bodies_.size();
    auto tk = [&](std::vector<double>& dst, const DeviceArray<Real>& src) {
      dst.resize(nb);
      for (Index k = 0; k < nb; ++k) dst[k] = src[k];
    };
    tk(s.bx, bodies_.x); tk(s.by, bodies_.y); tk(s.bz, bodies_.z);
    tk(s.bqw, bodies_.qw); tk(s.bqx, bodies_.qx); tk(s.bqy, bodies_.qy); tk(s.bqz, bodies_.qz);
    tk(s.bvx, bodies_.vx); tk(s.bvy, bodies_.vy); tk(s.bvz, bodies_.vz);
    s.bwx.resize(nb); s.bwy.resize(nb); s.bwz.resize(nb);
    for (Index k = 0; k < nb; ++k) {
      const Eigen::Quaterniond q(bodies_.qw[k], bodies_.qx[k], bodies_.qy[k], bodies_.qz[k]);
      const Eigen::Matrix3d R = q.toRotationMatrix();
      const Eigen::Vector3d L(bodies_.lx[k], bodies_.ly[k], bodies_.lz[k]);
      const Eigen::Vector3d lb = R.transpose() * L;
      const Eigen::Vector3d w = R * Eigen::Vector3d(lb.x() / bodies_.ix[k], lb.y() / bodies_.iy[k], lb.z() / bodies_.iz[k]);
      s.bwx[k] = w.x(); s.bwy[k] = w.y(); s.bwz[k] = w.z();
    }
  }
  return s;
}

std::vector<double> Engine::particle_field(ParticleField f) {
  DeviceArray<Real>* const all[] = {&store_.x,  &store_.y,  &store_.z,  &store_.vx, &store_.vy,
                                    &store_.vz, &store_.wx, &store_.wy, &store_.wz, &store_.fx,
                                    &store_.fy, &store_.fz, &store_.radius};
  DeviceArray<Real>& a = *all[static_cast<int>(f)];
  a.pull();
  return std::vector<double>(a.host(), a.host() + store_.size());
}

std::vector<BodyId> Engine::particle_bodies() {
  store_.body.pull();
  return std::vector<BodyId>(store_.body.host(), store_.body.host() + store_.size());
}

std::vector<double> Engine::body_field(BodyField f) {
  DeviceArray<Real>* const all[] = {&bodies_.x, &bodies_.y, &bodies_.z, &bodies_.qw, &bodies_.qx, &bodies_.qy, &bodies_.qz};
  DeviceArray<Real>& a = *all[static_cast<int>(f)];
  if (bodies_.size() == 0) return {};
  a.pull();
  return std::vector<double>(a.host(), a.host() + bodies_.size());
}

namespace {
template <class T>
void put_array(Blob& b, DeviceArray<T>& a) {
  a.pull();
  b.put(a.host_vector());
}
// Into the array's existing (mapped) host buffer, then to the device.
template <class T>
void get_array(BlobReader& r, DeviceArray<T>& a, const char* what) {
  std::vector<T> v;
  r.get(v);
  if (v.size() != a.size()) throw CheckpointError(std::string("checkpoint: the size of ") + what + " differs from this run's");
  std::copy(v.begin(), v.end(), a.host_for_overwrite());
  a.push();
}
// A neighbour list's per-slot array, written in the device's slot order (k * n + i) whichever
// order this build keeps (nb_slot), so that a checkpoint does not depend on the backend. The
// host writes its listed slots and zero for the rest of each row (its packed rows are not
// max_nb apart), and reads a checkpoint into rows i * max_nb (NeighborList::unpack_rows), which
// the pair pass reads as it does packed ones.
template <class T>
void put_slots(Blob& b, DeviceArray<T>& a, const NeighborList& nl) {
  if (kOffload) return put_array(b, a);
  a.pull();
  const Index n = nl.n();
  std::vector<T> v(a.size(), T{});
  const T* h = a.host();
  for (Index i = 0; i < n; ++i)
    for (Index k = 0; k < nl.listed(i); ++k) v[static_cast<std::size_t>(k) * n + i] = h[nl.slot(i, k)];
  b.put(v);
}
template <class T>
void get_slots(BlobReader& r, DeviceArray<T>& a, Index n, Index max_nb, const char* what) {
  get_array(r, a, what);
  if (kOffload) return;
  const std::vector<T> v(a.host_vector().begin(), a.host_vector().end());   // as written: the device's order
  T* h = a.host_for_overwrite();
  for (Index i = 0; i < n; ++i)
    for (Index k = 0; k < max_nb; ++k) h[static_cast<std::size_t>(i) * max_nb + k] = v[static_cast<std::size_t>(k) * n + i];
  a.push();
}
}  // namespace

void Engine::save(Blob& b) {
  b.put(store_.size());
  b.put(bodies_.size());
  for (auto* a : store_.real_fields()) put_array(b, *a);
  put_array(b, store_.id);
  put_array(b, store_.body);
  b.put(nl_.max_nb());
  b.put(nl_.half);
  put_slots(b, nl_.nbr, nl_); put_array(b, nl_.count);
  put_slots(b, nl_.zx, nl_); put_slots(b, nl_.zy, nl_); put_slots(b, nl_.zz, nl_);
  put_slots(b, nl_.flag, nl_);
  if (nl_.bonds) {
    for (auto* a : {&nl_.bl, &nl_.bsx, &nl_.bsy, &nl_.bsz, &nl_.bpx, &nl_.bpy, &nl_.bpz, &nl_.btw}) put_slots(b, *a, nl_);
    b.put(bonds_broken_);
  }
  if (feat_.bodies) {
    for (auto* a : bodies_.real_fields()) put_array(b, *a);
    put_array(b, bodies_.member_start);
    put_array(b, bodies_.members);
  }
  b.put(front_start_); b.put(time_); b.put(dt_); b.put(steps_); b.put(rebuilds_); b.put(stage_s_);
  b.put(extra_above_); b.put(build_time_);
  // The outer list (two-level rebuilds), whose candidates' order the next rebuilds keep.
  b.put(outer_on_); b.put(last_rebuild_step_); b.put(cell_searches_); b.put(outer_builds_);
  if (outer_on_) {
    b.put(outer_valid_); b.put(outer_above_); b.put(outer_need_);
    b.put(served_); b.put(backoff_); b.put(next_backoff_);
    b.put(outer_.max_nb());
    put_slots(b, outer_.nbr, outer_); put_array(b, outer_.count);
    put_array(b, xo_); put_array(b, yo_); put_array(b, zo_); put_array(b, hso_);
  }
  b.put(kick_); b.put(pair_); b.put(bound_counts_); b.put(last_bound_);
  b.put(fixed_ratio_); b.put(fixed_ratio_bound_); b.put(fixed_ratio_step_);
}

void Engine::load(BlobReader& r) {
  r.expect(store_.size(), "the number of DEM particles");
  r.expect(bodies_.size(), "the number of bodies");
  for (auto* a : store_.real_fields()) get_array(r, *a, "a particle field");
  get_array(r, store_.id, "id");
  get_array(r, store_.body, "body");
  Index max_nb = 0;
  r.get(max_nb);
  r.expect(nl_.half, "the neighbour list kind");
  if (max_nb != nl_.max_nb()) nl_.allocate(store_.size(), max_nb);
  const Index n = store_.size();
  get_slots(r, nl_.nbr, n, max_nb, "the neighbour list"); get_array(r, nl_.count, "the neighbour counts");
  get_slots(r, nl_.zx, n, max_nb, "the springs"); get_slots(r, nl_.zy, n, max_nb, "the springs");
  get_slots(r, nl_.zz, n, max_nb, "the springs");
  get_slots(r, nl_.flag, n, max_nb, "the contact flags");
  nl_.unpack_rows();
  half_list_split(nl_.view(), &half_buffers_);   // the shares a rebuild gave this list
  if (nl_.bonds) {
    for (auto* a : {&nl_.bl, &nl_.bsx, &nl_.bsy, &nl_.bsz, &nl_.bpx, &nl_.bpy, &nl_.bpz, &nl_.btw})
      get_slots(r, *a, n, max_nb, "the binder bonds");
    r.get(bonds_broken_);
  }
  if (feat_.bodies) {
    for (auto* a : bodies_.real_fields()) get_array(r, *a, "a body field");
    get_array(r, bodies_.member_start, "the body members");
    get_array(r, bodies_.members, "the body members");
  }
  r.get(front_start_); r.get(time_); r.get(dt_); r.get(steps_); r.get(rebuilds_); r.get(stage_s_);
  r.get(extra_above_); r.get(build_time_);
  r.get(outer_on_); r.get(last_rebuild_step_); r.get(cell_searches_); r.get(outer_builds_);
  if (outer_on_) {
    r.get(outer_valid_); r.get(outer_above_); r.get(outer_need_);
    r.get(served_); r.get(backoff_); r.get(next_backoff_);
    Index omax = 0;
    r.get(omax);
    outer_.allocate(n, omax);
    get_slots(r, outer_.nbr, n, omax, "the outer neighbour list"); get_array(r, outer_.count, "the outer neighbour counts");
    outer_.unpack_rows();
    for (auto* a : {&xo_, &yo_, &zo_, &hso_}) {
      a->assign(n, 0);
      get_array(r, *a, "the outer list's positions and half skins");
    }
  }
  r.get(kick_); r.get(pair_); r.get(bound_counts_); r.get(last_bound_);
  r.get(fixed_ratio_); r.get(fixed_ratio_bound_); r.get(fixed_ratio_step_);
}

std::vector<std::pair<std::string, std::size_t>> Engine::device_bytes_parts() const {
  auto index = [](const NeighborList& l) { return l.nbr.bytes() + l.count.bytes() + l.row.bytes(); };
  auto springs = [](const NeighborList& l) { return l.zx.bytes() * 3; };
  auto flags = [](const NeighborList& l) { return l.flag.bytes() + l.bl.bytes() * 8; };
  return {{"store", store_.bytes()},
          {"list_indices", index(nl_)},
          {"list_springs", springs(nl_)},
          {"list_flags_bonds", flags(nl_)},
          {"outer_list", index(outer_) + springs(outer_) + flags(outer_) + xo_.bytes() * 4},
          {"history", history_.bytes()},
          {"cells", cells_.bytes()}};
}

std::size_t Engine::device_bytes() const {
  std::size_t b = 0;
  for (const auto& [name, bytes] : device_bytes_parts()) b += bytes;
  return b;
}

}  // namespace drydem
