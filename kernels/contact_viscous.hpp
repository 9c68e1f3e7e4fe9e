// Viscous normal damping (Landau-Lifshitz / Brilliantov form), MODEL.md section 2.
//
//   f_visc = -eta_eff sqrt(R_eff h) (v_ij . n)
// with v_ij = v_i - v_j and n pointing from j to i, so an approaching pair (v_ij . n < 0)
// is pushed apart and a separating one held back. Units: Pa s * m * m/s = N.
// The paper prints eta_eff sqrt(R_eff) h v, which has units N m^0.5 and is not a force;
// this is the dimensionally consistent law it cites.
#pragma once
#include <cmath>
#include "drydem/types.hpp"

namespace drydem {

inline Real viscous_normal_force(Real eta_eff, Real R_eff, Real h, Real vn) {
  return -eta_eff * std::sqrt(R_eff * h) * vn;
}

// Damping coefficient c = df/dv_n, for the time-step bound.
inline Real viscous_coefficient(Real eta_eff, Real R_eff, Real h) {
  return eta_eff * std::sqrt(R_eff * h);
}

// Hertz plus damping at the end of a step, the damping seeing the normal velocity at the
// step's end (docs/model.md section 5). `un` is the prediction from the forces at the step's
// start, u = v(t + dt/2) + dt/2 a(t), which misses how this pair's own force changed during
// the step. The pair adds that change and takes its own damping implicitly:
//
//   vn = un + dt/2 im (f_e(h) - c(h) vn - f_old),   im = 1/m_i + 1/m_j,
//
// f_old being the pair's force at the step's start, rebuilt from the overlap there,
// h_old = h + dt vm (the drift moved the pair at the mid-step velocity vm), and the velocity
// there, 2 vm - un; f_old = 0 where the contact began within the step (h_old <= 0). Signs:
// vn > 0 separates the pair, the returned force pushes it apart. With dt = 0 (an evaluation
// outside a step) or im = 0 (both sides rigid-body constituents, whose inertia is the body's)
// it is the plain damping with un; without damping (eta_eff = 0), Hertz alone at no extra cost.
// Two square roots and a division a contact: about 12 % of the peer scene's step on one core
// (docs/model.md). Taking f_old to first order in dt instead saves one root, but the
// restitution then converges at order 1.4 to 1.7, not 2.
inline Real damped_normal_force(Real E_eff, Real eta_eff, Real R_eff, Real h, Real un, Real vm, Real dt, Real im) {
  // One root serves Hertz and the damping at h (hertz_force, viscous_coefficient).
  const Real s = std::sqrt(R_eff * h);
  const Real fe = Real(2) / Real(3) * E_eff * s * h;
  if (eta_eff == Real(0)) return fe;
  const Real c = eta_eff * s;
  const Real g = Real(0.5) * dt * im;
  // The reciprocal does not wait on the old overlap's root, so the division leaves the chain.
  const Real r = Real(1) / (1 + g * c);
  const Real h_old = h + dt * vm;
  const Real s_old = std::sqrt(h_old > Real(0) ? R_eff * h_old : Real(0));
  const Real f_old = (Real(2) / Real(3) * E_eff * h_old - eta_eff * (2 * vm - un)) * s_old;
  const Real vn = (un + g * (fe - f_old)) * r;
  return fe - c * vn;
}

}  // namespace drydem
