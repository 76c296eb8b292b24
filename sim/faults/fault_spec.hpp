// One vocabulary for the faults the twin injects, in SIL (the in-memory bus and the robot's nodes) and in
// HIL (the CAN gateway between the firmware's and the twin's bus, and the twin's nodes):
//
//   KIND:TARGET[:PARAMS]@START[+DURATION]
//
// START and DURATION in seconds of transition time (t = 0 at the host's START; negative: while the robot
// idles before it); no DURATION: until the end of the run. PARAMS: key=value pairs separated by ','.
//
// Bus faults (TARGET: a DBC frame name, an id 0x000..0x7FF, or `all`; busoff/silent: a node FW, HIP,
// WINCH, POSTURE, HOST; babble: the babbler's frame id):
//   drop       p=P (probability per frame, default 1) or burst=N (the next N frames), seed=S
//   delay      ms=M (each frame delivered M ms late)
//   duplicate  p=P: the frame twice
//   reorder    each frame swapped with the next of its id
//   corrupt    bits=B (default 1) flipped at random positions after the sender's CRC, p=P, seed=S
//   replay     age_ms=A (default 50): after each frame, the same frame as sent A ms before
//   dlc        dlc=N (default: the DBC's DLC - 1): the frame with the wrong length
//   babble     load=L (0 < L < 1, default 0.5): frames of id TARGET take L of the bus at top priority;
//              what no longer fits in a cycle waits for the next, a full transmit queue drops
//   busoff     the node leaves the bus (its frames are lost; the firmware's sends fail) and rejoins
//   silent     the node sends nothing
// Plant faults (played by the twin's nodes):
//   stuck:hip_encoder  offset:hip_encoder:rad=R  noise:hip_encoder:rad=R[,seed=S]  nan:hip_encoder
//   saturate:hip_drive:Nm=T   fault:hip_drive
//   stuck:tension  drift:tension:N_per_s=D  dropout:tension (reads 0 N)
//   jam:winch (the tension cannot change)  snap:string (the tension drops to 0)  stuck:posture
// Attacks on the authenticated commands (played by the SIL host, once, at START; no DURATION, no PARAMS; the
// attacker's frames continue the host's E2E stream, the worst case: E2E lets them through to the
// authentication):
//   attack:no-auth            a valid START with no HOST_AUTH (a script without the key)
//   attack:no-arm             a START signed with the right key and a fresh counter, no Arm before it
//   attack:replay-same-boot   the operator's Arm and Start of this boot sent again (START > 0: after them)
//   attack:replay-other-boot  an Arm and Start signed with the right key under another boot's nonce
//   attack:forged-mac         an Arm and Start with fresh counters and a made-up MAC
//   attack:wrong-key          a second host: an Arm and Start signed with another key
//
// A scenario file is JSON: {"faults": ["drop:SYNC:burst=1@0.1", ...]} (every entry one spec string).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace trunk::sim::faults {

enum class FaultKind : uint8_t {
  // bus
  Drop, Delay, Duplicate, Reorder, Corrupt, Replay, WrongDlc, Babble, BusOff, Silent,
  // plant
  EncoderStuck, EncoderOffset, EncoderNoise, EncoderNan, DriveSaturation, DriveFault,
  TensionStuck, TensionDrift, TensionDropout, WinchJam, StringSnap, PostureStuck,
  // attacks on the authenticated commands (the SIL host plays them)
  AttackNoAuth, AttackNoArm, AttackReplaySameBoot, AttackReplayOtherBoot, AttackForgedMac, AttackWrongKey,
};

enum class Node : uint8_t { None, Fw, Hip, Winch, Posture, Host };

struct FaultSpec {
  FaultKind kind = FaultKind::Drop;
  std::string text;             // the spec as given (normalised: no spaces)
  std::string target;           // as written (frame name, id, all, node, plant part)
  int32_t frame_id = -1;        // bus faults on one frame (and babble's own id); -1 = all frames
  Node node = Node::None;       // busoff / silent
  double start_s = 0.0;
  double duration_s = std::numeric_limits<double>::infinity();
  // Parameters (defaults as in the header comment).
  double probability = 1.0;
  uint32_t burst = 0;           // drop: 0 = by probability
  double delay_ms = 0.0;
  uint32_t bits = 1;
  double age_ms = 50.0;
  int32_t dlc = -1;             // -1: the DBC's DLC - 1
  double load = 0.5;
  double value = 0.0;           // offset/noise rad, saturation N·m, drift N/s
  uint64_t seed = 1;

  bool is_bus() const { return kind <= FaultKind::Silent; }
  bool is_attack() const { return kind >= FaultKind::AttackNoAuth; }
  // In whole microseconds, so that a window of cycles is exact: [start, start + duration).
  bool active_at(double t_s) const {
    const double t_us = std::round(t_s * 1e6), start_us = std::round(start_s * 1e6);
    return t_us >= start_us && (std::isinf(duration_s) || t_us < start_us + std::round(duration_s * 1e6));
  }
};

// Parses one spec; std::invalid_argument with a one-line message naming what is wrong.
// At most this many faults in one run (--fault and --fault-file together; host_tools' faults/spec.py: the same).
inline constexpr std::size_t kMaxFaultsPerRun = 64;

FaultSpec parse_fault_spec(const std::string& text);
// Reads a scenario file; std::invalid_argument (one line) if it cannot be read or an entry is bad.
std::vector<FaultSpec> read_fault_file(const std::string& path);

const char* kind_name(FaultKind kind);
const char* node_name(Node node);
// Frames of the DBC that a node sends.
bool node_sends(Node node, uint32_t frame_id);

// What was injected and when, for the run's JSON (`faults_injected`).
struct InjectionRecord {
  std::string spec;
  std::string kind;
  std::string target;
  double start_s = 0.0;
  double duration_s = 0.0;             // +inf: to the end
  double first_applied_t_s = std::numeric_limits<double>::quiet_NaN();  // NaN: never acted
  double last_applied_t_s = std::numeric_limits<double>::quiet_NaN();
  uint64_t frames_affected = 0;         // bus faults: frames dropped/changed/added; plant: cycles
};
nlohmann::ordered_json injections_json(const std::vector<InjectionRecord>& records);
void note_applied(InjectionRecord& record, double t_s, uint64_t count = 1);

}  // namespace trunk::sim::faults
