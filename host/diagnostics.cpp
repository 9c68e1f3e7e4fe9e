#include "diagnostics.hpp"
#include <Eigen/Geometry>
#include <cmath>

namespace drydem {

Eigen::Vector3d orientation_vector(double qw, double qx, double qy, double qz) {
  return Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix().col(0);
}

Eigen::Matrix3d orientation_tensor(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  for (const auto& v : p) A += v * v.transpose();
  return p.empty() ? A : Eigen::Matrix3d(A / double(p.size()));
}

double polar_angle_deg(const Eigen::Vector3d& p) {
  const double c = std::min(1.0, std::abs(p.z()) / p.norm());
  return std::acos(c) * 180.0 / 3.14159265358979323846;
}

}  // namespace drydem
