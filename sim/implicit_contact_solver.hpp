// The twin's implicit contact integration (TwinConfig::contact_integration, contact_model.hpp): after the
// articulated-body step has given the free end-of-step velocities (every force but the implicit contacts'),
// each point in contact gets the force that satisfies the contact law at its own end-of-step velocity
//   v+_p = v_free_p + sum_q K_pq F_q,   K_pq = dt J_p M^-1 J_q^T = dt sum_i w_p,i w_q,i / D_i,
// with M = L D L^T the chain's mass matrix at the step's start (ChainMassMatrix), by projected
// Gauss-Seidel over the points (exact for one point). The forces' velocity change dt M^-1 sum_p J_p^T F_p
// is returned in the multibody's velocity layout, to be added to its velocities as the ABA would have.
//
// Velocity layout (Bullet's btMultiBody of the twin, without its 6 base entries): the lower body's pitch
// rate, its COM velocity in its own frame along y then x, then each hinge's relative rate.
//
// Sized at construction: nothing allocates while stepping.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "chain_mass_matrix.hpp"
#include "contact_model.hpp"

namespace trunk::sim {

class ImplicitContactSolver {
 public:
  // A point in contact during one step.
  struct Point {
    size_t index = 0;  // the caller's
    int body = 0;
    double x = 0.0, y = 0.0, h = 0.0, vx_start = 0.0, vy_start = 0.0;
    double vx_free = 0.0, vy_free = 0.0;  // end-of-step velocity without any implicit contact force
    PointResponse k;
    double fx = 0.0, fy = 0.0;  // the solved force, N
    size_t first = 0;           // ChainMassMatrix::first_nonzero(body)
    // Jacobian rows (chain coordinates) and L^-1 R J^T (factor space): size() values each, in `buffer_`.
    double *jx = nullptr, *jy = nullptr, *wx = nullptr, *wy = nullptr;
  };

  // The chain's bodies (mass_kg, izz_kg_m2 as for ChainMassMatrix) and at most max_points points a step.
  ImplicitContactSolver(const std::vector<double>& mass_kg, const std::vector<double>& izz_kg_m2, size_t max_points);
  ImplicitContactSolver(const ImplicitContactSolver&) = delete;
  ImplicitContactSolver& operator=(const ImplicitContactSolver&) = delete;

  // A new step: no points.
  void clear() { count_ = 0; }
  // A point of `body` in contact at the step's start: world position (x_m, y_m), its height h_m < 0 relative
  // to its surface, its velocity.
  void add_point(size_t index, int body, double x_m, double y_m, double h_m, double vx_m_s, double vy_m_s);
  size_t count() const { return count_; }
  const Point& point(size_t j) const { return points_[j]; }

  // solve() in two halves, so that the first can run before the articulated-body step: prepare() needs
  // only the step's start (the factorisation, each point's response and the explicit initial guess),
  // finish() the free velocities (the sweeps, the velocity change). prepare() throws as solve().
  // trunk_damping_Nms_rad > 0: the trunk joints' damping -Kd * (relative rate) is stepped implicitly here too,
  // at the end-of-step rates and coupled with the contacts (ChainMassMatrix::set_posture); the free
  // velocities must then be those without it. 0: nothing of it (the ABA applied it explicitly, or there is none).
  void prepare(const ContactParams& params, double dt_s, const double* com_x_m, const double* com_y_m,
               const double* origin_x_m, const double* origin_y_m, double trunk_damping_Nms_rad = 0.0);
  void finish(const ContactParams& params, ContactIntegration mode, double dt_s, double cos_pitch, double sin_pitch,
              const double* free_velocity);
  // Solves the step's points. Posture: every body's COM and frame origin (world, m; ChainMassMatrix's
  // pivots), cos/sin of the lower body's pitch. free_velocity: the multibody's velocities after the ABA
  // (layout above). Throws std::runtime_error if the mass matrix is not positive definite there.
  void solve(const ContactParams& params, ContactIntegration mode, double dt_s, const double* com_x_m,
             const double* com_y_m, const double* origin_x_m, const double* origin_y_m, double cos_pitch,
             double sin_pitch, const double* free_velocity);
  // The forces' velocity change, in the multibody's layout with its 6 base entries first (zero).
  const std::vector<double>& velocity_change() const { return delta_qd_; }

 private:
  // prepare() after the factorisation and finish(), for N coordinates (0: chain_.size() at run time).
  template <size_t N>
  void prepare_sized(const ContactParams& params, double dt_s);
  template <size_t N>
  void finish_sized(const ContactParams& params, ContactIntegration mode, double dt_s, double cos_pitch,
                    double sin_pitch, const double* free_velocity);

  ChainMassMatrix chain_;
  std::vector<Point> points_;  // one slot per possible point
  std::vector<double> buffer_;  // their vectors
  size_t count_ = 0;
  std::vector<size_t> order_;  // the solve order of points_[0 .. count_): by body, root first
  std::vector<double> xi_free_, dxi_;  // generalized velocity (chain coordinates) after the ABA; its change
  std::vector<double> z_;              // dt * D^-1 sum_p w_p F_p (factor space): dxi = L^-T z
  double hinge_damping_dt_ = 0.0;      // dt * Kd of the implicit trunk-joint damping, 0 if none
  std::vector<double> g_, wg_;         // its impulse -dt Kd H xi_free (chain coordinates) and L^-1 R g
  std::vector<double> delta_qd_;       // the change in the multibody's velocity vector (6 base + dofs)
};

}  // namespace trunk::sim
