// drydem host: the subcommands. Each takes the arguments after its own name.
#pragma once
#include <string>

namespace CLI {
class App;
}

namespace drydem {

// Exit codes of every command (docs/output.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitIo = 1,          // output folder or file could not be written
  kExitConfig = 2,      // bad configuration or command line; nothing was written
  kExitNonFinite = 3,   // the state stopped being finite; last good frame kept
  kExitNotConverged = 4,  // run.stop_speed was set and not reached by run.max_time / max_steps
  kExitInterrupted = 5,   // SIGINT or SIGTERM: a checkpoint was written; drydem run --resume DIR goes on
  kExitSweepFailures = 6, // drydem sweep: some runs failed (listed, and marked in sweep.json)
  kExitSweepUnfinished = 7, // drydem sweep --status: some runs are pending, running or interrupted
};

int run_main(int argc, char** argv);
int sweep_main(int argc, char** argv);
int build_scene_main(int argc, char** argv);
// Shared by run and build-scene: -1 to go on, else the exit code. Adds -V/--version and
// -q/--quiet (cfg.quiet; it also turns cfg.progress off).
struct Config;
int parse_config_command(const char* name, const char* what, int argc, char** argv, Config& cfg,
                         std::string& out_dir, std::string& resolved, std::string* error = nullptr);
int info_main(int argc, char** argv);
// LAMMPS/LIGGGHTS files (host/lammps.cpp): import a data or dump file as a CSV scene,
// export a run's frames as a dump custom file.
int import_main(int argc, char** argv);
int export_main(int argc, char** argv);
// Parses a command with no configuration keys (info, sweep): -1 to go on, else its exit code
// (help or version printed, or the error reported as "NAME: error: ...", with the nearest
// known option for an unknown one). Adds -V/--version, and -q/--quiet to all but info: quiet
// sends stdout (progress and info lines) to /dev/null; warnings and errors stay on stderr.
int parse_plain_command(CLI::App& app, int argc, char** argv, const char* name);
// Number of offload devices the OpenMP runtime sees (kernels/device_memory.cpp).
int offload_device_count();

}  // namespace drydem
