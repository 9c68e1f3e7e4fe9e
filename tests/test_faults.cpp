// Nothing lost, nothing accepted silently: the faults a careless or hostile user meets, one
// test each, through the CLI. A second process into a locked folder, a flipped checkpoint byte,
// a changed model on resume, a max_time before the checkpoint, a fresh run over an interrupted
// one, a damaged run.h5.partial, a full disk, strict CSV scenes, and runs killed at random
// moments whose every resume is bitwise the uninterrupted run or refused with a message.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <thread>
#include <nlohmann/json.hpp>
#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace {

using drydem::test::Result;

const std::string& bin() {
  static const std::string b = drydem::test::binary_path();
  return b;
}
Result cli(const std::string& args) { return drydem::test::run_cli(args); }
fs::path scratch(const std::string& name) { return drydem::test::scratch_dir("faults", name); }
void write(const fs::path& p, const std::string& text) { drydem::test::write_file(p, text); }
std::string read(const fs::path& p) { return drydem::test::read_file(p); }

// An 800-sphere stack that runs for a few seconds with a frame every 5e-8 s; run.threads 2 so
// that a resume is bitwise wherever it runs.
std::string stack_config(double max_time = 1.5e-6) {
  char b[512];
  std::snprintf(b, sizeof b,
                "[scene]\nkind = \"lattice\"\nlattice_nx = 10\nlattice_ny = 10\nlattice_nz = 8\nlattice_speed = 0.01\n"
                "[box]\nlx = 6e-6\nly = 6e-6\n[time]\nsafety = 0.02\n[run]\nmax_time = %g\nprogress = false\nthreads = 2\n"
                "[output]\nframe_interval = 5e-8\nseries_interval = 1e-8\n",
                max_time);
  return b;
}

// Starts drydem in the background; returns its pid.
pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> av;
    av.push_back(const_cast<char*>(bin().c_str()));
    for (const auto& a : args) av.push_back(const_cast<char*>(a.c_str()));
    av.push_back(nullptr);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    execv(bin().c_str(), av.data());
    _exit(127);
  }
  return pid;
}
int wait_code(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

// An interrupted run in d/out: started, stopped by SIGTERM after `after` seconds (exit 5).
void interrupted_run(const fs::path& d, double after = 0.4) {
  write(d / "c.toml", stack_config(1e-3));   // far longer than the test waits
  const pid_t pid = spawn({"run", (d / "c.toml").string(), "--out", (d / "out").string()});
  // run.log appears once the run is set up, its signal handlers long installed.
  for (int i = 0; i < 3000 && !fs::exists(d / "out" / "run.log"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::duration<double>(after));
  kill(pid, SIGTERM);
  ASSERT_EQ(wait_code(pid), 5);
  ASSERT_TRUE(fs::exists(d / "out" / "checkpoint.bin"));
}

// --run.max_time a little after the interrupted run's time (its summary.json).
std::string later_max_time(const fs::path& out, double more = 1e-7) {
  const auto j = nlohmann::json::parse(read(out / "summary.json"));
  char b[64];   // a round number, which config.toml writes as given
  std::snprintf(b, sizeof b, " --run.max_time %.6g", std::ceil(j["sim_time_s"].get<double>() / 1e-7) * 1e-7 + more);
  return b;
}

// Every frame's time and positions, in order: equal vectors are bitwise-equal runs.
std::vector<double> frames_x(const fs::path& h5) {
  std::vector<double> all;
  hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return all;
  for (int k = 0;; ++k) {
    const std::string g = "/frames/" + std::to_string(k);
    if (H5Lexists(f, g.c_str(), H5P_DEFAULT) <= 0) break;
    hid_t grp = H5Gopen2(f, g.c_str(), H5P_DEFAULT);
    double t = 0;
    hid_t a = H5Aopen(grp, "time", H5P_DEFAULT);
    H5Aread(a, H5T_NATIVE_DOUBLE, &t);
    H5Aclose(a);
    H5Gclose(grp);
    all.push_back(t);
    hid_t d = H5Dopen2(f, (g + "/position").c_str(), H5P_DEFAULT);
    hid_t sp = H5Dget_space(d);
    std::vector<double> x(static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp)));
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, x.data());
    H5Sclose(sp);
    H5Dclose(d);
    all.insert(all.end(), x.begin(), x.end());
  }
  H5Fclose(f);
  return all;
}

}  // namespace

TEST(Output, ASecondRunIntoALockedFolderIsRefused) {
  const fs::path d = scratch("locked");
  write(d / "c.toml", stack_config());
  fs::create_directories(d / "out");
  // Another process holds the folder: the lock file is taken and names its pid.
  const int fd = ::open((d / "out" / ".lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  ASSERT_EQ(::pwrite(fd, "4242\n", 5, 0), 5);
  const Result r = cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("in use by another drydem process (pid 4242)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find((d / "out").string()), std::string::npos) << r.output;
  for (const char* f : {"config.toml", "run.h5.partial", "run.log", "summary.json"})
    EXPECT_FALSE(fs::exists(d / "out" / f)) << f << " was written";
  const Result b = cli("build-scene " + (d / "c.toml").string() + " --out " + (d / "out").string() +
                          " --scene.kind filament --filament.lz 8e-6 --box.lx 8e-6 --box.ly 8e-6");
  EXPECT_EQ(b.code, 1) << b.output;
  EXPECT_FALSE(fs::exists(d / "out" / "scene.h5.partial"));
  ::close(fd);
  // Two real runs into one folder: the second is refused while the first runs; the first,
  // stopped by SIGTERM, leaves a file that reads and a checkpoint that resumes.
  write(d / "long.toml", stack_config(1e-3));
  const pid_t first = spawn({"run", (d / "long.toml").string(), "--out", (d / "two").string()});
  for (int i = 0; i < 500 && !fs::exists(d / "two" / "run.h5.partial"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const Result second = cli("run " + (d / "long.toml").string() + " --out " + (d / "two").string());
  EXPECT_EQ(second.code, 1) << second.output;
  EXPECT_NE(second.output.find("in use by another drydem process (pid " + std::to_string(first) + ")"),
            std::string::npos)
      << second.output;
  kill(first, SIGTERM);
  EXPECT_EQ(wait_code(first), 5);
  hid_t f = H5Fopen((d / "two" / "run.h5.partial").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << "the first run's file does not open";
  if (f >= 0) H5Fclose(f);
  const Result resumed = cli("run --resume " + (d / "two").string() + later_max_time(d / "two"));
  EXPECT_EQ(resumed.code, 0) << resumed.output;
}

TEST(Checkpoint, AFlippedByteIsDetected) {
  const fs::path d = scratch("flip");
  interrupted_run(d);
  const fs::path ck = d / "out" / "checkpoint.bin";
  const std::string good = read(ck);
  ASSERT_GT(good.size(), 1000u);
  for (const std::size_t at : {std::size_t(3), good.size() / 3, good.size() / 2, good.size() - 40, good.size() - 1}) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    write(ck, bad);
    const Result r = cli("run --resume " + (d / "out").string());
    EXPECT_EQ(r.code, 2) << "byte " << at << ": " << r.output;
    EXPECT_NE(r.output.find("checkpoint.bin is damaged"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("the run cannot be resumed"), std::string::npos) << r.output;
  }
  write(ck, good.substr(0, good.size() - 100));   // truncated
  const Result t = cli("run --resume " + (d / "out").string());
  EXPECT_EQ(t.code, 2) << t.output;
  EXPECT_NE(t.output.find("damaged"), std::string::npos) << t.output;
  write(ck, good);   // the intact one still resumes
  const Result ok = cli("run --resume " + (d / "out").string() + later_max_time(d / "out"));
  EXPECT_EQ(ok.code, 0) << ok.output;
}

TEST(Checkpoint, AChangedModelIsRefusedOnResumeNamingTheKey) {
  const fs::path d = scratch("model");
  interrupted_run(d);
  const fs::path cfg = d / "out" / "config.toml";
  const std::string orig = read(cfg);
  std::string edited = orig;
  const auto at = edited.find("youngs_modulus = ");
  ASSERT_NE(at, std::string::npos);
  edited.replace(at, edited.find('\n', at) - at, "youngs_modulus = 2e7");
  write(cfg, edited);
  const Result r = cli("run --resume " + (d / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("material.youngs_modulus was 1e+07, is now 2e+07"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(d / "out" / "checkpoint.bin"));
  write(cfg, orig);
  const Result ok = cli("run --resume " + (d / "out").string() + later_max_time(d / "out"));
  EXPECT_EQ(ok.code, 0) << ok.output;
}

TEST(Checkpoint, AResumableKeyChangedOnResumeIsWrittenToConfigToml) {
  const fs::path d = scratch("maxtime");
  interrupted_run(d);
  const std::string later = later_max_time(d / "out");
  const Result r = cli("run --resume " + (d / "out").string() + later);
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string cfg = read(d / "out" / "config.toml");
  EXPECT_NE(cfg.find("max_time = " + later.substr(std::string(" --run.max_time ").size())), std::string::npos) << cfg;
  hid_t f = H5Fopen((d / "out" / "run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  H5Fclose(f);
}

TEST(Checkpoint, AResumeMayChangeTheThreadCountButNotTheModel) {
  // A run moved to a machine with other cores: --run.threads is a resumable key (the half list
  // then rounds differently, with a warning); a model key is refused before anything runs.
  const fs::path d = scratch("threads");
  interrupted_run(d);
  const Result bad = cli("run --resume " + (d / "out").string() + " --material.friction 0.3");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--run.threads and --quiet may change (got --material.friction)"), std::string::npos)
      << bad.output;
  const Result r = cli("run --resume " + (d / "out").string() + " --run.threads 1" + later_max_time(d / "out"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(read(d / "out" / "config.toml").find("threads = 1"), std::string::npos);
}

TEST(Checkpoint, AMaxTimeBeforeTheCheckpointIsRefusedAndTheCheckpointKept) {
  const fs::path d = scratch("early");
  interrupted_run(d);
  const std::string before = read(d / "out" / "checkpoint.bin");
  const Result r = cli("run --resume " + (d / "out").string() + " --run.max_time 1e-12");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("run.max_time = 1e-12 s is not after the checkpoint's time"), std::string::npos) << r.output;
  EXPECT_EQ(read(d / "out" / "checkpoint.bin"), before);
  EXPECT_FALSE(fs::exists(d / "out" / "run.h5"));
}

TEST(Output, AFreshRunIntoAFolderWithAnInterruptedRunIsRefusedUnlessOverwrite) {
  const fs::path d = scratch("fresh");
  interrupted_run(d);
  const std::string before = read(d / "out" / "checkpoint.bin");
  const Result r = cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("holds an interrupted run"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--resume"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--overwrite"), std::string::npos) << r.output;
  EXPECT_EQ(read(d / "out" / "checkpoint.bin"), before);
  const Result o = cli("run " + (d / "c.toml").string() + " --out " + (d / "out").string() +
                          " --overwrite --run.max_time 1e-7");
  EXPECT_EQ(o.code, 0) << o.output;
  EXPECT_FALSE(fs::exists(d / "out" / "checkpoint.bin"));
}

// Where the data of a dataset's first chunk lie in the file.
std::pair<std::uint64_t, std::uint64_t> first_chunk(const fs::path& h5, const std::string& dataset) {
  hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  hsize_t offset[2] = {0, 0}, size = 0;
  unsigned mask = 0;
  haddr_t addr = 0;
  hid_t sp = H5Dget_space(d);
  H5Dget_chunk_info(d, sp, 0, offset, &mask, &addr, &size);
  H5Sclose(sp);
  H5Dclose(d);
  H5Fclose(f);
  return {addr, size};
}

TEST(Output, ADamagedPartialFileIsRefusedOnResume) {
  const fs::path d = scratch("garbage");
  interrupted_run(d, 0.8);
  const fs::path part = d / "out" / "run.h5.partial";
  const std::string good = read(part);
  // (1) Bytes flipped inside the data of a frame the checkpoint keeps; (2) a quarter of the
  // file overwritten with noise. Both are refused, and the folder is left to be looked at.
  const auto [addr, size] = first_chunk(part, "/frames/0/position");
  ASSERT_GT(size, 16u);
  std::string flipped = good;
  for (std::uint64_t k = addr + size / 2; k < addr + size / 2 + 8; ++k) flipped[k] = static_cast<char>(flipped[k] ^ 0x5a);
  std::string noise = good;
  std::mt19937 rng(7);
  for (std::size_t k = good.size() / 4; k < good.size() / 2; ++k) noise[k] = static_cast<char>(rng());
  for (const auto& [what, bytes] : {std::pair{"flipped data", flipped}, std::pair{"noise", noise}}) {
    write(part, bytes);
    const Result r = cli("run --resume " + (d / "out").string() + later_max_time(d / "out"));
    EXPECT_EQ(r.code, 2) << what << ": " << r.output;
    EXPECT_NE(r.output.find("run.h5.partial"), std::string::npos) << what << ": " << r.output;
    EXPECT_NE(r.output.find("damaged"), std::string::npos) << what << ": " << r.output;
    EXPECT_FALSE(fs::exists(d / "out" / "run.h5")) << what;
    EXPECT_TRUE(fs::exists(d / "out" / "checkpoint.bin")) << what;
  }
  write(part, good);   // the intact file resumes
  const Result ok = cli("run --resume " + (d / "out").string() + later_max_time(d / "out"));
  EXPECT_EQ(ok.code, 0) << ok.output;
}

TEST(Output, AMissingResumeFileIsNamed) {
  const fs::path d = scratch("missing");
  interrupted_run(d);
  fs::remove(d / "out" / "checkpoint.bin");
  Result r = cli("run --resume " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find(": no checkpoint.bin there"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("no config.toml"), std::string::npos) << r.output;
}

// A real full disk: a small tmpfs (where this process may mount). The run stops with exit 1
// and a message, keeps run.log and leaves a checkpoint; with room again it resumes to the
// uninterrupted run's result, bitwise.
TEST(Output, AFullDiskStopsCleanlyAndTheRunResumesBitwise) {
  const fs::path d = scratch("fulldisk");
  const fs::path mnt = d / "disk";
  fs::create_directories(mnt);
  // 6 MiB: the run stops some frames in (each frame about 120 kB, the room kept for a
  // checkpoint about 1.7 MB), not at its first one.
  if (geteuid() != 0 || mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=6m") != 0)
    GTEST_SKIP() << "cannot mount a tmpfs here (needs root and mount rights)";
  struct Unmount {
    fs::path p;
    ~Unmount() { umount2(p.c_str(), MNT_DETACH); }
  } unmount{mnt};
  write(d / "c.toml", stack_config(1.5e-6));
  const Result ref = cli("run " + (d / "c.toml").string() + " --out " + (d / "ref").string());
  ASSERT_EQ(ref.code, 0) << ref.output;
  const Result r = cli("run " + (d / "c.toml").string() + " --out " + (mnt / "out").string() +
                          " --output.compression 0");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("nearly full"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("Segmentation"), std::string::npos) << r.output;
  EXPECT_GT(fs::file_size(mnt / "out" / "run.log"), 100u);
  EXPECT_NE(read(mnt / "out" / "run.log").find("drydem run --resume"), std::string::npos);
  EXPECT_TRUE(fs::exists(mnt / "out" / "checkpoint.bin"));
  hid_t f = H5Fopen((mnt / "out" / "run.h5.partial").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  int written = 0;
  while (H5Lexists(f, ("/frames/" + std::to_string(written)).c_str(), H5P_DEFAULT) > 0) ++written;
  H5Fclose(f);
  EXPECT_GE(written, 3) << "the disk filled at frame " << written << ", not in the middle of the run";
  std::printf("full disk: stopped before frame %d\n", written);
  ASSERT_EQ(mount("tmpfs", mnt.c_str(), "tmpfs", MS_REMOUNT, "size=64m"), 0);
  const Result g = cli("run --resume " + (mnt / "out").string());
  EXPECT_EQ(g.code, 0) << g.output;
  const auto want = frames_x(d / "ref" / "run.h5"), got = frames_x(mnt / "out" / "run.h5");
  EXPECT_FALSE(want.empty());
  EXPECT_TRUE(want == got) << "the resumed run differs from the uninterrupted one";
}

// The progress line goes to run.log every 10 s of wall time, and is on disk while the run goes
// (a Slurm user tails it). Written through the file sink alone, the lines stayed in its buffer
// and reached the disk in blocks, the last one cut mid-line. A run that may stop on
// convergence (run.stop_speed, here one it never reaches in the test's time) gives its time
// left to run.max_time as a bound.
TEST(Log, ProgressLinesAreOnDiskWhileTheRunGoes) {
  const fs::path d = scratch("progress");
  std::string cfg = stack_config(1.0);   // far longer than the test waits
  cfg.replace(cfg.find("threads = 2\n"), 12, "threads = 2\nstop_speed = 1e-30\n");
  write(d / "c.toml", cfg);
  const pid_t pid = spawn({"run", (d / "c.toml").string(), "--out", (d / "out").string()});
  std::string log;
  bool running = true;
  for (int i = 0; i < 300 && running; ++i) {   // up to 30 s; the first line is due after 10 s
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (fs::exists(d / "out" / "run.log")) log = read(d / "out" / "run.log");
    if (log.find("progress: ") != std::string::npos) break;
    running = waitpid(pid, nullptr, WNOHANG) == 0;
  }
  kill(pid, SIGTERM);
  wait_code(pid);
  ASSERT_TRUE(running) << "the run ended before its first progress line";
  const size_t at = log.find("progress: ");
  ASSERT_NE(at, std::string::npos) << "no progress line in run.log after 30 s:\n" << log;
  const size_t end = log.find('\n', at);
  ASSERT_NE(end, std::string::npos) << "the progress line is not complete on disk:\n" << log.substr(at);
  const std::string line = log.substr(at, end - at);
  EXPECT_TRUE(std::regex_search(line, std::regex(" step [0-9]+, .* particle-steps/s, at most [0-9]+ s left$"))) << line;
}

// Killed at random moments (SIGKILL: no last checkpoint; SIGTERM: one) with checkpoints every
// 50 ms of wall time: every resume ends bitwise as the uninterrupted run, or is refused with a
// message (exit 2), never different. The moments are fractions of how long a whole run takes as
// a process, measured here; a run that finishes before its signal (a machine whose load changed)
// shortens the next waits and does not count as one of the 12 kills.
TEST(Checkpoint, RunsKilledAtRandomMomentsResumeBitwiseOrAreRefused) {
  const fs::path d = scratch("kills");
  std::string cfg = stack_config(1.2e-5);
  cfg.replace(cfg.find("threads = 2\n"), 12, "threads = 2\ncheckpoint_interval = 0.05\n");
  write(d / "c.toml", cfg);
  const auto t0 = std::chrono::steady_clock::now();
  const Result ref = cli("run " + (d / "c.toml").string() + " --out " + (d / "ref").string());
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(ref.code, 0) << ref.output;
  const auto want = frames_x(d / "ref" / "run.h5");
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> when(0.05, 0.9);
  int bitwise = 0, refused = 0, finished_first = 0;
  for (int k = 0; bitwise + refused < 12 && k < 36; ++k) {
    const fs::path out = d / ("k" + std::to_string(k));
    const int sig = k % 2 ? SIGKILL : SIGTERM;
    const pid_t pid = spawn({"run", (d / "c.toml").string(), "--out", out.string()});
    std::this_thread::sleep_for(std::chrono::duration<double>(when(rng) * wall));
    kill(pid, sig);
    const int code = wait_code(pid);
    if (code == 0) {
      ++finished_first;
      wall *= 0.7;
      continue;
    }
    if (!fs::exists(out / "checkpoint.bin")) {   // killed before the first checkpoint: nothing to resume
      const Result r = cli("run --resume " + out.string());
      EXPECT_EQ(r.code, 2) << r.output;
      ++refused;
      continue;
    }
    const Result r = cli("run --resume " + out.string());
    if (r.code == 2) {
      EXPECT_TRUE(r.output.find("damaged") != std::string::npos || r.output.find("missing") != std::string::npos)
          << r.output;
      std::printf("kill %d (signal %d) refused: %s", k, sig, r.output.c_str());
      ++refused;
      continue;
    }
    EXPECT_EQ(r.code, 0) << "kill " << k << " (signal " << sig << "): " << r.output;
    EXPECT_TRUE(frames_x(out / "run.h5") == want) << "kill " << k << " (signal " << sig
                                                       << "): the resumed run differs";
    ++bitwise;
  }
  std::printf("kills: %d resumed bitwise, %d refused with a message, %d finished before the signal\n", bitwise,
              refused, finished_first);
  EXPECT_EQ(bitwise + refused, 12) << "12 kills did not land in 36 runs";
  EXPECT_GE(bitwise, 4) << "too few kills landed after the first checkpoint";
}

// CSV scenes: ids are integers, columns and cells are checked, a particle below the plate is
// refused, a byte-order mark and comment lines are read.
TEST(Scene, CsvIdsAreExactIntegersAndBadTablesAreRefusedNamingRowAndColumn) {
  const fs::path d = scratch("csv");
  const std::string head = "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n";
  const std::string row = ",-1,1e-06,2e-06,3e-06,0,0,0,0,0,0,2.5e-07\n";
  const std::string row2 = ",-1,4e-06,2e-06,3e-06,0,0,0,0,0,0,2.5e-07\n";
  const std::string cfg = "[box]\nperiodic = false\n[run]\nmax_time = 1e-9\nprogress = false\n";
  auto run_csv = [&](const std::string& name, const std::string& csv) {
    write(d / (name + ".csv"), csv);
    write(d / (name + ".toml"), "[scene]\nfile = \"" + (d / (name + ".csv")).string() + "\"\n" + cfg);
    return cli("run " + (d / (name + ".toml")).string() + " --out " + (d / (name + "-out")).string());
  };
  struct Case {
    const char* name;
    std::string csv, message;
  };
  const std::vector<Case> bad = {
      {"bigid", head + "99999999999999999999" + row, "column 'id': 99999999999999999999 is outside the 64-bit integer range"},
      {"fracid", head + "1.5" + row, "column 'id': '1.5' is not an integer"},
      {"dupcol", "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius,x\n1" + row, "column 'x' appears twice in the header"},
      {"unknowncol", "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius,mass\n1" + row, "unknown column 'mass'"},
      {"extra", head + "1" + row.substr(0, row.size() - 1) + ",7\n", ":2: 13 cells, the header has 12"},
      {"short", head + "1,-1,1e-06\n", ":2: 3 cells, the header has 12"},
      {"below", head + "1,-1,1e-06,2e-06,-1e-06,0,0,0,0,0,0,2.5e-07\n", "particle 1: z = -1e-06 m is below the plate"},
      {"dupid", head + "5" + row + "5" + row2, "id 5 appears twice"}};
  for (const auto& c : bad) {
    const Result r = run_csv(c.name, c.csv);
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.name << ": " << r.output;
    EXPECT_FALSE(fs::exists(d / (std::string(c.name) + "-out"))) << c.name;
  }
  // 2^53 and 2^53 + 1 are two ids (a double cannot tell them apart); a BOM and comments are fine.
  const Result big = run_csv("twoids", "\xEF\xBB\xBF# a packing from elsewhere\n" + head + "9007199254740992" + row +
                                           "# the second\n9007199254740993" + row2);
  ASSERT_EQ(big.code, 0) << big.output;
  hid_t f = H5Fopen((d / "twoids-out" / "run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  std::int64_t ids[2] = {0, 0};
  hid_t ds = H5Dopen2(f, "/frames/0/id", H5P_DEFAULT);
  H5Dread(ds, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids);
  H5Dclose(ds);
  H5Fclose(f);
  EXPECT_EQ(ids[0], 9007199254740992LL);
  EXPECT_EQ(ids[1], 9007199254740993LL);
}

// TOML 1.0, strictly (toml++): invalid or ambiguous files are refused naming the line and the
// column; valid TOML that the old reader refused is read; the written config.toml re-runs
// identically, odd characters in paths included.
TEST(Config, InvalidOrAmbiguousTomlIsRefusedNamingLineAndColumn) {
  const fs::path d = scratch("toml-bad");
  const std::string base = "[box]\nperiodic = false\n[run]\nmax_time = 1e-9\nprogress = false\n";
  struct Case {
    const char* name;
    std::string toml, message;
  };
  const std::vector<Case> bad = {
      {"unquoted", "[scene]\nkind = lattice\n" + base, "c.toml: line 2, column 8"},
      {"string-number", "[scene]\nkind = \"lattice\"\n[material]\nyoungs_modulus = \"1e7\"\n" + base,
       "line 4, column 18: expected a number for material.youngs_modulus, got a string"},
      {"twice-dotted", "material.density = 3000\n[material]\ndensity = 4000\n" + base, "line 2"},
      {"two-tables", "[material]\ndensity = 3000\n[material]\nfriction = 0.1\n" + base, "line 3"},
      {"array-of-tables", "[[scene]]\nkind = \"lattice\"\n" + base,
       "[[scene]] is an array of tables; a configuration section is one table: [scene]"},
      {"int-for-bool", "[wall]\nenabled = 1\n" + base, "line 2, column 11: expected true or false for wall.enabled, got an integer"},
      {"float-for-int", "[scene]\nkind = \"lattice\"\nlattice_nx = 4.5\n" + base,
       "line 3, column 14: expected an integer for scene.lattice_nx, got a floating-point number"},
      {"nested", "[material.extra]\nx = 1\n" + base, "material.extra is a table"},
      {"single-for-list", "[filament]\na_xx = 0.5\n" + base, "expected an array [a, b, ...] for filament.a_xx"},
      {"top-level", "out = \"elsewhere\"\n" + base, "line 1, column 7: 'out' is outside any [section]"},
  };
  for (const auto& c : bad) {
    const fs::path dir = d / c.name;
    fs::create_directories(dir);
    write(dir / "c.toml", c.toml);
    const Result r = cli("run " + (dir / "c.toml").string() + " --out " + (dir / "out").string());
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.name << ": " << r.output;
    EXPECT_FALSE(fs::exists(dir / "out")) << c.name;
  }
}

TEST(Config, ValidTomlIsReadAndTheWrittenConfigReRunsIdenticallyWithOddPaths) {
  // A folder and a scene file whose names hold '#', '"', '\\' and a non-ASCII letter.
  const fs::path d = scratch("toml-odd") / "a #b \"c\" \\d \xc3\xa9";
  fs::create_directories(d);
  write(d / "s#1.csv",
        "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n"
        "1,-1,1e-06,2e-06,3e-06,0.01,0,0,0,0,0,2.5e-07\n"
        "2,-1,1.6e-06,2e-06,3e-06,-0.01,0,0,0,0,0,2.5e-07\n");
  // The path as a TOML basic string: '\\', '"' escaped, '#' as \u0023; a multi-line string,
  // underscores in an integer, a comment after a value.
  std::string quoted;
  for (char ch : (d / "s#1.csv").string()) {
    if (ch == '\\' || ch == '"') quoted += '\\';
    if (ch == '#') { quoted += "\\u0023"; continue; }
    quoted += ch;
  }
  write(d / "c.toml", "[scene]\nkind = \"\"\"file\"\"\"\nfile = \"" + quoted +
                          "\"   # the scene\n[filament]\nmax_attempts = 50_000\n[box]\nperiodic = false\n"
                          "[run]\nmax_time = 2e-8\nprogress = false\nthreads = 2\n[output]\nframe_interval = 5e-9\n");
  const Result r = cli("run '" + (d / "c.toml").string() + "' --out '" + (d / "one").string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string written = read(d / "one" / "config.toml");
  EXPECT_NE(written.find("max_attempts = 50000"), std::string::npos) << written;
  const Result again = cli("run '" + (d / "one" / "config.toml").string() + "' --out '" + (d / "two").string() + "'");
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_EQ(read(d / "two" / "config.toml"), written);
  const auto a = frames_x(d / "one" / "run.h5"), b = frames_x(d / "two" / "run.h5");
  EXPECT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "the re-run from config.toml differs";
  // A command-line number that is not TOML (".5e-8") is written as TOML.
  const Result dot = cli("run '" + (d / "c.toml").string() + "' --out '" + (d / "three").string() +
                         "' --run.max_time .5e-8 --gravity.enabled OFF --scene.lattice_nx 010");
  ASSERT_EQ(dot.code, 0) << dot.output;
  const std::string three = read(d / "three" / "config.toml");
  EXPECT_NE(three.find("max_time = 5e-09"), std::string::npos) << three;
  EXPECT_NE(three.find("[gravity]\nenabled = false"), std::string::npos) << three;   // as CLI11 read OFF
  EXPECT_NE(three.find("lattice_nx = 8"), std::string::npos) << three;               // 010 is octal to CLI11
}

// A density, modulus or speed that makes a mass, an inertia, a stiffness or the start state
// non-finite (or zero) in the build's precision is refused before anything is written.
TEST(Config, DerivedQuantitiesThatAreNotFiniteAreRefusedNamingTheKeys) {
  const fs::path d = scratch("derived");
  write(d / "c.toml", stack_config());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--material.density 1e308", "material.density = 1e+308 kg/m^3"},
      {"--material.density 1e-300", "material.density = 1e-300 kg/m^3"},
      {"--material.youngs_modulus 1e300", "give a Hertz stiffness"},
      {"--scene.lattice_speed 1e200", "scene: the start state is not finite: particle "}};
  int k = 0;
  for (const auto& [args, message] : cases) {
    const fs::path out = d / ("out" + std::to_string(k++));
    const Result r = cli("run " + (d / "c.toml").string() + " --out " + out.string() + " " + args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << ": " << r.output;
    EXPECT_FALSE(fs::exists(out)) << args << ": something was written";
  }
}

// Faults found by probing the CLI as a careless user: each is refused with its reason, and
// nothing is overwritten.
TEST(Output, ImportAndExportNeverWriteOverTheirInputOrARunsFiles) {
  const fs::path d = scratch("overwrite");
  write(d / "c.toml", stack_config(1e-8));
  ASSERT_EQ(cli("run " + (d / "c.toml").string() + " --out " + (d / "o").string()).code, 0);
  const std::string h5 = read(d / "o" / "run.h5");
  Result r = cli("export " + (d / "o").string() + " --format lammps-dump --out " + (d / "o" / "run.h5").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("would replace the run's own run.h5"), std::string::npos) << r.output;
  EXPECT_EQ(read(d / "o" / "run.h5"), h5);
  r = cli("export " + (d / "o").string() + " --format lammps-dump --out " + d.string());
  EXPECT_EQ(r.code, 2) << r.output;
  ASSERT_EQ(cli("export " + (d / "o").string() + " --format lammps-dump --out " + (d / "a.dump").string()).code, 0);
  const std::string dump = read(d / "a.dump");
  r = cli("import " + (d / "a.dump").string() + " --out " + (d / "a.dump").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(read(d / "a.dump"), dump);
  r = cli("import " + (d / "a.dump").string() + " --out " + (d / "s.csv").string() + " --toml " + (d / "s.csv").string());
  EXPECT_EQ(r.code, 2) << r.output;
}

TEST(Config, ProbedBadInputsAreRefusedWithTheirReason) {
  const fs::path d = scratch("probed");
  write(d / "c.toml", stack_config(1e-8));
  write(d / "s2.toml", "[scene2]\n");
  fs::create_directories(d / "folder");
  write(d / "sw.toml", "base = \"" + (d / "nope.toml").string() + "\"\n[grid]\nmaterial.density = [3000]\n");
  write(d / "sw2.toml", "base = \"" + (d / "c.toml").string() + "\"\n[grid]\nmaterial.density = [3000, 3000]\n");
  write(d / "afile", "x");
  const std::string c = (d / "c.toml").string(), o = " --out " + (d / "out").string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"run " + c + o + " --run.threads 100000", "--run.threads: must be in [0, 1024]"},
      {"run " + c + o + " --scene.lattice_nx 100000 --scene.lattice_ny 100000", "more than the 2^31 - 1 a scene may hold"},
      {"run " + (d / "s2.toml").string() + o, "line 1, column 1: unknown section [scene2]; did you mean 'scene'?"},
      {"run " + c + o + " --scene.kind file --scene.file " + (d / "folder").string(), "is a folder, not a CSV file"},
      {"run --resume " + (d / "afile").string(), "not a folder (a file)"},
      {"sweep " + (d / "sw.toml").string() + o + " --scripts-only", "is not a file"},
      {"sweep " + (d / "sw2.toml").string() + o + " --scripts-only", "grid key material.density lists 3000 twice"}};
  for (const auto& [args, message] : cases) {
    const Result r = cli(args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << ": " << r.output;
  }
  EXPECT_FALSE(fs::exists(d / "out"));
}

// config.toml names its files by absolute paths: DIR/config.toml repeats the run from anywhere.
TEST(Config, TheWrittenConfigRepeatsAFileSceneFromAnotherFolder) {
  const fs::path d = scratch("relative");
  fs::create_directories(d / "sub");
  write(d / "sub" / "r.csv", "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n1,-1,1e-06,2e-06,3e-06,0.01,0,0,0,0,0,2.5e-07\n");
  write(d / "sub" / "c.toml", "[scene]\nfile = \"sub/r.csv\"\n[box]\nperiodic = false\n[run]\nmax_time = 1e-8\nprogress = false\n");
  ASSERT_EQ(drydem::test::shell("cd " + d.string() + " && " + bin() + " run sub/c.toml --out one").code, 0);
  const Result again = drydem::test::shell("cd / && " + bin() + " run " + (d / "one" / "config.toml").string() +
                                           " --out " + (d / "two").string());
  EXPECT_EQ(again.code, 0) << again.output;
  EXPECT_TRUE(frames_x(d / "one" / "run.h5") == frames_x(d / "two" / "run.h5"));
}
