// drydem: DEM of drying robocasted ceramic filaments.
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>
#include "commands.hpp"
#include "suggest.hpp"

namespace {
void usage(std::FILE* f) {
  std::fprintf(f,
               "drydem %s: discrete element simulation of drying ceramic filaments\n\n"
               "usage:\n"
               "  drydem run CONFIG.toml [--out DIR] [--section.key VALUE ...]\n"
               "  drydem run CONFIG.toml --out DIR --overwrite   (over an interrupted run there)\n"
               "  drydem run --resume DIR [--run.max_time T]\n"
               "  drydem sweep SWEEP.toml [--out DIR] [--jobs N] [--scripts-only]\n"
               "  drydem sweep --status DIR\n"
               "  drydem build-scene CONFIG.toml [--out DIR] [--section.key VALUE ...]\n"
               "  drydem info [--scene CONFIG.toml] [--json]\n"
               "  drydem import FILE --out scene.csv [--format auto|lammps-data|lammps-dump] [--snapshot first|last|N]\n"
               "  drydem export RUN_DIR --format lammps-dump [--frames all|first|last] --out FILE\n"
               "  drydem -V | --version\n\n"
               "`drydem run --help` lists every configuration key with its unit and default.\n"
               "run, build-scene and sweep take --quiet: only warnings and errors on the terminal.\n",
               DRYDEM_VERSION);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return drydem::kExitConfig;
  }
  const char* cmd = argv[1];
  if (!std::strcmp(cmd, "run")) return drydem::run_main(argc - 1, argv + 1);
  if (!std::strcmp(cmd, "info")) return drydem::info_main(argc - 1, argv + 1);
  if (!std::strcmp(cmd, "build-scene")) return drydem::build_scene_main(argc - 1, argv + 1);
  if (!std::strcmp(cmd, "sweep")) return drydem::sweep_main(argc - 1, argv + 1);
  if (!std::strcmp(cmd, "import")) return drydem::import_main(argc - 1, argv + 1);
  if (!std::strcmp(cmd, "export")) return drydem::export_main(argc - 1, argv + 1);
  if (!std::strcmp(cmd, "--help") || !std::strcmp(cmd, "-h") || !std::strcmp(cmd, "help")) {
    usage(stdout);
    return drydem::kExitOk;
  }
  if (!std::strcmp(cmd, "--version") || !std::strcmp(cmd, "-V")) {
    std::printf("drydem %s\n", DRYDEM_VERSION);
    return drydem::kExitOk;
  }
  // The commands above, for "did you mean".
  const std::vector<std::string> known{"run", "sweep", "build-scene", "info", "import", "export", "help", "--help", "--version"};
  std::fprintf(stderr, "drydem: unknown command '%s'%s\n\n", cmd, drydem::did_you_mean(cmd, known).c_str());
  usage(stderr);
  return drydem::kExitConfig;
}
