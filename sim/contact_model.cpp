#include "contact_model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace trunk::sim {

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

double contact_normal_force(const ContactParams& p, double y_m, double ydot_m_s) {
  if (!(y_m < 0.0)) return 0.0;
  const double fy = -p.stiffness_N_m * y_m - p.damping_Ns_m * ydot_m_s;
  return (p.clamp_normal_nonnegative && fy < 0.0) ? 0.0 : fy;
}

double contact_friction_force(const ContactParams& p, double fy_N, double xdot_m_s) {
  const double coulomb = p.friction_coefficient * fy_N;
  const double viscous = -p.friction_viscous_Ns_m * xdot_m_s;
  if (p.friction_law == FrictionLaw::Regularised) {
    const double cap = std::fabs(coulomb);
    return viscous > cap ? cap : (viscous < -cap ? -cap : viscous);
  }
  return xdot_m_s >= 0.0 ? -coulomb + viscous : coulomb + viscous;
}

ContactForce contact_force(const ContactParams& p, double y_m, double xdot_m_s, double ydot_m_s) {
  ContactForce f;
  if (!(y_m < 0.0)) return f;
  f.in_contact = true;
  f.fy_N = contact_normal_force(p, y_m, ydot_m_s);
  f.fx_N = contact_friction_force(p, f.fy_N, xdot_m_s);
  return f;
}

}  // namespace trunk::sim
