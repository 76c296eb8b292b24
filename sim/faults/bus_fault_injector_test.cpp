#include "faults/bus_fault_injector.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "hal/in_memory_bus.hpp"
#include "trunk_can_meta.hpp"

namespace trunk::sim::faults {
namespace {

using fw::CanFrame;
using fw::CanStatus;
namespace meta = can::meta;

constexpr double kPeriod_s = 0.001;

CanFrame frame(uint32_t id, uint8_t tag, uint8_t dlc = 8) {
  CanFrame f{};
  f.id = id;
  f.dlc = dlc;
  f.data[0] = tag;
  return f;
}

// Port 0: the firmware behind the injector; port 1: the rest of the bus.
struct Rig {
  explicit Rig(std::vector<std::string> specs) : bus({2, 64, 0}) {
    std::vector<FaultSpec> faults;
    for (const auto& s : specs) faults.push_back(parse_fault_spec(s));
    injector = std::make_unique<BusFaultInjector>(bus.port(0), faults, kPeriod_s);
  }
  std::vector<CanFrame> firmware_receives() {
    std::vector<CanFrame> out;
    CanFrame f{};
    while (injector->receive(f) == CanStatus::Ok) out.push_back(f);
    return out;
  }
  std::vector<CanFrame> bus_receives() {
    std::vector<CanFrame> out;
    CanFrame f{};
    while (bus.port(1).receive(f) == CanStatus::Ok) out.push_back(f);
    return out;
  }
  fw::InMemoryBus bus;
  std::unique_ptr<BusFaultInjector> injector;
};

TEST(BusFaultInjector, WithoutFaultsEveryFramePassesUnchangedInOrder) {
  Rig r({});
  r.injector->begin_cycle(0.0);
  for (uint8_t i = 0; i < 5; ++i) ASSERT_EQ(r.bus.port(1).send(frame(0x182, i)), CanStatus::Ok);
  const auto got = r.firmware_receives();
  ASSERT_EQ(got.size(), 5u);
  for (uint8_t i = 0; i < 5; ++i) EXPECT_EQ(got[i].data[0], i);
  ASSERT_EQ(r.injector->send(frame(0x202, 9, 4)), CanStatus::Ok);
  EXPECT_EQ(r.bus_receives().size(), 1u);
}

TEST(BusFaultInjector, DropBurstLosesExactlyNFramesOfItsIdInsideTheWindow) {
  Rig r({"drop:HIP_FB:burst=2@0.002"});
  std::vector<int> seen;
  for (int k = 0; k < 6; ++k) {
    r.injector->begin_cycle(k * kPeriod_s);
    r.bus.port(1).send(frame(0x080, static_cast<uint8_t>(k), 1));
    r.bus.port(1).send(frame(0x182, static_cast<uint8_t>(k)));
    for (const CanFrame& f : r.firmware_receives()) {
      if (f.id == 0x182) seen.push_back(f.data[0]);
    }
  }
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 4, 5}));
  const auto rec = r.injector->records();
  ASSERT_EQ(rec.size(), 1u);
  EXPECT_EQ(rec[0].frames_affected, 2u);
  EXPECT_DOUBLE_EQ(rec[0].first_applied_t_s, 0.002);
}

TEST(BusFaultInjector, DropByProbabilityIsSeededAndRepeatable) {
  auto run = [](const char* spec) {
    Rig r({spec});
    std::vector<int> seen;
    for (int k = 0; k < 200; ++k) {
      r.injector->begin_cycle(k * kPeriod_s);
      r.bus.port(1).send(frame(0x182, static_cast<uint8_t>(k)));
      for (const CanFrame& f : r.firmware_receives()) seen.push_back(f.data[0]);
    }
    return seen;
  };
  const auto a = run("drop:HIP_FB:p=0.5,seed=3@0");
  EXPECT_EQ(a, run("drop:HIP_FB:p=0.5,seed=3@0"));
  EXPECT_NE(a, run("drop:HIP_FB:p=0.5,seed=4@0"));
  EXPECT_GT(a.size(), 60u);  // binomial(200, 0.5): far inside 60..140
  EXPECT_LT(a.size(), 140u);
}

TEST(BusFaultInjector, DelayHoldsFramesForWholeCyclesAndOutboundToo) {
  Rig r({"delay:all:ms=2@0"});
  r.injector->begin_cycle(0.0);
  r.bus.port(1).send(frame(0x182, 1));
  EXPECT_TRUE(r.firmware_receives().empty());
  ASSERT_EQ(r.injector->send(frame(0x202, 2, 4)), CanStatus::Ok);
  EXPECT_TRUE(r.bus_receives().empty());
  r.injector->begin_cycle(0.001);
  EXPECT_TRUE(r.firmware_receives().empty());
  r.injector->begin_cycle(0.002);
  const auto in = r.firmware_receives();
  ASSERT_EQ(in.size(), 1u);
  EXPECT_EQ(in[0].data[0], 1);
  EXPECT_EQ(r.bus_receives().size(), 1u);
}

TEST(BusFaultInjector, DuplicateReorderAndReplay) {
  {
    Rig r({"duplicate:HIP_CMD@0"});
    r.injector->begin_cycle(0.0);
    r.injector->send(frame(0x202, 5, 4));
    EXPECT_EQ(r.bus_receives().size(), 2u);
  }
  {
    Rig r({"reorder:HIP_FB@0"});
    std::vector<int> seen;
    for (int k = 0; k < 4; ++k) {
      r.injector->begin_cycle(k * kPeriod_s);
      r.bus.port(1).send(frame(0x182, static_cast<uint8_t>(k)));
      for (const CanFrame& f : r.firmware_receives()) seen.push_back(f.data[0]);
    }
    EXPECT_EQ(seen, (std::vector<int>{1, 0, 3, 2}));
  }
  {
    Rig r({"replay:WINCH_FB:age_ms=3@0.005"});
    std::vector<int> seen;
    for (int k = 0; k < 7; ++k) {
      r.injector->begin_cycle(k * kPeriod_s);
      r.bus.port(1).send(frame(0x183, static_cast<uint8_t>(k), 4));
      for (const CanFrame& f : r.firmware_receives()) seen.push_back(f.data[0]);
    }
    EXPECT_EQ(seen, (std::vector<int>{0, 1, 2, 3, 4, 5, 2, 6, 3}));
  }
}

TEST(BusFaultInjector, CorruptFlipsExactlyTheGivenNumberOfBitsAndWrongDlcChangesTheLength) {
  Rig r({"corrupt:HIP_CMD:bits=1@0", "dlc:WINCH_CMD@0"});
  r.injector->begin_cycle(0.0);
  CanFrame f = frame(0x202, 0xA5, 4);
  r.injector->send(f);
  r.injector->send(frame(0x203, 0, 4));
  const auto got = r.bus_receives();
  ASSERT_EQ(got.size(), 2u);
  int flipped = 0;
  for (int i = 0; i < 4; ++i) flipped += __builtin_popcount(static_cast<unsigned>(got[0].data[i] ^ f.data[i]));
  EXPECT_EQ(flipped, 1);
  EXPECT_EQ(got[1].dlc, meta::kWinchCmd.dlc - 1);
}

TEST(BusFaultInjector, SilentAndBusOffNodes) {
  Rig r({"silent:HIP@0", "busoff:FW@0.001+0.001"});
  r.injector->begin_cycle(0.0);
  r.bus.port(1).send(frame(meta::kSync.frame_id, 0, 1));
  r.bus.port(1).send(frame(meta::kWinchFb.frame_id, 0, 4));
  const auto in = r.firmware_receives();
  ASSERT_EQ(in.size(), 1u);
  EXPECT_EQ(in[0].id, meta::kWinchFb.frame_id);
  EXPECT_EQ(r.injector->send(frame(0x202, 0, 4)), CanStatus::Ok);
  r.injector->begin_cycle(0.001);
  EXPECT_EQ(r.injector->send(frame(0x202, 0, 4)), CanStatus::BusError);
  r.bus.port(1).send(frame(meta::kWinchFb.frame_id, 0, 4));
  EXPECT_TRUE(r.firmware_receives().empty());
  r.injector->begin_cycle(0.002);
  EXPECT_EQ(r.injector->send(frame(0x202, 0, 4)), CanStatus::Ok);
  EXPECT_EQ(r.bus_receives().size(), 2u);
}

TEST(BusFaultInjector, BabbleTakesItsShareOfTheBusAndStarvesWhatNoLongerFits) {
  // 1 ms at 1 Mbit/s = 1000 bits; load 0.8 leaves 200: one 8-byte frame (135 bits) fits, a second waits.
  Rig r({"babble:0x001:load=0.8@0"});
  r.injector->begin_cycle(0.0);
  r.bus.port(1).send(frame(0x182, 1));
  r.bus.port(1).send(frame(0x184, 2));
  const auto in = r.firmware_receives();
  size_t babble = 0, real = 0;
  for (const CanFrame& f : in) (f.id == 0x001 ? babble : real) += 1;
  EXPECT_EQ(babble, 800u / can_frame_bits(8));
  EXPECT_EQ(real, 1u);
  r.injector->begin_cycle(0.001);
  bool got_second = false;
  for (const CanFrame& f : r.firmware_receives()) got_second |= f.id == 0x184;
  EXPECT_TRUE(got_second);
}

TEST(BusFaultInjector, FrameBitsAreTheWorstCaseStuffedLength) {
  EXPECT_EQ(can_frame_bits(0), 55u);
  EXPECT_EQ(can_frame_bits(1), 65u);
  EXPECT_EQ(can_frame_bits(4), 95u);
  EXPECT_EQ(can_frame_bits(8), 135u);
}

}  // namespace
}  // namespace trunk::sim::faults
