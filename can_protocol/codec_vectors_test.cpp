// The shared test vectors (can_protocol/test_vectors.json, produced once with cantools in double precision)
// against the codec generated into the build (cantools' C generator, float, round): byte-identical packing,
// and unpacking within half a resolution step. pytest checks the same file against cantools in Python.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "e2e/e2e.hpp"
#include "trunk_can_reflect.hpp"

namespace trunk::can {
namespace {

using Json = nlohmann::json;

const Json& vectors() {
  static const Json doc = [] {
    std::ifstream in(TRUNK_CAN_TEST_VECTORS);
    if (!in) throw std::runtime_error("cannot read " + std::string(TRUNK_CAN_TEST_VECTORS));
    return Json::parse(in);
  }();
  return doc.at("vectors");
}

std::string text(const Json& v, const char* key) { return v.at(key).get<std::string>(); }
double number(const Json& v, const char* key) { return v.at(key).get<double>(); }

std::vector<uint8_t> from_hex(const std::string& hex) {
  std::vector<uint8_t> out;
  if (hex.size() % 2 != 0) {
    ADD_FAILURE() << "odd hex length: " << hex;
    return out;
  }
  for (size_t i = 0; i < hex.size(); i += 2) {
    out.push_back(static_cast<uint8_t>(std::strtoul(hex.substr(i, 2).c_str(), nullptr, 16)));
  }
  return out;
}

std::string to_hex(const uint8_t* data, size_t n) {
  static const char* digits = "0123456789ABCDEF";
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    s.push_back(digits[data[i] >> 4]);
    s.push_back(digits[data[i] & 0xF]);
  }
  return s;
}

// Half a step, plus one float ulp at the value (the decoded value is a float).
double tolerance(const reflect::SignalInfo& sig, double value) {
  const float f = static_cast<float>(std::fabs(value));
  const double ulp = static_cast<double>(std::nextafter(f, std::numeric_limits<float>::infinity()) - f);
  return sig.scale / 2.0 + ulp;
}

std::string label(const Json& v) { return text(v, "message") + " / " + text(v, "case"); }

// A signal wider than a float's 24-bit mantissa (HOST_AUTH.Mac, FW_AUTH.BootNonce: opaque integers the code
// handles raw) cannot go through the float codec: it is set raw.
void set_value(const reflect::SignalInfo& s, void* msg, double v) {
  if (s.length > 24) {
    s.set_raw(msg, std::llround((v - s.offset) / s.scale));
  } else {
    s.set_physical(msg, v);
  }
}

TEST(CodecVectors, FileIsWellFormedAndCoversEveryMessage) {
  ASSERT_FALSE(vectors().empty());
  for (const reflect::MessageInfo& m : reflect::kMessages) {
    int n = 0;
    for (const Json& v : vectors()) n += (text(v, "message") == m.meta->name) ? 1 : 0;
    EXPECT_GE(n, 3) << m.meta->name << ": expected at least min, max and one hand case";
  }
  for (const Json& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(text(v, "message").c_str());
    ASSERT_NE(m, nullptr) << "vector for a message not in the DBC";
    EXPECT_EQ(static_cast<uint32_t>(number(v, "frame_id")), m->meta->frame_id);
    EXPECT_EQ(static_cast<uint8_t>(number(v, "dlc")), m->meta->dlc);
    EXPECT_EQ(from_hex(text(v, "data")).size(), m->meta->dlc);
    const Json& sigs = v.at("signals");
    EXPECT_EQ(sigs.size(), m->signal_count) << "every signal of the message must be given";
    for (const auto& kv : sigs.items()) EXPECT_NE(reflect::find_signal(*m, kv.key().c_str()), nullptr) << kv.key();
  }
}

TEST(CodecVectors, PackingThePhysicalValuesGivesTheBytes) {
  for (const Json& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(text(v, "message").c_str());
    ASSERT_NE(m, nullptr);
    reflect::AnyMessage msg;
    ASSERT_EQ(m->init(&msg), 0);
    for (const auto& kv : v.at("signals").items()) {
      const reflect::SignalInfo* s = reflect::find_signal(*m, kv.key().c_str());
      ASSERT_NE(s, nullptr);
      set_value(*s, &msg, kv.value().get<double>());
    }
    uint8_t out[8] = {};
    ASSERT_EQ(m->pack(out, &msg, sizeof out), m->meta->dlc);
    EXPECT_EQ(to_hex(out, m->meta->dlc), text(v, "data"));
  }
}

TEST(CodecVectors, UnpackingTheBytesGivesThePhysicalValues) {
  for (const Json& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(text(v, "message").c_str());
    ASSERT_NE(m, nullptr);
    const std::vector<uint8_t> data = from_hex(text(v, "data"));
    reflect::AnyMessage msg;
    ASSERT_EQ(m->unpack(&msg, data.data(), data.size()), 0);
    for (const auto& kv : v.at("signals").items()) {
      const reflect::SignalInfo* s = reflect::find_signal(*m, kv.key().c_str());
      ASSERT_NE(s, nullptr);
      const double want = kv.value().get<double>();
      EXPECT_NEAR(s->get_physical(&msg), want, tolerance(*s, want)) << kv.key();
      // The raw value is the nearest step (computed here in double, independently of the float codec).
      EXPECT_EQ(s->get_raw(&msg), std::llround((want - s->offset) / s->scale)) << kv.key();
    }
  }
}

TEST(CodecVectors, E2EFramesCarryTheRightCrcAndDataId) {
  int protected_vectors = 0;
  for (const Json& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(text(v, "message").c_str());
    ASSERT_NE(m, nullptr);
    const bool has_id = v.contains("e2e_data_id");
    if (!m->meta->e2e_protected()) {
      EXPECT_FALSE(has_id);
      continue;
    }
    ++protected_vectors;
    ASSERT_TRUE(has_id);
    EXPECT_EQ(static_cast<uint16_t>(number(v, "e2e_data_id")), m->meta->e2e_data_id);
    const std::vector<uint8_t> data = from_hex(text(v, "data"));
    EXPECT_EQ(e2e_crc(m->meta->e2e_data_id, data.data(), m->meta->dlc), data[0]);
    EXPECT_EQ(e2e_counter(data.data()), static_cast<uint8_t>(number(v.at("signals"), "AliveCounter")));
    E2EReceiver rx(m->meta->e2e_data_id, m->meta->dlc, m->meta->e2e_max_delta);
    EXPECT_EQ(rx.check(data.data(), m->meta->dlc), E2EStatus::Initial);
  }
  EXPECT_GE(protected_vectors, 12);  // HOST_CMD, HIP_CMD, WINCH_CMD, WINCH_FB: min, max and hand cases
}

// Independent hand encodings (little endian, two's complement), not from any tool.
TEST(CodecVectors, HandEncodedFrames) {
  trunk_can_hip_fb_t fb{};
  fb.angle = trunk_can_hip_fb_angle_encode(-0.00003f);   // raw -3 -> FD FF FF (24 bit)
  fb.velocity = trunk_can_hip_fb_velocity_encode(1.0f);  // raw 500 = 0x01F4
  fb.torque = trunk_can_hip_fb_torque_encode(-0.1f);     // raw -1 = 0xFFFF
  fb.drive_state = 1;
  fb.alive_counter = 0xA;
  uint8_t out[8] = {};
  ASSERT_EQ(trunk_can_hip_fb_pack(out, &fb, sizeof out), 8);
  EXPECT_EQ(to_hex(out, 8), "FDFFFFF401FFFFA1");

  trunk_can_winch_fb_t w{};
  w.tension = trunk_can_winch_fb_tension_encode(5000.0f);  // raw 50000 = 0xC350
  w.winch_state = 1;
  w.alive_counter = 2;
  ASSERT_EQ(trunk_can_winch_fb_pack(out, &w, sizeof out), 4);
  EXPECT_EQ(to_hex(out, 4), "001250C3");  // Crc 0 (not yet protected), counter 2 | state 1 << 4, tension
}

}  // namespace
}  // namespace trunk::can
