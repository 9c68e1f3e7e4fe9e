#include "shapes.hpp"
#include "drydem/constants.hpp"
#include "csv_table.hpp"
#include <Eigen/Dense>
#include <cmath>
#include <fstream>
#include <sstream>
#include "config.hpp"

namespace drydem {

Shape make_platelet(double aspect_ratio, int layers, double R, double density) {
  if (!(aspect_ratio >= 1)) throw ConfigError("platelet.aspect_ratio: must be >= 1");
  if (layers < 1) throw ConfigError("platelet.layers: must be >= 1");
  Shape s;
  const double t = 2 * R * layers, D = aspect_ratio * t, a = 2 * R;
  const double reach = D / 2 - R;
  if (reach < 0) throw ConfigError("platelet.aspect_ratio: a disc this small holds no DEM particle");
  s.name = "platelet(r_e=" + std::to_string(aspect_ratio) + ", layers=" + std::to_string(layers) + ")";
  const int m = static_cast<int>(std::ceil(reach / a)) + 2;
  for (int k = 0; k < layers; ++k) {
    const double z = (k - 0.5 * (layers - 1)) * a;
    for (int j = -m; j <= m; ++j)
      for (int i = -m; i <= m; ++i) {
        // Triangular lattice, one point at the origin: symmetric under inversion, so the
        // centroid of the constituents is exactly the disc's centre.
        const double x = a * (i + 0.5 * j), y = a * (std::sqrt(3.0) / 2 * j);
        if (x * x + y * y <= reach * reach * (1 + 1e-12)) {
          s.ox.push_back(x);
          s.oy.push_back(y);
          s.oz.push_back(z);
          s.radius.push_back(R);
        }
      }
  }
  s.diameter = D;
  s.thickness = t;
  s.mass = density * kPi * D * D * t / 4;
  s.inertia = {s.mass * (3 * D * D / 4 + t * t) / 12, s.mass * (3 * D * D / 4 + t * t) / 12, s.mass * D * D / 8};
  return s;
}

Shape shape_from_spheres(std::vector<double> x, std::vector<double> y, std::vector<double> z, std::vector<double> r,
                         double density, const std::string& name) {
  const std::size_t n = x.size();
  if (n == 0) throw ConfigError("platelet.shape_file: '" + name + "' holds no particles");
  double M = 0;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  std::vector<double> m(n);
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = sphere_mass(density, r[i]);
    M += m[i];
    c += m[i] * Eigen::Vector3d(x[i], y[i], z[i]);
  }
  c /= M;
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(x[i], y[i], z[i]) - c;
    I += m[i] * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    I += 0.4 * m[i] * r[i] * r[i] * Eigen::Matrix3d::Identity();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I);
  Eigen::Matrix3d axes = es.eigenvectors();   // columns: principal axes, ascending moments
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  Shape s;
  s.name = name;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d b = axes.transpose() * (Eigen::Vector3d(x[i], y[i], z[i]) - c);
    s.ox.push_back(b.x());
    s.oy.push_back(b.y());
    s.oz.push_back(b.z());
    s.radius.push_back(r[i]);
  }
  s.mass = M;
  s.inertia = {es.eigenvalues()(0), es.eigenvalues()(1), es.eigenvalues()(2)};
  return s;
}

Shape read_shape_csv(const std::string& path, double density) {
  CsvTable t("platelet.shape_file", path, {"x", "y", "z", "radius"});
  std::vector<double> v[4];
  while (t.next()) {
    for (std::size_t k = 0; k < 4; ++k) v[k].push_back(t.real(k));
    if (v[3].back() <= 0) throw ConfigError(t.where(3) + ": radius must be > 0, got " + t.cell(3));
  }
  if (v[0].empty()) throw ConfigError("platelet.shape_file: '" + path + "' holds no spheres");
  return shape_from_spheres(v[0], v[1], v[2], v[3], density, path);
}

}  // namespace drydem
