// The trajectory hash, for bit-for-bit equality checks between runs (SIL, HIL lockstep, repeated runs).
// One sample per control-cycle boundary, from boundary 0 (the state the run starts from) to the current
// one. A sample is these doubles, in this order, each as its 8 IEEE-754 binary64 bytes, little-endian:
//
//   t_s                                  time since the transition start (negative while settling)
//   ankle_x_m, ankle_y_m                 lower body: ankle position
//   lower_body_pitch_rad
//   hip_angle_rad
//   trunk_joint_angle_rad[1..n-1]
//   ankle_vx_m_s, ankle_vy_m_s
//   lower_body_pitch_rate_rad_s
//   hip_velocity_rad_s
//   trunk_joint_velocity_rad_s[1..n-1]
//   tension_N                            string tension
//   hip_torque_Nm                        torque applied over the cycle that ended here (0 at boundary 0)
//
// trajectory_sha256 = lowercase hex SHA-256 of the concatenated samples; a sample has 2*(3 + n) + 3
// doubles for a trunk of n links (17 for models A, B, C; 11 for the rigid trunk).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "sha256.hpp"

namespace trunk::sim {

// Number of doubles per sample for a trunk of n links.
constexpr size_t trajectory_sample_size(size_t trunk_links) { return 2 * (3 + trunk_links) + 3; }

class TrajectoryHasher {
 public:
  void add_sample(const double* values, size_t n);
  void add_sample(const std::vector<double>& values) { add_sample(values.data(), values.size()); }
  std::string hex_digest() const { return sha_.hex_digest(); }
  uint64_t samples() const { return samples_; }

 private:
  Sha256 sha_;
  uint64_t samples_ = 0;
};

}  // namespace trunk::sim
