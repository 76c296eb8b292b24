#include "hil/sim_control_server.hpp"

#include <poll.h>

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "hil/stop_signal.hpp"

namespace trunk::sim {

SimControlServer::SimControlServer(LcmLink* lcm, int can_fd, HilMode mode, const fw::LinuxClock& clock,
                                   bool accepts_control)
    : lcm_(lcm), can_fd_(can_fd), mode_(mode), clock_(clock), accepts_control_(accepts_control) {}

void SimControlServer::publish_status() {
  status_sent_us_ = now();
  if (!lcm_) return;
  trunk_lcm::lcmt_hil_status m;
  m.utime = wall_utime();
  m.state = state_;
  m.mode = hil_mode_name(mode_);
  m.cycle = run_ ? run_->cycle() : 0;
  m.t_s = run_ ? run_->twin().time_s() : 0.0;
  m.message = message_;
  lcm_->publish(m);
}

void SimControlServer::status(const std::string& state, const std::string& message) {
  if (state != state_ || message != message_) {
    std::fprintf(stderr, "trunk-twin: %s%s%s\n", state.c_str(), message.empty() ? "" : ": ", message.c_str());
  }
  state_ = state;
  message_ = message;
  publish_status();
}

void SimControlServer::handle_control() {
  if (!lcm_) return;
  for (const trunk_lcm::lcmt_sim_control& c : lcm_->take_control(0)) {
    if (!accepts_control_) {
      if (!told_ignored_) status(state_, "sim control ignored: this twin was started without --wait-sim-control");
      told_ignored_ = true;
      continue;
    }
    if (c.command == trunk_lcm::lcmt_sim_control::STOP) {
      if (in_run_) stop_requested_ = true;
    } else if (c.command == trunk_lcm::lcmt_sim_control::RESET) {
      if (in_run_) {
        status(state_, "sim control RESET ignored during a run (STOP first)");
      } else {
        pending_reset_ = c;
      }
    } else if (c.command == trunk_lcm::lcmt_sim_control::START) {
      if (in_run_) {
        status(state_, "sim control START ignored during a run");
      } else {
        pending_start_ = true;
      }
    }
  }
}

void SimControlServer::tick() {
  handle_control();
  if (now() - status_sent_us_ >= kStatusPeriod_us) publish_status();
}

void SimControlServer::wait_io(int64_t timeout_us) {
  if (timeout_us < 0) timeout_us = 0;
  pollfd fds[2]{};
  fds[0].fd = can_fd_;
  fds[0].events = POLLIN;
  nfds_t n = 1;
  if (lcm_) {
    fds[1].fd = lcm_->fd();
    fds[1].events = POLLIN;
    n = 2;
  }
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_us / 1000000);
  ts.tv_nsec = static_cast<long>(timeout_us % 1000000) * 1000;
  const int r = ::ppoll(fds, n, &ts, nullptr);
  if (r > 0 && n == 2 && (fds[1].revents & POLLIN) != 0) handle_control();
}

void SimControlServer::begin_run(const TwinCycle& run) {
  run_ = &run;
  stop_requested_ = false;
  in_run_ = true;
}

bool SimControlServer::wait_for_start(TwinConfig& config) {
  status("idle", "waiting for sim control (RESET, START) on " + std::string(kLcmControlChannel));
  pending_start_ = false;
  while (!stop_signalled()) {
    wait_io(kStatusPeriod_us);
    handle_control();
    if (pending_reset_) {
      TwinConfig next = config;
      try {
        apply_reset(next, *pending_reset_);
        check_ts_grid(next);
        config = next;
        status("idle", "reset: model " + config.robot.trunk.name + ", Ts " + fixed_text(config.ts_s) + " s, Kd " +
                           fixed_text(config.trunk_damping_Nms_rad, 2));
      } catch (const std::exception& e) {
        status("idle", std::string("RESET refused: ") + e.what());
      }
      pending_reset_.reset();
    }
    if (pending_start_) return true;
    if (now() - status_sent_us_ >= kStatusPeriod_us) publish_status();
  }
  return false;
}

void apply_reset(TwinConfig& config, const trunk_lcm::lcmt_sim_control& c) {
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

std::string fixed_text(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

void check_ts_grid(const TwinConfig& config) {
  const double steps = config.ts_s / 0.001;
  if (std::fabs(steps - std::round(steps)) > 1e-6) {
    throw std::invalid_argument("Ts must be a multiple of 0.001 s (HOST_CMD's resolution)");
  }
}

}  // namespace trunk::sim
