// A SocketCAN interface as `ip -details -json link show dev NAME` describes it, in the network namespace of
// the process that asks, and why trunk-fw must not go on it: the bit-rate and down rules of the host's check
// (host_tools/trunk_tools/hil/link.py, for `./trunk hil --iface`), with the same words, for a program
// started on its own (bus-off and the other error states are the host check's and the node's own). A real
// controller (info_kind "can") reports its bit timing only once a bit rate is set, and the kernel refuses
// to bring it up before: a freshly plugged adapter is down with no bit rate, and `ip link set NAME up`
// alone fails on it. A host program (exceptions inside, none out).
#pragma once

#include <cstdint>
#include <string>

namespace trunk::fw {

struct CanLink {
  std::string name;
  std::string kind;          // linkinfo.info_kind: "vcan", "can" (a controller); "" if ip gives none
  bool up = false;           // administratively up (IFF_UP)
  uint32_t bitrate_bps = 0;  // a controller's nominal bit rate; 0: none set, or a virtual bus

  bool is_controller() const { return kind == "can" || bitrate_bps != 0; }
};

// One interface from ip's JSON output; false when the text is not that.
bool parse_ip_link_json(const std::string& text, CanLink& out);

// Why a node must not go on `link` (one line ending with the command that fixes it), "" when it may: a
// controller with no bit rate or another one than the DBC's `bitrate_bps`, or an interface that is down.
std::string can_link_refusal(const CanLink& link, uint32_t bitrate_bps);

// Asks ip about `name`; false when ip is missing or fails (the caller then knows nothing more).
bool read_can_link(const std::string& name, CanLink& out);

}  // namespace trunk::fw
