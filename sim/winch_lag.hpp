// The winch's first-order lag (model.md): the string tension T follows the commanded tension u with
//   tau_T dT/dt = u - T,
// integrated exactly for u held over a step of dt:  T+ = u + (T - u) exp(-dt / tau_T);  tau_T = 0 is the
// ideal winch, T+ = u. The trunk joints' stiffness follows T through the calibration (TwinConfig).
// Units: s, N.
#pragma once

#include <cmath>

namespace trunk::sim {

class WinchLag {
 public:
  // tau_s >= 0 (0: ideal), dt_s > 0: the step every step() advances.
  WinchLag(double tau_s, double dt_s) : decay_(tau_s > 0.0 ? std::exp(-dt_s / tau_s) : 0.0) {}

  // The tension one step later, the command held over the step.
  double step(double tension_N, double command_N) const { return command_N + (tension_N - command_N) * decay_; }
  double decay() const { return decay_; }  // exp(-dt / tau_T), 0 for the ideal winch

 private:
  double decay_;
};

}  // namespace trunk::sim
