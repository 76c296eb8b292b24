// Mass matrix of the twin's planar chain, for the implicit contact integration (contact_model.hpp): the
// response K = dt * J M^-1 J^T of a contact point to its own force, and the velocity change M^-1 J^T F*dt
// that force gives the whole chain. Independent of Bullet (the twin checks the two agree).
//
// Chain: body 0 (the lower body) moves freely in the plane; body b >= 1 hinges on body b-1 at its pivot.
// Coordinates xi = (X, Y, phi_0, ..., phi_n): body 0's centre of mass and every body's absolute angle.
// With, at the posture, seg_0 = pivot_1 - com_0, seg_i = pivot_(i+1) - pivot_i (i >= 1), c_b = com_b - pivot_b
// (c_0 = 0) and perp(v) = (-v.y, v.x), body b's COM velocity is (X', Y') + sum_(i<b) phi_i' perp(seg_i)
// + phi_b' perp(c_b); from T = 1/2 sum_b (m_b |v_b|^2 + I_b phi_b'^2), with G_j = m_j c_j + seg_j * sum_(b>j) m_b:
//   M[X][X] = M[Y][Y] = sum m_b,      M[X][Y] = 0,
//   M[X][phi_j] = -G_j.y,             M[Y][phi_j] = G_j.x,
//   M[phi_i][phi_i] = I_i + m_i |c_i|^2 + |seg_i|^2 sum_(b>i) m_b,
//   M[phi_i][phi_j] = seg_i . G_j     (i < j).
// A point P fixed to body b has velocity (X', Y') + sum_(i<b) phi_i' perp(seg_i) + phi_b' perp(P - ref_b)
// (ref_0 = com_0, ref_b = pivot_b): its Jacobian rows for world x and y.
// set_posture() factorises M as L D L^T (L unit lower triangular, of M with the coordinates in reverse
// order, so that a point on a body near the root has a short factor-space vector; no square roots);
// nothing allocates after construction.
//
// Factor space: w = L^-1 j for a Jacobian row j gives j M^-1 j'^T = sum_i w_i w'_i / D_i and
// M^-1 j^T F = L^-T (D^-1 w F): the implicit contact solve works with w vectors and one back substitution.
#pragma once

#include <cstddef>
#include <vector>

namespace trunk::sim {

class ChainMassMatrix {
 public:
  // mass_kg[b] > 0 and izz_kg_m2[b] >= 0 (about the body's COM), b = 0..bodies-1; throws
  // std::invalid_argument otherwise.
  ChainMassMatrix(const std::vector<double>& mass_kg, const std::vector<double>& izz_kg_m2);

  size_t bodies() const { return bodies_; }
  size_t size() const { return bodies_ + 2; }  // generalized coordinates

  // The posture: every body's COM, and the pivots of bodies 1.. (pivot_[0] is not read). World, m.
  // Returns false if M is not positive definite there (a degenerate chain); solve() is then invalid.
  // hinge_damping_dt_kg_m2 = dt * Kd > 0 factorises M + dt * Kd * H instead, H the hinges' Laplacian
  // between bodies b and b+1 for b >= 1 (the trunk joints, not the hip): the implicit step of the joints'
  // damping torques -Kd (phi_(b+1)' - phi_b'), solved together with the contacts (implicit_contact_solver.hpp).
  bool set_posture(const double* com_x_m, const double* com_y_m, const double* pivot_x_m, const double* pivot_y_m,
                   double hinge_damping_dt_kg_m2 = 0.0);

  double entry(size_t i, size_t j) const { return m_[i * n_ + j]; }  // the matrix factorised at the posture
  // Jacobian rows (size() values each) of the velocity of world point (px, py) fixed to `body`.
  void point_jacobian(size_t body, double px_m, double py_m, double* jx, double* jy) const;
  // out = M^-1 rhs (size() values each; may not alias).
  void solve(const double* rhs, double* out) const;

  // Factor space. forward(): w = L^-1 j for a vector j (chain coordinates) whose only non-zeros are those
  // of a point on `body` (X, Y, phi_0 .. phi_body); w (size() values) is zero below first_nonzero(body).
  size_t first_nonzero(size_t body) const { return bodies_ - 1 - body; }
  void forward(const double* j, size_t body, double* w) const;
  // forward() on both Jacobian rows of a point (point_jacobian()'s jx, jy) at once: the same values.
  void forward_pair(const double* jx, const double* jy, size_t body, double* wx, double* wy) const;
  const double* inverse_pivots() const { return inv_d_.data(); }  // 1 / D_i
  // back(): out = L^-T z, in chain coordinates (out = M^-1 j^T F for z = D^-1 forward(j) F).
  void back(const double* z, double* out) const;

 private:
  size_t bodies_ = 0, n_ = 0;
  std::vector<double> mass_, izz_;
  std::vector<double> ref_x_, ref_y_, seg_x_, seg_y_;  // per body: reference point and segment to the next pivot
  std::vector<double> m_;          // M, chain coordinates (row-major, n x n)
  std::vector<double> l_, d_, inv_d_, t_;  // L and D of M in reversed coordinates, 1 / D, a work row
  mutable std::vector<double> w_;          // solve()'s factor-space vector
};

}  // namespace trunk::sim
