// Rolling friction (Zhou), made stable as MODEL.md section 2 asks.
//
// The printed law t_roll = -mu_roll f_n omega / |omega| with mu_roll = 0.3e-3 m (a lever
// arm 1200 particle radii long) reverses omega every step when applied as an explicit
// torque. Each contact here contributes mu_roll * f_n (f_n > 0) to a per-particle
// resistance limit L; the integrator then lowers |omega| by at most dt L / I per kick and
// never past zero (the rotational analogue of static friction). omega = 0 stays 0.
#pragma once
#include <cmath>
#include "drydem/vec3.hpp"

namespace drydem {

inline Real rolling_limit(Real mu_roll, Real fn) { return fn > Real(0) ? mu_roll * fn : Real(0); }

// Brings w towards rest by at most dw_max (rad/s); never reverses it.
inline Vec3 rolling_stop(Vec3 w, Real dw_max) {
  const Real wn = norm(w);
  if (wn <= dw_max || wn == Real(0)) return Vec3{0, 0, 0};
  return ((wn - dw_max) / wn) * w;
}

}  // namespace drydem
