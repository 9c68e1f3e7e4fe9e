// Sliding friction: a tangential spring with a Coulomb limit (Luding's scheme,
// Hertz-Mindlin-Deresiewicz stiffness after Di Renzo), MODEL.md section 2.
//
//   k_t = (8/3) G_eff sqrt(R_eff h),   G_eff = E / (2 (1 + nu))
//   f_t = -min(k_t |zeta|, mu max(f_n, 0)) zeta / |zeta|
// Each step the stored spring zeta is first turned into the current tangent plane
// (keeping its length, so a rotating pair does not lose or gain elastic energy), then
// stretched by the tangential contact velocity times dt. When k_t |zeta| exceeds the
// Coulomb limit the pair slides and zeta is shortened so that k_t |zeta| equals it.
// Every operation flips sign with (n, v_t, zeta) -> -(n, v_t, zeta), so the springs of
// (i, j) and (j, i) in a full list stay exact negatives: Newton's third law to the bit.
#pragma once
#include <cmath>
#include "drydem/offload.hpp"
#include "drydem/vec3.hpp"

namespace drydem {

inline Real tangential_stiffness(Real G_eff, Real R_eff, Real h) {
  return Real(8) / Real(3) * G_eff * std::sqrt(R_eff * h);
}

// Turns a stored tangential vector (a spring, a bond's shear or bending) into the plane normal to
// the current n, keeping its length.
// One root of the squared ratio instead of a root of each length and their ratio; the new
// squared length is the old less the square of the normal part (|n| = 1), which does not wait
// for the turned vector.
DRYDEM_INLINE Vec3 into_tangent_plane(Vec3 v, Vec3 n) {
  const Real len0sq = norm2(v);
  const Real vn = dot(v, n);
  const Real len1sq = len0sq - vn * vn;
  v = v - vn * n;
  return len1sq > Real(0) ? std::sqrt(len0sq / len1sq) * v : v;
}

// Updates zeta in place and returns the tangential force on i.
DRYDEM_INLINE Vec3 tangential_spring(Vec3& zeta, Vec3 n, Vec3 vt, Real kt, Real fn, Real mu, Real dt) {
  zeta = into_tangent_plane(zeta, n);
  zeta += dt * vt;
  Vec3 ft = -kt * zeta;
  const Real limit = mu * (fn > Real(0) ? fn : Real(0));
  // Compared squared: a sticking contact, the common case, takes no root here, and the test
  // does not wait on one (the pair kernel is bound by the latency of its longest chain).
  const Real fmag2 = norm2(ft);
  if (fmag2 > limit * limit) {
    // Sliding: force at the Coulomb limit, spring shortened to match it.
    const Real fmag = std::sqrt(fmag2);
    const Real s = limit / fmag;   // fmag > limit >= 0
    ft = s * ft;
    zeta = s * zeta;
  }
  return ft;
}

}  // namespace drydem
