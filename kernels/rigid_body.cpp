// rigid_body: platelets as rigid bodies of DEM particles. rigid_reduce sums constituent
// forces to bodies; body_kick_drift / body_kick integrate the centre of mass by velocity
// Verlet and the orientation by Omelyan's quaternion scheme; place_constituents puts the
// constituents where the body pose says.
#include <cmath>
#include <vector>
#include "drag.hpp"
#include "drydem/offload.hpp"
#include "kernels.hpp"
#include "periodic.hpp"
#include "quaternion.hpp"

namespace drydem {
namespace {

DRYDEM_INLINE Quat body_q(const BodyView& b, Index k) { return Quat{b.qw[k], b.qx[k], b.qy[k], b.qz[k]}; }

// Angular velocity in the body frame from the lab angular momentum.
DRYDEM_INLINE Vec3 omega_body(const BodyView& b, Index k, const Quat& q, Vec3 L) {
  const Vec3 lb = rotate_inverse(q, L);
  return Vec3{lb.x / b.ix[k], lb.y / b.iy[k], lb.z / b.iz[k]};
}


// The body's acceleration F/M (+ g): the half kicks' and the prediction's.
DRYDEM_INLINE Vec3 body_accel(const BodyView& b, Index k, const StepParams& s, bool gravity) {
  const Real im = b.inv_mass[k];
  Vec3 a{b.fx[k] * im, b.fy[k] * im, b.fz[k] * im};
  if (gravity) { a.x += s.gx; a.y += s.gy; a.z += s.gz; }
  return a;
}

DRYDEM_INLINE void body_half_kick(const BodyView& b, Index k, const StepParams& s, bool gravity, bool rolling, Real h) {
  const Vec3 a = body_accel(b, k, s, gravity);
  b.vx[k] += h * a.x; b.vy[k] += h * a.y; b.vz[k] += h * a.z;
  Vec3 L{b.lx[k] + h * b.tx[k], b.ly[k] + h * b.ty[k], b.lz[k] + h * b.tz[k]};
  if (rolling && b.roll[k] > Real(0)) {
    // Rolling resistance (MODEL.md): an angular impulse s along -omega/|omega|, at most
    // h * limit, and never more than takes omega's component along its own direction to 0
    // (s_stop = |omega| / (u . I^-1 u), u = omega/|omega|): it can stop, never reverse.
    const Quat q = body_q(b, k);
    const Vec3 w = rotate(q, omega_body(b, k, q, L));
    const Real wn = norm(w);
    if (wn > Real(0)) {
      const Vec3 u = (Real(1) / wn) * w;
      const Vec3 ub = rotate_inverse(q, u);
      const Real denom = ub.x * ub.x / b.ix[k] + ub.y * ub.y / b.iy[k] + ub.z * ub.z / b.iz[k];
      const Real s_stop = wn / denom, s_max = h * b.roll[k];
      L -= (s_max < s_stop ? s_max : s_stop) * u;
    }
  }
  b.lx[k] = L.x; b.ly[k] = L.y; b.lz[k] = L.z;
}

}  // namespace

void rigid_reduce(Features f, ParticleView p, BodyView b, StepParams s) {
  const Index nb = b.n;
  const bool drag = f.drag;
  DRYDEM_FOR(firstprivate(p, b, s))
  for (Index k = 0; k < nb; ++k) {
    const Quat q = body_q(b, k);
    Vec3 F{0, 0, 0}, T{0, 0, 0};
    Real L = 0;
    for (Index m = b.member_start[k]; m < b.member_start[k + 1]; ++m) {
      const Index i = b.members[m];
      Vec3 fi{p.fx[i], p.fy[i], p.fz[i]};
      if (drag) {
        // Stokes drag on each constituent at its own (predicted) velocity: also a torque on the body.
        const Real c = stokes_coefficient(fluid_viscosity(p.z[i], s.front_z, s.eta_dry, s.eta_wet), p.radius[i]);
        fi -= c * Vec3{p.ux[i], p.uy[i], p.uz[i]};
      }
      const Vec3 d = rotate(q, Vec3{p.ox[i], p.oy[i], p.oz[i]});
      F += fi;
      T += cross(d, fi) + Vec3{p.tx[i], p.ty[i], p.tz[i]};
      L += p.roll[i];
    }
    b.fx[k] = F.x; b.fy[k] = F.y; b.fz[k] = F.z;
    b.tx[k] = T.x; b.ty[k] = T.y; b.tz[k] = T.z;
    b.roll[k] = L;
  }
}

void body_kick_drift(Features f, BodyView b, Box box, StepParams s) {
  const Index nb = b.n;
  const Real h = Real(0.5) * s.dt, dt = s.dt;
  const bool grav = f.gravity, roll = f.rolling;
  DRYDEM_FOR(firstprivate(b, box, s))
  for (Index k = 0; k < nb; ++k) {
    body_half_kick(b, k, s, grav, roll, h);
    Real x = b.x[k] + dt * b.vx[k], y = b.y[k] + dt * b.vy[k];
    if (box.periodic_x) x = wrap(x, box.lx);
    if (box.periodic_y) y = wrap(y, box.ly);
    b.x[k] = x; b.y[k] = y;
    b.z[k] += dt * b.vz[k];
    // Orientation: Omelyan's step with the body-frame angular velocity at mid-step, found by
    // fixed-point iteration (L is constant during the drift; three passes converge to
    // rounding for |omega| dt < 0.1).
    const Quat q0 = body_q(b, k);
    const Vec3 L{b.lx[k], b.ly[k], b.lz[k]};
    Vec3 wb = omega_body(b, k, q0, L);
    for (int it = 0; it < 3; ++it) {
      const Quat qm = omelyan_rotate(q0, wb, h);
      wb = omega_body(b, k, qm, L);
    }
    const Quat q1 = normalized(omelyan_rotate(q0, wb, dt));
    b.qw[k] = q1.w; b.qx[k] = q1.x; b.qy[k] = q1.y; b.qz[k] = q1.z;
  }
}

KickOut body_kick(Features f, BodyView b, StepParams s) {
  const Index nb = b.n;
  const Real h = Real(0.5) * s.dt;
  const bool grav = f.gravity, roll = f.rolling;
  Real amax2 = 0, vmax = 0, ke = 0;
  Index bad = 0;
  DRYDEM_FOR_REDUCE((reduction(max : amax2, vmax) reduction(+ : ke, bad)), (amax2, vmax, ke, bad),
                    firstprivate(b, s))
  for (Index k = 0; k < nb; ++k) {
    body_half_kick(b, k, s, grav, roll, h);
    const Real im = b.inv_mass[k];
    const Vec3 acc = body_accel(b, k, s, grav);
    const Quat q = body_q(b, k);
    const Vec3 L{b.lx[k], b.ly[k], b.lz[k]};
    const Vec3 w = rotate(q, omega_body(b, k, q, L));
    const Real v2 = b.vx[k] * b.vx[k] + b.vy[k] * b.vy[k] + b.vz[k] * b.vz[k];
    const Real a2 = norm2(acc);
    // The fastest constituent moves at most |v| + |omega| r_max.
    const Real vc = std::sqrt(v2) + norm(w) * b.rmax[k];
    amax2 = a2 > amax2 ? a2 : amax2;
    vmax = vc > vmax ? vc : vmax;
    ke += Real(0.5) * (v2 / im + dot(w, L));
    if (!(std::isfinite(a2) && std::isfinite(vc) && std::isfinite(b.x[k]) && std::isfinite(b.z[k]) &&
          std::isfinite(q.w)))
      bad += 1;
  }
  KickOut out;
  out.a_max = std::sqrt(amax2);
  out.v_max = vmax;
  out.kinetic = ke;
  out.nonfinite = bad;
  return out;
}

namespace {

// What a body gives each of its constituents at placing: its spin w, the velocity v_b + h a its
// prediction starts from, and the predicted spin under the step's start torque. The same
// expressions for every constituent, so the same bits whether computed once a body or for
// each constituent.
struct BodyMotion {
  Vec3 w, vu, wu;
};

DRYDEM_INLINE BodyMotion body_motion(const BodyView& b, Index k, const StepParams& s, bool grav, Real h) {
  const Quat q = body_q(b, k);
  const Vec3 L{b.lx[k], b.ly[k], b.lz[k]};
  BodyMotion m;
  m.w = rotate(q, omega_body(b, k, q, L));
  const Vec3 a = body_accel(b, k, s, grav);
  const Vec3 Lu{L.x + h * b.tx[k], L.y + h * b.ty[k], L.z + h * b.tz[k]};
  m.vu = Vec3{b.vx[k], b.vy[k], b.vz[k]} + h * a;
  m.wu = rotate(q, omega_body(b, k, q, Lu));
  return m;
}

// Constituent i of body k placed by the body's pose and motion; returns how far its squared
// displacement since the last build passed its half skin's square (skin_excess2).
DRYDEM_INLINE Real place_one(const ParticleView& p, const BodyView& b, Index i, BodyId k, const BodyMotion& m,
                             const Box& box) {
  const Quat q = body_q(b, k);
  const Vec3 d = rotate(q, Vec3{p.ox[i], p.oy[i], p.oz[i]});
  Real x = b.x[k] + d.x, y = b.y[k] + d.y;
  if (box.periodic_x) x = wrap(x, box.lx);
  if (box.periodic_y) y = wrap(y, box.ly);
  p.x[i] = x; p.y[i] = y; p.z[i] = b.z[k] + d.z;
  const Vec3 vb{b.vx[k], b.vy[k], b.vz[k]};
  const Vec3 v = vb + cross(m.w, d);
  p.vx[i] = v.x; p.vy[i] = v.y; p.vz[i] = v.z;
  p.wx[i] = m.w.x; p.wy[i] = m.w.y; p.wz[i] = m.w.z;
  // The prediction: a second half kick under the forces and torque of the step's start
  // (the rolling stop left out: it acts on the spin, which the damping does not see).
  const Vec3 u = m.vu + cross(m.wu, d);
  p.ux[i] = u.x; p.uy[i] = u.y; p.uz[i] = u.z;
  return skin_excess2(p, i, box);
}

}  // namespace

Real place_constituents(Features f, ParticleView p, BodyView b, Box box, StepParams s) {
  const Index n = p.n;
  const Real h = Real(0.5) * s.dt;
  const bool grav = f.gravity;
  Real disp2 = 0;
#if defined(DRYDEM_OFFLOAD)
  // A device thread a particle: each computes its body's motion.
  DRYDEM_FOR_REDUCE((reduction(max : disp2)), (disp2), firstprivate(p, b, box, s))
  for (Index i = 0; i < n; ++i) {
    const BodyId k = p.body[i];
    if (k < 0) continue;
    const Real d2 = place_one(p, b, i, k, body_motion(b, k, s, grav, h), box);
    disp2 = d2 > disp2 ? d2 : disp2;
  }
#else
  // The host computes each body's motion once (four of a constituent's five rotations and all
  // its divisions), then places the constituents in the particles' order, each thread the
  // share of them its integrator loops have.
  std::vector<BodyMotion> motion(static_cast<std::size_t>(b.n));
  BodyMotion* mo = motion.data();
  const Index nb = b.n;
#pragma omp parallel firstprivate(p, b, box, s, mo) reduction(max : disp2)
  {
#pragma omp for schedule(static)
    for (Index k = 0; k < nb; ++k) mo[k] = body_motion(b, k, s, grav, h);
#pragma omp for schedule(static)
    for (Index i = 0; i < n; ++i) {
      const BodyId k = p.body[i];
      if (k < 0) continue;
      const Real d2 = place_one(p, b, i, k, mo[k], box);
      disp2 = d2 > disp2 ? d2 : disp2;
    }
  }
#endif
  return disp2;
}

}  // namespace drydem
