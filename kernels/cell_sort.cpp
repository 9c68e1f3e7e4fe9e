// cell_sort: particles binned into cells in three named passes (count, exclusive scan,
// scatter), then each cell's slots sorted by particle id so the order is deterministic.
#include <cmath>
#include "drydem/offload.hpp"
#include "kernels.hpp"

namespace drydem {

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

void bin_sort(const Index* key, const ParticleId* id, Index n, Index nbins, Index* count, Index* start,
              Index* cursor, Index* order, Index* bs, Index nb, Index nsorted) {
  if (nsorted < 0 || nsorted > nbins) nsorted = nbins;
  DRYDEM_FOR(firstprivate(count))
  for (Index c = 0; c < nbins; ++c) count[c] = 0;
  // count
  DRYDEM_FOR(firstprivate(key, count))
  for (Index i = 0; i < n; ++i) {
    DRYDEM_ATOMIC_UPDATE
    count[key[i]] += 1;
  }
  exclusive_scan(count, start, nbins, bs, nb);
  DRYDEM_FOR(firstprivate(cursor, start))
  for (Index c = 0; c < nbins; ++c) cursor[c] = start[c];
  // scatter
  DRYDEM_FOR(firstprivate(key, cursor, order))
  for (Index i = 0; i < n; ++i) {
    Index pos;
    DRYDEM_ATOMIC_CAPTURE
    pos = cursor[key[i]]++;
    order[pos] = i;
  }
  // order: insertion sort of each bin by id (bins hold tens to hundreds of entries)
  DRYDEM_FOR(firstprivate(id, start, order))
  for (Index c = 0; c < nsorted; ++c) {
    const Index lo = start[c], hi = start[c + 1];
    for (Index a = lo + 1; a < hi; ++a) {
      const Index v = order[a];
      const ParticleId k = id[v];
      Index b = a - 1;
      while (b >= lo && id[order[b]] > k) {
        order[b + 1] = order[b];
        --b;
      }
      order[b + 1] = v;
    }
  }
}

void cell_sort(ParticleView p, CellListView cl) {
  const Index n = p.n;
  const CellGrid g = cl.grid;
  Index* cell = cl.cell;
  DRYDEM_FOR(firstprivate(p, g, cell))
  for (Index i = 0; i < n; ++i) cell[i] = cell_of(g, p.x[i], p.y[i], p.z[i]);
  bin_sort(cell, p.id, n, g.cells(), cl.count, cl.start, cl.cursor, cl.order, cl.block_sums, cl.nblocks);
}

void body_keys(ParticleView p, Index nbodies, Index* key) {
  const Index n = p.n;
  DRYDEM_FOR(firstprivate(p, key))
  for (Index i = 0; i < n; ++i) key[i] = p.body[i] >= 0 ? p.body[i] : nbodies;
}

}  // namespace drydem
