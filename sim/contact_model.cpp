#include "contact_model.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace trunk::sim {

const char* contact_integration_name(ContactIntegration mode) {
  switch (mode) {
    case ContactIntegration::Explicit: return "explicit";
    case ContactIntegration::ImplicitDamping: return "implicit-damping";
    case ContactIntegration::Implicit: return "implicit";
    case ContactIntegration::ImplicitLight: return "implicit-light";
  }
  return "?";
}

ContactIntegration parse_contact_integration(const std::string& name) {
  for (ContactIntegration m : {ContactIntegration::Explicit, ContactIntegration::ImplicitDamping,
                               ContactIntegration::Implicit, ContactIntegration::ImplicitLight}) {
    if (name == contact_integration_name(m)) return m;
  }
  throw std::invalid_argument("unknown contact integration '" + name +
                              "' (expected explicit, implicit-damping, implicit or implicit-light)");
}

FrictionLaw parse_friction_law(const std::string& name) {
  if (name == "two-branch") return FrictionLaw::TwoBranch;
  if (name == "regularised" || name == "regularized") return FrictionLaw::Regularised;
  throw std::invalid_argument("friction must be two-branch or regularised, got '" + name + "'");
}

void ContactParams::validate() const {
  auto check = [](double v, const char* name) {
    if (!std::isfinite(v) || v < 0.0) {
      throw std::invalid_argument(std::string("contact ") + name + " must be finite and >= 0 (got " +
                                  std::to_string(v) + ")");
    }
  };
  check(stiffness_N_m, "stiffness Ktp");
  check(damping_Ns_m, "damping Ktd");
  check(friction_coefficient, "friction coefficient mu");
  check(friction_viscous_Ns_m, "viscous friction K^td");
}

namespace {

// One hypothesis about which piece of the law holds at the end of the step. Tangential: either stick
// (vx+ = 0) or a linear relation Fx = alpha*Fy + beta*vx+; normal: active (Fy = -Ktp*y - Ktd*vy+) or
// clamped (Fy = 0).
enum class Tangential { Stick, Forward, Backward, Viscous, CapForward, CapBackward };

struct Solution {
  double fx = 0.0, fy = 0.0;
  double violation = std::numeric_limits<double>::infinity();  // 0 = consistent with the law
};

inline double positive_part(double x) { return x > 0.0 ? x : 0.0; }

// sigma: the assumed sign of Fy (the regularised cap with an unclamped normal force).
Solution solve_candidate(const ContactParams& p, Tangential t, bool normal_active, double sigma, double y, double ax,
                         double ay, const PointResponse& k) {
  Solution s;
  const double mu = p.friction_coefficient, cv = p.friction_viscous_Ns_m, kd = p.damping_Ns_m;
  double alpha = 0.0, beta = 0.0;
  switch (t) {
    case Tangential::Stick: break;
    case Tangential::Forward: alpha = -mu; beta = -cv; break;
    case Tangential::Backward: alpha = mu; beta = -cv; break;
    case Tangential::Viscous: beta = -cv; break;
    case Tangential::CapForward: alpha = -mu * sigma; break;
    case Tangential::CapBackward: alpha = mu * sigma; break;
  }
  const bool stick = t == Tangential::Stick;
  const double n0 = -p.stiffness_N_m * y - kd * ay;  // the normal law with the point's own force zero
  double fx, fy;
  if (normal_active) {
    // [a11 a12; a21 a22] [Fx; Fy] = [b1; b2]
    const double a11 = stick ? k.xx : 1.0 - beta * k.xx;
    const double a12 = stick ? k.xy : -(alpha + beta * k.xy);
    const double b1 = stick ? -ax : beta * ax;
    const double a21 = kd * k.xy, a22 = 1.0 + kd * k.yy, b2 = n0;
    const double det = a11 * a22 - a12 * a21;
    if (!(det > 0.0 || det < 0.0)) return s;
    fx = (b1 * a22 - a12 * b2) / det;
    fy = (a11 * b2 - a21 * b1) / det;
  } else {
    if (stick) return s;  // Fy = 0 leaves no friction to stick with (the viscous branch covers vx+ = 0)
    fy = 0.0;
    fx = beta * ax / (1.0 - beta * k.xx);
  }
  if (!std::isfinite(fx) || !std::isfinite(fy)) return s;
  const double vx = stick ? 0.0 : ax + k.xx * fx + k.xy * fy;
  const double vy = ay + k.xy * fx + k.yy * fy;

  // Violations in newtons (velocities weighted by the viscous coefficient, or the point's own stiffness).
  const double w = cv > 0.0 ? cv : (k.xx > 0.0 ? 1.0 / k.xx : 1.0);
  double v = 0.0;
  if (normal_active) {
    if (p.clamp_normal_nonnegative) v += positive_part(-fy);
  } else {
    v += positive_part(-p.stiffness_N_m * y - kd * vy);  // the unclamped law would push
  }
  const double cap = mu * std::fabs(fy);
  switch (t) {
    case Tangential::Stick: v += positive_part(std::fabs(fx) - mu * fy); break;
    case Tangential::Forward: v += w * positive_part(-vx); break;
    case Tangential::Backward: v += w * positive_part(vx); break;
    case Tangential::Viscous: v += positive_part(std::fabs(fx) - cap); break;
    case Tangential::CapForward: v += positive_part(cap - cv * vx) + positive_part(-sigma * fy); break;
    case Tangential::CapBackward: v += positive_part(cap + cv * vx) + positive_part(-sigma * fy); break;
  }
  s.fx = fx;
  s.fy = fy;
  s.violation = v;
  return s;
}

}  // namespace

ContactForce contact_force_implicit(const ContactParams& p, ContactIntegration mode, double y_m, double xdot_start_m_s,
                                    double ydot_start_m_s, double xdot_free_m_s, double ydot_free_m_s,
                                    const PointResponse& k) {
  if (mode == ContactIntegration::Explicit) return contact_force(p, y_m, xdot_start_m_s, ydot_start_m_s);
  ContactForce f;
  if (!(y_m < 0.0)) return f;
  f.in_contact = true;

  // Candidates in a fixed order (normal force active before clamped; stick, forward, backward), the first
  // consistent one wins.
  Solution best;
  auto consider = [&](Tangential t, bool active, double sigma) {
    const Solution s = solve_candidate(p, t, active, sigma, y_m, xdot_free_m_s, ydot_free_m_s, k);
    if (s.violation < best.violation) best = s;
    return best.violation == 0.0;
  };
  const bool regularised = p.friction_law == FrictionLaw::Regularised;
  const bool clamp = p.clamp_normal_nonnegative;
  for (int pass = 0; pass < (clamp ? 2 : 1); ++pass) {
    const bool active = pass == 0;
    bool found = false;
    if (regularised) {
      found = consider(Tangential::Viscous, active, 1.0) || consider(Tangential::CapForward, active, 1.0) ||
              consider(Tangential::CapBackward, active, 1.0) ||
              (!clamp && (consider(Tangential::CapForward, active, -1.0) || consider(Tangential::CapBackward, active, -1.0)));
    } else if (mode == ContactIntegration::ImplicitDamping) {
      found = consider(xdot_start_m_s >= 0.0 ? Tangential::Forward : Tangential::Backward, active, 1.0);
    } else {
      found = consider(Tangential::Stick, active, 1.0) || consider(Tangential::Forward, active, 1.0) ||
              consider(Tangential::Backward, active, 1.0);
    }
    if (found) break;
  }
  if (!std::isfinite(best.violation)) return contact_force(p, y_m, xdot_free_m_s, ydot_free_m_s);
  f.fx_N = best.fx;
  f.fy_N = best.fy;
  return f;
}

}  // namespace trunk::sim
