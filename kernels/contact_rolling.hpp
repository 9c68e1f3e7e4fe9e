// Rolling friction (Zhou), made stable as MODEL.md section 2 asks.
//
// The printed law t_roll = -mu_roll f_n omega / |omega| with mu_roll = 0.3e-3 m (a lever
// arm 1200 particle radii long) reverses omega every step when applied as an explicit
// torque. Each contact here contributes mu_roll * f_n (f_n > 0) to a per-particle
// resistance limit L; the integrator then lowers |omega| by at most dt L / I per kick and
// never past zero (the rotational analogue of static friction). omega = 0 stays 0.
#pragma once
#include <cmath>
#include "drydem/offload.hpp"
#include "drydem/vec3.hpp"

namespace drydem {

inline Real rolling_limit(Real mu_roll, Real fn) { return fn > Real(0) ? mu_roll * fn : Real(0); }

// Brings w towards rest by at most dw_max (rad/s); never reverses it. In components and with
// selects, not an early return: a float build's vectorizer takes no choice between two Vec3s
// in the kick loops.
DRYDEM_INLINE void rolling_stop(Real& wx, Real& wy, Real& wz, Real dw_max) {
  const Real wn = std::sqrt(wx * wx + wy * wy + wz * wz);
  const bool stop = wn <= dw_max || wn == Real(0);
  const Real f = (wn - dw_max) / wn;
  wx = stop ? Real(0) : f * wx;
  wy = stop ? Real(0) : f * wy;
  wz = stop ? Real(0) : f * wz;
}

DRYDEM_INLINE Vec3 rolling_stop(Vec3 w, Real dw_max) {
  rolling_stop(w.x, w.y, w.z, dw_max);
  return w;
}

}  // namespace drydem
