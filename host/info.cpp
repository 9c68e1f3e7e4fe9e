// drydem info [--scene CONFIG.toml]: what this build is, and what a scene will run.
#include <omp.h>
#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include "commands.hpp"
#include "config_cli.hpp"
#include "drydem/types.hpp"

namespace drydem {

int info_main(int argc, char** argv) {
  CLI::App app{"drydem info: version, backend, precision, devices, threads; with --scene, the kernels a scene runs",
               "drydem info"};
  std::string scene;
  bool json = false;
  app.add_option("--scene", scene, "a run config: list the force terms and kernels it will use")->check(CLI::ExistingFile);
  app.add_flag("--json", json, "print JSON");
  if (const int code = parse_plain_command(app, argc, argv, "drydem info"); code >= 0) return code;
  nlohmann::json j;
  j["version"] = DRYDEM_VERSION;
  j["backend"] = DRYDEM_BACKEND_NAME;
  j["precision"] = sizeof(Real) == 8 ? "double" : "float";
  j["offload_devices"] = offload_device_count();
  j["openmp_threads"] = omp_get_max_threads();
  if (!scene.empty()) {
    CLI::App sapp;
    Config cfg;
    sapp.set_config("--config", scene, "", true);
    add_config_options(sapp, cfg);
    try {
      sapp.parse(std::vector<std::string>{});
      validate(cfg);
    } catch (const CLI::ParseError& e) {
      std::fprintf(stderr, "drydem info: error in %s: %s\n", scene.c_str(), e.what());
      return kExitConfig;
    } catch (const ConfigError& e) {
      std::fprintf(stderr, "drydem info: error in %s: %s\n", scene.c_str(), e.what());
      return kExitConfig;
    }
    const Features f = features(cfg);
    j["scene"] = {{"config", scene},
                  {"pair_terms", {{"hertz", true}, {"viscous", cfg.material.contact_viscosity > 0}, {"friction", f.friction},
                                  {"rolling", f.rolling}, {"bridges", f.bridges}, {"binder", f.binder}}},
                  {"wall", f.wall}, {"gravity", f.gravity}, {"drag", f.drag}, {"drying_front", cfg.drying.enabled},
                  {"kernels", {"cell_sort", "reorder", "neighbor_build", "pair_forces", "integrate"}},
                  // For the scene's largest particle where the configuration names it (a file
                  // scene: the default sphere radius).
                  {"neighbor_extra_cutoff_m",
                   neighbor_extra_cutoff(cfg, cfg.scene.kind == "lattice" ? cfg.scene.lattice_radius
                                              : cfg.scene.kind == "filament" ? std::max(cfg.filament.sphere_radius, cfg.platelet.radius)
                                                                             : cfg.filament.sphere_radius)}};
  }
  if (json) {
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("drydem %s\n  backend: %s\n  precision: %s\n  offload devices: %d\n  OpenMP threads: %d\n",
              DRYDEM_VERSION, DRYDEM_BACKEND_NAME, j["precision"].get<std::string>().c_str(),
              j["offload_devices"].get<int>(), j["openmp_threads"].get<int>());
  if (j.contains("scene")) {
    const auto& s = j["scene"];
    std::printf("  scene %s:\n", scene.c_str());
    for (auto& [k, v] : s["pair_terms"].items()) std::printf("    pair term %-9s %s\n", k.c_str(), v.get<bool>() ? "on" : "off");
    for (const char* k : {"wall", "gravity", "drag", "drying_front"})
      std::printf("    %-19s %s\n", k, s[k].get<bool>() ? "on" : "off");
    std::printf("    neighbour cutoff beyond contact: %g m\n", s["neighbor_extra_cutoff_m"].get<double>());
  }
  return kExitOk;
}

}  // namespace drydem
