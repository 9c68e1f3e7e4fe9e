// Max reductions over non-negative Reals as integers. IEEE 754 orders non-negative values as
// their bit patterns read as signed integers of the same width, and an integer max reduction
// vectorizes where clang 19 does not vectorize a floating-point one (without fast-math). A NaN
// (or a negative) maps to 0, so it is passed over, as `x > m ? x : m` passes it over.
#pragma once
#include <cstdint>
#include <cstring>
#include <type_traits>
#include "drydem/offload.hpp"
#include "drydem/types.hpp"

namespace drydem {

using RealKey = std::conditional_t<sizeof(Real) == 8, std::int64_t, std::int32_t>;

DRYDEM_INLINE RealKey max_key(Real x) {
  RealKey k;
  std::memcpy(&k, &x, sizeof k);
  return x >= Real(0) ? k : RealKey(0);
}

DRYDEM_INLINE Real from_max_key(RealKey k) {
  Real x;
  std::memcpy(&x, &k, sizeof x);
  return x;
}

}  // namespace drydem
