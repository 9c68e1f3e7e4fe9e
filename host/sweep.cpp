// drydem sweep SWEEP.toml [--out DIR] [--jobs N] [--scripts-only]: a grid of runs, one
// folder each with its resolved config.toml, run here a few at a time (complete runs are
// skipped, interrupted ones resumed) or handed to a cluster through DIR/sweep.slurm (a job
// array) and DIR/runs.txt (one shell command per run, for GNU parallel).
// drydem sweep --status DIR: what the run folders say, written into DIR/sweep.json.
//
// SWEEP.toml:
//   base = "configs/paper/filament-250um.toml"   # every run starts from it (relative: to CWD)
//   jobs = 2                                      # runs at a time here (default 1)
//   cpus_per_task = 2                             # threads of one run in sweep.slurm and runs.txt (default 1)
//   max_phi_total = 0.6                           # leave out denser compositions and the empty one
//   [grid]                                        # every combination, in this order
//   filament.phi_platelets = [0.1, 0.2]
//   filament.seed = [1, 2, 3]
//   [set]                                         # the same for every run
//   run.max_time = 1e-5
//
// A run folder's state is read from its files, in this order (folder_state): `.lock` held
// (drydem run flocks it while it runs, host/folder_lock.hpp) -> running; summary.json completed/converged/not_converged -> complete, failed ->
// failed; checkpoint.bin -> interrupted; an `exit_code` file (written by this sweep and by
// sweep.slurm) other than 0 or 5 -> failed; else pending.
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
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
#include "config_cli.hpp"
#include "output.hpp"
#include <toml++/toml.h>

namespace fs = std::filesystem;

namespace drydem {
namespace {

volatile std::sig_atomic_t g_sweep_signal = 0;
extern "C" void on_sweep_signal(int sig) { g_sweep_signal = sig; }

// Where a run stands. The names are those of sweep.json and of `--status`.
enum class RunStatus { Pending, Running, Interrupted, Complete, Failed, Excluded };

// The order of `--status`'s summary lines.
constexpr RunStatus kReported[] = {RunStatus::Complete, RunStatus::Interrupted, RunStatus::Running,
                                   RunStatus::Pending, RunStatus::Failed};

const char* status_name(RunStatus s) {
  switch (s) {
    case RunStatus::Pending: return "pending";
    case RunStatus::Running: return "running";
    case RunStatus::Interrupted: return "interrupted";
    case RunStatus::Complete: return "complete";
    case RunStatus::Failed: return "failed";
    case RunStatus::Excluded: return "excluded";
  }
  return "pending";
}

// The files a run folder holds besides drydem run's own output.
constexpr const char* kLockFile = ".lock";          // drydem run's flock while it runs (host/folder_lock.hpp)
constexpr const char* kExitCodeFile = "exit_code";  // drydem run's exit code, when the sweep or sweep.slurm ran it

struct SweepSpec {
  std::string base;
  int jobs = 1;
  int cpus_per_task = 1;      // threads of one run in sweep.slurm (--cpus-per-task) and runs.txt
  double max_phi_total = 0;   // > 0: combinations with phi_platelets + phi_spheres above it are left out
  std::vector<std::pair<std::string, std::vector<std::string>>> grid;   // key, values
  std::vector<std::pair<std::string, std::string>> set;
};

struct RunSpec {
  std::string name, dir;
  std::vector<std::pair<std::string, std::string>> params;   // the grid's values
  std::vector<std::string> args;                             // --key value ...
  RunStatus status = RunStatus::Pending;
  std::string message;
  int exit_code = -1;
};

// A sweep value as the command-line text of --key VALUE: strings as they are, numbers as
// the shortest text that reads back the same, booleans as true/false.
std::string sweep_text(const std::string& path, const toml::node& n, const std::string& key) {
  if (const auto* v = n.as_string()) return v->get();
  if (const auto* v = n.as_integer()) return std::to_string(v->get());
  if (const auto* v = n.as_floating_point()) return number_text(v->get());
  if (const auto* v = n.as_boolean()) return v->get() ? "true" : "false";
  throw ConfigError(path + ": line " + std::to_string(n.source().begin.line) + ", column " +
                    std::to_string(n.source().begin.column) + ": " + key +
                    ": expected a string, a number or a boolean");
}

// Every key under a table as section.key (dotted keys and subtables flattened).
void flatten(const toml::table& t, const std::string& prefix,
             std::vector<std::pair<std::string, const toml::node*>>& out) {
  for (auto&& [k, v] : t) {
    const std::string key = prefix + std::string(k.str());
    if (const auto* sub = v.as_table()) flatten(*sub, key + ".", out);
    else out.emplace_back(key, &v);
  }
}

SweepSpec read_sweep(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot read the sweep file '" + path + "'");
  SweepSpec s;
  // TOML 1.0, strictly (toml++), as the run's configuration.
  toml::table doc;
  try {
    doc = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw ConfigError(path + ": line " + std::to_string(e.source().begin.line) + ", column " +
                      std::to_string(e.source().begin.column) + ": " + std::string(e.description()) +
                      " (not valid TOML)");
  }
  auto where = [&](const toml::node& n) {
    return path + ": line " + std::to_string(n.source().begin.line) + ", column " + std::to_string(n.source().begin.column);
  };
  auto integer = [&](const toml::node& n, const char* key) {
    const auto* v = n.as_integer();
    if (!v || v->get() < 1 || v->get() > 1000000)
      throw ConfigError(where(n) + ": " + key + " must be a positive integer (1, 2, ...)");
    return static_cast<int>(v->get());
  };
  for (auto&& [k, node] : doc) {
    const std::string name(k.str());
    if (name == "base") {
      const auto* v = node.as_string();
      if (!v) throw ConfigError(where(node) + ": base must be a string (the configuration file's path)");
      s.base = v->get();
    } else if (name == "jobs") {
      s.jobs = integer(node, "jobs");
    } else if (name == "cpus_per_task") {
      s.cpus_per_task = integer(node, "cpus_per_task");
    } else if (name == "max_phi_total") {
      if (!node.is_number()) throw ConfigError(where(node) + ": max_phi_total must be a number");
      s.max_phi_total = node.value<double>().value_or(0);
    } else if ((name == "grid" || name == "set") && node.is_table()) {
      std::vector<std::pair<std::string, const toml::node*>> keys;
      flatten(*node.as_table(), "", keys);
      // In the order of the file (toml++ tables iterate by name): the grid's order is its nesting.
      std::sort(keys.begin(), keys.end(), [](const auto& a, const auto& b) {
        const auto &pa = a.second->source().begin, &pb = b.second->source().begin;
        return pa.line != pb.line ? pa.line < pb.line : pa.column < pb.column;
      });
      for (const auto& [key, v] : keys) {
        if (name == "grid") {
          const auto* arr = v->as_array();
          if (!arr) throw ConfigError(where(*v) + ": grid key " + key + " takes a list of values: [a, b, ...]");
          if (arr->empty()) throw ConfigError(where(*v) + ": grid key " + key + " has no values");
          std::vector<std::string> values;
          for (const auto& e : *arr) {
            const std::string t = sweep_text(path, e, key);
            if (std::find(values.begin(), values.end(), t) != values.end())
              throw ConfigError(where(e) + ": grid key " + key + " lists " + t + " twice (two runs would share a folder)");
            values.push_back(t);
          }
          s.grid.emplace_back(key, values);
        } else {
          if (v->is_array()) throw ConfigError(where(*v) + ": set key " + key + " takes one value (lists go in [grid])");
          s.set.emplace_back(key, sweep_text(path, *v, key));
        }
      }
    } else {
      throw ConfigError(where(node) + ": unknown entry '" + name +
                        "' (expected base, jobs, cpus_per_task, max_phi_total, [grid] and [set])");
    }
  }

  if (s.base.empty()) throw ConfigError(path + ": 'base' (the configuration every run starts from) is missing");
  if (std::error_code ec; !std::filesystem::is_regular_file(s.base, ec))
    throw ConfigError(path + ": base = '" + s.base + "' is not a file (relative paths are from the current folder)");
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

// Whether a drydem run holds the folder's lock (started here, by a Slurm task on this node, or
// from runs.txt). A shared lock, taken and let go at once, is enough to test its exclusive
// one, and works on a read-only descriptor (NFS emulates flock with fcntl locks).
bool lock_held(const std::string& dir) {
  const int fd = open((dir + "/" + kLockFile).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  close(fd);
  return held;
}

// -1 when the file is missing or unreadable.
int read_exit_code(const std::string& dir) {
  std::ifstream in(dir + "/" + kExitCodeFile);
  int code = -1;
  if (!(in >> code)) return -1;
  return code;
}

struct FolderState {
  RunStatus status = RunStatus::Pending;
  std::string message;
  int exit_code = -1;
  double sim_time = -1;   // summary.json's sim_time_s, when there is one
};

// Where a run folder stands, from its files (the order is in the comment at the top).
FolderState folder_state(const std::string& dir) {
  FolderState f;
  if (lock_held(dir)) {
    f.status = RunStatus::Running;
    return f;
  }
  const int file_code = read_exit_code(dir);
  nlohmann::json s;
  if (std::ifstream in(dir + "/summary.json"); in) {
    try {
      s = nlohmann::json::parse(in);
    } catch (...) {
      s = nlohmann::json();
    }
  }
  const std::string st = s.is_object() ? s.value("status", "") : "";
  if (s.is_object() && s.contains("sim_time_s") && s["sim_time_s"].is_number()) f.sim_time = s["sim_time_s"].get<double>();
  if (st == "completed" || st == "converged" || st == "not_converged") {
    f.status = RunStatus::Complete;
    return f;
  }
  if (st == "failed") {
    f.status = RunStatus::Failed;
    f.message = s.value("message", "");
    f.exit_code = s.contains("exit_code") && s["exit_code"].is_number_integer() ? s["exit_code"].get<int>() : file_code;
    return f;
  }
  if (fs::exists(dir + "/checkpoint.bin")) {
    if (file_code == kExitConfig) {
      // The last resume was refused (another drydem version's checkpoint, a changed key):
      // trying again refuses again. The checkpoint stays; the user decides.
      f.status = RunStatus::Failed;
      f.exit_code = file_code;
      f.message = "its checkpoint cannot be resumed (drydem run --resume exited 2; the reason is in " + dir +
                  "/sweep-run.log): remove " + dir + "/checkpoint.bin to start the run again";
      return f;
    }
    f.status = RunStatus::Interrupted;   // exit 5, or killed (137) after a periodic checkpoint
    return f;
  }
  f.sim_time = -1;
  if (file_code > 0 && file_code != kExitInterrupted) {
    f.status = RunStatus::Failed;
    f.exit_code = file_code;
    f.message = "drydem run exited with " + std::to_string(file_code) +
                " and left no summary.json; see its run.log, sweep-run.log or the Slurm task's output";
    return f;
  }
  if (fs::exists(dir + "/run.log"))
    f.message = "started before and stopped without summary.json or checkpoint.bin (killed?): it starts again";
  return f;
}

// A run here, in its own process: its output file, its share of the cores. -1 with errno when
// it cannot start.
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
  std::error_code ec;
  fs::remove(r.dir + "/" + kExitCodeFile, ec);
  const pid_t pid = fork();
  if (pid != 0) return pid;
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

// DIR/runs.txt: one line per run for GNU parallel (or any shell). Each line skips a complete or
// failed run (folder_state's order) and one that a drydem runs (its lock is held), resumes
// from a checkpoint, or starts with --run.threads N; exec, so that a signal reaches drydem.
std::string runs_txt(const std::vector<RunSpec>& runs, const std::string& self, int threads) {
  const std::string exe = shell_quote(self), n = std::to_string(threads);
  std::ostringstream list;
  for (const auto& r : runs) {
    list << "export OMP_NUM_THREADS=" << n << "; d=" << shell_quote(r.dir)
         << "; if grep -qsE '\"status\": \"(completed|converged|not_converged|failed)\"' \"$d/summary.json\"; then :; "
         << "elif [ ! -f \"$d/checkpoint.bin\" ] && grep -qsvxE '0|5' \"$d/" << kExitCodeFile << "\"; then :; "
         << "elif flock -n -s -E 75 \"$d/" << kLockFile << "\" true 2> /dev/null; [ $? -eq 75 ]; then "
         << "echo \"drydem: $d is running elsewhere: skipped\" >&2; "
         << "elif [ -f \"$d/checkpoint.bin\" ]; then exec " << exe << " run --resume \"$d\" --run.progress false; "
         << "else exec " << exe << " run \"$d/config.toml\" --out \"$d\" --run.progress false --run.threads " << n
         << "; fi\n";
  }
  return list.str();
}

// DIR/sweep.slurm: a job array, one task per run (docs/sweep.md says what it does and why).
std::string sweep_slurm(const std::vector<RunSpec>& runs, const std::string& self, const std::string& out,
                        int cpus) {
  std::ostringstream sl;
  const std::string last = std::to_string(runs.size() - 1);
  sl << "#!/bin/bash\n"
     << "# drydem sweep: " << runs.size() << " runs as a Slurm job array: sbatch " << shell_quote(out + "/sweep.slurm")
     << "\n"
     << "# Each task takes one run folder. It skips a complete or failed run, and one that another drydem\n"
     << "# runs (drydem holds DIR/.lock); it resumes a run from its checkpoint.bin, and starts any other\n"
     << "# with --run.threads $SLURM_CPUS_PER_TASK. The task exits with drydem's code (0 when it skips).\n"
     << "# Slurm sends USR1 to this script 120 s before the time limit: the script passes SIGTERM to\n"
     << "# drydem, which writes checkpoint.bin and exits with 5, and the task requeues itself\n"
     << "# (scontrol requeue) to resume. After scancel (TERM) the run checkpoints too but is not\n"
     << "# requeued: sbatch this file again to go on. DRYDEM_EXE in the environment runs another binary.\n"
     << "#SBATCH --job-name=drydem-sweep\n"
     << "#SBATCH --array=0-" << last << "\n"
     << "#SBATCH --cpus-per-task=" << cpus << "\n"
     << "#SBATCH --output=" << out << "/slurm-%A_%a.out\n"
     << "#SBATCH --open-mode=append\n"
     << "#SBATCH --requeue\n"
     << "#SBATCH --signal=B:USR1@120\n"
     << "set -u\n"
     << "drydem=${DRYDEM_EXE:-" << shell_quote(self) << "}\n"
     << "runs=(\n";
  for (const auto& r : runs) sl << "  " << shell_quote(r.dir) << "\n";
  sl << ")\n"
     << "task=${SLURM_ARRAY_TASK_ID:?is not set: sbatch this file, or set it to a run index 0-" << last << "}\n"
     << "dir=${runs[$task]:-}\n"
     << "say() { echo \"drydem task $task: $*\"; }\n"
     << "if [ -z \"$dir\" ]; then say \"no such run (0-" << last << ")\" >&2; exit 2; fi\n"
     << "threads=${SLURM_CPUS_PER_TASK:-" << cpus << "}\n"
     << "export OMP_NUM_THREADS=$threads\n"
     << R"SH(if grep -qsE '"status": "(completed|converged|not_converged)"' "$dir/summary.json"; then
  say "complete, skipped: $dir"
  exit 0
fi
if grep -qsE '"status": "failed"' "$dir/summary.json" ||
   { [ ! -f "$dir/checkpoint.bin" ] && grep -qsvxE '0|5' "$dir/exit_code"; }; then
  say "failed before, not run again (delete the folder to retry): $dir"
  exit 0
fi
# A refused resume (exit 2 with a checkpoint) is refused again: drydem sweep --status calls it failed.
if [ -f "$dir/checkpoint.bin" ] && grep -qsx 2 "$dir/exit_code"; then
  say "its checkpoint cannot be resumed (see $dir/sweep-run.log), not run again: remove $dir/checkpoint.bin to start it again"
  exit 0
fi
# drydem run holds an flock on DIR/.lock while it runs.
running() {
  flock -n -s -E 75 "$dir/.lock" true 2> /dev/null
  [ $? -eq 75 ]
}
if running; then
  say "running in another task, skipped: $dir"
  exit 0
fi
rm -f "$dir/exit_code"
if [ -f "$dir/checkpoint.bin" ]; then
  say "resuming $dir (start $((${SLURM_RESTART_COUNT:-0} + 1)) of this task)"
  set -- run --resume "$dir" --run.progress false
else
  say "starting $dir with --run.threads $threads"
  set -- run "$dir/config.toml" --out "$dir" --run.progress false --run.threads "$threads"
fi
# drydem runs in the background so that this shell can take Slurm's signals and pass them on.
stop=
pid=
on_signal() {
  stop=$1
  if [ -n "$pid" ]; then kill -TERM "$pid" 2> /dev/null; fi
}
trap 'on_signal requeue' USR1
trap 'on_signal cancel' TERM INT
"$drydem" "$@" &
pid=$!
if [ -n "$stop" ]; then kill -TERM "$pid" 2> /dev/null; fi
while :; do
  wait "$pid"
  code=$?
  # Above 128 with drydem still there: a signal interrupted the wait, drydem is checkpointing.
  if [ "$code" -le 128 ] || ! kill -0 "$pid" 2> /dev/null; then break; fi
done
if [ "$code" -eq 1 ] && running; then
  say "another task started it first (drydem refused with 1), skipped: $dir"
  exit 0
fi
if [ -n "$stop" ] && [ "$code" -eq 143 ]; then
  say "drydem was still starting when TERM came: it starts again (nothing failed)"
  code=5
fi
echo "$code" > "$dir/exit_code"
say "drydem exited with $code"
if [ "$code" -eq 5 ]; then
  if [ "$stop" = cancel ]; then
    say "interrupted by TERM, not requeued: sbatch again to resume from the checkpoint"
  elif [ -n "${SLURM_ARRAY_JOB_ID:-}" ]; then
    say "interrupted with a checkpoint: scontrol requeue ${SLURM_ARRAY_JOB_ID}_$task"
    scontrol requeue "${SLURM_ARRAY_JOB_ID}_$task"
  fi
fi
exit "$code"
)SH";
  return sl.str();
}

void write_index(const std::string& path, const nlohmann::json& head, const std::vector<RunSpec>& runs) {
  nlohmann::json j = head;
  j["runs"] = nlohmann::json::array();
  for (const auto& r : runs) {
    nlohmann::json p;
    for (const auto& kv : r.params) p[kv.first] = kv.second;
    nlohmann::json e{{"name", r.name}, {"folder", r.dir}, {"params", p}, {"status", status_name(r.status)}};
    if (!r.message.empty()) e["message"] = r.message;
    if (r.exit_code >= 0) e["exit_code"] = r.exit_code;
    j["runs"].push_back(e);
  }
  write_atomic(path, j.dump(2) + "\n");
}

// drydem sweep --status DIR: every run of DIR/sweep.json as its folder says, written back.
int sweep_status(const std::string& dir) {
  const std::string index = dir + "/sweep.json";
  nlohmann::json j;
  {
    std::ifstream in(index);
    if (!in) {
      std::fprintf(stderr, "drydem sweep: error: --status %s: no sweep.json there (drydem sweep writes it, "
                           "--scripts-only too)\n", dir.c_str());
      return kExitConfig;
    }
    try {
      j = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drydem sweep: error: %s: %s\n", index.c_str(), e.what());
      return kExitConfig;
    }
  }
  if (!j.is_object() || !j.contains("runs") || !j["runs"].is_array()) {
    std::fprintf(stderr, "drydem sweep: error: %s has no list of runs\n", index.c_str());
    return kExitConfig;
  }
  std::map<RunStatus, int> count;
  std::vector<std::pair<FolderState, std::string>> rows;
  std::size_t width = 3;
  for (auto& e : j["runs"]) {
    const std::string folder = e.value("folder", "");
    const FolderState f = folder_state(folder);
    ++count[f.status];
    e["status"] = status_name(f.status);
    e.erase("message");
    e.erase("exit_code");
    e.erase("sim_time_s");
    if (!f.message.empty()) e["message"] = f.message;
    if (f.exit_code >= 0) e["exit_code"] = f.exit_code;
    if (f.sim_time >= 0) e["sim_time_s"] = f.sim_time;
    const std::string name = e.value("name", fs::path(folder).filename().string());
    width = std::max(width, name.size());
    rows.emplace_back(f, name);
  }
  try {
    write_atomic(index, j.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
    return kExitIo;
  }
  std::printf("drydem sweep: %zu run%s in %s\n", rows.size(), rows.size() == 1 ? "" : "s", dir.c_str());
  for (const RunStatus s : kReported) std::printf("  %-12s %d\n", status_name(s), count[s]);
  std::printf("\n%-12s %-*s  %-11s MESSAGE\n", "STATUS", int(width), "RUN", "SIM_TIME_S");
  for (const auto& [f, name] : rows) {
    char t[32] = "-";
    if (f.sim_time >= 0) std::snprintf(t, sizeof t, "%.4g", f.sim_time);
    std::string line = std::string(status_name(f.status)) + std::string(13 - std::strlen(status_name(f.status)), ' ') +
                       name + std::string(width - name.size() + 2, ' ') + t + std::string(12 - std::strlen(t), ' ') +
                       f.message;
    while (!line.empty() && line.back() == ' ') line.pop_back();
    std::printf("%s\n", line.c_str());
  }
  std::fflush(stdout);
  if (count[RunStatus::Pending] + count[RunStatus::Running] + count[RunStatus::Interrupted] > 0)
    return kExitSweepUnfinished;
  return count[RunStatus::Failed] > 0 ? kExitSweepFailures : kExitOk;
}

}  // namespace

// Every combination of the grid, in order (the last key fastest), each with its folder and
// its drydem run arguments.
std::vector<RunSpec> expand_grid(const SweepSpec& spec, const std::string& abs_out) {
  std::vector<RunSpec> runs;
  std::vector<std::size_t> idx(spec.grid.size(), 0);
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
  return runs;
}

// Each run resolved against the base now: a bad key stops the sweep before anything runs (exit
// 2); a bad value marks that run failed and the others go on; max_phi_total leaves runs out.
// Writes config.toml (or the failure's summary.json) of every pending run. -1 to go on, else the
// exit code.
int prepare_runs(const SweepSpec& spec, std::vector<RunSpec>& runs) {
  std::error_code ec;
  for (auto& r : runs) {
    const FolderState state = folder_state(r.dir);
    r.status = state.status;
    r.message = state.message;
    r.exit_code = state.exit_code;
    if (state.status != RunStatus::Pending) continue;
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
    const double phi = cfg.filament.phi_platelets + cfg.filament.phi_spheres;
    if (code < 0 && spec.max_phi_total > 0 && (phi > spec.max_phi_total + 1e-9 || phi <= 0)) {
      r.status = RunStatus::Excluded;
      continue;
    }
    if (code >= 0) {
      // An unknown key is the sweep's fault, not one run's: stop before anything runs.
      if (err.find("unknown") != std::string::npos) {
        std::fprintf(stderr, "drydem sweep: error: %s\n", err.c_str());
        return kExitConfig;
      }
      r.status = RunStatus::Failed;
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
  runs.erase(std::remove_if(runs.begin(), runs.end(), [](const RunSpec& r) { return r.status == RunStatus::Excluded; }),
             runs.end());
  if (runs.empty()) {
    std::fprintf(stderr, "drydem sweep: error: max_phi_total leaves no run\n");
    return kExitConfig;
  }
  return -1;
}

// Here: at most `jobs` runs at a time, each with its share of the cores; SIGINT/SIGTERM are
// passed on (each run checkpoints and stops). Returns how many runs ended now.
std::size_t run_here(const SweepSpec& spec, std::vector<RunSpec>& runs, const std::string& self) {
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
  auto todo = [](const RunSpec& r) { return r.status == RunStatus::Pending || r.status == RunStatus::Interrupted; };
  for (;;) {
    while (!g_sweep_signal && int(active.size()) < spec.jobs && next < runs.size()) {
      RunSpec& r = runs[next++];
      if (!todo(r)) continue;
      const bool resume = r.status == RunStatus::Interrupted;
      const pid_t pid = start_run(self, r, resume, threads);
      if (pid < 0) {
        r.status = RunStatus::Failed;
        r.message = std::string("fork failed: ") + std::strerror(errno);
        continue;
      }
      std::printf("drydem sweep: %s %s\n", resume ? "resuming" : "starting", r.name.c_str());
      std::fflush(stdout);
      r.status = RunStatus::Running;
      r.message.clear();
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
    if (r.exit_code == kExitIo && lock_held(r.dir)) {   // another drydem started it first: it refused (1)
      r.status = RunStatus::Running;
      r.exit_code = -1;
      std::printf("drydem sweep: %s is running in another process: left to it\n", r.name.c_str());
      std::fflush(stdout);
      continue;
    }
    // Killed by the TERM passed on before it could catch it (still starting): nothing failed.
    if (forwarded && WIFSIGNALED(st) && WTERMSIG(st) == SIGTERM) r.exit_code = kExitInterrupted;
    try {
      write_atomic(r.dir + "/" + kExitCodeFile, std::to_string(r.exit_code) + "\n");
    } catch (const std::exception&) {
    }
    const FolderState state = folder_state(r.dir);
    if (r.exit_code == kExitInterrupted || state.status == RunStatus::Interrupted) r.status = RunStatus::Interrupted;
    else if (state.status == RunStatus::Complete) r.status = RunStatus::Complete;
    else {
      r.status = RunStatus::Failed;
      r.message = state.status == RunStatus::Failed && !state.message.empty()
                      ? state.message
                      : "exit code " + std::to_string(r.exit_code) + "; see " + r.dir + "/sweep-run.log";
    }
    ++done_now;
    std::printf("drydem sweep: %s %s (exit %d)\n", status_name(r.status), r.name.c_str(), r.exit_code);
    std::fflush(stdout);
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  return done_now;
}

// The last line and the failed runs; the exit code of the whole sweep.
int report_sweep(const std::vector<RunSpec>& runs, std::size_t done_now, const std::string& index) {
  std::size_t complete = 0, failed = 0, to_go = 0;
  for (const auto& r : runs) {
    complete += r.status == RunStatus::Complete;
    failed += r.status == RunStatus::Failed;
    to_go += r.status == RunStatus::Interrupted || r.status == RunStatus::Pending || r.status == RunStatus::Running;
  }
  std::printf("drydem sweep: %zu runs: %zu complete, %zu failed, %zu to go (%zu ran now); %s\n", runs.size(), complete,
              failed, to_go, done_now, index.c_str());
  for (const auto& r : runs)
    if (r.status == RunStatus::Failed) std::printf("  failed: %s: %s\n", r.dir.c_str(), r.message.c_str());
  if (g_sweep_signal) return kExitInterrupted;
  return failed > 0 ? kExitSweepFailures : kExitOk;
}

int sweep_main(int argc, char** argv) {
  CLI::App app{"drydem sweep: a grid of runs, one folder each; run here or through Slurm", "drydem sweep"};
  std::string sweep_file, out_dir = "drydem-sweep", status_dir;
  int jobs = 0;
  bool scripts_only = false;
  app.add_option("sweep", sweep_file, "the sweep's TOML file (base, jobs, cpus_per_task, max_phi_total, [grid], [set])");
  app.add_option("--out", out_dir, "the sweep's folder")->capture_default_str();
  app.add_option("--jobs", jobs, "runs at a time here (overrides the file's jobs)")->check(CLI::PositiveNumber);
  app.add_flag("--scripts-only", scripts_only,
               "write the run folders, sweep.slurm and runs.txt, and run nothing (for a cluster)");
  app.add_option("--status", status_dir,
                 "read the run folders of the sweep in DIR, update DIR/sweep.json and print a table; exit 0 when "
                 "every run is complete, 7 while some are pending, running or interrupted, else 6 (some failed)")
      ->type_name("DIR");
  if (const int code = parse_plain_command(app, argc, argv, "drydem sweep"); code >= 0) return code;
  if (!status_dir.empty()) {
    if (!sweep_file.empty() || scripts_only || jobs > 0) {
      std::fprintf(stderr, "drydem sweep: error: --status DIR takes nothing else (the sweep's folder is DIR)\n");
      return kExitConfig;
    }
    return sweep_status(status_dir);
  }
  if (sweep_file.empty()) {
    std::fprintf(stderr, "drydem sweep: error: the sweep file is missing: drydem sweep SWEEP.toml, or "
                         "drydem sweep --status DIR\n");
    return kExitConfig;
  }
  SweepSpec spec;
  try {
    spec = read_sweep(sweep_file);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
    return kExitConfig;
  }
  if (jobs > 0) spec.jobs = jobs;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "drydem sweep: error: cannot create '%s': %s\n", out_dir.c_str(), ec.message().c_str());
    return kExitIo;
  }
  const std::string abs_out = fs::absolute(out_dir).lexically_normal().string();
  std::vector<RunSpec> runs = expand_grid(spec, abs_out);
  if (const int code = prepare_runs(spec, runs); code >= 0) return code;
  // The cluster's way in: one shell line per run, and a job array of the same.
  const std::string self = fs::canonical("/proc/self/exe").string();
  try {
    write_atomic(abs_out + "/runs.txt", runs_txt(runs, self, spec.cpus_per_task));
    write_atomic(abs_out + "/sweep.slurm", sweep_slurm(runs, self, abs_out, spec.cpus_per_task));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
    return kExitIo;
  }
  const nlohmann::json head{{"sweep_file", sweep_file}, {"base", spec.base}, {"cpus_per_task", spec.cpus_per_task}};
  const std::string index = abs_out + "/sweep.json";
  auto write_sweep_json = [&] {
    try {
      write_index(index, head, runs);
      return true;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drydem sweep: error: %s\n", e.what());
      return false;
    }
  };
  // sweep.json is there from the start, so that --status can read the folders while the sweep goes.
  if (!write_sweep_json()) return kExitIo;
  if (scripts_only) {
    std::printf("drydem sweep: %zu run folders in %s; sbatch %s/sweep.slurm, or: parallel -j %d < %s/runs.txt "
                "(%d thread%s a run)\n",
                runs.size(), abs_out.c_str(), abs_out.c_str(),
                std::max(1, int(std::max(1u, std::thread::hardware_concurrency())) / spec.cpus_per_task),
                abs_out.c_str(), spec.cpus_per_task, spec.cpus_per_task == 1 ? "" : "s");
    return kExitOk;
  }
  const std::size_t done_now = run_here(spec, runs, self);
  if (!write_sweep_json()) return kExitIo;
  return report_sweep(runs, done_now, index);
}

}  // namespace drydem
