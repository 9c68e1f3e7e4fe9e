#include "cell_list.hpp"
#include <algorithm>
#include <cmath>
#include <limits>

namespace drydem {

CellGrid cell_grid_for(double cell, double zlo, double zhi, Index n, bool periodic, double lx, double ly) {
  CellGrid g;
  if (periodic) {
    g.nx = std::max<Index>(1, Index(lx / cell));
    g.ny = std::max<Index>(1, Index(ly / cell));
    g.cx = Real(lx / g.nx);
    g.cy = Real(ly / g.ny);
  } else {
    g.nx = g.ny = 1;
    g.cx = g.cy = Real(std::numeric_limits<float>::max());
  }
  const double range = zhi - zlo;
  const double layers = std::floor(range / cell) + 1;
  const double max_layers = std::max(1.0, 4.0 * n / std::max<double>(1, double(g.nx) * g.ny) + 16);
  g.nz = Index(std::min(layers, max_layers));
  g.cz = Real(std::max(cell, range / g.nz * (1 + 1e-9)));
  g.zlo = Real(zlo);
  // The cell order, and so the particles' (the store is sorted by cell): the axis with the
  // fewest cells fastest, the one with the most slowest (ties: x, y, z). A particle's search
  // reads three rows of cells along the slowest axis; in a wide, flat packing those lie within
  // a few thousand particles of it (in the cache), where x fastest would span three whole
  // layers.
  const Index count[3] = {g.nx, g.ny, g.nz};
  int axis[3] = {0, 1, 2};
  for (int k = 1; k < 3; ++k)   // insertion sort: stable, three entries
    for (int m = k; m > 0 && count[axis[m]] < count[axis[m - 1]]; --m) std::swap(axis[m], axis[m - 1]);
  Index stride[3] = {1, 1, 1}, s = 1;
  for (int a : axis) { stride[a] = s; s *= count[a]; }
  g.sx = stride[0]; g.sy = stride[1]; g.sz = stride[2];
  return g;
}

// The arrays for n particles in `cells` cells. The per-cell arrays only grow.
void CellList::fit(Index n, Index cells) {
  if (count_.size() < static_cast<std::size_t>(cells)) {
    count_.assign(cells, 0);
    cursor_.assign(cells, 0);
    start_.assign(static_cast<std::size_t>(cells) + 1, 0);
  }
  if (cell_.size() != static_cast<std::size_t>(n)) {
    cell_.assign(n, 0);
    order_.assign(n, 0);
  }
  if (block_sums_.size() == 0) block_sums_.assign(kScanBlocks, 0);
}

void CellList::sort(ParticleView p, const CellGrid& g) {
  grid_ = g;
  fit(p.n, g.cells());
  cell_sort(p, view());
}

CellListView CellList::view() const {
  CellListView v;
  v.grid = grid_;
  v.cell = cell_.device();
  v.count = count_.device();
  v.start = start_.device();
  v.cursor = cursor_.device();
  v.order = order_.device();
  v.block_sums = block_sums_.device();
  v.nblocks = kScanBlocks;
  return v;
}

}  // namespace drydem
