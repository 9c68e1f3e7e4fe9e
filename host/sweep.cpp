// drydem sweep SWEEP.toml [--out DIR] [--jobs N] [--scripts-only]: a grid of runs, one
// folder each with its resolved config.toml, run here a few at a time (complete runs are
// skipped, interrupted ones resumed) or handed to a cluster through DIR/sweep.slurm (a job
// array) and DIR/runs.txt (one shell command per run, for GNU parallel).
//
// SWEEP.toml:
//   base = "configs/paper/filament-250um.toml"   # every run starts from it (relative: to CWD)
//   jobs = 2                                      # runs at a time here (default 1)
//   max_phi_total = 0.6                           # leave out denser compositions and the empty one
//   [grid]                                        # every combination, in this order
//   filament.phi_platelets = [0.1, 0.2]
//   filament.seed = [1, 2, 3]
//   [set]                                         # the same for every run
//   run.max_time = 1e-5
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include "commands.hpp"
#include "config.hpp"
#include "output.hpp"

namespace fs = std::filesystem;

namespace drydem {
namespace {

volatile std::sig_atomic_t g_sweep_signal = 0;
extern "C" void on_sweep_signal(int sig) { g_sweep_signal = sig; }

struct SweepSpec {
  std::string base;
  int jobs = 1;
  double max_phi_total = 0;   // > 0: combinations with phi_platelets + phi_spheres above it are left out
  std::vector<std::pair<std::string, std::vector<std::string>>> grid;   // key, values
  std::vector<std::pair<std::string, std::string>> set;
};

struct RunSpec {
  std::string name, dir;
  std::vector<std::pair<std::string, std::string>> params;   // the grid's values
  std::vector<std::string> args;                             // --key value ...
  std::string status = "pending", message;
  int exit_code = -1;
};

SweepSpec read_sweep(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot read the sweep file '" + path + "'");
  SweepSpec s;
  CLI::ConfigTOML toml;
  std::vector<CLI::ConfigItem> items;
  try {
    items = toml.from_config(in);
  } catch (const std::exception& e) {
    throw ConfigError(path + ": " + e.what());
  }
  for (const auto& it : items) {
    if (it.name == "++" || it.name == "--") continue;
    std::string key;
    for (std::size_t k = 1; k < it.parents.size(); ++k) key += it.parents[k] + ".";
    key += it.name;
    const std::string section = it.parents.empty() ? "" : it.parents[0];
    if (section.empty() && it.name == "base" && it.inputs.size() == 1) s.base = it.inputs[0];
    else if (section.empty() && it.name == "jobs" && it.inputs.size() == 1) {
      try {
        s.jobs = std::stoi(it.inputs[0]);
      } catch (...) {
        s.jobs = 0;
      }
      if (s.jobs < 1) throw ConfigError(path + ": jobs must be an integer >= 1, got " + it.inputs[0]);
    } else if (section.empty() && it.name == "max_phi_total" && it.inputs.size() == 1) {
      try {
        s.max_phi_total = std::stod(it.inputs[0]);
      } catch (...) {
        throw ConfigError(path + ": max_phi_total must be a number, got " + it.inputs[0]);
      }
    } else if (section == "grid") {
      if (it.inputs.empty()) throw ConfigError(path + ": grid key " + key + " has no values");
      s.grid.emplace_back(key, it.inputs);
    } else if (section == "set") {
      if (it.inputs.size() != 1) throw ConfigError(path + ": set key " + key + " takes one value (lists go in [grid])");
      s.set.emplace_back(key, it.inputs[0]);
    } else {
      throw ConfigError(path + ": unknown entry '" + (section.empty() ? "" : section + ".") + key +
                        "' (expected base, jobs, max_phi_total, [grid] and [set])");
    }
  }
  if (s.base.empty()) throw ConfigError(path + ": 'base' (the configuration every run starts from) is missing");
  if (s.grid.empty()) throw ConfigError(path + ": [grid] is empty: nothing to sweep");
  return s;
}

// A folder name from the grid values: "phi_platelets-0.1_seed-2".
std::string run_name(const std::vector<std::pair<std::string, std::string>>& params) {
  std::map<std::string, int> last_count;
  for (const auto& p : params) ++last_count[p.first.substr(p.first.rfind('.') + 1)];
  std::string name;
  for (const auto& p : params) {
    std::string k = p.first.substr(p.first.rfind('.') + 1);
    if (last_count[k] > 1) {
      k = p.first;
      std::replace(k.begin(), k.end(), '.', '-');
    }
    std::string v;
    for (char c : p.second) v += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '+') ? c : '_';
    name += (name.empty() ? "" : "_") + k + "-" + v;
  }
  return name;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Where a run folder stands: complete (skip), interrupted (resume), failed, or new.
std::string folder_state(const std::string& dir, std::string& message) {
  if (fs::exists(dir + "/checkpoint.bin")) return "interrupted";
  std::ifstream in(dir + "/summary.json");
  if (!in) return "new";
  try {
    const auto j = nlohmann::json::parse(in);
    const std::string st = j.value("status", "");
    if (st == "completed" || st == "converged" || st == "not_converged") return "complete";
    if (st == "failed") {
      message = j.value("message", "");
      return "failed";
    }
  } catch (...) {
  }
  return "new";
}

pid_t start_run(const std::string& self, const RunSpec& r, bool resume, int threads) {
  std::vector<std::string> args{self, "run"};
  if (resume) {
    args.push_back("--resume");
    args.push_back(r.dir);
  } else {
    args.push_back(r.dir + "/config.toml");
    args.push_back("--out");
    args.push_back(r.dir);
  }
  args.push_back("--run.progress");
  args.push_back("false");
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // The child: its own output file, its share of the cores.
  const std::string log = r.dir + "/sweep-run.log";
  FILE* f = std::fopen(log.c_str(), "a");
  if (f) {
    dup2(fileno(f), 1);
    dup2(fileno(f), 2);
  }
  if (threads > 0) setenv("OMP_NUM_THREADS", std::to_string(threads).c_str(), 1);
  std::vector<char*> av;
  for (auto& a : args) av.push_back(a.data());
  av.push_back(nullptr);
  execv(self.c_str(), av.data());
  std::fprintf(stderr, "drydem sweep: cannot start %s: %s\n", self.c_str(), std::strerror(errno));
  _exit(127);
}

}  // namespace

int sweep_main(int argc, char** argv) {
  CLI::App app{"drydem sweep: a grid of runs, one folder each; run here or through Slurm", "drydem sweep"};
  std::string sweep_file, out_dir = "drydem-sweep";
  int jobs = 0;
  bool scripts_only = false;
  app.add_option("sweep", sweep_file, "the sweep's TOML file (base, jobs, [grid], [set])")->required();
  app.add_option("--out", out_dir, "the sweep's folder")->capture_default_str();
  app.add_option("--jobs", jobs, "runs at a time here (overrides the file's jobs)")->check(CLI::PositiveNumber);
  app.add_flag("--scripts-only", scripts_only,
               "write the run folders, sweep.slurm and runs.txt, and run nothing (for a cluster)");
  if (const int code = parse_plain_command(app, argc, argv, "drydem sweep"); code >= 0) return code;
  SweepSpec spec;
  try {
    spec = read_sweep(sweep_file);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
    return kExitConfig;
  }
  if (jobs > 0) spec.jobs = jobs;
  // Every combination of the grid, each resolved against the base now: a bad key stops the
  // sweep before anything runs; a bad value marks that run failed and the others go on.
  std::vector<RunSpec> runs;
  std::vector<std::size_t> idx(spec.grid.size(), 0);
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "drydem sweep: error: cannot create '%s': %s\n", out_dir.c_str(), ec.message().c_str());
    return kExitIo;
  }
  const std::string abs_out = fs::absolute(out_dir).lexically_normal().string();
  for (bool more = true; more;) {
    RunSpec r;
    for (std::size_t k = 0; k < spec.grid.size(); ++k) r.params.emplace_back(spec.grid[k].first, spec.grid[k].second[idx[k]]);
    r.name = run_name(r.params);
    r.dir = abs_out + "/" + r.name;
    for (const auto& kv : spec.set) {
      r.args.push_back("--" + kv.first);
      r.args.push_back(kv.second);
    }
    for (const auto& kv : r.params) {
      r.args.push_back("--" + kv.first);
      r.args.push_back(kv.second);
    }
    runs.push_back(r);
    more = false;
    for (std::size_t k = spec.grid.size(); k-- > 0;) {
      if (++idx[k] < spec.grid[k].second.size()) {
        more = true;
        break;
      }
      idx[k] = 0;
    }
  }
  for (auto& r : runs) {
    std::string state_msg;
    const std::string state = folder_state(r.dir, state_msg);
    if (state != "new") {
      r.status = state;
      r.message = state_msg;
      continue;
    }
    std::vector<std::string> a{"drydem run", spec.base};
    a.insert(a.end(), r.args.begin(), r.args.end());
    std::vector<char*> av;
    for (auto& x : a) av.push_back(x.data());
    Config cfg;
    std::string unused, resolved, err;
    int code = parse_config_command("drydem run", "simulate the scene of a TOML config", int(av.size()), av.data(),
                                    cfg, unused, resolved, &err);
    if (code < 0) {
      try {
        validate(cfg);
      } catch (const ConfigError& e) {
        err = e.what();
        code = kExitConfig;
      }
    }
    // max_phi_total bounds a composition grid: denser ones, and the empty one, are left out.
    const double phi = cfg.phi_platelets + cfg.phi_spheres;
    if (code < 0 && spec.max_phi_total > 0 && (phi > spec.max_phi_total + 1e-9 || phi <= 0)) {
      r.status = "excluded";
      continue;
    }
    if (code >= 0) {
      // An unknown key is the sweep's fault, not one run's: stop before anything runs.
      if (err.find("unknown") != std::string::npos) {
        std::fprintf(stderr, "drydem sweep: error: %s\n", err.c_str());
        return kExitConfig;
      }
      r.status = "failed";
      r.message = "drydem run: error: " + (err.empty() ? std::string("the configuration was refused") : err);
      r.exit_code = code;
    }
    fs::create_directories(r.dir, ec);
    if (ec) {
      std::fprintf(stderr, "drydem sweep: error: cannot create '%s': %s\n", r.dir.c_str(), ec.message().c_str());
      return kExitIo;
    }
    if (code < 0) write_atomic(r.dir + "/config.toml", resolved);
    else {
      nlohmann::json j{{"status", "failed"}, {"message", r.message}, {"exit_code", code}};
      write_atomic(r.dir + "/summary.json", j.dump(2) + "\n");
    }
  }
  runs.erase(std::remove_if(runs.begin(), runs.end(), [](const RunSpec& r) { return r.status == "excluded"; }),
             runs.end());
  if (runs.empty()) {
    std::fprintf(stderr, "drydem sweep: error: max_phi_total leaves no run\n");
    return kExitConfig;
  }
  // The cluster's way in: one shell line per run (start, resume, or nothing when complete).
  const std::string self = fs::canonical("/proc/self/exe").string();
  {
    std::ostringstream list;
    for (const auto& r : runs) {
      const std::string d = shell_quote(r.dir);
      list << "if [ -f " << d << "/checkpoint.bin ]; then exec " << shell_quote(self) << " run --resume " << d
           << " --run.progress false; elif ! grep -qE '\"status\": \"(completed|converged|not_converged|failed)\"' "
           << d << "/summary.json 2> /dev/null; then exec " << shell_quote(self) << " run " << d << "/config.toml --out "
           << d << " --run.progress false; fi\n";
    }
    std::ostringstream sl;
    sl << "#!/bin/bash\n"
       << "# drydem sweep: " << runs.size() << " runs as a Slurm job array; sbatch " << abs_out << "/sweep.slurm\n"
       << "# Each task runs one line of runs.txt (it resumes from a checkpoint, skips a complete run).\n"
       << "#SBATCH --job-name=drydem-sweep\n"
       << "#SBATCH --array=0-" << runs.size() - 1 << "\n"
       << "#SBATCH --output=" << abs_out << "/slurm-%A_%a.out\n"
       << "#SBATCH --signal=B:TERM@120\n"   // to drydem itself (exec): it writes a checkpoint
       << "set -u\n"
       << "line=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" " << shell_quote(abs_out + "/runs.txt") << ")\n"
       << "exec bash -c \"$line\"\n";
    try {
      write_atomic(abs_out + "/runs.txt", list.str());
      write_atomic(abs_out + "/sweep.slurm", sl.str());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
      return kExitIo;
    }
  }
  auto write_index = [&] {
    nlohmann::json j;
    j["sweep_file"] = sweep_file;
    j["base"] = spec.base;
    for (const auto& r : runs) {
      nlohmann::json p;
      for (const auto& kv : r.params) p[kv.first] = kv.second;
      nlohmann::json e{{"name", r.name}, {"folder", r.dir}, {"params", p}, {"status", r.status}};
      if (!r.message.empty()) e["message"] = r.message;
      if (r.exit_code >= 0) e["exit_code"] = r.exit_code;
      j["runs"].push_back(e);
    }
    write_atomic(abs_out + "/sweep.json", j.dump(2) + "\n");
  };
  if (scripts_only) {
    write_index();
    std::printf("drydem sweep: %zu run folders in %s; sbatch %s/sweep.slurm, or: parallel < %s/runs.txt\n",
                runs.size(), abs_out.c_str(), abs_out.c_str(), abs_out.c_str());
    return kExitOk;
  }
  // Here: at most `jobs` runs at a time, each with its share of the cores.
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  const int threads = std::max(1, cores / spec.jobs);
  g_sweep_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = on_sweep_signal;   // no SA_RESTART: waitpid returns on a signal
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  bool forwarded = false;
  std::map<pid_t, std::size_t> active;
  std::size_t next = 0, done_now = 0;
  auto todo = [&](const RunSpec& r) { return r.status == "new" || r.status == "pending" || r.status == "interrupted"; };
  for (;;) {
    while (!g_sweep_signal && int(active.size()) < spec.jobs && next < runs.size()) {
      RunSpec& r = runs[next++];
      if (!todo(r)) continue;
      const bool resume = r.status == "interrupted";
      std::printf("drydem sweep: %s %s\n", resume ? "resuming" : "starting", r.name.c_str());
      std::fflush(stdout);
      const pid_t pid = start_run(self, r, resume, threads);
      if (pid < 0) {
        r.status = "failed";
        r.message = std::string("fork failed: ") + std::strerror(errno);
        continue;
      }
      r.status = "running";
      active[pid] = &r - runs.data();
    }
    if (active.empty()) break;
    if (g_sweep_signal && !forwarded) {
      for (const auto& a : active) kill(a.first, SIGTERM);   // each writes its checkpoint and stops
      forwarded = true;
    }
    int st = 0;
    const pid_t pid = waitpid(-1, &st, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    auto it = active.find(pid);
    if (it == active.end()) continue;
    RunSpec& r = runs[it->second];
    active.erase(it);
    r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    std::string msg;
    const std::string state = folder_state(r.dir, msg);
    if (r.exit_code == kExitInterrupted || state == "interrupted") r.status = "interrupted";
    else if (state == "complete") r.status = "complete";
    else {
      r.status = "failed";
      r.message = !msg.empty() ? msg : "exit code " + std::to_string(r.exit_code) + "; see " + r.dir + "/sweep-run.log";
    }
    ++done_now;
    std::printf("drydem sweep: %s %s (exit %d)\n", r.status.c_str(), r.name.c_str(), r.exit_code);
    std::fflush(stdout);
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  try {
    write_index();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
    return kExitIo;
  }
  std::size_t complete = 0, failed = 0, interrupted = 0;
  for (const auto& r : runs) {
    complete += r.status == "complete";
    failed += r.status == "failed";
    interrupted += r.status == "interrupted" || r.status == "pending" || r.status == "new";
  }
  std::printf("drydem sweep: %zu runs: %zu complete, %zu failed, %zu to go (%zu ran now); %s/sweep.json\n",
              runs.size(), complete, failed, interrupted, done_now, abs_out.c_str());
  for (const auto& r : runs)
    if (r.status == "failed") std::printf("  failed: %s: %s\n", r.dir.c_str(), r.message.c_str());
  if (g_sweep_signal) return kExitInterrupted;
  return failed > 0 ? kExitSweepFailures : kExitOk;
}

}  // namespace drydem
