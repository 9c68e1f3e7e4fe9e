// Liquid bridge of Richefeu et al. (2006), MODEL.md section 2. Radians, SI units.
//
//   kappa  = 2 pi gamma cos(theta_s),  R = sqrt(R_i R_j),  r = max(R_i/R_j, R_j/R_i)
//   d_rupt = (1 + theta_s / 2) V_b^(1/3)
//   lambda = 0.9 sqrt(V_b (R_i + R_j) / (2 r R_i R_j))
//   f_LB   = -kappa R                    for delta < 0 (in contact)
//          = -kappa R exp(-delta/lambda)  for 0 <= delta <= d_rupt
//          = 0                            beyond d_rupt
// delta = |r_ij| - R_i - R_j is the surface separation; the force is attractive along n.
#pragma once
#include <cmath>
#include "drydem/types.hpp"
#include "exp_nonpositive.hpp"

namespace drydem {

inline Real bridge_lambda(Real Ri, Real Rj, Real Vb) {
  const Real r = Ri > Rj ? Ri / Rj : Rj / Ri;
  // Ri * Rj first: the same rounding for (i, j) and (j, i), so the force is antisymmetric.
  return Real(0.9) * std::sqrt(Vb * (Ri + Rj) / (Real(2) * r * (Ri * Rj)));
}

// 1 / lambda: the pair term multiplies by it (a division fewer a pair where it is the scene's).
inline Real bridge_inv_lambda(Real Ri, Real Rj, Real Vb) { return Real(1) / bridge_lambda(Ri, Rj, Vb); }

// The pair's prefactor kR = kappa sqrt(R_i R_j): the force at contact.
inline Real bridge_prefactor(Real kappa, Real Ri, Real Rj) { return kappa * std::sqrt(Ri * Rj); }

// Signed normal force on i along n (negative: attraction).
// The same with the pair's prefactor kR and the inverse of its decay length given.
inline Real bridge_force_of(Real kR, Real inv_lambda, Real delta, Real d_rupt) {
  if (delta > d_rupt) return Real(0);
  if (delta < Real(0)) return -kR;
  return -kR * exp_nonpositive(-delta * inv_lambda);   // inline: no call in the pair loop
}

inline Real bridge_force(Real kappa, Real Ri, Real Rj, Real delta, Real Vb, Real d_rupt) {
  if (delta > d_rupt) return Real(0);
  return bridge_force_of(bridge_prefactor(kappa, Ri, Rj), bridge_inv_lambda(Ri, Rj, Vb), delta, d_rupt);
}

}  // namespace drydem
