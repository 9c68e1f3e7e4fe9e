// pair_forces: the contact and bridge forces of every neighbour pair plus the plate.
//
// Device (and host, by choice): one thread per DEM particle over its full neighbour list;
// forces and torques accumulate in registers and are written once (no atomics).
// Host only: a half list (each pair once) with per-thread force buffers summed at the end,
// about half the work on a CPU. Both run the one traversal, particle_pairs, which differs only
// in what a pair gives its other particle; it calls the per-pair function, which calls the
// evaluators in contact_*.hpp. Which terms run is fixed at compile time per variant.
#include <omp.h>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>
#include "contact_binder.hpp"
#include "contact_bridge.hpp"
#include "contact_friction.hpp"
#include "contact_hertz.hpp"
#include "contact_rolling.hpp"
#include "contact_viscous.hpp"
#include "drydem/offload.hpp"
#include "drydem/vec3.hpp"
#include "kernels.hpp"
#include "max_key.hpp"
#include "periodic.hpp"

namespace drydem {
namespace {


struct PairTerm {
  Vec3 f{0, 0, 0};    // force on i (j gets -f)
  Vec3 ti{0, 0, 0};   // torque on i
  Vec3 tj{0, 0, 0};   // torque on j
  Real roll = 0;      // rolling resistance both particles gain
  Real h = 0;         // overlap (0 without contact)
  Real rmin = 1;      // the smaller radius (the overlap ratio is h / rmin)
  Index bond = 0;     // 1: an intact binder bond
  Index broke = 0;    // 1: the bond broke in this evaluation
  Real bond_L = kNoBondLength;   // an intact bond's rest length / min(R_i, R_j)
};

struct Particle {
  Vec3 r, v, u, w;   // u: the velocity predicted to the step's end (the damping's)
  Real R;
  Real im;           // pair_inv_mass
  bool dry;
};

// The inverse mass a contact's damping correction sees: 0 for a platelet constituent, whose
// inertia is its body's (contact_viscous.hpp, damped_normal_force).
DRYDEM_INLINE Real pair_inv_mass(const ParticleView& p, Index i) {
  return p.body[i] >= 0 ? Real(0) : p.inv_mass[i];
}

DRYDEM_INLINE Particle load(const ParticleView& p, Index i, Real front_z) {
  Particle q;
  q.r = Vec3{p.x[i], p.y[i], p.z[i]};
  q.v = Vec3{p.vx[i], p.vy[i], p.vz[i]};
  q.u = Vec3{p.ux[i], p.uy[i], p.uz[i]};
  q.w = Vec3{p.wx[i], p.wy[i], p.wz[i]};
  q.R = p.radius[i];
  q.im = pair_inv_mass(p, i);
  q.dry = q.r.z > front_z;
  return q;
}

// The point between i and j where a tangential spring or a bond acts, the middle of their overlap
// (or gap h < 0): branch vectors from each centre, and its tangential velocity, i's side against
// j's (v_c = v_i + w_i x l_i - v_j - w_j x l_j, less its normal part).
// With l_i = -a_i n and l_j = a_j n (a_i = R_i - h/2, a_j = R_j - h/2) the spins add nothing
// normal, so v_t = v_ij - (v_ij . n) n - (a_i w_i + a_j w_j) x n: one cross product, exactly
// antisymmetric under i <-> j as before.
struct ContactPoint {
  Vec3 li, lj, vt;
  Real ai, aj;   // |l_i|, |l_j|
};
// vj: j's velocity and vm: (v_i - v_j) . n, which the caller has.
DRYDEM_INLINE ContactPoint contact_point(const ParticleView& p, Index j, const Particle& a, Real Rj, const Vec3& nrm,
                                         Real h, const Vec3& vj, Real vm) {
  ContactPoint q;
  const Vec3 wj{p.wx[j], p.wy[j], p.wz[j]};
  q.ai = a.R - Real(0.5) * h;
  q.aj = Rj - Real(0.5) * h;
  q.li = -q.ai * nrm;
  q.lj = q.aj * nrm;
  q.vt = ((a.v - vj) - vm * nrm) - cross(q.ai * a.w + q.aj * wj, nrm);
  return q;
}

// A binder bond of the pair in `slot`: formed where the pair qualifies (both dried, the gap
// below the reach; at drying, only at the step the later of them dried), else advanced, and
// broken beyond its strength. Adds its force and torques to `out`.
DRYDEM_INLINE void binder_term(PairTerm& out, const ParticleView& p, const NeighborView& nl, Index slot, Index j,
                               const Particle& a, Real dist, const Vec3& nrm, Real h,
                               const ContactParams& c, const StepParams& s) {
  std::uint8_t fl = nl.flag[slot];
  const Real Rj = p.radius[j];
  const Real Rmin = a.R < Rj ? a.R : Rj;
  if (fl & kFlagBond) {
    Bond b;
    b.L = nl.bl[slot];
    b.s = Vec3{nl.bsx[slot], nl.bsy[slot], nl.bsz[slot]};
    b.phi = Vec3{nl.bpx[slot], nl.bpy[slot], nl.bpz[slot]};
    b.twist = nl.btw[slot];
    const Vec3 wj{p.wx[j], p.wy[j], p.wz[j]};
    const Vec3 uj{p.ux[j], p.uy[j], p.uz[j]};
    const Vec3 vj{p.vx[j], p.vy[j], p.vz[j]};
    const ContactPoint q = contact_point(p, j, a, Rj, nrm, h, vj, dot(a.v - vj, nrm));
    const BondTerm t = bond_term(b, c.binder, c.binder.radius_ratio * Rmin, dist, nrm, q.li, q.lj, q.vt, a.w - wj,
                                 Real(0.5) * dot(a.w + wj, nrm), dot(a.u - uj, nrm), s.dt);
    if (t.broken) {
      fl = std::uint8_t((fl & ~kFlagBond) | kFlagBondBroken);
      out.broke = 1;
    } else {
      if (s.dt > Real(0)) {   // an evaluation (dt = 0) does not advance the bond's deformation
        nl.bsx[slot] = b.s.x; nl.bsy[slot] = b.s.y; nl.bsz[slot] = b.s.z;
        nl.bpx[slot] = b.phi.x; nl.bpy[slot] = b.phi.y; nl.bpz[slot] = b.phi.z;
        nl.btw[slot] = b.twist;
      }
      out.f += t.f;
      out.ti += t.ti;
      out.tj += t.tj;
      out.bond = 1;
      out.bond_L = b.L / Rmin;
    }
    nl.flag[slot] = fl;
    return;
  }
  if (fl & (kFlagBondBroken | kFlagBondDecided)) return;
  const Real zj = p.z[j];
  const Real zlow = a.r.z < zj ? a.r.z : zj;
  if (!(zlow > s.front_z)) return;   // not both dried
  // At drying the pair decides once, at its first evaluation with both dried: it bonds if the
  // later of the two dried within this step (the start counts as the drying of what starts dry).
  const bool now = c.binder.on_approach || zlow - s.front_z <= s.dry_window;
  if (!c.binder.on_approach) fl = std::uint8_t(fl | kFlagBondDecided);
  if (now && -h < c.binder.reach) {
    fl = std::uint8_t(fl | kFlagBond);
    nl.bl[slot] = dist;
    nl.bsx[slot] = 0; nl.bsy[slot] = 0; nl.bsz[slot] = 0;
    nl.bpx[slot] = 0; nl.bpy[slot] = 0; nl.bpz[slot] = 0;
    nl.btw[slot] = 0;
    out.bond = 1;
    out.bond_L = dist / Rmin;
  }
  nl.flag[slot] = fl;
}

// The interaction of i with j through the history in `slot`. Every quantity flips sign
// exactly under i <-> j, so evaluating (j, i) gives the exact negative force.
// kVector: a CPU's vector loop runs the pair, four at a time (particle_pairs), so nothing
// branches: every listed pair runs the same operations and what applies is selected. Else a
// pair out of reach returns at once, and one out of contact skips the contact terms. Either
// way a pair gets the same force to the bit.
// kOne: a scene of one radius, c.r1 (the host's vector loop only): j's radius, the effective
// radius and the bridge's constants are the scene's, computed once as the general path computes
// them, so such a pair skips a load, two roots and four divisions for the same bits.
// kApart (the vector loop's pairs past those that touched at the last pass): the contact terms
// are left out, the spring is cleared as the vector term clears it, and out.h is the raw
// overlap R_i + R_j - d. A pair out of contact gets the vector term's force, spring and flags
// to the bit; one that touches after all (out.h > 0) keeps its spring and flags for the vector
// term, which the caller then runs on it (particle_pairs).
template <bool kFriction, bool kRolling, bool kBridges, bool kBinder, bool kVector, bool kOne = false,
          bool kApart = false>
DRYDEM_INLINE PairTerm pair_term(const ParticleView& p, const NeighborView& nl, Index slot, Index i, Index j,
                                 const Particle& a, const Box& box, const ContactParams& c, const StepParams& s) {
  static_assert(!(kVector && kBinder), "a bond's term branches: the binder runs the scalar loop");
  static_assert(kVector || !kApart, "a pair out of contact is left out of the contact terms in the vector loop");
  PairTerm out;
  const Vec3 d{min_image(a.r.x - p.x[j], box.lx, box.periodic_x),
               min_image(a.r.y - p.y[j], box.ly, box.periodic_y), a.r.z - p.z[j]};
  const Real Rj = kOne ? c.r1 : p.radius[j];
  const Real sum = a.R + Rj;
  const Real reach = kBinder ? sum + c.pair_reach : kBridges ? sum + c.d_rupt : sum;
  const Real d2 = norm2(d);
  // An intact bond acts at any distance (it breaks before it leaves the neighbour list).
  if (!kVector && d2 >= reach * reach && !(kBinder && (nl.flag[slot] & kFlagBond))) {
    // Out of range: a spring or bridge left from an earlier contact is deleted.
    if (kFriction && (nl.zx[slot] != 0 || nl.zy[slot] != 0 || nl.zz[slot] != 0)) {
      nl.zx[slot] = 0; nl.zy[slot] = 0; nl.zz[slot] = 0;
    }
    if (kBridges && (nl.flag[slot] & kFlagBridge)) nl.flag[slot] = std::uint8_t(nl.flag[slot] & ~kFlagBridge);
    return out;
  }
  const Real dist = std::sqrt(d2);
  // 1/dist as dist / d2: the division runs beside the root instead of after it. The relative
  // velocities' components along d, too, are formed beside the root, and scaled by 1/dist
  // after it: the kernel is bound by the latency of the chain from d2 to the Coulomb test.
  // Coincident centres: a defined normal, opposite for (i, j) and (j, i).
  const Vec3 vj{p.vx[j], p.vy[j], p.vz[j]};
  const Vec3 uj{p.ux[j], p.uy[j], p.uz[j]};
  const Real vd = dot(a.v - vj, d), ud = dot(a.u - uj, d);
  const Real inv = dist * (Real(1) / d2);
  const bool apart = d2 > Real(0);
  const Vec3 nrm = apart ? inv * d : Vec3{0, 0, i < j ? Real(1) : Real(-1)};
  const Real h = sum - dist;
  // A vector runs the contact terms for every pair, out of contact on a zero overlap (no root
  // of a negative), and selects zero; the scalar loop (a device, the binder) skips them there.
  const bool touch = !kApart && h > Real(0);
  Real fn = 0;
  if ((kVector && !kApart) || touch) {
    const Real hc = touch ? h : Real(0);
    const Real Reff = kOne ? c.reff1 : a.R * Rj / sum;
    const Real im = a.im + pair_inv_mass(p, j);
    const Real vm = apart ? vd * inv : dot(a.v - vj, nrm);
    const Real un = apart ? ud * inv : dot(a.u - uj, nrm);
    const Real fn_c = damped_normal_force(c.E_eff, c.eta_contact, Reff, hc, un, vm, s.dt, im);
    fn = touch ? fn_c : Real(0);
    out.h = hc;
    out.rmin = touch ? (kOne ? c.r1 : a.R < Rj ? a.R : Rj) : Real(1);
    if (kFriction) {
      // A contact's spring turns and grows; one lost or out of reach is deleted.
      const ContactPoint q = contact_point(p, j, a, Rj, nrm, hc, vj, vm);
      Vec3 zeta{nl.zx[slot], nl.zy[slot], nl.zz[slot]};
      const Vec3 ft = tangential_spring(zeta, nrm, q.vt, tangential_stiffness(c.G_eff, Reff, hc), fn, c.mu_coulomb, s.dt);
      nl.zx[slot] = touch ? zeta.x : Real(0);
      nl.zy[slot] = touch ? zeta.y : Real(0);
      nl.zz[slot] = touch ? zeta.z : Real(0);
      // l_i x f_t and l_j x (-f_t), both along n x f_t.
      const Vec3 nf = cross(nrm, ft);
      const Vec3 zero{0, 0, 0};
      out.f = touch ? ft : zero;
      out.ti = touch ? -q.ai * nf : zero;
      out.tj = touch ? -q.aj * nf : zero;
    }
  } else if (kFriction && kApart) {
    const bool keep = h > Real(0);
    nl.zx[slot] = keep ? nl.zx[slot] : Real(0);
    nl.zy[slot] = keep ? nl.zy[slot] : Real(0);
    nl.zz[slot] = keep ? nl.zz[slot] : Real(0);
  } else if (kFriction && (nl.zx[slot] != 0 || nl.zy[slot] != 0 || nl.zz[slot] != 0)) {
    nl.zx[slot] = 0; nl.zy[slot] = 0; nl.zz[slot] = 0;   // contact lost: spring deleted
  }
  Real fn_total = fn;
  if (kRolling) out.roll = rolling_limit(c.mu_roll, fn);
  // Both dried (MODEL.md), or with bridge.pairs = "one_dried" at least one: the dried layer
  // then stays held to the wet paste below it, as the meniscus at the front holds it. Beyond
  // d_rupt a bridge that needs a contact is gone whatever the pair's dryness.
  if (kBridges) {
    const Real delta = -h;
    const bool j_dry = p.z[j] > s.front_z;
    const bool pair_dry = c.bridge_one_dried ? (a.dry || j_dry) : (a.dry && j_dry);
    const std::uint8_t fl = nl.flag[slot];
    const std::uint8_t formed = c.bridge_needs_contact && pair_dry && touch ? std::uint8_t(fl | kFlagBridge) : fl;
    const std::uint8_t fl_new = delta > c.d_rupt ? std::uint8_t(fl & ~kFlagBridge) : formed;
    nl.flag[slot] = fl_new;
    const bool active = pair_dry && (!c.bridge_needs_contact || (fl_new & kFlagBridge) != 0);
    // The pair's constants selected, then one law (bridge_force's): a vector runs both sides
    // of a select, and one exponential is half the cost of two. The scalar loop evaluates the
    // law only for an active bridge.
    if (kVector || active) {
      const bool one_radius = kOne || (a.R == c.r1 && Rj == c.r1);
      const Real kR = one_radius ? c.bridge_kR1 : bridge_prefactor(c.kappa, a.R, Rj);
      const Real inv_lambda = one_radius ? c.bridge_inv_lambda1 : bridge_inv_lambda(a.R, Rj, c.bridge_volume);
      const Real fb = bridge_force_of(kR, inv_lambda, delta, c.d_rupt);
      fn_total += active ? fb : Real(0);
    }
  }
  out.f += fn_total * nrm;
  if (kBinder) binder_term(out, p, nl, slot, j, a, dist, nrm, h, c, s);
  if (kApart) out.h = h;
  return out;
}

// Adds a term's force, torque on i and rolling limit to particle i's sums.
// The overlap ratio is divided out only where it may be a new largest one: the test against
// hmax r_min, lowered by 4 epsilon (more than its three roundings and the division's), passes
// every ratio that the division would find above hmax, so hmax is exactly the largest ratio,
// for one division per particle mostly instead of one per contact.
DRYDEM_INLINE void add_to_i(const PairTerm& t, Vec3& F, Vec3& T, Real& L, Real& hmax) {
  F += t.f;
  T += t.ti;
  L += t.roll;
  constexpr Real kLow = Real(1) - 4 * std::numeric_limits<Real>::epsilon();
  if (t.h > hmax * t.rmin * kLow) {
    const Real ratio = t.h / t.rmin;
    hmax = ratio > hmax ? ratio : hmax;
  }
}

// The printing plate at z = 0: a flat of infinite radius, R_eff = R_i, at rest.
template <bool kFriction, bool kRolling>
DRYDEM_INLINE PairTerm wall_term(const ParticleView& p, Index i, const Particle& a, const ContactParams& c,
                          const StepParams& s) {
  PairTerm out;
  const Real h = a.R - a.r.z;
  if (h <= Real(0)) {
    if (kFriction && (p.wzx[i] != 0 || p.wzy[i] != 0 || p.wzz[i] != 0)) { p.wzx[i] = 0; p.wzy[i] = 0; p.wzz[i] = 0; }
    return out;
  }
  const Vec3 nrm{0, 0, 1};
  const Real fn = damped_normal_force(c.E_eff, c.eta_contact, a.R, h, a.u.z, a.v.z, s.dt, a.im);
  out.f.z = fn;
  out.h = h;
  out.rmin = a.R;
  if (kFriction) {
    const Vec3 li = -(a.R - Real(0.5) * h) * nrm;
    const Vec3 vc = a.v + cross(a.w, li);
    const Vec3 vt = vc - dot(vc, nrm) * nrm;
    Vec3 zeta{p.wzx[i], p.wzy[i], p.wzz[i]};
    const Vec3 ft = tangential_spring(zeta, nrm, vt, tangential_stiffness(c.G_eff, a.R, h), fn, c.mu_coulomb, s.dt);
    p.wzx[i] = zeta.x; p.wzy[i] = zeta.y; p.wzz[i] = zeta.z;
    out.f += ft;
    out.ti = cross(li, ft);
  }
  if (kRolling) out.roll = rolling_limit(c.mu_roll, fn);
  return out;
}

// A full list's pair: nothing goes to j, which sees the pair from its own side.
struct NoReaction {
  static constexpr Index kSides = 1;        // a pair is listed at both particles
  static constexpr bool kSkipZero = false;
  DRYDEM_INLINE void operator()(Index, const PairTerm&) const {}
};

// The one neighbour traversal of both lists: particle i's listed pairs, then the plate, into
// its force F, torque T and rolling limit L and the tallies. `react` receives each pair term
// for the other particle j: nothing for a full list, the reaction into a buffer for a half
// list (whose pairs are listed once, so its counts take each pair twice and a pair with no
// force or torque is skipped).
constexpr Index kVectorWidth = 4;   // doubles in an AVX2 vector (x86-64-v3)

// Whether a variant runs the vector loop. clang 19 fails to vectorize friction without rolling,
// and every variant in float (the loop transform gives up, with no reason given; 8 float lanes
// would be more than a particle's pairs anyway): those variants, the binder's and a device's
// run the scalar loop.
constexpr bool vector_loop(bool friction, bool rolling, bool binder) {
  return !kOffload && !binder && (rolling || !friction) && sizeof(Real) == 8;
}

template <bool kFriction, bool kRolling, bool kBridges, bool kWall, bool kBinder, bool kOne, class React>
DRYDEM_INLINE void particle_pairs(const ParticleView& p, const NeighborView& nl, Index i, const Box& box,
                                  const ContactParams& c, const StepParams& s, const React& react, Vec3& F,
                                  Vec3& T, Real& L, Real& hmax, Real& lmin, Index& contacts, Index& bonds,
                                  Index& broken, Index* near = nullptr) {
  const Particle a = load(p, i, s.front_z);
  const Index cnt = listed(nl, i);
  constexpr bool kVectorLoop = vector_loop(kFriction, kRolling, kBinder);
  static_assert(kVectorLoop || !kOne, "the one-radius term runs in the vector loop only");
  if constexpr (kVectorLoop) {
    // A CPU runs the pairs four to a vector (omp simd), in chunks whose reactions on j wait
    // in the chunk's arrays: each j is written once by the scalar loop after the vector one,
    // a scatter AVX2 does not have. The largest overlap ratio reduces as an integer key
    // (max_key.hpp: clang reduces no floating-point max in a vector). In a scene of one radius
    // the key is the overlap's, divided once at the end: h / r1 is monotonic in h, so the
    // largest ratio is the largest overlap's, to the bit.
    //
    // A row lists its touching pairs first (host_row), and `near` (a half list's, else null)
    // keeps each row's count of pairs up to the last that touched in its whole vectors at the
    // last pass. The vectors up to it run every term; those after it, in a drying scene about
    // a third of them (pairs in a bridge's reach, not in contact), only the distance and the
    // bridge (kApart), which skip the contact terms' roots and divisions. Where one of those
    // pairs touches after all, its vectors run again with every term, from the same spring and
    // flags. The chunk's sums add its pairs' terms in their order, whichever loop gave them, so
    // the forces are the same to the bit whatever `near` holds.
    constexpr Index kChunk = 16;
    const Index row = nb_slot(nl, i, 0);   // a host's row: its slots are consecutive
    Real fx = 0, fy = 0, fz = 0, tx = 0, ty = 0, tz = 0, ll = 0;
    RealKey hkey = max_key(kOne ? Real(0) : hmax);
    Index touching = 0;
    const Index hint = near != nullptr ? near[i] : cnt;
    Index last = 0;   // 1 + the row's last touching pair in whole vectors
    for (Index k0 = 0; k0 < cnt; k0 += kChunk) {
      const Index m = cnt - k0 < kChunk ? cnt - k0 : kChunk;
      const Index m4 = m & ~Index(kVectorWidth - 1);   // the pairs that fill whole vectors
      Real rf[10][kChunk];   // f, tj, roll (the reactions), ti
      Index rj[kChunk];
      const Index h0 = hint - k0;
      Index lo = 0, hi = h0 <= 0 ? 0 : h0 >= m4 ? m4 : (h0 + kVectorWidth - 1) & ~(kVectorWidth - 1);
      Index lastc = 0;
      for (;;) {
#pragma omp simd reduction(+ : touching) reduction(max : hkey, lastc)
#pragma clang loop interleave_count(1) vectorize_width(4)   // one vector an iteration: a particle has a few pairs
        for (Index q = lo; q < hi; ++q) {
          const Index slot = row + k0 + q;
          const Index j = nl.nbr[slot];
          const PairTerm t = pair_term<kFriction, kRolling, kBridges, false, true, kOne>(p, nl, slot, i, j, a, box, c, s);
          const RealKey key = max_key(kOne ? t.h : t.h / t.rmin);
          hkey = key > hkey ? key : hkey;
          const bool touch = t.h > Real(0);
          touching += touch ? Index(1) : Index(0);
          const Index at = touch ? q + 1 : Index(0);
          lastc = at > lastc ? at : lastc;
          rf[0][q] = t.f.x; rf[1][q] = t.f.y; rf[2][q] = t.f.z;
          rf[3][q] = t.tj.x; rf[4][q] = t.tj.y; rf[5][q] = t.tj.z;
          rf[6][q] = t.roll;
          rf[7][q] = t.ti.x; rf[8][q] = t.ti.y; rf[9][q] = t.ti.z;
          rj[q] = j;
        }
        if (hi == m4) break;
        Index late = 0;   // a pair past hi that touches: 1 + its index
#pragma omp simd reduction(max : late)
#pragma clang loop interleave_count(1) vectorize_width(4)
        for (Index q = hi; q < m4; ++q) {
          const Index slot = row + k0 + q;
          const Index j = nl.nbr[slot];
          const PairTerm t = pair_term<kFriction, kRolling, kBridges, false, true, kOne, true>(p, nl, slot, i, j, a, box, c, s);
          const Index at = t.h > Real(0) ? q + 1 : Index(0);
          late = at > late ? at : late;
          rf[0][q] = t.f.x; rf[1][q] = t.f.y; rf[2][q] = t.f.z;
          rf[3][q] = 0; rf[4][q] = 0; rf[5][q] = 0;
          rf[6][q] = 0;
          rf[7][q] = 0; rf[8][q] = 0; rf[9][q] = 0;
          rj[q] = j;
        }
        if (late == 0) break;
        lo = hi;   // every term for the vectors past hi
        hi = m4;
      }
      if (lastc > 0) last = k0 + lastc;
      Real cfx = 0, cfy = 0, cfz = 0, ctx = 0, cty = 0, ctz = 0, cll = 0;   // this chunk's sums
#pragma omp simd reduction(+ : cfx, cfy, cfz, ctx, cty, ctz, cll)
#pragma clang loop interleave_count(1) vectorize_width(4)
      for (Index q = 0; q < m4; ++q) {
        cfx += rf[0][q]; cfy += rf[1][q]; cfz += rf[2][q];
        ctx += rf[7][q]; cty += rf[8][q]; ctz += rf[9][q];
        cll += rf[6][q];
      }
      // The last m - m4 pairs, which a vector loop leaves to a scalar copy of its body (every
      // term, every pair): the branching scalar term instead, which skips the contact terms of
      // a pair out of contact and everything of one out of reach. Added to the chunk's sums
      // after the vector's, as that copy adds them, so the sums are the same to the bit.
      // The body is the vector loop's but for kVector: with the two as one inline helper
      // (the term, the sums by reference, the reaction arrays) clang 19 vectorizes only 8 of
      // the 24 variants, so it is written out again.
      for (Index q = m4; q < m; ++q) {
        const Index slot = row + k0 + q;
        const Index j = nl.nbr[slot];
        const PairTerm t = pair_term<kFriction, kRolling, kBridges, false, false, kOne>(p, nl, slot, i, j, a, box, c, s);
        cfx += t.f.x; cfy += t.f.y; cfz += t.f.z;
        ctx += t.ti.x; cty += t.ti.y; ctz += t.ti.z;
        cll += t.roll;
        const RealKey key = max_key(kOne ? t.h : t.h / t.rmin);
        hkey = key > hkey ? key : hkey;
        touching += t.h > Real(0) ? Index(1) : Index(0);
        rf[0][q] = t.f.x; rf[1][q] = t.f.y; rf[2][q] = t.f.z;
        rf[3][q] = t.tj.x; rf[4][q] = t.tj.y; rf[5][q] = t.tj.z;
        rf[6][q] = t.roll;
        rj[q] = j;
      }
      fx += cfx; fy += cfy; fz += cfz;
      tx += ctx; ty += cty; tz += ctz;
      ll += cll;
      if (React::kSides == 2) {
        for (Index q = 0; q < m; ++q) {
          PairTerm t;
          t.f = Vec3{rf[0][q], rf[1][q], rf[2][q]};
          t.tj = Vec3{rf[3][q], rf[4][q], rf[5][q]};
          t.roll = rf[6][q];
          react(rj[q], t);
        }
      }
    }
    F += Vec3{fx, fy, fz};
    T += Vec3{tx, ty, tz};
    L += ll;
    if (kOne) {
      const Real ratio = from_max_key(hkey) / c.r1;
      hmax = ratio > hmax ? ratio : hmax;
    } else {
      hmax = from_max_key(hkey);
    }
    contacts += React::kSides * touching;
    if (near != nullptr) near[i] = last;
  } else {
    for (Index k = 0; k < cnt; ++k) {
      const Index slot = nb_slot(nl, i, k);
      const Index j = nl.nbr[slot];
      const PairTerm t = pair_term<kFriction, kRolling, kBridges, kBinder, false>(p, nl, slot, i, j, a, box, c, s);
      if (kBinder) {
        bonds += React::kSides * t.bond;
        broken += React::kSides * t.broke;
        lmin = t.bond_L < lmin ? t.bond_L : lmin;
      }
      if (React::kSkipZero && t.f.x == 0 && t.f.y == 0 && t.f.z == 0 && t.roll == 0 &&
          !(kBinder && (t.ti.x != 0 || t.ti.y != 0 || t.ti.z != 0 || t.tj.x != 0 || t.tj.y != 0 || t.tj.z != 0)))
        continue;
      add_to_i(t, F, T, L, hmax);
      react(j, t);
      if (t.h > Real(0)) contacts += React::kSides;
    }
  }
  if (kWall) add_to_i(wall_term<kFriction, kRolling>(p, i, a, c, s), F, T, L, hmax);
}

PairOut pair_out(Real hmax, Real lmin, Index contacts, Index bonds, Index broken) {
  PairOut out;
  out.max_overlap_ratio = hmax;
  out.contacts = contacts;
  out.bonds = bonds;
  out.bonds_broken = broken;
  out.bond_length_min = lmin;
  return out;
}

// Full list, on the device and the host: one thread per particle, its sums in registers,
// written once.
template <bool kFriction, bool kRolling, bool kBridges, bool kWall, bool kBinder>
PairOut pair_kernel(ParticleView p, NeighborView nl, Box box, ContactParams c, StepParams s, HalfBuffers*) {
  const Index n = p.n;
  Real hmax = 0, lmin = kNoBondLength;
  Index contacts = 0, bonds = 0, broken = 0;
  DRYDEM_FOR_REDUCE((reduction(max : hmax) reduction(min : lmin) reduction(+ : contacts, bonds, broken)),
                    (hmax, lmin, contacts, bonds, broken), firstprivate(p, nl, box, c, s))
  for (Index i = 0; i < n; ++i) {
    Vec3 F{0, 0, 0}, T{0, 0, 0};
    Real L = 0;
    particle_pairs<kFriction, kRolling, kBridges, kWall, kBinder, false>(p, nl, i, box, c, s, NoReaction{}, F, T, L,
                                                                          hmax, lmin, contacts, bonds, broken);
    p.fx[i] = F.x; p.fy[i] = F.y; p.fz[i] = F.z;
    p.tx[i] = T.x; p.ty[i] = T.y; p.tz[i] = T.z;
    p.roll[i] = L;
  }
  return pair_out(hmax, lmin, contacts, bonds, broken);
}

#if !defined(DRYDEM_OFFLOAD)
// A thread's share of the half list's rows: as many listed pairs, each row counted as this
// many more (the particle's own loads, sums and plate).
constexpr Index kRowWeight = 1;

// Thread t's rows [split[t], split[t + 1]): as near an equal share of the weight as whole rows
// give, a function of the list's counts alone.
void split_rows(const NeighborView& nl, int threads, std::vector<Index>& split) {
  const Index n = nl.n;
  split.assign(static_cast<std::size_t>(threads) + 1, n);
  split[0] = 0;
  long long total = 0;
  for (Index i = 0; i < n; ++i) total += listed(nl, i) + kRowWeight;
  long long acc = 0;
  int u = 1;
  for (Index i = 0; i < n && u < threads; ++i) {
    acc += listed(nl, i) + kRowWeight;
    while (u < threads && acc * threads >= total * u) split[static_cast<std::size_t>(u++)] = i + 1;
  }
}

// A half list's pair: the reaction on j (-f, its own torque, the shared rolling limit) into
// this thread's buffer, 7 values a particle, and j's block marked as one this thread added to.
struct BufferReaction {
  static constexpr Index kSides = 2;        // a pair is listed once
  static constexpr bool kSkipZero = true;
  Real* b;
  Index* touched;
  void operator()(Index j, const PairTerm& q) const {
    Real* bj = b + 7 * static_cast<std::size_t>(j);
    bj[0] -= q.f.x; bj[1] -= q.f.y; bj[2] -= q.f.z;
    bj[3] += q.tj.x; bj[4] += q.tj.y; bj[5] += q.tj.z;
    bj[6] += q.roll;
    touched[j >> kHalfBlockBits] = 1;
  }
};

// Host half list: pair (i, j) is stored once, at the smaller index. Each thread adds its
// pairs into its own buffer (the engine's, `buf`); the buffers are summed in a fixed order,
// so the result depends only on the thread count. A thread adds to its own run of particles and
// to the few blocks just past it and across the periodic wrap, so the pass that sums them reads
// a buffer only in the blocks that thread marked (every other block of it is zero): about one
// buffer a particle instead of one for each thread. That pass leaves the buffers and marks zero
// for the next call (a new or grown buffer is zero too), so no pass of its own clears them.
// Each thread has its own copies of the views (firstprivate): the pair loop's byte stores (the
// flags) may alias anything a thread reads through a pointer to a shared one.
template <bool kFriction, bool kRolling, bool kBridges, bool kWall, bool kBinder, bool kOne>
PairOut pair_kernel_half(ParticleView p, NeighborView nl, Box box, ContactParams c, StepParams s,
                         HalfBuffers* half_buffers) {
  const Index n = p.n;
  const int nt = omp_get_max_threads();
  std::vector<Real>& buf = half_buffers->sums;
  std::vector<Index>& marks = half_buffers->touched;
  std::vector<Index>& split = half_buffers->split;
  const std::size_t stride = 7 * static_cast<std::size_t>(n);
  const Index blocks = (n + (Index(1) << kHalfBlockBits) - 1) >> kHalfBlockBits;
  if (buf.size() < stride * nt) buf.resize(stride * nt);
  // Each thread's marks on cache lines of their own: the pair loop writes them at every
  // reaction, and two threads' marks on one line would pass it between the cores at each (the
  // demo's pair stage on 2 threads took 9.0 to 12.6 s, as the heap placed them).
  constexpr std::size_t kLine = 64 / sizeof(Index);
  const std::size_t mstride = (static_cast<std::size_t>(blocks) + kLine - 1) / kLine * kLine;
  if (marks.size() < mstride * nt + kLine) marks.resize(mstride * nt + kLine);
  Index* const mbase = marks.data() + (kLine - (reinterpret_cast<std::uintptr_t>(marks.data()) / sizeof(Index)) % kLine) % kLine;
  // Each row's pairs that run every term in the vector loop (particle_pairs): all of them
  // for a new list (half_list_split), then those up to the last that touched.
  std::vector<Index>& near_rows = half_buffers->near;
  if (near_rows.size() != static_cast<std::size_t>(n)) near_rows.assign(static_cast<std::size_t>(n), nl.max_nb);
  Index* const near = near_rows.data();
  Real hmax = 0, lmin = kNoBondLength;
  Index contacts = 0, bonds = 0, broken = 0;
  int used = 1;
#pragma omp parallel reduction(max : hmax) reduction(min : lmin) reduction(+ : contacts, bonds, broken) firstprivate(p, nl, box, c, s)
  {
    const int t = omp_get_thread_num();
#pragma omp single
    {
      used = omp_get_num_threads();
      // The shares half_list_split gave this list, unless they are for another team or list.
      if (split.size() != static_cast<std::size_t>(used) + 1 || split.back() != n) split_rows(nl, used, split);
    }
    Real* b = buf.data() + stride * t;
    Index* mark = mbase + mstride * t;
    const BufferReaction react{b, mark};
    const Index lo = split[static_cast<std::size_t>(t)], hi = split[static_cast<std::size_t>(t) + 1];
    for (Index i = lo; i < hi; ++i) {
      Vec3 F{0, 0, 0}, T{0, 0, 0};
      Real L = 0;
      particle_pairs<kFriction, kRolling, kBridges, kWall, kBinder, kOne>(p, nl, i, box, c, s, react, F, T, L, hmax,
                                                                           lmin, contacts, bonds, broken, near);
      Real* bi = b + 7 * static_cast<std::size_t>(i);
      bi[0] += F.x; bi[1] += F.y; bi[2] += F.z;
      bi[3] += T.x; bi[4] += T.y; bi[5] += T.z;
      bi[6] += L;
      mark[i >> kHalfBlockBits] = 1;
    }
#pragma omp barrier
    // The sums by blocks, each thread's from the block nearest its share by count (the share
    // the integrator's static loops give it), so it writes the forces it will read.
    const auto first_block = [&](int u) {
      const long long at = static_cast<long long>(n) * u / used + (1 << (kHalfBlockBits - 1));
      const Index bb = Index(at >> kHalfBlockBits);
      return u == used ? blocks : (bb < blocks ? bb : blocks);
    };
    const Index b_lo = first_block(t), b_hi = first_block(t + 1);
    for (Index blk = b_lo; blk < b_hi; ++blk) {
      const Index i0 = blk << kHalfBlockBits;
      const Index i1 = i0 + (Index(1) << kHalfBlockBits) < n ? i0 + (Index(1) << kHalfBlockBits) : n;
      for (Index i = i0; i < i1; ++i) {
        Real v[7] = {0, 0, 0, 0, 0, 0, 0};
        for (int u = 0; u < used; ++u) {
          if (mbase[mstride * u + blk] == 0) continue;   // thread u added nothing here
          Real* bi = buf.data() + stride * u + 7 * static_cast<std::size_t>(i);
          for (int k = 0; k < 7; ++k) {
            v[k] += bi[k];
            bi[k] = 0;
          }
        }
        p.fx[i] = v[0]; p.fy[i] = v[1]; p.fz[i] = v[2];
        p.tx[i] = v[3]; p.ty[i] = v[4]; p.tz[i] = v[5];
        p.roll[i] = v[6];
      }
      for (int u = 0; u < used; ++u) mbase[mstride * u + blk] = 0;
    }
  }
  return pair_out(hmax, lmin, contacts, bonds, broken);
}
#endif

using PairFn = PairOut (*)(ParticleView, NeighborView, Box, ContactParams, StepParams, HalfBuffers*);

// kOne (a scene of one radius) has variants of its own only where the half list's vector loop
// runs; elsewhere it takes the general one.
template <int kMask, bool kHalf, bool kOne>
constexpr PairFn variant() {
  constexpr bool fr = (kMask & 1) != 0, ro = (kMask & 2) != 0, br = (kMask & 4) != 0, wa = (kMask & 8) != 0,
                 bi = (kMask & 16) != 0;
#if !defined(DRYDEM_OFFLOAD)
  if (kHalf) return &pair_kernel_half<fr, ro, br, wa, bi, kOne && vector_loop(fr, ro, bi)>;
#endif
  return &pair_kernel<fr, ro, br, wa, bi>;
}

template <bool kHalf, bool kOne, int... M>
constexpr std::array<PairFn, sizeof...(M)> table(std::integer_sequence<int, M...>) {
  return {variant<M, kHalf, kOne>()...};
}

}  // namespace

bool half_list_supported() { return !kOffload; }

void half_list_split(NeighborView nl, HalfBuffers* half_buffers) {
#if !defined(DRYDEM_OFFLOAD)
  if (nl.half) {
    split_rows(nl, omp_get_max_threads(), half_buffers->split);
    half_buffers->near.assign(static_cast<std::size_t>(nl.n), nl.max_nb);   // every pair, every term
  }
#else
  (void)nl;
  (void)half_buffers;
#endif
}

PairOut pair_forces(Features f, ParticleView p, NeighborView nl, Box box, ContactParams c, StepParams s,
                    HalfBuffers* half_buffers) {
  static constexpr auto full = table<false, false>(std::make_integer_sequence<int, 32>{});
  static constexpr auto half = table<true, false>(std::make_integer_sequence<int, 32>{});
  static constexpr auto half_one = table<true, true>(std::make_integer_sequence<int, 32>{});
  const int mask = (f.friction ? 1 : 0) | (f.rolling ? 2 : 0) | (f.bridges ? 4 : 0) | (f.wall ? 8 : 0) | (f.binder ? 16 : 0);
  if (nl.half && half_buffers == nullptr) throw std::logic_error("pair_forces: a half list needs per-thread buffers");
  return (nl.half ? (c.r1 > Real(0) ? half_one : half) : full)[mask](p, nl, box, c, s, half_buffers);
}

}  // namespace drydem
