// e^x and e^x - 1 for x <= 0, written out so that they inline: no call in the pair loop (a
// call makes the loop save every live vector register around it) and a vector form for the
// drag kick's `omp simd` loop. The kernels need only x <= 0 (the bridge's -delta/lambda, the
// drag's -h/tau).
//
// e^x = 2^k e^r with k = round(x / ln 2) and r = x - k ln 2, |r| <= ln(2)/2: ln 2 in two
// parts (Cody and Waite) so that r keeps its low bits, e^r from its Taylor series to r^13
// (the first term left out is below 5e-18 relative), 2^k put into the exponent's bits.
// e^x - 1 takes the series directly where |x| <= ln(2)/2, where e^x - 1 would cancel, and
// e^x - 1 beyond, where e^x <= 0.71 and the subtraction is exact.
// Error, against a long-double reference (tests/test_unit.cpp, Exp.*): under 1 ulp for e^x,
// under 2 ulp for e^x - 1, in double and in float. Below ln of the smallest normal number
// (x < -708.396 in double, -87.337 in float), where e^x is subnormal, e^x is 0 and e^x - 1 is
// -1. A NaN gives a NaN.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include "drydem/offload.hpp"
#include "drydem/types.hpp"

namespace drydem {
namespace expdetail {

// (e^r - 1 - r) / r^2 = sum_{n = 2}^{N} r^(n - 2) / n!, by Horner's rule: N = 13 in double,
// 7 in float.
DRYDEM_INLINE double taylor_exp(double r) {
  double p = 1.0 / 6227020800.0;           // 1/13!
  p = std::fma(p, r, 1.0 / 479001600.0);   // 1/12!
  p = std::fma(p, r, 1.0 / 39916800.0);
  p = std::fma(p, r, 1.0 / 3628800.0);
  p = std::fma(p, r, 1.0 / 362880.0);
  p = std::fma(p, r, 1.0 / 40320.0);
  p = std::fma(p, r, 1.0 / 5040.0);
  p = std::fma(p, r, 1.0 / 720.0);
  p = std::fma(p, r, 1.0 / 120.0);
  p = std::fma(p, r, 1.0 / 24.0);
  p = std::fma(p, r, 1.0 / 6.0);
  p = std::fma(p, r, 0.5);
  return p;
}

DRYDEM_INLINE float taylor_exp(float r) {
  float p = 1.0f / 5040.0f;
  p = std::fma(p, r, 1.0f / 720.0f);
  p = std::fma(p, r, 1.0f / 120.0f);
  p = std::fma(p, r, 1.0f / 24.0f);
  p = std::fma(p, r, 1.0f / 6.0f);
  p = std::fma(p, r, 0.5f);
  return p;
}

// One body for both precisions. The constants are local constexpr values, not static members
// (the device takes no address of a host constant); a float constant is written as a float
// literal, so its value is the literal's, not a double rounded to float.
template <class T>
DRYDEM_INLINE T exp_nonpositive(T x) {
  constexpr bool kDouble = sizeof(T) == 8;
  using Bits = std::conditional_t<kDouble, std::uint64_t, std::uint32_t>;   // unsigned: a wrap, not an overflow, below the cut
  constexpr T kLog2e = kDouble ? T(1.4426950408889634) : T(1.44269504f);
  // ln 2 in two parts (Cody and Waite): its leading 32 bits (16 in float) and the rest.
  constexpr T kLn2Hi = kDouble ? T(6.93147180369123816490e-01) : T(0.693145751953125f);
  constexpr T kLn2Lo = kDouble ? T(1.90821492927058770002e-10) : T(1.42860682030941723e-6f);
  constexpr T kShift = kDouble ? T(6755399441055744.0) : T(12582912.0f);   // 1.5 * 2^52 (2^23): adding it rounds to an integer
  constexpr Bits kShiftBits = kDouble ? Bits(0x4338000000000000ull) : Bits(0x4b400000u);   // its bits
  constexpr Bits kBias = kDouble ? 1023 : 127;
  constexpr int kMantissa = kDouble ? 52 : 23;
  constexpr T kMinNormalLog = kDouble ? T(-708.3964185322641) : T(-87.3365447505531f);   // ln of the smallest normal
  const T t = std::fma(x, kLog2e, kShift);   // k in the low bits of t's significand
  const T k = t - kShift;
  T r = std::fma(-k, kLn2Hi, x);
  r = std::fma(-k, kLn2Lo, r);
  const T er = std::fma(std::fma(taylor_exp(r), r, T(1)), r, T(1));
  Bits tb;
  std::memcpy(&tb, &t, sizeof tb);
  const Bits bits = (tb - kShiftBits + kBias) << kMantissa;   // 2^k, k at or above the smallest normal's here
  T scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return x < kMinNormalLog ? T(0) : er * scale;
}

template <class T>
DRYDEM_INLINE T expm1_nonpositive(T x) {
  constexpr T kHalfLn2 = T(0.34657359027997264);
  const T series = std::fma(taylor_exp(x) * x, x, x);
  return x >= -kHalfLn2 ? series : exp_nonpositive(x) - T(1);
}

}  // namespace expdetail

DRYDEM_INLINE double exp_nonpositive(double x) { return expdetail::exp_nonpositive(x); }
DRYDEM_INLINE float exp_nonpositive(float x) { return expdetail::exp_nonpositive(x); }
DRYDEM_INLINE double expm1_nonpositive(double x) { return expdetail::expm1_nonpositive(x); }
DRYDEM_INLINE float expm1_nonpositive(float x) { return expdetail::expm1_nonpositive(x); }

}  // namespace drydem
