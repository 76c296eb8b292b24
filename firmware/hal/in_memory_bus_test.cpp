#include "hal/in_memory_bus.hpp"

#include <gtest/gtest.h>

namespace trunk::fw {
namespace {

CanFrame make_frame(uint32_t id, uint8_t dlc, uint8_t fill) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  for (uint8_t i = 0; i < dlc && i < kCanMaxDlc; ++i) f.data[i] = static_cast<uint8_t>(fill + i);
  return f;
}

void expect_same(const CanFrame& a, const CanFrame& b) {
  EXPECT_EQ(a.id, b.id);
  ASSERT_EQ(a.dlc, b.dlc);
  for (uint8_t i = 0; i < a.dlc && i < kCanMaxDlc; ++i) EXPECT_EQ(a.data[i], b.data[i]) << "byte " << int(i);
}

TEST(InMemoryBus, BroadcastsToEveryOtherPortButNotTheSender) {
  InMemoryBus bus({3, 8, 0});
  const CanFrame f = make_frame(0x123, 3, 10);
  ASSERT_EQ(bus.port(0).send(f), CanStatus::Ok);
  EXPECT_EQ(bus.port(0).pending(), 0u);
  CanFrame got;
  for (size_t p : {1u, 2u}) {
    ASSERT_EQ(bus.port(p).receive(got), CanStatus::Ok) << "port " << p;
    expect_same(got, f);
    EXPECT_EQ(bus.port(p).receive(got), CanStatus::WouldBlock);
  }
  EXPECT_EQ(bus.port(0).receive(got), CanStatus::WouldBlock);
}

TEST(InMemoryBus, KeepsSendOrderAcrossSenders) {
  InMemoryBus bus({3, 8, 0});
  ASSERT_EQ(bus.port(0).send(make_frame(0x10, 1, 1)), CanStatus::Ok);
  ASSERT_EQ(bus.port(1).send(make_frame(0x20, 1, 2)), CanStatus::Ok);
  ASSERT_EQ(bus.port(0).send(make_frame(0x30, 1, 3)), CanStatus::Ok);
  CanFrame got;
  const uint32_t expected[] = {0x10, 0x20, 0x30};
  for (uint32_t id : expected) {
    ASSERT_EQ(bus.port(2).receive(got), CanStatus::Ok);
    EXPECT_EQ(got.id, id);
  }
}

TEST(InMemoryBus, FullFifoDropsTheNewFrameAndCountsAnOverrun) {
  InMemoryBus bus({2, 2, 0});
  for (uint8_t i = 0; i < 5; ++i) ASSERT_EQ(bus.port(0).send(make_frame(0x100u + i, 1, i)), CanStatus::Ok);
  EXPECT_EQ(bus.port(1).pending(), 2u);
  EXPECT_EQ(bus.port(1).overrun_count(), 3u);
  CanFrame got;
  ASSERT_EQ(bus.port(1).receive(got), CanStatus::Ok);
  EXPECT_EQ(got.id, 0x100u);  // the oldest frames are kept, as in a hardware FIFO
  ASSERT_EQ(bus.port(1).receive(got), CanStatus::Ok);
  EXPECT_EQ(got.id, 0x101u);
  EXPECT_EQ(bus.port(1).receive(got), CanStatus::WouldBlock);
}

TEST(InMemoryBus, FifoWrapsAroundItsStorage) {
  InMemoryBus bus({2, 3, 0});
  CanFrame got;
  for (uint32_t i = 0; i < 20; ++i) {
    ASSERT_EQ(bus.port(0).send(make_frame(i, 2, static_cast<uint8_t>(i))), CanStatus::Ok);
    ASSERT_EQ(bus.port(1).receive(got), CanStatus::Ok);
    EXPECT_EQ(got.id, i);
    EXPECT_EQ(got.data[1], static_cast<uint8_t>(i + 1));
  }
  EXPECT_EQ(bus.port(1).overrun_count(), 0u);
}

TEST(InMemoryBus, RejectsFramesNoClassicalCanControllerCouldSend) {
  InMemoryBus bus({2, 4, 4});
  EXPECT_EQ(bus.port(0).send(make_frame(0x800, 1, 0)), CanStatus::InvalidFrame);
  CanFrame long_frame = make_frame(0x100, 8, 0);
  long_frame.dlc = 9;
  EXPECT_EQ(bus.port(0).send(long_frame), CanStatus::InvalidFrame);
  EXPECT_EQ(bus.port(1).pending(), 0u);
  EXPECT_EQ(bus.tap_size(), 0u);
  EXPECT_EQ(bus.port(0).send(make_frame(0x7FF, 8, 0)), CanStatus::Ok);  // the limits themselves are legal
}

TEST(InMemoryBus, ClosedPortNeitherSendsNorReceivesAndLosesFramesMeantForIt) {
  InMemoryBus bus({2, 4, 0});
  bus.port(1).set_open(false);
  CanFrame got;
  EXPECT_EQ(bus.port(1).send(make_frame(1, 0, 0)), CanStatus::Closed);
  EXPECT_EQ(bus.port(1).receive(got), CanStatus::Closed);
  ASSERT_EQ(bus.port(0).send(make_frame(2, 0, 0)), CanStatus::Ok);
  EXPECT_EQ(bus.port(1).dropped_closed_count(), 1u);
  bus.port(1).set_open(true);
  EXPECT_EQ(bus.port(1).receive(got), CanStatus::WouldBlock);  // it was switched off when the frame passed
}

TEST(InMemoryBus, OutOfRangePortIndexIsAClosedPortNotACrash) {
  InMemoryBus bus({2, 4, 0});
  InMemoryBus::Port& bad = bus.port(7);
  CanFrame got;
  EXPECT_EQ(bad.send(make_frame(1, 0, 0)), CanStatus::Closed);
  EXPECT_EQ(bad.receive(got), CanStatus::Closed);
  EXPECT_FALSE(bus.inject(make_frame(1, 0, 0), 7));
}

TEST(InMemoryBus, TapRecordsEverythingOnTheBusWithSenderAndSequence) {
  InMemoryBus bus({2, 8, 3});
  ASSERT_EQ(bus.port(0).send(make_frame(0x10, 1, 0)), CanStatus::Ok);
  ASSERT_EQ(bus.port(1).send(make_frame(0x20, 2, 0)), CanStatus::Ok);
  bus.inject_all(make_frame(0x30, 0, 0));
  ASSERT_EQ(bus.port(0).send(make_frame(0x40, 0, 0)), CanStatus::Ok);  // beyond the tap's capacity
  ASSERT_EQ(bus.tap_size(), 3u);
  EXPECT_EQ(bus.tap_dropped(), 1u);
  EXPECT_EQ(bus.frames_on_bus(), 4u);
  EXPECT_EQ(bus.tap(0).frame.id, 0x10u);
  EXPECT_EQ(bus.tap(0).from_port, 0u);
  EXPECT_EQ(bus.tap(1).frame.id, 0x20u);
  EXPECT_EQ(bus.tap(1).from_port, 1u);
  EXPECT_EQ(bus.tap(1).sequence, 1u);
  EXPECT_EQ(bus.tap(2).from_port, InMemoryBus::kInjected);
  EXPECT_EQ(bus.tap(3).frame.id, 0u);  // out of range: an empty entry
  bus.clear_tap();
  EXPECT_EQ(bus.tap_size(), 0u);
}

TEST(InMemoryBus, InjectionDeliversArbitraryFramesUnchanged) {
  InMemoryBus bus({3, 8, 0});
  CanFrame weird = make_frame(0xFFFFFFFFu, 8, 0xA0);
  weird.dlc = 15;  // no controller could send this; a fuzz test must still be able to
  ASSERT_TRUE(bus.inject(weird, 2));
  CanFrame got;
  EXPECT_EQ(bus.port(1).receive(got), CanStatus::WouldBlock);
  ASSERT_EQ(bus.port(2).receive(got), CanStatus::Ok);
  EXPECT_EQ(got.id, 0xFFFFFFFFu);
  EXPECT_EQ(got.dlc, 15);
  bus.inject_all(make_frame(0x55, 1, 1));
  EXPECT_EQ(bus.port(0).pending(), 1u);
  EXPECT_EQ(bus.port(1).pending(), 1u);
  EXPECT_EQ(bus.port(2).pending(), 1u);
}

TEST(InMemoryBus, ZeroCapacityFifoOverrunsInsteadOfDividingByZero) {
  InMemoryBus bus({2, 0, 0});
  ASSERT_EQ(bus.port(0).send(make_frame(1, 1, 1)), CanStatus::Ok);
  EXPECT_EQ(bus.port(1).overrun_count(), 1u);
  CanFrame got;
  EXPECT_EQ(bus.port(1).receive(got), CanStatus::WouldBlock);
}

}  // namespace
}  // namespace trunk::fw
