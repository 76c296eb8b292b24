#include "batch/sweep_point.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "sil/host_command.hpp"
#include "sil/sil_session.hpp"
#include "twin_cli_options.hpp"

namespace trunk::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void require_finite(const char* option, double v) {
  if (!std::isfinite(v)) throw std::invalid_argument(std::string(option) + " must be finite");
}

// The point's robot file onto `tw` (its model and control period the point's): what trunk-sim run does with
// --robot-file. A key the point has a field for is refused: it must come as that field, so that a sweep's
// database key holds it.
void apply_robot(const SweepPoint& p, TwinConfig& tw) {
  CLI::App app;
  configure_cli(app);
  TwinCliState st;
  st.model = p.model;
  st.control_hz = 1e6 / static_cast<double>(p.control_period_us);
  add_twin_options(app, tw, st);
  const std::vector<std::string> args = robot_json_args("robot: ", p.robot, st);
  for (const char* field : {"--model", "--kd", "--tension-tau", "--support", "--friction", "--settle", "--hold",
                            "--decide-success", "--pitch-limit-deg", "--upright-fraction", "--dt", "--dt-support",
                            "--control-hz"}) {
    for (const std::string& a : args) {
      if (a == field) throw std::invalid_argument(std::string("robot: '") + (field + 2) + "' is a point's own field");
    }
  }
  parse_cli(app, args);
  finish_twin_options(tw, st);
}

}  // namespace

SweepPoint default_sweep_point() {
  const SilConfig sil{};
  const TwinConfig& tw = sil.twin;
  SweepPoint p;
  p.model = tw.robot.trunk.name;
  p.k_low = kNaN;
  p.ts = kNaN;
  p.k_high = sil.k_high_Nm_rad;
  p.kd = tw.trunk_damping_Nms_rad;
  p.tension_tau = tw.tension_tau_s;
  p.hip_torque_limit = static_cast<double>(sil.firmware.hip_pd.torque_limit_Nm);
  p.support = support_mode_name(tw.support);
  p.friction = tw.contact.friction_law == FrictionLaw::TwoBranch ? "two-branch" : "regularised";
  p.settle = tw.settle_s;
  p.hold = tw.hold_s;
  p.decide_success = kSweepDecideSuccess_s;
  p.pitch_limit_deg = tw.lower_body_pitch_limit_rad * 180.0 / kPi;
  p.upright_fraction = tw.upright_head_fraction;
  p.dt = tw.dt_s;
  p.dt_support = tw.dt_support_s;
  p.control_period_us = sil.firmware.control_period_us;
  return p;
}

SilConfig make_sil_config(const SweepPoint& p) {
  SilConfig sil{};
  TwinConfig& tw = sil.twin;
  tw.robot.trunk = TrunkSpec::preset(p.model);  // throws on an unknown name
  if (std::isnan(p.ts)) throw std::invalid_argument("ts is required (the transition time Ts in s)");
  require_finite("ts", p.ts);
  tw.ts_s = p.ts;
  require_finite("k_high", p.k_high);
  sil.k_high_Nm_rad = p.k_high;
  if (std::isnan(p.k_low)) {
    if (tw.robot.trunk.link_count() > 1) {
      throw std::invalid_argument("k_low is required for a trunk with joints (K_low in N.m/rad)");
    }
    sil.k_low_Nm_rad = sil.k_high_Nm_rad;  // as trunk-sim: the rigid trunk's stiffness is irrelevant
  } else {
    require_finite("k_low", p.k_low);
    sil.k_low_Nm_rad = p.k_low;
  }
  require_finite("kd", p.kd);
  tw.trunk_damping_Nms_rad = p.kd;
  require_finite("tension_tau", p.tension_tau);
  tw.tension_tau_s = p.tension_tau;
  require_finite("hip_torque_limit", p.hip_torque_limit);
  if (p.hip_torque_limit < 0.0) throw std::invalid_argument("hip_torque_limit must be > 0 N.m (0 = no limit)");
  if (p.hip_torque_limit > 0.0) sil.firmware.hip_pd.torque_limit_Nm = static_cast<float>(p.hip_torque_limit);
  tw.support = parse_support_mode(p.support);
  tw.contact.friction_law = parse_friction_law(p.friction);
  require_finite("settle", p.settle);
  tw.settle_s = p.settle;
  require_finite("hold", p.hold);
  tw.hold_s = p.hold;
  require_finite("decide_success", p.decide_success);
  if (p.decide_success < 0.0) throw std::invalid_argument("decide_success must be >= 0 s (0 = off)");
  tw.decide_success_s = p.decide_success;
  require_finite("pitch_limit_deg", p.pitch_limit_deg);
  if (p.pitch_limit_deg != 0.0) {
    if (!(p.pitch_limit_deg > 0.0 && p.pitch_limit_deg < 90.0)) {
      throw std::invalid_argument("pitch_limit_deg must be in (0, 90) (0 = off)");
    }
    tw.lower_body_pitch_limit_rad = p.pitch_limit_deg * kPi / 180.0;
  }
  require_finite("upright_fraction", p.upright_fraction);
  tw.upright_head_fraction = p.upright_fraction;
  require_finite("dt", p.dt);
  tw.dt_s = p.dt;
  require_finite("dt_support", p.dt_support);
  tw.dt_support_s = p.dt_support;
  if (p.control_period_us <= 0) throw std::invalid_argument("control_period_us must be > 0");
  sil.firmware.control_period_us = p.control_period_us;
  tw.control_period_s = static_cast<double>(p.control_period_us) * 1e-6;  // as trunk-sim: round(period_us)*1e-6
  if (!p.robot.empty()) apply_robot(p, tw);
  return sil;
}

void validate_sweep_point(const SweepPoint& point) {
  const SilConfig sil = make_sil_config(point);
  // The SIL's own validation (validate_sil_config: the twin's config, control periods, Ts and stiffness on
  // HOST_CMD's grid and ranges; the firmware's init: its configuration). Throws std::invalid_argument.
  { SilSession session(sil); }  // ~1 ms, no physics
  HostCommandArgs start{HostCommand::Start, sil.k_low_Nm_rad, sil.twin.ts_s, sil.k_high_Nm_rad};
  fw::CanFrame frame{};
  if (!make_host_command(start, 0, frame)) {
    throw std::invalid_argument("K_low, Ts or K_high cannot be encoded in HOST_CMD (see the DBC's ranges)");
  }
  // What the firmware's START check will refuse (up to its rounding slack, which run_sil catches).
  const fw::FirmwareConfig& f = sil.firmware;
  if (sil.twin.ts_s < static_cast<double>(f.ts_min_s) || sil.twin.ts_s > static_cast<double>(f.ts_max_s)) {
    throw std::invalid_argument("ts " + std::to_string(sil.twin.ts_s) + " s is outside the firmware's range [" +
                                std::to_string(f.ts_min_s) + ", " + std::to_string(f.ts_max_s) + "] s");
  }
  const double k_min = static_cast<double>(f.calibration_stiffness_Nm_per_rad[0]);
  const double k_max = static_cast<double>(f.calibration_stiffness_Nm_per_rad[f.calibration_points - 1]);
  for (const double k : {sil.k_low_Nm_rad, sil.k_high_Nm_rad}) {
    if (k < k_min || k > k_max) {
      throw std::invalid_argument("stiffness " + std::to_string(k) + " N.m/rad is outside the calibration table's [" +
                                  std::to_string(k_min) + ", " + std::to_string(k_max) + "] N.m/rad");
    }
  }
}

bool same_settling(const SweepPoint& a, const SweepPoint& b) {
  auto same = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  return a.model == b.model && same(a.k_high, b.k_high) && same(a.kd, b.kd) && same(a.tension_tau, b.tension_tau) &&
         same(a.hip_torque_limit, b.hip_torque_limit) && a.support == b.support && a.friction == b.friction &&
         same(a.settle, b.settle) && same(a.hold, b.hold) && same(a.pitch_limit_deg, b.pitch_limit_deg) &&
         same(a.upright_fraction, b.upright_fraction) && same(a.dt, b.dt) && same(a.dt_support, b.dt_support) &&
         a.control_period_us == b.control_period_us && a.robot == b.robot;
}

}  // namespace trunk::sim
