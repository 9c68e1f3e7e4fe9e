#include "config_cli.hpp"
#include "drydem/constants.hpp"
#include "start_config.hpp"
#include "suggest.hpp"
#include <algorithm>
#include <charconv>
#include <filesystem>
#include <cmath>
#include <iterator>
#include <toml++/toml.h>
#include <map>
#include <cstdio>
#include <sstream>

namespace drydem {
namespace {

CLI::Validator number_check(const char* what, bool (*ok)(double)) {
  return CLI::Validator(
      [what, ok](std::string& s) -> std::string {
        double v = 0;
        try {
          std::size_t pos = 0;
          v = std::stod(s, &pos);
          if (pos != s.size()) return "expected a number, got '" + s + "'";
        } catch (...) {
          return "expected a number, got '" + s + "'";
        }
        if (!std::isfinite(v) || !ok(v)) return std::string("must be ") + what + ", got " + s;
        return std::string();
      },
      what);
}
const CLI::Validator kPositive = number_check("> 0", [](double v) { return v > 0; });
const CLI::Validator kNonNegative = number_check(">= 0", [](double v) { return v >= 0; });
const CLI::Validator kFinite = number_check("finite", [](double) { return true; });
const CLI::Validator kFraction = number_check("in [0, 1]", [](double v) { return v >= 0 && v <= 1; });
const CLI::Validator kPoisson = number_check("in [0, 0.5)", [](double v) { return v >= 0 && v < 0.5; });
const CLI::Validator kAtLeastOne = number_check(">= 1", [](double v) { return v >= 1; });

}  // namespace

namespace {

// What an option takes, from CLI11's type name: a string, a boolean, an integer, a number or a
// list of numbers (the orientation targets).
enum class Want { Text, Bool, Int, Real, List };

Want wanted(const CLI::Option* o) {
  if (o->get_expected_max() > 1) return Want::List;
  const std::string t = o->get_type_name();
  if (t.rfind("TEXT", 0) == 0) return Want::Text;
  if (t.rfind("BOOLEAN", 0) == 0) return Want::Bool;
  if (t.rfind("INT", 0) == 0 || t.rfind("UINT", 0) == 0) return Want::Int;
  return Want::Real;
}

std::string at(const toml::source_region& r) {
  return "line " + std::to_string(r.begin.line) + ", column " + std::to_string(r.begin.column);
}

const char* kind(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a floating-point number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date or time";
  }
}

[[noreturn]] void refuse(const toml::node& n, const std::string& what) {
  throw CLI::ParseError(at(n.source()) + ": " + what, CLI::ExitCodes::ConversionError);
}

// A value as the text CLI11 parses for an option that wants w; anything else is an error
// naming the line, the column, the key, what it wants and what it got.
std::string scalar(const toml::node& n, Want w, const std::string& key) {
  switch (w) {
    case Want::Text:
      if (const auto* v = n.as_string()) return v->get();
      refuse(n, "expected a string (in quotes) for " + key + ", got " + kind(n));
    case Want::Bool:
      if (const auto* v = n.as_boolean()) return v->get() ? "true" : "false";
      refuse(n, "expected true or false for " + key + ", got " + kind(n));
    case Want::Int:
      if (const auto* v = n.as_integer()) return std::to_string(v->get());
      refuse(n, "expected an integer for " + key + ", got " + kind(n));
    default:
      if (const auto* v = n.as_integer()) return std::to_string(v->get());
      if (const auto* v = n.as_floating_point()) return number_text(v->get());
      refuse(n, "expected a number for " + key + ", got " + kind(n));
  }
}

}  // namespace

std::string number_text(double v) {
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, v);
  std::string t(b, r.ptr);
  // A TOML float needs a fraction or an exponent: 1e21 -> "1e+21", but 2e19 -> "20000000000000000000.0",
  // -0.0 -> "-0.0"; nan and inf are TOML's words.
  if (t.find_first_of(".eEn") == std::string::npos) t += ".0";
  return t;
}

std::vector<CLI::ConfigItem> FlatToml::from_config(std::istream& input) const {
  const std::string doc((std::istreambuf_iterator<char>(input)), std::istreambuf_iterator<char>());
  toml::table t;
  try {
    t = toml::parse(doc);
  } catch (const toml::parse_error& e) {
    throw CLI::ParseError(at(e.source()) + ": " + std::string(e.description()) + " (not valid TOML)",
                          CLI::ExitCodes::ConversionError);
  }
  std::vector<CLI::ConfigItem> out;
  std::vector<std::string> sections, keys;
  if (app_)
    for (const CLI::Option* o : app_->get_options())
      for (const auto& n : o->get_lnames())
        if (const auto dot = n.find('.'); dot != std::string::npos) {
          keys.push_back(n);
          if (std::find(sections.begin(), sections.end(), n.substr(0, dot)) == sections.end())
            sections.push_back(n.substr(0, dot));
        }
  for (auto&& [section, node] : t) {
    const std::string sec(section.str());
    if (node.is_table() && app_ && std::find(sections.begin(), sections.end(), sec) == sections.end())
      refuse(node, "unknown section [" + sec + "]" + did_you_mean(sec, sections));
    if (node.is_array_of_tables())
      refuse(node, "[[" + sec + "]] is an array of tables; a configuration section is one table: [" + sec + "]");
    CLI::ConfigItem item;
    if (!node.is_table()) {   // every key belongs to a [section]
      refuse(node, "'" + sec + "' is outside any [section]; every key belongs to one ([run] max_time = ...)" +
                       did_you_mean(sec, keys));
    }
    for (auto&& [k, v] : *node.as_table()) {
      const std::string key = sec + "." + std::string(k.str());
      if (v.is_table() || v.is_array_of_tables())
        refuse(v, key + " is a table; keys are one level deep: [section] key = value");
      item = CLI::ConfigItem();
      item.name = key;
      const CLI::Option* o = app_ ? app_->get_option_no_throw("--" + key) : nullptr;
      if (!o) {   // unknown: CLI11 names it, with the nearest known key
        item.inputs = {"?"};
        out.push_back(item);
        continue;
      }
      const Want w = wanted(o);
      if (const auto* a = v.as_array()) {
        if (w != Want::List) refuse(v, "expected a single value for " + key + ", got an array");
        const Want elem = std::string(o->get_type_name()).rfind("TEXT", 0) == 0 ? Want::Text : Want::Real;
        for (const auto& e : *a) item.inputs.push_back(scalar(e, elem, key));
      } else {
        if (w == Want::List) refuse(v, "expected an array [a, b, ...] for " + key + ", got " + kind(v));
        item.inputs = {scalar(v, w, key)};
      }
      out.push_back(std::move(item));
    }
  }
  return out;
}

void add_config_options(CLI::App& app, Config& c) {
  app.config_formatter(std::make_shared<FlatToml>(&app));
  app.allow_config_extras(false);
  auto opt = [&](const char* name, auto& var, const char* help) {
    return app.add_option(name, var, help)->capture_default_str();
  };
  // A boolean's default as the word a file takes (CLI11 would show 1 or 0).
  auto flag = [&](const char* name, bool& var, const char* help) {
    return app.add_option(name, var, help)->default_str(var ? "true" : "false");
  };
  opt("--scene.kind", c.scene.kind, "scene source: file (CSVs of particles and bodies), lattice or filament")
      ->check(CLI::IsMember({"file", "lattice", "filament"}));
  opt("--scene.file", c.scene.file, "CSV of particles: id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius (SI)");
  opt("--scene.bodies_file", c.scene.bodies_file, "CSV of rigid bodies: x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz (SI)");
  opt("--platelet.aspect_ratio", c.platelet.aspect_ratio, "platelet aspect ratio r_e = D / t")->check(kAtLeastOne);
  opt("--platelet.layers", c.platelet.layers, "lattice layers through the platelet's thickness")->check(kAtLeastOne);
  opt("--platelet.radius", c.platelet.radius, "DEM particle radius of the platelets, m")->check(kPositive);
  opt("--platelet.spin", c.platelet.spin,
      "the start's turn of each platelet about its p: uniform (random), flat (normal as close to z as p allows) "
      "or xz (normal as close to y: the disc in the x-z plane as far as p allows)")
      ->check(CLI::IsMember({"uniform", "flat", "xz"}));
  opt("--platelet.shape_file", c.platelet.shape_file, "CSV of body-frame offsets x,y,z,radius (replaces the disc)");
  opt("--scene.tile_x", c.scene.tile_x, "copies of a periodic file scene along x")->check(kAtLeastOne);
  opt("--scene.tile_y", c.scene.tile_y, "copies of a periodic file scene along y")->check(kAtLeastOne);
  opt("--scene.max_z", c.scene.max_z, "keep only particles with z below this, m (0: all)")->check(kNonNegative);
  opt("--scene.lattice_nx", c.scene.lattice_nx, "lattice spheres along x")->check(kAtLeastOne);
  opt("--scene.lattice_ny", c.scene.lattice_ny, "lattice spheres along y")->check(kAtLeastOne);
  opt("--scene.lattice_nz", c.scene.lattice_nz, "lattice layers along z")->check(kAtLeastOne);
  opt("--scene.lattice_spacing", c.scene.lattice_spacing, "lattice spacing, m")->check(kPositive);
  opt("--scene.lattice_radius", c.scene.lattice_radius, "sphere radius, m")->check(kPositive);
  opt("--scene.lattice_z0", c.scene.lattice_z0, "height of the lowest layer, m")->check(kFinite);
  opt("--scene.lattice_jitter", c.scene.lattice_jitter, "random offset, fraction of the spacing")->check(kFraction);
  opt("--scene.lattice_speed", c.scene.lattice_speed, "random initial velocity scale, m/s")->check(kNonNegative);
  opt("--filament.lz", c.filament.lz, "RVE height (filament diameter), m")->check(kPositive);
  opt("--filament.bins", c.filament.bins, "bins along z with their own target orientation tensor")->check(kAtLeastOne);
  // Unset, the targets are computed per bin (bin_targets); the help shows the rule and its
  // values for the default bins, from the same function.
  const std::vector<Eigen::Matrix3d> targets = bin_targets(Config{});
  auto computed = [&](int i, int j) {
    std::string v;
    char b[32];
    for (const auto& A : targets) {
      std::snprintf(b, sizeof b, "%s%.4g", v.empty() ? "" : ",", A(i, j));
      v += b;
    }
    return v;
  };
  const std::string nb = std::to_string(Config{}.filament.bins);
  const std::string per_bin = "target orientation tensor entry per bin, from the plate up (1 or filament.bins values)";
  const std::string rule_xx = "0.6 + 0.25 t for bin b = 0 ... bins-1, t = |2b/(bins-1) - 1|: 1 at the outer bins, 0 at the centre";
  struct Target {
    const char* key;
    std::vector<double>* vec;
    int i, j;
    std::string rule;
  };
  for (const Target& t : {Target{"--filament.a_xx", &c.filament.a_xx, 0, 0, rule_xx}, Target{"--filament.a_yy", &c.filament.a_yy, 1, 1, ""},
                          Target{"--filament.a_zz", &c.filament.a_zz, 2, 2, "1 - a_xx - a_yy, for trace 1"},
                          Target{"--filament.a_xy", &c.filament.a_xy, 0, 1, ""}, Target{"--filament.a_xz", &c.filament.a_xz, 0, 2, ""},
                          Target{"--filament.a_yz", &c.filament.a_yz, 1, 2, ""}}) {
    const std::string values = computed(t.i, t.j);
    std::string help = per_bin + "; default: ";
    if (t.rule.empty())   // the same in every bin
      help += values.substr(0, values.find(',')) + " in every bin";
    else
      help += "computed from the bin, " + t.rule + " (= " + values + " for the default " + nb + " bins)";
    app.add_option(t.key, *t.vec, help)->delimiter(',')->check(kFinite);
  }
  opt("--filament.phi_platelets", c.filament.phi_platelets, "platelet volume fraction")->check(kFraction);
  opt("--filament.phi_spheres", c.filament.phi_spheres, "sphere volume fraction")->check(kFraction);
  opt("--filament.sphere_radius", c.filament.sphere_radius, "sphere radius, m")->check(kPositive);
  opt("--filament.seed", c.filament.seed, "random seed of the fit and the placement");
  opt("--filament.max_attempts", c.filament.max_attempts, "random tries to place one platelet")->check(kAtLeastOne);
  opt("--filament.max_overlap", c.filament.max_overlap, "densification: largest overlap left, fraction of the smaller radius")
      ->check(number_check("in [1e-6, 0.5]", [](double v) { return v >= 1e-6 && v <= 0.5; }));
  opt("--filament.densify_iterations", c.filament.densify_iterations, "densification: relaxation sweeps before it gives up")
      ->check(kAtLeastOne);
  opt("--box.lx", c.box.lx, "periodic box length along x, m")->check(kPositive);
  opt("--box.ly", c.box.ly, "periodic box length along y, m")->check(kPositive);
  flag("--box.periodic", c.box.periodic, "periodic in x and y");
  opt("--material.density", c.material.density, "particle density, kg/m^3")->check(kPositive);
  opt("--material.youngs_modulus", c.material.youngs_modulus, "Young's modulus E, Pa")->check(kPositive);
  opt("--material.poisson_ratio", c.material.poisson_ratio, "Poisson's ratio nu")->check(kPoisson);
  opt("--material.contact_viscosity", c.material.contact_viscosity, "normal contact viscosity eta_eff, Pa s")->check(kNonNegative);
  opt("--material.friction", c.material.friction, "Coulomb sliding friction coefficient mu")->check(kNonNegative);
  opt("--material.rolling_friction", c.material.rolling_friction, "rolling friction lever arm mu_roll, m")->check(kNonNegative);
  flag("--bridge.enabled", c.bridge.enabled, "Richefeu liquid bridges between dried particles");
  opt("--bridge.volume", c.bridge.volume, "liquid bridge volume V_b, m^3")->check(kNonNegative);
  opt("--bridge.surface_tension", c.bridge.surface_tension, "liquid-vapour surface tension gamma, N/m")->check(kNonNegative);
  opt("--bridge.contact_angle", c.bridge.contact_angle, "contact angle theta_s, rad")
      ->check(number_check("in [0, pi/2]", [](double v) { return v >= 0 && v <= 1.5707963267948966; }));
  flag("--bridge.needs_contact", c.bridge.needs_contact, "a bridge forms only at contact (else: the printed law, no history)");
  opt("--bridge.pairs", c.bridge.pairs,
      "which pairs a bridge joins: both_dried (both above the front) or one_dried (at least one)")
      ->check(CLI::IsMember({"both_dried", "one_dried"}));
  flag("--binder.enabled", c.binder.enabled, "binder bonds between dried particles (docs/model.md section 12)");
  opt("--binder.forms", c.binder.forms,
      "when a bond forms: at_drying (at the step the later particle of a pair dries) or on_approach (any time both are dried)")
      ->check(CLI::IsMember({"at_drying", "on_approach"}));
  opt("--binder.reach", c.binder.reach, "a bond forms where the gap between the surfaces is below this, m")->check(kNonNegative);
  opt("--binder.mass_fraction", c.binder.mass_fraction, "binder mass per solid mass (sets the bond radius)")->check(kFraction);
  opt("--binder.density", c.binder.density, "binder density, kg/m^3")->check(kPositive);
  opt("--binder.bonds_per_particle", c.binder.bonds_per_particle, "bonds one particle's binder is shared among")
      ->check(kAtLeastOne);
  opt("--binder.bond_radius_ratio", c.binder.bond_radius_ratio,
      "bond radius / smaller particle radius (0: from binder.mass_fraction)")->check(kFraction);
  opt("--binder.youngs_modulus", c.binder.youngs_modulus, "bond modulus E_b, Pa")->check(kPositive);
  opt("--binder.poisson_ratio", c.binder.poisson_ratio, "bond Poisson's ratio nu_b")->check(kPoisson);
  opt("--binder.tensile_strength", c.binder.tensile_strength, "a bond breaks beyond this normal stress, Pa")->check(kPositive);
  opt("--binder.shear_strength", c.binder.shear_strength, "a bond breaks beyond this shear stress, Pa")->check(kPositive);
  flag("--fluid.drag", c.fluid.drag, "Stokes drag of the background fluid");
  opt("--fluid.viscosity_water", c.fluid.viscosity_water, "drag viscosity below the drying front, Pa s")->check(kNonNegative);
  opt("--fluid.viscosity_air", c.fluid.viscosity_air, "drag viscosity above the drying front, Pa s")->check(kNonNegative);
  opt("--fluid.medium", c.fluid.medium, "medium everywhere when drying is off: water or air")
      ->check(CLI::IsMember({"water", "air"}));
  flag("--gravity.enabled", c.gravity.enabled, "gravity");
  opt("--gravity.gx", c.gravity.gx, "gravity x, m/s^2")->check(kFinite);
  opt("--gravity.gy", c.gravity.gy, "gravity y, m/s^2")->check(kFinite);
  opt("--gravity.gz", c.gravity.gz, "gravity z, m/s^2")->check(kFinite);
  flag("--wall.enabled", c.wall.enabled, "printing plate at z = 0");
  flag("--drying.enabled", c.drying.enabled, "drying front moving down from the top");
  opt("--drying.front_speed", c.drying.front_speed, "drying front speed, m/s")->check(kNonNegative);
  opt("--drying.front_start", c.drying.front_start, "front height at t = 0, m (negative: top of the particles)")->check(kFinite);
  opt("--time.dt", c.time.dt, "fixed time step, s (0: adaptive)")->check(kNonNegative);
  opt("--time.safety", c.time.safety, "adaptive step as a fraction of the contact period")
      ->check(number_check("in (0, 1]", [](double v) { return v > 0 && v <= 1; }));
  opt("--time.dt_max", c.time.dt_max, "ceiling of the adaptive step, s")->check(kPositive);
  flag("--time.paper_rule", c.time.paper_rule, "include the paper's dt = sqrt(min R / |a_max|)");
  opt("--neighbor.skin", c.neighbor.skin, "Verlet skin, m (a slow particle's, where neighbor.skin_max_ratio > 1)")->check(kPositive);
  opt("--neighbor.skin_max_ratio", c.neighbor.skin_max_ratio,
      "a particle's skin grows with its speed up to this many times neighbor.skin (1: one skin for every particle)")
      ->check(number_check("at least 1", [](double v) { return v >= 1; }));
  opt("--neighbor.skin_steps", c.neighbor.skin_steps,
      "a particle's skin at a build: twice what it would move in this many steps at the rate it moved since the last build, within neighbor.skin and its maximum")
      ->check(kPositive);
  opt("--neighbor.max_neighbors", c.neighbor.max_neighbors, "neighbour slots per particle for the first build (later: the densest particle's neighbours + 1/8 + 2)")->check(kAtLeastOne);
  opt("--neighbor.list", c.neighbor.list, "neighbour list: full, half (host backend only) or auto (half on the host)")
      ->check(CLI::IsMember({"auto", "full", "half"}));
  opt("--neighbor.outer_ratio", c.neighbor.outer_ratio,
      "the outer list's skin as a multiple of neighbor.skin, for a scene that rebuilds often (0: the cells at every rebuild)")
      ->check(number_check("0 or > 1", [](double v) { return v == 0 || v > 1; }));
  opt("--run.max_time", c.run.max_time, "simulated time to run, s")->check(kPositive);
  opt("--run.max_steps", c.run.max_steps, "step limit (0: none)")->check(kNonNegative);
  opt("--run.stop_speed", c.run.stop_speed,
      "stop when the fastest particle stays below this speed for run.stop_hold, m/s (0: run to max_time)")
      ->check(kNonNegative);
  opt("--run.stop_hold", c.run.stop_hold, "how long the speed must stay below run.stop_speed, s")->check(kNonNegative);
  opt("--run.threads", c.run.threads, "OpenMP threads (0: default; at most 1024)")
      ->check(number_check("in [0, 1024]", [](double v) { return v >= 0 && v <= 1024; }));
  flag("--run.progress", c.run.progress, "progress line when stderr is a terminal");
  opt("--run.checkpoint_interval", c.run.checkpoint_interval,
      "wall-clock seconds between checkpoints (DIR/checkpoint.bin); 0: only on SIGINT/SIGTERM")
      ->check(kNonNegative);
  opt("--output.frame_interval", c.output.frame_interval, "simulated time between frames, s (0: first and last)")->check(kNonNegative);
  opt("--output.series_interval", c.output.series_interval,
      "simulated time between series samples, s (0: every 100 steps)")->check(kNonNegative);
  opt("--output.compression", c.output.compression, "gzip level (with shuffle) of run.h5's chunked datasets, 0 to 9 (0: none)")
      ->check(number_check("an integer in [0, 9]", [](double v) { return v >= 0 && v <= 9 && v == std::floor(v); }));
}

void validate(const Config& c) {
  if (c.scene.kind == "file" && c.scene.file.empty() && c.scene.bodies_file.empty())
    throw ConfigError("scene.file: required when scene.kind = \"file\" (or give scene.bodies_file)");
  if (c.scene.kind != "file" && (c.scene.tile_x != 1 || c.scene.tile_y != 1))
    throw ConfigError("scene.tile_x/tile_y: only a file scene can be tiled");
  if (c.scene.kind == "lattice" &&
      double(c.scene.lattice_nx) * double(c.scene.lattice_ny) * double(c.scene.lattice_nz) > 2147483647.0)
    throw ConfigError("scene.lattice_nx/ny/nz: " + std::to_string(c.scene.lattice_nx) + " x " + std::to_string(c.scene.lattice_ny) +
                      " x " + std::to_string(c.scene.lattice_nz) + " spheres, more than the 2^31 - 1 a scene may hold");
  if (c.scene.kind == "lattice") {
    if (2 * c.scene.lattice_radius > c.scene.lattice_spacing * 1.5)
      throw ConfigError("scene.lattice_radius: spheres of this radius overlap by more than a third at scene.lattice_spacing");
  }
  const double lattice_x = c.scene.lattice_nx * c.scene.lattice_spacing;
  const double lattice_y = c.scene.lattice_ny * c.scene.lattice_spacing;
  if (c.scene.kind == "lattice" && c.box.periodic &&
      (lattice_x > c.box.lx * (1 + 1e-9) || lattice_y > c.box.ly * (1 + 1e-9))) {
    char m[256];
    std::snprintf(m, sizeof m,
                  "scene.lattice_nx/ny: the lattice (%.4g x %.4g m) does not fit the box (box.lx = %.4g, box.ly = %.4g m)",
                  lattice_x, lattice_y, c.box.lx, c.box.ly);
    throw ConfigError(m);
  }
  const double phi = c.filament.phi_platelets + c.filament.phi_spheres;
  if (c.scene.kind == "filament" && phi > 0.74)
    throw ConfigError("filament.phi_platelets + filament.phi_spheres: " + std::to_string(phi) +
                      " is beyond what these shapes can pack (> 0.74)");
  if (c.bridge.needs_contact && !c.bridge.enabled)
    throw ConfigError("bridge.needs_contact: set, but bridge.enabled is false");
  if (c.binder.enabled && !c.drying.enabled && c.fluid.medium != "air")
    throw ConfigError("binder.enabled: no particle ever dries, so no bond can form (set drying.enabled, or fluid.medium = \"air\")");
  if (c.binder.enabled && binder_radius_ratio(c) > 1)
    throw ConfigError("binder.mass_fraction: " + number_text(c.binder.mass_fraction) + " gives bonds wider than the particles (ratio " +
                      number_text(binder_radius_ratio(c)) + " > 1); lower it or set binder.bond_radius_ratio");
  if (c.binder.enabled && !(binder_radius_ratio(c) > 0))
    throw ConfigError("binder.mass_fraction: 0 with binder.bond_radius_ratio = 0 gives bonds of no size; set either");
}

// How far beyond R_i + R_j the neighbour list reaches: the bridges' rupture distance, or a
// binder bond's reach plus the stretch it breaks at, sigma_c L / E_b with L <= 2 rmax + reach
// (its tension alone reaches the strength there), so an intact bond never leaves the list.
double neighbor_extra_cutoff(const Config& c, double rmax) {
  const Features f = features(c);
  double extra = f.bridges ? double(contact_params(c).d_rupt) : 0.0;
  if (f.binder)
    extra = std::max(extra, c.binder.reach + c.binder.tensile_strength * (2 * rmax + c.binder.reach) / c.binder.youngs_modulus);
  return extra;
}

// The bond radius over the smaller particle radius: given, or from the binder's mass fraction
// (docs/model.md section 12): the binder of one particle, w rho_s / rho_b of its volume, shared
// by z bonds of two particles each, fills the neck between two touching spheres out to radius
// Rb (volume pi Rb^4 / (2 R)): lambda = ((16/3) w rho_s / (rho_b z))^(1/4).
double binder_radius_ratio(const Config& c) {
  if (c.binder.bond_radius_ratio > 0) return c.binder.bond_radius_ratio;
  return std::pow(16.0 / 3.0 * c.binder.mass_fraction * c.material.density / (c.binder.density * c.binder.bonds_per_particle), 0.25);
}

ContactParams contact_params(const Config& c) {
  ContactParams p;
  p.E_eff = Real(c.material.youngs_modulus / (1 - c.material.poisson_ratio * c.material.poisson_ratio));
  p.G_eff = Real(c.material.youngs_modulus / (2 * (1 + c.material.poisson_ratio)));
  p.eta_contact = Real(c.material.contact_viscosity);
  p.mu_coulomb = Real(c.material.friction);
  p.mu_roll = Real(c.material.rolling_friction);
  p.bridge_volume = Real(c.bridge.volume);
  p.kappa = Real(2 * kPi * c.bridge.surface_tension * std::cos(c.bridge.contact_angle));
  p.d_rupt = Real((1 + c.bridge.contact_angle / 2) * std::cbrt(c.bridge.volume));
  p.bridge_needs_contact = c.bridge.needs_contact;
  p.bridge_one_dried = c.bridge.pairs == "one_dried";
  p.binder.E = Real(c.binder.youngs_modulus);
  p.binder.G = Real(c.binder.youngs_modulus / (2 * (1 + c.binder.poisson_ratio)));
  p.binder.radius_ratio = Real(binder_radius_ratio(c));
  p.binder.reach = Real(c.binder.reach);
  p.binder.sigma_c = Real(c.binder.tensile_strength);
  p.binder.tau_c = Real(c.binder.shear_strength);
  p.binder.eta = Real(c.material.contact_viscosity);
  p.binder.on_approach = c.binder.forms == "on_approach";
  const Features f = features(c);
  p.pair_reach = std::max(f.bridges ? p.d_rupt : Real(0), f.binder ? p.binder.reach : Real(0));
  return p;
}

Features features(const Config& c) {
  Features f;
  f.friction = c.material.friction > 0;
  f.rolling = c.material.rolling_friction > 0;
  // Bridges need dried particles: a drying front, or air everywhere.
  f.bridges = c.bridge.enabled && c.bridge.volume > 0 && c.bridge.surface_tension > 0 &&
              (c.drying.enabled || c.fluid.medium == "air");
  f.wall = c.wall.enabled;
  f.gravity = c.gravity.enabled && (c.gravity.gx != 0 || c.gravity.gy != 0 || c.gravity.gz != 0);
  f.drag = c.fluid.drag;
  f.binder = c.binder.enabled && (c.drying.enabled || c.fluid.medium == "air");
  return f;
}

namespace {

// A number as TOML writes it: the shortest text that reads back as the same double (".5" or
// "1e7" from the command line are not all valid TOML), an integer as an integer.
// Converted as CLI11 converts it for the option (so 010 is 8, as the run used it).
std::string toml_number(const std::string& text, const std::string& type) {
  if (type.rfind("INT", 0) == 0 || type.rfind("UINT", 0) == 0) {
    long long i = 0;
    if (CLI::detail::lexical_cast(text, i)) return std::to_string(i);
  } else {
    double d = 0;
    if (CLI::detail::lexical_cast(text, d)) return number_text(d);
  }
  return text;
}

}  // namespace

std::string resolved_toml(const CLI::App& app) {
  // Written by hand: CLI11's writer would emit dotted names with --config itself. Keys are
  // grouped by section in the order the sections first appear.
  std::vector<std::string> order;
  std::map<std::string, std::string> body;
  for (const CLI::Option* o : app.get_options()) {
    const std::string& name = o->get_lnames().empty() ? std::string() : o->get_lnames().front();
    const auto dot = name.find('.');
    if (dot == std::string::npos) continue;
    const std::string sec = name.substr(0, dot), key = name.substr(dot + 1);
    const std::string type = o->get_type_name();
    if (o->get_expected_max() > 1) {   // a list: every value, or nothing when unset
      if (o->results().empty()) continue;
      std::string list;
      for (const auto& r : o->results()) list += (list.empty() ? "" : ", ") + toml_number(r, type);
      if (!body.count(sec)) order.push_back(sec);
      body[sec] += key + " = [" + list + "]\n";
      continue;
    }
    std::string v = o->count() ? o->results().back() : o->get_default_str();
    // Files as absolute paths: DIR/config.toml then repeats the run from any folder.
    if ((name == "scene.file" || name == "scene.bodies_file" || name == "platelet.shape_file") && !v.empty())
      v = std::filesystem::absolute(v).lexically_normal().string();
    if (type.rfind("TEXT", 0) == 0) {
      std::ostringstream q;   // quoted and escaped as TOML (toml++), so that any path reads back
      q << toml::value<std::string>(v);
      v = q.str();
    } else if (type.rfind("BOOLEAN", 0) == 0) {
      bool b = false;   // as CLI11 read it: TRUE, yes, on, 1, enable, ... are all true
      v = CLI::detail::lexical_cast(v, b) && b ? "true" : "false";
    } else {
      v = toml_number(v, type);
    }
    if (!body.count(sec)) order.push_back(sec);
    body[sec] += key + " = " + v + "\n";
  }
  std::ostringstream os;
  for (std::size_t k = 0; k < order.size(); ++k) os << (k ? "\n" : "") << "[" << order[k] << "]\n" << body[order[k]];
  return os.str();
}

}  // namespace drydem
