#include "controllers/calibration_table.hpp"

#include <cmath>

#include "controllers/article_constants.hpp"

namespace trunk::fw {

namespace {

// Linear interpolation on one segment; frac in [0, 1], exact at frac = 0.
float lerp(float y0, float y1, float frac) { return y0 + (y1 - y0) * frac; }

}  // namespace

const char* to_string(CalibrationStatus status) {
  switch (status) {
    case CalibrationStatus::Ok:
      return "Ok";
    case CalibrationStatus::TooFewPoints:
      return "TooFewPoints";
    case CalibrationStatus::TooManyPoints:
      return "TooManyPoints";
    case CalibrationStatus::NotMonotonic:
      return "NotMonotonic";
    case CalibrationStatus::NotFinite:
      return "NotFinite";
    case CalibrationStatus::OutOfRange:
      return "OutOfRange";
  }
  return "Unknown";
}

CalibrationTable::CalibrationTable() {
  static_assert(kDefaultCalibrationPoints >= kMinPoints && kDefaultCalibrationPoints <= kMaxPoints,
                "default calibration table size");
  for (std::size_t i = 0; i < kDefaultCalibrationPoints; ++i) {
    tension_[i] = kDefaultCalibrationTension_N[i];
    stiffness_[i] = kDefaultCalibrationStiffness_Nm_per_rad[i];
  }
  size_ = kDefaultCalibrationPoints;
}

CalibrationStatus CalibrationTable::validate(const float* tension_N,
                                             const float* stiffness_Nm_per_rad, std::size_t n) {
  if (n < kMinPoints) {
    return CalibrationStatus::TooFewPoints;
  }
  if (n > kMaxPoints) {
    return CalibrationStatus::TooManyPoints;
  }
  if (tension_N == nullptr || stiffness_Nm_per_rad == nullptr) {
    return CalibrationStatus::NotFinite;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(tension_N[i]) || !std::isfinite(stiffness_Nm_per_rad[i])) {
      return CalibrationStatus::NotFinite;
    }
  }
  const float tension_max = static_cast<float>(kTensionMax_N);
  for (std::size_t i = 0; i < n; ++i) {
    if (tension_N[i] < 0.0f || tension_N[i] > tension_max || stiffness_Nm_per_rad[i] < 0.0f) {
      return CalibrationStatus::OutOfRange;
    }
  }
  for (std::size_t i = 1; i < n; ++i) {
    // The differences, not just the order: a segment must have a non-zero float width so the
    // interpolation's division is always by a positive number (also under flush-to-zero).
    if (!(tension_N[i] - tension_N[i - 1] > 0.0f) ||
        !(stiffness_Nm_per_rad[i] - stiffness_Nm_per_rad[i - 1] > 0.0f)) {
      return CalibrationStatus::NotMonotonic;
    }
  }
  return CalibrationStatus::Ok;
}

CalibrationStatus CalibrationTable::set(const float* tension_N, const float* stiffness_Nm_per_rad,
                                        std::size_t n) {
  const CalibrationStatus status = validate(tension_N, stiffness_Nm_per_rad, n);
  if (status != CalibrationStatus::Ok) {
    return status;
  }
  for (std::size_t i = 0; i < n; ++i) {
    tension_[i] = tension_N[i];
    stiffness_[i] = stiffness_Nm_per_rad[i];
  }
  for (std::size_t i = n; i < kMaxPoints; ++i) {
    tension_[i] = 0.0f;
    stiffness_[i] = 0.0f;
  }
  size_ = n;
  return CalibrationStatus::Ok;
}

CalibrationStatus CalibrationTable::stiffness_from_tension(float tension_N,
                                                           float& stiffness_out) const {
  if (std::isnan(tension_N)) {
    stiffness_out = stiffness_[0];
    return CalibrationStatus::NotFinite;
  }
  if (tension_N < tension_[0]) {
    stiffness_out = stiffness_[0];
    return CalibrationStatus::OutOfRange;
  }
  const std::size_t last = size_ - 1;
  if (tension_N > tension_[last]) {
    stiffness_out = stiffness_[last];
    return CalibrationStatus::OutOfRange;
  }
  if (tension_N == tension_[last]) {
    stiffness_out = stiffness_[last];
    return CalibrationStatus::Ok;
  }
  std::size_t i = 0;
  while (i + 1 < last && tension_N >= tension_[i + 1]) {
    ++i;
  }
  const float frac = (tension_N - tension_[i]) / (tension_[i + 1] - tension_[i]);
  stiffness_out = lerp(stiffness_[i], stiffness_[i + 1], frac);
  return CalibrationStatus::Ok;
}

float CalibrationTable::stiffness_from_tension(float tension_N) const {
  float stiffness = stiffness_[0];
  (void)stiffness_from_tension(tension_N, stiffness);
  return stiffness;
}

CalibrationStatus CalibrationTable::tension_for_stiffness(float stiffness_Nm_per_rad,
                                                          float& tension_N_out) const {
  const std::size_t last = size_ - 1;
  if (std::isnan(stiffness_Nm_per_rad)) {
    tension_N_out = tension_[last];
    return CalibrationStatus::NotFinite;
  }
  if (stiffness_Nm_per_rad < stiffness_[0]) {
    tension_N_out = tension_[0];
    return CalibrationStatus::OutOfRange;
  }
  if (stiffness_Nm_per_rad > stiffness_[last]) {
    tension_N_out = tension_[last];
    return CalibrationStatus::OutOfRange;
  }
  if (stiffness_Nm_per_rad == stiffness_[last]) {
    tension_N_out = tension_[last];
    return CalibrationStatus::Ok;
  }
  std::size_t i = 0;
  while (i + 1 < last && stiffness_Nm_per_rad >= stiffness_[i + 1]) {
    ++i;
  }
  const float frac = (stiffness_Nm_per_rad - stiffness_[i]) / (stiffness_[i + 1] - stiffness_[i]);
  tension_N_out = lerp(tension_[i], tension_[i + 1], frac);
  return CalibrationStatus::Ok;
}

}  // namespace trunk::fw
