#include "trajectory_hash.hpp"

#include <algorithm>
#include <cstring>

namespace trunk::sim {

void TrajectoryHasher::add_sample(const double* values, size_t n) {
  static_assert(sizeof(double) == 8, "binary64 doubles expected");
  // Up to this many values per SHA-256 update: a whole sample of the robot's trunks in one call.
  constexpr size_t kValuesPerUpdate = 32;
  uint8_t bytes[8 * kValuesPerUpdate];
  for (size_t first = 0; first < n; first += kValuesPerUpdate) {
    const size_t count = std::min(kValuesPerUpdate, n - first);
    for (size_t i = 0; i < count; ++i) {
      uint64_t bits;
      std::memcpy(&bits, &values[first + i], 8);
      for (size_t b = 0; b < 8; ++b) bytes[8 * i + b] = static_cast<uint8_t>(bits >> (8 * b));  // little-endian
    }
    sha_.update(bytes, 8 * count);
  }
  ++samples_;
}

}  // namespace trunk::sim
