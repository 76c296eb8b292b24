#pragma once
// Calibration of the trunk: string tension T [N] -> trunk-joint stiffness K [N·m/rad]
// (model.md: "a monotonic calibration table, default linear from 0 N -> 100 N·m/rad to
// 2000 N -> 5000 N·m/rad").
//
//   K(T) = K_i + (K_{i+1} − K_i)·(T − T_i)/(T_{i+1} − T_i)   for T_i ≤ T ≤ T_{i+1}
//   K(T) = K_0 for T < T_0,  K_n for T > T_n                  (the table's physical ends)
//   T(K) = the inverse, on [K_0, K_n] only (OutOfRange outside: a stiffness the trunk cannot reach)
//
// A table has kMinPoints..kMaxPoints points, every value finite, 0 ≤ T_i ≤ kTensionMax_N, K_i ≥ 0,
// and T and K both strictly increasing. Fixed capacity, no heap. Default-constructed = the
// article default table (article_constants.hpp).

#include <cstddef>
#include <cstdint>

namespace trunk::fw {

enum class CalibrationStatus : uint8_t {
  Ok,
  TooFewPoints,   // n < kMinPoints
  TooManyPoints,  // n > kMaxPoints
  NotMonotonic,   // T or K not strictly increasing (duplicates included)
  NotFinite,      // a NaN/inf value, or a null pointer given with n > 0
  OutOfRange,     // set(): T outside [0, kTensionMax_N] or K < 0; lookups: outside the table
};

const char* to_string(CalibrationStatus status);

class CalibrationTable {
 public:
  static constexpr std::size_t kMinPoints = 2;
  static constexpr std::size_t kMaxPoints = 16;

  CalibrationTable();  // the article default table

  // Checks without changing anything; the same checks set() makes, in this order:
  // count, pointers and finiteness, range, strict monotonicity.
  static CalibrationStatus validate(const float* tension_N, const float* stiffness_Nm_per_rad,
                                    std::size_t n);

  // Replaces the table if validate() is Ok; otherwise returns its status and keeps the old table.
  CalibrationStatus set(const float* tension_N, const float* stiffness_Nm_per_rad, std::size_t n);

  // K(T), clamped to the table's ends. NaN -> K_0 (detect it with the status overload).
  float stiffness_from_tension(float tension_N) const;
  // The same value in stiffness_out; status Ok inside [T_0, T_n], OutOfRange when clamped
  // (±inf included), NotFinite for NaN (stiffness_out = K_0).
  CalibrationStatus stiffness_from_tension(float tension_N, float& stiffness_out) const;

  // T(K). Ok: tension_N_out = T(K). OutOfRange (K outside [K_0, K_n], ±inf included):
  // tension_N_out = the nearer end's tension. NotFinite (NaN): tension_N_out = T_n, the stiffest
  // entry (the firmware's safe state is a stiff trunk). The caller decides whether to use it.
  CalibrationStatus tension_for_stiffness(float stiffness_Nm_per_rad, float& tension_N_out) const;

  float min_stiffness() const { return stiffness_[0]; }
  float max_stiffness() const { return stiffness_[size_ - 1]; }
  float min_tension() const { return tension_[0]; }
  float max_tension() const { return tension_[size_ - 1]; }

  std::size_t size() const { return size_; }
  float tension_at(std::size_t i) const { return i < size_ ? tension_[i] : 0.0f; }
  float stiffness_at(std::size_t i) const { return i < size_ ? stiffness_[i] : 0.0f; }

 private:
  float tension_[kMaxPoints] = {};
  float stiffness_[kMaxPoints] = {};
  std::size_t size_ = 0;
};

}  // namespace trunk::fw
