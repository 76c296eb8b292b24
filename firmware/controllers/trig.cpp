#include "controllers/trig.hpp"

#include <cstdint>
#include <limits>

namespace trunk::fw {
namespace {

constexpr float kTwoOverPi = 0x1.45f306p-1f;
// π/2 = kPio2Part1 + kPio2Part2 + kPio2Part3 + kPio2Part4 + 2.0e-21; parts 1-3 have 12 significant bits.
constexpr float kPio2Part1 = 0x1.922p+0f;
constexpr float kPio2Part2 = -0x1.2aep-18f;
constexpr float kPio2Part3 = -0x1.deap-31f;
constexpr float kPio2Part4 = 0x1.184698p-44f;

// Cephes sinf / cosf kernels on [-π/4, π/4].
constexpr float kSin3 = -1.9515295891e-4f;
constexpr float kSin2 = 8.3321608736e-3f;
constexpr float kSin1 = -1.6666654611e-1f;
constexpr float kCos3 = 2.443315711809948e-5f;
constexpr float kCos2 = -1.388731625493765e-3f;
constexpr float kCos1 = 4.166664568298827e-2f;

float sin_kernel(float r) {
  const float z = r * r;
  return ((kSin3 * z + kSin2) * z + kSin1) * z * r + r;
}

float cos_kernel(float r) {
  const float z = r * r;
  return ((kCos3 * z + kCos2) * z + kCos1) * z * z - 0.5f * z + 1.0f;
}

struct Reduced {
  float r_rad;         // x - k·π/2, in [-π/4, π/4] (up to rounding)
  uint32_t quadrant;   // k mod 4
};

// False for |x| > kTrigMaxArg_rad and for NaN.
bool reduce(float x_rad, Reduced& out) {
  if (!(x_rad <= kTrigMaxArg_rad && x_rad >= -kTrigMaxArg_rad)) return false;
  const float k_real = x_rad * kTwoOverPi;
  const int32_t k = static_cast<int32_t>(k_real >= 0.0f ? k_real + 0.5f : k_real - 0.5f);
  float r = x_rad;  // k = 0: x itself
  if (k != 0) {
    const float kf = static_cast<float>(k);
    r = x_rad - kf * kPio2Part1;  // exact (Sterbenz: x is within a factor 2 of k·part 1)
    r = r - kf * kPio2Part2;
    r = r - kf * kPio2Part3;
    r = r - kf * kPio2Part4;
  }
  out.r_rad = r;
  out.quadrant = static_cast<uint32_t>(k) & 3u;
  return true;
}

}  // namespace

float sin_f32(float x_rad) {
  if (x_rad == 0.0f) return x_rad;  // ±0 keeps its sign
  Reduced red{};
  if (!reduce(x_rad, red)) return std::numeric_limits<float>::quiet_NaN();
  switch (red.quadrant) {
    case 0u: return sin_kernel(red.r_rad);
    case 1u: return cos_kernel(red.r_rad);
    case 2u: return -sin_kernel(red.r_rad);
    default: return -cos_kernel(red.r_rad);
  }
}

float cos_f32(float x_rad) {
  Reduced red{};
  if (!reduce(x_rad, red)) return std::numeric_limits<float>::quiet_NaN();
  switch (red.quadrant) {
    case 0u: return cos_kernel(red.r_rad);
    case 1u: return -sin_kernel(red.r_rad);
    case 2u: return -cos_kernel(red.r_rad);
    default: return sin_kernel(red.r_rad);
  }
}

}  // namespace trunk::fw
