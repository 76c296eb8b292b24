#include "hal/slcan.hpp"

namespace trunk::fw {
namespace {

constexpr char kHexDigits[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

size_t slcan_encode(const CanFrame& frame, char* out) {
  if (!is_valid_frame(frame)) return 0;
  size_t n = 0;
  out[n++] = 't';
  out[n++] = kHexDigits[(frame.id >> 8) & 0xFu];
  out[n++] = kHexDigits[(frame.id >> 4) & 0xFu];
  out[n++] = kHexDigits[frame.id & 0xFu];
  out[n++] = static_cast<char>('0' + frame.dlc);
  for (uint8_t i = 0; i < frame.dlc; ++i) {
    out[n++] = kHexDigits[frame.data[i] >> 4];
    out[n++] = kHexDigits[frame.data[i] & 0xFu];
  }
  out[n++] = kSlcanEnd;
  return n;
}

bool slcan_parse_frame(const char* line, size_t length, CanFrame& out) {
  if (length < 5 || line[0] != 't') return false;
  uint32_t id = 0;
  for (size_t i = 1; i <= 3; ++i) {
    const int v = hex_value(line[i]);
    if (v < 0) return false;
    id = (id << 4) | static_cast<uint32_t>(v);
  }
  const int dlc = line[4] - '0';
  if (dlc < 0 || dlc > kCanMaxDlc || id > kCanStandardIdMax) return false;
  if (length != 5 + 2 * static_cast<size_t>(dlc)) return false;
  CanFrame f{};
  f.id = id;
  f.dlc = static_cast<uint8_t>(dlc);
  for (int i = 0; i < dlc; ++i) {
    const int hi = hex_value(line[5 + 2 * i]);
    const int lo = hex_value(line[6 + 2 * i]);
    if (hi < 0 || lo < 0) return false;
    f.data[i] = static_cast<uint8_t>((hi << 4) | lo);
  }
  out = f;
  return true;
}

}  // namespace trunk::fw
