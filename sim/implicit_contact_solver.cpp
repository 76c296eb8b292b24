#include "implicit_contact_solver.hpp"

#include <algorithm>
#include <stdexcept>

namespace trunk::sim {

namespace {

// Projected Gauss-Seidel sweeps over the points in contact. One suffices: the sweep starts from the
// explicit forces (the normal ones carry the weight and couple the points most) and ends with the lightest
// body's points, which are then exactly consistent with the law; the heavy lower body's points keep a
// residual of order (their coupling to those points) x (the correction), which the next step absorbs (the
// settled foot moves < 0.2 mm, tests; more sweeps change the dt study < 0.1 %).
constexpr int kSweeps = 1;

}  // namespace

ImplicitContactSolver::ImplicitContactSolver(const std::vector<double>& mass_kg, const std::vector<double>& izz_kg_m2,
                                             size_t max_points)
    : chain_(mass_kg, izz_kg_m2) {
  const size_t nq = chain_.size();
  points_.resize(max_points);
  order_.assign(max_points, 0);
  buffer_.assign(4 * nq * max_points, 0.0);
  double* next = buffer_.data();
  for (Point& p : points_) {
    for (double** v : {&p.jx, &p.jy, &p.wx, &p.wy}) {
      *v = next;
      next += nq;
    }
  }
  xi_free_.assign(nq, 0.0);
  dxi_.assign(nq, 0.0);
  z_.assign(nq, 0.0);
  g_.assign(nq, 0.0);
  wg_.assign(nq, 0.0);
  delta_qd_.assign(6 + nq, 0.0);
}

void ImplicitContactSolver::add_point(size_t index, int body, double x_m, double y_m, double h_m, double vx_m_s,
                                      double vy_m_s) {
  Point& p = points_.at(count_++);
  p.index = index;
  p.body = body;
  p.x = x_m;
  p.y = y_m;
  p.h = h_m;
  p.vx_start = vx_m_s;
  p.vy_start = vy_m_s;
}

void ImplicitContactSolver::prepare(const ContactParams& params, double dt_s, const double* com_x_m,
                                    const double* com_y_m, const double* origin_x_m, const double* origin_y_m,
                                    double trunk_damping_Nms_rad) {
  hinge_damping_dt_ = trunk_damping_Nms_rad > 0.0 ? dt_s * trunk_damping_Nms_rad : 0.0;
  if (!chain_.set_posture(com_x_m, com_y_m, origin_x_m, origin_y_m, hinge_damping_dt_)) {
    throw std::runtime_error("twin: the chain's mass matrix is not positive definite at this posture");
  }
  // The presets' sizes (4 and 7 coordinates: loops of known length), else the size at run time; the same
  // arithmetic in the same order either way.
  switch (chain_.size()) {
    case 4: return prepare_sized<4>(params, dt_s);
    case 7: return prepare_sized<7>(params, dt_s);
    default: return prepare_sized<0>(params, dt_s);
  }
}

void ImplicitContactSolver::finish(const ContactParams& params, ContactIntegration mode, double dt_s, double c0,
                                   double s0, const double* v) {
  switch (chain_.size()) {
    case 4: return finish_sized<4>(params, mode, dt_s, c0, s0, v);
    case 7: return finish_sized<7>(params, mode, dt_s, c0, s0, v);
    default: return finish_sized<0>(params, mode, dt_s, c0, s0, v);
  }
}

void ImplicitContactSolver::solve(const ContactParams& params, ContactIntegration mode, double dt_s,
                                  const double* com_x_m, const double* com_y_m, const double* origin_x_m,
                                  const double* origin_y_m, double c0, double s0, const double* v) {
  prepare(params, dt_s, com_x_m, com_y_m, origin_x_m, origin_y_m);
  finish(params, mode, dt_s, c0, s0, v);
}

template <size_t N>
void ImplicitContactSolver::prepare_sized(const ContactParams& params, double dt_s) {
  const size_t nq = N != 0 ? N : chain_.size();
  const double* __restrict inv_d = chain_.inverse_pivots();
  double* __restrict z = z_.data();
  for (size_t i = 0; i < nq; ++i) z[i] = 0.0;
  for (size_t j = 0; j < count_; ++j) {
    Point& ip = points_[j];
    const size_t body = static_cast<size_t>(ip.body);
    chain_.point_jacobian(body, ip.x, ip.y, ip.jx, ip.jy);
    chain_.forward_pair(ip.jx, ip.jy, body, ip.wx, ip.wy);
    ip.first = chain_.first_nonzero(body);
    const double* __restrict wx = ip.wx;
    const double* __restrict wy = ip.wy;
    double kxx = 0.0, kxy = 0.0, kyy = 0.0;
    for (size_t i = ip.first; i < nq; ++i) {
      kxx += wx[i] * wx[i] * inv_d[i];
      kxy += wx[i] * wy[i] * inv_d[i];
      kyy += wy[i] * wy[i] * inv_d[i];
    }
    ip.k = {dt_s * kxx, dt_s * kxy, dt_s * kyy};
    // Initial guess: the explicit force (the normal forces carry the weight and couple the points most).
    const ContactForce f0 = contact_force(params, ip.h, ip.vx_start, ip.vy_start);
    ip.fx = f0.fx_N;
    ip.fy = f0.fy_N;
    const double fx = dt_s * ip.fx, fy = dt_s * ip.fy;
    for (size_t i = ip.first; i < nq; ++i) z[i] += (wx[i] * fx + wy[i] * fy) * inv_d[i];
  }
  // Root first: the light bodies' points, whose own response dominates, come last and so end each sweep
  // consistent with the law whatever the heavier points did before them.
  for (size_t j = 0; j < count_; ++j) {
    size_t i = j;
    for (; i > 0 && points_[order_[i - 1]].body > points_[j].body; --i) order_[i] = order_[i - 1];
    order_[i] = j;
  }
}

template <size_t N>
void ImplicitContactSolver::finish_sized(const ContactParams& params, ContactIntegration mode, double dt_s, double c0,
                                         double s0, const double* v) {
  const size_t nq = N != 0 ? N : chain_.size();
  const size_t n_links = nq - 3;
  const double* __restrict inv_d = chain_.inverse_pivots();
  double* __restrict xi_free = xi_free_.data();
  double* __restrict z = z_.data();
  xi_free[0] = c0 * v[2] - s0 * v[1];  // COM velocity in the lower body's frame (y, then x) -> world
  xi_free[1] = s0 * v[2] + c0 * v[1];
  double phi_dot = v[0];
  xi_free[2] = phi_dot;
  for (size_t b = 1; b <= n_links; ++b) {
    phi_dot += v[2 + b];
    xi_free[2 + b] = phi_dot;
  }
  for (size_t j = 0; j < count_; ++j) {
    Point& ip = points_[j];
    const double* __restrict jx = ip.jx;
    const double* __restrict jy = ip.jy;
    double vx = 0.0, vy = 0.0;  // J xi_free over the point's non-zeros (X, Y, phi_0 .. phi_body)
    for (size_t i = 0; i < 3 + static_cast<size_t>(ip.body); ++i) {
      vx += jx[i] * xi_free[i];
      vy += jy[i] * xi_free[i];
    }
    ip.vx_free = vx;
    ip.vy_free = vy;
  }
  if (hinge_damping_dt_ != 0.0) {
    // The damping's impulse at the free rates, through (M + dt Kd H)^-1 as the contacts' (the sweeps below
    // see its velocity change at every point): (M + dt Kd H) dxi = -dt Kd H xi_free + dt sum_p J_p^T F_p.
    double* __restrict g = g_.data();
    for (size_t i = 0; i < nq; ++i) g[i] = 0.0;
    for (size_t b = 1; b < n_links; ++b) {
      const double impulse = hinge_damping_dt_ * (xi_free[3 + b] - xi_free[2 + b]);
      g[2 + b] += impulse;
      g[3 + b] -= impulse;
    }
    double* __restrict wg = wg_.data();
    chain_.forward(g, chain_.bodies() - 1, wg);
    for (size_t i = 0; i < nq; ++i) z[i] += wg[i] * inv_d[i];
  }
  const int sweeps = count_ > 1 ? kSweeps : 1;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    for (size_t o = 0; o < count_; ++o) {
      Point& ip = points_[order_[o]];
      const double* __restrict wx = ip.wx;
      const double* __restrict wy = ip.wy;
      // The point's end-of-step velocity with the other points' current forces but without its own.
      double wzx = 0.0, wzy = 0.0;
      for (size_t i = ip.first; i < nq; ++i) {
        wzx += wx[i] * z[i];
        wzy += wy[i] * z[i];
      }
      const double ax = ip.vx_free + wzx - (ip.k.xx * ip.fx + ip.k.xy * ip.fy);
      const double ay = ip.vy_free + wzy - (ip.k.xy * ip.fx + ip.k.yy * ip.fy);
      const ContactForce f = contact_force_implicit(params, mode, ip.h, ip.vx_start, ip.vy_start, ax, ay, ip.k);
      const double dfx = dt_s * (f.fx_N - ip.fx), dfy = dt_s * (f.fy_N - ip.fy);
      for (size_t i = ip.first; i < nq; ++i) z[i] += (wx[i] * dfx + wy[i] * dfy) * inv_d[i];
      ip.fx = f.fx_N;
      ip.fy = f.fy_N;
    }
  }
  double* __restrict dxi = dxi_.data();
  chain_.back(z, dxi);
  // Chain coordinates -> the multibody's velocity dofs (the inverse of the map above).
  double* d = delta_qd_.data() + 6;
  d[0] = dxi[2];
  d[1] = -s0 * dxi[0] + c0 * dxi[1];
  d[2] = c0 * dxi[0] + s0 * dxi[1];
  for (size_t b = 1; b <= n_links; ++b) d[2 + b] = dxi[2 + b] - dxi[1 + b];
}

}  // namespace trunk::sim
