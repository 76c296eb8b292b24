#include "twin_config.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "robot_parameters.hpp"

namespace trunk::sim {
namespace {

[[noreturn]] void fail(const std::string& field, const std::string& what, double got) {
  std::ostringstream s;
  s << field << " " << what << " (got " << got << ")";
  throw std::invalid_argument(s.str());
}

void require_positive(double v, const char* field) {
  if (!std::isfinite(v) || v <= 0.0) fail(field, "must be a positive finite number", v);
}
void require_nonnegative(double v, const char* field) {
  if (!std::isfinite(v) || v < 0.0) fail(field, "must be a finite number >= 0", v);
}

// n such that whole = n * part, within a relative 1e-9 (so 1e-3 / 0.125e-3 counts as exactly 8).
int64_t exact_ratio(double whole, double part, const char* what) {
  const double r = whole / part;
  const double n = std::round(r);
  if (n < 1.0 || std::fabs(r - n) > 1e-9 * n) {
    std::ostringstream s;
    s << what << ": " << whole << " s is not a whole multiple of " << part << " s";
    throw std::invalid_argument(s.str());
  }
  return static_cast<int64_t>(n);
}

// Bounds on one run's length: a typo (--dt 1e-12, --dt-support 1e-15, --settle 1e9, --hold 1e12) is refused
// at once, with the figure, instead of overflowing the substep count or running for days.
constexpr double kMaxSubstepsPerCycle = 100000.0;  // physics steps per control period (1 ms / 10 ns)
constexpr double kMaxSimulatedTime_s = 86400.0;    // settle + 8·Ts + hold: one simulated day
constexpr double kMaxPhysicsSteps = 2e9;           // about an hour of one core at ~2 µs per step

void require_bounded_run(const TwinConfig& c) {
  for (const auto& [dt, field] : {std::pair{c.dt_support_s, "dt_support_s"}, std::pair{c.dt_s, "dt_s"}}) {
    const double substeps = c.control_period_s / dt;
    if (!(substeps <= kMaxSubstepsPerCycle)) {
      std::ostringstream s;
      s << field << " " << dt << " s gives " << substeps << " physics steps per control period of "
        << c.control_period_s << " s; at most " << kMaxSubstepsPerCycle << " (a larger step)";
      throw std::invalid_argument(s.str());
    }
  }
  const double simulated_s = c.settle_s + c.t_end_s();
  if (!(simulated_s <= kMaxSimulatedTime_s)) {
    std::ostringstream s;
    s << "the run would simulate " << simulated_s << " s (settle_s + 8*ts_s + hold_s); at most "
      << kMaxSimulatedTime_s << " s";
    throw std::invalid_argument(s.str());
  }
  const double steps = (c.settle_s + c.ts_s) / c.dt_support_s + (7.0 * c.ts_s + c.hold_s) / c.dt_s;
  if (!(steps <= kMaxPhysicsSteps)) {
    std::ostringstream s;
    s << "the run would take " << steps << " physics steps; at most " << kMaxPhysicsSteps
      << " (larger dt_s / dt_support_s, or a shorter run)";
    throw std::invalid_argument(s.str());
  }
}

}  // namespace

const char* support_mode_name(SupportMode mode) {
  switch (mode) {
    case SupportMode::ArmGround: return "arm+ground";
    case SupportMode::Arm: return "arm";
    case SupportMode::Ground: return "ground";
    case SupportMode::Trunk: return "trunk";
    case SupportMode::Both: return "both";
    case SupportMode::None: return "none";
  }
  return "?";
}

SupportMode parse_support_mode(const std::string& name) {
  for (SupportMode m : {SupportMode::ArmGround, SupportMode::Arm, SupportMode::Ground, SupportMode::Trunk,
                        SupportMode::Both, SupportMode::None}) {
    if (name == support_mode_name(m)) return m;
  }
  throw std::invalid_argument("unknown support '" + name + "' (expected arm+ground, arm, ground, trunk, both or none)");
}

void TwinConfig::validate() const {
  robot.validate();
  require_nonnegative(trunk_damping_Nms_rad, "trunk_damping_Nms_rad");
  require_nonnegative(tension_tau_s, "tension_tau_s");
  require_positive(tension_max_N, "tension_max_N");
  if (initial_tension_N) {
    if (!std::isfinite(*initial_tension_N) || *initial_tension_N < 0.0 || *initial_tension_N > tension_max_N) {
      fail("initial_tension_N", "must lie in the winch range [0, tension_max_N]", *initial_tension_N);
    }
  } else {
    const double k_high = kStiffnessHigh_Nm_rad;
    if (k_high < calibration.min_stiffness_Nm_rad() || k_high > calibration.max_stiffness_Nm_rad()) {
      fail("initial_tension_N", "is unset and K_high is outside the calibration table; set it", k_high);
    }
  }
  contact.validate();
  // The physical parameters' ranges: the table's (robot_parameters.hpp), as the options check them.
  check_robot_parameter("kd", trunk_damping_Nms_rad);
  check_robot_parameter("tension-tau", tension_tau_s);
  check_robot_parameter("head-mass", robot.head_mass_kg);
  check_robot_parameter("disc-stiffness-scale", disc_stiffness_scale);
  check_robot_parameter("contact-stiffness", contact.stiffness_N_m);
  check_robot_parameter("contact-damping", contact.damping_Ns_m);
  check_robot_parameter("friction-coefficient", contact.friction_coefficient);
  check_robot_parameter("hip-drive-delay", hip_drive.delay_s);
  check_robot_parameter("hip-drive-tau", hip_drive.tau_s);
  check_robot_parameter("hip-torque-scale", hip_drive.torque_scale);
  check_robot_parameter("hip-encoder-offset", hip_encoder_offset_rad);
  for (double m : robot.trunk.link_mass_kg) {
    if (!(m >= kLinkMassMin_kg && m <= kLinkMassMax_kg)) fail("each link mass", "must be in [0.1, 1000] kg", m);
  }
  require_positive(support_ahead_of_toe_m, "support_ahead_of_toe_m");
  if (support == SupportMode::ArmGround || support == SupportMode::Arm || support == SupportMode::Trunk ||
      support == SupportMode::Both) {
    const double length = robot.trunk.total_length_m();
    if (!std::isfinite(arm_attach_distance_m) || arm_attach_distance_m <= 0.0 || arm_attach_distance_m > length) {
      fail("arm_attach_distance_m", "must lie on the trunk (0, trunk length]", arm_attach_distance_m);
    }
  }
  require_positive(ts_s, "ts_s (transition time Ts)");
  require_nonnegative(settle_s, "settle_s");
  require_nonnegative(hold_s, "hold_s");
  require_nonnegative(decide_success_s, "decide_success_s");
  require_positive(rest_energy_J, "rest_energy_J");
  if (!std::isfinite(lower_body_pitch_limit_rad) || lower_body_pitch_limit_rad < 0.0) {
    fail("lower_body_pitch_limit_rad", "must be finite and >= 0 (0 = off)", lower_body_pitch_limit_rad);
  }
  require_positive(upright_head_fraction, "upright_head_fraction");
  if (upright_head_fraction > 1.0) fail("upright_head_fraction", "must be <= 1", upright_head_fraction);
  require_positive(upright_tolerance_rad, "upright_tolerance_rad");
  require_positive(divergence_energy_J, "divergence_energy_J");
  require_positive(control_period_s, "control_period_s");
  require_positive(dt_support_s, "dt_support_s");
  require_positive(dt_s, "dt_s");
  if (!std::isfinite(gravity_m_s2) || gravity_m_s2 < 0.0) fail("gravity_m_s2", "must be finite and >= 0", gravity_m_s2);
  require_bounded_run(*this);
  (void)exact_ratio(control_period_s, dt_support_s, "control_period_s / dt_support_s");
  (void)exact_ratio(control_period_s, dt_s, "control_period_s / dt_s");
  if (settle_s > 0.0) (void)exact_ratio(settle_s, control_period_s, "settle_s / control_period_s");
  if (hip_drive.delay_s > 0.0) (void)exact_ratio(hip_drive.delay_s, control_period_s, "--hip-drive-delay / control period");
}

int TwinConfig::substeps_support() const {
  return static_cast<int>(exact_ratio(control_period_s, dt_support_s, "control_period_s / dt_support_s"));
}

int TwinConfig::substeps() const {
  return static_cast<int>(exact_ratio(control_period_s, dt_s, "control_period_s / dt_s"));
}

int64_t TwinConfig::settle_cycles() const {
  return settle_s > 0.0 ? exact_ratio(settle_s, control_period_s, "settle_s / control_period_s") : 0;
}

int64_t TwinConfig::end_cycle() const {
  // The tolerance makes 8 * 0.15 + 2 end at exactly 3200 cycles despite rounding.
  const double cycles_after_start = t_end_s() / control_period_s;
  return settle_cycles() + static_cast<int64_t>(std::ceil(cycles_after_start - 1e-9));
}

double TwinConfig::initial_tension_or_default_N() const {
  return initial_tension_N ? *initial_tension_N : calibration.tension_for_stiffness_N(kStiffnessHigh_Nm_rad);
}

const char* trunk_damping_name(bool implicit_trunk_damping) {
  return implicit_trunk_damping ? "implicit" : "explicit";
}

bool parse_trunk_damping(const std::string& option, const std::string& name) {
  if (name != "explicit" && name != "implicit") {
    throw std::invalid_argument(option + " must be explicit or implicit, got '" + name + "'");
  }
  return name == "implicit";
}

}  // namespace trunk::sim
