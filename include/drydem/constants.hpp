// The project's mathematical constants, defined once. kPi is double; kernels take Real(kPi),
// so a float build rounds it once, as before.
#pragma once

namespace drydem {

inline constexpr double kPi = 3.14159265358979323846;

// The volume and the mass of a sphere of radius R (density rho), in double, evaluated in one
// order everywhere: 4/3 pi R^3 and 4/3 pi rho R^3.
inline constexpr double sphere_volume(double R) { return 4.0 / 3.0 * kPi * R * R * R; }
inline constexpr double sphere_mass(double rho, double R) { return 4.0 / 3.0 * kPi * rho * R * R * R; }

}  // namespace drydem
