// The shared test vectors (can_protocol/test_vectors.json, produced once with cantools in double precision)
// against the codec generated into the build (cantools' C generator, float, round): byte-identical packing,
// and unpacking within half a resolution step. pytest checks the same file against cantools in Python.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "e2e/e2e.hpp"
#include "test_support/mini_json.hpp"
#include "trunk_can_reflect.hpp"

namespace trunk::can {
namespace {

using test::JsonValue;

const JsonValue& vectors_doc() {
  static const JsonValue doc = test::read_json_file(TRUNK_CAN_TEST_VECTORS);
  return doc;
}

const std::vector<JsonValue>& vectors() { return vectors_doc().at("vectors").array; }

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

std::string label(const JsonValue& v) { return v.at("message").string + " / " + v.at("case").string; }

TEST(CodecVectors, FileIsWellFormedAndCoversEveryMessage) {
  ASSERT_FALSE(vectors().empty());
  for (const reflect::MessageInfo& m : reflect::kMessages) {
    int n = 0;
    for (const JsonValue& v : vectors()) n += (v.at("message").string == m.meta->name) ? 1 : 0;
    EXPECT_GE(n, 3) << m.meta->name << ": expected at least min, max and one hand case";
  }
  for (const JsonValue& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(v.at("message").string.c_str());
    ASSERT_NE(m, nullptr) << "vector for a message not in the DBC";
    EXPECT_EQ(static_cast<uint32_t>(v.at("frame_id").number), m->meta->frame_id);
    EXPECT_EQ(static_cast<uint8_t>(v.at("dlc").number), m->meta->dlc);
    EXPECT_EQ(from_hex(v.at("data").string).size(), m->meta->dlc);
    const JsonValue& sigs = v.at("signals");
    EXPECT_EQ(sigs.object.size(), m->signal_count) << "every signal of the message must be given";
    for (const auto& kv : sigs.object) EXPECT_NE(reflect::find_signal(*m, kv.first.c_str()), nullptr) << kv.first;
  }
}

TEST(CodecVectors, PackingThePhysicalValuesGivesTheBytes) {
  for (const JsonValue& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(v.at("message").string.c_str());
    ASSERT_NE(m, nullptr);
    reflect::AnyMessage msg;
    ASSERT_EQ(m->init(&msg), 0);
    for (const auto& kv : v.at("signals").object) {
      const reflect::SignalInfo* s = reflect::find_signal(*m, kv.first.c_str());
      ASSERT_NE(s, nullptr);
      s->set_physical(&msg, kv.second.number);
    }
    uint8_t out[8] = {};
    ASSERT_EQ(m->pack(out, &msg, sizeof out), m->meta->dlc);
    EXPECT_EQ(to_hex(out, m->meta->dlc), v.at("data").string);
  }
}

TEST(CodecVectors, UnpackingTheBytesGivesThePhysicalValues) {
  for (const JsonValue& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(v.at("message").string.c_str());
    ASSERT_NE(m, nullptr);
    const std::vector<uint8_t> data = from_hex(v.at("data").string);
    reflect::AnyMessage msg;
    ASSERT_EQ(m->unpack(&msg, data.data(), data.size()), 0);
    for (const auto& kv : v.at("signals").object) {
      const reflect::SignalInfo* s = reflect::find_signal(*m, kv.first.c_str());
      ASSERT_NE(s, nullptr);
      const double want = kv.second.number;
      EXPECT_NEAR(s->get_physical(&msg), want, tolerance(*s, want)) << kv.first;
      // The raw value is the nearest step (computed here in double, independently of the float codec).
      EXPECT_EQ(s->get_raw(&msg), std::llround((want - s->offset) / s->scale)) << kv.first;
    }
  }
}

TEST(CodecVectors, E2EFramesCarryTheRightCrcAndDataId) {
  int protected_vectors = 0;
  for (const JsonValue& v : vectors()) {
    SCOPED_TRACE(label(v));
    const reflect::MessageInfo* m = reflect::find_message(v.at("message").string.c_str());
    ASSERT_NE(m, nullptr);
    const JsonValue* id = v.find("e2e_data_id");
    if (!m->meta->e2e_protected()) {
      EXPECT_EQ(id, nullptr);
      continue;
    }
    ++protected_vectors;
    ASSERT_NE(id, nullptr);
    EXPECT_EQ(static_cast<uint16_t>(id->number), m->meta->e2e_data_id);
    const std::vector<uint8_t> data = from_hex(v.at("data").string);
    EXPECT_EQ(e2e_crc(m->meta->e2e_data_id, data.data(), m->meta->dlc), data[0]);
    EXPECT_EQ(e2e_counter(data.data()), static_cast<uint8_t>(v.at("signals").at("AliveCounter").number));
    E2EReceiver rx(m->meta->e2e_data_id, m->meta->dlc, m->meta->e2e_max_delta);
    EXPECT_EQ(rx.check(data.data(), m->meta->dlc), E2EStatus::Initial);
  }
  EXPECT_GE(protected_vectors, 9);  // HOST_CMD, HIP_CMD, WINCH_CMD: min, max and hand cases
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
  ASSERT_EQ(trunk_can_winch_fb_pack(out, &w, sizeof out), 3);
  EXPECT_EQ(to_hex(out, 3), "50C321");
}

}  // namespace
}  // namespace trunk::can

namespace trunk::test {
namespace {

TEST(MiniJson, ParsesTheShapesTheVectorsUse) {
  const JsonValue v = parse_json(R"({"a": [1, -2.5e-3, "x\"y"], "b": {"c": true, "d": null}})");
  EXPECT_DOUBLE_EQ(v.at("a").array[1].number, -2.5e-3);
  EXPECT_EQ(v.at("a").array[2].string, "x\"y");
  EXPECT_TRUE(v.at("b").at("c").boolean);
  EXPECT_EQ(v.at("b").at("d").type, JsonValue::Type::Null);
  EXPECT_EQ(v.find("zz"), nullptr);
}

TEST(MiniJson, MalformedInputIsAClearError) {
  for (const char* bad : {"", "{", "{\"a\" 1}", "[1,]", "[1 2]", "\"open", "{\"a\": 1} x", "tru"}) {
    EXPECT_THROW(parse_json(bad), std::runtime_error) << bad;
  }
  EXPECT_THROW(read_json_file("/nonexistent/vectors.json"), std::runtime_error);
  EXPECT_THROW(parse_json("{}").at("missing"), std::runtime_error);
}

}  // namespace
}  // namespace trunk::test
