// The firmware's own single-precision sine and cosine, so that the controllers compute the same
// bits on every target: newlib's sinf (the MCU) and glibc's (the host) differ in the last bits, and
// the PIL run on the emulated Cortex-M4F must reproduce the SIL trajectory bit for bit.
//
//   sin_f32(x), cos_f32(x)   x in radians, |x| <= kTrigMaxArg_rad; error <= kTrigMaxErrorUlp ulp
//                            against the correctly rounded sin/cos (checked over a dense sweep in
//                            trig_test.cpp); NaN for |x| > kTrigMaxArg_rad, NaN and ±inf.
//
// Method: x = k·π/2 + r with k = nearest(x·2/π) and r by Cody–Waite reduction against π/2 split in
// four floats (the first three with 12 significant bits, so k·part is exact for |k| < 2^12), then
// Cephes's minimax polynomials for sin and cos on [-π/4, π/4], chosen by the quadrant k mod 4.
// Only IEEE single-precision +, -, × in a fixed order: deterministic wherever the compiler neither
// contracts a·b+c into a fused multiply-add nor reorders (-ffp-contract=off, no -ffast-math).
#pragma once

namespace trunk::fw {

// Largest |x| handled: k = nearest(x·2/π) stays below 2^12.
inline constexpr float kTrigMaxArg_rad = 6433.0f;
// Stated accuracy over the domain: |result - exact| / ulp(exact rounded to float) (2.44 measured).
inline constexpr float kTrigMaxErrorUlp = 3.0f;

float sin_f32(float x_rad);
float cos_f32(float x_rad);

}  // namespace trunk::fw
