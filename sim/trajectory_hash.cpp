#include "trajectory_hash.hpp"

#include <cstring>

namespace trunk::sim {

void TrajectoryHasher::add_sample(const double* values, size_t n) {
  static_assert(sizeof(double) == 8, "binary64 doubles expected");
  uint8_t bytes[8];
  for (size_t i = 0; i < n; ++i) {
    uint64_t bits;
    std::memcpy(&bits, &values[i], 8);
    for (int b = 0; b < 8; ++b) bytes[b] = static_cast<uint8_t>(bits >> (8 * b));  // little-endian
    sha_.update(bytes, 8);
  }
  ++samples_;
}

}  // namespace trunk::sim
