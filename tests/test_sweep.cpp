// drydem sweep: the grid expands to one folder per combination with its resolved config; a
// complete run is skipped, an interrupted sweep resumes, a bad value marks one run failed
// while the others go on; the Slurm script is valid bash with one array task per run.
// The Slurm script's behaviour is tested without slurmctld: bash runs it with the SLURM_*
// variables a task gets, a fake scontrol (and where the exit code matters, a fake drydem)
// first on PATH recording their arguments.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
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

fs::path scratch(const std::string& name) { return drydem::test::scratch_dir("sweep", name); }

std::string read(const fs::path& p) {
  std::ifstream in(p);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

const std::string kBase = std::string(DRYDEM_SOURCE_DIR) + "/configs/spheres.toml";

// Runs a command, returns its exit code and puts its stdout and stderr in *out.
int sh_out(const std::string& cmd, std::string* out) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  out->clear();
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out->append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void write_exe(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
  fs::permissions(p, fs::perms::owner_all);
}

// A folder of fakes for PATH: scontrol records its arguments in LOG/scontrol.args; with
// fake_drydem, drydem records its arguments and OMP_NUM_THREADS in LOG/drydem.args and exits
// with $FAKE_EXIT (0), or with 5 on SIGTERM after writing LOG/drydem.term, like the real one.
fs::path fakes(const fs::path& d) {
  const fs::path bin = d / "bin";
  fs::create_directories(bin);
  write_exe(bin / "scontrol", "#!/bin/sh\necho \"$@\" >> " + (d / "scontrol.args").string() + "\n");
  write_exe(bin / "drydem", "#!/bin/bash\necho \"$* OMP_NUM_THREADS=$OMP_NUM_THREADS\" >> " +
                                (d / "drydem.args").string() + "\n" +
                                "trap 'echo TERM > " + (d / "drydem.term").string() + "; exit 5' TERM\n" +
                                "if [ -n \"${FAKE_WAIT:-}\" ]; then touch " + (d / "drydem.started").string() +
                                "; while :; do sleep 0.05; done; fi\nexit ${FAKE_EXIT:-0}\n");
  return bin;
}

// The environment of array task TASK of job 77 with CPUS cores, the fakes first on PATH.
std::string task_env(const fs::path& bin, int task, int cpus) {
  return "env PATH=" + bin.string() + ":$PATH SLURM_ARRAY_JOB_ID=77 SLURM_ARRAY_TASK_ID=" + std::to_string(task) +
         " SLURM_CPUS_PER_TASK=" + std::to_string(cpus) + " ";
}

// A sweep of the given runs of friction (0.1, 0.2, ...) written with --scripts-only.
fs::path scripts_only(const fs::path& d, int runs, const std::string& top = "") {
  std::ostringstream grid;
  for (int k = 0; k < runs; ++k) grid << (k ? ", " : "") << "0." << k + 1;
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\n" << top << "[grid]\nmaterial.friction = [" << grid.str()
                              << "]\n[set]\nrun.max_time = 2e-7\n";
  EXPECT_EQ(sh(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string() +
               " --scripts-only"), 0);
  return d / "out";
}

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
    EXPECT_NE(cfg.find("max_time = 2e-07"), std::string::npos);
    const auto s = nlohmann::json::parse(std::ifstream(f / "summary.json"));
    EXPECT_DOUBLE_EQ(s["sim_time_s"].get<double>() >= 2e-7 ? 1.0 : 0.0, 1.0);
  }
  // The folders say the same: every run complete, each with the exit code the sweep saw.
  EXPECT_EQ(sh(binary_path() + " sweep --status " + (d / "out").string()), 0);
  EXPECT_EQ(read(d / "out" / "friction-0.1_seed-1" / "exit_code"), "0\n");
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
  // Two runs of over a second each here, one at a time (time.safety 0.02, finer than the
  // default, so that they last long enough); SIGTERM 0.15 s after the first one's log appears,
  // while it steps. (With 3e-6 s and 0.8 s, a quiet hour here finished the first run in 0.8 s
  // and the signal found the second one setting up, with no checkpoint yet.)
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\njobs = 1\n[grid]\nmaterial.friction = [0.1, 0.2]\n"
                              << "[set]\nrun.max_time = 6e-6\nrun.threads = 2\ntime.safety = 0.02\n";
  const std::string cmd = binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string();
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + cmd + " > /dev/null 2>&1").c_str(), (char*)nullptr);
    _exit(127);
  }
  const fs::path log = d / "out" / "friction-0.1" / "run.log";
  for (int k = 0; k < 3000 && !fs::exists(log); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  kill(pid, SIGTERM);   // the sweep itself (sh exec'd it): it passes SIGTERM on to its run
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 5) << "the sweep reports the interruption";
  // The run that was going when the signal came has a checkpoint (the first).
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

TEST(Sweep, CpusPerTaskMustBeAPositiveInteger) {
  const fs::path d = scratch("cpus-bad");
  for (const char* v : {"0", "-1", "2.5", "\"two\""}) {
    std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\ncpus_per_task = " << v
                                << "\n[grid]\nmaterial.friction = [0.1]\n";
    std::string o;
    EXPECT_EQ(sh_out(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string() +
                     " --scripts-only", &o), 2) << v;
    EXPECT_NE(o.find("cpus_per_task must be a positive integer"), std::string::npos) << v << ": " << o;
    EXPECT_FALSE(fs::exists(d / "out" / "sweep.json")) << v;
  }
  fs::remove_all(d);
}

TEST(Sweep, TheSlurmScriptAsksForItsCpusAndRunsThatManyThreads) {
  const fs::path d = scratch("cpus");
  const fs::path out = scripts_only(d, 2, "cpus_per_task = 3\n");
  const std::string script = read(out / "sweep.slurm");
  EXPECT_NE(script.find("#SBATCH --cpus-per-task=3\n"), std::string::npos);
  EXPECT_NE(script.find("#SBATCH --requeue\n"), std::string::npos);
  EXPECT_NE(script.find("#SBATCH --signal=B:USR1@"), std::string::npos);
  const fs::path bin = fakes(d);
  fs::remove(bin / "drydem");   // the real one runs
  // The task got 2 cpus (what Slurm grants is in SLURM_CPUS_PER_TASK): the run has 2 threads,
  // and keeps them in its config.toml for a resume.
  std::string o;
  ASSERT_EQ(sh_out(task_env(bin, 1, 2) + "bash " + (out / "sweep.slurm").string(), &o), 0) << o;
  const fs::path run = out / "friction-0.2";
  const auto s = nlohmann::json::parse(std::ifstream(run / "summary.json"));
  EXPECT_EQ(s["status"], "completed");
  EXPECT_EQ(s["threads"], 2);
  EXPECT_NE(read(run / "config.toml").find("threads = 2\n"), std::string::npos);
  EXPECT_EQ(read(run / "exit_code"), "0\n");
  EXPECT_FALSE(fs::exists(d / "scontrol.args")) << "a complete run is not requeued";
  fs::remove_all(d);
}

TEST(Sweep, ASlurmTaskRequeuesOnExit5ResumesACheckpointAndSkipsFinishedRuns) {
  const fs::path d = scratch("requeue");
  const fs::path out = scripts_only(d, 3, "cpus_per_task = 3\n");
  const fs::path bin = fakes(d);
  const std::string slurm = "DRYDEM_EXE=" + (bin / "drydem").string() + " bash " + (out / "sweep.slurm").string();
  const std::string r1 = (out / "friction-0.1").string();
  std::string o;
  // A new run starts on the task's cpus; drydem says interrupted (5): the task requeues itself.
  EXPECT_EQ(sh_out(task_env(bin, 0, 2) + "FAKE_EXIT=5 " + slurm, &o), 5) << o;
  EXPECT_EQ(read(d / "drydem.args"),
            "run " + r1 + "/config.toml --out " + r1 + " --run.progress false --run.threads 2 OMP_NUM_THREADS=2\n");
  EXPECT_EQ(read(d / "scontrol.args"), "requeue 77_0\n");
  EXPECT_EQ(read(out / "friction-0.1" / "exit_code"), "5\n");
  // The requeued task finds the checkpoint: it resumes (the threads are in the run's config.toml).
  std::ofstream(out / "friction-0.1" / "checkpoint.bin") << "state";
  fs::remove(d / "drydem.args");
  EXPECT_EQ(sh_out(task_env(bin, 0, 2) + slurm, &o), 0) << o;
  EXPECT_EQ(read(d / "drydem.args"), "run --resume " + r1 + " --run.progress false OMP_NUM_THREADS=2\n");
  EXPECT_EQ(read(d / "scontrol.args"), "requeue 77_0\n") << "exit 0 requeues nothing";
  // A complete run and a failed one are skipped: drydem does not start.
  fs::remove(out / "friction-0.1" / "checkpoint.bin");
  std::ofstream(out / "friction-0.1" / "summary.json") << nlohmann::json{{"status", "completed"}}.dump(2);
  std::ofstream(out / "friction-0.2" / "summary.json") << nlohmann::json{{"status", "failed"}}.dump(2);
  fs::remove(d / "drydem.args");
  EXPECT_EQ(sh_out(task_env(bin, 0, 2) + slurm, &o), 0);
  EXPECT_NE(o.find("complete, skipped"), std::string::npos) << o;
  EXPECT_EQ(sh_out(task_env(bin, 1, 2) + slurm, &o), 0);
  EXPECT_NE(o.find("failed before, not run again"), std::string::npos) << o;
  // A checkpoint whose resume was refused (exit 2) is not resumed again, as --status says.
  fs::remove(out / "friction-0.2" / "summary.json");
  std::ofstream(out / "friction-0.2" / "checkpoint.bin") << "state";
  std::ofstream(out / "friction-0.2" / "exit_code") << "2\n";
  fs::remove(d / "drydem.args");
  EXPECT_EQ(sh_out(task_env(bin, 1, 2) + slurm, &o), 0);
  EXPECT_NE(o.find("cannot be resumed"), std::string::npos) << o;
  EXPECT_FALSE(fs::exists(d / "drydem.args")) << "drydem does not start";
  EXPECT_TRUE(fs::exists(out / "friction-0.2" / "checkpoint.bin"));
  fs::remove(out / "friction-0.2" / "checkpoint.bin");
  fs::remove(out / "friction-0.2" / "exit_code");
  std::ofstream(out / "friction-0.2" / "summary.json") << nlohmann::json{{"status", "failed"}}.dump(2);
  // A run whose lock another task holds is skipped.
  const int fd = open((out / "friction-0.3" / ".lock").c_str(), O_WRONLY | O_CREAT, 0644);
  ASSERT_EQ(flock(fd, LOCK_EX), 0);
  EXPECT_EQ(sh_out(task_env(bin, 2, 2) + slurm, &o), 0);
  EXPECT_NE(o.find("running in another task"), std::string::npos) << o;
  close(fd);
  EXPECT_FALSE(fs::exists(d / "drydem.args"));
  // Without SLURM_CPUS_PER_TASK the file's cpus_per_task; outside an array job nothing is requeued.
  EXPECT_EQ(sh_out("env -u SLURM_CPUS_PER_TASK -u SLURM_ARRAY_JOB_ID PATH=" + bin.string() +
                   ":$PATH SLURM_ARRAY_TASK_ID=2 FAKE_EXIT=5 " + slurm, &o), 5) << o;
  const std::string r3 = (out / "friction-0.3").string();
  EXPECT_EQ(read(d / "drydem.args"),
            "run " + r3 + "/config.toml --out " + r3 + " --run.progress false --run.threads 3 OMP_NUM_THREADS=3\n");
  EXPECT_EQ(read(d / "scontrol.args"), "requeue 77_0\n");
  fs::remove_all(d);
}

namespace {
// Starts `bash SCRIPT` with the environment ENV, its output to LOG; returns its pid.
pid_t start_task(const std::string& env, const fs::path& script, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + env + "bash " + script.string() + " > " + log.string() + " 2>&1").c_str(),
          (char*)nullptr);
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

bool wait_for(const fs::path& p) {
  for (int k = 0; k < 3000 && !fs::exists(p); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return fs::exists(p);
}
}  // namespace

TEST(Sweep, TheTimeLimitWarningCheckpointsTheRunAndTheTaskRequeuesItselfAndResumes) {
  const fs::path d = scratch("timelimit");
  // One run of over a second here (time.safety 0.02 and 6e-6 s, as in
  // AnInterruptedSweepResumesItsRuns), signalled 0.2 s after its log appears.
  std::ofstream(d / "s.toml") << "base = \"" << kBase << "\"\ncpus_per_task = 2\n[grid]\nmaterial.friction = [0.1]\n"
                              << "[set]\nrun.max_time = 6e-6\ntime.safety = 0.02\n";
  ASSERT_EQ(sh(binary_path() + " sweep " + (d / "s.toml").string() + " --out " + (d / "out").string() +
               " --scripts-only"), 0);
  const fs::path bin = fakes(d);
  fs::remove(bin / "drydem");
  const fs::path run = d / "out" / "friction-0.1", script = d / "out" / "sweep.slurm";
  // Slurm's USR1 before the time limit (--signal=B:USR1@120) goes to the batch shell.
  const pid_t pid = start_task(task_env(bin, 0, 2), script, d / "task1.out");
  ASSERT_TRUE(wait_for(run / "run.log"));   // drydem catches TERM from before it opens run.log
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(pid, SIGUSR1);
  ASSERT_EQ(wait_exit(pid), 5) << read(d / "task1.out");
  EXPECT_TRUE(fs::exists(run / "checkpoint.bin")) << read(d / "task1.out");
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(run / "summary.json"))["status"], "interrupted");
  EXPECT_EQ(read(d / "scontrol.args"), "requeue 77_0\n");
  std::string o;
  EXPECT_EQ(sh_out(binary_path() + " sweep --status " + (d / "out").string(), &o), 7) << o;
  EXPECT_NE(o.find("  interrupted  1\n"), std::string::npos) << o;
  // The requeued task resumes the run to its end.
  ASSERT_EQ(sh_out(task_env(bin, 0, 2) + "bash " + script.string(), &o), 0) << o;
  const auto s = nlohmann::json::parse(std::ifstream(run / "summary.json"));
  EXPECT_EQ(s["status"], "completed");
  EXPECT_TRUE(s["resumed"].get<bool>());
  EXPECT_EQ(s["threads"], 2);
  EXPECT_FALSE(fs::exists(run / "checkpoint.bin"));
  EXPECT_EQ(read(d / "scontrol.args"), "requeue 77_0\n");
  EXPECT_EQ(sh(binary_path() + " sweep --status " + (d / "out").string()), 0);
  fs::remove_all(d);
}

TEST(Sweep, ACancelledTaskPassesTermToTheRunAndIsNotRequeued) {
  const fs::path d = scratch("cancel");
  const fs::path out = scripts_only(d, 1);
  const fs::path bin = fakes(d);
  // scancel sends TERM to the batch shell: drydem gets it (and would checkpoint), exits 5,
  // and the task stays stopped; sbatch again resumes it.
  const pid_t pid = start_task(task_env(bin, 0, 1) + "FAKE_WAIT=1 DRYDEM_EXE=" + (bin / "drydem").string() + " ",
                               out / "sweep.slurm", d / "task.out");
  ASSERT_TRUE(wait_for(d / "drydem.started"));
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 5) << read(d / "task.out");
  EXPECT_EQ(read(d / "drydem.term"), "TERM\n");
  EXPECT_FALSE(fs::exists(d / "scontrol.args"));
  EXPECT_NE(read(d / "task.out").find("not requeued"), std::string::npos) << read(d / "task.out");
  fs::remove_all(d);
}

TEST(Sweep, RunsTxtLinesRunEachRunWithTheThreadsOfCpusPerTask) {
  const fs::path d = scratch("runs-txt");
  const fs::path out = scripts_only(d, 2, "cpus_per_task = 2\n");
  std::istringstream lines(read(out / "runs.txt"));
  std::vector<std::string> l;
  for (std::string s; std::getline(lines, s);) l.push_back(s);
  ASSERT_EQ(l.size(), 2u);
  for (const auto& s : l) {
    EXPECT_NE(s.find(" --run.threads 2"), std::string::npos) << s;
    EXPECT_NE(s.find("OMP_NUM_THREADS=2"), std::string::npos) << s;
  }
  // A line as GNU parallel runs it (through the shell): the run has 2 threads; again, nothing.
  std::ofstream(d / "line.sh") << l[1] << "\n";
  ASSERT_EQ(sh("bash " + (d / "line.sh").string()), 0);
  const fs::path summary = out / "friction-0.2" / "summary.json";
  const auto s = nlohmann::json::parse(std::ifstream(summary));
  EXPECT_EQ(s["status"], "completed");
  EXPECT_EQ(s["threads"], 2);
  const auto t = fs::last_write_time(summary);
  ASSERT_EQ(sh("bash " + (d / "line.sh").string()), 0);
  EXPECT_EQ(fs::last_write_time(summary), t);
  fs::remove_all(d);
}

TEST(Sweep, StatusReadsTheRunFoldersIntoSweepJsonAndSaysWhatIsLeft) {
  const fs::path d = scratch("status");
  const fs::path out = scripts_only(d, 5);
  auto summary = [&](const std::string& run, const nlohmann::json& j) {
    std::ofstream(out / run / "summary.json") << j.dump(2) << "\n";
  };
  summary("friction-0.1", {{"status", "completed"}, {"sim_time_s", 2e-7}});
  summary("friction-0.2", {{"status", "interrupted"}, {"sim_time_s", 1e-7}});
  std::ofstream(out / "friction-0.2" / "checkpoint.bin") << "state";
  summary("friction-0.3", {{"status", "failed"}, {"message", "the state stopped being finite"}});
  std::ofstream(out / "friction-0.3" / "exit_code") << "3\n";
  std::ofstream(out / "friction-0.4" / "run.log") << "started\n";   // and died of exit 1: no summary
  std::ofstream(out / "friction-0.4" / "exit_code") << "1\n";
  const std::string status = binary_path() + " sweep --status " + out.string();
  std::string o;
  EXPECT_EQ(sh_out(status, &o), 7) << o;
  for (const char* line : {"  complete     1\n", "  interrupted  1\n", "  running      0\n", "  pending      1\n",
                           "  failed       2\n"})
    EXPECT_NE(o.find(line), std::string::npos) << line << " in\n" << o;
  EXPECT_NE(o.find("the state stopped being finite"), std::string::npos) << o;
  auto statuses = [&] {
    std::map<std::string, nlohmann::json> m;
    const auto j = nlohmann::json::parse(std::ifstream(out / "sweep.json"));
    for (const auto& r : j["runs"]) m[r["name"].get<std::string>()] = r;
    return m;
  };
  auto m = statuses();
  EXPECT_EQ(m["friction-0.1"]["status"], "complete");
  EXPECT_EQ(m["friction-0.1"]["sim_time_s"], 2e-7);
  EXPECT_EQ(m["friction-0.2"]["status"], "interrupted");
  EXPECT_EQ(m["friction-0.3"]["status"], "failed");
  EXPECT_EQ(m["friction-0.3"]["exit_code"], 3);
  EXPECT_EQ(m["friction-0.3"]["message"], "the state stopped being finite");
  EXPECT_EQ(m["friction-0.4"]["status"], "failed");
  EXPECT_EQ(m["friction-0.4"]["exit_code"], 1);
  EXPECT_EQ(m["friction-0.5"]["status"], "pending");
  // A run that holds its lock is running.
  const int fd = open((out / "friction-0.5" / ".lock").c_str(), O_WRONLY | O_CREAT, 0644);
  ASSERT_EQ(flock(fd, LOCK_EX), 0);
  EXPECT_EQ(sh_out(status, &o), 7) << o;
  EXPECT_EQ(statuses()["friction-0.5"]["status"], "running");
  close(fd);
  // A checkpoint whose resume was refused (exit 2: another version's, or a key changed) is a
  // failure that says what to do, not an interrupted run retried forever.
  std::ofstream(out / "friction-0.2" / "exit_code") << "2\n";
  EXPECT_EQ(sh_out(status, &o), 7) << o;
  EXPECT_EQ(statuses()["friction-0.2"]["status"], "failed");
  EXPECT_NE(statuses()["friction-0.2"]["message"].get<std::string>().find("remove"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "friction-0.2" / "checkpoint.bin")) << "nothing is deleted";
  // Killed after a periodic checkpoint (137): still resumable.
  std::ofstream(out / "friction-0.2" / "exit_code") << "137\n";
  EXPECT_EQ(sh_out(status, &o), 7) << o;
  EXPECT_EQ(statuses()["friction-0.2"]["status"], "interrupted");
  fs::remove(out / "friction-0.2" / "exit_code");
  // Every run finished, two failed: 6. Every run complete: 0.
  fs::remove(out / "friction-0.2" / "checkpoint.bin");
  for (const char* r : {"friction-0.2", "friction-0.5"}) summary(r, {{"status", "completed"}});
  EXPECT_EQ(sh_out(status, &o), 6) << o;
  for (const char* r : {"friction-0.3", "friction-0.4"}) {
    fs::remove(out / r / "exit_code");
    summary(r, {{"status", "converged"}});
  }
  EXPECT_EQ(sh_out(status, &o), 0) << o;
  EXPECT_NE(o.find("  complete     5\n"), std::string::npos) << o;
  // No sweep there: a command-line error.
  EXPECT_EQ(sh(binary_path() + " sweep --status " + (d / "nothing").string()), 2);
  fs::remove_all(d);
}
