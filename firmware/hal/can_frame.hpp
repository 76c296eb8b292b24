// A classical CAN 2.0A data frame as the firmware sees it: 11-bit identifier, 0..8 data bytes.
#pragma once

#include <cstddef>
#include <cstdint>

namespace trunk::fw {

constexpr uint32_t kCanStandardIdMax = 0x7FFu;  // 11-bit identifiers only (CAN 2.0A)
constexpr uint8_t kCanMaxDlc = 8u;               // classical CAN: at most 8 data bytes

struct CanFrame {
  uint32_t id = 0;
  uint8_t dlc = 0;
  uint8_t data[8] = {};
};

// A frame that can legally be put on a classical 2.0A bus. Receivers must not assume it: a
// driver or a test may hand over anything, so every consumer checks what it relies on.
constexpr bool is_valid_frame(const CanFrame& frame) {
  return frame.id <= kCanStandardIdMax && frame.dlc <= kCanMaxDlc;
}

}  // namespace trunk::fw
