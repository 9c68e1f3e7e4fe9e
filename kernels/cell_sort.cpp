// cell_sort: particles binned into cells in three named passes (count, exclusive scan,
// scatter), then each cell's slots sorted by particle id so the order is deterministic.
#include <cmath>
#include "drydem/offload.hpp"
#include "kernels.hpp"

namespace drydem {
namespace {

inline Index clampi(Index v, Index lo, Index hi) { return v < lo ? lo : (v > hi ? hi : v); }

inline Index cell_of(const CellGrid& g, Real x, Real y, Real z) {
  const Index ix = clampi(static_cast<Index>(std::floor(x / g.cx)), 0, g.nx - 1);
  const Index iy = clampi(static_cast<Index>(std::floor(y / g.cy)), 0, g.ny - 1);
  const Index iz = clampi(static_cast<Index>(std::floor((z - g.zlo) / g.cz)), 0, g.nz - 1);
  return (iz * g.ny + iy) * g.nx + ix;
}

}  // namespace

void exclusive_scan(const Index* in, Index* out, Index n, Index* bs, Index nb) {
  const Index chunk = (n + nb - 1) / nb;
  // cell_sort.scan.blocks: sum of each block
  DRYDEM_FOR(firstprivate(in, bs))
  for (Index b = 0; b < nb; ++b) {
    Index s = 0;
    const Index hi = (b + 1) * chunk < n ? (b + 1) * chunk : n;
    for (Index i = b * chunk; i < hi; ++i) s += in[i];
    bs[b] = s;
  }
  // cell_sort.scan.spine: the block sums scanned by one thread (nb is small)
  DRYDEM_FOR(firstprivate(bs, out))
  for (Index t = 0; t < 1; ++t) {
    Index acc = 0;
    for (Index b = 0; b < nb; ++b) {
      const Index v = bs[b];
      bs[b] = acc;
      acc += v;
    }
    out[n] = acc;
  }
  // cell_sort.scan.fill: each block scanned from its offset
  DRYDEM_FOR(firstprivate(in, bs, out))
  for (Index b = 0; b < nb; ++b) {
    Index acc = bs[b];
    const Index hi = (b + 1) * chunk < n ? (b + 1) * chunk : n;
    for (Index i = b * chunk; i < hi; ++i) {
      out[i] = acc;
      acc += in[i];
    }
  }
}

void cell_sort(ParticleView p, CellGrid g, Index* cell, Index* cell_count, Index* cell_start,
               Index* cursor, Index* order, Index* bs, Index nb) {
  const Index n = p.n, nc = g.cells();
  DRYDEM_FOR(firstprivate(cell_count))
  for (Index c = 0; c < nc; ++c) cell_count[c] = 0;
  // cell_sort.count
  DRYDEM_FOR(firstprivate(p, g, cell, cell_count))
  for (Index i = 0; i < n; ++i) {
    const Index c = cell_of(g, p.x[i], p.y[i], p.z[i]);
    cell[i] = c;
    DRYDEM_ATOMIC_UPDATE
    cell_count[c] += 1;
  }
  exclusive_scan(cell_count, cell_start, nc, bs, nb);
  DRYDEM_FOR(firstprivate(cursor, cell_start))
  for (Index c = 0; c < nc; ++c) cursor[c] = cell_start[c];
  // cell_sort.scatter
  DRYDEM_FOR(firstprivate(cell, cursor, order))
  for (Index i = 0; i < n; ++i) {
    Index pos;
    DRYDEM_ATOMIC_CAPTURE
    pos = cursor[cell[i]]++;
    order[pos] = i;
  }
  // cell_sort.order: insertion sort of each cell by id (cells hold tens of particles)
  DRYDEM_FOR(firstprivate(p, cell_start, order))
  for (Index c = 0; c < nc; ++c) {
    const Index lo = cell_start[c], hi = cell_start[c + 1];
    for (Index a = lo + 1; a < hi; ++a) {
      const Index v = order[a];
      const ParticleId key = p.id[v];
      Index b = a - 1;
      while (b >= lo && p.id[order[b]] > key) {
        order[b + 1] = order[b];
        --b;
      }
      order[b + 1] = v;
    }
  }
}

}  // namespace drydem
