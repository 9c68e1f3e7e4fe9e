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

}  // namespace drydem
