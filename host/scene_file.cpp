#include <cmath>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <unordered_map>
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

namespace {
}  // namespace

static std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(line);
  while (std::getline(is, cur, ',')) {
    auto b = cur.find_first_not_of(" \t\r"), e = cur.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? std::string() : cur.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

Scene read_scene_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("scene.file: cannot open '" + path + "'");
  std::string line;
  if (!std::getline(in, line)) throw ConfigError("scene.file: '" + path + "' is empty");
  const auto header = split_csv(line);
  int col[12];
  for (int k = 0; k < 12; ++k) {
    col[k] = -1;
    for (std::size_t h = 0; h < header.size(); ++h)
      if (header[h] == kSceneColumns[k]) col[k] = static_cast<int>(h);
    if (col[k] < 0)
      throw ConfigError("scene.file: '" + path + "' has no column '" + kSceneColumns[k] +
                        "' (needs id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius)");
  }
  Scene s;
  std::unordered_map<std::int64_t, std::size_t> seen;
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto f = split_csv(line);
    auto where = [&](int k) {
      return "scene.file: " + path + ":" + std::to_string(lineno) + ": column '" + kSceneColumns[k] + "'";
    };
    double v[12];
    for (int k = 0; k < 12; ++k) {
      if (col[k] >= static_cast<int>(f.size())) throw ConfigError(where(k) + " is missing");
      const std::string& t = f[static_cast<std::size_t>(col[k])];
      std::size_t pos = 0;
      try {
        v[k] = std::stod(t, &pos);
      } catch (...) {
        pos = std::string::npos;
      }
      if (pos != t.size() || !std::isfinite(v[k]))
        throw ConfigError(where(k) + ": '" + t + "' is not a finite number");
    }
    if (v[11] <= 0) throw ConfigError(where(11) + ": radius must be > 0, got " + f[static_cast<std::size_t>(col[11])]);
    if (v[1] < -1 || v[1] != std::floor(v[1])) throw ConfigError(where(1) + ": body must be -1 or a platelet index >= 0");
    if (v[0] != std::floor(v[0])) throw ConfigError(where(0) + ": id must be an integer");
    const auto id = static_cast<std::int64_t>(v[0]);
    if (!seen.emplace(id, lineno).second) throw ConfigError(where(0) + ": id " + std::to_string(id) + " appears twice");
    const double rest[10] = {v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11]};
    s.push(id, static_cast<int>(v[1]), rest);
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
  if (c.scene_kind == "filament") return build_filament(c);
  Scene s;
  if (c.scene_kind == "file" && !c.scene_file.empty()) {
    const Scene base = read_scene_csv(c.scene_file);
    std::int64_t max_id = base.id.front(), min_id = base.id.front();
    for (auto i : base.id) {
      max_id = i > max_id ? i : max_id;
      min_id = i < min_id ? i : min_id;
    }
    std::int64_t copy = 0;
    for (int ty = 0; ty < c.tile_y; ++ty)
      for (int tx = 0; tx < c.tile_x; ++tx, ++copy)
        for (std::size_t i = 0; i < base.size(); ++i) {
          if (c.max_z > 0 && base.z[i] >= c.max_z) continue;
          const double v[10] = {base.x[i] + tx * c.lx, base.y[i] + ty * c.ly, base.z[i],
                                base.vx[i], base.vy[i], base.vz[i], base.wx[i], base.wy[i],
                                base.wz[i], base.radius[i]};
          s.push(base.id[i] + copy * (max_id - min_id + 1), base.body[i], v);
        }
    if (c.tile_x > 1 || c.tile_y > 1) {
      s.lx = c.lx * c.tile_x;
      s.ly = c.ly * c.tile_y;
    }
  } else if (c.scene_kind == "lattice") {  // a jittered simple-cubic stack of spheres
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double a = c.lattice_spacing;
    std::int64_t id = 0;
    for (int k = 0; k < c.lattice_nz; ++k)
      for (int j = 0; j < c.lattice_ny; ++j)
        for (int i = 0; i < c.lattice_nx; ++i) {
          const double jit = c.lattice_jitter * a * 0.5;
          const double v[10] = {(i + 0.5) * a + jit * u(rng), (j + 0.5) * a + jit * u(rng),
                                c.lattice_z0 + k * a + jit * u(rng), c.lattice_speed * u(rng),
                                c.lattice_speed * u(rng), c.lattice_speed * u(rng), 0, 0, 0,
                                c.lattice_radius};
          s.push(id++, -1, v);
        }
  }
  for (std::size_t i = 0; i < s.size(); ++i)
    if (s.body[i] >= 0)
      throw ConfigError("scene.file: particle " + std::to_string(s.id[i]) +
                        " has body >= 0; rigid bodies come from scene.bodies_file with the platelet shape");
  if (!c.bodies_file.empty()) {
    s.bodies = read_bodies_csv(c.bodies_file);
    s.shapes.push_back(c.shape_file.empty()
                           ? make_platelet(c.aspect_ratio, c.layers, c.platelet_radius, c.density)
                           : read_shape_csv(c.shape_file, c.density));
  }
  if (s.size() == 0 && s.bodies.empty()) throw ConfigError("scene: no particles left (check scene.max_z)");
  return s;
}

}  // namespace drydem

namespace drydem {

std::vector<BodyInit> read_bodies_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("scene.bodies_file: cannot open '" + path + "'");
  std::string line;
  std::getline(in, line);
  const auto head = split_csv(line);
  const char* names[13] = {"x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz", "wx", "wy", "wz"};
  int col[13];
  for (int k = 0; k < 13; ++k) {
    col[k] = -1;
    for (std::size_t h = 0; h < head.size(); ++h)
      if (head[h] == names[k]) col[k] = static_cast<int>(h);
    if (col[k] < 0)
      throw ConfigError("scene.bodies_file: '" + path + "' has no column '" + names[k] +
                        "' (needs x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz)");
  }
  std::vector<BodyInit> out;
  std::size_t lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto f = split_csv(line);
    double v[13];
    for (int k = 0; k < 13; ++k) {
      std::size_t pos = 0;
      const std::string t = col[k] < static_cast<int>(f.size()) ? f[static_cast<std::size_t>(col[k])] : "";
      try {
        v[k] = std::stod(t, &pos);
      } catch (...) {
        pos = std::string::npos;
      }
      if (pos != t.size() || !std::isfinite(v[k]))
        throw ConfigError("scene.bodies_file: " + path + ":" + std::to_string(lineno) + ": column '" + names[k] +
                          "': '" + t + "' is not a finite number");
    }
    const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
    if (!(qn > 0)) throw ConfigError("scene.bodies_file: " + path + ":" + std::to_string(lineno) + ": the quaternion is zero");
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
