// The project's mathematical constants, defined once. kPi is double; kernels take Real(kPi),
// so a float build rounds it once, as before.
#pragma once

namespace drydem {

inline constexpr double kPi = 3.14159265358979323846;

}  // namespace drydem
