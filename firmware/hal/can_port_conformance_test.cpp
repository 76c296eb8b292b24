// One conformance suite for every CanPort implementation: what the firmware relies on.
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <ostream>
#include <string>

#include "hal/in_memory_bus.hpp"
#include "hal/socketcan_port.hpp"
#include "hal/socketcan_test_support.hpp"

namespace trunk::fw {
namespace {

// A sender and a receiver on one bus, and how to wait for the receiver to have a frame.
struct PortPair {
  virtual ~PortPair() = default;
  virtual CanPort& tx() = 0;
  virtual CanPort& rx() = 0;
  virtual void wait_rx() {}
};

struct InMemoryPair final : PortPair {
  InMemoryBus bus{{2, 16, 0}};
  CanPort& tx() override { return bus.port(0); }
  CanPort& rx() override { return bus.port(1); }
};

struct Vcan0Pair final : PortPair {
  SocketCanPort a;
  SocketCanPort b;
  CanPort& tx() override { return a; }
  CanPort& rx() override { return b; }
  void wait_rx() override { b.wait_readable(200000); }
};

struct Backend {
  std::string name;
  std::function<std::unique_ptr<PortPair>(std::string& skip_reason)> make;
};

void PrintTo(const Backend& backend, std::ostream* os) { *os << backend.name; }

class CanPortConformance : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    std::string skip;
    pair_ = GetParam().make(skip);
    if (!pair_) GTEST_SKIP() << skip;
    CanFrame stale;
    while (pair_->rx().receive(stale) == CanStatus::Ok) {
    }
  }
  std::unique_ptr<PortPair> pair_;
};

TEST_P(CanPortConformance, EmptyReceiveIsWouldBlockNotAnError) {
  CanFrame f;
  EXPECT_EQ(pair_->rx().receive(f), CanStatus::WouldBlock);
}

TEST_P(CanPortConformance, EveryDlcRoundTripsWithItsBytesAndInOrder) {
  for (uint8_t dlc = 0; dlc <= kCanMaxDlc; ++dlc) {
    CanFrame f;
    f.id = 0x700u + dlc;
    f.dlc = dlc;
    for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(17 * dlc + i);
    ASSERT_EQ(pair_->tx().send(f), CanStatus::Ok) << "dlc " << int(dlc);
  }
  for (uint8_t dlc = 0; dlc <= kCanMaxDlc; ++dlc) {
    pair_->wait_rx();
    CanFrame got;
    ASSERT_EQ(pair_->rx().receive(got), CanStatus::Ok) << "dlc " << int(dlc);
    EXPECT_EQ(got.id, 0x700u + dlc);
    ASSERT_EQ(got.dlc, dlc);
    for (uint8_t i = 0; i < dlc; ++i) EXPECT_EQ(got.data[i], static_cast<uint8_t>(17 * dlc + i));
  }
}

TEST_P(CanPortConformance, InvalidFramesAreRefusedAndNotSent) {
  CanFrame bad_id;
  bad_id.id = 0x800;
  EXPECT_EQ(pair_->tx().send(bad_id), CanStatus::InvalidFrame);
  CanFrame bad_dlc;
  bad_dlc.id = 0x100;
  bad_dlc.dlc = 9;
  EXPECT_EQ(pair_->tx().send(bad_dlc), CanStatus::InvalidFrame);
  CanFrame got;
  EXPECT_EQ(pair_->rx().receive(got), CanStatus::WouldBlock);
}

const Backend kBackends[] = {
    {"InMemoryBus", [](std::string&) -> std::unique_ptr<PortPair> { return std::make_unique<InMemoryPair>(); }},
    {"SocketCanVcan0",
     [](std::string& skip) -> std::unique_ptr<PortPair> {
       skip = vcan0_unavailable_reason();
       if (!skip.empty()) return nullptr;
       auto pair = std::make_unique<Vcan0Pair>();
       if (pair->a.open("vcan0") != SocketCanOpenStatus::Ok || pair->b.open("vcan0") != SocketCanOpenStatus::Ok) {
         skip = "vcan0 exists but could not be opened";
         return nullptr;
       }
       return pair;
     }},
};

INSTANTIATE_TEST_SUITE_P(AllPorts, CanPortConformance, ::testing::ValuesIn(kBackends),
                         [](const ::testing::TestParamInfo<Backend>& param_info) { return param_info.param.name; });

}  // namespace
}  // namespace trunk::fw
