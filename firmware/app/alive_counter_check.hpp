// The sequence check of a frame that carries a 4-bit alive counter but no CRC (HIP_FB: its 8 bytes are
// full at the ranges the protocol requires). The E2E receiver's rules without the CRC:
//   first frame after construction            -> accepted
//   delta = (counter - last) mod 16 == 0       -> rejected (repeated: a duplicate or a replay)
//   delta 1..max_delta                          -> accepted (delta - 1 frames lost)
//   delta > max_delta                           -> rejected (out of sequence: reordered, replayed, or
//                                                 a long gap); the check resynchronises on it, so the
//                                                 next frame in sequence is accepted again
// No heap, no exceptions.
#pragma once

#include <cstdint>

namespace trunk::fw {

class AliveCounterCheck {
 public:
  static constexpr uint8_t kModulo = 16;
  explicit AliveCounterCheck(uint8_t max_delta) : max_delta_(max_delta) {}

  bool accept(uint8_t counter) {
    counter = static_cast<uint8_t>(counter % kModulo);
    if (!have_last_) {
      have_last_ = true;
      last_ = counter;
      return true;
    }
    const auto delta = static_cast<uint8_t>((counter + kModulo - last_) % kModulo);
    if (delta == 0) return false;
    last_ = counter;
    return delta <= max_delta_;
  }

 private:
  uint8_t max_delta_;
  uint8_t last_ = 0;
  bool have_last_ = false;
};

}  // namespace trunk::fw
