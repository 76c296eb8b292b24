#include "sil/sil_runner.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "app/firmware_node.hpp"
#include "hal/in_memory_bus.hpp"
#include "sil/host_command.hpp"

namespace trunk::sim {
namespace {

constexpr size_t kFirmwarePort = 0;
constexpr size_t kRobotPort = 1;
constexpr size_t kHostPort = 2;

void validate(const SilConfig& c) {
  c.twin.validate();
  if (!std::isfinite(c.k_low_Nm_rad) || !std::isfinite(c.k_high_Nm_rad)) {
    throw std::invalid_argument("K_low and K_high must be finite numbers");
  }
  const double period_us = c.twin.control_period_s * 1e6;
  if (std::fabs(period_us - static_cast<double>(c.firmware.control_period_us)) > 1e-6) {
    throw std::invalid_argument("the firmware's control period (" + std::to_string(c.firmware.control_period_us) +
                                " us) differs from the twin's (" + std::to_string(period_us) + " us)");
  }
  if (c.drive_command_timeout_cycles == 0) throw std::invalid_argument("drive command timeout must be >= 1 cycle");
}

}  // namespace

SilResult run_sil(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle) {
  validate(config);
  const auto wall_start = std::chrono::steady_clock::now();

  Twin twin(config.twin);
  fw::InMemoryBus bus(fw::InMemoryBus::Config{3, 64, 0});
  fw::FirmwareNode firmware(config.firmware, bus.port(kFirmwarePort));
  if (!firmware.init()) {
    throw std::invalid_argument(std::string("the firmware refused its configuration: ") +
                                fw::to_string(firmware.telemetry().config_error));
  }
  RobotNodesConfig nodes_config;
  nodes_config.trunk_links = twin.trunk_links();
  nodes_config.command_timeout_cycles = config.drive_command_timeout_cycles;
  nodes_config.initial_tension_command_N = twin.ground_truth().tension_command_N;
  RobotNodes nodes(nodes_config, bus.port(kRobotPort));
  fw::InMemoryBus::Port& host = bus.port(kHostPort);

  const int64_t start_cycle = config.twin.settle_cycles();
  SilResult out;
  RobotCommands applied{};
  std::vector<double> pitch;
  while (!twin.finished()) {
    if (twin.cycle() == start_cycle) {
      HostCommandArgs start{HostCommand::Start, config.k_low_Nm_rad, config.twin.ts_s, config.k_high_Nm_rad};
      fw::CanFrame frame{};
      if (!make_host_command(start, 0, frame)) {
        throw std::invalid_argument("K_low, Ts or K_high cannot be encoded in HOST_CMD (see the DBC's ranges)");
      }
      host.send(frame);
    }
    const SensorSample& s = twin.sensors();
    RobotMeasurement m;
    m.hip_angle_rad = s.hip_angle_rad;
    m.hip_velocity_rad_s = s.hip_velocity_rad_s;
    m.hip_torque_Nm = s.hip_torque_Nm;
    m.tension_N = s.tension_N;
    m.link_pitch_rad = s.link_pitch_rad.data();
    nodes.send_cycle_frames(m);

    firmware.poll();
    if (!firmware.cycle_ready()) ++out.cycles_not_ready;
    firmware.step();
    if (twin.cycle() == start_cycle) {
      const fw::FirmwareTelemetry& t = firmware.telemetry();
      if (t.last_cmd_result != fw::CmdResult::Accepted || t.state != fw::NodeState::Running) {
        throw std::invalid_argument(std::string("the firmware refused the START command: ") +
                                    fw::to_string(t.last_cmd_result));
      }
    }

    nodes.poll();
    fw::CanFrame discard{};
    while (host.receive(discard) == fw::CanStatus::Ok) {
    }
    applied = nodes.inputs();
    twin.step_cycle(CycleInputs{applied.hip_torque_Nm, applied.tension_command_N});
    if (on_cycle) on_cycle(SilCycleView{twin, firmware.telemetry(), applied});
  }

  out.run = twin.result();
  out.cycles = twin.cycle();
  out.firmware_state = fw::to_string(firmware.state());
  out.firmware_faults = firmware.telemetry().fault_flags;
  out.firmware_rx = firmware.telemetry().rx;
  out.nodes = nodes.counters();
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return out;
}

}  // namespace trunk::sim
