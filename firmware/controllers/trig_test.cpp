#include "controllers/trig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>

namespace trunk::fw {
namespace {

// The unit in the last place of a float of magnitude |v| (subnormal spacing below 2^-126).
double ulp_of(double v) {
  const float a = std::fabs(static_cast<float>(v));
  if (a < 0x1p-126f) return 0x1p-149;
  int exponent = 0;
  std::frexp(a, &exponent);
  return std::ldexp(1.0, exponent - 24);
}

// Error of `got` in ulp of the exact value (glibc's double sin/cos of the same float argument,
// accurate to far below a float ulp).
double error_ulp(float got, double exact) { return std::fabs(static_cast<double>(got) - exact) / ulp_of(exact); }

struct SweepResult {
  double worst_sin_ulp = 0.0;
  double worst_cos_ulp = 0.0;
  double worst_vs_libm_ulp = 0.0;  // against glibc's sinf/cosf
  uint64_t points = 0;
};

// Every `stride`-th float in [lo, hi] (lo >= 0), and its negative.
SweepResult sweep(float lo, float hi, uint32_t stride) {
  SweepResult out;
  uint32_t b = 0;
  uint32_t end = 0;
  std::memcpy(&b, &lo, sizeof b);
  std::memcpy(&end, &hi, sizeof end);
  for (; b <= end; b += stride) {
    float x = 0.0f;
    std::memcpy(&x, &b, sizeof x);
    for (const float arg : {x, -x}) {
      const double s = std::sin(static_cast<double>(arg));
      const double c = std::cos(static_cast<double>(arg));
      const float fs = sin_f32(arg);
      const float fc = cos_f32(arg);
      out.worst_sin_ulp = std::fmax(out.worst_sin_ulp, error_ulp(fs, s));
      out.worst_cos_ulp = std::fmax(out.worst_cos_ulp, error_ulp(fc, c));
      out.worst_vs_libm_ulp = std::fmax(out.worst_vs_libm_ulp, std::fabs(fs - std::sin(arg)) / ulp_of(s));
      out.worst_vs_libm_ulp = std::fmax(out.worst_vs_libm_ulp, std::fabs(fc - std::cos(arg)) / ulp_of(c));
      ++out.points;
    }
  }
  return out;
}

TEST(Trig, WithinTheStatedUlpBoundOverTheWholeDomain) {
  // About 4.7 million arguments spread over every binade from 2^-149 to kTrigMaxArg_rad.
  const SweepResult r = sweep(0.0f, kTrigMaxArg_rad, 449u);
  EXPECT_GT(r.points, 4000000u);
  EXPECT_LE(r.worst_sin_ulp, kTrigMaxErrorUlp);
  EXPECT_LE(r.worst_cos_ulp, kTrigMaxErrorUlp);
  // glibc's own error is below 1 ulp, so the two differ by less than the bound plus one.
  EXPECT_LE(r.worst_vs_libm_ulp, kTrigMaxErrorUlp + 1.0f);
  RecordProperty("worst_sin_ulp", std::to_string(r.worst_sin_ulp));
  RecordProperty("worst_cos_ulp", std::to_string(r.worst_cos_ulp));
}

TEST(Trig, DenseOverTheControllersRangeZeroToPi) {
  // The controllers call sin on [0, π]: every 17th float from 2^-20 up (about 1.1e7 arguments with their negatives).
  const SweepResult r = sweep(0x1p-20f, 3.14159275f, 17u);
  EXPECT_LE(r.worst_sin_ulp, kTrigMaxErrorUlp);
  EXPECT_LE(r.worst_cos_ulp, kTrigMaxErrorUlp);
}

TEST(Trig, ExactValuesAndSymmetry) {
  EXPECT_EQ(sin_f32(0.0f), 0.0f);
  EXPECT_TRUE(std::signbit(sin_f32(-0.0f)));
  EXPECT_EQ(cos_f32(0.0f), 1.0f);
  EXPECT_EQ(sin_f32(1e-30f), 1e-30f);  // sin x = x below float resolution
  for (const float x : {0.1f, 0.7853981f, 1.5707963f, 2.5f, 3.1415927f, 100.0f, 6000.0f}) {
    EXPECT_EQ(sin_f32(-x), -sin_f32(x)) << x;  // odd
    EXPECT_EQ(cos_f32(-x), cos_f32(x)) << x;   // even
  }
  // sin(float(π)) is tiny, not zero: float(π) - π = +8.74e-8; the reduction keeps it to the ulp.
  EXPECT_NEAR(sin_f32(3.14159274f), -8.742278e-8f, 1e-14f);
}

TEST(Trig, NanOutsideTheDomainAndForNonFinite) {
  EXPECT_TRUE(std::isnan(sin_f32(kTrigMaxArg_rad * 1.01f)));
  EXPECT_TRUE(std::isnan(cos_f32(-kTrigMaxArg_rad * 1.01f)));
  EXPECT_TRUE(std::isnan(sin_f32(INFINITY)));
  EXPECT_TRUE(std::isnan(cos_f32(-INFINITY)));
  EXPECT_TRUE(std::isnan(sin_f32(NAN)));
  EXPECT_FALSE(std::isnan(sin_f32(kTrigMaxArg_rad)));
  EXPECT_FALSE(std::isnan(cos_f32(-kTrigMaxArg_rad)));
}

}  // namespace
}  // namespace trunk::fw
