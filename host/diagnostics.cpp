#include "diagnostics.hpp"
#include "drydem/constants.hpp"
#include "checkpoint.hpp"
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
  return std::acos(c) * 180.0 / kPi;
}

}  // namespace drydem

#include <algorithm>
#include "engine.hpp"

namespace drydem {

namespace {
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return std::nan("");
  const double pos = q * (sorted.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(sorted.size() - 1, lo + 1);
  return sorted[lo] + (pos - lo) * (sorted[hi] - sorted[lo]);
}
}  // namespace

nlohmann::json box_stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  nlohmann::json j;
  j["n"] = v.size();
  if (v.empty()) return j;
  double sum = 0;
  for (double x : v) sum += x;
  const double q1 = quantile(v, 0.25), q3 = quantile(v, 0.75), iqr = q3 - q1;
  double lo = v.back(), hi = v.front();
  for (double x : v) {
    if (x >= q1 - 1.5 * iqr) lo = std::min(lo, x);
    if (x <= q3 + 1.5 * iqr) hi = std::max(hi, x);
  }
  j["mean"] = sum / v.size();
  j["median"] = quantile(v, 0.5);
  j["q1"] = q1;
  j["q3"] = q3;
  j["whisker_low"] = lo;
  j["whisker_high"] = hi;
  return j;
}

double DryingDiagnostics::top_surface(std::vector<double> tops) {
  std::sort(tops.begin(), tops.end());
  return quantile(tops, 0.99);
}

double DryingDiagnostics::bottom_surface(std::vector<double> bottoms) {
  std::sort(bottoms.begin(), bottoms.end());
  return quantile(bottoms, 0.01);
}

void DryingDiagnostics::measure(Engine& e, std::vector<Eigen::Vector3d>& p, double& height, double& bottom) {
  // Both in the store's current order: a reorder permutes every field, radius included.
  const std::vector<double> z = e.particle_field(ParticleField::z), r = e.particle_field(ParticleField::radius);
  std::vector<double> tops(e.size()), bottoms(e.size());
  for (Index i = 0; i < e.size(); ++i) {
    tops[i] = z[i] + r[i];
    bottoms[i] = z[i] - r[i];
  }
  bottom = bottom_surface(std::move(bottoms));
  height = top_surface(std::move(tops)) - bottom;
  p.clear();
  if (e.body_count() == 0) return;
  const std::vector<double> qw = e.body_field(BodyField::qw), qx = e.body_field(BodyField::qx),
                            qy = e.body_field(BodyField::qy), qz = e.body_field(BodyField::qz);
  for (Index k = 0; k < e.body_count(); ++k) p.push_back(orientation_vector(qw[k], qx[k], qy[k], qz[k]));
}

DryingDiagnostics::DryingDiagnostics(Engine& e, int bins, double platelet_volume) : bins_(bins) {
  const std::vector<double> r = e.particle_field(ParticleField::radius);
  const std::vector<BodyId> body = e.particle_bodies();
  for (Index i = 0; i < e.size(); ++i)
    if (body[i] < 0) solid_volume_ += sphere_volume(r[i]);
  solid_volume_ += e.body_count() * platelet_volume;
  area_ = e.config().box.lx * e.config().box.ly;
  std::vector<Eigen::Vector3d> p;
  measure(e, p, h0_, bottom0_);
  const std::vector<double> bz = e.body_field(BodyField::z);
  for (Index k = 0; k < e.body_count(); ++k) {
    bin_.push_back(std::clamp(int((bz[k] - bottom0_) / (h0_ / bins_)), 0, bins_ - 1));
    theta0_.push_back(polar_angle_deg(p[k]));
  }
}

std::vector<std::pair<std::string, double>> DryingDiagnostics::sample(Engine& e) {
  std::vector<Eigen::Vector3d> p;
  double h = 0, bottom = 0;
  measure(e, p, h, bottom);
  std::vector<std::pair<std::string, double>> out;
  out.emplace_back("height", h);
  out.emplace_back("bottom", bottom);
  out.emplace_back("shrinkage", (h0_ - h) / h0_);
  out.emplace_back("phi", solid_volume_ / (area_ * h));
  if (p.empty()) return out;
  for (int b = 0; b < bins_; ++b) {
    std::vector<Eigen::Vector3d> in;
    double th = 0;
    for (std::size_t k = 0; k < p.size(); ++k)
      if (bin_[k] == b) {
        in.push_back(p[k]);
        th += polar_angle_deg(p[k]);
      }
    out.emplace_back("A_xx_bin" + std::to_string(b + 1), in.empty() ? std::nan("") : orientation_tensor(in)(0, 0));
    out.emplace_back("theta_bin" + std::to_string(b + 1), in.empty() ? std::nan("") : th / in.size());
  }
  return out;
}

nlohmann::json DryingDiagnostics::summary(Engine& e) {
  std::vector<Eigen::Vector3d> p;
  double h = 0, bottom = 0;
  measure(e, p, h, bottom);
  nlohmann::json j;
  j["height_start_m"] = h0_;
  j["height_end_m"] = h;
  j["height_rule"] = "thickness: 99th percentile of z + R minus 1st percentile of z - R over all DEM particles";
  j["bottom_start_m"] = bottom0_;
  j["bottom_end_m"] = bottom;
  j["shrinkage"] = (h0_ - h) / h0_;
  j["phi_start"] = solid_volume_ / (area_ * h0_);
  j["phi_end"] = solid_volume_ / (area_ * h);
  j["delta_phi"] = solid_volume_ / (area_ * h) - solid_volume_ / (area_ * h0_);
  if (!p.empty()) {
    std::vector<double> outer, inner, all;
    const int mid = bins_ / 2;
    for (std::size_t k = 0; k < p.size(); ++k) {
      const double d = polar_angle_deg(p[k]) - theta0_[k];
      all.push_back(d);
      if (bin_[k] == 0 || bin_[k] == bins_ - 1) outer.push_back(d);
      if (bins_ >= 3 && std::abs(bin_[k] - mid) <= 1 && bin_[k] != 0 && bin_[k] != bins_ - 1) inner.push_back(d);
    }
    j["delta_theta_deg"] = {{"outer", box_stats(outer)}, {"inner", box_stats(inner)}, {"all", box_stats(all)}};
  }
  return j;
}

void DryingDiagnostics::save(Blob& b) const {
  b.put(bins_);
  b.put(bin_);
  b.put(theta0_);
  b.put(solid_volume_); b.put(area_); b.put(h0_); b.put(bottom0_);
  b.put(axx0_);
}

void DryingDiagnostics::load(BlobReader& r) {
  r.expect(bins_, "diagnostics.bins");
  r.get(bin_);
  r.get(theta0_);
  r.get(solid_volume_); r.get(area_); r.get(h0_); r.get(bottom0_);
  r.get(axx0_);
}

}  // namespace drydem
