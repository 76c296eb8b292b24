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
// Time integration of the velocity terms (ContactIntegration; the law above is the model either way):
//   Explicit:        the law at the velocity of the step's start (the penalty force is an ordinary
//                    applied force).
//   ImplicitDamping: the viscous terms Ktd*ydot and K^td*xdot at the END-of-step velocity v+, the friction
//                    branch still chosen by the step-start xdot (stable, but the branch still alternates
//                    where the point should stick; for the regularised law, which has no branch, it is
//                    Implicit).
//   Implicit:        the whole velocity dependence at v+ (backward Euler on the contact's velocity): Fy and
//                    Fx satisfy the law with v+; for the two-branch law, when neither branch is consistent
//                    with the sign of its own v+ (the Coulomb term would reverse the motion within the step),
//                    the point sticks: v+x = 0 and |Fx| <= mu*Fy (the law's value at xdot = 0 in the
//                    Filippov sense, the limit that explicit stepping approaches as dt -> 0).
//   The point's response over the step is linear: v+ = v_free + K*F, with v_free its end-of-step velocity
//   without its own contact force and K = dt * J M^-1 J^T (J its Jacobian, M the multibody's mass matrix).
//   The spring term -Ktp*y always uses the step-start height.
//
// Units: m, m/s, N; Ktp N/m, Ktd and K^td N.s/m; K m/(N.s).
#pragma once

#include <cmath>
#include <string>

#include "robot_constants.hpp"

namespace trunk::sim {

enum class FrictionLaw { TwoBranch, Regularised };

// ImplicitLight (option): Implicit on the points of the light bodies (the trunk links: the hand, a trunk
// support), the heavy lower body's points (heel, toe, ground support) stepped explicitly; the twin then
// factorises no mass matrix once the support is gone (twin.cpp).
enum class ContactIntegration { Explicit, ImplicitDamping, Implicit, ImplicitLight };
const char* contact_integration_name(ContactIntegration mode);  // "explicit", "implicit-damping", "implicit"
// Inverse of contact_integration_name; throws std::invalid_argument otherwise.
ContactIntegration parse_contact_integration(const std::string& name);
// "two-branch" or "regularised" (also "regularized"); throws std::invalid_argument otherwise.
FrictionLaw parse_friction_law(const std::string& name);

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

// Normal force alone (0 when y >= 0). Inline, as the two below: the physics step calls them per point.
inline double contact_normal_force(const ContactParams& p, double y_m, double ydot_m_s) {
  if (!(y_m < 0.0)) return 0.0;
  const double fy = -p.stiffness_N_m * y_m - p.damping_Ns_m * ydot_m_s;
  return (p.clamp_normal_nonnegative && fy < 0.0) ? 0.0 : fy;
}

// Friction force for a given normal force fy (the point is in contact).
inline double contact_friction_force(const ContactParams& p, double fy_N, double xdot_m_s) {
  const double coulomb = p.friction_coefficient * fy_N;
  const double viscous = -p.friction_viscous_Ns_m * xdot_m_s;
  if (p.friction_law == FrictionLaw::Regularised) {
    const double cap = std::fabs(coulomb);
    return viscous > cap ? cap : (viscous < -cap ? -cap : viscous);
  }
  return xdot_m_s >= 0.0 ? -coulomb + viscous : coulomb + viscous;
}

// Both, as applied at the point.
inline ContactForce contact_force(const ContactParams& p, double y_m, double xdot_m_s, double ydot_m_s) {
  ContactForce f;
  if (!(y_m < 0.0)) return f;
  f.in_contact = true;
  f.fy_N = contact_normal_force(p, y_m, ydot_m_s);
  f.fx_N = contact_friction_force(p, f.fy_N, xdot_m_s);
  return f;
}

// A point's own response over one step, v+ = v_free + K*F: K = dt * J M^-1 J^T in world x, y (symmetric,
// positive semi-definite), m/(N.s).
struct PointResponse {
  double xx = 0.0, xy = 0.0, yy = 0.0;
};

// The force at a point in contact (y_m < 0) under an implicit mode: the F for which the law holds at
// v+ = v_free + K*F (ImplicitDamping: friction branch from xdot_start). With K = 0 it is the law at
// v_free. Of several consistent solutions (possible only at a branch boundary or with an unclamped
// pulling normal force) the first in the order stick, forward, backward is taken; if rounding leaves
// none exactly consistent, the least inconsistent. Explicit mode: contact_force(p, y, xdot_start, ydot_start).
ContactForce contact_force_implicit(const ContactParams& p, ContactIntegration mode, double y_m, double xdot_start_m_s,
                                    double ydot_start_m_s, double xdot_free_m_s, double ydot_free_m_s,
                                    const PointResponse& k);

}  // namespace trunk::sim
