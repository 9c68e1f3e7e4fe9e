// neighbor_build: a full Verlet list from the cell-sorted store, and the carry of contact
// history from the previous list by neighbour identity.
#include <cmath>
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

}  // namespace

Index neighbor_build(ParticleView p, CellListView cl, Box box, NeighborView nl, Real skin, Real extra_cut,
                     Real extra_above) {
  const Index n = p.n;
  const CellGrid g = cl.grid;
  const Index* cell_start = cl.start;
  Index maxc = 0;
  DRYDEM_FOR_REDUCE((reduction(max : maxc)), (maxc), firstprivate(p, g, box, cell_start, nl))
  for (Index i = 0; i < n; ++i) {
    const Real xi = p.x[i], yi = p.y[i], zi = p.z[i], Ri = p.radius[i];
    const BodyId bi = p.body[i];
    p.x0[i] = xi; p.y0[i] = yi; p.z0[i] = zi;
    Index cx, cy, cz;
    cell_coords(g, xi, yi, zi, cx, cy, cz);
    Index cnt = 0;
    for (Index oz = -1; oz <= 1; ++oz) {
      const Index z = cz + oz;
      if (z < 0 || z >= g.nz) continue;
      for (Index oy = -1; oy <= 1; ++oy) {
        if (!offset_used(oy, g.ny)) continue;
        const Index y = (cy + oy + g.ny) % g.ny;
        for (Index ox = -1; ox <= 1; ++ox) {
          if (!offset_used(ox, g.nx)) continue;
          const Index x = (cx + ox + g.nx) % g.nx;
          const Index c = cell_index(g, x, y, z);
          // A cell's particles are the contiguous indices [start, end); the half list keeps only
          // j > i, so it starts past i and skips a cell below i without reading it.
          const Index j0 = cell_start[c], j1 = cell_start[c + 1];
          for (Index j = nl.half && j0 <= i ? i + 1 : j0; j < j1; ++j) {
            if (j == i) continue;
            if (bi >= 0 && p.body[j] == bi) continue;   // one rigid body: never a pair
            const Real dx = min_image(xi - p.x[j], box.lx, box.periodic_x);
            const Real dy = min_image(yi - p.y[j], box.ly, box.periodic_y);
            const Real dz = zi - p.z[j];
            const Real ztop = zi > p.z[j] ? zi : p.z[j];
            const Real rc = Ri + p.radius[j] + skin + (ztop + skin >= extra_above ? extra_cut : Real(0));
            if (dx * dx + dy * dy + dz * dz < rc * rc) {
              if (cnt < nl.max_nb) nl.nbr[nb_slot(i, cnt, n, nl.max_nb)] = j;
              ++cnt;
            }
          }
        }
      }
    }
    nl.count[i] = cnt;
    maxc = cnt > maxc ? cnt : maxc;
  }
  return maxc;
}

void carry_history(NeighborView nl, NeighborView old, const Index* perm) {
  const Index n = nl.n;
  const bool bonds = nl.bl != nullptr && old.bl != nullptr;
  DRYDEM_FOR(firstprivate(nl, old, perm, bonds))
  for (Index i = 0; i < n; ++i) {
    const Index oi = perm[i];
    const Index cnt = nl.count[i] < nl.max_nb ? nl.count[i] : nl.max_nb;
    const Index ocnt = old.count[oi] < old.max_nb ? old.count[oi] : old.max_nb;
    for (Index k = 0; k < cnt; ++k) {
      const Index s = nb_slot(i, k, n, nl.max_nb);
      const Index oj = perm[nl.nbr[s]];
      Real zx = 0, zy = 0, zz = 0;
      std::uint8_t fl = 0;
      Index from = -1;
      Real sign = 1;   // -1: the history as seen from the other particle of the pair
      for (Index q = 0; q < ocnt; ++q) {
        const Index os = nb_slot(oi, q, old.n, old.max_nb);
        if (old.nbr[os] == oj) {
          zx = old.zx[os]; zy = old.zy[os]; zz = old.zz[os]; fl = old.flag[os];
          from = os;
          break;
        }
      }
      if (from < 0 && old.half) {   // stored from the other side: the spring seen from j
        const Index jcnt = old.count[oj] < old.max_nb ? old.count[oj] : old.max_nb;
        for (Index q = 0; q < jcnt; ++q) {
          const Index os = nb_slot(oj, q, old.n, old.max_nb);
          if (old.nbr[os] == oi) {
            zx = -old.zx[os]; zy = -old.zy[os]; zz = -old.zz[os]; fl = old.flag[os];
            from = os;
            sign = -1;
            break;
          }
        }
      }
      nl.zx[s] = zx; nl.zy[s] = zy; nl.zz[s] = zz; nl.flag[s] = fl;
      if (bonds) {
        // Rest length and twist are the same from both sides; shear and bending flip.
        const bool has = from >= 0;
        nl.bl[s] = has ? old.bl[from] : Real(0);
        nl.btw[s] = has ? old.btw[from] : Real(0);
        nl.bsx[s] = has ? sign * old.bsx[from] : Real(0);
        nl.bsy[s] = has ? sign * old.bsy[from] : Real(0);
        nl.bsz[s] = has ? sign * old.bsz[from] : Real(0);
        nl.bpx[s] = has ? sign * old.bpx[from] : Real(0);
        nl.bpy[s] = has ? sign * old.bpy[from] : Real(0);
        nl.bpz[s] = has ? sign * old.bpz[from] : Real(0);
      }
    }
  }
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
