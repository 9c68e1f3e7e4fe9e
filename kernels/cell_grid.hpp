// The cell grid of the neighbour search: its shape, and the one place that maps a position to
// its cell. cell_sort (the binning) and neighbor_build (the search) both use cell_coords, so the
// two can never disagree about where a particle lies.
#pragma once
#include <cmath>
#include "drydem/types.hpp"

namespace drydem {

// Uniform cell grid: periodic in x and y, clamped in z between zlo and zlo + nz * cz.
struct CellGrid {
  Index nx = 1, ny = 1, nz = 1;
  Real cx = 1, cy = 1, cz = 1;   // cell edge lengths, m (each >= cutoff + skin)
  Real zlo = 0;
  Index sx = 1, sy = 1, sz = 1;   // strides of the linear cell index (host/cell_list.cpp sets them)
  Index cells() const { return nx * ny * nz; }
};

inline Index clampi(Index v, Index lo, Index hi) { return v < lo ? lo : (v > hi ? hi : v); }

// The cell coordinates of a position: floor of x / cx (and so on), clamped into the grid (a
// particle outside the box in z is kept in the first or last layer).
inline void cell_coords(const CellGrid& g, Real x, Real y, Real z, Index& ix, Index& iy, Index& iz) {
  ix = clampi(static_cast<Index>(std::floor(x / g.cx)), 0, g.nx - 1);
  iy = clampi(static_cast<Index>(std::floor(y / g.cy)), 0, g.ny - 1);
  iz = clampi(static_cast<Index>(std::floor((z - g.zlo) / g.cz)), 0, g.nz - 1);
}

// The linear cell index: the grid's strides, which put the axis with the fewest cells fastest.
inline Index cell_index(const CellGrid& g, Index ix, Index iy, Index iz) { return ix * g.sx + iy * g.sy + iz * g.sz; }

inline Index cell_of(const CellGrid& g, Real x, Real y, Real z) {
  Index ix, iy, iz;
  cell_coords(g, x, y, z, ix, iy, iz);
  return cell_index(g, ix, iy, iz);
}

}  // namespace drydem
