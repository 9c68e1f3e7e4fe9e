// drydem throughput benchmark: particle-steps per second of the full step pipeline (kick/drift,
// neighbour rebuilds when the skin is used up, pair forces, kick) on dense settled Hertz packings
// with the peer code's settings (LAMMPS timing in benchmarks/data/README.md).
//
// Workloads (--scene, repeatable):
//   peer       the CSV as it is (19,712 spheres, 18 x 25 um periodic box)
//   dense-1e4  the CSV cut at the height that leaves 10,000 spheres (scene.max_z)
//   dense-1e5  5 x 1 tiles of the CSV (98,560 spheres)
//   dense-2e5  2 x 5 tiles (197,120 spheres), dense-5e5 5 x 5 tiles (492,800)
//   dense-1e6  7 x 7 tiles of the CSV (965,888 spheres); not in the default set
//   strip-1e6  1 x 49 tiles (965,888 spheres in a strip as wide as the peer scene)
//   dense-4e6, dense-1e7, platelets, platelets-as-spheres, peer-minimal, peer-full: see below
//
// Engine construction and the warm-up steps are not timed. Each repeat times `steps`
// consecutive steps of the same engine; the median wall time gives particle_steps_per_s.
// JSON goes to stdout (and --json FILE); progress goes to stderr.
#include <omp.h>
#include <sys/resource.h>
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include "config.hpp"
#include "drydem/constants.hpp"
#include "engine.hpp"
#include "scene.hpp"
#include "shapes.hpp"
#include <Eigen/Geometry>
#include <random>

#ifndef DRYDEM_DEFAULT_DATA
#define DRYDEM_DEFAULT_DATA "benchmarks/data/dense-hertz-20k.csv"
#endif

namespace {

using Clock = std::chrono::steady_clock;
using json = nlohmann::json;

// The peer scene's box (the CSV is periodic in x and y over it).
constexpr double kBaseLx = 18e-6, kBaseLy = 25e-6;
constexpr double kLammpsRef = 4e6;   // particle-steps/s, LAMMPS with 2 MPI ranks on this machine

struct Workload {
  std::string name;
  int tile_x = 1, tile_y = 1;
  long long keep = 0;   // > 0: cut at the height that keeps this many particles of one tile
  int default_steps = 500;
  int composition = 0;  // 1: the paper's 20 % platelets + 30 % spheres; 2: the same particles all free
  int terms = 0;        // the peer's pair terms; 1: Hertz and damping only; 2: every term (bridges in air, drag)
};

const std::vector<Workload>& workloads() {
  static const std::vector<Workload> w = {
      {"peer", 1, 1, 0, 500},
      {"dense-1e4", 1, 1, 10000, 500},
      {"dense-1e5", 5, 1, 0, 500},
      {"dense-1e6", 7, 7, 0, 100},
      // Between them, for the cost against the memory in use (1.7 and 4.3 x 10^8 bytes).
      {"dense-2e5", 2, 5, 0, 200},
      {"dense-5e5", 5, 5, 0, 100},
      // As many spheres as dense-1e6 in a strip one tile wide: a sphere's neighbours lie as
      // close to it in memory as in the peer scene (the cell rows are as short), so what it
      // costs beyond the peer's comes from the memory in use, not from the cell order.
      {"strip-1e6", 1, 49, 0, 100},
      {"dense-4e6", 10, 20, 0, 50},    // 3.94e6: the largest the device check runs
      {"dense-1e7", 20, 25, 0, 20},    // 9.86e6: GPU memory, ~20 GB
      {"platelets", 1, 1, 0, 500, 1},
      {"platelets-as-spheres", 1, 1, 0, 500, 2},
      // The peer's particles with the cheapest kernel a scene can need, and with every term:
      // their ratio is what running only what a scene needs saves.
      {"peer-minimal", 1, 1, 0, 500, 0, 1},
      {"peer-full", 1, 1, 0, 500, 0, 2},
  };
  return w;
}

// The peer's settings: Hertz-Mindlin with rolling resistance, plate, body force, no fluid.
drydem::Config peer_config(const std::string& data) {
  drydem::Config c;
  c.scene.kind = "file";
  c.scene.file = data;
  c.box.lx = kBaseLx;
  c.box.ly = kBaseLy;
  c.box.periodic = true;
  c.material.youngs_modulus = 1e7;
  c.material.poisson_ratio = 0.25;
  c.material.friction = 0.2;                 // rolling_friction keeps its default (on)
  c.bridge.enabled = false;
  c.fluid.drag = false;
  c.gravity.enabled = true;
  c.gravity.gx = 0; c.gravity.gy = 0; c.gravity.gz = -1e7;
  c.wall.enabled = true;
  c.drying.enabled = false;
  c.time.dt = 5e-9;
  c.neighbor.skin = 5e-8;
  c.run.progress = false;
  return c;
}

// The paper's composition in the peer's 18 x 25 um box, 10 um high: default platelets
// (aspect ratio 12, 109 DEM particles) at phi_Pl = 0.2 in flat layers with a small random
// tilt, spheres at phi_Sp = 0.3 on a lattice around them. as_spheres turns every constituent
// into a free sphere at the same place: the same particles, contacts and work, no bodies.
drydem::Scene composition_scene(bool as_spheres) {
  const double R = 0.25e-6, H = 10e-6, V = kBaseLx * kBaseLy * H;
  const drydem::Shape sh = drydem::make_platelet(12, 1, R, 4000);
  const double vpl = drydem::kPi * sh.diameter * sh.diameter / 4 * sh.thickness;
  const int npl = static_cast<int>(std::lround(0.2 * V / vpl));
  const long long nsp = std::llround(0.3 * V / (4.0 / 3.0 * drydem::kPi * R * R * R));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  drydem::Scene s;
  s.shapes.push_back(sh);
  const int per_layer = 12, layers = (npl + per_layer - 1) / per_layer;
  std::vector<Eigen::Vector3d> cons;
  for (int k = 0; k < npl; ++k) {
    const int l = k / per_layer, c = k % per_layer;
    drydem::BodyInit b;
    b.x = (c % 3 + 0.5) * kBaseLx / 3;
    b.y = (c / 3 + 0.5) * kBaseLy / 4;
    b.z = (l + 0.5) * H / layers;
    const double tilt = 0.08 * u(rng), turn = drydem::kPi * u(rng);
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ())) *
                                 Eigen::Quaterniond(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()));
    b.q[0] = q.w(); b.q[1] = q.x(); b.q[2] = q.y(); b.q[3] = q.z();
    s.bodies.push_back(b);
    for (std::size_t i = 0; i < sh.size(); ++i)
      cons.push_back(Eigen::Vector3d(b.x, b.y, b.z) + q.toRotationMatrix() * Eigen::Vector3d(sh.ox[i], sh.oy[i], sh.oz[i]));
  }
  // Lattice sites clear of every constituent (periodic in x, y).
  const double a = 0.52e-6;
  std::vector<Eigen::Vector3d> sites;
  for (double z = R; z < H - R; z += a)
    for (double y = 0.5 * a; y < kBaseLy; y += a)
      for (double x = 0.5 * a; x < kBaseLx; x += a) {
        bool clear = true;
        for (const auto& c : cons) {
          double dx = x - c.x(), dy = y - c.y();
          dx -= kBaseLx * std::round(dx / kBaseLx);
          dy -= kBaseLy * std::round(dy / kBaseLy);
          const double dz = z - c.z();
          if (dx * dx + dy * dy + dz * dz < 4.2 * R * R) { clear = false; break; }
        }
        if (clear) sites.emplace_back(x, y, z);
      }
  std::shuffle(sites.begin(), sites.end(), rng);
  sites.resize(std::min<std::size_t>(sites.size(), static_cast<std::size_t>(nsp)));
  for (const auto& p : sites) {
    const double v[10] = {p.x(), p.y(), p.z(), 0, 0, 0, 0, 0, 0, R};
    s.push(static_cast<std::int64_t>(s.size()), -1, v);
  }
  if (as_spheres) {
    for (const auto& c : cons) {
      const double v[10] = {c.x(), c.y(), c.z(), 0, 0, 0, 0, 0, 0, R};
      s.push(static_cast<std::int64_t>(s.size()), -1, v);
    }
    s.bodies.clear();
    s.shapes.clear();
  }
  return s;
}

// Height between the keep-th and the (keep+1)-th lowest centre: z < max_z keeps `keep`.
double cut_height(const drydem::Scene& s, long long keep) {
  std::vector<double> z = s.z;
  std::sort(z.begin(), z.end());
  if (keep >= static_cast<long long>(z.size())) return 0;   // keep all
  return 0.5 * (z[static_cast<std::size_t>(keep) - 1] + z[static_cast<std::size_t>(keep)]);
}

// The 1-minute load average before a workload (Linux): other work on the machine skews timings.
double loadavg() {
  std::ifstream f("/proc/loadavg");
  double l = -1;
  if (f) f >> l;
  return l;
}

// Busy CPU seconds of the whole machine so far (Linux /proc/stat; -1 elsewhere).
double machine_busy_s() {
  std::ifstream f("/proc/stat");
  std::string cpu;
  unsigned long long user = 0, nice = 0, sys = 0, idle = 0, iowait = 0, irq = 0, softirq = 0, steal = 0;
  if (!(f >> cpu >> user >> nice >> sys >> idle >> iowait >> irq >> softirq >> steal) || cpu != "cpu") return -1;
  return double(user + nice + sys + irq + softirq + steal) / double(sysconf(_SC_CLK_TCK));
}

// CPU seconds of this process so far.
double self_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto sec = [](const timeval& t) { return double(t.tv_sec) + 1e-6 * double(t.tv_usec); };
  return sec(u.ru_utime) + sec(u.ru_stime);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

json run_workload(const Workload& w, const std::string& data, int steps, int warmup, int repeats,
                  const std::string& list, double skin_max_ratio) {
  json r;
  r["scene"] = w.name;
  r["list"] = list;
  r["skin_max_ratio"] = skin_max_ratio;
  r["backend"] = DRYDEM_BACKEND_NAME;
  r["precision"] = sizeof(drydem::Real) == 8 ? "double" : "float";
  r["threads"] = omp_get_max_threads();
  r["loadavg_1min_before"] = loadavg();
  r["steps"] = steps;
  r["warmup"] = warmup;
  r["repeats"] = repeats;

  drydem::Config cfg = peer_config(data);
  cfg.neighbor.list = list;
  cfg.neighbor.skin_max_ratio = skin_max_ratio;
  cfg.scene.tile_x = w.tile_x;
  cfg.scene.tile_y = w.tile_y;
  if (w.keep > 0) cfg.scene.max_z = cut_height(drydem::read_scene_csv(data), w.keep);
  if (w.terms == 1) {   // no friction, no rolling: the Hertz + damping variant
    cfg.material.friction = 0;
    cfg.material.rolling_friction = 0;
  } else if (w.terms == 2) {   // everything: bridges between dried (air) particles, drag
    cfg.bridge.enabled = true;
    cfg.fluid.medium = "air";
    cfg.fluid.drag = true;
  }
  drydem::validate(cfg);
  // make_scene offsets the tiles by cfg.lx/cfg.ly: build with the base box, then give the
  // engine the tiled box.
  const drydem::Scene scene = w.composition ? composition_scene(w.composition == 2) : drydem::make_scene(cfg);
  if (w.composition) r["composition"] = {{"phi_platelets", 0.2}, {"phi_spheres", 0.3}, {"platelet_particles", 109}};
  cfg.box.lx = kBaseLx * w.tile_x;
  cfg.box.ly = kBaseLy * w.tile_y;
  r["tiles"] = {w.tile_x, w.tile_y};
  r["box_m"] = {cfg.box.lx, cfg.box.ly};
  if (cfg.scene.max_z > 0) r["max_z_m"] = cfg.scene.max_z;

  const auto tc = Clock::now();
  drydem::Engine eng(cfg, scene);
  const double construct_s = std::chrono::duration<double>(Clock::now() - tc).count();
  const long long n = eng.size();
  r["particles"] = n;
  r["construct_s"] = construct_s;
  r["dt_s"] = eng.dt();
  std::fprintf(stderr, "throughput: %s: %lld particles, %d threads, built in %.2f s\n", w.name.c_str(), n,
               omp_get_max_threads(), construct_s);

  {
    // The force pass alone at the start state (no motion, no rebuild), the same positions
    // for every variant: what the kernel variant costs, apart from how the scene moves.
    const int evals = 50;
    const auto f0 = Clock::now();
    for (int k = 0; k < evals; ++k) eng.compute_forces();
    const double fs = std::chrono::duration<double>(Clock::now() - f0).count();
    r["force_pass_particles_per_s"] = fs > 0 ? double(n) * evals / fs : 0.0;
  }
  const auto tw = Clock::now();
  for (int k = 0; k < warmup; ++k) eng.step();
  const double warmup_s = std::chrono::duration<double>(Clock::now() - tw).count();
  r["warmup_s"] = warmup_s;

  std::vector<double> wall, other;
  std::vector<long long> rebuilds;
  const drydem::StageSeconds stage0 = eng.stage_seconds();
  for (int rep = 0; rep < repeats; ++rep) {
    const long long rb0 = eng.rebuilds();
    const double busy0 = machine_busy_s(), self0 = self_cpu_s();
    const auto t0 = Clock::now();
    for (int k = 0; k < steps; ++k) eng.step();
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    const double busy1 = machine_busy_s(), self1 = self_cpu_s();
    wall.push_back(t);
    rebuilds.push_back(eng.rebuilds() - rb0);
    // Cores' worth of CPU that other processes used meanwhile: > ~0.1 means the timing is disturbed.
    other.push_back(busy0 >= 0 && t > 0 ? std::max(0.0, ((busy1 - busy0) - (self1 - self0)) / t) : -1.0);
    std::fprintf(stderr, "throughput: %s: repeat %d: %d steps in %.3f s (%.3g particle-steps/s, %lld rebuilds, other load %.2f cores)\n",
                 w.name.c_str(), rep + 1, steps, t, t > 0 ? double(n) * steps / t : 0.0, rebuilds.back(),
                 other.back());
  }
  const double med = median(wall);
  long long rb_total = 0;
  for (auto b : rebuilds) rb_total += b;

  r["wall_s"] = wall;
  r["wall_s_median"] = med;
  r["wall_s_min"] = *std::min_element(wall.begin(), wall.end());
  r["other_load_cores"] = other;   // per repeat: CPU other processes used during the loop
  r["step_s_median"] = med / steps;
  r["particle_steps_per_s"] = med > 0 ? double(n) * steps / med : 0.0;
  r["particle_steps_per_s_best"] = double(n) * steps / double(r["wall_s_min"]);
  r["rebuilds"] = rb_total;   // over all timed steps (repeats x steps)
  r["rebuilds_per_repeat"] = rebuilds;
  {
    // Where the timed steps' wall time went (every repeat together), per stage of Engine::step.
    nlohmann::json st;
    double total = 0;
    for (double w0 : wall) total += w0;
    for (int k = 0; k < static_cast<int>(drydem::Stage::Count); ++k) {
      const double v = eng.stage_seconds()[k] - stage0[k];
      st[drydem::stage_name(static_cast<drydem::Stage>(k))] = {{"s", v}, {"fraction", total > 0 ? v / total : 0.0}};
    }
    r["stages"] = st;
    r["steps_per_rebuild"] = rb_total > 0 ? double(steps) * repeats / double(rb_total) : 0.0;
  }
  // Two-level rebuilds (neighbor.outer_ratio): whether they engaged, and how many of the
  // scene's rebuilds (warm-up and set-up included) searched the cells.
  r["two_level"] = eng.two_level();
  r["cell_searches_of_rebuilds"] = {eng.cell_searches(), eng.rebuilds()};
  r["contacts_per_particle"] = n > 0 ? double(eng.last_pair().contacts) / double(n) : 0.0;
  r["max_neighbors"] = eng.max_neighbors();   // slots per particle of the list
  const auto& f = eng.features();
  {
    auto& cnt = eng.neighbors().count;
    cnt.pull();
    drydem::Index m = 0;
    double listed = 0;
    for (std::size_t i = 0; i < cnt.size(); ++i) {
      m = std::max(m, cnt[i]);
      listed += std::min(cnt[i], eng.max_neighbors());
    }
    r["max_neighbor_count"] = m;   // most entries one particle holds
    // The bytes a step streams per particle: every array each pass reads or writes, once (the
    // other particle's state in the pair pass is taken to come from the cache, as neighbours lie
    // close in memory in the cell order). A lower bound on the memory traffic, which decides
    // the speed where the arrays do not fit in the cache (a GPU, a million particles).
    const double R = sizeof(drydem::Real), B = sizeof(drydem::BodyId);
    const double roll = f.rolling ? 1 : 0, drag = f.drag ? 2 : 0;
    // kick_drift: reads m^-1, f, v, I^-1, w, t, (roll), (z and R for drag), x, x0, the half skin;
    // writes v, u, w, x.
    const double drift = B + (21 + roll + drag) * R + 12 * R;
    // pair_forces, own side: reads x, v, u, w, R, m^-1, body; writes f, t, (roll); the plate's spring.
    const double pairs = B + 14 * R + (6 + roll) * R + (f.wall && f.friction ? 6 * R : 0);
    // kick: reads body, m^-1, f, v, I^-1, w, t, (roll), x (the finiteness check); writes v, w.
    const double kick = B + (17 + roll) * R + 6 * R;
    // Per listed slot: the neighbour index, the spring read and written, the flags with bridges.
    const double slot = sizeof(drydem::Index) + (f.friction ? 6 * R : 0) + (f.bridges ? 2 : 0);
    const double per = cnt.size() > 0 ? listed / double(cnt.size()) : 0.0;
    // A half list's force buffers: the pair pass reads and writes the thread's own 7 values a
    // particle, and the pass that sums them reads and clears one buffer a particle (only the
    // blocks a thread added to are read: kernels/pair_forces.cpp), whatever the thread count.
    const double buffers = eng.half_list() ? 4 * 7 * R : 0.0;
    r["stream_bytes_per_particle_step"] = {{"store", drift + pairs + kick},
                                           {"list", per * slot},
                                           {"half_buffers", buffers},
                                           {"total", drift + pairs + kick + per * slot + buffers},
                                           {"listed_per_particle", per}};
  }
  r["device_bytes"] = eng.device_bytes();
  for (const auto& [part, bytes] : eng.device_bytes_parts()) r["device_bytes_parts"][part] = bytes;
  r["bodies"] = eng.body_count();
  r["features"] = {{"friction", f.friction}, {"rolling", f.rolling}, {"bridges", f.bridges}, {"bodies", f.bodies},
                   {"wall", f.wall},         {"gravity", f.gravity}, {"drag", f.drag}};
  if (w.name == "peer") r["peer"] = {{"lammps_2ranks_particle_steps_per_s", kLammpsRef}};
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"drydem throughput benchmark: particle-steps/s of the step pipeline on dense Hertz packings"};
  std::string data = DRYDEM_DEFAULT_DATA, json_file, list = "auto";
  std::vector<std::string> scenes;
  int steps = 0, warmup = 50, repeats = 3, threads = 0;
  std::vector<std::string> names;
  for (const auto& w : workloads()) names.push_back(w.name);
  app.add_option("--data", data, "CSV of the peer scene (dense-hertz-20k.csv)")->capture_default_str();
  app.add_option("--scene", scenes, "workload, repeatable (default: peer, dense-1e4, dense-1e5)")
      ->check(CLI::IsMember(names));
  app.add_option("--steps", steps, "timed steps a repeat (default: 500; 100 for dense-1e6)")
      ->check(CLI::PositiveNumber);
  app.add_option("--warmup", warmup, "untimed steps before the timed ones")->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--repeats", repeats, "timed repeats; the median is reported")->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--threads", threads, "OpenMP threads (0: the runtime's default)")->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--json", json_file, "also write the JSON to this file");
  app.add_option("--list", list, "neighbour list: full (the device's, one thread a particle), half (host only) or auto")
      ->check(CLI::IsMember({"full", "half", "auto"}))
      ->capture_default_str();
  double skin_max_ratio = 1;
  app.add_option("--skin-max-ratio", skin_max_ratio,
                 "neighbor.skin_max_ratio (default 1: one skin for every particle, as the peers have)")
      ->check(CLI::Range(1.0, 1e6))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (threads > 0) omp_set_num_threads(threads);
  if (scenes.empty()) scenes = {"peer", "dense-1e4", "dense-1e5"};

  json out;
  out["benchmark"] = "throughput";
  out["drydem_version"] = DRYDEM_VERSION;
  out["backend"] = DRYDEM_BACKEND_NAME;
  out["precision"] = sizeof(drydem::Real) == 8 ? "double" : "float";
  out["threads"] = omp_get_max_threads();
  out["data"] = data;
  out["results"] = json::array();
  int code = 0;
  for (const auto& name : scenes) {
    const auto it = std::find_if(workloads().begin(), workloads().end(),
                                 [&](const Workload& w) { return w.name == name; });
    const int s = steps > 0 ? steps : it->default_steps;
    try {
      out["results"].push_back(run_workload(*it, data, s, warmup, repeats, list, skin_max_ratio));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "throughput: %s: error: %s\n", name.c_str(), e.what());
      out["results"].push_back({{"scene", name}, {"error", e.what()}});
      code = 1;
    }
  }
  // Both kernel variants measured: the gain of running only what the scene needs, for the
  // force pass alone and for whole steps (which also differ in how the scene moves: with
  // bridges in air the spheres snap together and the list is rebuilt at every step).
  const json* lo = nullptr;
  const json* hi = nullptr;
  for (const auto& r : out["results"]) {
    if (r.value("scene", "") == "peer-minimal" && r.contains("particle_steps_per_s")) lo = &r;
    if (r.value("scene", "") == "peer-full" && r.contains("particle_steps_per_s")) hi = &r;
  }
  if (lo && hi)
    out["kernel_gain_minimal_over_full"] = {
        {"force_pass", (*lo)["force_pass_particles_per_s"].get<double>() / (*hi)["force_pass_particles_per_s"].get<double>()},
        {"steps", (*lo)["particle_steps_per_s"].get<double>() / (*hi)["particle_steps_per_s"].get<double>()}};
  const std::string text = out.dump(2);
  std::cout << text << std::endl;
  if (!json_file.empty()) {
    std::ofstream f(json_file);
    f << text << '\n';
    if (!f) {
      std::fprintf(stderr, "throughput: error: cannot write '%s'\n", json_file.c_str());
      return 1;
    }
  }
  return code;
}
