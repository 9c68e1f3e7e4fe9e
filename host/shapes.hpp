// drydem host: rigid-body shapes (platelets) made of DEM particles.
#pragma once
#include <array>
#include <string>
#include <vector>

namespace drydem {

// Constituent offsets in the body's principal frame (SI), mass and principal inertia.
struct Shape {
  std::string name;
  std::vector<double> ox, oy, oz, radius;
  double mass = 0;                        // kg
  std::array<double, 3> inertia{};        // principal moments about body x, y, z, kg m^2
  double diameter = 0, thickness = 0;     // of the disc the mass model uses (platelets), m
  std::size_t size() const { return ox.size(); }
  double volume(double density) const { return mass / density; }
};

// A flat disc cut from a hexagonal lattice of touching DEM particles of radius R:
// `layers` lattice layers (thickness t = 2 R layers), diameter D = aspect_ratio * t, every
// constituent centre within D/2 - R of the axis. Normal along body z; p = R(q) e_x lies in
// the plane. Mass and inertia are those of the solid disc (MODEL.md section 1):
//   m = rho pi D^2 t / 4,  I_z = m D^2 / 8,  I_x = I_y = m (3 D^2 / 4 + t^2) / 12.
Shape make_platelet(double aspect_ratio, int layers, double R, double density);

// A shape from a CSV of body-frame offsets (columns x, y, z, radius). Mass and inertia are
// those of the constituent spheres (solid spheres, parallel-axis theorem); the offsets are
// moved to the centre of mass and rotated into the principal frame.
Shape read_shape_csv(const std::string& path, double density);
Shape shape_from_spheres(std::vector<double> x, std::vector<double> y, std::vector<double> z,
                         std::vector<double> radius, double density, const std::string& name);

}  // namespace drydem
