// Penalty contact of model.md, as pure functions. For a point at height y (relative to its contact
// surface; y < 0 = penetrating) moving at (xdot, ydot):
//
//   in contact (y < 0):
//     Fy = -Ktp*y - Ktd*ydot                       [choice: clamped to Fy >= 0 by default, so a point
//                                                    leaving the ground is not pulled back by the damper]
//     two-branch friction (article, default):
//       Fx = -mu*Fy - K^td*xdot   if xdot >= 0
//       Fx = +mu*Fy - K^td*xdot   if xdot <  0
//     regularised friction (option): Fx = clamp(-K^td*xdot, -mu*Fy, +mu*Fy)
//   not in contact (y >= 0): Fx = Fy = 0.
//
// Units: m, m/s, N; Ktp N/m, Ktd and K^td N.s/m.
#pragma once

#include "robot_constants.hpp"

namespace trunk::sim {

enum class FrictionLaw { TwoBranch, Regularised };

struct ContactParams {
  double stiffness_N_m = kContactStiffness_N_m;          // Ktp
  double damping_Ns_m = kContactDamping_Ns_m;           // Ktd
  double friction_coefficient = kFrictionCoefficient;   // mu
  double friction_viscous_Ns_m = kFrictionViscous_Ns_m;  // K^td
  FrictionLaw friction_law = FrictionLaw::TwoBranch;
  bool clamp_normal_nonnegative = true;  // [choice]

  void validate() const;  // throws std::invalid_argument: every coefficient finite and >= 0
};

struct ContactForce {
  double fx_N = 0.0;
  double fy_N = 0.0;
  bool in_contact = false;
};

// Normal force alone (0 when y >= 0).
double contact_normal_force(const ContactParams& p, double y_m, double ydot_m_s);
// Friction force for a given normal force fy (the point is in contact).
double contact_friction_force(const ContactParams& p, double fy_N, double xdot_m_s);
// Both, as applied at the point.
ContactForce contact_force(const ContactParams& p, double y_m, double xdot_m_s, double ydot_m_s);

}  // namespace trunk::sim
