// The command line as a user meets it: configuration errors exit 2 with a message naming
// the problem (and the nearest known name when one is mistyped) and write nothing; a CSV
// scene round-trips through a run; --version, --quiet and --help say what a user expects.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>
#include <nlohmann/json.hpp>
#include "scene.hpp"
#include "suggest.hpp"
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace {

using drydem::test::Result;
using drydem::test::run_cli;
Result capture(const std::string& cmd) { return drydem::test::shell(cmd); }
fs::path scratch(const std::string& name) { return drydem::test::scratch_dir("cli", name); }

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

const char* kTwoSpheres =
    "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n"
    "7,-1,1e-06,2e-06,3e-06,0,0,0,0,0,0,2.5e-07\n"
    "3,-1,4.000000000000001e-06,2e-06,3e-06,0,0,0,0,0,0,3e-07\n";

const char* kQuiet =
    "[box]\nperiodic = false\n[gravity]\nenabled = false\n[wall]\nenabled = false\n"
    "[fluid]\ndrag = false\n[run]\nmax_time = 1e-8\nprogress = false\n";

// The two spheres and the platelets of `bodies_csv` (one row a platelet) in an 18 x 18 um
// periodic box, run for `max_steps`: writes s.csv, b.csv and c.toml into d, returns c.toml.
fs::path write_bodies_scene(const fs::path& d, const std::string& bodies_csv, int max_steps) {
  write(d / "s.csv", kTwoSpheres);
  write(d / "b.csv", "x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n" + bodies_csv);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\nbodies_file = \"" + (d / "b.csv").string() +
                          "\"\n[box]\nlx = 18e-6\nly = 18e-6\n[run]\nmax_steps = " + std::to_string(max_steps) +
                          "\nmax_time = 1\nprogress = false\n");
  return d / "c.toml";
}

}  // namespace

TEST(Cli, UnknownKeyExits2NamingTheKeyAndWritesNothing) {
  const fs::path d = scratch("unknown");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\nkindd = \"file\"\n");
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("scene.kindd"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
}

TEST(Cli, WrongTypeExits2NamingTheKey) {
  const fs::path d = scratch("type");
  write(d / "c.toml", "[neighbor]\nmax_neighbors = \"many\"\n");
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("neighbor.max_neighbors"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
}

TEST(Cli, OutOfRangeValueExits2NamingTheKey) {
  const fs::path d = scratch("range");
  write(d / "c.toml", "[material]\nyoungs_modulus = -1e7\n");
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("material.youngs_modulus"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("must be > 0"), std::string::npos) << r.output;
}

TEST(Cli, NegativeRadiusInTheSceneExits2NamingLineAndColumn) {
  const fs::path d = scratch("radius");
  write(d / "s.csv", "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n1,-1,0,0,1e-6,0,0,0,0,0,0,-2.5e-7\n");
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n");
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("radius"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(":2:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
  const Result l = run_cli("run " + (d / "c.toml").string() + " --scene.lattice_radius -1 --out " + (d / "out").string());
  EXPECT_EQ(l.code, 2);
  EXPECT_NE(l.output.find("scene.lattice_radius"), std::string::npos) << l.output;
}

TEST(Cli, MissingFilesExit2) {
  const fs::path d = scratch("missing");
  Result r = run_cli("run " + (d / "nope.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("nope.toml"), std::string::npos) << r.output;
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "nope.csv").string() + "\"\n");
  r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("nope.csv"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
}

TEST(Cli, CommandLineOverridesTheConfigFile) {
  const fs::path d = scratch("override");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  const Result r = run_cli("run " + (d / "c.toml").string() + " --run.max_steps 3 --run.max_time 1 --out " + (d / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(d / "out" / "summary.json"));
  EXPECT_EQ(j["steps"].get<long long>(), 3);
  EXPECT_EQ(j["status"], "completed");
  // The resolved configuration is saved and runs again as it is.
  const Result again = run_cli("run " + (d / "out" / "config.toml").string() + " --out " + (d / "out2").string());
  EXPECT_EQ(again.code, 0) << again.output;
  const auto j2 = nlohmann::json::parse(std::ifstream(d / "out2" / "summary.json"));
  EXPECT_EQ(j2["steps"].get<long long>(), 3);
}

TEST(Cli, CsvSceneRoundTripsThroughARun) {
  const fs::path d = scratch("roundtrip");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const drydem::Scene in = drydem::read_scene_csv((d / "s.csv").string());
  hid_t f = H5Fopen((d / "out" / "run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  auto read = [&](const char* path, auto* buf, hid_t type) {
    hid_t ds = H5Dopen2(f, path, H5P_DEFAULT);
    ASSERT_GE(ds, 0) << path;
    H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
    H5Dclose(ds);
  };
  for (const char* frame : {"/frames/0", "/frames/1"}) {
    double x[2], z[2], rad[2];
    long long id[2];
    read((std::string(frame) + "/x").c_str(), x, H5T_NATIVE_DOUBLE);
    read((std::string(frame) + "/z").c_str(), z, H5T_NATIVE_DOUBLE);
    read((std::string(frame) + "/radius").c_str(), rad, H5T_NATIVE_DOUBLE);
    read((std::string(frame) + "/id").c_str(), id, H5T_NATIVE_LLONG);
    // Frames are sorted by id: file row 1 (id 3) comes first. No force acts: nothing moves.
    EXPECT_EQ(id[0], 3);
    EXPECT_EQ(id[1], 7);
    if (sizeof(drydem::Real) == 8) {
      EXPECT_EQ(x[0], in.x[1]);
      EXPECT_EQ(x[1], in.x[0]);
      EXPECT_EQ(z[1], in.z[0]);
      EXPECT_EQ(rad[0], in.radius[1]);
    } else {
      EXPECT_FLOAT_EQ(x[0], in.x[1]);
      EXPECT_FLOAT_EQ(rad[0], in.radius[1]);
    }
  }
  H5Fclose(f);
}

TEST(Cli, UnwritableOutputFolderFailsClearly) {
  const fs::path d = scratch("unwritable");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  write(d / "afile", "x");
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "afile" / "out").string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("afile"), std::string::npos) << r.output;
}

TEST(Cli, InfoReportsBackendPrecisionAndScene) {
  const Result r = run_cli("info --json");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["backend"], DRYDEM_BACKEND_NAME);
  EXPECT_EQ(j["precision"], sizeof(drydem::Real) == 8 ? "double" : "float");
  EXPECT_GE(j["openmp_threads"].get<int>(), 1);
  const Result s = run_cli(std::string("info --json --scene ") + DRYDEM_SOURCE_DIR + "/configs/demo.toml");
  ASSERT_EQ(s.code, 0) << s.output;
  const auto js = nlohmann::json::parse(s.output);
  EXPECT_TRUE(js["scene"]["pair_terms"]["bridges"].get<bool>());
  EXPECT_EQ(run_cli("frobnicate").code, 2);
}

TEST(Cli, NonFiniteStateStopsWithExit3NamingParticleAndStep) {
  // Absurd gravity drives the spheres deep into the plate: the Hertz force overflows to inf.
  const fs::path d = scratch("nan");
  write(d / "s.csv",
        "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n"
        "1,-1,3e-06,3e-06,3e-06,0,0,0,0,0,0,2.5e-07\n"
        "2,-1,3.01e-06,3e-06,3e-06,0,0,0,0,0,0,2.5e-07\n");
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet +
                          "[time]\ndt = 1e-3\n[output]\nframe_interval = 1e-3\n");
  const Result r = run_cli("run " + (d / "c.toml").string() +
                           " --run.max_time 1 --wall.enabled true --gravity.enabled true --gravity.gz " +
                           (sizeof(drydem::Real) == 8 ? "-1e150" : "-1e15") + " --out " +
                           (d / "out").string());
  EXPECT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("non-finite"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("at step"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("particle "), std::string::npos) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(d / "out" / "summary.json"));
  EXPECT_EQ(j["status"], "failed");
  EXPECT_FALSE(fs::exists(d / "out" / "run.h5"));   // never looks complete
  ASSERT_TRUE(fs::exists(d / "out" / "run.h5.partial"));
  hid_t f = H5Fopen((d / "out" / "run.h5.partial").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_GT(H5Lexists(f, "/failure", H5P_DEFAULT), 0);
  EXPECT_GT(H5Lexists(f, "/frames/0", H5P_DEFAULT), 0);
  H5Fclose(f);
}

// A platelet (6 um across) must fit the periodic box with the neighbour skin, or it would meet
// its own image: refused with exit 2, the extent, the skin and the side in the message.
TEST(Cli, ABodyWiderThanThePeriodicBoxIsRefusedNamingTheSkin) {
  const fs::path d = scratch("widebody");
  write_bodies_scene(d, "9e-6,9e-6,5e-6,1,0,0,0,0,0,0,0,0,0\n", 2);
  const Result ok = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "ok").string());
  ASSERT_EQ(ok.code, 0) << ok.output;
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string() +
                           " --neighbor.skin 1.3e-5");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("spans more than the periodic box"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("neighbor.skin 1.3e-05 m > the smaller side 1.8e-05 m"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out" / "run.h5"));
}

TEST(Cli, PlateletsFromABodiesFileRunAndAppearInTheFrames) {
  const fs::path d = scratch("bodies");
  write_bodies_scene(d,
                     "9e-6,9e-6,5e-6,1,0,0,0,0,0,0,0,0,0\n"
                     "9e-6,9e-6,8e-6,0.9238795,0,0.3826834,0,0,0,-0.01,0,0,0\n",
                     20);
  const Result r = run_cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(std::ifstream(d / "out" / "summary.json"));
  EXPECT_EQ(j["bodies"].get<int>(), 2);
  EXPECT_EQ(j["particles"].get<int>(), 2 + 2 * 109);
  EXPECT_TRUE(j["features"]["bodies"].get<bool>());
  hid_t f = H5Fopen((d / "out" / "run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  double px[2] = {0, 0}, pz[2] = {0, 0};
  for (auto [name, buf] : {std::pair{"/frames/0/bodies/px", px}, std::pair{"/frames/0/bodies/pz", pz}}) {
    hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
    ASSERT_GE(ds, 0) << name;
    H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
    H5Dclose(ds);
  }
  H5Fclose(f);
  // Body 0 at rest orientation: p = e_x; body 1 turned 45 degrees about y: p = (cos, 0, -sin).
  EXPECT_NEAR(px[0], 1.0, 1e-12);
  EXPECT_NEAR(px[1], std::sqrt(0.5), 1e-6);
  EXPECT_NEAR(pz[1], -std::sqrt(0.5), 1e-6);
  // A bad bodies file is a configuration error naming the file and line.
  write(d / "bad.csv", "x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n1e-6,1e-6,1e-6,0,0,0,0,0,0,0,0,0,0\n");
  const Result bad = run_cli("run " + (d / "c.toml").string() + " --scene.bodies_file " + (d / "bad.csv").string() +
                             " --out " + (d / "out2").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.output.find("bad.csv:2"), std::string::npos) << bad.output;
}

TEST(Cli, StopsWhenMotionHasStoppedOrSaysItDidNot) {
  const fs::path d = scratch("stop");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  // At rest from the start: converged after run.stop_hold, long before run.max_time.
  Result r = run_cli("run " + (d / "c.toml").string() +
                     " --run.max_time 1 --time.dt 1e-9 --run.stop_speed 1e-6 --run.stop_hold 1e-7 --out " +
                     (d / "quiet").string());
  ASSERT_EQ(r.code, 0) << r.output;
  auto j = nlohmann::json::parse(std::ifstream(d / "quiet" / "summary.json"));
  EXPECT_EQ(j["status"], "converged");
  EXPECT_TRUE(j["converged"].get<bool>());
  EXPECT_NEAR(j["sim_time_s"].get<double>(), 1e-7, 2e-9);
  // Moving for ever (no force, no drag): not converged by run.max_time, exit 4, files complete.
  write(d / "m.csv",
        "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n"
        "1,-1,1e-06,2e-06,3e-06,0.01,0,0,0,0,0,2.5e-07\n");
  r = run_cli("run " + (d / "c.toml").string() + " --scene.file " + (d / "m.csv").string() +
              " --run.max_time 1e-7 --time.dt 1e-9 --run.stop_speed 1e-3 --out " + (d / "moving").string());
  EXPECT_EQ(r.code, 4) << r.output;
  j = nlohmann::json::parse(std::ifstream(d / "moving" / "summary.json"));
  EXPECT_EQ(j["status"], "not_converged");
  EXPECT_FALSE(j["converged"].get<bool>());
  EXPECT_NE(j["message"].get<std::string>().find("run.max_time"), std::string::npos);
  EXPECT_TRUE(fs::exists(d / "moving" / "run.h5"));
}

TEST(Cli, AFixedStepIsComparedWithTheAdaptiveOneAndWarnedAboutWhenLarger) {
  // Two spheres at rest, nothing acting: the adaptive step is the same at every step, so the
  // ratio the summary reports is exactly time.dt over it. A step 10 times larger warns in the
  // log, naming the bound; one 10 times smaller does not.
  const fs::path d = scratch("fixed-dt");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", std::string("[scene]\nfile = \"") + (d / "s.csv").string() + "\"\n" + kQuiet);
  auto summary = [&](const std::string& name) {
    return nlohmann::json::parse(std::ifstream(d / name / "summary.json"));
  };
  const std::string base = "run " + (d / "c.toml").string() + " --run.max_steps 20 --out ";
  ASSERT_EQ(run_cli(base + (d / "adaptive").string()).code, 0);
  const double dt = summary("adaptive")["final"]["dt_s"].get<double>();
  ASSERT_GT(dt, 0);
  EXPECT_FALSE(summary("adaptive").contains("fixed_dt"));
  for (const double f : {10.0, 0.1}) {
    const std::string name = f > 1 ? "coarse" : "fine";
    char arg[64];
    std::snprintf(arg, sizeof arg, " --time.dt %.17g", f * dt);
    const Result r = run_cli(base + (d / name).string() + arg);
    ASSERT_EQ(r.code, 0) << r.output;
    const auto fx = summary(name)["fixed_dt"];
    EXPECT_NEAR(fx["max_ratio_to_adaptive"].get<double>(), f, 1e-9 * f) << name;
    EXPECT_EQ(fx["bound"], "contact");
    const bool warned = r.output.find("time.dt =") != std::string::npos && r.output.find("contact bound") != std::string::npos;
    EXPECT_EQ(warned, f > 1) << r.output;
  }
}

TEST(Cli, ACollapsingPackingIsWarnedAboutOnceWithItsContactsAndOverlap) {
  // Cubic lattices of 6 x 6 x 6 spheres (R = 0.25 um, nothing acting on them, no walls): at a
  // spacing of 0.3 um each sphere overlaps its 6 axis and 12 face-diagonal neighbours (0.3 and
  // 0.42 < 2R, the body diagonal's 0.52 is not), by 0.8 R at the axis; at 0.45 um only the 6 axis
  // neighbours. The contacts per particle are counted here by brute force: above 12 (the most
  // equal spheres can touch without overlapping) the run warns once, and summary.json's
  // "collapse" gives the step, that count and the overlap; below it says null.
  const fs::path d = scratch("collapse");
  const double R = 0.25e-6;
  for (const double s : {0.3e-6, 0.45e-6}) {
    std::string csv = "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n";
    std::vector<std::array<double, 3>> at;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        for (int k = 0; k < 6; ++k) {
          at.push_back({1e-6 + i * s, 1e-6 + j * s, 1e-6 + k * s});
          char row[160];
          std::snprintf(row, sizeof row, "%zu,-1,%.17g,%.17g,%.17g,0,0,0,0,0,0,%.17g\n", at.size(), at.back()[0],
                        at.back()[1], at.back()[2], R);
          csv += row;
        }
    long pairs = 0;
    for (size_t a = 0; a < at.size(); ++a)
      for (size_t b = a + 1; b < at.size(); ++b)
        pairs += std::hypot(at[a][0] - at[b][0], at[a][1] - at[b][1], at[a][2] - at[b][2]) < 2 * R;
    const double z = 2.0 * double(pairs) / double(at.size());
    const std::string name = s < 0.4e-6 ? "dense" : "loose";
    write(d / (name + ".csv"), csv);
    write(d / (name + ".toml"), "[scene]\nfile = \"" + (d / (name + ".csv")).string() + "\"\n" + kQuiet);
    const Result r = run_cli("run " + (d / (name + ".toml")).string() + " --run.max_steps 3 --out " + (d / name).string());
    ASSERT_EQ(r.code, 0) << r.output;
    const auto c = nlohmann::json::parse(std::ifstream(d / name / "summary.json"))["collapse"];
    const size_t said = r.output.find("the packing is collapsing");
    if (z > 12) {
      EXPECT_DOUBLE_EQ(z, 2.0 * 1440 / 216);   // 540 axis and 900 face-diagonal pairs
      ASSERT_TRUE(c.is_object()) << r.output;
      EXPECT_EQ(c["step"], 1);
      EXPECT_DOUBLE_EQ(c["contacts_per_particle"].get<double>(), z);
      EXPECT_NEAR(c["max_overlap_ratio"].get<double>(), (2 * R - s) / R, 1e-6);
      ASSERT_NE(said, std::string::npos) << r.output;
      EXPECT_EQ(r.output.find("the packing is collapsing", said + 1), std::string::npos) << "warned twice";
    } else {
      EXPECT_DOUBLE_EQ(z, 2.0 * 540 / 216);
      EXPECT_TRUE(c.is_null()) << c.dump();
      EXPECT_EQ(said, std::string::npos) << r.output;
    }
  }
}

TEST(Suggest, EditDistanceCountsASwapOfNeighboursAsOneEdit) {
  using drydem::edit_distance;
  EXPECT_EQ(edit_distance("run", "run"), 0u);
  EXPECT_EQ(edit_distance("rnu", "run"), 1u);                              // a swap
  EXPECT_EQ(edit_distance("materail.density", "material.density"), 1u);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);                       // two substitutions, an insertion
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("abc", ""), 3u);
  EXPECT_EQ(edit_distance("RUN", "run"), 0u);                              // case-insensitive
  EXPECT_EQ(edit_distance("ca", "abc"), 3u);   // optimal string alignment: no edit of a swapped pair
  EXPECT_EQ(edit_distance("abcdef", "badcfe"), 3u);
  EXPECT_EQ(edit_distance("sweep", "swep"), edit_distance("swep", "sweep"));   // symmetric
}

TEST(Suggest, NearestNameIsWithinAThirdOfTheWordOrNothing) {
  using drydem::nearest;
  const std::vector<std::string> commands{"run", "sweep", "build-scene", "info", "help"};
  EXPECT_EQ(nearest("rnu", commands), std::vector<std::string>{"run"});
  EXPECT_EQ(nearest("sweeep", commands), std::vector<std::string>{"sweep"});
  EXPECT_EQ(nearest("bulid-scen", commands), std::vector<std::string>{"build-scene"});
  EXPECT_TRUE(nearest("frobnicate", commands).empty());
  EXPECT_TRUE(nearest("ls", commands).empty());
  EXPECT_TRUE(nearest("run", commands).empty()) << "an exact name needs no suggestion";
  const std::vector<std::string> keys{"material.density", "material.friction", "bridge.volume", "bridge.enabled",
                                      "wall.enabled", "fluid.viscosity_water", "fluid.viscosity_air"};
  EXPECT_EQ(nearest("materail.density", keys), std::vector<std::string>{"material.density"});
  // The key without its section, or under the wrong one.
  EXPECT_EQ(nearest("density", keys), std::vector<std::string>{"material.density"});
  EXPECT_EQ(nearest("bridge.density", keys), std::vector<std::string>{"material.density"});
  EXPECT_EQ(nearest("fluid.viscosity_watr", keys), std::vector<std::string>{"fluid.viscosity_water"});
  EXPECT_EQ(drydem::did_you_mean("enabled", keys), "; did you mean 'bridge.enabled' or 'wall.enabled'?");
  EXPECT_EQ(drydem::did_you_mean("materail.density", keys, "--"), "; did you mean '--material.density'?");
  EXPECT_EQ(drydem::did_you_mean("zzzz", keys), "");
}

TEST(Cli, AMistypedSubcommandSuggestsTheNearestOne) {
  Result r = run_cli("rnu configs/demo.toml");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("unknown command 'rnu'; did you mean 'run'?"), std::string::npos) << r.output;
  r = run_cli("bulid-scene");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("did you mean 'build-scene'?"), std::string::npos) << r.output;
  r = run_cli("--verison");
  EXPECT_NE(r.output.find("did you mean '--version'?"), std::string::npos) << r.output;
  r = run_cli("frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.output.find("did you mean"), std::string::npos) << r.output;
}

TEST(Cli, AMistypedKeySuggestsTheNearestOne) {
  const fs::path d = scratch("mistyped");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  // On the command line, with the value apart or after '='.
  Result r = run_cli("run " + (d / "c.toml").string() + " --materail.density 1 --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--materail.density"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("did you mean '--material.density'?"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
  r = run_cli("run " + (d / "c.toml").string() + " --run.max_tiem=1e-6 --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("did you mean '--run.max_time'?"), std::string::npos) << r.output;
  r = run_cli("build-scene " + (d / "c.toml").string() + " --filament.phi_platelet 0.1 --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("did you mean '--filament.phi_platelets'?"), std::string::npos) << r.output;
  // In the file: the key as the file spells it, with its section.
  write(d / "bad.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n[material]\ndesnity = 3000\n");
  r = run_cli("run " + (d / "bad.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("unknown key 'material.desnity' in " + (d / "bad.toml").string() +
                          "; did you mean 'material.density'?"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(d / "out"));
  // A key far from every known one gets no guess.
  write(d / "far.toml", "[material]\nzzzzzzzz = 1\n");
  r = run_cli("run " + (d / "far.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("material.zzzzzzzz"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("did you mean"), std::string::npos) << r.output;
  // The commands without configuration keys.
  r = run_cli("info --jsno");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("did you mean '--json'?"), std::string::npos) << r.output;
  write(d / "sweep.toml", "base = \"" + (d / "c.toml").string() + "\"\n[grid]\nmaterial.friction = [0.1, 0.2]\n");
  r = run_cli("sweep " + (d / "sweep.toml").string() + " --jbos 2 --out " + (d / "sw").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("did you mean '--jobs'?"), std::string::npos) << r.output;
}

TEST(Cli, VersionFlagsPrintTheVersion) {
  const std::string version = std::string("drydem ") + DRYDEM_VERSION + "\n";
  for (const char* args : {"-V", "--version", "run --version", "run -V", "build-scene --version", "sweep --version",
                           "info -V"}) {
    const Result r = run_cli(args);
    EXPECT_EQ(r.code, 0) << args << ": " << r.output;
    EXPECT_EQ(r.output, version) << args;
  }
  EXPECT_NE(run_cli("--help").output.find("--version"), std::string::npos);
  EXPECT_NE(run_cli("run --help").output.find("-V,--version"), std::string::npos);
}

TEST(Cli, QuietRunPrintsNoProgress) {
  const fs::path d = scratch("quiet");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  const std::string base = "run " + (d / "c.toml").string() + " --run.max_steps 20 --run.max_time 1 --out ";
  // Without --quiet: the start and the end on the terminal.
  Result r = run_cli(base + (d / "loud").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 particles"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("completed: 20 steps"), std::string::npos) << r.output;
  // With it: nothing, and run.log is as complete as before. Before the file too.
  for (const std::string& args : {base + (d / "quiet").string() + " --quiet", base + (d / "quiet").string() + " -q",
                                  "run --quiet " + (d / "c.toml").string() +
                                      " --run.max_steps 20 --run.max_time 1 --out " + (d / "quiet").string()}) {
    r = run_cli(args);
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_EQ(r.output, "") << args;
    std::ifstream in(d / "quiet" / "run.log");
    const std::string log((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(log.find("2 particles"), std::string::npos) << log;
    EXPECT_NE(log.find("completed: 20 steps"), std::string::npos) << log;
  }
  // The saved configuration is that of the run, not of the terminal: run.progress as given.
  std::ifstream saved(d / "quiet" / "config.toml");
  const std::string cfg((std::istreambuf_iterator<char>(saved)), std::istreambuf_iterator<char>());
  EXPECT_NE(cfg.find("progress = false"), std::string::npos);
  EXPECT_EQ(cfg.find("quiet ="), std::string::npos) << cfg;
  // Warnings still reach the terminal: a fixed step far above the adaptive one.
  r = run_cli(base + (d / "warned").string() + " --quiet --time.dt 1e-6");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("warning: time.dt = 1e-06 s"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("completed"), std::string::npos) << r.output;
  // On a terminal (a pseudo-terminal from script(1)) the progress line shows every half
  // second, unless --quiet. The run goes on until SIGINT after 1.5 s (exit 5, a checkpoint).
  if (std::system("command -v script > /dev/null 2>&1 && command -v timeout > /dev/null 2>&1") == 0) {
    auto on_tty = [&](const std::string& out, const std::string& extra) {
      return capture("script -qec 'timeout --preserve-status -s INT 1.5 " + drydem::test::binary_path() + " run " +
                     (d / "c.toml").string() + " --scene.kind lattice --run.progress true --run.max_time 1 --out " +
                     (d / out).string() + extra + "' /dev/null");
    };
    r = on_tty("tty", "");
    EXPECT_EQ(r.code, 5) << r.output;
    EXPECT_NE(r.output.find("\rdrydem: t = "), std::string::npos) << r.output;
    r = on_tty("tty-quiet", " --quiet");
    EXPECT_EQ(r.code, 5) << r.output;
    EXPECT_EQ(r.output.find("drydem: t = "), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("800 particles"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("stopped by SIGINT"), std::string::npos) << "a warning: " << r.output;
  }
}

TEST(Cli, QuietBuildSceneAndSweepPrintOnlyErrors) {
  const fs::path d = scratch("quiet-scene");
  // Spheres only, dense enough that the densification reports its progress.
  write(d / "f.toml", "[scene]\nkind = \"filament\"\n[filament]\nlz = 4e-6\nbins = 1\nphi_platelets = 0\n"
                      "phi_spheres = 0.55\n[box]\nlx = 4e-6\nly = 4e-6\n");
  Result r = run_cli("build-scene " + (d / "f.toml").string() + " --out " + (d / "loud").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("drydem: densify:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("drydem build-scene: 0 platelets"), std::string::npos) << r.output;
  r = run_cli("build-scene " + (d / "f.toml").string() + " --quiet --out " + (d / "quiet").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, "");
  EXPECT_TRUE(fs::exists(d / "quiet" / "report.json"));
  // Errors are still printed.
  r = run_cli("build-scene " + (d / "f.toml").string() + " --quiet --filament.phi_spheres 0.9 --out " +
              (d / "bad").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("error"), std::string::npos) << r.output;
  // A sweep's lines on what it starts and writes.
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  write(d / "sweep.toml", "base = \"" + (d / "c.toml").string() + "\"\n[grid]\nmaterial.friction = [0.1, 0.2]\n");
  r = run_cli("sweep " + (d / "sweep.toml").string() + " --scripts-only --out " + (d / "sw").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("run folders"), std::string::npos) << r.output;
  r = run_cli("sweep " + (d / "sweep.toml").string() + " --scripts-only --quiet --out " + (d / "swq").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output, "");
  EXPECT_TRUE(fs::exists(d / "swq" / "sweep.json"));
}

TEST(Cli, HelpShowsBooleansAsTrueOrFalse) {
  const Result r = run_cli("run --help");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("--box.periodic BOOLEAN=true"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--drying.enabled BOOLEAN=false"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("BOOLEAN=1"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("BOOLEAN=0"), std::string::npos) << r.output;
  // The same words go into the saved configuration.
  const fs::path d = scratch("help-bool");
  write(d / "s.csv", kTwoSpheres);
  write(d / "c.toml", "[scene]\nfile = \"" + (d / "s.csv").string() + "\"\n" + kQuiet);
  ASSERT_EQ(run_cli("run " + (d / "c.toml").string() + " --run.max_steps 1 --quiet --out " + (d / "out").string()).code, 0);
  std::ifstream in(d / "out" / "config.toml");
  const std::string cfg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(cfg.find("[drying]\nenabled = false"), std::string::npos) << cfg;
  EXPECT_NE(cfg.find("paper_rule = true"), std::string::npos) << cfg;
}

TEST(Cli, HelpShowsTheComputedDefaultsOfTheOrientationTargets) {
  const Result r = run_cli("run --help");
  ASSERT_EQ(r.code, 0) << r.output;
  // The values bin_targets computes for the default 7 bins: 0.6 + 0.25 |2b/6 - 1|.
  EXPECT_NE(r.output.find("0.6 + 0.25 t"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("(= 0.85,0.7667,0.6833,0.6,0.6833,0.7667,0.85 for the default 7 bins)"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("1 - a_xx - a_yy, for trace 1 (= 0.1,0.1833,0.2667,0.35,0.2667,0.1833,0.1"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("default: 0.05 in every bin"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("default: 0 in every bin"), std::string::npos) << r.output;
}
