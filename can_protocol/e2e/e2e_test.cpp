#include "e2e/e2e.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <random>
#include <vector>

namespace trunk::can {
namespace {

// Bit-by-bit reference CRC (the library uses a table), straight from the polynomial definition.
uint8_t reference_crc8(const std::vector<uint8_t>& bytes) {
  unsigned crc = 0xFF;
  for (uint8_t b : bytes) {
    crc ^= b;
    for (int i = 0; i < 8; ++i) crc = ((crc & 0x80u) ? ((crc << 1) ^ 0x1Du) : (crc << 1)) & 0xFFu;
  }
  return static_cast<uint8_t>(crc ^ 0xFFu);
}

uint8_t crc_of(const std::vector<uint8_t>& v) { return crc8_sae_j1850(v.data(), v.size()); }

TEST(Crc8SaeJ1850, CheckValueOf123456789Is0x4B) {
  const char* s = "123456789";
  EXPECT_EQ(crc8_sae_j1850(reinterpret_cast<const uint8_t*>(s), 9), 0x4B);
}

// The example results published in AUTOSAR's CRC library specification (SWS CRC Library, 8-bit SAE J1850).
TEST(Crc8SaeJ1850, AutosarPublishedExamples) {
  EXPECT_EQ(crc_of({0x00, 0x00, 0x00, 0x00}), 0x59);
  EXPECT_EQ(crc_of({0xF2, 0x01, 0x83}), 0x37);
  EXPECT_EQ(crc_of({0x0F, 0xAA, 0x00, 0x55}), 0x79);
  EXPECT_EQ(crc_of({0x00, 0xFF, 0x55, 0x11}), 0xB8);
  EXPECT_EQ(crc_of({0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF}), 0xCB);
  EXPECT_EQ(crc_of({0x92, 0x6B, 0x55}), 0x8C);
  EXPECT_EQ(crc_of({0xFF, 0xFF, 0xFF, 0xFF}), 0x74);
}

TEST(Crc8SaeJ1850, EmptyInputIsInitXorOut) {
  EXPECT_EQ(crc8_sae_j1850(nullptr, 0), 0x00);
  EXPECT_EQ(crc8_sae_j1850(nullptr, 5), 0x00);  // nullptr is treated as no data, never dereferenced
}

TEST(Crc8SaeJ1850, TableMatchesBitwiseReferenceOnRandomData) {
  std::mt19937 rng(12345);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> v(static_cast<size_t>(rng() % 12));
    for (auto& b : v) b = static_cast<uint8_t>(rng());
    ASSERT_EQ(crc_of(v), reference_crc8(v));
  }
}

TEST(E2ECrc, CoversDataIdLittleEndianThenBytesFromOne) {
  const uint8_t payload[4] = {0xAA /* ignored: the CRC slot */, 0x11, 0xF6, 0xFF};
  EXPECT_EQ(e2e_crc(0x1202, payload, 4), reference_crc8({0x02, 0x12, 0x11, 0xF6, 0xFF}));
  // Hand vector (computed with the bitwise Python implementation): HIP_CMD data id 0x1202, counter 1,
  // Enable 1, TorqueCmd -1.0 N·m (raw -10 = 0xFFF6) -> CRC 0xC2.
  EXPECT_EQ(e2e_crc(0x1202, payload, 4), 0xC2);
  // Byte 0 does not matter; the data id does.
  uint8_t other[4] = {0x00, 0x11, 0xF6, 0xFF};
  EXPECT_EQ(e2e_crc(0x1202, other, 4), 0xC2);
  EXPECT_NE(e2e_crc(0x1203, payload, 4), 0xC2);
  EXPECT_EQ(e2e_crc(0x1202, payload, 1), reference_crc8({0x02, 0x12}));
}

TEST(E2EProtect, WritesCounterInLowNibbleAndCrcInByteZero) {
  uint8_t p[4] = {0x00, 0x10 /* Enable bit in the high nibble */, 0x88, 0x13};
  ASSERT_TRUE(e2e_protect(0x1203, p, 4, 5));
  EXPECT_EQ(p[1], 0x15);  // high nibble kept
  EXPECT_EQ(p[0], 0x44);  // hand vector from the Python implementation
  EXPECT_EQ(p[0], reference_crc8({0x03, 0x12, 0x15, 0x88, 0x13}));
  EXPECT_EQ(e2e_counter(p), 5);
}

TEST(E2EProtect, CounterIsTakenModulo16) {
  uint8_t a[4] = {0, 0xF0, 1, 2};
  uint8_t b[4] = {0, 0xF0, 1, 2};
  ASSERT_TRUE(e2e_protect(7, a, 4, 17));
  ASSERT_TRUE(e2e_protect(7, b, 4, 1));
  EXPECT_EQ(std::memcmp(a, b, 4), 0);
  EXPECT_EQ(a[1], 0xF1);
}

TEST(E2EProtect, RejectsBadArgumentsWithoutTouchingThePayload) {
  uint8_t p[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  const uint8_t orig[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
  EXPECT_FALSE(e2e_protect(1, p, 0, 0));
  EXPECT_FALSE(e2e_protect(1, p, 1, 0));
  EXPECT_FALSE(e2e_protect(1, p, 9, 0));
  EXPECT_FALSE(e2e_protect(1, nullptr, 4, 0));
  EXPECT_EQ(std::memcmp(p, orig, 9), 0);
}

constexpr uint16_t kId = 0x1202;
constexpr uint8_t kDlc = 4;

std::array<uint8_t, kDlc> frame(uint8_t counter, uint8_t torque_lo = 0x34) {
  std::array<uint8_t, kDlc> p{0, 0x10, torque_lo, 0x12};
  EXPECT_TRUE(e2e_protect(kId, p.data(), kDlc, counter));
  return p;
}

E2EStatus check(E2EReceiver& rx, uint8_t counter) { return rx.check(frame(counter).data(), kDlc); }

TEST(E2EReceiver, FirstFrameIsInitialAndAccepted) {
  E2EReceiver rx(kId, kDlc, 2);
  EXPECT_TRUE(rx.config_valid());
  EXPECT_EQ(check(rx, 9), E2EStatus::Initial);
  EXPECT_TRUE(e2e_accepted(E2EStatus::Initial));
}

TEST(E2EReceiver, StepOneIsOk) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 3);
  EXPECT_EQ(check(rx, 4), E2EStatus::Ok);
  EXPECT_EQ(check(rx, 5), E2EStatus::Ok);
}

TEST(E2EReceiver, StepUpToMaxDeltaIsOkSomeLost) {
  E2EReceiver rx(kId, kDlc, 3);
  check(rx, 0);
  EXPECT_EQ(check(rx, 2), E2EStatus::OkSomeLost);  // one lost
  EXPECT_EQ(check(rx, 5), E2EStatus::OkSomeLost);  // two lost, delta 3 = max
  EXPECT_EQ(check(rx, 6), E2EStatus::Ok);
  EXPECT_TRUE(e2e_accepted(E2EStatus::OkSomeLost));
}

TEST(E2EReceiver, RepeatedCounterIsRejectedAndKeepsState) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 7);
  EXPECT_EQ(check(rx, 7), E2EStatus::Repeated);
  EXPECT_FALSE(e2e_accepted(E2EStatus::Repeated));
  EXPECT_EQ(check(rx, 8), E2EStatus::Ok);
}

TEST(E2EReceiver, StepBeyondMaxDeltaIsWrongSequenceThenResynchronises) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 1);
  EXPECT_EQ(check(rx, 4), E2EStatus::WrongSequence);  // delta 3 > 2
  EXPECT_FALSE(e2e_accepted(E2EStatus::WrongSequence));
  EXPECT_EQ(check(rx, 5), E2EStatus::Ok);  // resynchronised on 4
}

TEST(E2EReceiver, OlderCounterIsWrongSequence) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 6);
  EXPECT_EQ(check(rx, 5), E2EStatus::WrongSequence);  // delta 15
}

TEST(E2EReceiver, CounterWrapsFrom15To0) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 14);
  EXPECT_EQ(check(rx, 15), E2EStatus::Ok);
  EXPECT_EQ(check(rx, 0), E2EStatus::Ok);
  EXPECT_EQ(check(rx, 2), E2EStatus::OkSomeLost);
  check(rx, 3);
  check(rx, 15);  // WrongSequence, resync at 15
  EXPECT_EQ(check(rx, 1), E2EStatus::OkSomeLost);  // 15 -> 1 across the wrap, delta 2
}

TEST(E2EReceiver, FullCounterCycleIsAllOk) {
  E2EReceiver rx(kId, kDlc, 1);
  EXPECT_EQ(check(rx, 0), E2EStatus::Initial);
  for (int i = 1; i <= 40; ++i) ASSERT_EQ(check(rx, static_cast<uint8_t>(i % 16)), E2EStatus::Ok) << i;
}

TEST(E2EReceiver, MaxDeltaFourteenAcceptsDeltaFourteenOnly) {
  E2EReceiver rx(kId, kDlc, 14);
  check(rx, 0);
  EXPECT_EQ(check(rx, 14), E2EStatus::OkSomeLost);
  EXPECT_EQ(check(rx, 13), E2EStatus::WrongSequence);  // delta 15
}

TEST(E2EReceiver, BadCrcIsRejectedAndKeepsState) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 2);
  auto p = frame(3);
  p[2] ^= 0x01;  // payload corrupted after protection
  EXPECT_EQ(rx.check(p.data(), kDlc), E2EStatus::BadCrc);
  auto q = frame(3);
  q[0] ^= 0x80;  // CRC byte corrupted
  EXPECT_EQ(rx.check(q.data(), kDlc), E2EStatus::BadCrc);
  EXPECT_FALSE(e2e_accepted(E2EStatus::BadCrc));
  EXPECT_EQ(check(rx, 3), E2EStatus::Ok);  // the state still expects 3
}

TEST(E2EReceiver, BadCrcOnFirstFrameDoesNotInitialise) {
  E2EReceiver rx(kId, kDlc, 2);
  auto p = frame(3);
  p[3] ^= 0x40;
  EXPECT_EQ(rx.check(p.data(), kDlc), E2EStatus::BadCrc);
  EXPECT_EQ(check(rx, 9), E2EStatus::Initial);
}

TEST(E2EReceiver, EverySingleBitErrorIsDetected) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 0);
  for (size_t byte = 0; byte < kDlc; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      auto p = frame(1);
      p[byte] = static_cast<uint8_t>(p[byte] ^ (1u << bit));
      ASSERT_EQ(rx.check(p.data(), kDlc), E2EStatus::BadCrc) << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(E2EReceiver, FrameOfAnotherDataIdFailsTheCrc) {
  E2EReceiver rx(0x1203, kDlc, 2);
  EXPECT_EQ(check(rx, 0), E2EStatus::BadCrc);  // protected with 0x1202
}

TEST(E2EReceiver, WrongLengthIsRejectedAndKeepsState) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 10);
  auto p = frame(11);
  EXPECT_EQ(rx.check(p.data(), 3), E2EStatus::WrongLength);
  uint8_t longer[8] = {};
  std::memcpy(longer, p.data(), kDlc);
  EXPECT_EQ(rx.check(longer, 8), E2EStatus::WrongLength);
  EXPECT_EQ(rx.check(p.data(), 0), E2EStatus::WrongLength);
  EXPECT_EQ(rx.check(nullptr, kDlc), E2EStatus::WrongLength);
  EXPECT_FALSE(e2e_accepted(E2EStatus::WrongLength));
  EXPECT_EQ(check(rx, 11), E2EStatus::Ok);
}

TEST(E2EReceiver, ResetMakesTheNextFrameInitial) {
  E2EReceiver rx(kId, kDlc, 2);
  check(rx, 4);
  check(rx, 5);
  rx.reset();
  EXPECT_EQ(check(rx, 5), E2EStatus::Initial);  // would be Repeated without the reset
  EXPECT_EQ(check(rx, 6), E2EStatus::Ok);
}

TEST(E2EReceiver, InvalidConfigurationRejectsEverything) {
  E2EReceiver short_rx(kId, 1, 2);
  EXPECT_FALSE(short_rx.config_valid());
  uint8_t one[1] = {0};
  EXPECT_EQ(short_rx.check(one, 1), E2EStatus::WrongLength);

  E2EReceiver long_rx(kId, 9, 2);
  EXPECT_FALSE(long_rx.config_valid());
  uint8_t nine[9] = {};
  EXPECT_EQ(long_rx.check(nine, 9), E2EStatus::WrongLength);

  for (uint8_t bad_delta : {uint8_t{0}, uint8_t{15}, uint8_t{255}}) {
    E2EReceiver rx(kId, kDlc, bad_delta);
    EXPECT_FALSE(rx.config_valid());
    EXPECT_EQ(check(rx, 0), E2EStatus::WrongSequence);
    EXPECT_EQ(check(rx, 1), E2EStatus::WrongSequence);
  }
}

TEST(E2EStatusNames, AreDistinct) {
  EXPECT_STREQ(to_string(E2EStatus::Ok), "Ok");
  EXPECT_STREQ(to_string(E2EStatus::OkSomeLost), "OkSomeLost");
  EXPECT_STREQ(to_string(E2EStatus::Repeated), "Repeated");
  EXPECT_STREQ(to_string(E2EStatus::WrongSequence), "WrongSequence");
  EXPECT_STREQ(to_string(E2EStatus::BadCrc), "BadCrc");
  EXPECT_STREQ(to_string(E2EStatus::WrongLength), "WrongLength");
  EXPECT_STREQ(to_string(E2EStatus::Initial), "Initial");
}

}  // namespace
}  // namespace trunk::can
