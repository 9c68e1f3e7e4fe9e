// drydem build-scene CONFIG.toml [--out DIR]: the start configuration of a filament RVE,
// written as scene.h5 / scene.xdmf, spheres.csv + bodies.csv (a file scene `drydem run`
// takes), and report.json (counts, filling fractions, tensors per bin, worst overlap, time).
#include <omp.h>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <memory>
#include <nlohmann/json.hpp>
#include "commands.hpp"
#include "config.hpp"
#include "engine.hpp"
#include "output.hpp"
#include "folder_lock.hpp"
#include "start_config.hpp"

namespace drydem {

namespace {

nlohmann::json matrix_json(const Eigen::Matrix3d& A) {
  return {{A(0, 0), A(0, 1), A(0, 2)}, {A(1, 0), A(1, 1), A(1, 2)}, {A(2, 0), A(2, 1), A(2, 2)}};
}

void write_bodies_csv(const std::string& path, const Scene& s) {
  std::ofstream out(path);
  if (!out) throw OutputError("cannot write '" + path + "'");
  out << "x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n" << std::setprecision(17);
  for (const auto& b : s.bodies)
    out << b.x << ',' << b.y << ',' << b.z << ',' << b.q[0] << ',' << b.q[1] << ',' << b.q[2] << ',' << b.q[3] << ','
        << b.v[0] << ',' << b.v[1] << ',' << b.v[2] << ',' << b.w[0] << ',' << b.w[1] << ',' << b.w[2] << '\n';
}

}  // namespace

int build_scene_main(int argc, char** argv) {
  Config cfg;
  std::string out_dir = "drydem-scene", resolved;
  const int code = parse_config_command("drydem build-scene", "build the start configuration of a filament RVE", argc,
                                        argv, cfg, out_dir, resolved);
  if (code >= 0) return code;
  if (cfg.run.threads > 0) omp_set_num_threads(cfg.run.threads);
  FilamentReport rep;
  Scene scene;
  std::unique_ptr<Engine> eng;
  try {
    if (cfg.scene.kind != "filament") throw ConfigError("scene.kind: build-scene needs \"filament\"");
    validate(cfg);
    scene = build_filament(cfg, &rep);
    eng = std::make_unique<Engine>(cfg, scene);   // places constituents, measures overlaps
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "drydem build-scene: error: %s\n", e.what());
    return kExitConfig;
  }
  nlohmann::json j;
  j["box_m"] = {rep.lx, rep.ly, rep.lz};
  j["platelets"] = rep.platelets;
  j["platelet_dem_particles"] = rep.platelet_particles;
  j["spheres"] = rep.spheres;
  j["dem_particles"] = rep.dem_particles;
  j["platelet_volume_m3"] = rep.platelet_volume;
  j["phi_platelets"] = {{"target", rep.phi_platelets_target}, {"achieved", rep.phi_platelets}};
  j["phi_spheres"] = {{"target", rep.phi_spheres_target}, {"achieved", rep.phi_spheres}};
  j["worst_overlap_ratio"] = eng->last_pair().max_overlap_ratio;
  j["seconds"] = rep.seconds;
  j["densification"] = {{"used", rep.densified},
                        {"start_scale", rep.densify.start_scale},
                        {"growth_stages", rep.densify.stages},
                        {"sweeps", rep.densify.iterations},
                        {"max_overlap_ratio", rep.densify.max_overlap},
                        {"tolerance", cfg.filament.max_overlap},
                        {"seconds", rep.densify.seconds}};
  j["seed"] = cfg.filament.seed;
  for (std::size_t b = 0; b < rep.bins.size(); ++b) {
    const auto& br = rep.bins[b];
    j["bins"].push_back({{"bin", b + 1},
                         {"platelets", br.platelets},
                         {"target", matrix_json(br.target)},
                         {"achieved", matrix_json(br.achieved)},
                         {"fit_error_frobenius", br.fit_error},
                         {"placed", br.placed},
                         {"placed_error_frobenius", br.placed_error}});
  }
  try {
    FolderLock lock(out_dir);
    RunOutput out(out_dir, "scene");
    out.set_meta(cfg, resolved);
    out.frame(eng->snapshot());
    out.finish(true);
    write_scene_csv(out_dir + "/spheres.csv", scene);
    write_bodies_csv(out_dir + "/bodies.csv", scene);
    write_atomic(out_dir + "/config.toml", resolved);
    write_atomic(out_dir + "/report.json", j.dump(2) + "\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "drydem build-scene: error: %s\n", e.what());
    return kExitIo;
  }
  if (!cfg.quiet)
    std::printf("drydem build-scene: %d platelets (%lld DEM particles) and %lld spheres in %.4g x %.4g x %.4g m; "
                "phi_Pl %.4f (target %.4f), phi_Sp %.4f (target %.4f); worst overlap %.3g R; %.2f s; in %s\n",
                rep.platelets, rep.platelet_particles, rep.spheres, rep.lx, rep.ly, rep.lz, rep.phi_platelets,
                rep.phi_platelets_target, rep.phi_spheres, rep.phi_spheres_target,
                double(eng->last_pair().max_overlap_ratio), rep.seconds, out_dir.c_str());
  return kExitOk;
}

}  // namespace drydem
