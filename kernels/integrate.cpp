// integrate: velocity Verlet for free spheres, with drag integrated exactly and the rolling
// resistance applied as a stop that never reverses omega.
//
// The velocity-dependent contact forces (viscous normal damping, drag on platelet
// constituents) at t + dt need v(t + dt), which the second half kick is about to compute from
// them. Using the mid-step velocity there instead would make the damping first order in dt.
// kick_drift therefore also predicts u = v(t + dt/2) + dt/2 a(t), which differs from v(t + dt)
// by O(dt^2), and the pair forces damp with u: the step stays second order (docs/model.md).
// The tangential spring grows with the mid-step velocity, which is the midpoint rule for its
// length and second order as it stands.
#include <cmath>
#include <limits>
#include "contact_rolling.hpp"
#include "drag.hpp"
#include "drydem/offload.hpp"
#include "kernels.hpp"
#include "max_key.hpp"
#include "periodic.hpp"

namespace drydem {
namespace {

// The drag of free spheres of one radius (StepParams::drag_r1): its rate and exponentials in
// water ([0]) and in air ([1]), as half_kick computes them for a sphere.
struct DragOne {
  Real gamma[2], e[2], one_minus_e[2];
};

inline DragOne drag_one(const StepParams& s, Real h) {
  DragOne d;
  for (int k = 0; k < 2; ++k) {
    d.gamma[k] = drag_rate(k == 1 ? s.eta_dry : s.eta_wet, s.drag_r1, s.drag_im1);
    d.e[k] = exp_nonpositive(-d.gamma[k] * h);
    d.one_minus_e[k] = -expm1_nonpositive(-d.gamma[k] * h);
  }
  return d;
}

// Half kick of particle i by h: v from forces (drag exact), w from torques then rolling stop.
// With `predict`, also u: a second half kick of the new v under the same forces. kOne: a free
// sphere of the scene's one radius, whose drag is dc's.
template <bool kOne = false>
DRYDEM_INLINE void half_kick(const ParticleView& p, Index i, const StepParams& s, bool gravity,
                      bool drag, bool rolling, Real h, bool predict = false, const DragOne& dc = DragOne{}) {
  const Real im = p.inv_mass[i];
  Real ax = p.fx[i] * im, ay = p.fy[i] * im, az = p.fz[i] * im;
  if (gravity) { ax += s.gx; ay += s.gy; az += s.gz; }
  Real gamma = 0, e = 1, ome = 0;
  if (drag && kOne) {
    const int k = above_front(p.z[i], s.front_z) ? 1 : 0;
    gamma = dc.gamma[k];
    e = dc.e[k];
    ome = dc.one_minus_e[k];
  } else if (drag) {
    gamma = drag_rate(fluid_viscosity(p.z[i], s.front_z, s.eta_dry, s.eta_wet), p.radius[i], im);
  }
  const auto dk = [&](Real v, Real a) { return kOne ? drag_kick_with(v, a, gamma, e, ome, h) : drag_kick(v, a, gamma, h); };
  const Real vx = dk(p.vx[i], ax);
  const Real vy = dk(p.vy[i], ay);
  const Real vz = dk(p.vz[i], az);
  p.vx[i] = vx; p.vy[i] = vy; p.vz[i] = vz;
  if (predict) {
    p.ux[i] = dk(vx, ax);
    p.uy[i] = dk(vy, ay);
    p.uz[i] = dk(vz, az);
  }
  const Real iI = p.inv_inertia[i];
  Real wx = p.wx[i] + h * p.tx[i] * iI, wy = p.wy[i] + h * p.ty[i] * iI, wz = p.wz[i] + h * p.tz[i] * iI;
  if (rolling) rolling_stop(wx, wy, wz, h * p.roll[i] * iI);
  p.wx[i] = wx; p.wy[i] = wy; p.wz[i] = wz;
}

// The test the host repeats to name the particle (Engine::check_finite): position, force and
// the squared acceleration, speed and spin all finite (a square overflows before a value does).
DRYDEM_INLINE bool state_finite(const ParticleView& p, Index i, Real a2, Real v2, Real w2) {
  return std::isfinite(p.x[i]) && std::isfinite(p.y[i]) && std::isfinite(p.z[i]) && std::isfinite(p.fx[i]) &&
         std::isfinite(p.fy[i]) && std::isfinite(p.fz[i]) && std::isfinite(a2) && std::isfinite(v2) &&
         std::isfinite(w2);
}

// The loop bodies. Each pass runs its body in one of two loops, with drag and without it; on
// the host both run the particles 4 to a vector (omp simd; drag's exponentials are inline).
// Vectorized or not, a particle gets the same operations, contracted alike, so the same bits;
// only the kinetic-energy sum adds in another order (as it does with another thread count).
// Without an early return for constituents, as kick_one below: a float build's vectorizer
// takes the max only where every particle gives it a value (a constituent gives 0).
template <bool kOne = false>
DRYDEM_INLINE void kick_drift_one(const ParticleView& p, Index i, const Box& box, const StepParams& s, bool grav,
                                  bool drag, bool roll, Real h, RealKey& disp2, const DragOne& dc = DragOne{}) {
  const bool free = p.body[i] < 0;   // platelet constituents follow their body
  if (free) {
    half_kick<kOne>(p, i, s, grav, drag, roll, h, true, dc);
    const Real dt = s.dt;
    Real x = p.x[i] + dt * p.vx[i], y = p.y[i] + dt * p.vy[i];
    if (box.periodic_x) x = wrap(x, box.lx);
    if (box.periodic_y) y = wrap(y, box.ly);
    p.x[i] = x; p.y[i] = y;
    p.z[i] += dt * p.vz[i];
  }
  const RealKey d2 = free ? max_key(skin_excess2(p, i, box)) : RealKey(0);
  disp2 = d2 > disp2 ? d2 : disp2;
}

// Written without an early return for constituents: the vectorizer takes a floating-point sum
// only where every particle adds to it (a constituent adds 0).
template <bool kOne = false>
DRYDEM_INLINE void kick_one(const ParticleView& p, Index i, const StepParams& s, bool grav, bool drag, bool roll,
                            Real h, RealKey& amax2, RealKey& vmax2, Real& ke, Index& bad, const DragOne& dc = DragOne{}) {
  const bool free = p.body[i] < 0;   // constituents follow their body
  if (free) half_kick<kOne>(p, i, s, grav, drag, roll, h, false, dc);
  const Real im = p.inv_mass[i];
  Real ax = p.fx[i] * im, ay = p.fy[i] * im, az = p.fz[i] * im;
  if (grav) { ax += s.gx; ay += s.gy; az += s.gz; }
  const Real a2 = ax * ax + ay * ay + az * az;
  const Real v2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i];
  const Real w2 = p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i];
  const RealKey ka = free ? max_key(a2) : RealKey(0), kv = free ? max_key(v2) : RealKey(0);
  amax2 = ka > amax2 ? ka : amax2;
  vmax2 = kv > vmax2 ? kv : vmax2;
  const Real e = Real(0.5) * (v2 / im + w2 / p.inv_inertia[i]);
  ke += free ? e : Real(0);
  bad += (free && !state_finite(p, i, a2, v2, w2)) ? 1 : 0;
}

}  // namespace

Real kick_drift(Features f, ParticleView p, Box box, StepParams s) {
  const Index n = p.n;
  const Real h = Real(0.5) * s.dt;
  const bool grav = f.gravity, roll = f.rolling;
  RealKey disp2 = 0;
  if (f.drag && s.drag_r1 > Real(0)) {
    const DragOne dc = drag_one(s, h);
    DRYDEM_FOR_REDUCE_SIMD((reduction(max : disp2)), (disp2), firstprivate(p, s, box, dc))
    for (Index i = 0; i < n; ++i) kick_drift_one<true>(p, i, box, s, grav, true, roll, h, disp2, dc);
  } else if (f.drag) {
    DRYDEM_FOR_REDUCE_SIMD((reduction(max : disp2)), (disp2), firstprivate(p, s, box))
    for (Index i = 0; i < n; ++i) kick_drift_one(p, i, box, s, grav, true, roll, h, disp2);
  } else {
    DRYDEM_FOR_REDUCE_SIMD((reduction(max : disp2)), (disp2), firstprivate(p, s, box))
    for (Index i = 0; i < n; ++i) kick_drift_one(p, i, box, s, grav, false, roll, h, disp2);
  }
  return from_max_key(disp2);
}

// Particle i's excess of its displacement since x0 over its half skin, less give[i] where given
// (skin_overrun).
DRYDEM_INLINE Real skin_excess(const ParticleView& p, Index i, const Box& box, const Real* give) {
  return std::sqrt(displacement2(p, i, box)) - p.hs[i] + (give != nullptr ? give[i] : Real(0));
}

Real skin_overrun(ParticleView p, Box box, const Real* give) {
  const Index n = p.n;
  Real first = -std::numeric_limits<Real>::infinity();
  DRYDEM_FOR_REDUCE((reduction(max : first)), (first), firstprivate(p, box, give))
  for (Index i = 0; i < n; ++i) {
    const Real e = skin_excess(p, i, box, give);
    first = e > first ? e : first;
  }
  Real below = -std::numeric_limits<Real>::infinity();
  Index at = 0;
  DRYDEM_FOR_REDUCE((reduction(max : below) reduction(+ : at)), (below, at), firstprivate(p, box, give, first))
  for (Index i = 0; i < n; ++i) {
    const Real e = skin_excess(p, i, box, give);
    if (e >= first) at += 1;
    else below = e > below ? e : below;
  }
  return first + (at >= 2 ? first : below);
}

Real set_half_skins(ParticleView p, Box box, Real lo, Real hi, Real factor) {
  const Index n = p.n;
  Real top = 0;
  DRYDEM_FOR_REDUCE((reduction(max : top)), (top), firstprivate(p, box, lo, hi, factor))
  for (Index i = 0; i < n; ++i) {
    const Real want = factor * std::sqrt(displacement2(p, i, box));
    const Real h = want > hi ? hi : (want > lo ? want : lo);
    p.hs[i] = h;
    top = h > top ? h : top;
  }
  return top;
}

void widen_half_skins(const Real* hs, Real* out, Real margin, Index n) {
  DRYDEM_FOR(firstprivate(hs, out, margin))
  for (Index i = 0; i < n; ++i) out[i] = hs[i] + margin;
}

KickOut kick(Features f, ParticleView p, StepParams s) {
  const Index n = p.n;
  const Real h = Real(0.5) * s.dt;
  const bool grav = f.gravity, roll = f.rolling;
  RealKey amax2 = 0, vmax2 = 0;
  Real ke = 0;
  Index bad = 0;
  if (f.drag && s.drag_r1 > Real(0)) {
    const DragOne dc = drag_one(s, h);
    DRYDEM_FOR_REDUCE_SIMD((reduction(max : amax2, vmax2) reduction(+ : ke, bad)), (amax2, vmax2, ke, bad),
                           firstprivate(p, s, dc))
    for (Index i = 0; i < n; ++i) kick_one<true>(p, i, s, grav, true, roll, h, amax2, vmax2, ke, bad, dc);
  } else if (f.drag) {
    DRYDEM_FOR_REDUCE_SIMD((reduction(max : amax2, vmax2) reduction(+ : ke, bad)), (amax2, vmax2, ke, bad),
                           firstprivate(p, s))
    for (Index i = 0; i < n; ++i) kick_one(p, i, s, grav, true, roll, h, amax2, vmax2, ke, bad);
  } else {
    DRYDEM_FOR_REDUCE_SIMD((reduction(max : amax2, vmax2) reduction(+ : ke, bad)), (amax2, vmax2, ke, bad),
                           firstprivate(p, s))
    for (Index i = 0; i < n; ++i) kick_one(p, i, s, grav, false, roll, h, amax2, vmax2, ke, bad);
  }
  KickOut out;
  out.a_max = std::sqrt(from_max_key(amax2));
  out.v_max = std::sqrt(from_max_key(vmax2));
  out.kinetic = ke;
  out.nonfinite = bad;
  return out;
}

void predict_current(ParticleView p) {
  const Index n = p.n;
  DRYDEM_FOR(firstprivate(p))
  for (Index i = 0; i < n; ++i) {
    p.ux[i] = p.vx[i]; p.uy[i] = p.vy[i]; p.uz[i] = p.vz[i];
  }
}

}  // namespace drydem
