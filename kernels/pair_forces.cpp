// pair_forces: one thread per DEM particle over its full neighbour list; forces and torques
// accumulate in registers and are written once (no atomics). The contact laws are the
// evaluators in contact_*.hpp; which of them run is fixed at compile time per variant.
#include <cmath>
#include "contact_bridge.hpp"
#include "contact_friction.hpp"
#include "contact_hertz.hpp"
#include "contact_rolling.hpp"
#include "contact_viscous.hpp"
#include "drydem/offload.hpp"
#include "drydem/vec3.hpp"
#include "kernels.hpp"

namespace drydem {
namespace {

inline Real min_image(Real d, Real L, bool periodic) {
  return periodic ? d - L * std::rint(d / L) : d;
}

template <bool kFriction, bool kRolling, bool kBridges, bool kWall>
PairOut pair_kernel(ParticleView p, NeighborView nl, Box box, ContactParams c, StepParams s) {
  const Index n = p.n;
  Real hmax = 0;
  Index contacts = 0;
  DRYDEM_FOR_REDUCE((reduction(max : hmax) reduction(+ : contacts)), (hmax, contacts),
                    firstprivate(p, nl, box, c, s))
  for (Index i = 0; i < n; ++i) {
    const Vec3 ri{p.x[i], p.y[i], p.z[i]};
    const Vec3 vi{p.vx[i], p.vy[i], p.vz[i]};
    const Vec3 wi{p.wx[i], p.wy[i], p.wz[i]};
    const Real Ri = p.radius[i];
    const bool dry_i = ri.z > s.front_z;
    Vec3 F{0, 0, 0}, T{0, 0, 0};
    Real L = 0;
    const Index cnt = nl.count[i] < nl.max_nb ? nl.count[i] : nl.max_nb;
    for (Index k = 0; k < cnt; ++k) {
      const Index slot = k * n + i;
      const Index j = nl.nbr[slot];
      const Vec3 d{min_image(ri.x - p.x[j], box.lx, box.periodic_x),
                   min_image(ri.y - p.y[j], box.ly, box.periodic_y), ri.z - p.z[j]};
      const Real Rj = p.radius[j];
      const Real sum = Ri + Rj;
      const Real reach = kBridges ? sum + c.d_rupt : sum;
      const Real d2 = norm2(d);
      if (d2 >= reach * reach) {
        if (kFriction) { nl.zx[slot] = 0; nl.zy[slot] = 0; nl.zz[slot] = 0; }
        if (kBridges) nl.flag[slot] = 0;
        continue;
      }
      const Real dist = std::sqrt(d2);
      // Coincident centres: a defined normal, opposite for (i, j) and (j, i).
      const Vec3 nrm = dist > Real(0) ? (Real(1) / dist) * d
                                      : Vec3{0, 0, i < j ? Real(1) : Real(-1)};
      const Real h = sum - dist;
      Real fn_total = 0;
      if (h > Real(0)) {
        const Real Reff = Ri * Rj / sum;
        const Vec3 vj{p.vx[j], p.vy[j], p.vz[j]};
        const Real fn = hertz_force(c.E_eff, Reff, h) +
                        viscous_normal_force(c.eta_contact, Reff, h, dot(vi - vj, nrm));
        fn_total = fn;
        ++contacts;
        const Real ratio = h / (Ri < Rj ? Ri : Rj);
        hmax = ratio > hmax ? ratio : hmax;
        if (kFriction) {
          const Vec3 wj{p.wx[j], p.wy[j], p.wz[j]};
          const Vec3 li = -(Ri - Real(0.5) * h) * nrm;
          const Vec3 lj = (Rj - Real(0.5) * h) * nrm;
          const Vec3 vc = (vi + cross(wi, li)) - (vj + cross(wj, lj));
          const Vec3 vt = vc - dot(vc, nrm) * nrm;
          Vec3 zeta{nl.zx[slot], nl.zy[slot], nl.zz[slot]};
          const Vec3 ft = tangential_spring(zeta, nrm, vt, tangential_stiffness(c.G_eff, Reff, h),
                                            fn, c.mu_coulomb, s.dt);
          nl.zx[slot] = zeta.x; nl.zy[slot] = zeta.y; nl.zz[slot] = zeta.z;
          F += ft;
          T += cross(li, ft);
        }
        if (kRolling) L += rolling_limit(c.mu_roll, fn);
      } else if (kFriction) {
        nl.zx[slot] = 0; nl.zy[slot] = 0; nl.zz[slot] = 0;   // contact lost: spring deleted
      }
      if (kBridges && dry_i && p.z[j] > s.front_z) {
        const Real delta = -h;
        bool active = true;
        if (c.bridge_needs_contact) {
          std::uint8_t fl = nl.flag[slot];
          if (h > Real(0)) fl = 1;
          if (delta > c.d_rupt) fl = 0;
          nl.flag[slot] = fl;
          active = fl != 0;
        }
        if (active) fn_total += bridge_force(c.kappa, Ri, Rj, delta, c.bridge_volume, c.d_rupt);
      }
      F += fn_total * nrm;
    }
    if (kWall) {
      // The printing plate at z = 0: a flat of infinite radius, R_eff = R_i, at rest.
      const Real h = Ri - ri.z;
      if (h > Real(0)) {
        const Vec3 nrm{0, 0, 1};
        const Real fn = hertz_force(c.E_eff, Ri, h) + viscous_normal_force(c.eta_contact, Ri, h, vi.z);
        F.z += fn;
        const Real ratio = h / Ri;
        hmax = ratio > hmax ? ratio : hmax;
        if (kFriction) {
          const Vec3 li = -(Ri - Real(0.5) * h) * nrm;
          const Vec3 vc = vi + cross(wi, li);
          const Vec3 vt = vc - dot(vc, nrm) * nrm;
          Vec3 zeta{p.wzx[i], p.wzy[i], p.wzz[i]};
          const Vec3 ft = tangential_spring(zeta, nrm, vt, tangential_stiffness(c.G_eff, Ri, h), fn,
                                            c.mu_coulomb, s.dt);
          p.wzx[i] = zeta.x; p.wzy[i] = zeta.y; p.wzz[i] = zeta.z;
          F += ft;
          T += cross(li, ft);
        }
        if (kRolling) L += rolling_limit(c.mu_roll, fn);
      } else if (kFriction) {
        p.wzx[i] = 0; p.wzy[i] = 0; p.wzz[i] = 0;
      }
    }
    p.fx[i] = F.x; p.fy[i] = F.y; p.fz[i] = F.z;
    p.tx[i] = T.x; p.ty[i] = T.y; p.tz[i] = T.z;
    p.roll[i] = L;
  }
  PairOut out;
  out.max_overlap_ratio = hmax;
  out.contacts = contacts;
  return out;
}

using PairFn = PairOut (*)(ParticleView, NeighborView, Box, ContactParams, StepParams);

template <int kMask>
constexpr PairFn variant() {
  return &pair_kernel<(kMask & 1) != 0, (kMask & 2) != 0, (kMask & 4) != 0, (kMask & 8) != 0>;
}

}  // namespace

PairOut pair_forces(Features f, ParticleView p, NeighborView nl, Box box, ContactParams c,
                    StepParams s) {
  static constexpr PairFn table[16] = {
      variant<0>(),  variant<1>(),  variant<2>(),  variant<3>(),  variant<4>(),  variant<5>(),
      variant<6>(),  variant<7>(),  variant<8>(),  variant<9>(),  variant<10>(), variant<11>(),
      variant<12>(), variant<13>(), variant<14>(), variant<15>()};
  const int mask = (f.friction ? 1 : 0) | (f.rolling ? 2 : 0) | (f.bridges ? 4 : 0) | (f.wall ? 8 : 0);
  return table[mask](p, nl, box, c, s);
}

}  // namespace drydem
