// libFuzzer target: the twin's robot nodes (robot_nodes.hpp) fed arbitrary measurements (any double:
// NaN, ±inf, huge) and arbitrary frames from the firmware's side (any id, DLC, payload; commands
// protected with valid E2E and arbitrary content; bit flips of valid commands).
//
// Invariants (abort() with a message on the first violation):
//   - each cycle sends exactly one SYNC, HIP_FB and WINCH_FB, valid frames with the DBC's DLC, SYNC
//     and alive counters +1 per cycle, every decoded value finite and within its signal's range
//   - inputs(): torque finite, within the HIP_CMD range, 0 unless the drive is Enabled; tension finite,
//     within the WINCH_CMD range
//   - a rejected frame leaves the commands in force unchanged; counters add up to the frames received
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <limits>
#include <vector>

#include "e2e/e2e.hpp"
#include "fuzz_input.hpp"
#include "nodes/robot_nodes.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace {

using namespace trunk;
using trunk::fuzz::FuzzInput;
namespace meta = can::meta;

[[noreturn]] void violated(const char* what, uint64_t cycle) {
  std::fprintf(stderr, "robot_nodes fuzz: invariant violated: %s (cycle %llu)\n", what,
               static_cast<unsigned long long>(cycle));
  std::abort();
}

class FuzzPort final : public fw::CanPort {
 public:
  fw::CanStatus send(const fw::CanFrame& f) override {
    sent.push_back(f);
    return fw::CanStatus::Ok;
  }
  fw::CanStatus receive(fw::CanFrame& out) override {
    if (rx.empty()) return fw::CanStatus::WouldBlock;
    out = rx.front();
    rx.pop_front();
    return fw::CanStatus::Ok;
  }
  std::deque<fw::CanFrame> rx;
  std::vector<fw::CanFrame> sent;
};

double any_double(FuzzInput& in) {
  const uint8_t kind = in.u8();
  switch (kind % 8) {
    case 0: return std::numeric_limits<double>::quiet_NaN();
    case 1: return kind & 8u ? std::numeric_limits<double>::infinity() : -std::numeric_limits<double>::infinity();
    case 2: {
      const uint64_t bits = static_cast<uint64_t>(in.u32()) | (static_cast<uint64_t>(in.u32()) << 32);
      double d;
      std::memcpy(&d, &bits, sizeof d);
      return d;  // any bit pattern
    }
    default: return (static_cast<double>(static_cast<int16_t>(in.u16())) / 100.0) * (kind % 3 == 0 ? 100.0 : 1.0);
  }
}

// Within the signal's range, up to the float the generated codec decodes into (relative 1e-6).
bool in_range(double v, const can::meta::SignalRange& r) {
  const double tol = 1e-6 * std::max({1.0, std::fabs(r.minimum), std::fabs(r.maximum)});
  return std::isfinite(v) && v >= r.minimum - tol && v <= r.maximum + tol;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzInput in(data, size);
  sim::RobotNodesConfig config;
  config.trunk_links = in.u8() % 9;
  config.command_timeout_cycles = in.u8() % 8;
  config.posture_period_cycles = in.u8() % 12;
  config.heartbeat_period_cycles = in.u8() % 120;
  config.initial_tension_command_N = static_cast<double>(in.u16() % 4001);
  FuzzPort port;
  sim::RobotNodes nodes(config, port);
  uint8_t hip_counter = 0, winch_counter = 0;
  uint8_t next_sync = 0, next_hip_fb = 0, next_winch_fb = 0;
  uint64_t delivered = 0, cycle = 0;
  double links[8];

  for (int n = 0; n < 4000 && !in.empty(); ++n) {
    const uint8_t op = in.u8() % 5;
    if (op == 0) {  // a cycle boundary with arbitrary measurements
      sim::RobotMeasurement m;
      m.hip_angle_rad = any_double(in);
      m.hip_velocity_rad_s = any_double(in);
      m.hip_torque_Nm = any_double(in);
      m.tension_N = any_double(in);
      for (double& l : links) l = any_double(in);
      m.link_pitch_rad = in.u8() % 4 ? links : nullptr;
      port.sent.clear();
      nodes.send_cycle_frames(m);
      int sync = 0, hip = 0, winch = 0;
      for (const fw::CanFrame& f : port.sent) {
        if (!fw::is_valid_frame(f)) violated("an invalid frame sent", cycle);
        const can::MessageMeta* mm = meta::find(f.id);
        if (mm == nullptr || f.dlc != mm->dlc) violated("a frame not of the DBC or with the wrong DLC", cycle);
        if (f.id == meta::kSync.frame_id) {
          ++sync;
          trunk_can_sync_t s{};
          trunk_can_sync_unpack(&s, f.data, f.dlc);
          if (s.sync_counter != next_sync++) violated("SYNC counter not +1", cycle);
        } else if (f.id == meta::kHipFb.frame_id) {
          ++hip;
          trunk_can_hip_fb_t h{};
          trunk_can_hip_fb_unpack(&h, f.data, f.dlc);
          if (h.alive_counter != next_hip_fb) violated("HIP_FB alive counter not +1", cycle);
          next_hip_fb = static_cast<uint8_t>((next_hip_fb + 1u) & 0xFu);
          if (!in_range(trunk_can_hip_fb_angle_decode(h.angle), meta::kHipFbAngleRange) ||
              !in_range(trunk_can_hip_fb_velocity_decode(h.velocity), meta::kHipFbVelocityRange) ||
              !in_range(trunk_can_hip_fb_torque_decode(h.torque), meta::kHipFbTorqueRange)) {
            violated("HIP_FB value outside its range", cycle);
          }
          if (h.drive_state != static_cast<uint8_t>(nodes.hip_state())) violated("HIP_FB DriveState", cycle);
        } else if (f.id == meta::kWinchFb.frame_id) {
          ++winch;
          trunk_can_winch_fb_t w{};
          trunk_can_winch_fb_unpack(&w, f.data, f.dlc);
          if (w.alive_counter != next_winch_fb) violated("WINCH_FB alive counter not +1", cycle);
          next_winch_fb = static_cast<uint8_t>((next_winch_fb + 1u) & 0xFu);
          if (!in_range(trunk_can_winch_fb_tension_decode(w.tension), meta::kWinchFbTensionRange)) {
            violated("WINCH_FB tension outside its range", cycle);
          }
        }
      }
      if (sync != 1 || hip != 1 || winch != 1) violated("not one SYNC, HIP_FB and WINCH_FB per cycle", cycle);
      ++cycle;
    } else {
      fw::CanFrame f{};
      if (op == 1) {  // anything
        f.id = in.u8() < 200 ? meta::kAll[in.u8() % meta::kMessageCount].frame_id : in.u32() & 0x7FFu;
        f.dlc = static_cast<uint8_t>(in.u8() % 9);
        for (uint8_t& b : f.data) b = in.u8();
      } else {  // a protected command with arbitrary content, sometimes with one bit flipped
        const bool hip = op == 2 || (op == 4 && in.u8() % 2);
        const can::MessageMeta& mm = hip ? meta::kHipCmd : meta::kWinchCmd;
        f.id = mm.frame_id;
        f.dlc = mm.dlc;
        for (uint8_t& b : f.data) b = in.u8();
        uint8_t& counter = hip ? hip_counter : winch_counter;
        counter = static_cast<uint8_t>(counter + (in.u8() < 220 ? 1u : in.u8()));
        can::e2e_protect(mm.e2e_data_id, f.data, f.dlc, counter);
        if (op == 4) {
          const uint8_t bit = static_cast<uint8_t>(in.u8() % (8u * f.dlc));
          f.data[bit / 8] = static_cast<uint8_t>(f.data[bit / 8] ^ (1u << (bit % 8)));
        }
      }
      const sim::RobotCommands before = nodes.inputs();
      const sim::RobotNodesCounters c0 = nodes.counters();
      port.rx.push_back(f);
      nodes.poll();
      ++delivered;
      const sim::RobotNodesCounters& c1 = nodes.counters();
      const sim::RobotCommands after = nodes.inputs();
      const bool rejected = c1.rejected_dlc + c1.rejected_e2e > c0.rejected_dlc + c0.rejected_e2e;
      if (rejected && before != after) {
        violated("a rejected frame changed the commands in force", cycle);
      }
      if (op == 4 && f.dlc == meta::kHipCmd.dlc && !rejected && (f.id == meta::kHipCmd.frame_id || f.id == meta::kWinchCmd.frame_id)) {
        violated("a bit-flipped command passed E2E", cycle);
      }
    }
    const sim::RobotNodesCounters& c = nodes.counters();
    if (c.hip_cmd_accepted + c.winch_cmd_accepted + c.rejected_dlc + c.rejected_e2e + c.other_frames != delivered) {
      violated("counters do not add up to the frames received", cycle);
    }
    const sim::RobotCommands cmd = nodes.inputs();
    if (!in_range(cmd.hip_torque_Nm, meta::kHipCmdTorqueCmdRange)) violated("torque not finite or out of range", cycle);
    if (nodes.hip_state() != sim::DriveState::Enabled && cmd.hip_torque_Nm != 0.0) {
      violated("torque applied by a drive that is not Enabled", cycle);
    }
    if (!in_range(cmd.tension_command_N, meta::kWinchCmdTensionCmdRange)) {
      violated("tension not finite or out of range", cycle);
    }
  }
  return 0;
}
