// Periodic boundaries in x and y: wrapping into [0, L) and the minimum image.
#pragma once
#include <cmath>
#include "drydem/offload.hpp"
#include "drydem/params.hpp"
#include "drydem/store.hpp"
#include "drydem/vec3.hpp"

namespace drydem {

// x wrapped into [0, L); floor's rounding can leave exactly L, which maps to 0.
DRYDEM_INLINE Real wrap(Real x, Real L) {
  x -= L * std::floor(x / L);
  return x >= L ? x - L : x;
}

// Minimum image of a difference of two wrapped coordinates: one compare instead of a
// rounding division, and exactly antisymmetric in d (so pair forces stay antisymmetric).
DRYDEM_INLINE Real min_image(Real d, Real L, bool periodic) {
  if (!periodic) return d;
  const Real half = Real(0.5) * L;
  return d > half ? d - L : (d < -half ? d + L : d);
}

// Squared displacement of particle i since the last neighbour build.
DRYDEM_INLINE Real displacement2(const ParticleView& p, Index i, const Box& box) {
  const Real dx = min_image(p.x[i] - p.x0[i], box.lx, box.periodic_x);
  const Real dy = min_image(p.y[i] - p.y0[i], box.ly, box.periodic_y);
  const Real dz = p.z[i] - p.z0[i];
  return dx * dx + dy * dy + dz * dz;
}

// How far particle i's squared displacement since the last build passed the square of its half
// skin (p.hs): positive once it moved farther than half its skin.
DRYDEM_INLINE Real skin_excess2(const ParticleView& p, Index i, const Box& box) {
  const Real h = p.hs[i];
  return displacement2(p, i, box) - h * h;
}

}  // namespace drydem
