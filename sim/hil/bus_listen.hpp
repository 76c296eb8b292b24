// Listen before answering: the twin plays the robot's hip drive, winch + tension sensor and posture
// sensors, so it must not join a bus where one of those nodes already is (a real robot, or another
// twin): two nodes answering for one would mix their frames. Before it sends anything the twin listens
// for a window and refuses when it hears a heartbeat of one of them (HB_HIP, HB_WINCH, HB_POSTURE; ids
// and their 100 ms cycle from the DBC, trunk_can_meta.hpp). The window (trunk-twin --listen-ms, default
// kDefaultListenWindow_ms) spans more than two heartbeat periods, so a node that is up is heard even if
// one heartbeat is lost or late.
#pragma once

#include <cstdint>
#include <functional>

#include "hal/can_port.hpp"
#include "hal/clock.hpp"

namespace trunk::sim {

// 2.5 heartbeat periods of the robot's nodes (HB_HIP/HB_WINCH/HB_POSTURE GenMsgCycleTime: 100 ms).
inline constexpr uint32_t kDefaultListenWindow_ms = 250;

struct ListenResult {
  bool node_heard = false;      // a heartbeat of a node the twin plays was on the bus
  uint32_t frame_id = 0;        // the first such heartbeat
  const char* frame_name = "";  // its DBC name, e.g. "HB_HIP"
  const char* node = "";        // "hip drive", "winch", "posture sensors"
  uint64_t frames_heard = 0;    // every frame received in the window
};

// The node (as a phrase for messages) whose heartbeat has this id, or nullptr when the id is none of
// the nodes the twin plays.
const char* robot_node_of_heartbeat(uint32_t frame_id);

// Receives from `port` until `window_us` have passed on `clock` or a robot node's heartbeat arrives.
// wait_us(timeout_us) blocks until a frame may be there or the timeout passes (a SocketCAN poll; a test
// advances its clock there). Sends nothing.
ListenResult listen_for_robot_nodes(fw::CanPort& port, const fw::Clock& clock, uint64_t window_us,
                                    const std::function<void(uint64_t)>& wait_us);

}  // namespace trunk::sim
