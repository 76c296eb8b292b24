#include "hil/twin_session.hpp"

#include "run_result_json.hpp"

#include <poll.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "hal/linux_clock.hpp"
#include "hil/lcm_link.hpp"
#include "hil/observing_port.hpp"
#include "sil/twin_cycle.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {

namespace {

std::atomic<bool> g_stop{false};

constexpr int64_t kStatusPeriod_us = 100000;  // TRUNK_HIL_STATUS while nothing changes
constexpr int64_t kStartStatusCycles = 50;    // realtime: FW_STATUS must answer the START within this

const char* fw_state_name(uint8_t s) {
  switch (s) {
    case TRUNK_CAN_FW_STATUS_STATE_BOOT_CHOICE: return "Boot";
    case TRUNK_CAN_FW_STATUS_STATE_IDLE_CHOICE: return "Idle";
    case TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE: return "Running";
    case TRUNK_CAN_FW_STATUS_STATE_HOLD_CHOICE: return "Hold";
    case TRUNK_CAN_FW_STATUS_STATE_DONE_CHOICE: return "Done";
    case TRUNK_CAN_FW_STATUS_STATE_FAULT_CHOICE: return "Fault";
    default: return "?";
  }
}

const char* cmd_result_name(uint8_t r) {
  static const char* names[] = {"Accepted",  "TsOutOfRange", "KLowOutOfRange", "KHighOutOfRange",
                                "NotFinite", "WrongState",   "UnknownCommand"};
  return r < 7 ? names[r] : "?";
}


std::string json_percentiles(const Percentiles& p) {
  return "{\"p50\": " + json_number(p.p50) + ", \"p99\": " + json_number(p.p99) + ", \"max\": " + json_number(p.max) +
         ", \"count\": " + std::to_string(p.count) + "}";
}

std::string fmt(double v, int digits = 3) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

}  // namespace

void request_stop() { g_stop = true; }

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.count = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const auto i = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  p.p50 = rank(0.5);
  p.p99 = rank(0.99);
  p.max = v.back();
  return p;
}

std::string report_json(const HilReport& r) {
  const RunResult& run = r.run;
  const TwinConfig& tw = r.twin;
  std::ostringstream js;
  // The keys of `trunk-sim run --json` (one writer: run_result_json.hpp), then the HIL session's.
  RunJsonExtras extras;
  extras.cycles = r.cycles;
  extras.wall_s = r.wall_s;
  extras.firmware_state = r.fw_state_seen;
  extras.firmware_faults = r.fw_faults_seen;
  if (r.start) {
    extras.k_low_Nm_rad = r.start->k_low_Nm_rad;
    extras.k_high_Nm_rad = r.start->k_high_Nm_rad;
  }
  js << run_json_open(run, tw, extras);
  js << ", \"mode\": " << json_string(hil_mode_name(r.mode)) << ", \"time_scale\": " << json_number(r.time_scale) << ", \"hil_ok\": " << (r.hil_ok ? "true" : "false")
     << ", \"hil_failure\": " << json_string(r.hil_failure) << ", \"stopped\": " << (r.stopped ? "true" : "false")
     << ", \"start_wait_ms\": " << r.start_wait_ms << ", \"late_frames\": " << r.late_frames
     << ", \"missing_frames\": " << r.missing_frames << ", \"lockstep_timeouts\": " << r.lockstep_timeouts
     << ", \"deadline_misses\": " << r.deadline_misses << ", \"cycle_time_us\": " << json_percentiles(r.cycle_time_us)
     << ", \"cycle_jitter_us\": " << json_percentiles(r.cycle_jitter_us)
     << ", \"firmware_response_us\": " << json_percentiles(r.response_us)
     << ", \"last_command_t_s\": " << json_optional(r.last_command_t_s)
     << ", \"drive_zero_torque_t_s\": " << json_optional(r.drive_zero_torque_t_s)
     << ", \"hb_fw_fault_seen\": " << (r.hb_fw_fault_seen ? "true" : "false")
     << ", \"bus_frames_rx\": " << r.bus_frames_rx << ", \"bus_errors\": " << r.bus_errors
     << ", \"nodes\": {\"hip_cmd_accepted\": " << r.nodes.hip_cmd_accepted
     << ", \"winch_cmd_accepted\": " << r.nodes.winch_cmd_accepted << ", \"rejected_dlc\": " << r.nodes.rejected_dlc
     << ", \"rejected_e2e\": " << r.nodes.rejected_e2e << ", \"send_failures\": " << r.nodes.send_failures
     << ", \"cycles_without_hip_cmd\": " << r.nodes.cycles_without_hip_cmd
     << ", \"cycles_without_winch_cmd\": " << r.nodes.cycles_without_winch_cmd << "}"
     << ", \"lcm_states_published\": " << r.lcm_states_published
     << ", \"lcm_publish_failures\": " << r.lcm_publish_failures << "}";
  return js.str();
}

struct TwinSession::Impl {
  TwinOptions opt;
  fw::LinuxClock clock;
  fw::SocketCanPort can;
  BusObserver observer;
  std::unique_ptr<ObservingPort> port;
  std::unique_ptr<LcmLink> lcm;
  LcmLinkCounters lcm_at_begin;  // the link's counters when this run began
  std::unique_ptr<TwinCycle> tc;
  bool stop_requested = false;  // sim-control STOP
  std::optional<trunk_lcm::lcmt_sim_control> pending_reset;
  bool pending_start = false;
  std::string status_state;
  std::string status_message;
  int64_t status_sent_us = 0;
  bool in_run = false;

  explicit Impl(TwinOptions o) : opt(std::move(o)) {}

  int64_t now() const { return static_cast<int64_t>(clock.now_us()); }
  bool stopping() const { return g_stop || stop_requested; }

  void publish_status() {
    status_sent_us = now();
    if (!lcm) return;
    trunk_lcm::lcmt_hil_status m;
    m.utime = wall_utime();
    m.state = status_state;
    m.mode = hil_mode_name(opt.mode);
    m.cycle = tc ? tc->cycle() : 0;
    m.t_s = tc ? tc->twin().time_s() : 0.0;
    m.message = status_message;
    lcm->publish(m);
  }

  void status(const std::string& state, const std::string& message = "") {
    if (state != status_state || message != status_message) {
      std::fprintf(stderr, "trunk-twin: %s%s%s\n", state.c_str(), message.empty() ? "" : ": ", message.c_str());
    }
    status_state = state;
    status_message = message;
    publish_status();
  }

  void handle_control() {
    if (!lcm) return;
    for (const trunk_lcm::lcmt_sim_control& c : lcm->take_control(0)) {
      if (c.command == trunk_lcm::lcmt_sim_control::STOP) {
        if (in_run) stop_requested = true;
      } else if (c.command == trunk_lcm::lcmt_sim_control::RESET) {
        if (in_run) {
          status(status_state, "sim control RESET ignored during a run (STOP first)");
        } else {
          pending_reset = c;
        }
      } else if (c.command == trunk_lcm::lcmt_sim_control::START) {
        if (in_run) {
          status(status_state, "sim control START ignored during a run");
        } else {
          pending_start = true;
        }
      }
    }
  }

  // Every cycle: sim control, and the status every kStatusPeriod_us.
  void tick() {
    handle_control();
    if (now() - status_sent_us >= kStatusPeriod_us) publish_status();
  }

  // Waits until the CAN socket or LCM has something, or timeout_us passed; handles LCM.
  void wait_io(int64_t timeout_us) {
    if (timeout_us < 0) timeout_us = 0;
    pollfd fds[2]{};
    fds[0].fd = can.fd();
    fds[0].events = POLLIN;
    nfds_t n = 1;
    if (lcm) {
      fds[1].fd = lcm->fd();
      fds[1].events = POLLIN;
      n = 2;
    }
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(timeout_us / 1000000);
    ts.tv_nsec = static_cast<long>(timeout_us % 1000000) * 1000;
    const int r = ::ppoll(fds, n, &ts, nullptr);
    if (r > 0 && n == 2 && (fds[1].revents & POLLIN) != 0) handle_control();
  }

  void drain() {
    fw::CanFrame f{};
    while (port->receive(f) == fw::CanStatus::Ok) {
    }
  }

  void fail(HilReport& r, const std::string& why) {
    if (r.hil_ok) {
      r.hil_ok = false;
      r.hil_failure = why;
    }
  }

  void publish_state() {
    if (!lcm || tc->cycle() % opt.lcm_decimate != 0) return;
    const char* phase = tc->finished() ? "finished" : (tc->twin().time_s() < 0.0 ? "settling" : "running");
    lcm->publish(make_twin_state(tc->twin(), tc->nodes(), observer.last_hip_torque_cmd_Nm(), phase));
  }

  std::string t_text() const { return "t = " + fmt(tc->twin().time_s()) + " s"; }

  // The START's parameters against the twin's; the firmware's answer to it.
  bool check_start_params(HilReport& r) {
    const HostStart& s = observer.start();
    if (std::fabs(s.ts_s - tc->twin().config().ts_s) > 5e-4) {
      fail(r, "the host's START has Ts = " + fmt(s.ts_s) + " s, the twin runs Ts = " + fmt(tc->twin().config().ts_s) +
                  " s (the support is removed at the twin's Ts)");
      return false;
    }
    return true;
  }

  // 1 = started, 0 = not answered yet, -1 = refused / not started (failure recorded).
  // allow_pending: real time, where the firmware may answer (Idle, start pending) before the SYNC that
  // starts it; in lockstep its answer comes in the cycle of t = 0 and must say Running.
  int check_start_answer(HilReport& r, bool allow_pending = false) {
    if (!observer.status_after_start()) return 0;
    const uint8_t state = observer.fw_state();
    const uint8_t result = observer.fw_cmd_result();
    if (result != TRUNK_CAN_FW_STATUS_CMD_RESULT_ACCEPTED_CHOICE) {
      fail(r, std::string("the firmware refused the START: ") + cmd_result_name(result));
      return -1;
    }
    if (allow_pending && state == TRUNK_CAN_FW_STATUS_STATE_IDLE_CHOICE) return 1;
    if (state != TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE) {
      fail(r, std::string("the firmware accepted the START but is ") + fw_state_name(state) +
                  " at the cycle of t = 0 (the START and the SYNC crossed: not in lockstep)");
      return -1;
    }
    return 1;
  }

  void check_drive(HilReport& r, bool& fw_lost) {
    if (fw_lost || tc->nodes().hip_state() != DriveState::CommandTimeout) return;
    fw_lost = true;
    r.drive_zero_torque_t_s = tc->twin().time_s();
    fail(r, "firmware lost: no HIP_CMD for " + std::to_string(opt.drive_timeout_cycles) +
                " cycles, the hip drive applies zero torque from " + t_text());
    status("failed", r.hil_failure);
  }

  void begin_report(HilReport& r) {
    r = HilReport{};
    r.mode = opt.mode;
    r.time_scale = opt.mode == HilMode::Realtime ? opt.time_scale : 1.0;
    r.model = tc->twin().config().robot.trunk.name;
    r.twin = tc->twin().config();
    observer = BusObserver{};
    lcm_at_begin = lcm ? lcm->counters() : LcmLinkCounters{};
  }

  void end_report(HilReport& r, int64_t t_begin, std::vector<double>& cycle_times, std::vector<double>& jitter) {
    observer.end_cycle();
    r.run = tc->twin().result();
    r.cycles = tc->cycle();
    r.wall_s = static_cast<double>(now() - t_begin) * 1e-6;
    r.late_frames = observer.late_frames();
    r.missing_frames = observer.missing_frames();
    r.cycle_time_us = percentiles(cycle_times);
    r.cycle_jitter_us = percentiles(jitter);
    r.response_us = percentiles(observer.response_us());
    r.fw_state_seen = observer.fw_status_seen() ? fw_state_name(observer.fw_state()) : "";
    r.fw_faults_seen = observer.fw_fault_flags();
    r.hb_fw_fault_seen = observer.hb_fw_fault();
    r.bus_frames_rx = observer.frames();
    r.bus_errors = port->bus_errors();
    r.nodes = tc->nodes().counters();
    if (lcm) {
      r.lcm_states_published = lcm->counters().states_published - lcm_at_begin.states_published;
      r.lcm_publish_failures = lcm->counters().publish_failures - lcm_at_begin.publish_failures;
    }
    if (r.stopped) fail(r, "stopped before the end of the run");
  }

  // Lockstep: waits at t = 0 for the START (frames are observed, not given to the nodes).
  bool wait_for_start(HilReport& r) {
    status("waiting_start", "send HOST_CMD Start on " + opt.iface);
    const int64_t t0 = now();
    const auto deadline = t0 + static_cast<int64_t>(opt.start_timeout_s * 1e6);
    fw::CanFrame f{};
    while (!observer.start_seen()) {
      if (stopping()) {
        r.stopped = true;
        return false;
      }
      const int64_t t = now();
      if (t >= deadline) {
        fail(r, "no START from the host within " + fmt(opt.start_timeout_s, 1) + " s of t = 0");
        return false;
      }
      wait_io(std::min<int64_t>(deadline - t, kStatusPeriod_us));
      while (port->receive(f) == fw::CanStatus::Ok) {
        if (f.id == can::meta::kHipCmd.frame_id || f.id == can::meta::kWinchCmd.frame_id) {
          fail(r, "the firmware stepped while the twin waited at t = 0 (its lockstep --silence-ms is shorter than "
                  "the wait): not in lockstep");
        }
      }
      tick();
    }
    r.start = observer.start();
    r.start_wait_ms = (now() - t0) / 1000;
    return check_start_params(r);
  }

  HilReport run_lockstep() {
    HilReport r;
    begin_report(r);
    const int64_t start_cycle = tc->twin().config().settle_cycles();
    const auto wait_us = static_cast<int64_t>(opt.wait_ms * 1000.0);
    std::vector<double> cycle_times, jitter;
    const int64_t t_begin = now();
    status("settling");
    drain();  // right before the first SYNC: what came before is no answer to it
    bool started = false, fw_lost = false, have_interval = false;
    int64_t last_sync = 0;
    while (!tc->finished()) {
      if (stopping()) {
        r.stopped = true;
        break;
      }
      const int64_t k = tc->cycle();
      const bool start_cycle_now = k == start_cycle && !started;
      if (start_cycle_now) {
        if (!wait_for_start(r)) break;
        if (opt.start_guard_us > 0.0) clock.sleep_until_us(clock.now_us() + static_cast<uint64_t>(opt.start_guard_us));
        started = true;
        have_interval = false;  // the wait for the host is no cycle time
        status("running");
      }
      const int64_t t_sync = now();
      if (have_interval) cycle_times.push_back(static_cast<double>(t_sync - last_sync));
      have_interval = true;
      last_sync = t_sync;
      observer.end_cycle();
      observer.begin_cycle(t_sync);
      tc->send_cycle_frames();
      tc->poll();
      if (!fw_lost) {
        const int64_t deadline = t_sync + wait_us;
        while (!tc->commands_complete() && !stopping()) {
          const int64_t t = now();
          if (t >= deadline) break;
          wait_io(deadline - t);
          tc->poll();
        }
        if (tc->commands_complete()) {
          r.last_command_t_s = tc->twin().time_s();
        } else if (!stopping()) {
          ++r.lockstep_timeouts;
          fail(r, "no HIP_CMD/WINCH_CMD within " + fmt(opt.wait_ms, 0) + " ms of the SYNC at " + t_text() +
                      " (cycle " + std::to_string(k) + ")");
        }
      }
      if (start_cycle_now && check_start_answer(r) != 1) {
        if (r.hil_failure.empty()) fail(r, "no FW_STATUS answered the START in the cycle of t = 0");
        break;
      }
      check_drive(r, fw_lost);
      tc->step();
      publish_state();
      tick();
    }
    const double median = percentiles(cycle_times).p50;
    for (double c : cycle_times) jitter.push_back(std::fabs(c - median));
    end_report(r, t_begin, cycle_times, jitter);
    return r;
  }

  HilReport run_realtime() {
    HilReport r;
    begin_report(r);
    const int64_t start_cycle = tc->twin().config().settle_cycles();
    const auto period = static_cast<int64_t>(std::llround(tc->twin().config().control_period_s * 1e6 * opt.time_scale));
    std::vector<double> cycle_times, jitter;
    const int64_t t_begin = now();
    status("settling");
    drain();
    bool holding = false, started = false, fw_lost = false, first = true, interval_ok = false;
    int64_t start_check_cycles = -1;  // cycles since the START's SYNC while its answer is awaited
    int64_t hold_since = 0;
    int64_t next = now();
    int64_t prev = 0;
    for (;;) {
      while (!stopping()) {
        const int64_t t = now();
        if (t >= next) break;
        wait_io(next - t);
        tc->poll();
      }
      if (stopping()) {
        r.stopped = true;
        break;
      }
      const int64_t tb = now();
      tc->poll();
      if (!first) {
        if (tb - next >= period) ++r.deadline_misses;
        if (interval_ok) {
          cycle_times.push_back(static_cast<double>(tb - prev));
          jitter.push_back(std::fabs(static_cast<double>(tb - prev - period)));
        }
        if (!holding) {
          if (tc->commands_complete()) r.last_command_t_s = tc->twin().time_s();
          check_drive(r, fw_lost);
          tc->step();
          publish_state();
          if (tc->finished()) break;
        }
      }
      first = false;
      interval_ok = true;
      if (!started && tc->cycle() == start_cycle) {
        if (!holding) {
          holding = true;
          hold_since = tb;
          status("waiting_start", "send HOST_CMD Start on " + opt.iface);
        }
        if (observer.start_seen()) {
          holding = false;
          started = true;
          r.start = observer.start();
          r.start_wait_ms = (tb - hold_since) / 1000;
          if (!check_start_params(r)) break;
          start_check_cycles = 0;
          status("running");
        } else if (tb - hold_since > static_cast<int64_t>(opt.start_timeout_s * 1e6)) {
          fail(r, "no START from the host within " + fmt(opt.start_timeout_s, 1) + " s of t = 0");
          break;
        }
      }
      if (start_check_cycles >= 0) {
        const int a = check_start_answer(r, true);
        if (a == 1) {
          start_check_cycles = -1;
        } else if (a < 0) {
          break;
        } else if (++start_check_cycles > kStartStatusCycles) {
          fail(r, "no FW_STATUS answered the START within " + std::to_string(kStartStatusCycles) + " cycles");
          break;
        }
      }
      prev = tb;
      observer.end_cycle();
      observer.begin_cycle(tb);
      tc->send_cycle_frames();
      next += period;
      while (next <= now()) next += period;  // boundaries missed entirely: skipped, counted above
      tick();
    }
    end_report(r, t_begin, cycle_times, jitter);
    return r;
  }

  void output(const HilReport& r) {
    const std::string js = report_json(r);
    if (opt.json) std::cout << js << std::endl;
    if (!opt.result_path.empty()) {
      std::ofstream f(opt.result_path);
      f << js << "\n";
      if (!f) std::fprintf(stderr, "trunk-twin: cannot write %s\n", opt.result_path.c_str());
    }
    if (lcm) {
      trunk_lcm::lcmt_run_result m;
      m.utime = wall_utime();
      m.outcome = outcome_name(r.run.outcome);
      m.success = r.run.success;
      m.failure_detail = r.run.failure_detail;
      m.t_failure_s = r.run.t_failure_s.value_or(std::nan(""));
      m.peak_hip_torque_Nm = r.run.peak_hip_torque_Nm;
      m.peak_hip_torque_t_s = r.run.peak_hip_torque_t_s;
      m.n_joints = static_cast<int32_t>(r.run.peak_trunk_torque_Nm.size());
      m.peak_trunk_torque_Nm = r.run.peak_trunk_torque_Nm;
      m.is_static = r.run.is_static;
      m.t_upright_s = r.run.t_upright_s.value_or(std::nan(""));
      m.t_end_s = r.run.t_end_s;
      m.steps = r.run.physics_steps;
      m.cycles = r.cycles;
      m.wall_s = r.wall_s;
      m.total_mass_kg = r.run.total_mass_kg;
      m.settled_vertical_force_N = r.run.settled_vertical_force_N;
      m.trajectory_sha256 = r.run.trajectory_sha256;
      m.mode = hil_mode_name(r.mode);
      m.hil_ok = r.hil_ok;
      m.hil_failure = r.hil_failure;
      m.late_frames = static_cast<int64_t>(r.late_frames);
      m.missing_frames = static_cast<int64_t>(r.missing_frames);
      m.cycle_time_p50_us = r.cycle_time_us.p50;
      m.cycle_time_p99_us = r.cycle_time_us.p99;
      m.cycle_time_max_us = r.cycle_time_us.max;
      m.cycle_jitter_p50_us = r.cycle_jitter_us.p50;
      m.cycle_jitter_p99_us = r.cycle_jitter_us.p99;
      m.cycle_jitter_max_us = r.cycle_jitter_us.max;
      lcm->publish(m);
    }
  }

  // A sim-control RESET's parameters onto `config` (NaN / "" keep the value).
  static void apply_reset(TwinConfig& config, const trunk_lcm::lcmt_sim_control& c) {
    if (!c.model.empty()) apply_model(config, c.model);
    if (!c.support.empty()) config.support = parse_support_mode(c.support);
    auto set = [](double& field, double v) {
      if (!std::isnan(v)) field = v;
    };
    set(config.ts_s, c.ts_s);
    set(config.trunk_damping_Nms_rad, c.kd_Nms_rad);
    set(config.tension_tau_s, c.tension_tau_s);
    set(config.settle_s, c.settle_s);
    set(config.hold_s, c.hold_s);
    set(config.robot.head_mass_kg, c.head_mass_kg);
    config.validate();
  }

  static void check_ts_grid(const TwinConfig& config) {
    const double steps = config.ts_s / 0.001;
    if (std::fabs(steps - std::round(steps)) > 1e-6) {
      throw std::invalid_argument("Ts must be a multiple of 0.001 s (HOST_CMD's resolution)");
    }
  }

  bool wait_for_sim_control(TwinConfig& config) {
    status("idle", "waiting for sim control (RESET, START) on " + std::string(kLcmControlChannel));
    pending_start = false;
    while (!g_stop) {
      wait_io(kStatusPeriod_us);
      handle_control();
      if (pending_reset) {
        TwinConfig next = config;
        try {
          apply_reset(next, *pending_reset);
          check_ts_grid(next);
          config = next;
          status("idle", "reset: model " + config.robot.trunk.name + ", Ts " + fmt(config.ts_s) + " s, Kd " +
                             fmt(config.trunk_damping_Nms_rad, 2));
        } catch (const std::exception& e) {
          status("idle", std::string("RESET refused: ") + e.what());
        }
        pending_reset.reset();
      }
      if (pending_start) return true;
      if (now() - status_sent_us >= kStatusPeriod_us) publish_status();
    }
    return false;
  }

  int serve() {
    const fw::SocketCanOpenStatus st = can.open(opt.iface.c_str());
    if (st != fw::SocketCanOpenStatus::Ok) {
      std::fprintf(stderr, "trunk-twin: error: cannot open CAN interface %s: %s (errno %d)\n", opt.iface.c_str(),
                   fw::socketcan_open_status_name(st), can.last_errno());
      return 2;
    }
    port = std::make_unique<ObservingPort>(can, [this](const fw::CanFrame& f) { observer.on_frame(f, now()); });
    if (opt.lcm) {
      try {
        lcm = std::make_unique<LcmLink>(opt.lcm_url);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "trunk-twin: error: %s\n", e.what());
        return 2;
      }
    }
    TwinConfig config = opt.twin;
    int exit_code = 0;
    do {
      if (opt.wait_sim_control && !wait_for_sim_control(config)) break;
      try {
        check_ts_grid(config);
        tc = std::make_unique<TwinCycle>(config, opt.drive_timeout_cycles, *port);
      } catch (const std::invalid_argument& e) {
        if (!opt.wait_sim_control) {
          std::fprintf(stderr, "trunk-twin: error: %s\n", e.what());
          return 2;
        }
        status("failed", e.what());
        continue;
      }
      stop_requested = false;
      in_run = true;
      const HilReport r = opt.mode == HilMode::Lockstep ? run_lockstep() : run_realtime();
      in_run = false;
      output(r);  // before the status: whoever sees "finished" finds the result written
      status(r.hil_ok ? "finished" : (r.stopped ? "stopped" : "failed"),
             r.hil_ok ? std::string("outcome ") + outcome_name(r.run.outcome) : r.hil_failure);
      if (!r.hil_ok) exit_code = 1;
    } while (opt.wait_sim_control && !g_stop);
    return exit_code;
  }
};

TwinSession::TwinSession(TwinOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
TwinSession::~TwinSession() = default;
int TwinSession::run() { return impl_->serve(); }

}  // namespace trunk::sim
