// libFuzzer target: the E2E receiver (e2e.hpp) against a model of its specification written here
// (a bitwise CRC-8 SAE J1850 and the counter rules of the header), on arbitrary configurations and
// frame sequences: random payloads (nearly all fail the CRC), payloads protected by e2e_protect()
// with arbitrary counters (the counter logic), single bit flips of protected payloads (must never
// be accepted), repeats and resets. abort() on the first verdict that differs from the model.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "e2e/e2e.hpp"
#include "fuzz_input.hpp"

namespace {

using namespace trunk::can;
using trunk::fuzz::FuzzInput;

uint8_t model_crc(uint16_t data_id, const uint8_t* payload, uint8_t dlc) {
  uint8_t crc = 0xFF;
  auto feed = [&crc](uint8_t byte) {
    crc ^= byte;
    for (int i = 0; i < 8; ++i) crc = static_cast<uint8_t>((crc & 0x80u) ? (crc << 1) ^ 0x1Du : crc << 1);
  };
  feed(static_cast<uint8_t>(data_id & 0xFFu));
  feed(static_cast<uint8_t>(data_id >> 8));
  for (uint8_t i = 1; i < dlc; ++i) feed(payload[i]);
  return static_cast<uint8_t>(crc ^ 0xFFu);
}

struct Model {
  uint16_t data_id;
  uint8_t dlc, max_delta;
  bool have_last = false;
  uint8_t last = 0;

  E2EStatus check(const uint8_t* p, uint8_t frame_dlc) {
    if (frame_dlc != dlc || dlc < 2 || dlc > 8) return E2EStatus::WrongLength;
    if (max_delta < 1 || max_delta > 14) return E2EStatus::WrongSequence;
    if (model_crc(data_id, p, frame_dlc) != p[0]) return E2EStatus::BadCrc;
    const uint8_t counter = p[1] & 0x0Fu;
    if (!have_last) {
      have_last = true;
      last = counter;
      return E2EStatus::Initial;
    }
    const uint8_t delta = static_cast<uint8_t>((counter - last) & 0x0Fu);
    if (delta == 0) return E2EStatus::Repeated;
    last = counter;
    if (delta == 1) return E2EStatus::Ok;
    return delta <= max_delta ? E2EStatus::OkSomeLost : E2EStatus::WrongSequence;
  }
};

[[noreturn]] void violated(const char* what, E2EStatus got, E2EStatus want) {
  std::fprintf(stderr, "e2e fuzz: %s: receiver said %s, the specification %s\n", what, to_string(got), to_string(want));
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzInput in(data, size);
  const uint16_t data_id = in.u16();
  const uint8_t c = in.u8();
  // Mostly valid configurations (2..8 bytes, max delta 1..14), sometimes anything.
  const uint8_t dlc = c < 224 ? static_cast<uint8_t>(2 + c % 7) : in.u8();
  const uint8_t max_delta = in.u8() < 224 ? static_cast<uint8_t>(1 + in.u8() % 14) : in.u8();
  E2EReceiver rx(data_id, dlc, max_delta);
  Model model{data_id, dlc, max_delta};
  if (rx.config_valid() != (dlc >= 2 && dlc <= 8 && max_delta >= 1 && max_delta <= 14)) {
    std::fprintf(stderr, "e2e fuzz: config_valid() wrong for dlc %u max_delta %u\n", dlc, max_delta);
    std::abort();
  }
  uint8_t counter = 0;
  for (int n = 0; n < 10000 && !in.empty(); ++n) {
    uint8_t p[8];
    for (uint8_t& b : p) b = in.u8();
    uint8_t frame_dlc = in.u8() < 240 ? dlc : static_cast<uint8_t>(in.u8() % 10);
    if (frame_dlc > 8) frame_dlc = 8;  // a payload buffer holds at most 8 bytes
    const uint8_t op = in.u8() % 6;
    if (op == 5) {
      rx.reset();
      model.have_last = false;
      continue;
    }
    if (op >= 1) {  // protected: the next counter, or a jump of 0..15
      counter = static_cast<uint8_t>(op == 1 ? counter + in.u8() : counter + 1);
      const bool ok = e2e_protect(data_id, p, frame_dlc, counter);
      if (ok != (frame_dlc >= 2 && frame_dlc <= 8)) {
        std::fprintf(stderr, "e2e fuzz: e2e_protect returned %d for dlc %u\n", ok, frame_dlc);
        std::abort();
      }
      if (ok && (p[1] & 0x0Fu) != (counter & 0x0Fu)) {
        std::fprintf(stderr, "e2e fuzz: e2e_protect wrote counter %u, not %u\n", p[1] & 0x0Fu, counter & 0x0Fu);
        std::abort();
      }
      if (ok && op == 4) {  // one bit flipped after protection: E2E must reject it
        const uint8_t bit = static_cast<uint8_t>(in.u8() % (8 * frame_dlc));
        p[bit / 8] = static_cast<uint8_t>(p[bit / 8] ^ (1u << (bit % 8)));
        const E2EStatus got = rx.check(p, frame_dlc);
        const E2EStatus want = model.check(p, frame_dlc);
        if (got != want) violated("bit-flipped frame", got, want);
        if (e2e_accepted(got)) violated("a bit-flipped frame was accepted", got, E2EStatus::BadCrc);
        continue;
      }
    }
    const E2EStatus got = rx.check(p, frame_dlc);
    const E2EStatus want = model.check(p, frame_dlc);
    if (got != want) violated("verdict", got, want);
  }
  return 0;
}
