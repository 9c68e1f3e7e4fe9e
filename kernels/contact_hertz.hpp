// Hertz repulsion of two elastic spheres (MODEL.md section 2).
//
//   f_rep = (2/3) E_eff sqrt(R_eff) h^(3/2),   E_eff = E / (1 - nu^2),
//   R_eff = R_i R_j / (R_i + R_j),  h = R_i + R_j - |r_ij| > 0 the overlap.
// Units: Pa, m -> N. Against the plate R_eff = R_i (a flat of infinite radius).
// The normal stiffness df/dh = E_eff sqrt(R_eff h) sets the contact time (time step).
#pragma once
#include <cmath>
#include "drydem/types.hpp"

namespace drydem {

inline Real hertz_force(Real E_eff, Real R_eff, Real h) {
  return Real(2) / Real(3) * E_eff * std::sqrt(R_eff * h) * h;
}

inline Real hertz_stiffness(Real E_eff, Real R_eff, Real h) {
  return E_eff * std::sqrt(R_eff * h);
}

}  // namespace drydem
