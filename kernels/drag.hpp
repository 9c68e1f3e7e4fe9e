// Stokes drag f = -6 pi eta R v, integrated exactly over a kick (MODEL.md sections 3-4).
//
// With a constant other acceleration a over a kick of length h, dv/dt = a - v / tau,
// tau = m / (6 pi eta R), has the exact solution
//   v(h) = v e^(-h/tau) + a tau (1 - e^(-h/tau)).
// So the terminal velocity a tau is a fixed point for any h, and the step is not limited
// by tau (about 5.5e-8 s for a 0.25 um alumina sphere in water).
#pragma once
#include <cmath>
#include "drydem/constants.hpp"
#include "drydem/types.hpp"
#include "exp_nonpositive.hpp"

namespace drydem {

// The Stokes drag coefficient 6 pi eta R of a sphere of radius R, N s/m (Real in the kernels,
// double for the host's step bound).
template <class T>
inline T stokes_coefficient(T eta, T R) { return T(6) * T(kPi) * eta * R; }

// Whether height z is above the drying front, in air (else in water).
inline bool above_front(Real z, Real front_z) { return z > front_z; }

// The carrier's viscosity at height z: air above the drying front, water below.
inline Real fluid_viscosity(Real z, Real front_z, Real eta_dry, Real eta_wet) {
  return above_front(z, front_z) ? eta_dry : eta_wet;
}

// A free sphere's drag rate 1/tau = 6 pi eta R / m, with its inverse mass im.
inline Real drag_rate(Real eta, Real R, Real im) { return stokes_coefficient(eta, R) * im; }

// One velocity component after a kick of length h under drag rate gamma, with e = e^(-gamma h)
// and one_minus_e = 1 - e^(-gamma h) given (drag_kick computes them).
inline Real drag_kick_with(Real v, Real a, Real gamma, Real e, Real one_minus_e, Real h) {
  if (gamma <= Real(0)) return v + h * a;
  return v * e + (a / gamma) * one_minus_e;
}

// One velocity component after a kick of length h under drag rate 1/tau = gamma.
inline Real drag_kick(Real v, Real a, Real gamma, Real h) {
  if (gamma <= Real(0)) return v + h * a;
  // e^(-h/tau) and 1 - e^(-h/tau) each computed directly: no cancellation at small or large h.
  // Inline (exp_nonpositive.hpp): the kick loops stay vectors with drag.
  const Real e = exp_nonpositive(-gamma * h);
  const Real one_minus_e = -expm1_nonpositive(-gamma * h);
  return drag_kick_with(v, a, gamma, e, one_minus_e, h);
}

}  // namespace drydem
