// LAMMPS and LIGGGHTS files: `drydem import` of a data file or a dump custom file, run, and
// `drydem export` give back every id, radius, position and velocity to the last digit;
// malformed files exit 2 naming the line; LAMMPS's own read_dump reads the export.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include "scene.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace {

using drydem::test::Result;
using drydem::test::run_cli;
using drydem::test::shell;
fs::path scratch(const std::string& name) { return drydem::test::scratch_dir("lammps", name); }
void write(const fs::path& p, const std::string& text) { drydem::test::write_file(p, text); }

std::string g17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

double num(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  EXPECT_EQ(end, s.c_str() + s.size()) << "not a number: '" << s << "'";
  return v;
}

// What a run keeps of a double: all of it in a double build, a float's worth in a float build
// (frames are float64 either way).
double kept(double v) { return static_cast<double>(static_cast<drydem::Real>(v)); }

// A sphere of the test scenes, with values of all 17 digits.
struct Sphere {
  long long id;
  double r, x, y, z, v[3], w[3];
};

// n spheres on a jittered grid in [0, 6e-6) x [0, 5e-6) x [0.4e-6, 4.4e-6), not touching,
// ids 1000 + 7 k, in shuffled order.
std::vector<Sphere> spheres(int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Sphere> s;
  for (int k = 0; k < n; ++k) {
    const int i = k % 4, j = (k / 4) % 3, l = k / 12;
    Sphere p;
    p.id = 1000 + 7 * k;
    p.r = 0.2e-6 + 0.1e-6 * u(rng);
    p.x = (i + 0.5) * 1.5e-6 + 0.2e-6 * (u(rng) - 0.5);
    p.y = (j + 0.5) * (5e-6 / 3) + 0.2e-6 * (u(rng) - 0.5);
    p.z = 1e-6 + l * 1.2e-6 + 0.2e-6 * (u(rng) - 0.5);
    for (double& c : p.v) c = 1e-3 * (u(rng) - 0.5);
    for (double& c : p.w) c = 1e3 * (u(rng) - 0.5);
    s.push_back(p);
  }
  std::shuffle(s.begin(), s.end(), rng);
  return s;
}

// A LAMMPS data file as write_data writes it (atom_style sphere), with a Masses section to
// skip, comments, image flags on some lines and the velocities in another order.
std::string data_file(const std::vector<Sphere>& s) {
  std::ostringstream o;
  o << "LAMMPS data file via write_data, version 29 Sep 2021, timestep = 0\n\n"
    << s.size() << " atoms\n1 atom types\n\n"
    << "0 6.0000000000000001e-06 xlo xhi\n0 5e-06 ylo yhi\n0 8e-06 zlo zhi   # open above\n\n"
    << "Masses\n\n1 1.0\n\n"
    << "Atoms # sphere\n\n";
  for (std::size_t k = 0; k < s.size(); ++k) {
    const Sphere& p = s[k];
    o << p.id << " 1 " << g17(2 * p.r) << " 4000 " << g17(p.x) << " " << g17(p.y) << " " << g17(p.z)
      << (k % 3 ? " 0 0 0" : "") << "\n";
  }
  o << "\nVelocities\n\n";
  for (std::size_t k = s.size(); k-- > 0;) {
    const Sphere& p = s[k];
    o << p.id;
    for (double c : p.v) o << " " << g17(c);
    for (double c : p.w) o << " " << g17(c);
    o << "\n";
  }
  return o.str();
}

// One snapshot of a dump custom file: its items and its rows by column name.
struct Snapshot {
  long long timestep = -1;
  double time = -1;
  std::string bounds;            // the text after "ITEM: BOX BOUNDS"
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  std::vector<std::string> cols;
  std::vector<std::vector<std::string>> rows;
  std::string at(std::size_t row, const std::string& col) const {
    const auto it = std::find(cols.begin(), cols.end(), col);
    EXPECT_NE(it, cols.end()) << "no column " << col;
    return it == cols.end() ? "" : rows[row][static_cast<std::size_t>(it - cols.begin())];
  }
};

std::vector<Snapshot> read_dump(const fs::path& p) {
  std::ifstream in(p);
  std::vector<Snapshot> out;
  std::string line;
  double time = -1;
  while (std::getline(in, line)) {
    if (line == "ITEM: UNITS") {
      std::getline(in, line);
      EXPECT_EQ(line, "si");
    } else if (line == "ITEM: TIME") {
      std::getline(in, line);
      time = num(line);
    } else if (line == "ITEM: TIMESTEP") {
      out.emplace_back();
      out.back().time = time;
      std::getline(in, line);
      out.back().timestep = std::stoll(line);
    } else if (line == "ITEM: NUMBER OF ATOMS") {
      std::getline(in, line);
      out.back().rows.resize(std::stoul(line));
    } else if (line.rfind("ITEM: BOX BOUNDS", 0) == 0) {
      out.back().bounds = line.substr(17);
      for (int a = 0; a < 3; ++a) {
        std::getline(in, line);
        std::istringstream is(line);
        std::string l, h;
        is >> l >> h;
        out.back().lo[a] = num(l);
        out.back().hi[a] = num(h);
      }
    } else if (line.rfind("ITEM: ATOMS", 0) == 0) {
      std::istringstream is(line.substr(11));
      for (std::string c; is >> c;) out.back().cols.push_back(c);
      for (auto& r : out.back().rows) {
        std::getline(in, line);
        std::istringstream ls(line);
        for (std::string t; ls >> t;) r.push_back(t);
        EXPECT_EQ(r.size(), out.back().cols.size()) << line;
      }
    }
  }
  return out;
}

// Every input sphere is in the snapshot, bitwise: id, radius, position, velocity, spin.
void expect_same(const std::vector<Sphere>& in, const Snapshot& s) {
  ASSERT_EQ(s.rows.size(), in.size());
  std::map<long long, std::size_t> row;
  for (std::size_t i = 0; i < s.rows.size(); ++i) row[std::stoll(s.at(i, "id"))] = i;
  ASSERT_EQ(row.size(), in.size());
  for (const Sphere& p : in) {
    ASSERT_TRUE(row.count(p.id)) << "id " << p.id << " is missing";
    const std::size_t i = row[p.id];
    EXPECT_EQ(s.at(i, "mol"), "0");
    EXPECT_EQ(num(s.at(i, "radius")), kept(p.r)) << p.id;
    EXPECT_EQ(num(s.at(i, "x")), kept(p.x)) << p.id;
    EXPECT_EQ(num(s.at(i, "y")), kept(p.y)) << p.id;
    EXPECT_EQ(num(s.at(i, "z")), kept(p.z)) << p.id;
    const char* vn[3] = {"vx", "vy", "vz"};
    const char* wn[3] = {"omegax", "omegay", "omegaz"};
    for (int a = 0; a < 3; ++a) {
      EXPECT_EQ(num(s.at(i, vn[a])), kept(p.v[a])) << p.id << " " << vn[a];
      EXPECT_EQ(num(s.at(i, wn[a])), kept(p.w[a])) << p.id << " " << wn[a];
    }
  }
}

// Imports FILE (with the TOML lines), runs it for one step and exports every frame.
std::vector<Snapshot> import_run_export(const fs::path& d, const fs::path& file, const std::string& import_args = "") {
  const Result im = run_cli("import " + file.string() + " --out " + (d / "scene.csv").string() + " --toml " +
                            (d / "scene.toml").string() + " " + import_args);
  EXPECT_EQ(im.code, 0) << im.output;
  EXPECT_NE(im.output.find("kind = \"file\""), std::string::npos) << im.output;
  EXPECT_NE(im.output.find("lx = " + g17(6e-6) + "\n"), std::string::npos) << im.output;
  EXPECT_NE(im.output.find("periodic = true"), std::string::npos) << im.output;
  const Result run = run_cli("run " + (d / "scene.toml").string() + " --out " + (d / "run").string() +
                             " --run.max_steps 1 --run.progress false");
  EXPECT_EQ(run.code, 0) << run.output;
  const Result ex = run_cli("export " + (d / "run").string() + " --format lammps-dump --out " + (d / "run.dump").string());
  EXPECT_EQ(ex.code, 0) << ex.output;
  return read_dump(d / "run.dump");
}

}  // namespace

// drydem cannot take zero steps (run.max_steps = 0 means no limit and run.max_time must be
// > 0), so the run takes one; its frame 0 is the state after zero steps, at t = 0.
TEST(Lammps, ADataFileRoundTripsThroughARunOfZeroStepsToTheLastDigit) {
  const fs::path d = scratch("data");
  const auto in = spheres(36, 11);
  write(d / "packing.data", data_file(in));
  const auto snaps = import_run_export(d, d / "packing.data");
  ASSERT_EQ(snaps.size(), 2u);   // the start frame and the final one
  EXPECT_EQ(snaps[0].timestep, 0);
  EXPECT_EQ(snaps[0].time, 0.0);
  EXPECT_GT(snaps[1].time, 0.0);
  EXPECT_EQ(snaps[0].bounds, "pp pp ff");
  EXPECT_EQ(snaps[0].hi[0], 6.0000000000000001e-06);
  EXPECT_EQ(snaps[0].hi[1], 5e-06);
  expect_same(in, snaps[0]);
  // The CSV holds the same numbers: the export imports back to the scene that was run (to the
  // last digit of the build's precision).
  const Result back = run_cli("import " + (d / "run.dump").string() + " --snapshot first --out " + (d / "back.csv").string());
  ASSERT_EQ(back.code, 0) << back.output;
  const drydem::Scene a = drydem::read_scene_csv((d / "scene.csv").string());
  const drydem::Scene b = drydem::read_scene_csv((d / "back.csv").string());
  std::map<long long, std::size_t> rb;
  for (std::size_t i = 0; i < b.size(); ++i) rb[b.id[i]] = i;
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t j = rb.at(a.id[i]);
    EXPECT_EQ(b.body[j], -1);
    for (auto f : {&drydem::Scene::x, &drydem::Scene::y, &drydem::Scene::z, &drydem::Scene::vx, &drydem::Scene::vy,
                   &drydem::Scene::vz, &drydem::Scene::wx, &drydem::Scene::wy, &drydem::Scene::wz, &drydem::Scene::radius})
      EXPECT_EQ(kept((a.*f)[i]), (b.*f)[j]) << a.id[i];
  }
  // Without the root attributes box_lo, box_hi, periodic the box comes from config.toml, the same.
  fs::copy(d / "run", d / "old", fs::copy_options::recursive);
  const hid_t f = H5Fopen((d / "old" / "run.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  for (const char* a : {"box_lo", "box_hi", "periodic"})
    if (H5Aexists(f, a) > 0) H5Adelete(f, a);
  H5Fclose(f);
  const Result old = run_cli("export " + (d / "old").string() + " --out " + (d / "old.dump").string());
  ASSERT_EQ(old.code, 0) << old.output;
  EXPECT_NE(old.output.find("config.toml"), std::string::npos) << old.output;
  auto text = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(text(d / "old.dump"), text(d / "run.dump"));
  // --frames first and last pick one snapshot each.
  ASSERT_EQ(run_cli("export " + (d / "run").string() + " --frames last --out " + (d / "last.dump").string()).code, 0);
  const auto last = read_dump(d / "last.dump");
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].timestep, 1);
  EXPECT_EQ(last[0].time, snaps[1].time);
}

TEST(Lammps, ADumpWithColumnsInAnotherOrderAndDiametersRoundTripsToTheLastDigit) {
  const fs::path d = scratch("dump");
  const auto in = spheres(30, 12);
  std::ostringstream o;
  // Two snapshots: the first (TIMESTEP 100) has every sphere moved; the last is the input.
  for (int snap = 0; snap < 2; ++snap) {
    o << "ITEM: TIMESTEP\n" << (snap ? 2500 : 100) << "\nITEM: NUMBER OF ATOMS\n" << in.size()
      << "\nITEM: BOX BOUNDS pp pp ff\n0 6.0000000000000001e-06\n0 5e-06\n0 8e-06\n"
      << "ITEM: ATOMS vz diameter id type z omegax omegay omegaz y vx x vy\n";
    for (const Sphere& p : in)
      o << g17(p.v[2]) << " " << g17(2 * p.r) << " " << p.id << " 1 " << g17(p.z + (snap ? 0 : 1e-7)) << " " << g17(p.w[0])
        << " " << g17(p.w[1]) << " " << g17(p.w[2]) << " " << g17(p.y) << " " << g17(p.v[0]) << " " << g17(p.x) << " "
        << g17(p.v[1]) << "\n";
  }
  write(d / "packing.dump", o.str());
  const auto snaps = import_run_export(d, d / "packing.dump");
  ASSERT_EQ(snaps.size(), 2u);
  EXPECT_EQ(snaps[0].time, 0.0);
  expect_same(in, snaps[0]);
  // --snapshot first and --snapshot 100 take the other one.
  for (const char* which : {"first", "100"}) {
    const Result r = run_cli("import " + (d / "packing.dump").string() + " --snapshot " + which + " --out " + (d / "first.csv").string());
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find("TIMESTEP 100"), std::string::npos) << r.output;
    const drydem::Scene s = drydem::read_scene_csv((d / "first.csv").string());
    ASSERT_EQ(s.size(), in.size());
    EXPECT_EQ(s.id[0], in[0].id);
    EXPECT_EQ(s.z[0], in[0].z + 1e-7);
  }
  const Result none = run_cli("import " + (d / "packing.dump").string() + " --snapshot 7 --out " + (d / "x.csv").string());
  EXPECT_EQ(none.code, 2);
  EXPECT_NE(none.output.find("no snapshot of TIMESTEP 7 (the file has 100, 2500)"), std::string::npos) << none.output;
}

TEST(Lammps, MalformedFilesExit2NamingTheLineAndTheProblem) {
  const fs::path d = scratch("bad");
  const std::string head = "LAMMPS data file\n\n2 atoms\n1 atom types\n\n0 1e-5 xlo xhi\n0 1e-5 ylo yhi\n0 1e-5 zlo zhi\n";
  const std::string atoms = "\nAtoms # sphere\n\n1 1 5e-7 4000 1e-6 1e-6 1e-6\n2 1 5e-7 4000 3e-6 1e-6 1e-6\n";
  auto dump = [](const std::string& bounds, const std::string& cols, const std::string& rows, int n = 2) {
    return "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n" + std::to_string(n) + "\nITEM: BOX BOUNDS " + bounds +
           "\n0 1e-5\n0 1e-5\n0 1e-5\nITEM: ATOMS " + cols + "\n" + rows;
  };
  const std::string rows = "1 1 1e-6 1e-6 1e-6 2.5e-7\n2 1 3e-6 1e-6 1e-6 2.5e-7\n";
  struct Case {
    const char* name;
    std::string text;
    const char* line;   // "path:LINE:" expected, or "" for a whole-file error
    std::vector<std::string> says;
  };
  const std::vector<Case> cases = {
      {"triclinic.data", head + "0 0 0 xy xz yz\n" + atoms, ":9:", {"triclinic", "xy xz yz"}},
      {"truncated.data", head + "\nAtoms # sphere\n\n1 1 5e-7 4000 1e-6 1e-6 1e-6\n", ":12:", {"Atoms section ends after 1 of 2 atoms"}},
      {"word.data", head + "\nAtoms # sphere\n\n1 1 5e-7 4000 1e-6 abc 1e-6\n2 1 5e-7 4000 3e-6 1e-6 1e-6\n", ":12:",
       {"column 'y'", "'abc' is not a finite number"}},
      {"style.data", head + "\nAtoms # atomic\n\n1 1 1e-6 1e-6 1e-6\n", ":10:", {"atom_style 'atomic'", "atom_style sphere"}},
      {"columns.data", head + "\nAtoms # sphere\n\n1 1 5e-7 1e-6 1e-6 1e-6\n", ":12:", {"7 values", "got 6"}},
      {"nobox.data", "LAMMPS data file\n\n2 atoms\n0 1e-5 xlo xhi\n0 1e-5 ylo yhi\n" + atoms, "", {"no 'zlo zhi' line"}},
      {"extra.data", head + atoms + "3 1 5e-7 4000 5e-6 1e-6 1e-6\n", ":14:", {"expected a section header", "2 atoms"}},
      {"unknownvel.data", head + atoms + "\nVelocities\n\n1 0 0 0 0 0 0\n9 0 0 0 0 0 0\n", ":18:", {"atom 9 is not in the Atoms section"}},
      {"triclinic.dump", dump("xy xz yz pp pp pp", "id type x y z radius", rows), ":5:", {"triclinic"}},
      {"noradius.dump", dump("pp pp ff", "id type x y z", "1 1 1e-6 1e-6 1e-6\n2 1 3e-6 1e-6 1e-6\n"), ":9:",
       {"no column 'radius' or 'diameter'", "id type x y z"}},
      {"noid.dump", dump("pp pp ff", "type x y z radius", "1 1e-6 1e-6 1e-6 2.5e-7\n1 3e-6 1e-6 1e-6 2.5e-7\n"), ":9:", {"no column 'id'"}},
      {"novy.dump", dump("pp pp ff", "id type x y z radius vx vz", "1 1 1e-6 1e-6 1e-6 2.5e-7 0 0\n2 1 3e-6 1e-6 1e-6 2.5e-7 0 0\n"),
       ":9:", {"no column 'vy'"}},
      {"truncated.dump", dump("pp pp ff", "id type x y z radius", rows, 3), ":11:", {"ends after 2 of 3 atoms"}},
      {"word.dump", dump("pp pp ff", "id type x y z radius", "1 1 1e-6 1e-6 1e-6 2.5e-7\n2 1 3e-6 nope 1e-6 2.5e-7\n"), ":11:",
       {"column 'y'", "'nope' is not a finite number"}},
      {"short.dump", dump("pp pp ff", "id type x y z radius", "1 1 1e-6 1e-6 1e-6 2.5e-7\n2 1 3e-6 1e-6 1e-6\n"), ":11:",
       {"5 values", "6 columns"}},
      {"units.dump", "ITEM: UNITS\nlj\n" + dump("pp pp ff", "id type x y z radius", rows), ":2:", {"units 'lj'", "units si"}},
      {"zero.dump", dump("pp pp ff", "id type x y z diameter", "1 1 1e-6 1e-6 1e-6 0\n2 1 3e-6 1e-6 1e-6 5e-7\n"), ":10:",
       {"column 'diameter'", "radius > 0"}},
  };
  for (const Case& c : cases) {
    const fs::path f = d / c.name;
    write(f, c.text);
    const Result r = run_cli("import " + f.string() + " --out " + (d / "out.csv").string());
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find("drydem import: error: " + f.string() + c.line), std::string::npos) << c.name << ": " << r.output;
    for (const auto& s : c.says) EXPECT_NE(r.output.find(s), std::string::npos) << c.name << ": " << r.output;
    EXPECT_FALSE(fs::exists(d / "out.csv")) << c.name;
  }
  // The command line and the export's input.
  Result r = run_cli("import " + (d / "triclinic.dump").string() + " --out " + (d / "out.csv").string() + " --format xyz");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--format"), std::string::npos) << r.output;
  r = run_cli("export " + (d / "nothing").string() + " --out " + (d / "x.dump").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("nothing"), std::string::npos) << r.output;
  r = run_cli("export " + d.string() + " --out " + (d / "x.dump").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("no run.h5"), std::string::npos) << r.output;
}

// Platelet constituents carry their body as mol = body + 1 and its quaternion; free spheres
// mol 0 and the identity.
TEST(Lammps, PlateletConstituentsExportWithTheirBodyAsMolAndItsQuaternion) {
  const fs::path d = scratch("platelets");
  write(d / "rve.toml", "scene.kind = \"filament\"\n");
  const Result b = run_cli("build-scene " + (d / "rve.toml").string() + " --out " + (d / "rve").string() +
                           " --box.lx 8e-6 --box.ly 8e-6 --filament.lz 8e-6 --run.progress false");
  ASSERT_EQ(b.code, 0) << b.output;
  const Result ex = run_cli("export " + (d / "rve").string() + " --out " + (d / "rve.dump").string());
  ASSERT_EQ(ex.code, 0) << ex.output;
  const auto snaps = read_dump(d / "rve.dump");
  ASSERT_EQ(snaps.size(), 1u);
  const Snapshot& s = snaps[0];
  EXPECT_EQ(s.bounds, "pp pp ff");
  EXPECT_EQ(s.hi[0], 8e-6);
  ASSERT_NE(std::find(s.cols.begin(), s.cols.end(), "quatw"), s.cols.end());
  const hid_t f = H5Fopen((d / "rve" / "scene.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  auto read = [&](const char* name) {
    const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
    const hid_t sp = H5Dget_space(ds);
    std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
    H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(sp);
    H5Dclose(ds);
    return v;
  };
  const auto body = read("/frames/0/body"), x = read("/frames/0/x");
  const auto qw = read("/frames/0/bodies/qw"), qx = read("/frames/0/bodies/qx"), qy = read("/frames/0/bodies/qy"),
             qz = read("/frames/0/bodies/qz");
  H5Fclose(f);
  ASSERT_EQ(s.rows.size(), body.size());
  ASSERT_FALSE(qw.empty());
  std::size_t members = 0;
  for (std::size_t i = 0; i < body.size(); ++i) {
    const long long bi = static_cast<long long>(body[i]);
    EXPECT_EQ(std::stoll(s.at(i, "mol")), bi + 1);
    EXPECT_EQ(num(s.at(i, "x")), x[i]);
    if (bi < 0) {
      EXPECT_EQ(s.at(i, "quatw") + s.at(i, "quati") + s.at(i, "quatj") + s.at(i, "quatk"), "1000");
      continue;
    }
    ++members;
    const auto k = static_cast<std::size_t>(bi);
    EXPECT_EQ(num(s.at(i, "quatw")), qw[k]);
    EXPECT_EQ(num(s.at(i, "quati")), qx[k]);
    EXPECT_EQ(num(s.at(i, "quatj")), qy[k]);
    EXPECT_EQ(num(s.at(i, "quatk")), qz[k]);
  }
  EXPECT_GT(members, 0u);
}

// LAMMPS itself (Debian's lammps package) reads the export with read_dump.
TEST(Lammps, LammpsReadDumpReadsTheExport) {
  if (!fs::exists("/usr/bin/lmp")) GTEST_SKIP() << "/usr/bin/lmp is not installed (Debian package lammps)";
  const fs::path d = scratch("lmp");
  const auto in = spheres(24, 13);
  write(d / "packing.data", data_file(in));
  const auto snaps = import_run_export(d, d / "packing.data");
  ASSERT_EQ(snaps.size(), 2u);
  write(d / "in.read",
        "units si\natom_style sphere\natom_modify map array\nboundary p p f\n"
        "region box block 0 1e-5 0 1e-5 0 1e-5\ncreate_box 2 box\n"
        "read_dump " + (d / "run.dump").string() + " 1 x y z vx vy vz box yes add keep\n"
        "write_dump all custom " + (d / "lmp.dump").string() + " id x y z vx modify format float %.17g sort id\n");
  const Result r = shell("cd " + d.string() + " && /usr/bin/lmp -in in.read -log lmp.log -screen none");
  ASSERT_EQ(r.code, 0) << r.output << shell("cat " + (d / "lmp.log").string()).output;
  const auto back = read_dump(d / "lmp.dump");
  ASSERT_EQ(back.size(), 1u);
  ASSERT_EQ(back[0].rows.size(), in.size());
  // Atom 1000 (the first id), as drydem exported it at TIMESTEP 1 and as LAMMPS read it.
  const Snapshot& e = snaps[1];
  std::size_t i = 0, j = 0;
  while (i < e.rows.size() && e.at(i, "id") != "1000") ++i;
  while (j < back[0].rows.size() && back[0].at(j, "id") != "1000") ++j;
  ASSERT_LT(i, e.rows.size());
  ASSERT_LT(j, back[0].rows.size());
  for (const char* c : {"x", "y", "z", "vx"}) EXPECT_EQ(num(back[0].at(j, c)), num(e.at(i, c))) << c;
  EXPECT_EQ(back[0].lo[0], e.lo[0]);
  EXPECT_EQ(back[0].hi[0], e.hi[0]);
}

// A data file (write_data) and a dump (write_dump) that LAMMPS wrote of the same packing
// import to the same scene, every digit.
TEST(Lammps, ADataFileAndADumpWrittenByLammpsImportToTheSameScene) {
  if (!fs::exists("/usr/bin/lmp")) GTEST_SKIP() << "/usr/bin/lmp is not installed (Debian package lammps)";
  const fs::path d = scratch("lmpwrite");
  write(d / "in.gen",
        "units si\natom_style sphere\nboundary p p f\nregion box block 0 1e-5 0 2e-5 0 3e-5\ncreate_box 1 box\n"
        "create_atoms 1 random 40 1234 box\nset type 1 diameter 5e-7\nset type 1 density 4000\n"
        "velocity all create 1e-3 42\n"
        "write_data " + (d / "gen.data").string() + "\n"
        "write_dump all custom " + (d / "gen.dump").string() +
        " id type x y z diameter vx vy vz omegax omegay omegaz modify format float %.17g units yes time yes\n");
  const Result g = shell("cd " + d.string() + " && /usr/bin/lmp -in in.gen -log lmp.log -screen none");
  ASSERT_EQ(g.code, 0) << g.output;
  const Result a = run_cli("import " + (d / "gen.data").string() + " --out " + (d / "a.csv").string());
  ASSERT_EQ(a.code, 0) << a.output;
  const Result b = run_cli("import " + (d / "gen.dump").string() + " --out " + (d / "b.csv").string());
  ASSERT_EQ(b.code, 0) << b.output;
  EXPECT_NE(b.output.find("boundary pp pp ff"), std::string::npos) << b.output;
  const drydem::Scene sa = drydem::read_scene_csv((d / "a.csv").string());
  const drydem::Scene sb = drydem::read_scene_csv((d / "b.csv").string());
  ASSERT_EQ(sa.size(), 40u);
  ASSERT_EQ(sb.size(), 40u);
  for (std::size_t i = 0; i < sa.size(); ++i) {
    EXPECT_EQ(sa.id[i], sb.id[i]);
    EXPECT_EQ(sa.radius[i], 2.5e-7);
    for (auto f : {&drydem::Scene::x, &drydem::Scene::y, &drydem::Scene::z, &drydem::Scene::vx, &drydem::Scene::vy,
                   &drydem::Scene::vz, &drydem::Scene::radius})
      EXPECT_EQ((sa.*f)[i], (sb.*f)[i]) << sa.id[i];
  }
}
