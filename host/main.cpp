// drydem: DEM of drying robocasted ceramic filaments.
#include <cstdio>
#include <cstring>
#include "commands.hpp"

namespace {
void usage(std::FILE* f) {
  std::fprintf(f,
               "drydem %s: discrete element simulation of drying ceramic filaments\n\n"
               "usage:\n"
               "  drydem run CONFIG.toml [--out DIR] [--section.key VALUE ...]\n"
               "  drydem run --resume DIR [--run.max_time T]\n"
               "  drydem sweep SWEEP.toml [--out DIR] [--jobs N] [--scripts-only]\n"
               "  drydem build-scene CONFIG.toml [--out DIR] [--section.key VALUE ...]\n"
               "  drydem info [--scene CONFIG.toml] [--json]\n\n"
               "`drydem run --help` lists every configuration key with its unit and default.\n",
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
  if (!std::strcmp(cmd, "--help") || !std::strcmp(cmd, "-h") || !std::strcmp(cmd, "help")) {
    usage(stdout);
    return drydem::kExitOk;
  }
  if (!std::strcmp(cmd, "--version")) {
    std::printf("drydem %s\n", DRYDEM_VERSION);
    return drydem::kExitOk;
  }
  std::fprintf(stderr, "drydem: unknown command '%s'\n\n", cmd);
  usage(stderr);
  return drydem::kExitConfig;
}
