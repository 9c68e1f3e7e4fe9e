// drydem host: orientation diagnostics of platelets (MODEL.md section 7), with Eigen.
#pragma once
#include <Eigen/Dense>
#include <vector>

namespace drydem {

// p = R(q) e_x, the platelet's in-plane orientation vector (q = (w, x, y, z), body -> lab).
Eigen::Vector3d orientation_vector(double qw, double qx, double qy, double qz);
// A = <p p> over the given vectors (zero for none); symmetric, trace 1.
Eigen::Matrix3d orientation_tensor(const std::vector<Eigen::Vector3d>& p);
// Headless polar angle theta = arccos |p_z| in degrees (90: in the x-y plane).
double polar_angle_deg(const Eigen::Vector3d& p);

}  // namespace drydem
