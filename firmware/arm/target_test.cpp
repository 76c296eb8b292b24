// The firmware core's tests that run on the target (the emulated Cortex-M4F, under QEMU with
// semihosting) and, compiled from this same file, on the host: controllers, the trig functions, the
// transition core over a whole transition, and the node over the SLCAN port. Each check recomputes
// the law it tests; every float the core produced is folded into a digest (FNV-1a over the bits),
// which the CTest wrapper (trunk_tools.pil.target_tests) compares between the two builds: the same
// digest means the same bits on x86-64 and on the M4F.
//
// Output, one line each: "ok <name>" / "FAIL <name>: <what>", "digest <16 hex digits>",
// "instructions <name> <count>" (target only), then "passed N failed M". Exit status 0 when all pass.
// No heap, no printf: semihosting writes on the target, stdout on the host.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <new>

#include "app/firmware_node.hpp"
#include "app/transition_core.hpp"
#include "controllers/hip_pd_controller.hpp"
#include "controllers/hip_trajectory.hpp"
#include "controllers/stiffness_schedule.hpp"
#include "controllers/trig.hpp"
#include "decimal_text.hpp"
#include "e2e/e2e.hpp"
#include "hal/slcan_port.hpp"
#include "testing/protocol_frames.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

#if defined(__arm__)
#include "board.hpp"
#else
#include <cstdio>
#endif

namespace {

using namespace trunk::fw;

void out(const char* text) {
#if defined(__arm__)
  trunk::board::semihost_write(text);
#else
  std::fputs(text, stdout);
#endif
}

void out_uint(uint64_t v) {
  char buf[trunk::board::kDecimalTextSize];
  out(trunk::board::decimal_text(v, buf));
}

void out_hex64(uint64_t v) {
  char buf[17];
  for (int i = 15; i >= 0; --i) {
    buf[i] = "0123456789abcdef"[v & 0xFu];
    v >>= 4;
  }
  buf[16] = '\0';
  out(buf);
}

// ---- digest of everything computed ----
uint64_t g_digest = 0xcbf29ce484222325ull;
void fold(uint32_t bits) {
  for (int i = 0; i < 4; ++i) {
    g_digest ^= (bits >> (8 * i)) & 0xFFu;
    g_digest *= 0x100000001b3ull;
  }
}
void fold(float v) {
  uint32_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  fold(bits);
}

// ---- the runner ----
int g_passed = 0;
int g_failed = 0;
const char* g_failure = nullptr;

bool check(bool ok, const char* what) {
  if (!ok && g_failure == nullptr) g_failure = what;
  return ok;
}

void run(const char* name, void (*test)()) {
  g_failure = nullptr;
  test();
  if (g_failure == nullptr) {
    ++g_passed;
    out("ok ");
    out(name);
    out("\n");
  } else {
    ++g_failed;
    out("FAIL ");
    out(name);
    out(": ");
    out(g_failure);
    out("\n");
  }
}

constexpr double kPiD = 3.14159265358979323846;

// ---- tests ----

#if defined(__arm__)
// Under -icount shift=0 a SysTick count is kInstructionsPerSysTick instructions: 4000 NOPs (plus the
// two readings) must span 4000/40 = 100 counts, to within one count either side.
void systick_counts_instructions() {
  trunk::board::systick_start();
  const uint32_t t0 = trunk::board::systick_now();
  asm volatile(".rept 4000\n nop\n .endr" ::: "memory");
  const uint32_t t1 = trunk::board::systick_now();
  const uint32_t counts = trunk::board::systick_elapsed(t0, t1);
  const uint32_t expected = 4000u / trunk::board::kInstructionsPerSysTick;
  check(counts + 1u >= expected && counts <= expected + 1u, "4000 NOPs did not take 100 SysTick counts");
}
#endif

// The authenticated command's check on the target: RFC 4493's example 2 as a known answer, then one
// HOST_AUTH verified and one refused, timed (the README's figure: "instructions verify_host_auth N").
void authenticated_command_verifies() {
  const crypto::AesKey key = kTestKey;
  const uint8_t msg[16] = {0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96, 0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93, 0x17, 0x2a};
  const uint8_t want[16] = {0x07, 0x0a, 0x16, 0xb4, 0x6b, 0x4d, 0x41, 0x44, 0xf7, 0x9b, 0xdd, 0x9d, 0xd0, 0x4a, 0x28, 0x7c};
  uint8_t mac[crypto::kCmacBytes];
  check(crypto::aes_cmac(key, msg, sizeof msg, mac) && crypto::constant_time_equal(mac, want, 16),
        "AES-CMAC differs from RFC 4493 example 2");
  for (uint8_t b : mac) fold(static_cast<uint32_t>(b));
  trunk_can_host_cmd_t c{};
  c.command = TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE;
  const CanFrame cmd = testing::host_cmd_frame(c);
  const CanFrame auth = testing::host_auth_frame(cmd, key, 0xA5A5A5A5u, 7);
  uint8_t cmd_bytes[8], auth_bytes[8];
  std::memcpy(cmd_bytes, cmd.data, 8);
  std::memcpy(auth_bytes, auth.data, 8);
  CommandAuthenticator verifier{CommandAuthenticator::Config{}};
  verifier.set_boot_nonce(0xA5A5A5A5u);
  CommandAuthenticator::Verdict ok = CommandAuthenticator::Verdict::Failed;
#if defined(__arm__)
  // Eight verifications of eight counters: the SysTick's 40-instruction grain is small against their sum.
  uint8_t later[8][8];
  for (uint32_t k = 0; k < 8; ++k) {
    const CanFrame a = testing::host_auth_frame(cmd, key, 0xA5A5A5A5u, 8 + k);
    std::memcpy(later[k], a.data, 8);
  }
  trunk::board::systick_start();
  const uint32_t t0 = trunk::board::systick_now();
  ok = verifier.verify(cmd_bytes, auth_bytes, 0);
  bool all = true;
  for (uint32_t k = 0; k < 7; ++k) all = verifier.verify(cmd_bytes, later[k], 1 + k) == CommandAuthenticator::Verdict::Ok && all;
  const uint32_t counts = trunk::board::systick_elapsed(t0, trunk::board::systick_now());
  check(all, "a later counter did not verify");
  out("instructions verify_host_auth ");
  out_uint(static_cast<uint64_t>(counts) * trunk::board::kInstructionsPerSysTick / 8u);
  out("\n");
#else
  ok = verifier.verify(cmd_bytes, auth_bytes, 0);
#endif
  check(ok == CommandAuthenticator::Verdict::Ok, "a good HOST_AUTH did not verify");
  auth_bytes[7] ^= 0x80;
  auth_bytes[0] = 100;  // a fresh counter, the MAC wrong
  check(verifier.verify(cmd_bytes, auth_bytes, 1) == CommandAuthenticator::Verdict::Failed, "a forged MAC verified");
}

void trig_against_the_law() {
  // sin²+cos² = 1, sin(π/2 - x) = cos x, odd/even symmetry, over a sweep of [-8π, 8π].
  double worst = 0.0;
  for (int i = -20000; i <= 20000; ++i) {
    const float x = static_cast<float>(i) * 1.2566371e-3f;
    const float s = sin_f32(x);
    const float c = cos_f32(x);
    fold(s);
    fold(c);
    const double e = std::fabs(static_cast<double>(s) * s + static_cast<double>(c) * c - 1.0);
    if (e > worst) worst = e;
    check(sin_f32(-x) == -s && cos_f32(-x) == c, "sin is not odd or cos not even");
  }
  check(worst < 4.0e-7, "sin^2 + cos^2 differs from 1 by more than 4e-7");
  check(sin_f32(1.57079637f) == 1.0f && cos_f32(0.0f) == 1.0f, "sin(pi/2) or cos(0) is not 1");
  check(std::isnan(sin_f32(2.0f * kTrigMaxArg_rad)), "no NaN outside the domain");
}

void hip_trajectory_closed_form() {
  const HipTrajectory traj;
  const float ts_s = 0.15f;
  const double theta_max = kPiD / 2.0;
  for (int64_t t_us = -1000; t_us <= 160000; t_us += 250) {
    const HipTrajectory::Sample s = traj.sample(t_us, ts_s);
    fold(s.angle_rad);
    fold(s.velocity_rad_s);
    const double t = static_cast<double>(t_us) * 1e-6;
    const double ts = 0.15;
    const double angle = t <= 0.0 ? 0.0 : t >= ts ? theta_max : theta_max / 2.0 * (1.0 - std::cos(kPiD * t / ts));
    check(s.valid, "sample not valid");
    check(std::fabs(s.angle_rad - angle) < 2e-6, "angle off the closed form by more than 2e-6 rad");
  }
}

void stiffness_schedule_blend() {
  StiffnessSchedule::Params p;
  p.k_low = 200.0f;
  p.k_high = 5000.0f;
  p.ts_s = 0.15f;
  const StiffnessSchedule sched(p);
  check(sched.valid(), "schedule not valid");
  float previous = 0.0f;
  for (int64_t t_us = 0; t_us <= 1300000; t_us += 500) {
    const float k = sched.stiffness_at(t_us);
    fold(k);
    if (t_us < 750000) check(k == 200.0f, "not K_low before 5 Ts");
    if (t_us >= 1200000) check(k == 5000.0f, "not K_high after 8 Ts");
    check(k >= previous, "the blend is not monotonic");
    previous = k;
  }
}

void hip_pd_law() {
  HipPdController::Config c;
  c.torque_limit_Nm = 300.0f;
  const HipPdController pd(c);
  for (int i = 0; i < 400; ++i) {
    HipPdController::Inputs in;
    in.angle_rad = static_cast<float>(i) * 0.005f - 0.5f;
    in.velocity_rad_s = static_cast<float>(i % 17) * 0.3f - 2.0f;
    in.target_angle_rad = 0.8f;
    const HipPdController::Outputs o = pd.step(in);
    fold(o.torque_Nm);
    const double law = -1000.0 * (in.angle_rad - 0.8) - 5.0 * in.velocity_rad_s;
    const double limited = law > 300.0 ? 300.0 : law < -300.0 ? -300.0 : law;
    check(std::fabs(o.torque_Nm - limited) < 1e-3, "torque is not the PD law (limited)");
    check(o.saturated == (std::fabs(law) > 300.0), "saturation flag wrong");
  }
}

// A whole transition on the core: Idle -> Running (8 Ts) -> Hold -> Done, with a robot that follows
// θd one cycle late and a winch that applies its command.
void transition_core_whole_run() {
  FirmwareConfig config;
  TransitionCore core(config);
  check(core.init().config_error == ConfigError::None, "init refused the default configuration");
  check(core.state() == NodeState::Idle, "not Idle after init");
  SensorSnapshot sensors;
  sensors.arrived = Watchdog::Inputs{true, true, true, true};
  core.step(sensors);  // the robot reports once: START needs live inputs
  TransitionStateMachine::Params params;
  params.k_low = 200.0f;
  params.k_high = 5000.0f;
  params.ts_s = 0.15f;
  check(core.start(params) == CmdResult::Accepted, "START refused");
  sensors.sync_after_start = true;
  int64_t cycles_running = 0, cycles_hold = 0, cycles = 0;
  while (core.state() != NodeState::Done && cycles < 10000) {
    const Commands c = core.step(sensors);
    ++cycles;
    if (core.state() == NodeState::Running) ++cycles_running;
    if (core.state() == NodeState::Hold) ++cycles_hold;
    check(core.state() != NodeState::Fault, "the core faulted");
    fold(c.hip_torque_Nm);
    fold(c.winch_tension_N);
    fold(c.theta_d_rad);
    fold(c.stiffness_setpoint_Nm_per_rad);
    sensors.hip_angle_rad = c.theta_d_rad;
    sensors.tension_N = c.winch_tension_N;
    sensors.tension_measured = true;
  }
  check(core.state() == NodeState::Done, "the transition did not end in Done");
  // 8·Ts = 1.2 s of Running and the 2 s hold, at 1 kHz, to within a cycle at each switch.
  check(cycles_running >= 1199 && cycles_running <= 1201, "Running did not last 8 Ts");
  check(cycles_hold >= 1999 && cycles_hold <= 2001, "Hold did not last 2 s");
}

// A byte pipe looped back on itself, so that one SlcanPort's output is another's input.
class Pipe final : public SerialLink {
 public:
  bool read_byte(uint8_t& b) override {
    if (head_ == tail_) return false;
    b = buf_[head_++ % sizeof buf_];
    return true;
  }
  bool write_byte(uint8_t b) override {
    if (tail_ - head_ == sizeof buf_) return false;
    buf_[tail_++ % sizeof buf_] = b;
    return true;
  }

 private:
  uint8_t buf_[256] = {};
  uint32_t head_ = 0, tail_ = 0;
};

class Duplex final : public SerialLink {
 public:
  Duplex(Pipe& in, Pipe& out) : in_(in), out_(out) {}
  bool read_byte(uint8_t& b) override { return in_.read_byte(b); }
  bool write_byte(uint8_t b) override { return out_.write_byte(b); }

 private:
  Pipe& in_;
  Pipe& out_;
};

void send_or_fail(SlcanPort& port, uint32_t id, const uint8_t* data, uint8_t dlc) {
  CanFrame f{};
  f.id = id;
  f.dlc = dlc;
  std::memcpy(f.data, data, dlc);
  check(port.send(f) == CanStatus::Ok, "the host end refused a frame");
}
void send_or_fail(SlcanPort& port, const CanFrame& f) {
  check(port.send(f) == CanStatus::Ok, "the host end refused a frame");
}

// The node behind an adapter-role SlcanPort, driven from a host-role one: START and one cycle of
// sensor frames in, HIP_CMD / WINCH_CMD / FW_STATUS / HB_FW out, the torque the PD law of the first
// Running cycle.
void node_over_slcan() {
  static Pipe to_node, to_host;
  static Duplex node_link(to_node, to_host), host_link(to_host, to_node);
  alignas(SlcanPort) static unsigned char node_port_mem[sizeof(SlcanPort)];
  alignas(SlcanPort) static unsigned char host_port_mem[sizeof(SlcanPort)];
  alignas(FirmwareNode) static unsigned char node_mem[sizeof(FirmwareNode)];
  SlcanPort& node_port = *new (node_port_mem) SlcanPort(node_link, SlcanPort::Role::Adapter);
  SlcanPort& host = *new (host_port_mem) SlcanPort(host_link, SlcanPort::Role::Host);
  FirmwareConfig config;
  config.host_cmd_min_interval_cycles = 0;  // the Arm and the Start back to back
  FirmwareNode& node = *new (node_mem) FirmwareNode(config, node_port);
  constexpr uint32_t kNonce = 0x5EED0001u;
  check(node.init(kNonce), "node init failed");
  auto pump = [&] {
    for (int i = 0; i < 64 && (host.service() | node_port.service()); ++i) {
    }
  };
  // A frame before O is refused (BEL); after O it passes.
  uint8_t buf[8] = {};
  send_or_fail(host, 0x7FF, buf, 0);
  pump();
  check(host.counters().refusals_in == 1, "the closed adapter did not refuse a frame");
  check(host.send_command("O"), "cannot queue O");
  pump();

  uint8_t alive = 0;
  auto robot_cycle = [&] {
    send_or_fail(host, testing::sync_frame(trunk_can_sync_t{}));
    trunk_can_hip_fb_t hip{};
    hip.angle = trunk_can_hip_fb_angle_encode(-0.1f);
    hip.drive_state = TRUNK_CAN_HIP_FB_DRIVE_STATE_ENABLED_CHOICE;
    hip.alive_counter = alive;
    send_or_fail(host, testing::hip_fb_frame(hip));
    trunk_can_winch_fb_t winch{};
    winch.tension = trunk_can_winch_fb_tension_encode(100.0f);
    winch.winch_state = TRUNK_CAN_WINCH_FB_WINCH_STATE_ENABLED_CHOICE;
    winch.alive_counter = alive;
    send_or_fail(host, testing::winch_fb_frame(winch));  // with its E2E
    send_or_fail(host, testing::posture_1_frame(trunk_can_posture_1_t{}));
    ++alive;
    pump();
    node.poll();
    check(node.cycle_ready(), "the cycle's frames did not arrive through SLCAN");
    node.step();
    pump();
  };
  robot_cycle();  // Idle: the robot is live
  CanFrame f{};
  while (host.receive(f) == CanStatus::Ok) {
  }
  check(node.state() == NodeState::Idle, "not Idle after a robot cycle");

  trunk_can_host_cmd_t arm{};
  arm.command = TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE;
  const CanFrame arm_frame = testing::host_cmd_frame(arm);  // with its E2E, alive counter 0
  send_or_fail(host, arm_frame);
  send_or_fail(host, testing::host_auth_frame(arm_frame, kTestKey, kNonce, 1));
  trunk_can_host_cmd_t cmd{};
  cmd.command = TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE;
  cmd.alive_counter = 1;
  cmd.k_low = trunk_can_host_cmd_k_low_encode(200.0f);
  cmd.ts = trunk_can_host_cmd_ts_encode(0.15f);
  cmd.k_high = trunk_can_host_cmd_k_high_encode(5000.0f);
  const CanFrame start_frame = testing::host_cmd_frame(cmd);
  send_or_fail(host, start_frame);
  send_or_fail(host, testing::host_auth_frame(start_frame, kTestKey, kNonce, 2));
  robot_cycle();
  check(node.state() == NodeState::Running, "START over SLCAN did not start the transition");
  bool hip_cmd = false, winch_cmd = false, hb = false, status = false;
  while (host.receive(f) == CanStatus::Ok) {
    if (f.id == trunk::can::meta::kHipCmd.frame_id) {
      hip_cmd = true;
      trunk_can_hip_cmd_t h{};
      trunk_can_hip_cmd_unpack(&h, f.data, f.dlc);
      const float torque = trunk_can_hip_cmd_torque_cmd_decode(h.torque_cmd);
      fold(torque);
      // θd(0) = 0, θ = -0.1 rad, θ̇ = 0: τ = Kp·0.1 = 100 N·m, to the frame's resolution.
      check(std::fabs(torque - 100.0f) < 0.1f && h.enable == 1, "HIP_CMD is not the PD torque of the first cycle");
    }
    winch_cmd = winch_cmd || f.id == trunk::can::meta::kWinchCmd.frame_id;
    hb = hb || f.id == trunk::can::meta::kHbFw.frame_id;
    status = status || f.id == trunk::can::meta::kFwStatus.frame_id;
  }
  check(hip_cmd && winch_cmd && hb && status, "a frame of the node's cycle did not come back");
  check(node.telemetry().auth.verified == 2, "the Arm and the Start did not both verify");
  check(host.send_command("H"), "cannot queue H");
  pump();
  check(node_port.halt_requested(), "H did not reach the adapter");
}

}  // namespace

int main() {
#if defined(__arm__)
  run("systick_counts_instructions", systick_counts_instructions);
#endif
  run("trig_against_the_law", trig_against_the_law);
  run("authenticated_command_verifies", authenticated_command_verifies);
  run("hip_trajectory_closed_form", hip_trajectory_closed_form);
  run("stiffness_schedule_blend", stiffness_schedule_blend);
  run("hip_pd_law", hip_pd_law);
  run("transition_core_whole_run", transition_core_whole_run);
  run("node_over_slcan", node_over_slcan);
  out("digest ");
  out_hex64(g_digest);
  out("\npassed ");
  out_uint(static_cast<uint64_t>(g_passed));
  out(" failed ");
  out_uint(static_cast<uint64_t>(g_failed));
  out("\n");
#if defined(__arm__)
  trunk::board::semihost_exit(g_failed == 0);
#else
  return g_failed == 0 ? 0 : 1;
#endif
}
