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
#include "drydem/offload.hpp"
#include "drydem/types.hpp"

namespace drydem {
namespace expdetail {

// (e^r - 1 - r) / r^2 = sum_{n = 2}^{13} r^(n - 2) / n!, by Horner's rule.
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

constexpr double kLog2e = 1.4426950408889634;
constexpr double kLn2Hi = 6.93147180369123816490e-01;   // ln 2's leading 32 bits
constexpr double kLn2Lo = 1.90821492927058770002e-10;   // ln 2 - kLn2Hi
constexpr double kShift = 6755399441055744.0;            // 1.5 * 2^52: adding it rounds to an integer
constexpr std::uint64_t kShiftBits = 0x4338000000000000;  // its bits (a constant: the device takes no address)
constexpr double kMinNormalLog = -708.3964185322641;     // ln(2^-1022)
constexpr double kHalfLn2 = 0.34657359027997264;

}  // namespace expdetail

DRYDEM_INLINE double exp_nonpositive(double x) {
  using namespace expdetail;
  const double t = std::fma(x, kLog2e, kShift);   // k in the low bits of t's significand
  const double k = t - kShift;
  double r = std::fma(-k, kLn2Hi, x);
  r = std::fma(-k, kLn2Lo, r);
  const double er = std::fma(std::fma(taylor_exp(r), r, 1.0), r, 1.0);
  std::uint64_t tb;   // unsigned: a wrap, not an overflow, where x is below the cut
  std::memcpy(&tb, &t, sizeof tb);
  const std::uint64_t bits = (tb - kShiftBits + 1023) << 52;   // 2^k, k >= -1022 here
  double scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return x < kMinNormalLog ? 0.0 : er * scale;
}

DRYDEM_INLINE double expm1_nonpositive(double x) {
  using namespace expdetail;
  const double series = std::fma(taylor_exp(x) * x, x, x);
  return x >= -kHalfLn2 ? series : exp_nonpositive(x) - 1.0;
}

// The same in float (a float build's kernels): the series to r^7, the cut at ln(2^-126).
namespace expdetail {
DRYDEM_INLINE float taylor_exp(float r) {
  float p = 1.0f / 5040.0f;
  p = std::fma(p, r, 1.0f / 720.0f);
  p = std::fma(p, r, 1.0f / 120.0f);
  p = std::fma(p, r, 1.0f / 24.0f);
  p = std::fma(p, r, 1.0f / 6.0f);
  p = std::fma(p, r, 0.5f);
  return p;
}
constexpr float kLog2eF = 1.44269504f;
constexpr float kLn2HiF = 0.693145751953125f;       // ln 2's leading 16 bits
constexpr float kLn2LoF = 1.42860682030941723e-6f;  // ln 2 - kLn2HiF
constexpr float kShiftF = 12582912.0f;              // 1.5 * 2^23
constexpr std::uint32_t kShiftBitsF = 0x4b400000;
constexpr float kMinNormalLogF = -87.3365447505531f;   // ln(2^-126)
}  // namespace expdetail

DRYDEM_INLINE float exp_nonpositive(float x) {
  using namespace expdetail;
  const float t = std::fma(x, kLog2eF, kShiftF);
  const float k = t - kShiftF;
  float r = std::fma(-k, kLn2HiF, x);
  r = std::fma(-k, kLn2LoF, r);
  const float er = std::fma(std::fma(taylor_exp(r), r, 1.0f), r, 1.0f);
  std::uint32_t tb;
  std::memcpy(&tb, &t, sizeof tb);
  const std::uint32_t bits = (tb - kShiftBitsF + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return x < kMinNormalLogF ? 0.0f : er * scale;
}

DRYDEM_INLINE float expm1_nonpositive(float x) {
  using namespace expdetail;
  const float series = std::fma(taylor_exp(x) * x, x, x);
  return x >= -float(kHalfLn2) ? series : exp_nonpositive(x) - 1.0f;
}

}  // namespace drydem
