// Unit quaternions for rigid-body orientation: Hamilton convention, scalar first,
// q = (w, x, y, z) rotates body-frame vectors into the lab frame: v_lab = R(q) v_body.
//
// Omelyan's quaternion (xi, eta, zeta, chi) of the paper (its eq. 12) is the same rotation
// written as (xi, eta, zeta, chi) = (-y, x, z, w): with it, eq. 12
//   p = (-xi^2 + eta^2 - zeta^2 + chi^2, 2 (zeta chi - xi eta), 2 (eta zeta + xi chi))
// is R(q) e_x, the platelet's in-plane orientation vector (tests/test_platelets.cpp).
#pragma once
#include <cmath>
#include "drydem/offload.hpp"
#include "drydem/vec3.hpp"

namespace drydem {

struct Quat {
  Real w, x, y, z;
};

DRYDEM_INLINE Vec3 rotate(const Quat& q, Vec3 v) {
  // v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
  const Vec3 u{q.x, q.y, q.z};
  const Vec3 t = Real(2) * cross(u, v);
  return v + q.w * t + cross(u, t);
}

DRYDEM_INLINE Vec3 rotate_inverse(const Quat& q, Vec3 v) {
  return rotate(Quat{q.w, -q.x, -q.y, -q.z}, v);
}

// Omelyan's norm-preserving step for dq/dt = (1/2) q (0, omega_body):
//   q' = [(1 - h^2 W^2 / 16) q + (h / 2) q (0, omega)] / (1 + h^2 W^2 / 16),  W = |omega|,
// a rational approximation of the exact rotation, orthogonal for every h (|q'| = |q|).
DRYDEM_INLINE Quat omelyan_rotate(const Quat& q, Vec3 wb, Real h) {
  const Real a = h * h * norm2(wb) / Real(16);
  const Real b = Real(0.5) * h;
  // q * (0, w): (-u.w, q.w w + u x w)
  const Vec3 u{q.x, q.y, q.z};
  const Real pw = -dot(u, wb);
  const Vec3 pv = q.w * wb + cross(u, wb);
  const Real c = (Real(1) - a), inv = Real(1) / (Real(1) + a);
  return Quat{(c * q.w + b * pw) * inv, (c * q.x + b * pv.x) * inv, (c * q.y + b * pv.y) * inv,
              (c * q.z + b * pv.z) * inv};
}

DRYDEM_INLINE Quat normalized(const Quat& q) {
  const Real s = Real(1) / std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return Quat{q.w * s, q.x * s, q.y * s, q.z * s};
}

}  // namespace drydem
