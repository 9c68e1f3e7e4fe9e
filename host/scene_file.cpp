#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <unordered_map>
#include "csv_table.hpp"
#include "scene.hpp"
#include "start_config.hpp"

namespace drydem {

const char* const kSceneColumns[12] = {"id", "body", "x",  "y",  "z",  "vx",
                                       "vy", "vz",   "wx", "wy", "wz", "radius"};

void Scene::push(std::int64_t i, int b, const double (&v)[10]) {
  id.push_back(i); body.push_back(b);
  x.push_back(v[0]); y.push_back(v[1]); z.push_back(v[2]);
  vx.push_back(v[3]); vy.push_back(v[4]); vz.push_back(v[5]);
  wx.push_back(v[6]); wy.push_back(v[7]); wz.push_back(v[8]);
  radius.push_back(v[9]);
}


Scene read_scene_csv(const std::string& path) {
  CsvTable t("scene.file", path, std::vector<std::string>(kSceneColumns, kSceneColumns + 12));
  Scene s;
  std::unordered_map<std::int64_t, std::string> seen;
  while (t.next()) {
    const std::int64_t id = t.integer(0), body = t.integer(1);
    double v[10];
    for (std::size_t k = 0; k < 10; ++k) v[k] = t.real(k + 2);
    if (v[9] <= 0) throw ConfigError(t.where(11) + ": radius must be > 0, got " + t.cell(11));
    if (body < -1 || body > std::numeric_limits<int>::max())
      throw ConfigError(t.where(1) + ": body must be -1 or a platelet index >= 0, got " + t.cell(1));
    const auto [it, fresh] = seen.emplace(id, t.where());
    if (!fresh) throw ConfigError(t.where(0) + ": id " + std::to_string(id) + " appears twice (first at " + it->second + ")");
    s.push(id, static_cast<int>(body), v);
  }
  if (s.size() == 0) throw ConfigError("scene.file: '" + path + "' holds no particles");
  return s;
}

void write_scene_csv(const std::string& path, const Scene& s) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
  out << "id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n" << std::setprecision(17);
  for (std::size_t i = 0; i < s.size(); ++i)
    out << s.id[i] << ',' << s.body[i] << ',' << s.x[i] << ',' << s.y[i] << ',' << s.z[i] << ','
        << s.vx[i] << ',' << s.vy[i] << ',' << s.vz[i] << ',' << s.wx[i] << ',' << s.wy[i] << ','
        << s.wz[i] << ',' << s.radius[i] << '\n';
}

Scene make_scene(const Config& c) {
  if (c.scene.kind == "filament") return build_filament(c);
  Scene s;
  if (c.scene.kind == "file" && !c.scene.file.empty()) {
    const Scene base = read_scene_csv(c.scene.file);
    std::int64_t max_id = base.id.front(), min_id = base.id.front();
    for (auto i : base.id) {
      max_id = i > max_id ? i : max_id;
      min_id = i < min_id ? i : min_id;
    }
    std::int64_t copy = 0;
    for (int ty = 0; ty < c.scene.tile_y; ++ty)
      for (int tx = 0; tx < c.scene.tile_x; ++tx, ++copy)
        for (std::size_t i = 0; i < base.size(); ++i) {
          if (c.scene.max_z > 0 && base.z[i] >= c.scene.max_z) continue;
          const double v[10] = {base.x[i] + tx * c.box.lx, base.y[i] + ty * c.box.ly, base.z[i],
                                base.vx[i], base.vy[i], base.vz[i], base.wx[i], base.wy[i],
                                base.wz[i], base.radius[i]};
          s.push(base.id[i] + copy * (max_id - min_id + 1), base.body[i], v);
        }
    if (c.scene.tile_x > 1 || c.scene.tile_y > 1) {
      s.lx = c.box.lx * c.scene.tile_x;
      s.ly = c.box.ly * c.scene.tile_y;
    }
  } else if (c.scene.kind == "lattice") {  // a jittered simple-cubic stack of spheres
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double a = c.scene.lattice_spacing;
    std::int64_t id = 0;
    for (int k = 0; k < c.scene.lattice_nz; ++k)
      for (int j = 0; j < c.scene.lattice_ny; ++j)
        for (int i = 0; i < c.scene.lattice_nx; ++i) {
          const double jit = c.scene.lattice_jitter * a * 0.5;
          const double v[10] = {(i + 0.5) * a + jit * u(rng), (j + 0.5) * a + jit * u(rng),
                                c.scene.lattice_z0 + k * a + jit * u(rng), c.scene.lattice_speed * u(rng),
                                c.scene.lattice_speed * u(rng), c.scene.lattice_speed * u(rng), 0, 0, 0,
                                c.scene.lattice_radius};
          s.push(id++, -1, v);
        }
  }
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.body[i] >= 0)
      throw ConfigError("scene.file: particle " + std::to_string(s.id[i]) +
                        " has body >= 0; rigid bodies come from scene.bodies_file with the platelet shape");
  // On the plate (z = 0) a centre below it would overlap the plate by more than its radius:
  // the contact law does not describe that, and the particle would be shot through.
  if (c.wall.enabled)
    for (std::size_t i = 0; i < s.size(); ++i)
      if (s.z[i] < 0) {
        char m[256];
        std::snprintf(m, sizeof m, "scene: particle %lld: z = %.6g m is below the plate at z = 0 (radius %.6g m); "
                      "move it up, or set wall.enabled = false", static_cast<long long>(s.id[i]), s.z[i], s.radius[i]);
        throw ConfigError(m);
      }
  if (!c.scene.bodies_file.empty()) {
    s.bodies = read_bodies_csv(c.scene.bodies_file);
    if (c.wall.enabled)
      for (std::size_t k = 0; k < s.bodies.size(); ++k)
        if (s.bodies[k].z < 0) {
          char m[256];
          std::snprintf(m, sizeof m, "scene.bodies_file: body %zu: z = %.6g m is below the plate at z = 0; move it up, "
                        "or set wall.enabled = false", k, s.bodies[k].z);
          throw ConfigError(m);
        }
    s.shapes.push_back(c.platelet.shape_file.empty()
                           ? make_platelet(c.platelet.aspect_ratio, c.platelet.layers, c.platelet.radius, c.material.density)
                           : read_shape_csv(c.platelet.shape_file, c.material.density));
  }
  if (s.size() == 0 && s.bodies.empty()) throw ConfigError("scene: no particles left (check scene.max_z)");
  return s;
}

}  // namespace drydem

namespace drydem {

std::vector<BodyInit> read_bodies_csv(const std::string& path) {
  CsvTable t("scene.bodies_file", path, {"x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"});
  std::vector<BodyInit> out;
  while (t.next()) {
    double v[13];
    for (std::size_t k = 0; k < 13; ++k) v[k] = t.real(k);
    const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (!(qn > 0)) throw ConfigError(t.where() + ": the quaternion is zero");
    BodyInit b;
    b.x = v[0]; b.y = v[1]; b.z = v[2];
    for (int k = 0; k < 4; ++k) b.q[k] = v[3 + k] / qn;
    for (int k = 0; k < 3; ++k) { b.v[k] = v[7 + k]; b.w[k] = v[10 + k]; }
    out.push_back(b);
  }
  if (out.empty()) throw ConfigError("scene.bodies_file: '" + path + "' holds no bodies");
  return out;
}

}  // namespace drydem
