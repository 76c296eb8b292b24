#include "e2e/e2e.hpp"

namespace trunk::can {
namespace {

constexpr uint8_t kPoly = 0x1D;
constexpr uint8_t kInit = 0xFF;
constexpr uint8_t kXorOut = 0xFF;

struct CrcTable {
  uint8_t v[256];
};

constexpr CrcTable make_table() {
  CrcTable t{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned crc = i;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x80u) ? ((crc << 1) ^ kPoly) : (crc << 1);
      crc &= 0xFFu;
    }
    t.v[i] = static_cast<uint8_t>(crc);
  }
  return t;
}

// Table in flash (const), computed at compile time: 256 bytes for one lookup per byte.
constexpr CrcTable kTable = make_table();

uint8_t crc_update(uint8_t crc, const uint8_t* data, size_t n) {
  for (size_t i = 0; i < n; ++i) crc = kTable.v[crc ^ data[i]];
  return crc;
}

}  // namespace

uint8_t crc8_sae_j1850(const uint8_t* data, size_t n) {
  if (data == nullptr) n = 0;
  return static_cast<uint8_t>(crc_update(kInit, data, n) ^ kXorOut);
}

uint8_t e2e_crc(uint16_t data_id, const uint8_t* payload, uint8_t dlc) {
  const uint8_t id_bytes[2] = {static_cast<uint8_t>(data_id & 0xFFu), static_cast<uint8_t>(data_id >> 8)};
  uint8_t crc = crc_update(kInit, id_bytes, 2);
  if (payload != nullptr && dlc > 1) crc = crc_update(crc, payload + 1, static_cast<size_t>(dlc - 1));
  return static_cast<uint8_t>(crc ^ kXorOut);
}

bool e2e_protect(uint16_t data_id, uint8_t* payload, uint8_t dlc, uint8_t counter) {
  if (payload == nullptr || dlc < kE2EMinDlc || dlc > kE2EMaxDlc) return false;
  payload[1] = static_cast<uint8_t>((payload[1] & 0xF0u) | (counter % kE2ECounterModulo));
  payload[0] = e2e_crc(data_id, payload, dlc);
  return true;
}

const char* to_string(E2EStatus s) {
  switch (s) {
    case E2EStatus::Ok: return "Ok";
    case E2EStatus::OkSomeLost: return "OkSomeLost";
    case E2EStatus::Repeated: return "Repeated";
    case E2EStatus::WrongSequence: return "WrongSequence";
    case E2EStatus::BadCrc: return "BadCrc";
    case E2EStatus::WrongLength: return "WrongLength";
    case E2EStatus::Initial: return "Initial";
  }
  return "?";
}

E2EReceiver::E2EReceiver(uint16_t data_id, uint8_t dlc, uint8_t max_delta)
    : data_id_(data_id), dlc_(dlc), max_delta_(max_delta) {}

bool E2EReceiver::config_valid() const {
  return dlc_ >= kE2EMinDlc && dlc_ <= kE2EMaxDlc && max_delta_ >= 1 && max_delta_ <= kE2EMaxDeltaLimit;
}

void E2EReceiver::reset() {
  have_last_ = false;
  last_counter_ = 0;
}

E2EStatus E2EReceiver::check(const uint8_t* payload, uint8_t dlc) {
  if (payload == nullptr || dlc != dlc_ || dlc_ < kE2EMinDlc || dlc_ > kE2EMaxDlc) return E2EStatus::WrongLength;
  if (max_delta_ < 1 || max_delta_ > kE2EMaxDeltaLimit) return E2EStatus::WrongSequence;
  if (e2e_crc(data_id_, payload, dlc) != payload[0]) return E2EStatus::BadCrc;
  const uint8_t counter = e2e_counter(payload);
  if (!have_last_) {
    have_last_ = true;
    last_counter_ = counter;
    return E2EStatus::Initial;
  }
  const uint8_t delta = static_cast<uint8_t>((counter + kE2ECounterModulo - last_counter_) % kE2ECounterModulo);
  if (delta == 0) return E2EStatus::Repeated;
  last_counter_ = counter;  // Ok, OkSomeLost and WrongSequence (resynchronisation) take the new counter
  if (delta == 1) return E2EStatus::Ok;
  if (delta <= max_delta_) return E2EStatus::OkSomeLost;
  return E2EStatus::WrongSequence;
}

}  // namespace trunk::can
