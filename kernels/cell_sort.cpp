// cell_sort: particles binned into cells in three named passes (count, exclusive scan,
// scatter), then each cell's slots sorted by particle id so the order is deterministic.
#include <omp.h>
#include <algorithm>
#include <cmath>
#include <vector>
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

#if !defined(DRYDEM_OFFLOAD)
namespace {

// The host's count and scatter, where each thread's histogram fits (a few entries a particle):
// each thread counts its own run of entries into its own histogram, then scatters them in order
// from its own offsets in each bin. No atomics: with few bins, as the bodies' sort has (the free
// spheres all in one), every thread would increment the same counters (the demo's member sort
// took 0.76 s on 2 threads against 0.15 s on 1). The order inside a bin is the entries' (stable).
bool host_count_scatter(const Index* key, Index n, Index nbins, Index* count, Index* start, Index* order) {
  const int T = omp_get_max_threads();
  if (static_cast<long long>(nbins) * T > std::max<long long>(4LL * n, 1LL << 16)) return false;
  std::vector<Index> hist(static_cast<std::size_t>(nbins) * T, 0);   // hist[t * nbins + c]
  std::vector<Index> part(static_cast<std::size_t>(T) + 1, 0);        // each thread's bins' entries
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const Index lo = Index(static_cast<long long>(n) * t / nt), hi = Index(static_cast<long long>(n) * (t + 1) / nt);
    Index* h = hist.data() + static_cast<std::size_t>(nbins) * t;
    for (Index i = lo; i < hi; ++i) ++h[key[i]];
#pragma omp barrier
    // Thread t's bins: each bin's threads' offsets in it (exclusive, in thread order) and its count.
    const Index blo = Index(static_cast<long long>(nbins) * t / nt);
    const Index bhi = Index(static_cast<long long>(nbins) * (t + 1) / nt);
    Index block = 0;
    for (Index c = blo; c < bhi; ++c) {
      Index s = 0;
      for (int u = 0; u < nt; ++u) {
        Index& v = hist[static_cast<std::size_t>(nbins) * u + c];
        const Index x = v;
        v = s;
        s += x;
      }
      count[c] = s;
      block += s;
    }
    part[static_cast<std::size_t>(t) + 1] = block;
#pragma omp barrier
    Index base = 0;
    for (int u = 0; u <= t; ++u) base += part[static_cast<std::size_t>(u)];
    for (Index c = blo; c < bhi; ++c) {
      start[c] = base;
      base += count[c];
    }
    if (t == nt - 1) start[nbins] = base;
#pragma omp barrier
    for (Index i = lo; i < hi; ++i) {
      const Index c = key[i];
      order[start[c] + h[c]++] = i;
    }
  }
  return true;
}

}  // namespace
#endif

// The device's (and a host's with many bins): atomic counts, a scan, atomic cursors.
static void atomic_count_scatter(const Index* key, Index n, Index nbins, Index* count, Index* start, Index* cursor,
                          Index* order, Index* bs, Index nb) {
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
}

// Each of the first nsorted bins in id order: an insertion sort (bins hold tens to hundreds of
// entries), so the order does not depend on the scatter's timing.
static void sort_bins_by_id(const ParticleId* id, Index nsorted, const Index* start, Index* order) {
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

void bin_sort(const Index* key, const ParticleId* id, Index n, Index nbins, Index* count, Index* start,
              Index* cursor, Index* order, Index* bs, Index nb, Index nsorted) {
  if (nsorted < 0 || nsorted > nbins) nsorted = nbins;
#if !defined(DRYDEM_OFFLOAD)
  if (!host_count_scatter(key, n, nbins, count, start, order))
#endif
    atomic_count_scatter(key, n, nbins, count, start, cursor, order, bs, nb);
  sort_bins_by_id(id, nsorted, start, order);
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
