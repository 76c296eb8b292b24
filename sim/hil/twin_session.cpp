#include "hil/twin_session.hpp"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include "hal/linux_clock.hpp"
#include "hal/socketcan_port.hpp"
#include "hil/bus_listen.hpp"
#include "hil/hil_run.hpp"
#include "hil/lcm_link.hpp"
#include "hil/lockstep_runner.hpp"
#include "hil/observing_port.hpp"
#include "hil/realtime_runner.hpp"
#include "hil/sim_control_server.hpp"
#include "sil/twin_cycle.hpp"

namespace trunk::sim {

struct TwinSession::Impl {
  TwinOptions opt;
  fw::LinuxClock clock;
  fw::SocketCanPort can;
  BusObserver observer;
  std::unique_ptr<ObservingPort> port;
  std::unique_ptr<LcmLink> lcm;
  std::unique_ptr<SimControlServer> server;
  std::unique_ptr<TwinCycle> tc;

  explicit Impl(TwinOptions o) : opt(std::move(o)) {}

  int64_t now() const { return static_cast<int64_t>(clock.now_us()); }

  void output(const HilReport& r) {
    const std::string js = report_json(r);
    if (opt.json) std::cout << js << std::endl;
    if (!opt.result_path.empty()) {
      std::ofstream f(opt.result_path);
      f << js << "\n";
      if (!f) std::fprintf(stderr, "trunk-twin: cannot write %s\n", opt.result_path.c_str());
    }
    if (lcm) {
      publish_params();  // again with the result: a logger that joined after the run began still has them
      lcm->publish(run_result_message(r));
    }
  }

  // The run's parameters on TRUNK_RUN_PARAMS (an LCM log then says how to read itself: hil-trace's Ts).
  void publish_params() {
    if (!lcm || !tc) return;
    const bool realtime = opt.mode == HilMode::Realtime;
    lcm->publish(make_run_params(tc->twin().config(), hil_mode_name(opt.mode), realtime ? opt.time_scale : 1.0));
  }

  // Listen first: the twin answers as the robot's nodes only on a bus where none of them is.
  bool bus_is_free() {
    const auto window_us = static_cast<uint64_t>(opt.listen_ms * 1000.0);
    const ListenResult r = listen_for_robot_nodes(can, clock, window_us, [this](uint64_t timeout_us) {
      can.wait_readable(static_cast<uint32_t>(timeout_us));
    });
    if (!r.node_heard) return true;
    std::fprintf(stderr,
                 "trunk-twin: error: %s heard on %s (id 0x%03x): this bus already has a %s node (a robot, or another "
                 "twin), which the twin would answer for; it will not (--listen-ms 0 skips this check)\n",
                 r.frame_name, opt.iface.c_str(), static_cast<unsigned>(r.frame_id), r.node);
    return false;
  }

  int serve() {
    const fw::SocketCanOpenStatus st = can.open(opt.iface.c_str());
    if (st != fw::SocketCanOpenStatus::Ok) {
      std::fprintf(stderr, "trunk-twin: error: cannot open CAN interface %s: %s (errno %d)\n", opt.iface.c_str(),
                   fw::socketcan_open_status_name(st), can.last_errno());
      return 2;
    }
    if (opt.listen_ms > 0.0 && !bus_is_free()) return 2;
    port = std::make_unique<ObservingPort>(can, [this](const fw::CanFrame& f) { observer.on_frame(f, now()); });
    if (opt.lcm) {
      try {
        lcm = std::make_unique<LcmLink>(opt.lcm_url);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "trunk-twin: error: %s\n", e.what());
        return 2;
      }
    }
    server = std::make_unique<SimControlServer>(lcm.get(), can.fd(), opt.mode, clock, opt.wait_sim_control);
    TwinConfig config = opt.twin;
    int exit_code = 0;
    do {
      if (opt.wait_sim_control && !server->wait_for_start(config)) break;
      try {
        check_ts_grid(config);
        RobotNodesConfig nodes;
        nodes.command_timeout_cycles = opt.drive_timeout_cycles;
        nodes.quick_stop_damping_Nms_rad = opt.drive_quick_stop_damping_Nms_rad;
        tc = std::make_unique<TwinCycle>(config, nodes, *port);
        if (!opt.faults.empty()) tc->set_plant_faults(opt.faults);
      } catch (const std::invalid_argument& e) {
        if (!opt.wait_sim_control) {
          std::fprintf(stderr, "trunk-twin: error: %s\n", e.what());
          return 2;
        }
        server->status("failed", e.what());
        continue;
      }
      server->begin_run(*tc);
      publish_params();
      HilRun run(opt, clock, *port, observer, lcm.get(), *server, *tc);
      if (opt.mode == HilMode::Lockstep) {
        run_lockstep(run);
      } else {
        run_realtime(run);
      }
      server->end_run();
      run.report.lockstep_turns = opt.lockstep_turns;
      if (!opt.faults.empty()) run.report.plant_faults = tc->nodes().plant_fault_records();
      run.report.faulted = opt.lockstep_turns;  // behind the fault gateway
      run.report.drive_state = drive_state_name(tc->nodes().hip_state());
      const HilReport& r = run.report;
      output(r);  // before the status: whoever sees "finished" finds the result written
      server->status(r.hil_ok ? "finished" : (r.stopped ? "stopped" : "failed"),
                     r.hil_ok ? std::string("outcome ") + outcome_name(r.run.outcome) : r.hil_failure);
      if (!r.hil_ok) exit_code = 1;
    } while (opt.wait_sim_control && !stop_signalled());
    return exit_code;
  }
};

TwinSession::TwinSession(TwinOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
TwinSession::~TwinSession() = default;
int TwinSession::run() { return impl_->serve(); }

}  // namespace trunk::sim
