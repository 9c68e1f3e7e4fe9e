// drydem sweep: the grid expands to one folder per combination with its resolved config; a
// complete run is skipped, an interrupted sweep resumes, a bad value marks one run failed
// while the others go on; the Slurm script is valid bash with one array task per run.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>
#include "test_util.hpp"

namespace fs = std::filesystem;
using drydem::test::binary_path;

namespace {

int sh(const std::string& cmd) {
  const int st = std::system((cmd + " > /dev/null 2>&1").c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("drydem-test-sweep-" + name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

const std::string kBase = std::string(DRYDEM_SOURCE_DIR) + "/configs/spheres.toml";

}  // namespace

TEST(Sweep, GridExpandsToFoldersWithResolvedConfigsAndSkipsCompleteRuns) {
  const fs::path d = scratch("grid");
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\njobs = 2\n[grid]\nmaterial.friction = [0.1, 0.3]\n"
                              << "filament.seed = [1, 2, 3]\n[set]\nrun.max_time = 2e-7\n";
  ASSERT_EQ(sh(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string()), 0);
  const auto j = nlohmann::json::parse(std::ifstream(d / "out" / "sweep.json"));
  ASSERT_EQ(j["runs"].size(), 6u);
  std::set<std::string> names;
  for (const auto& r : j["runs"]) {
    EXPECT_EQ(r["status"], "complete") << r.dump();
    const fs::path f = r["folder"].get<std::string>();
    names.insert(f.filename().string());
    const std::string cfg = read(f / "config.toml");
    EXPECT_NE(cfg.find("friction = " + r["params"]["material.friction"].get<std::string>()), std::string::npos);
    EXPECT_NE(cfg.find("seed = " + r["params"]["filament.seed"].get<std::string>()), std::string::npos);
    EXPECT_NE(cfg.find("max_time = 2e-7"), std::string::npos);
    const auto s = nlohmann::json::parse(std::ifstream(f / "summary.json"));
    EXPECT_DOUBLE_EQ(s["sim_time_s"].get<double>() >= 2e-7 ? 1.0 : 0.0, 1.0);
  }
  // A composition grid with a limit on the total leaves the dense corner out.
  std::ofstream(d / "phi.toml") << "base = \"" << kBase << "\"\nmax_phi_total = 0.6\n[grid]\n"
                                << "filament.phi_platelets = [0.2, 0.3]\nfilament.phi_spheres = [0.3, 0.4]\n";
  ASSERT_EQ(sh(binary_path() + " sweep " + (d / "phi.toml").string() + " --out " + (d / "phi").string() +
               " --scripts-only"), 0);
  const auto jp = nlohmann::json::parse(std::ifstream(d / "phi" / "sweep.json"));
  ASSERT_EQ(jp["runs"].size(), 3u);
  EXPECT_FALSE(fs::exists(d / "phi" / "phi_platelets-0.3_phi_spheres-0.4"));
  EXPECT_EQ(names, (std::set<std::string>{"friction-0.1_seed-1", "friction-0.1_seed-2", "friction-0.1_seed-3",
                                          "friction-0.3_seed-1", "friction-0.3_seed-2", "friction-0.3_seed-3"}));
  // Again: nothing runs, every summary is untouched.
  const auto t = fs::last_write_time(d / "out" / "friction-0.1_seed-1" / "summary.json");
  ASSERT_EQ(sh(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string()), 0);
  EXPECT_EQ(fs::last_write_time(d / "out" / "friction-0.1_seed-1" / "summary.json"), t);
  fs::remove_all(d);
}

TEST(Sweep, ABadValueFailsOneRunAndTheOthersGoOn) {
  const fs::path d = scratch("fail");
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\n[grid]\nmaterial.youngs_modulus = [1e7, -1]\n"
                              << "[set]\nrun.max_time = 2e-7\n";
  EXPECT_EQ(sh(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string()), 6);
  const auto j = nlohmann::json::parse(std::ifstream(d / "out" / "sweep.json"));
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["status"], "complete");
  EXPECT_EQ(j["runs"][1]["status"], "failed");
  EXPECT_NE(j["runs"][1]["message"].get<std::string>().find("youngs_modulus"), std::string::npos);
  // An unknown key is the sweep's error: nothing runs.
  std::ofstream(d / "bad.toml") << "base = \"" << kBase << "\"\n[grid]\nmaterial.frobnication = [1, 2]\n";
  EXPECT_EQ(sh(binary_path() + " sweep " + (d / "bad.toml").string() + " --out " + (d / "out2").string()), 2);
  EXPECT_FALSE(fs::exists(d / "out2" / "sweep.json"));
  fs::remove_all(d);
}

TEST(Sweep, AnInterruptedSweepResumesItsRuns) {
  const fs::path d = scratch("resume");
  // Two runs of a few seconds, one at a time (time.safety 0.02, finer than the default, so
  // that they last long enough); SIGTERM while the first runs.
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\njobs = 1\n[grid]\nmaterial.friction = [0.1, 0.2]\n"
                              << "[set]\nrun.max_time = 3e-6\nrun.threads = 2\ntime.safety = 0.02\n";
  const std::string cmd = binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string();
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + cmd + " > /dev/null 2>&1").c_str(), (char*)nullptr);
    _exit(127);
  }
  const fs::path log = d / "out" / "friction-0.1" / "run.log";
  for (int k = 0; k < 300 && !fs::exists(log); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  kill(pid, SIGTERM);   // the sweep itself (sh exec'd it): it passes SIGTERM on to its run
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 5) << "the sweep reports the interruption";
  // The run that was going when the signal came has a checkpoint (the first, unless it had
  // finished already on a fast machine).
  std::string stopped;
  for (const char* r : {"friction-0.1", "friction-0.2"})
    if (fs::exists(d / "out" / r / "checkpoint.bin")) stopped = r;
  ASSERT_FALSE(stopped.empty()) << "no run was left with a checkpoint";
  // Again: the interrupted run resumes, the other starts, both complete.
  ASSERT_EQ(sh(cmd), 0);
  const auto j = nlohmann::json::parse(std::ifstream(d / "out" / "sweep.json"));
  for (const auto& r : j["runs"]) EXPECT_EQ(r["status"], "complete") << r.dump();
  const auto s = nlohmann::json::parse(std::ifstream(d / "out" / stopped / "summary.json"));
  EXPECT_TRUE(s["resumed"].get<bool>());
  fs::remove_all(d);
}

TEST(Sweep, SlurmScriptIsValidBashWithOneArrayTaskPerRun) {
  const fs::path d = scratch("slurm");
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\n[grid]\nmaterial.friction = [0.1, 0.2, 0.3]\n"
                              << "[set]\nrun.max_time = 2e-7\n";
  ASSERT_EQ(sh(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string() +
               " --scripts-only"), 0);
  const fs::path slurm = d / "out" / "sweep.slurm";
  EXPECT_EQ(sh("bash -n " + slurm.string()), 0);
  EXPECT_NE(read(slurm).find("#SBATCH --array=0-2\n"), std::string::npos);
  std::istringstream lines(read(d / "out" / "runs.txt"));
  int n = 0;
  for (std::string l; std::getline(lines, l);) ++n;
  EXPECT_EQ(n, 3);
  EXPECT_FALSE(fs::exists(d / "out" / "friction-0.2" / "summary.json")) << "--scripts-only runs nothing";
  // One array task, as Slurm would start it, runs its run; a second start of it does nothing.
  ASSERT_EQ(sh("SLURM_ARRAY_TASK_ID=1 bash " + slurm.string()), 0);
  const auto s = nlohmann::json::parse(std::ifstream(d / "out" / "friction-0.2" / "summary.json"));
  EXPECT_EQ(s["status"], "completed");
  const auto t = fs::last_write_time(d / "out" / "friction-0.2" / "summary.json");
  ASSERT_EQ(sh("SLURM_ARRAY_TASK_ID=1 bash " + slurm.string()), 0);
  EXPECT_EQ(fs::last_write_time(d / "out" / "friction-0.2" / "summary.json"), t);
  fs::remove_all(d);
}
