// drydem import FILE --out scene.csv: a LAMMPS/LIGGGHTS atom_style sphere data file or dump
// custom file -> a drydem CSV scene and the TOML lines that run it.
// drydem export RUN_DIR --format lammps-dump --out FILE: run.h5 (or scene.h5) -> dump custom.
// Both are in SI units (LAMMPS `units si`); numbers are written with 17 significant digits,
// so that a double survives the round trip exactly.
#include "lammps.hpp"
#include <hdf5.h>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <unordered_map>
#include <CLI/CLI.hpp>
#include "commands.hpp"
#include "config_cli.hpp"
#include "output.hpp"

namespace fs = std::filesystem;

namespace drydem {
namespace {

// ---------------------------------------------------------------------------------------
// Text helpers

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

std::vector<std::string> tokens(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  for (std::string t; is >> t;) out.push_back(t);
  return out;
}

std::string join(const std::vector<std::string>& v, std::size_t from = 0) {
  std::string s;
  for (std::size_t i = from; i < v.size(); ++i) s += (i > from ? " " : "") + v[i];
  return s;
}

std::string before_comment(const std::string& s) { return s.substr(0, s.find('#')); }

// A finite double, the whole token (strtod rounds correctly: 17 digits give the same double).
bool to_double(const std::string& t, double& v) {
  if (t.empty()) return false;
  errno = 0;
  char* end = nullptr;
  v = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size() && std::isfinite(v) && errno != ERANGE;
}

bool to_int(const std::string& t, long long& v) {
  if (t.empty()) return false;
  errno = 0;
  char* end = nullptr;
  v = std::strtoll(t.c_str(), &end, 10);
  return end == t.c_str() + t.size() && errno != ERANGE;
}

std::string fmt17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// Reads a file line by line and names the line in its errors.
struct Lines {
  std::ifstream in;
  std::string path, line;
  std::size_t no = 0;
  explicit Lines(const std::string& p) : in(p), path(p) {
    if (!in) throw ConfigError("cannot open '" + p + "'");
  }
  bool next() {
    if (!std::getline(in, line)) return false;
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  }
  // The next line with something in it (before a comment when strip): false at the end.
  bool next_nonblank(bool strip = true) {
    while (next())
      if (!trim(strip ? before_comment(line) : line).empty()) return true;
    return false;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw ConfigError(path + ":" + std::to_string(no) + ": " + what);
  }
  double number(const std::string& t, const std::string& what) const {
    double v;
    if (!to_double(t, v)) fail(what + ": '" + t + "' is not a finite number");
    return v;
  }
  long long integer(const std::string& t, const std::string& what) const {
    long long v;
    if (!to_int(t, v)) fail(what + ": '" + t + "' is not an integer");
    return v;
  }
};

// ---------------------------------------------------------------------------------------
// Data files (read_data / write_data format)

const char* const kDataSections[] = {
    "Atoms", "Velocities", "Masses", "Ellipsoids", "Lines", "Triangles", "Bodies", "Bonds",
    "Angles", "Dihedrals", "Impropers", "Pair Coeffs", "PairIJ Coeffs", "Bond Coeffs",
    "Angle Coeffs", "Dihedral Coeffs", "Improper Coeffs", "BondBond Coeffs", "BondAngle Coeffs",
    "MiddleBondTorsion Coeffs", "EndBondTorsion Coeffs", "AngleTorsion Coeffs",
    "AngleAngleTorsion Coeffs", "BondBond13 Coeffs", "AngleAngle Coeffs"};

// The section a line opens ("" when it is none): its words before a comment.
std::string data_section(const std::string& line) {
  const std::string head = join(tokens(before_comment(line)));
  for (const char* s : kDataSections)
    if (head == s) return s;
  return "";
}

const char* const kDataCounts[] = {
    "atoms", "bonds", "angles", "dihedrals", "impropers", "atom types", "bond types", "angle types",
    "dihedral types", "improper types", "extra bond per atom", "extra angle per atom",
    "extra dihedral per atom", "extra improper per atom", "extra special per atom", "ellipsoids",
    "lines", "triangles", "bodies"};

}  // namespace

LammpsImport read_lammps_data(const std::string& path) {
  Lines L(path);
  LammpsImport r;
  r.format = "lammps-data";
  if (!L.next()) throw ConfigError(path + ": the file is empty");   // line 1: the title
  long long natoms = -1;
  bool have_box[3] = {false, false, false};
  std::string section;
  // Header: "N keyword" and "lo hi xlo xhi" lines up to the first section.
  while (L.next()) {
    const auto t = tokens(before_comment(L.line));
    if (t.empty()) continue;
    section = data_section(L.line);
    if (!section.empty()) break;
    std::size_t nnum = 0;
    double num[3];
    while (nnum < t.size() && nnum < 3 && to_double(t[nnum], num[nnum])) ++nnum;
    const std::string key = join(t, nnum);
    if (key == "xy xz yz")
      L.fail("triclinic box ('xy xz yz'): drydem's box is orthogonal; only orthogonal LAMMPS boxes can be imported");
    const char* axes[3] = {"xlo xhi", "ylo yhi", "zlo zhi"};
    bool done = false;
    for (int a = 0; a < 3 && !done; ++a)
      if (key == axes[a]) {
        if (nnum != 2) L.fail("'" + key + "' needs two numbers, lo and hi");
        if (!(num[1] > num[0])) L.fail("'" + key + "': hi must be larger than lo, got " + t[0] + " " + t[1]);
        r.box.lo[a] = num[0];
        r.box.hi[a] = num[1];
        have_box[a] = done = true;
      }
    for (const char* k : kDataCounts)
      if (!done && key == k) {
        long long n;
        if (nnum != 1 || !to_int(t[0], n) || n < 0) L.fail("'" + key + "' needs one count >= 0, got '" + trim(L.line) + "'");
        if (key == "atoms") natoms = n;
        done = true;
      }
    if (!done) {
      if (nnum == 0)
        L.fail("expected a header line ('N atoms', 'lo hi xlo xhi', ...) or a section ('Atoms # sphere', 'Velocities', ...), got '" +
               trim(L.line) + "'");
      L.fail("unknown header keyword '" + key + "'");
    }
  }
  if (natoms < 0) throw ConfigError(path + ": no 'N atoms' line in the header");
  for (int a = 0; a < 3; ++a)
    if (!have_box[a]) throw ConfigError(path + std::string(": no '") + "xyz"[a] + "lo " + "xyz"[a] + "hi' line in the header");
  if (section.empty()) throw ConfigError(path + ": no Atoms section");

  std::unordered_map<long long, std::size_t> row;   // atom id -> index
  std::unordered_map<long long, std::size_t> vline;  // atom id -> line of its velocity
  struct Vel { double v[6]; };
  std::vector<Vel> vel;
  std::vector<long long> vel_id;
  bool have_atoms = false;
  // Reads the n lines of a section, calling f(tokens) for each.
  auto body_lines = [&](const std::string& name, long long n, auto&& f) {
    for (long long k = 0; k < n; ++k) {
      if (!L.next_nonblank())
        L.fail("the " + name + " section ends after " + std::to_string(k) + " of " + std::to_string(n) +
               " atoms (truncated file?)");
      if (!data_section(L.line).empty())
        L.fail("the " + name + " section ends after " + std::to_string(k) + " of " + std::to_string(n) +
               " atoms, at the '" + data_section(L.line) + "' section (truncated?)");
      f(tokens(before_comment(L.line)));
    }
  };
  while (!section.empty()) {
    const std::string name = section;
    section.clear();
    if (name == "Atoms") {
      if (have_atoms) L.fail("a second Atoms section");
      have_atoms = true;
      const auto hash = L.line.find('#');
      const std::string style = hash == std::string::npos ? "" : trim(L.line.substr(hash + 1));
      if (!style.empty() && style != "sphere")
        L.fail("the Atoms section is atom_style '" + style +
               "'; drydem import reads atom_style sphere (id type diameter density x y z [ix iy iz])");
      body_lines("Atoms", natoms, [&](const std::vector<std::string>& t) {
        if (t.size() != 7 && t.size() != 10)
          L.fail("an Atoms line of atom_style sphere has 7 values (id type diameter density x y z) or 10 (and ix iy iz), got " +
                 std::to_string(t.size()));
        const char* names[10] = {"id", "type", "diameter", "density", "x", "y", "z", "ix", "iy", "iz"};
        const long long id = L.integer(t[0], "column 'id'");
        L.integer(t[1], "column 'type'");
        double v[7];
        for (int k = 2; k < 7; ++k) v[k] = L.number(t[k], std::string("column '") + names[k] + "'");
        for (std::size_t k = 7; k < t.size(); ++k) L.integer(t[k], std::string("column '") + names[k] + "'");
        if (!(v[2] > 0))
          L.fail("column 'diameter': " + t[2] + " (drydem needs spheres of diameter > 0, not point particles)");
        if (!row.emplace(id, r.scene.size()).second) L.fail("atom id " + t[0] + " appears twice");
        const double p[10] = {v[4], v[5], v[6], 0, 0, 0, 0, 0, 0, v[2] / 2};
        r.scene.push(id, -1, p);
        r.density.push_back(v[3]);
      });
    } else if (name == "Velocities") {
      if (r.velocities) L.fail("a second Velocities section");
      r.velocities = r.angular = true;
      body_lines("Velocities", natoms, [&](const std::vector<std::string>& t) {
        if (t.size() != 7)
          L.fail("a Velocities line of atom_style sphere has 7 values (id vx vy vz wx wy wz), got " + std::to_string(t.size()));
        const char* names[7] = {"id", "vx", "vy", "vz", "wx", "wy", "wz"};
        const long long id = L.integer(t[0], "column 'id'");
        Vel w;
        for (int k = 1; k < 7; ++k) w.v[k - 1] = L.number(t[k], std::string("column '") + names[k] + "'");
        if (!vline.emplace(id, L.no).second) L.fail("the velocity of atom " + t[0] + " appears twice");
        vel.push_back(w);
        vel_id.push_back(id);
      });
    } else {
      // A section drydem does not use (Masses, Bonds, ...): skipped up to the next one.
      while (L.next_nonblank()) {
        section = data_section(L.line);
        if (!section.empty()) break;
      }
      continue;
    }
    // After the counted lines only the next section (or the end) may come.
    if (L.next_nonblank()) {
      section = data_section(L.line);
      if (section.empty())
        L.fail("expected a section header after the " + std::to_string(natoms) + " lines of " + name +
               " (the header says " + std::to_string(natoms) + " atoms), got '" + trim(L.line) + "'");
    }
  }
  if (!have_atoms) throw ConfigError(path + ": no Atoms section");
  if (r.scene.size() == 0) throw ConfigError(path + ": the file holds no atoms");
  for (std::size_t k = 0; k < vel.size(); ++k) {
    const auto it = row.find(vel_id[k]);
    if (it == row.end())
      throw ConfigError(path + ":" + std::to_string(vline[vel_id[k]]) + ": Velocities: atom " +
                        std::to_string(vel_id[k]) + " is not in the Atoms section");
    const std::size_t i = it->second;
    Scene& s = r.scene;
    s.vx[i] = vel[k].v[0]; s.vy[i] = vel[k].v[1]; s.vz[i] = vel[k].v[2];
    s.wx[i] = vel[k].v[3]; s.wy[i] = vel[k].v[4]; s.wz[i] = vel[k].v[5];
  }
  return r;
}

// ---------------------------------------------------------------------------------------
// Dump custom text files

namespace {

struct DumpColumns {
  int id = -1, pos[3] = {-1, -1, -1}, radius = -1, v[3] = {-1, -1, -1}, w[3] = {-1, -1, -1}, mol = -1;
  bool scaled[3] = {false, false, false}, diameter = false;
  std::size_t count = 0;
};

DumpColumns dump_columns(const Lines& L, const std::vector<std::string>& cols) {
  DumpColumns c;
  c.count = cols.size();
  std::map<std::string, int> at;
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (!at.emplace(cols[k], static_cast<int>(k)).second) L.fail("ITEM: ATOMS names the column '" + cols[k] + "' twice");
  auto find = [&](const std::string& n) {
    const auto it = at.find(n);
    return it == at.end() ? -1 : it->second;
  };
  const std::string have = " (the columns are: " + join(cols) + ")";
  if ((c.id = find("id")) < 0) L.fail("ITEM: ATOMS has no column 'id'" + have);
  const char* ax[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const std::string n = ax[a];
    for (const std::string& cand : {n, n + "u"})
      if (c.pos[a] < 0) c.pos[a] = find(cand);
    for (const std::string& cand : {n + "s", n + "su"})
      if (c.pos[a] < 0 && (c.pos[a] = find(cand)) >= 0) c.scaled[a] = true;
    if (c.pos[a] < 0) L.fail("ITEM: ATOMS has no column '" + n + "' (nor " + n + "u, " + n + "s, " + n + "su)" + have);
  }
  c.radius = find("radius");
  if (c.radius < 0 && (c.radius = find("diameter")) >= 0) c.diameter = true;
  if (c.radius < 0) L.fail("ITEM: ATOMS has no column 'radius' or 'diameter'" + have);
  auto triple = [&](const char* a, const char* b, const char* d, int (&out)[3]) {
    const char* n[3] = {a, b, d};
    int found = 0;
    for (int k = 0; k < 3; ++k) found += (out[k] = find(n[k])) >= 0;
    if (found != 0 && found != 3)
      for (int k = 0; k < 3; ++k)
        if (out[k] < 0)
          L.fail(std::string("ITEM: ATOMS has '") + n[(k + 1) % 3] + "' or '" + n[(k + 2) % 3] + "' but no column '" + n[k] +
                 "': give all three or none" + have);
  };
  triple("vx", "vy", "vz", c.v);
  triple("omegax", "omegay", "omegaz", c.w);
  c.mol = find("mol");
  return c;
}

}  // namespace

LammpsImport read_lammps_dump(const std::string& path, const std::string& snapshot) {
  long long want = -1;
  const bool first = snapshot == "first", last = snapshot == "last";
  if (!first && !last && (!to_int(snapshot, want) || want < 0))
    throw ConfigError("--snapshot: expected first, last or a TIMESTEP >= 0, got '" + snapshot + "'");
  Lines L(path);
  LammpsImport r, cur;
  r.format = cur.format = "lammps-dump";
  bool found = false, have_step = false, have_box = false;
  long long natoms = -1;
  std::vector<long long> steps;
  while (L.next_nonblank(false)) {
    const std::string item = trim(L.line);
    if (item.rfind("ITEM:", 0) != 0) L.fail("expected an 'ITEM: ...' line, got '" + item + "'");
    const auto words = tokens(item.substr(5));
    const std::string what = join(words);
    auto value_line = [&](const std::string& of) {
      if (!L.next()) L.fail("the file ends after 'ITEM: " + of + "' (truncated?)");
      return trim(L.line);
    };
    if (what == "UNITS") {
      const std::string u = value_line(what);
      if (u != "si") L.fail("the dump is in units '" + u + "'; drydem is SI: write it with units si");
    } else if (what == "TIME") {
      L.number(value_line(what), "ITEM: TIME");
    } else if (what == "TIMESTEP") {
      cur = LammpsImport{};
      cur.format = "lammps-dump";
      cur.timestep = L.integer(value_line(what), "ITEM: TIMESTEP");
      have_step = true;
      have_box = false;
      natoms = -1;
    } else if (what == "NUMBER OF ATOMS") {
      if (!have_step) L.fail("'ITEM: NUMBER OF ATOMS' before 'ITEM: TIMESTEP'");
      natoms = L.integer(value_line(what), "ITEM: NUMBER OF ATOMS");
      if (natoms < 0) L.fail("ITEM: NUMBER OF ATOMS: a count >= 0, got " + std::to_string(natoms));
    } else if (!words.empty() && words[0] == "BOX" && words.size() >= 2 && words[1] == "BOUNDS") {
      if (!have_step) L.fail("'ITEM: BOX BOUNDS' before 'ITEM: TIMESTEP'");
      std::vector<std::string> fl(words.begin() + 2, words.end());
      if (std::find(fl.begin(), fl.end(), "xy") != fl.end())
        L.fail("triclinic box ('BOX BOUNDS xy xz yz'): drydem's box is orthogonal; only orthogonal LAMMPS boxes can be imported");
      if (fl.empty()) fl = {"pp", "pp", "pp"};   // old dumps without flags: periodic
      if (fl.size() != 3) L.fail("ITEM: BOX BOUNDS needs three boundary flags (like 'pp pp ff'), got '" + join(fl) + "'");
      for (int a = 0; a < 3; ++a) {
        const auto& f = fl[static_cast<std::size_t>(a)];
        if (f.size() != 2 || f.find_first_not_of("pfsm") != std::string::npos)
          L.fail("ITEM: BOX BOUNDS: boundary flag '" + f + "' is not two of p, f, s, m");
        cur.box.flags[static_cast<std::size_t>(a)] = f;
        cur.box.periodic[static_cast<std::size_t>(a)] = f == "pp";
      }
      for (int a = 0; a < 3; ++a) {
        if (!L.next()) L.fail("the file ends inside ITEM: BOX BOUNDS (truncated?)");
        const auto t = tokens(L.line);
        if (t.size() == 3) L.fail("triclinic box (a tilt factor on the bounds line): drydem's box is orthogonal");
        if (t.size() != 2) L.fail(std::string("ITEM: BOX BOUNDS: expected '") + "xyz"[a] + "lo " + "xyz"[a] + "hi', got '" + trim(L.line) + "'");
        cur.box.lo[a] = L.number(t[0], std::string("ITEM: BOX BOUNDS ") + "xyz"[a] + "lo");
        cur.box.hi[a] = L.number(t[1], std::string("ITEM: BOX BOUNDS ") + "xyz"[a] + "hi");
        if (!(cur.box.hi[a] > cur.box.lo[a])) L.fail(std::string("ITEM: BOX BOUNDS: ") + "xyz"[a] + "hi must be larger than " + "xyz"[a] + "lo");
      }
      have_box = true;
    } else if (!words.empty() && words[0] == "ATOMS") {
      if (!have_step || natoms < 0 || !have_box)
        L.fail("'ITEM: ATOMS' before the snapshot's TIMESTEP, NUMBER OF ATOMS and BOX BOUNDS");
      const DumpColumns c = dump_columns(L, std::vector<std::string>(words.begin() + 1, words.end()));
      cur.velocities = c.v[0] >= 0;
      cur.angular = c.w[0] >= 0;
      cur.mol = c.mol >= 0;
      const std::size_t item_line = L.no;
      std::unordered_map<long long, std::size_t> seen;
      for (long long k = 0; k < natoms; ++k) {
        const bool more = L.next_nonblank(false);
        if (!more || trim(L.line).rfind("ITEM:", 0) == 0)
          L.fail("the snapshot of TIMESTEP " + std::to_string(cur.timestep) + " ends after " + std::to_string(k) + " of " +
                 std::to_string(natoms) + " atoms (truncated file?; its ITEM: ATOMS is on line " + std::to_string(item_line) + ")");
        const auto t = tokens(L.line);
        if (t.size() != c.count)
          L.fail("an atom line has " + std::to_string(t.size()) + " values; ITEM: ATOMS names " + std::to_string(c.count) + " columns");
        auto col = [&](int k2) { return "column '" + words[static_cast<std::size_t>(k2) + 1] + "'"; };
        auto num = [&](int k2) { return L.number(t[static_cast<std::size_t>(k2)], col(k2)); };
        const long long id = L.integer(t[static_cast<std::size_t>(c.id)], col(c.id));
        double v[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
        for (int a = 0; a < 3; ++a) {
          v[a] = num(c.pos[a]);
          if (c.scaled[a]) v[a] = cur.box.lo[a] + v[a] * (cur.box.hi[a] - cur.box.lo[a]);
          if (c.v[0] >= 0) v[3 + a] = num(c.v[a]);
          if (c.w[0] >= 0) v[6 + a] = num(c.w[a]);
        }
        const double rad = num(c.radius);
        v[9] = c.diameter ? rad / 2 : rad;
        if (!(v[9] > 0)) L.fail(col(c.radius) + ": " + t[static_cast<std::size_t>(c.radius)] + " (drydem needs spheres of radius > 0)");
        int body = -1;
        if (c.mol >= 0) {
          const long long m = L.integer(t[static_cast<std::size_t>(c.mol)], col(c.mol));
          if (m < 0 || m > std::numeric_limits<int>::max()) L.fail(col(c.mol) + ": " + std::to_string(m) + " is not a molecule id >= 0");
          body = static_cast<int>(m) - 1;
        }
        if (!seen.emplace(id, L.no).second) L.fail("atom id " + std::to_string(id) + " appears twice in this snapshot");
        cur.scene.push(id, body, v);
      }
      ++r.snapshots;
      have_step = false;
      steps.push_back(cur.timestep);
      const bool take = last || first || cur.timestep == want;
      if (take) {
        const std::size_t n = r.snapshots;
        r = std::move(cur);
        r.snapshots = n;
        found = true;
        if (!last) break;
      }
    } else {
      L.fail("unknown item 'ITEM: " + what + "' (expected TIMESTEP, NUMBER OF ATOMS, BOX BOUNDS, ATOMS, UNITS or TIME)");
    }
  }
  if (have_step) L.fail("the file ends inside the snapshot of TIMESTEP " + std::to_string(cur.timestep) + " (no ITEM: ATOMS; truncated?)");
  if (!found) {
    if (steps.empty()) throw ConfigError(path + ": no snapshot (ITEM: TIMESTEP ... ITEM: ATOMS) in the file");
    std::string list;
    for (std::size_t k = 0; k < steps.size() && k < 10; ++k) list += (k ? ", " : "") + std::to_string(steps[k]);
    if (steps.size() > 10) list += ", ...";
    throw ConfigError(path + ": no snapshot of TIMESTEP " + snapshot + " (the file has " + list + ")");
  }
  if (r.scene.size() == 0) throw ConfigError(path + ": the chosen snapshot holds no atoms");
  r.format = "lammps-dump";
  return r;
}

std::string detect_lammps_format(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot open '" + path + "'");
  for (std::string line; std::getline(in, line);)
    if (!trim(line).empty()) return trim(line).rfind("ITEM:", 0) == 0 ? "lammps-dump" : "lammps-data";
  throw ConfigError(path + ": the file is empty");
}

// ---------------------------------------------------------------------------------------
// drydem import

int import_main(int argc, char** argv) {
  CLI::App app{"drydem import: a LAMMPS/LIGGGHTS atom_style sphere data file or dump custom file -> a drydem CSV scene "
               "(units si), and the TOML lines that run it",
               "drydem import"};
  std::string file, out, format = "auto", snapshot = "last", toml;
  bool shift = false, ignore_mol = false;
  app.add_option("FILE", file, "LAMMPS data file (atom_style sphere) or dump custom text file")->required()->check(CLI::ExistingFile);
  app.add_option("--out", out, "the CSV scene to write (a scene.file)")->required();
  app.add_option("--format", format, "auto (a dump starts with 'ITEM:'), lammps-data or lammps-dump")
      ->check(CLI::IsMember({"auto", "lammps-data", "lammps-dump"}))
      ->capture_default_str();
  app.add_option("--snapshot", snapshot, "dump snapshot: first, last or a TIMESTEP value")->capture_default_str();
  app.add_option("--toml", toml, "also write the TOML lines (scene and box keys) to this file");
  app.add_flag("--shift-origin", shift,
               "move the particles by (-xlo, -ylo, -zlo) so that the box starts at 0 as drydem's does (rounds the positions)");
  app.add_flag("--ignore-mol", ignore_mol, "write every particle as a free sphere (body -1) whatever its mol");
  if (const int code = parse_plain_command(app, argc, argv, "drydem import"); code >= 0) return code;
  {
    // Never write over the input, nor the scene over the TOML lines.
    std::error_code ec;
    auto same = [&](const std::string& a, const std::string& b) { return !a.empty() && !b.empty() && fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec); };
    const bool clash = same(out, file) || same(toml, file) || (!toml.empty() && fs::absolute(toml).lexically_normal() == fs::absolute(out).lexically_normal());
    if (clash) {
      std::fprintf(stderr, "drydem import: error: --out '%s', --toml '%s' and the input '%s' must be three different files\n",
                   out.c_str(), toml.c_str(), file.c_str());
      return kExitConfig;
    }
    if (fs::is_directory(out, ec) || (!toml.empty() && fs::is_directory(toml, ec))) {
      std::fprintf(stderr, "drydem import: error: --out/--toml name a folder; give a file name\n");
      return kExitConfig;
    }
  }
  LammpsImport im;
  try {
    const std::string fmt = format == "auto" ? detect_lammps_format(file) : format;
    if (fmt != "lammps-dump" && snapshot != "last")
      throw ConfigError("--snapshot is for dump files; '" + file + "' is a data file");
    im = fmt == "lammps-dump" ? read_lammps_dump(file, snapshot) : read_lammps_data(file);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "drydem import: error: %s\n", e.what());
    return kExitConfig;
  }
  Scene& s = im.scene;
  const LammpsBox& b = im.box;
  std::vector<std::string> notes;
  if (shift) {
    for (std::size_t i = 0; i < s.size(); ++i) {
      s.x[i] -= b.lo[0];
      s.y[i] -= b.lo[1];
      s.z[i] -= b.lo[2];
    }
  } else if (b.lo[0] != 0 || b.lo[1] != 0) {
    notes.push_back("the box starts at (xlo, ylo) = (" + fmt17(b.lo[0]) + ", " + fmt17(b.lo[1]) +
                    "), drydem's at (0, 0): a periodic run wraps x and y into [0, lx) x [0, ly); --shift-origin moves the particles");
  }
  std::size_t bodies = 0;
  for (auto& bd : s.body) {
    if (ignore_mol) bd = -1;
    bodies += bd >= 0;
  }
  if (bodies)
    notes.push_back(std::to_string(bodies) + (bodies == 1 ? " particle has" : " particles have") + " mol > 0 (body = mol - 1): drydem run refuses spheres with body >= 0 in "
                    "scene.file (rigid bodies come from scene.bodies_file); --ignore-mol makes them free spheres");
  const bool periodic_xy = b.periodic[0] && b.periodic[1];
  if (im.format == "lammps-dump" && b.periodic[0] != b.periodic[1])
    notes.push_back("the box is periodic in " + std::string(b.periodic[0] ? "x" : "y") + " only; drydem's box.periodic is for x and y together: set to false");
  if (b.periodic[2]) notes.push_back("the box is periodic in z; drydem's z is open above the plate at z = 0 (wall.enabled)");
  if (im.format == "lammps-data")
    notes.push_back("a data file does not say which boundaries are periodic: box.periodic = true assumed (LAMMPS's default 'boundary p p p' in x and y)");
  double zmin = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.size(); ++i) zmin = std::min(zmin, s.z[i] - s.radius[i]);
  if (zmin < 0) notes.push_back("particles reach below z = 0, where drydem's plate is (wall.enabled): lowest z - radius = " + fmt17(zmin));
  bool one_density = !im.density.empty();
  for (double d : im.density) one_density = one_density && d == im.density.front();
  if (!im.density.empty() && !one_density)
    notes.push_back("the densities differ between atoms; drydem has one material.density");

  const double lx = b.hi[0] - b.lo[0], ly = b.hi[1] - b.lo[1];
  std::error_code ec;
  const std::string csv_abs = fs::absolute(out, ec).lexically_normal().string();
  std::ostringstream t;
  t << "# drydem run configuration for " << out << ", imported from " << file << " (" << im.format << ", units si)\n"
    << "[scene]\nkind = \"file\"\nfile = \"" << csv_abs << "\"\n\n"
    << "[box]\n# LAMMPS box: x [" << fmt17(b.lo[0]) << ", " << fmt17(b.hi[0]) << "], y [" << fmt17(b.lo[1]) << ", "
    << fmt17(b.hi[1]) << "], z [" << fmt17(b.lo[2]) << ", " << fmt17(b.hi[2]) << "]\n"
    << "lx = " << fmt17(lx) << "\nly = " << fmt17(ly) << "\nperiodic = "
    << ((im.format == "lammps-data" || periodic_xy) ? "true" : "false") << "\n";
  if (one_density) t << "\n[material]\ndensity = " << fmt17(im.density.front()) << "\n";
  try {
    write_scene_csv(out, s);
    if (!toml.empty()) write_atomic(toml, t.str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drydem import: error: %s\n", e.what());
    return kExitIo;
  }
  std::string flags = im.format == "lammps-dump" ? b.flags[0] + " " + b.flags[1] + " " + b.flags[2] : "(not in a data file)";
  std::printf("drydem import: %zu spheres from %s (%s", s.size(), file.c_str(), im.format.c_str());
  if (im.format == "lammps-dump")
    std::printf(", TIMESTEP %lld, snapshot %zu read", im.timestep, im.snapshots);
  std::printf("; velocities %s, angular velocities %s) -> %s\n", im.velocities ? "read" : "0", im.angular ? "read" : "0", out.c_str());
  std::printf("box: x [%.17g, %.17g] y [%.17g, %.17g] z [%.17g, %.17g], boundary %s\n", b.lo[0], b.hi[0], b.lo[1], b.hi[1],
              b.lo[2], b.hi[2], flags.c_str());
  for (const auto& n : notes) std::fprintf(stderr, "drydem import: note: %s\n", n.c_str());
  std::printf("%s%s", toml.empty() ? "TOML for drydem run:\n" : ("TOML for drydem run (also in " + toml + "):\n").c_str(), t.str().c_str());
  return kExitOk;
}

// ---------------------------------------------------------------------------------------
// drydem export

namespace {

struct H5Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A 1-D dataset converted to T (HDF5 converts int64 <-> double as needed).
template <class T>
std::vector<T> read_1d(hid_t loc, const std::string& name, hid_t type, const std::string& where) {
  hid_t ds = H5Dopen2(loc, name.c_str(), H5P_DEFAULT);
  if (ds < 0) throw H5Error(where + ": no dataset '" + name + "'");
  hid_t sp = H5Dget_space(ds);
  hsize_t dims[2] = {0, 0};
  const int nd = H5Sget_simple_extent_ndims(sp);
  if (nd != 1) {
    H5Sclose(sp);
    H5Dclose(ds);
    throw H5Error(where + ": dataset '" + name + "' is not 1-D");
  }
  H5Sget_simple_extent_dims(sp, dims, nullptr);
  std::vector<T> v(static_cast<std::size_t>(dims[0]));
  const herr_t e = v.empty() ? 0 : H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(sp);
  H5Dclose(ds);
  if (e < 0) throw H5Error(where + ": reading '" + name + "' failed");
  return v;
}

// A root attribute of n numbers; false when absent or of another size.
template <class T>
bool read_attr(hid_t file, const char* name, hid_t type, T* out, std::size_t n) {
  if (H5Aexists(file, name) <= 0) return false;
  hid_t a = H5Aopen(file, name, H5P_DEFAULT);
  hid_t sp = H5Aget_space(a);
  const hssize_t np = H5Sget_simple_extent_npoints(sp);
  bool ok = np == static_cast<hssize_t>(n) && H5Aread(a, type, out) >= 0;
  H5Sclose(sp);
  H5Aclose(a);
  return ok;
}

}  // namespace

int export_main(int argc, char** argv) {
  CLI::App app{"drydem export: a run's frames (RUN_DIR/run.h5, or scene.h5 of build-scene) as a LAMMPS dump custom file "
               "(units si; mol = body + 1, 0 for free spheres)",
               "drydem export"};
  std::string dir, format = "lammps-dump", frames = "all", out;
  app.add_option("RUN_DIR", dir, "output folder of drydem run or build-scene (or its .h5 file)")->required();
  app.add_option("--format", format, "lammps-dump (a dump custom text file)")
      ->check(CLI::IsMember({"lammps-dump"}))
      ->capture_default_str();
  app.add_option("--frames", frames, "all, first or last")->check(CLI::IsMember({"all", "first", "last"}))->capture_default_str();
  app.add_option("--out", out, "the dump file to write")->required();
  if (const int code = parse_plain_command(app, argc, argv, "drydem export"); code >= 0) return code;
  auto refuse = [](const std::string& m) {
    std::fprintf(stderr, "drydem export: error: %s\n", m.c_str());
    return kExitConfig;
  };
  std::string h5;
  std::error_code ec;
  if (fs::is_directory(dir, ec)) {
    for (const char* n : {"run.h5", "scene.h5", "run.h5.partial", "scene.h5.partial"})
      if (fs::exists(fs::path(dir) / n, ec)) {
        h5 = (fs::path(dir) / n).string();
        break;
      }
    if (h5.empty()) return refuse("'" + dir + "' holds no run.h5, scene.h5 or run.h5.partial");
  } else if (fs::is_regular_file(dir, ec)) {
    h5 = dir;
    dir = fs::path(dir).parent_path().string();
    if (dir.empty()) dir = ".";
  } else {
    return refuse("'" + dir + "' is neither a run folder nor a file");
  }
  {
    // The dump never replaces a run's own files, nor a folder.
    if (fs::is_directory(out, ec)) return refuse("--out '" + out + "' is a folder; give a file name");
    const fs::path o = fs::absolute(out).lexically_normal();
    for (const char* n : {"run.h5", "scene.h5", "run.h5.partial", "scene.h5.partial", "config.toml", "summary.json",
                          "checkpoint.bin", "run.log", "run.xdmf", "run_platelets.xdmf", "scene.xdmf", "report.json"})
      if (o == fs::absolute(fs::path(dir) / n).lexically_normal() || (fs::exists(out, ec) && fs::equivalent(out, h5, ec)))
        return refuse("--out '" + out + "' would replace the run's own " + n + "; write the dump elsewhere");
  }
  if (h5.size() > 8 && h5.compare(h5.size() - 8, 8, ".partial") == 0)
    std::fprintf(stderr, "drydem export: note: %s is the file of a run that did not complete\n", h5.c_str());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return refuse("cannot open '" + h5 + "' as HDF5");
  struct Closer {
    hid_t f;
    ~Closer() { H5Fclose(f); }
  } closer{f};

  // The box: root attributes box_lo, box_hi, periodic, else the run's config.toml.
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  int per[3] = {0, 0, 0};
  std::string box_from;
  if (read_attr(f, "box_lo", H5T_NATIVE_DOUBLE, lo, 3) && read_attr(f, "box_hi", H5T_NATIVE_DOUBLE, hi, 3) &&
      read_attr(f, "periodic", H5T_NATIVE_INT, per, 3)) {
    box_from = h5 + " (box_lo, box_hi, periodic)";
  } else {
    const std::string toml = (fs::path(dir) / "config.toml").string();
    if (!fs::exists(toml, ec)) return refuse(h5 + " has no box_lo/box_hi/periodic attributes and there is no " + toml + " to take the box from");
    CLI::App capp;
    Config cfg;
    capp.set_config("--config", toml, "", true);
    add_config_options(capp, cfg);
    try {
      capp.parse(std::vector<std::string>{});
    } catch (const CLI::ParseError& e) {
      return refuse(toml + ": " + e.what());
    }
    const int tx = cfg.scene.kind == "file" ? cfg.scene.tile_x : 1, ty = cfg.scene.kind == "file" ? cfg.scene.tile_y : 1;
    hi[0] = cfg.box.lx * tx;
    hi[1] = cfg.box.ly * ty;
    hi[2] = 0;   // open above the plate: widened to the particles below
    per[0] = per[1] = cfg.box.periodic;
    box_from = toml;
  }
  std::vector<std::size_t> ks;
  for (std::size_t k = 0;; ++k) {
    if (H5Lexists(f, ("/frames/" + std::to_string(k)).c_str(), H5P_DEFAULT) <= 0) break;
    ks.push_back(k);
  }
  if (ks.empty()) return refuse(h5 + " has no frames");
  if (frames == "first") ks.resize(1);
  if (frames == "last") ks = {ks.back()};

  const std::string tmp = out + ".tmp";
  std::FILE* o = std::fopen(tmp.c_str(), "w");
  if (!o) {
    std::fprintf(stderr, "drydem export: error: cannot write '%s': %s\n", tmp.c_str(), std::strerror(errno));
    return kExitIo;
  }
  std::size_t n_last = 0;
  bool quats = false;
  try {
    for (std::size_t k : ks) {
      const std::string g = "/frames/" + std::to_string(k);
      const hid_t gid = H5Gopen2(f, g.c_str(), H5P_DEFAULT);
      struct GClose {
        hid_t g;
        ~GClose() { H5Gclose(g); }
      } gclose{gid};
      const std::string where = h5 + ":" + g;
      double time = 0;
      if (H5Aexists(gid, "time") > 0) {
        hid_t a = H5Aopen(gid, "time", H5P_DEFAULT);
        H5Aread(a, H5T_NATIVE_DOUBLE, &time);
        H5Aclose(a);
      }
      const auto id = read_1d<long long>(gid, "id", H5T_NATIVE_LLONG, where);
      const auto body = read_1d<long long>(gid, "body", H5T_NATIVE_LLONG, where);
      const char* names[13] = {"radius", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "wx", "wy", "wz"};
      std::vector<double> c[13];
      for (int q = 0; q < 13; ++q) c[q] = read_1d<double>(gid, names[q], H5T_NATIVE_DOUBLE, where);
      const std::size_t n = id.size();
      if (body.size() != n) throw H5Error(where + ": 'body' has " + std::to_string(body.size()) + " rows, 'id' " + std::to_string(n));
      for (int q = 0; q < 13; ++q)
        if (c[q].size() != n)
          throw H5Error(where + ": '" + names[q] + "' has " + std::to_string(c[q].size()) + " rows, 'id' " + std::to_string(n));
      std::vector<double> bq[4];
      const bool has_bodies = H5Lexists(gid, "bodies", H5P_DEFAULT) > 0;
      if (has_bodies) {
        const hid_t bg = H5Gopen2(gid, "bodies", H5P_DEFAULT);
        struct BClose {
          hid_t g;
          ~BClose() { H5Gclose(g); }
        } bclose{bg};
        const char* qn[4] = {"qw", "qx", "qy", "qz"};
        for (int q = 0; q < 4; ++q) bq[q] = read_1d<double>(bg, qn[q], H5T_NATIVE_DOUBLE, where + "/bodies");
      }
      if (k == ks.front()) quats = has_bodies;
      if (has_bodies != quats) throw H5Error(where + ": some frames have bodies and others not");
      for (std::size_t i = 0; i < n; ++i)
        if (body[i] < -1 || (body[i] >= 0 && static_cast<std::size_t>(body[i]) >= bq[0].size()))
          throw H5Error(where + ": particle " + std::to_string(id[i]) + " has body " + std::to_string(body[i]) + ", the frame has " +
                        std::to_string(bq[0].size()) + " bodies");
      // Periodic axes keep the run's box; open ones reach over every particle.
      double blo[3] = {lo[0], lo[1], lo[2]}, bhi[3] = {hi[0], hi[1], hi[2]};
      for (int a = 0; a < 3; ++a) {
        if (per[a]) continue;
        const std::vector<double>& p = c[1 + a];
        for (std::size_t i = 0; i < n; ++i) {
          blo[a] = std::min(blo[a], p[i] - c[0][i]);
          bhi[a] = std::max(bhi[a], p[i] + c[0][i]);
        }
        if (!std::isfinite(bhi[a]) || !std::isfinite(blo[a])) throw H5Error(where + ": positions are not finite");
        if (!(bhi[a] > blo[a])) bhi[a] = blo[a] + 1;
      }
      std::fprintf(o, "ITEM: UNITS\nsi\nITEM: TIME\n%.17g\nITEM: TIMESTEP\n%zu\nITEM: NUMBER OF ATOMS\n%zu\nITEM: BOX BOUNDS %s %s %s\n",
                   time, k, n, per[0] ? "pp" : "ff", per[1] ? "pp" : "ff", per[2] ? "pp" : "ff");
      for (int a = 0; a < 3; ++a) std::fprintf(o, "%.17g %.17g\n", blo[a], bhi[a]);
      std::fprintf(o, "ITEM: ATOMS id mol type radius x y z vx vy vz fx fy fz omegax omegay omegaz%s\n",
                   quats ? " quatw quati quatj quatk" : "");
      for (std::size_t i = 0; i < n; ++i) {
        std::fprintf(o, "%lld %lld %d", id[i], body[i] + 1, body[i] >= 0 ? 2 : 1);
        for (int q = 0; q < 13; ++q) std::fprintf(o, " %.17g", c[q][i]);
        if (quats) {
          if (body[i] >= 0) {
            const auto b = static_cast<std::size_t>(body[i]);
            std::fprintf(o, " %.17g %.17g %.17g %.17g", bq[0][b], bq[1][b], bq[2][b], bq[3][b]);
          } else {
            std::fprintf(o, " 1 0 0 0");
          }
        }
        std::fputc('\n', o);
      }
      n_last = n;
    }
  } catch (const H5Error& e) {
    std::fclose(o);
    fs::remove(tmp, ec);
    return refuse(e.what());
  }
  const bool bad = std::ferror(o) != 0;
  if (std::fclose(o) != 0 || bad) {
    fs::remove(tmp, ec);
    std::fprintf(stderr, "drydem export: error: writing '%s' failed (disk full?)\n", tmp.c_str());
    return kExitIo;
  }
  fs::rename(tmp, out, ec);
  if (ec) {
    std::fprintf(stderr, "drydem export: error: cannot rename '%s' to '%s': %s\n", tmp.c_str(), out.c_str(), ec.message().c_str());
    return kExitIo;
  }
  std::printf("drydem export: %zu frame%s of %s (%zu particles in the last) -> %s (LAMMPS dump custom, units si, "
              "TIMESTEP = frame index, box from %s)\n",
              ks.size(), ks.size() == 1 ? "" : "s", h5.c_str(), n_last, out.c_str(), box_from.c_str());
  return kExitOk;
}

}  // namespace drydem
