// Round trips through the generated codec: every signal at the ends of its raw field and of its DBC range,
// and the ranges/resolutions the issue requires of the physics (hip angle +-2pi at 1e-4 rad or finer,
// joint velocity +-50 rad/s, hip torque +-3000 N·m at 0.1, tension 0..5000 N at 0.1, link angles +-pi).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "trunk_can_reflect.hpp"

namespace trunk::can {
namespace {

constexpr double kPi = 3.14159265358979323846;

double tolerance(const reflect::SignalInfo& sig, double value) {
  const float f = static_cast<float>(std::fabs(value));
  const double ulp = static_cast<double>(std::nextafter(f, std::numeric_limits<float>::infinity()) - f);
  return sig.scale / 2.0 + ulp;
}

// Packs msg, unpacks into a fresh struct.
reflect::AnyMessage round_trip(const reflect::MessageInfo& m, const reflect::AnyMessage& msg) {
  uint8_t buf[8];
  std::memset(buf, 0xA5, sizeof buf);
  EXPECT_EQ(m.pack(buf, &msg, sizeof buf), m.meta->dlc);
  reflect::AnyMessage back;
  std::memset(&back, 0x5A, sizeof back);
  EXPECT_EQ(m.unpack(&back, buf, m.meta->dlc), 0);
  return back;
}

// A signal wider than a float's 24-bit mantissa (HOST_AUTH.Mac, FW_AUTH.BootNonce: opaque integers the code
// handles raw) cannot go through the float codec: it is set raw.
void set_value(const reflect::SignalInfo& s, void* msg, double v) {
  if (s.length > 24) {
    s.set_raw(msg, std::llround((v - s.offset) / s.scale));
  } else {
    s.set_physical(msg, v);
  }
}

TEST(CodecRoundTrip, EveryRawFieldEndSurvivesWithNeighboursAtTheOppositeEnd) {
  for (const reflect::MessageInfo& m : reflect::kMessages) {
    for (size_t i = 0; i < m.signal_count; ++i) {
      const reflect::SignalInfo& s = m.signals[i];
      for (const bool at_max : {false, true}) {
        SCOPED_TRACE(std::string(m.meta->name) + "." + s.name + (at_max ? " raw max" : " raw min"));
        reflect::AnyMessage msg;
        ASSERT_EQ(m.init(&msg), 0);
        // Neighbours at the other end so a bit leaking across a signal border shows.
        for (size_t j = 0; j < m.signal_count; ++j) {
          m.signals[j].set_raw(&msg, at_max ? m.signals[j].raw_min : m.signals[j].raw_max);
        }
        s.set_raw(&msg, at_max ? s.raw_max : s.raw_min);
        const reflect::AnyMessage back = round_trip(m, msg);
        for (size_t j = 0; j < m.signal_count; ++j) {
          EXPECT_EQ(m.signals[j].get_raw(&back), m.signals[j].get_raw(&msg)) << m.signals[j].name;
        }
      }
    }
  }
}

TEST(CodecRoundTrip, EverySignalAtItsDbcRangeEndsThroughThePhysicalCodec) {
  for (const reflect::MessageInfo& m : reflect::kMessages) {
    for (size_t i = 0; i < m.signal_count; ++i) {
      const reflect::SignalInfo& s = m.signals[i];
      for (const double v : {s.minimum, s.maximum, 0.0}) {
        SCOPED_TRACE(std::string(m.meta->name) + "." + s.name + " = " + std::to_string(v));
        reflect::AnyMessage msg;
        ASSERT_EQ(m.init(&msg), 0);
        set_value(s, &msg, v);
        const reflect::AnyMessage back = round_trip(m, msg);
        EXPECT_NEAR(s.get_physical(&back), v, tolerance(s, v));
        EXPECT_EQ(s.get_raw(&back), std::llround((v - s.offset) / s.scale));
      }
    }
  }
}

struct Requirement {
  const char* message;
  const char* signal;
  double lo;
  double hi;
  double max_step;  // the resolution the issue requires (the DBC's scale must be this or finer)
};

// The issue: hip angle at 1e-4 rad or finer over at least +-2pi, joint velocity +-50 rad/s, hip torque
// +-3000 N·m at 0.1 or finer, tension 0..5000 N at 0.1 or finer, link angles +-pi. Velocity and link
// angle have no resolution requirement; 0.01 rad/s and 1e-3 rad are the sanity bounds used here.
constexpr Requirement kRequirements[] = {
    {"HIP_FB", "Angle", -2 * kPi, 2 * kPi, 1e-4},
    {"HIP_FB", "Velocity", -50.0, 50.0, 1e-2},
    {"HIP_FB", "Torque", -3000.0, 3000.0, 0.1},
    {"HIP_CMD", "TorqueCmd", -3000.0, 3000.0, 0.1},
    {"WINCH_FB", "Tension", 0.0, 5000.0, 0.1},
    {"WINCH_CMD", "TensionCmd", 0.0, 5000.0, 0.1},
    {"POSTURE_1", "Link1Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_1", "Link2Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_1", "Link3Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_1", "Link4Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_2", "Link5Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_2", "Link6Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_2", "Link7Pitch", -kPi, kPi, 1e-3},
    {"POSTURE_2", "Link8Pitch", -kPi, kPi, 1e-3},
};

TEST(CodecRoundTrip, RequiredPhysicalRangesAndResolutionsAreCovered) {
  for (const Requirement& r : kRequirements) {
    SCOPED_TRACE(std::string(r.message) + "." + r.signal);
    const reflect::MessageInfo* m = reflect::find_message(r.message);
    ASSERT_NE(m, nullptr);
    const reflect::SignalInfo* s = reflect::find_signal(*m, r.signal);
    ASSERT_NE(s, nullptr);
    EXPECT_LE(s->scale, r.max_step * (1 + 1e-12));
    EXPECT_LE(s->minimum, r.lo);
    EXPECT_GE(s->maximum, r.hi);
    // The raw field itself reaches the range (the DBC min/max could otherwise claim more than fits).
    EXPECT_LE(static_cast<double>(s->raw_min) * s->scale + s->offset, r.lo);
    EXPECT_GE(static_cast<double>(s->raw_max) * s->scale + s->offset, r.hi);
  }
}

TEST(CodecRoundTrip, RequiredRangesRoundTripWithinHalfAStepEverywhere) {
  constexpr int kPoints = 2001;
  for (const Requirement& r : kRequirements) {
    const reflect::MessageInfo* m = reflect::find_message(r.message);
    ASSERT_NE(m, nullptr);
    const reflect::SignalInfo* s = reflect::find_signal(*m, r.signal);
    ASSERT_NE(s, nullptr);
    for (int k = 0; k < kPoints; ++k) {
      // Ends, and points in between that are generally off the raw grid.
      const double v = r.lo + (r.hi - r.lo) * static_cast<double>(k) / (kPoints - 1);
      reflect::AnyMessage msg;
      ASSERT_EQ(m->init(&msg), 0);
      s->set_physical(&msg, v);
      const reflect::AnyMessage back = round_trip(*m, msg);
      ASSERT_NEAR(s->get_physical(&back), v, tolerance(*s, v)) << r.message << "." << r.signal << " at " << v;
    }
  }
}

TEST(CodecRoundTrip, ShortBuffersAreRefused) {
  for (const reflect::MessageInfo& m : reflect::kMessages) {
    SCOPED_TRACE(m.meta->name);
    reflect::AnyMessage msg;
    ASSERT_EQ(m.init(&msg), 0);
    uint8_t buf[8] = {};
    if (m.meta->dlc > 0) {
      EXPECT_LT(m.pack(buf, &msg, m.meta->dlc - 1u), 0);
      EXPECT_LT(m.unpack(&msg, buf, m.meta->dlc - 1u), 0);
    }
    EXPECT_EQ(m.unpack(&msg, buf, m.meta->dlc), 0);
  }
}

// Priorities by id (lower id wins arbitration): SYNC first, then the emergency frames, then the rest.
TEST(CanMeta, SyncAndEmergencyHaveTheHighestPriority) {
  uint32_t max_emcy = 0;
  for (const MessageMeta& m : meta::kAll) {
    const std::string name = m.name;
    if (name.rfind("EMCY_", 0) == 0) {
      EXPECT_GT(m.frame_id, meta::kSync.frame_id) << name;
      max_emcy = std::max(max_emcy, m.frame_id);
    }
  }
  EXPECT_GT(max_emcy, 0u);
  for (const MessageMeta& m : meta::kAll) {
    const std::string name = m.name;
    if (name != "SYNC" && name.rfind("EMCY_", 0) != 0) {
      EXPECT_GT(m.frame_id, max_emcy) << name;
    }
  }
}

TEST(CanMeta, CommandFramesAreE2EProtectedWithDistinctDataIds) {
  EXPECT_TRUE(meta::kHostCmd.e2e_protected());
  EXPECT_TRUE(meta::kHipCmd.e2e_protected());
  EXPECT_TRUE(meta::kWinchCmd.e2e_protected());
  EXPECT_NE(meta::kHipCmd.e2e_data_id, meta::kWinchCmd.e2e_data_id);
  EXPECT_NE(meta::kHipCmd.e2e_data_id, meta::kHostCmd.e2e_data_id);
  EXPECT_NE(meta::kWinchCmd.e2e_data_id, meta::kHostCmd.e2e_data_id);
  for (const MessageMeta& m : meta::kAll) {
    if (m.e2e_protected()) {
      EXPECT_GE(m.e2e_max_delta, 1u) << m.name;
      EXPECT_LE(m.e2e_max_delta, 14u) << m.name;
    } else {
      EXPECT_EQ(m.e2e_max_delta, 0u) << m.name;
    }
  }
}

TEST(CanMeta, TimingAttributes) {
  // 1 kHz control cycle: SYNC, the feedback and the commands every 1 ms.
  EXPECT_EQ(meta::kSync.cycle_time_ms, 1u);
  EXPECT_EQ(meta::kHipFb.cycle_time_ms, 1u);
  EXPECT_EQ(meta::kWinchFb.cycle_time_ms, 1u);
  EXPECT_EQ(meta::kHipCmd.cycle_time_ms, 1u);
  EXPECT_EQ(meta::kWinchCmd.cycle_time_ms, 1u);
  for (const MessageMeta& m : meta::kAll) {
    if (m.send_type == SendType::Cyclic) {
      EXPECT_GT(m.cycle_time_ms, 0u) << m.name;
      EXPECT_EQ(m.min_interval_ms, 0u) << m.name;
    } else {
      EXPECT_EQ(m.cycle_time_ms, 0u) << m.name;
      EXPECT_GT(m.min_interval_ms, 0u) << m.name;
    }
  }
  EXPECT_EQ(meta::kBitrate_bps, 1000000u);
}

TEST(CanMeta, FindByFrameId) {
  static_assert(meta::find(0x202)->e2e_data_id == meta::kHipCmd.e2e_data_id, "constexpr look-up");
  ASSERT_NE(meta::find(0x202), nullptr);
  EXPECT_STREQ(meta::find(0x202)->name, "HIP_CMD");
  EXPECT_EQ(meta::find(0x7FF), nullptr);
  EXPECT_EQ(meta::find(0), nullptr);
}

}  // namespace
}  // namespace trunk::can
