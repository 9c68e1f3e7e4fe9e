// drydem host: LAMMPS and LIGGGHTS files. `drydem import` reads an atom_style sphere data file
// or a dump custom text file into a drydem CSV scene; `drydem export` writes a run's frames
// as a dump custom file (docs/output.md, "LAMMPS dump").
#pragma once
#include <array>
#include <string>
#include <vector>
#include "scene.hpp"

namespace drydem {

// The orthogonal box of a LAMMPS file: [lo, hi] per axis, periodic where the boundary is "pp".
struct LammpsBox {
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  std::array<bool, 3> periodic{false, false, false};
  std::array<std::string, 3> flags;   // a dump's boundary flags per axis ("pp", "ff", "fm"); "" for a data file
};

// What `drydem import` read: the spheres in file order (SI: LAMMPS units si), the box, and
// which optional quantities the file had.
struct LammpsImport {
  Scene scene;                  // body: -1, or mol - 1 for a dump's mol column (mol 0: -1)
  LammpsBox box;
  std::string format;           // "lammps-data" or "lammps-dump"
  long long timestep = -1;      // the dump snapshot's TIMESTEP
  std::size_t snapshots = 0;    // dump snapshots read (up to the chosen one)
  std::vector<double> density;  // data file: the density column, per atom
  bool velocities = false, angular = false, mol = false;
};

// Readers; every problem is a ConfigError "PATH:LINE: what is wrong".
LammpsImport read_lammps_data(const std::string& path);
// snapshot: "first", "last" or a TIMESTEP value.
LammpsImport read_lammps_dump(const std::string& path, const std::string& snapshot = "last");
// "lammps-dump" when the first non-blank line starts with "ITEM:", else "lammps-data".
std::string detect_lammps_format(const std::string& path);

}  // namespace drydem
