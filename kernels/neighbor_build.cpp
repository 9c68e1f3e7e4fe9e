// neighbor_build: a full Verlet list from the cell-sorted store, and the carry of contact
// history from the previous list by neighbour identity.
#include <omp.h>
#include <cmath>
#include <vector>
#include "drydem/offload.hpp"
#include "drydem/vec3.hpp"
#include "kernels.hpp"
#include "periodic.hpp"

namespace drydem {
namespace {

// Periodic dimension with n cells: the distinct neighbour offsets are {-1, 0, 1} for n >= 3,
// {0, 1} for n == 2 (-1 and +1 are the same cell) and {0} for n == 1.
inline bool offset_used(Index off, Index ncell) {
  if (ncell >= 3) return true;
  if (ncell == 2) return off >= 0;
  return off == 0;
}

// A cell coordinate one past either end of a periodic dimension, wrapped: no division.
inline Index wrap_cell(Index c, Index ncell) { return c < 0 ? c + ncell : (c >= ncell ? c - ncell : c); }

// A candidate j's squared distance from i (at xi, yi, zi, radius Ri, half skin hsi) and its
// three reaches: touching below sum = R_i + R_j, in a bridge's or bond's reach below `reach`
// (extra_cut added only where the higher of the two lies within `skin`, the largest skin, of
// extra_above or above), listed below rc = reach + hs_i + hs_j, the two half skins (p.hs).
struct Candidate {
  Real d2, sum, reach, rc;
};
DRYDEM_INLINE Candidate candidate(const ParticleView& p, const Box& box, Real xi, Real yi, Real zi, Real Ri, Real hsi,
                                  Index j, Real skin, Real extra_cut, Real extra_above) {
  const Real dx = min_image(xi - p.x[j], box.lx, box.periodic_x);
  const Real dy = min_image(yi - p.y[j], box.ly, box.periodic_y);
  const Real dz = zi - p.z[j];
  const Real ztop = zi > p.z[j] ? zi : p.z[j];
  Candidate q;
  q.sum = Ri + p.radius[j];
  q.reach = q.sum + (ztop + skin >= extra_above ? extra_cut : Real(0));
  q.rc = q.reach + hsi + p.hs[j];
  q.d2 = dx * dx + dy * dy + dz * dz;
  return q;
}

#if defined(DRYDEM_OFFLOAD)
// Particle i's neighbours into the slots first, first + stride, ... as a device builds them:
// the 27 cells around it searched, every pair in reach listed as it is found (once, at the
// smaller index, in a half list). Returns the count, which may exceed max_nb (only max_nb are
// written: the host builds again with more slots).
DRYDEM_INLINE Index build_row(const ParticleView& p, const CellGrid& g, const Index* cell_start, const Box& box,
                              const NeighborView& nl, Real skin, Real extra_cut, Real extra_above, Index i,
                              Index first, Index stride) {
  const Real xi = p.x[i], yi = p.y[i], zi = p.z[i], Ri = p.radius[i], hsi = p.hs[i];
  const BodyId bi = p.body[i];
  p.x0[i] = xi; p.y0[i] = yi; p.z0[i] = zi;
  Index cx, cy, cz;
  cell_coords(g, xi, yi, zi, cx, cy, cz);
  Index cnt = 0;
  const Index max_nb = nl.max_nb;      // a local: the slots' stores (Index) may alias nl's field
  for (Index oz = -1; oz <= 1; ++oz) {
    const Index z = cz + oz;
    if (z < 0 || z >= g.nz) continue;
    for (Index oy = -1; oy <= 1; ++oy) {
      if (!offset_used(oy, g.ny)) continue;
      const Index y = wrap_cell(cy + oy, g.ny);
      for (Index ox = -1; ox <= 1; ++ox) {
        if (!offset_used(ox, g.nx)) continue;
        const Index x = wrap_cell(cx + ox, g.nx);
        const Index c = cell_index(g, x, y, z);
        // A cell's particles are the contiguous indices [start, end); a half list keeps only
        // j > i, so it starts past i and skips a cell below i without reading it.
        const Index j0 = cell_start[c], j1 = cell_start[c + 1];
        for (Index j = nl.half && j0 <= i ? i + 1 : j0; j < j1; ++j) {
          if (j == i) continue;
          if (bi >= 0 && p.body[j] == bi) continue;   // one rigid body: never a pair
          const Candidate q = candidate(p, box, xi, yi, zi, Ri, hsi, j, skin, extra_cut, extra_above);
          // Every candidate is written to the next slot, which advances only past one in
          // reach: no branch on a test that passes for about one candidate in four (the
          // branch on a free slot is taken until an overflow, which the host answers by
          // building again with more slots).
          const Index accept = Index(q.d2 < q.rc * q.rc);
          if (cnt < max_nb) nl.nbr[first + cnt * stride] = j;
          cnt += accept;
        }
      }
    }
  }
  return cnt;
}
#else

// The host's candidates a chunk (host_row), and the code of one not listed.
constexpr Index kCandChunk = 16;
constexpr Index kNone = 3;

// A candidate's group (0 touching, 1 in the reach of a bridge or bond, 2 in the skin), or kNone
// beyond the skin or where skipped.
DRYDEM_INLINE Index group_of(const Candidate& cj, bool skip) {
  const Index code = 2 - Index(cj.d2 < cj.sum * cj.sum) - Index(cj.d2 < cj.reach * cj.reach);
  return skip || !(cj.d2 < cj.rc * cj.rc) ? kNone : code;
}

// A chunk's m candidates (j_of(q)) to the row's next slots, with their groups. Every candidate is
// written to the next slot, which advances only past one listed: no branch on a test that
// passes for about one candidate in nine (the branch on a free slot is taken until an overflow,
// which the host answers by building again with more slots).
template <class J>
DRYDEM_INLINE void list_chunk(const NeighborView& nl, Index first, Index max_nb, const Index* code, Index m,
                              const J& j_of, Index& cnt, Index* group) {
  for (Index q = 0; q < m; ++q) {
    if (cnt < max_nb) {
      nl.nbr[first + cnt] = j_of(q);
      group[cnt] = code[q];
    }
    cnt += Index(code[q] != kNone);
  }
}

// A row's listed slots put in the order of their groups: a counting sort, without branches on them.
DRYDEM_INLINE void sort_groups(const NeighborView& nl, Index first, Index cnt, Index max_nb, const Index* group,
                               Index* tmp) {
  const Index m = cnt < max_nb ? cnt : max_nb;
  Index at[3] = {0, 0, 0};
  for (Index k = 0; k < m; ++k) {
    at[1] += Index(group[k] == 0);
    at[2] += Index(group[k] <= 1);
  }
  for (Index k = 0; k < m; ++k) tmp[at[group[k]]++] = nl.nbr[first + k];
  for (Index k = 0; k < m; ++k) nl.nbr[first + k] = tmp[k];
}

// The cells along one axis around coordinate c: the distinct offsets -1, 0 and 1 (periodic
// x and y, wrapped) or those inside the grid (z), as runs of consecutive coordinates.
struct AxisRuns {
  Index lo[2], hi[2];
  int m = 0;
};
DRYDEM_INLINE AxisRuns axis_runs(Index c, Index ncell, bool periodic) {
  Index v[3];
  int k = 0;
  for (Index o = -1; o <= 1; ++o) {
    if (periodic) {
      if (offset_used(o, ncell)) v[k++] = wrap_cell(c + o, ncell);
    } else if (c + o >= 0 && c + o < ncell) {
      v[k++] = c + o;
    }
  }
  for (int a = 1; a < k; ++a)   // ascending (three at most)
    for (int b = a; b > 0 && v[b] < v[b - 1]; --b) { const Index t = v[b]; v[b] = v[b - 1]; v[b - 1] = t; }
  AxisRuns r;
  for (int a = 0; a < k; ++a) {
    if (r.m > 0 && v[a] == r.hi[r.m - 1] + 1) r.hi[r.m - 1] = v[a];
    else { r.lo[r.m] = v[a]; r.hi[r.m] = v[a]; ++r.m; }
  }
  return r;
}

// The axis a host's runs follow: of stride 1, the one with the most cells (an axis of one cell
// has stride 1 beside the next). A property of the grid: found once a build.
int run_axis(const CellGrid& g) {
  const Index ncell[3] = {g.nx, g.ny, g.nz}, stride[3] = {g.sx, g.sy, g.sz};
  int f = -1;
  for (int a = 0; a < 3; ++a)
    if (stride[a] == 1 && (f < 0 || ncell[a] > ncell[f])) f = a;
  return f;
}

// A host's row (the half list's or the full one's), the same pairs as build_row's: the cells
// searched a run at a time along the axis of stride 1, whose consecutive cells hold
// consecutive particles (3 x 3 runs of up to three cells instead of 27 cells), and each run's
// candidates tested in chunks, four to a vector, each given its group (0 touching, 1 in the
// reach of a bridge or bond, 2 in the skin) or kNone, then listed in order. The touching pairs
// then go first, those in reach next, those in the skin last: the pair pass's vector loop
// takes a row's first pairs in whole vectors, mostly contacts, and its scalar remainder the
// rest, whose branches (contact terms or not, bridge or nothing) then run in an order a
// predictor learns.
DRYDEM_INLINE Index host_row(const ParticleView& p, const CellGrid& g, const Index* cell_start, const Box& box,
                             const NeighborView& nl, Real skin, Real extra_cut, Real extra_above, int f, Index i,
                             Index first, Index* group, Index* tmp) {
  const Real xi = p.x[i], yi = p.y[i], zi = p.z[i], Ri = p.radius[i], hsi = p.hs[i];
  const BodyId bi = p.body[i];
  p.x0[i] = xi; p.y0[i] = yi; p.z0[i] = zi;
  Index cc[3];
  cell_coords(g, xi, yi, zi, cc[0], cc[1], cc[2]);
  const Index ncell[3] = {g.nx, g.ny, g.nz}, stride[3] = {g.sx, g.sy, g.sz};
  const int s1 = f == 0 ? 1 : 0, s2 = f == 2 ? 1 : 2;
  const AxisRuns rf = axis_runs(cc[f], ncell[f], f != 2);
  const AxisRuns r1 = axis_runs(cc[s1], ncell[s1], s1 != 2), r2 = axis_runs(cc[s2], ncell[s2], s2 != 2);
  Index cnt = 0;
  const Index max_nb = nl.max_nb;      // a local: the slots' stores (Index) may alias nl's field
  for (int k1 = 0; k1 < r1.m; ++k1)
    for (Index c1 = r1.lo[k1]; c1 <= r1.hi[k1]; ++c1)
      for (int k2 = 0; k2 < r2.m; ++k2)
        for (Index c2 = r2.lo[k2]; c2 <= r2.hi[k2]; ++c2) {
          const Index base = c1 * stride[s1] + c2 * stride[s2];
          for (int kf = 0; kf < rf.m; ++kf) {
            const Index j0 = cell_start[base + rf.lo[kf]], j1 = cell_start[base + rf.hi[kf] + 1];
            // The half list keeps only j > i: it starts past i and skips a run below i unread.
            const Index jb = nl.half && j0 <= i ? i + 1 : j0;
            for (Index c0 = jb; c0 < j1; c0 += kCandChunk) {
              const Index m = j1 - c0 < kCandChunk ? j1 - c0 : kCandChunk;
              Index code[kCandChunk];
#pragma omp simd
              for (Index q = 0; q < m; ++q) {
                const Index j = c0 + q;
                const Candidate cj = candidate(p, box, xi, yi, zi, Ri, hsi, j, skin, extra_cut, extra_above);
                // Not i itself, nor a particle of i's rigid body: never a pair.
                code[q] = group_of(cj, j == i || (bi >= 0 && p.body[j] == bi));
              }
              list_chunk(nl, first, max_nb, code, m, [c0](Index q) { return c0 + q; }, cnt, group);
            }
          }
        }
  sort_groups(nl, first, cnt, max_nb, group, tmp);
  return cnt;
}

// A row from the outer list's row of particle i: its candidates tested as host_row tests them.
DRYDEM_INLINE Index filter_row(const ParticleView& p, const NeighborView& outer, const Box& box, const NeighborView& nl,
                               Real skin, Real extra_cut, Real extra_above, Index i, Index first, Index* group,
                               Index* tmp) {
  const Real xi = p.x[i], yi = p.y[i], zi = p.z[i], Ri = p.radius[i], hsi = p.hs[i];
  p.x0[i] = xi; p.y0[i] = yi; p.z0[i] = zi;
  const Index oc = listed(outer, i), o0 = outer.row[i];
  const Index* on = outer.nbr + o0;
  Index cnt = 0;
  const Index max_nb = nl.max_nb;      // a local, as in host_row
  for (Index c0 = 0; c0 < oc; c0 += kCandChunk) {
    const Index m = oc - c0 < kCandChunk ? oc - c0 : kCandChunk;
    Index code[kCandChunk];
#pragma omp simd
    for (Index q = 0; q < m; ++q) {
      const Candidate cj = candidate(p, box, xi, yi, zi, Ri, hsi, on[c0 + q], skin, extra_cut, extra_above);
      code[q] = group_of(cj, false);   // the outer list holds neither i nor its body's particles
    }
    list_chunk(nl, first, max_nb, code, m, [on, c0](Index q) { return on[c0 + q]; }, cnt, group);
  }
  sort_groups(nl, first, cnt, max_nb, group, tmp);
  return cnt;
}

// The host packs the rows: each thread takes a run of particles and puts each one's row right
// after the last one's, from the first's i * max_nb (a run of m particles has m * max_nb slots,
// and a row takes at most max_nb). The pair pass then streams the listed slots only. The views
// are the threads' own copies (firstprivate: the row function's captures too), as in DRYDEM_FOR:
// a shared one is read through a pointer, and its Index fields may alias the slots the loop
// writes, so each store reloaded them (the demo's rebuild stage took 3.3-3.7 s instead of 2.9).
// row(i, first, group, tmp) lists particle i's row from slot first and returns its count.
template <class Row>
Index host_pack_rows(NeighborView nl, Index n, Row row) {
  Index maxc = 0;
#pragma omp parallel reduction(max : maxc) firstprivate(nl, row)
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const Index lo = Index((static_cast<long long>(n) * t) / nt), hi = Index((static_cast<long long>(n) * (t + 1)) / nt);
    Index next = lo * nl.max_nb;
    std::vector<Index> group(static_cast<std::size_t>(nl.max_nb));   // the rows' scratch
    std::vector<Index> tmp(static_cast<std::size_t>(nl.max_nb));
    for (Index i = lo; i < hi; ++i) {
      const Index cnt = row(i, next, group.data(), tmp.data());
      nl.row[i] = next;
      nl.count[i] = cnt;
      next += cnt < nl.max_nb ? cnt : nl.max_nb;
      maxc = cnt > maxc ? cnt : maxc;
    }
  }
  return maxc;
}
#endif

}  // namespace

#if !defined(DRYDEM_OFFLOAD)
Index neighbor_filter(ParticleView p, NeighborView outer, Box box, NeighborView nl, Real skin, Real extra_cut,
                      Real extra_above) {
  return host_pack_rows(nl, p.n, [=](Index i, Index first, Index* group, Index* tmp) {
    return filter_row(p, outer, box, nl, skin, extra_cut, extra_above, i, first, group, tmp);
  });
}
#else
// A device's row from the outer row: each candidate written to the next slot, which advances
// only past one in reach (build_row's way).
Index neighbor_filter(ParticleView p, NeighborView outer, Box box, NeighborView nl, Real skin, Real extra_cut,
                      Real extra_above) {
  const Index n = p.n;
  Index maxc = 0;
  DRYDEM_FOR_REDUCE((reduction(max : maxc)), (maxc), firstprivate(p, outer, box, nl, skin, extra_cut, extra_above))
  for (Index i = 0; i < n; ++i) {
    const Real xi = p.x[i], yi = p.y[i], zi = p.z[i], Ri = p.radius[i], hsi = p.hs[i];
    p.x0[i] = xi; p.y0[i] = yi; p.z0[i] = zi;
    const Index oc = listed(outer, i), max_nb = nl.max_nb;
    Index cnt = 0;
    for (Index k = 0; k < oc; ++k) {
      const Index j = outer.nbr[nb_slot(outer, i, k)];
      const Candidate q = candidate(p, box, xi, yi, zi, Ri, hsi, j, skin, extra_cut, extra_above);
      if (cnt < max_nb) nl.nbr[nb_slot(nl, i, cnt)] = j;
      cnt += Index(q.d2 < q.rc * q.rc);
    }
    nl.count[i] = cnt;
    maxc = cnt > maxc ? cnt : maxc;
  }
  return maxc;
}
#endif

Index neighbor_build(ParticleView p, CellListView cl, Box box, NeighborView nl, Real skin, Real extra_cut,
                     Real extra_above) {
  const Index n = p.n;
  const CellGrid g = cl.grid;
  const Index* cell_start = cl.start;
  Index maxc = 0;
#if defined(DRYDEM_OFFLOAD)
  DRYDEM_FOR_REDUCE((reduction(max : maxc)), (maxc), firstprivate(p, g, box, cell_start, nl))
  for (Index i = 0; i < n; ++i) {
    const Index cnt = build_row(p, g, cell_start, box, nl, skin, extra_cut, extra_above, i, i, n);
    nl.count[i] = cnt;
    maxc = cnt > maxc ? cnt : maxc;
  }
#else
  const int f = run_axis(g);
  maxc = host_pack_rows(nl, n, [=](Index i, Index first, Index* group, Index* tmp) {
    return host_row(p, g, cell_start, box, nl, skin, extra_cut, extra_above, f, i, first, group, tmp);
  });
#endif
  return maxc;
}

namespace {

// Without branches (| on the tests, not ||): whether a slot holds history is as random as the
// contacts, and a branch on it is mispredicted about as often as it is taken.
DRYDEM_INLINE Index carries_history(const NeighborView& nl, Index s) {
  return Index(nl.flag[s] != 0) | Index(nl.zx[s] != Real(0)) | Index(nl.zy[s] != Real(0)) | Index(nl.zz[s] != Real(0));
}

}  // namespace

Index history_count(NeighborView nl, Index* cnt) {
  const Index n = nl.n;
  Index total = 0;
  DRYDEM_FOR_REDUCE((reduction(+ : total)), (total), firstprivate(nl, cnt))
  for (Index i = 0; i < n; ++i) {
    const Index c = listed(nl, i);
    Index m = 0;
    for (Index k = 0; k < c; ++k) m += carries_history(nl, nb_slot(nl, i, k));
    cnt[i] = m;
    total += m;
  }
  return total;
}

void history_pack(NeighborView nl, HistoryView pk) {
  const Index n = nl.n;
  const bool bonds = nl.bl != nullptr && pk.bl != nullptr;
  DRYDEM_FOR(firstprivate(nl, pk, bonds))
  for (Index i = 0; i < n; ++i) {
    const Index c = listed(nl, i);
    // Every slot is written to the next entry, which advances only past one that holds
    // history: a slot without is overwritten by the next that has some, and once the
    // particle's entries are full the rest hold none.
    Index e = pk.start[i];
    const Index end = pk.start[i + 1];
    for (Index k = 0; k < c && e < end; ++k) {
      const Index s = nb_slot(nl, i, k);
      pk.nbr[e] = nl.nbr[s];
      pk.zx[e] = nl.zx[s]; pk.zy[e] = nl.zy[s]; pk.zz[e] = nl.zz[s];
      pk.flag[e] = nl.flag[s];
      if (bonds) {
        pk.bl[e] = nl.bl[s]; pk.btw[e] = nl.btw[s];
        pk.bsx[e] = nl.bsx[s]; pk.bsy[e] = nl.bsy[s]; pk.bsz[e] = nl.bsz[s];
        pk.bpx[e] = nl.bpx[s]; pk.bpy[e] = nl.bpy[s]; pk.bpz[e] = nl.bpz[s];
      }
      e += carries_history(nl, s);
    }
  }
}

namespace {

// The carry with and without bonds: the bonds' sixteen pointers would crowd the registers of
// the loop that has none.
template <bool kBonds>
void carry(NeighborView nl, HistoryView old, const Index* perm) {
  const Index n = nl.n;
  Index* inv = old.inv;
  // The new list's slots start empty, and each old particle's new index.
  DRYDEM_FOR(firstprivate(nl, perm, inv))
  for (Index i = 0; i < n; ++i) {
    inv[perm ? perm[i] : i] = i;   // no perm: the same order
    const Index cnt = listed(nl, i);
    for (Index k = 0; k < cnt; ++k) {
      const Index s = nb_slot(nl, i, k);
      nl.zx[s] = 0; nl.zy[s] = 0; nl.zz[s] = 0; nl.flag[s] = 0;
      if (kBonds) {
        nl.bl[s] = 0; nl.btw[s] = 0;
        nl.bsx[s] = 0; nl.bsy[s] = 0; nl.bsz[s] = 0;
        nl.bpx[s] = 0; nl.bpy[s] = 0; nl.bpz[s] = 0;
      }
    }
  }
  // Each packed entry to its pair's slot in the new list, where the pair is still listed: a
  // full list holds it under both particles (each its own entry), a half list under the
  // smaller new index, the history negated where that is the other particle. The entries are
  // a few a particle, so this reads far less than a search from every new slot would; no two
  // entries share a slot.
  DRYDEM_FOR(firstprivate(nl, old, inv))
  for (Index oa = 0; oa < old.n; ++oa) {
    const Index na = inv[oa];
    for (Index e = old.start[oa], e1 = old.start[oa + 1]; e < e1; ++e) {
      const Index nb = inv[old.nbr[e]];
      const bool mine = !old.half || na < nb;
      const Index owner = mine ? na : nb, other = mine ? nb : na;
      const Real sign = mine ? Real(1) : Real(-1);
      const Index cnt = listed(nl, owner);
      Index s = -1;
      for (Index k = 0; k < cnt; ++k) {
        const Index t = nb_slot(nl, owner, k);
        if (nl.nbr[t] == other) {
          s = t;
          break;
        }
      }
      if (s < 0) continue;   // no longer listed: its history ends
      nl.zx[s] = sign * old.zx[e]; nl.zy[s] = sign * old.zy[e]; nl.zz[s] = sign * old.zz[e];
      nl.flag[s] = old.flag[e];
      if (kBonds) {
        // Rest length and twist are the same from both sides; shear and bending flip.
        nl.bl[s] = old.bl[e];
        nl.btw[s] = old.btw[e];
        nl.bsx[s] = sign * old.bsx[e]; nl.bsy[s] = sign * old.bsy[e]; nl.bsz[s] = sign * old.bsz[e];
        nl.bpx[s] = sign * old.bpx[e]; nl.bpy[s] = sign * old.bpy[e]; nl.bpz[s] = sign * old.bpz[e];
      }
    }
  }
}

}  // namespace

void carry_history(NeighborView nl, HistoryView old, const Index* perm) {
  if (nl.bl != nullptr && old.bl != nullptr)
    carry<true>(nl, old, perm);
  else
    carry<false>(nl, old, perm);
}

}  // namespace drydem

namespace drydem {

void z_range(ParticleView p, Real* lo, Real* hi) {
  const Index n = p.n;
  Real zmin = p.n ? Real(3e38) : Real(0), zmax = p.n ? Real(-3e38) : Real(0);
  DRYDEM_FOR_REDUCE((reduction(min : zmin) reduction(max : zmax)), (zmin, zmax), firstprivate(p))
  for (Index i = 0; i < n; ++i) {
    zmin = p.z[i] < zmin ? p.z[i] : zmin;
    zmax = p.z[i] > zmax ? p.z[i] : zmax;
  }
  *lo = zmin;
  *hi = zmax;
}

}  // namespace drydem
