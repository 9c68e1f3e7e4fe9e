// drydem host: the run configuration. Every field is a TOML key `section.key` and the
// command-line option `--section.key`; docs/config.md lists them with units. How the keys are
// read (CLI11 and toml++) is config_cli.hpp's: the engine and the kernels' tests see only this.
#pragma once
#include <stdexcept>
#include <string>
#include <vector>
#include "drydem/params.hpp"

namespace drydem {

// A configuration that cannot run: reported with exit code 2 before anything is written.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One struct per TOML section: a field is named as its key (`time.dt` is cfg.time.dt).
struct SceneConfig {
  std::string kind = "file";         // "file", "lattice" or "filament"
  std::string file;                  // CSV of particles (scene.kind = "file")
  std::string bodies_file;           // CSV of rigid bodies (platelets): pose and velocities
  int tile_x = 1, tile_y = 1;        // replicate a periodic file scene
  double max_z = 0;                  // keep particles with z below (m); 0 keeps all
  int lattice_nx = 8, lattice_ny = 10, lattice_nz = 10;
  double lattice_spacing = 0.6e-6;   // m
  double lattice_radius = 0.25e-6;   // m
  double lattice_z0 = 0.5e-6;        // height of the lowest layer's centres, m
  double lattice_jitter = 0.05;      // random offset, fraction of the spacing
  double lattice_speed = 0.0;        // random initial speed scale, m/s
};

struct PlateletConfig {
  double aspect_ratio = 12;          // r_e = D / t
  int layers = 1;                    // lattice layers through the thickness
  double radius = 0.25e-6;           // DEM particle radius of the platelets, m
  std::string shape_file;            // CSV of body-frame offsets x,y,z,radius (instead of the disc)
  std::string spin = "uniform";      // the turn about p at the start: uniform, flat (normal toward z), xz (toward y)
};

// scene.kind = "filament"; box.lx, box.ly are the RVE's periodic lengths.
struct FilamentConfig {
  double lz = 30e-6;                 // RVE height (the filament diameter), m
  int bins = 7;                      // bins along z, each with its target orientation tensor
  std::vector<double> a_xx, a_yy, a_zz, a_xy, a_xz, a_yz;   // per bin (1 or `bins` values)
  double phi_platelets = 0.2;        // volume fraction of platelets (solid discs)
  double phi_spheres = 0.3;          // volume fraction of spheres
  double sphere_radius = 0.25e-6;    // m
  unsigned seed = 1;
  int max_attempts = 50000;          // random tries to place one platelet
  double max_overlap = 0.01;         // densification ends below this overlap / smaller radius
  long long densify_iterations = 200000;   // relaxation sweeps before densification gives up
};

struct BoxConfig {
  double lx = 18e-6, ly = 25e-6;     // m
  bool periodic = true;
};

struct MaterialConfig {
  double density = 4000;             // kg/m^3
  double youngs_modulus = 1e7;       // Pa
  double poisson_ratio = 0.25;
  double contact_viscosity = 0.1;    // Pa s
  double friction = 0.2;             // Coulomb coefficient
  double rolling_friction = 0.3e-3;  // lever arm, m
};

struct BridgeConfig {
  bool enabled = true;
  double volume = 1e-20;             // m^3
  double surface_tension = 0.072;    // N/m
  double contact_angle = 0.0;        // rad
  bool needs_contact = false;
  std::string pairs = "both_dried";  // or "one_dried": also between a dried and a wet particle
};

// docs/model.md section 12.
struct BinderConfig {
  bool enabled = false;
  std::string forms = "at_drying";   // or "on_approach"
  double reach = 5e-8;               // gap below which a bond forms, m
  double mass_fraction = 0.01;       // binder mass per solid mass (sets the bond radius)
  double density = 1300;             // kg/m^3
  double bonds_per_particle = 6;     // bonds the binder of one particle is shared among
  double bond_radius_ratio = 0;      // Rb / min(R_i, R_j); 0: from the mass fraction
  double youngs_modulus = 1e9;       // Pa
  double poisson_ratio = 0.3;
  double tensile_strength = 30e6;    // Pa
  double shear_strength = 30e6;      // Pa
};

struct FluidConfig {
  bool drag = true;
  double viscosity_water = 1e-3;     // Pa s
  double viscosity_air = 2e-5;       // Pa s
  std::string medium = "water";      // medium everywhere when drying is off: water or air
};

struct GravityConfig {
  bool enabled = true;
  double gx = 0, gy = 0, gz = -9.81; // m/s^2
};

struct WallConfig {
  bool enabled = true;
};

struct DryingConfig {
  bool enabled = false;
  double front_speed = 500e-6;       // m/s
  double front_start = -1;           // m; negative: the top of the particles at t = 0
};

struct TimeConfig {
  double dt = 0;                     // s; > 0 fixes the step
  double safety = 0.05;              // fraction of the contact oscillation period (benchmarks/accuracy.py)
  double dt_max = 1e-7;              // s, ceiling of the adaptive step
  bool paper_rule = true;            // include dt = sqrt(min R / |a_max|)
};

struct NeighborConfig {
  double skin = 5e-8;                // m: every particle's skin, or a slow one's (skin_max_ratio)
  double skin_max_ratio = 3;         // a fast particle's skin: up to this many times skin (1: one skin)
  double skin_steps = 40;            // a particle's skin lasts this many steps at the rate it moved
  int max_neighbors = 32;            // slots per particle for the first build (then sized to the densest)
  std::string list = "auto";         // full, half (host backend only) or auto (half on the host)
  double outer_ratio = 8;            // the outer list's skin / skin (two-level rebuilds); 0: one level
};

struct RunConfig {
  double max_time = 1e-5;            // s of simulated time
  long long max_steps = 0;           // 0: no step limit
  double stop_speed = 0;             // m/s; > 0: stop once every particle is slower, held for stop_hold
  double stop_hold = 1e-6;           // s the speed must stay below stop_speed (after the front reached the plate)
  int threads = 0;                   // OpenMP threads, 0: the runtime's default
  bool progress = true;              // progress line on a terminal
  double checkpoint_interval = 600;  // s of wall-clock time between checkpoints; 0: only on a signal
};

struct OutputConfig {
  double frame_interval = 0;         // s between frames; 0: first and last only
  double series_interval = 0;        // s between series samples; 0: every 100 steps
  int compression = 4;               // gzip level of run.h5's datasets (with shuffle), 0: none
};

struct Config {
  std::string config_file;
  bool quiet = false;                // --quiet (not a key): only warnings and errors on the terminal
  bool overwrite = false;            // --overwrite (not a key): a fresh run may replace an interrupted one
  SceneConfig scene;
  PlateletConfig platelet;
  FilamentConfig filament;
  BoxConfig box;
  MaterialConfig material;
  BridgeConfig bridge;
  BinderConfig binder;
  FluidConfig fluid;
  GravityConfig gravity;
  WallConfig wall;
  DryingConfig drying;
  TimeConfig time;
  NeighborConfig neighbor;
  RunConfig run;
  OutputConfig output;
};

// Cross-key checks after parsing; throws ConfigError.
void validate(const Config& cfg);
// Physics parameters and feature switches derived from the configuration.
ContactParams contact_params(const Config& cfg);
Features features(const Config& cfg);
// The binder bond radius over the smaller particle radius (binder.bond_radius_ratio, or from
// binder.mass_fraction; docs/model.md section 12).
double binder_radius_ratio(const Config& cfg);
// The neighbour list's reach beyond R_i + R_j for particles up to radius rmax, m.
double neighbor_extra_cutoff(const Config& cfg, double rmax);
// The shortest decimal text that reads back as v (std::to_chars).
std::string number_text(double v);

}  // namespace drydem
