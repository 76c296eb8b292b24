// End-to-end protection of the command frames (HOST_CMD, HIP_CMD, WINCH_CMD) and WINCH_FB, in the manner of the
// AUTOSAR E2E profile 1.
//
// Layout of a protected payload of dlc bytes (2 <= dlc <= 8):
//   byte 0           CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF, not reflected) over
//                    [data_id & 0xFF, data_id >> 8, payload[1], ..., payload[dlc-1]]
//   byte 1 bits 0..3 alive counter, 0..15, +1 per frame sent, wraps 15 -> 0
// The data id is per frame (DBC attribute E2EDataId) and never sent: a frame of another stream, or of a
// wrongly configured sender, fails the CRC.
//
// Receiver: delta = (counter - last counter) mod 16
//   first frame after construction/reset -> Initial        (accepted)
//   delta 0                              -> Repeated       (rejected)
//   delta 1                              -> Ok             (accepted)
//   delta 2..max_delta                   -> OkSomeLost     (accepted: max_delta - 1 frames lost)
//   delta > max_delta                    -> WrongSequence  (rejected; the receiver resynchronises on it,
//                                                           so the next frame in sequence is Ok again)
//   wrong length / CRC                   -> WrongLength / BadCrc (rejected; state untouched)
//
// Firmware-safe: no heap, no exceptions, no RTTI.
#pragma once

#include <cstddef>
#include <cstdint>

namespace trunk::can {

inline constexpr uint8_t kE2ECounterModulo = 16;
inline constexpr uint8_t kE2EMinDlc = 2;  // CRC byte + counter byte
inline constexpr uint8_t kE2EMaxDlc = 8;  // classical CAN
inline constexpr uint8_t kE2EMaxDeltaLimit = kE2ECounterModulo - 2;  // 14: a larger tolerance can't tell lost from repeated

// CRC-8 SAE J1850 of n bytes (data may be nullptr only if n == 0). Check value of "123456789": 0x4B.
uint8_t crc8_sae_j1850(const uint8_t* data, size_t n);

// The E2E CRC of a payload of dlc bytes (byte 0, the CRC itself, is not covered).
// Precondition: payload holds dlc bytes; dlc 0 or 1 covers the data id only.
uint8_t e2e_crc(uint16_t data_id, const uint8_t* payload, uint8_t dlc);

// Writes counter mod 16 into the low nibble of payload[1] (the high nibble is left as it is: it carries
// signals) and then the CRC into payload[0]. Returns false and leaves the payload untouched if
// payload is nullptr or dlc is outside 2..8.
bool e2e_protect(uint16_t data_id, uint8_t* payload, uint8_t dlc, uint8_t counter);

inline constexpr uint8_t e2e_counter(const uint8_t* payload) { return static_cast<uint8_t>(payload[1] & 0x0Fu); }

enum class E2EStatus : uint8_t { Ok, OkSomeLost, Repeated, WrongSequence, BadCrc, WrongLength, Initial };

inline constexpr bool e2e_accepted(E2EStatus s) {
  return s == E2EStatus::Ok || s == E2EStatus::OkSomeLost || s == E2EStatus::Initial;
}

const char* to_string(E2EStatus s);

class E2EReceiver {
 public:
  // dlc: the frame's length (2..8); max_delta: largest accepted counter step (1..14).
  // An invalid configuration (see config_valid()) makes check() reject every frame (WrongLength for a bad
  // dlc, WrongSequence for a bad max_delta): fail safe rather than accept unchecked frames.
  E2EReceiver(uint16_t data_id, uint8_t dlc, uint8_t max_delta);

  E2EStatus check(const uint8_t* payload, uint8_t dlc);
  void reset();

  bool config_valid() const;
  uint16_t data_id() const { return data_id_; }
  uint8_t dlc() const { return dlc_; }
  uint8_t max_delta() const { return max_delta_; }

 private:
  uint16_t data_id_;
  uint8_t dlc_;
  uint8_t max_delta_;
  uint8_t last_counter_ = 0;
  bool have_last_ = false;
};

}  // namespace trunk::can
