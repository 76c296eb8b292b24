// One point of a sweep: the parameters of one SIL transition, as the sweep tools name and store them,
// and its translation into a SilConfig that is field for field the one `trunk-sim run` builds from the
// same options (sim/apps/trunk_sim_main.cpp), so a sweep row equals the single run's result.
//
//   model            trunk preset A, B, C or rigid                      (--model)
//   k_low            K_low [N.m/rad]; NaN = not given (rigid: K_high)   (--kp)
//   ts               Ts [s], required                                   (--ts)
//   k_high, kd, tension_tau, support, friction, settle, hold, upright_fraction, dt, dt_support
//                    as the options of the same names
//   decide_success   [s] end a success early once upright at rest this long, 0 = off (--decide-success);
//                    sweeps default to kSweepDecideSuccess_s, single runs to 0
//   hip_torque_limit [N.m], 0 = none                                   (--hip-torque-limit)
//   pitch_limit_deg  [deg], 0 = off                                     (--pitch-limit-deg)
//   control_period_us  the controller period (--control-hz 1e6/period)
//   robot            a robot file's JSON text (--robot-file) for the twin's options a point has no field
//                    for (masses, contact-stiffness, hip-drive-tau, ...); "" = the model's robot
#pragma once

#include <cstdint>
#include <string>

#include "sil/sil_runner.hpp"

namespace trunk::sim {

struct SweepPoint {
  std::string model = "A";
  double k_low = 0.0;  // set from the defaults below (NaN = not given)
  double ts = 0.0;
  double k_high = 0.0;
  double kd = 0.0;
  double tension_tau = 0.0;
  double hip_torque_limit = 0.0;
  std::string support;
  std::string friction;
  double settle = 0.0;
  double hold = 0.0;
  double decide_success = 0.0;  // TwinConfig::decide_success_s; sweeps: kSweepDecideSuccess_s
  double pitch_limit_deg = 0.0;
  double upright_fraction = 0.0;
  double dt = 0.0;
  double dt_support = 0.0;
  int64_t control_period_us = 0;
  std::string robot;
};

// The defaults: those of trunk-sim run (TwinConfig's and FirmwareConfig's), k_low and ts NaN.
SweepPoint default_sweep_point();

// The SilConfig `trunk-sim run` would build. Throws std::invalid_argument with trunk-sim's message
// for a parameter it would refuse (unknown model, missing K_low for a jointed trunk, ...), and for
// every check of run_sil's validation and of the START frame's encoding, so that a point accepted here
// runs (validate_sweep_point: no physics).
SilConfig make_sil_config(const SweepPoint& point);
void validate_sweep_point(const SweepPoint& point);

// Whether two points share their settling phase: every parameter but K_low and Ts.
bool same_settling(const SweepPoint& a, const SweepPoint& b);

}  // namespace trunk::sim
