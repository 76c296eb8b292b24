#include "hil/bus_listen.hpp"

#include "trunk_can_meta.hpp"

namespace trunk::sim {

namespace meta = trunk::can::meta;

namespace {
struct RobotHeartbeat {
  const can::MessageMeta& message;
  const char* node;
};
constexpr RobotHeartbeat kRobotHeartbeats[] = {
    {meta::kHbHip, "hip drive"}, {meta::kHbWinch, "winch"}, {meta::kHbPosture, "posture sensors"}};

const RobotHeartbeat* robot_heartbeat(uint32_t frame_id) {
  for (const RobotHeartbeat& hb : kRobotHeartbeats) {
    if (hb.message.frame_id == frame_id) return &hb;
  }
  return nullptr;
}
}  // namespace

const char* robot_node_of_heartbeat(uint32_t frame_id) {
  const RobotHeartbeat* hb = robot_heartbeat(frame_id);
  return hb != nullptr ? hb->node : nullptr;
}

ListenResult listen_for_robot_nodes(fw::CanPort& port, const fw::Clock& clock, uint64_t window_us,
                                    const std::function<void(uint64_t)>& wait_us) {
  ListenResult r;
  const uint64_t end_us = clock.now_us() + window_us;
  for (;;) {
    fw::CanFrame f{};
    fw::CanStatus st;
    // Everything waiting; an unreadable frame (InvalidFrame) is dropped and the next one read.
    while ((st = port.receive(f)) == fw::CanStatus::Ok || st == fw::CanStatus::InvalidFrame) {
      if (st != fw::CanStatus::Ok) continue;
      ++r.frames_heard;
      if (const RobotHeartbeat* hb = robot_heartbeat(f.id)) {
        r.node_heard = true;
        r.frame_id = f.id;
        r.frame_name = hb->message.name;
        r.node = hb->node;
        return r;
      }
    }
    const uint64_t now = clock.now_us();
    if (now >= end_us) return r;
    wait_us(end_us - now);
  }
}

}  // namespace trunk::sim
