// drydem host: the cell list of the neighbour search, as one component. It owns the grid's
// shape and its device arrays, and builds them in the kernels' named passes (cell_sort: count,
// scan, scatter, sort by id); the neighbour search reads it through its view.
#pragma once
#include <cstddef>
#include "drydem/device_array.hpp"
#include "kernels.hpp"

namespace drydem {

// Blocks of the exclusive scan (kernels/cell_sort.cpp), for the cells and the body map alike.
inline constexpr Index kScanBlocks = 256;

// The grid for particles whose centres lie in [zlo, zhi], with cells at least `cell` wide.
// Periodic x and y: whole cells across lx and ly. Otherwise one column. The open top keeps at
// most 4 n / (nx ny) + 16 layers, which grow instead (a particle flung far up must not blow up
// the grid; a cell may be larger than the cutoff, never smaller).
CellGrid cell_grid_for(double cell, double zlo, double zhi, Index n, bool periodic, double lx, double ly);

class CellList {
 public:
  // Sorts the particles of p into grid g: afterwards order() maps a sorted slot to its
  // particle, and view() holds each cell's first slot.
  void sort(ParticleView p, const CellGrid& g);
  CellListView view() const;
  const Index* order() const { return order_.device(); }   // device address
  const CellGrid& grid() const { return grid_; }
  std::size_t bytes() const {
    return cell_.bytes() + order_.bytes() + count_.bytes() + start_.bytes() + cursor_.bytes() + block_sums_.bytes();
  }

 private:
  void fit(Index n, Index cells);
  CellGrid grid_;
  DeviceArray<Index> cell_, count_, start_, cursor_, order_, block_sums_;
};

}  // namespace drydem
