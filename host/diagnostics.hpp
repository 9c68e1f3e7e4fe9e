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

#include <nlohmann/json.hpp>
#include <string>
#include <utility>

namespace drydem {

class Engine;

// The paper's diagnostics (MODEL.md section 7) over a run: per bin the orientation tensor's
// A_xx and the mean polar angle of the platelets whose centre started in the bin; the height H
// as the filament's thickness between robust surfaces (the 99th percentile of z + R minus the
// 1st percentile of z - R over all DEM particles, not the single highest and lowest ones: a
// filament that has lifted off the plate keeps its own height), shrinkage S = (H0 - H) / H0,
// filling fraction phi = solid volume / (L_x L_y H), and per platelet Delta theta = theta_end - theta_start summarised for the
// outer bins (1 and the last), the inner ones (the middle three) and all.
class DryingDiagnostics {
 public:
  DryingDiagnostics(Engine& e, int bins, double platelet_volume);
  std::vector<std::pair<std::string, double>> sample(Engine& e);
  nlohmann::json summary(Engine& e);
  static double top_surface(std::vector<double> tops);
  static double bottom_surface(std::vector<double> bottoms);
  // The start values, for a checkpoint.
  void save(class Blob& b) const;
  void load(class BlobReader& r);

 private:
  // The thickness H and the bottom surface; p: each body's orientation vector.
  void measure(Engine& e, std::vector<Eigen::Vector3d>& p, double& height, double& bottom);
  int bins_;
  std::vector<int> bin_;          // start bin of each body
  std::vector<double> theta0_;    // start polar angle of each body, degrees
  double solid_volume_ = 0, area_ = 0, h0_ = 0, bottom0_ = 0;
  std::vector<double> axx0_;
};

// Five-number summary with Tukey whiskers (1.5 IQR), as a box plot draws it.
nlohmann::json box_stats(std::vector<double> v);

}  // namespace drydem
