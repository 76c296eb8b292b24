// The serial-line CAN protocol (SLCAN, Lawicel; what CANable-style USB adapters speak and python-can's
// `slcan` interface drives), the subset a CAN port over a UART needs. One line per frame or command,
// ended by CR; the same code on the target (firmware/arm's UART port) and the host (sim/pil).
//
//   tIIILDD..\r   a standard data frame: 3 hex digits of id (<= 7FF), the DLC digit 0..8, 2·DLC hex digits
//   O C S0..S8 V N F   open, close, bit rate, version, serial number, status flags (answered, see below)
//   H\r           this project's extension: end the session (the PIL image reports and halts)
// Answers: CR for a command done, BEL (0x07) for one refused; frames are not acknowledged (auto-poll:
// received frames are sent as they come, as CANable does).
//
// No heap, no exceptions: part of the MCU core.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/can_frame.hpp"

namespace trunk::fw {

inline constexpr size_t kSlcanMaxLine = 1 + 3 + 1 + 2 * kCanMaxDlc + 1;  // 't', id, dlc, data, CR
inline constexpr char kSlcanEnd = '\r';
inline constexpr char kSlcanRefused = '\a';

// Writes the frame's line (CR included) into out[0..kSlcanMaxLine); returns its length, 0 for a frame
// that is not a valid 2.0A data frame.
size_t slcan_encode(const CanFrame& frame, char* out);

// Parses one 't' line (without its CR). False for anything else or a malformed line (wrong length,
// a non-hex digit, id > 7FF, DLC > 8).
bool slcan_parse_frame(const char* line, size_t length, CanFrame& out);

}  // namespace trunk::fw
