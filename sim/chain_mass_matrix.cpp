#include "chain_mass_matrix.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace trunk::sim {
namespace {

// The triangular kernels, for a size N known at compile time (the presets: 4 and 7 coordinates; fully
// unrolled) or N = 0 and the size n at run time. Row-major n x n storage.

template <size_t N>
bool ldlt_reversed(const double* M, double* L, double* d, double* inv_d, double* t, size_t n_runtime) {
  const size_t n = N != 0 ? N : n_runtime;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j <= i; ++j) L[i * n + j] = M[(n - 1 - i) * n + (n - 1 - j)];
  }
  for (size_t j = 0; j < n; ++j) {
    double* lj = L + j * n;
    double dj = lj[j];
    for (size_t k = 0; k < j; ++k) {
      t[k] = lj[k] * d[k];
      dj -= lj[k] * t[k];
    }
    if (!(dj > 0.0)) return false;
    const double inv = 1.0 / dj;
    d[j] = dj;
    inv_d[j] = inv;
    lj[j] = 1.0;
    for (size_t i = j + 1; i < n; ++i) {
      double* li = L + i * n;
      double s = li[j];
      for (size_t k = 0; k < j; ++k) s -= li[k] * t[k];
      li[j] = s * inv;
    }
  }
  return true;
}

template <size_t N>
void forward_reversed(const double* L, const double* j, size_t first, double* w, size_t n_runtime) {
  const size_t n = N != 0 ? N : n_runtime;
  for (size_t i = 0; i < first; ++i) w[i] = 0.0;
  for (size_t i = first; i < n; ++i) {  // L w = R j, L unit lower triangular
    const double* li = L + i * n;
    double s = j[n - 1 - i];
    for (size_t k = first; k < i; ++k) s -= li[k] * w[k];
    w[i] = s;
  }
}

// forward_reversed() on a point's two Jacobian rows at once: the two substitutions interleaved (their
// latencies overlap), each with forward_reversed()'s arithmetic, so the results are the same bits.
template <size_t N>
void forward_pair_reversed(const double* L, const double* jx, const double* jy, size_t first, double* wx, double* wy,
                           size_t n_runtime) {
  const size_t n = N != 0 ? N : n_runtime;
  for (size_t i = 0; i < first; ++i) wx[i] = wy[i] = 0.0;
  for (size_t i = first; i < n; ++i) {
    const double* li = L + i * n;
    double sx = jx[n - 1 - i], sy = jy[n - 1 - i];
    for (size_t k = first; k < i; ++k) {
      sx -= li[k] * wx[k];
      sy -= li[k] * wy[k];
    }
    wx[i] = sx;
    wy[i] = sy;
  }
}

template <size_t N>
void back_reversed(const double* L, const double* z, double* out, size_t n_runtime) {
  const size_t n = N != 0 ? N : n_runtime;
  for (size_t i = n; i-- > 0;) {  // L^T x = z, out = R x
    double s = z[i];
    for (size_t k = i + 1; k < n; ++k) s -= L[k * n + i] * out[n - 1 - k];
    out[n - 1 - i] = s;
  }
}

}  // namespace

ChainMassMatrix::ChainMassMatrix(const std::vector<double>& mass_kg, const std::vector<double>& izz_kg_m2)
    : bodies_(mass_kg.size()), n_(mass_kg.size() + 2), mass_(mass_kg), izz_(izz_kg_m2) {
  if (bodies_ == 0 || izz_.size() != bodies_) {
    throw std::invalid_argument("chain mass matrix: one mass and one inertia per body, at least one body");
  }
  for (size_t b = 0; b < bodies_; ++b) {
    if (!std::isfinite(mass_[b]) || mass_[b] <= 0.0 || !std::isfinite(izz_[b]) || izz_[b] < 0.0) {
      throw std::invalid_argument("chain mass matrix: body " + std::to_string(b) +
                                  " needs a positive mass and a finite inertia >= 0");
    }
  }
  for (auto* v : {&ref_x_, &ref_y_, &seg_x_, &seg_y_}) v->assign(bodies_, 0.0);
  m_.assign(n_ * n_, 0.0);
  l_.assign(n_ * n_, 0.0);
  d_.assign(n_, 0.0);
  inv_d_.assign(n_, 0.0);
  t_.assign(n_, 0.0);
  w_.assign(n_, 0.0);
}

namespace {

// set_posture()'s M for NB bodies known at compile time (the presets: 2 and 5; loops unrolled) or NB = 0
// and nb at run time: the same arithmetic either way.
template <size_t NB>
void build_mass_matrix(const double* mass, const double* izz, const double* com_x, const double* com_y,
                       const double* pivot_x, const double* pivot_y, double* ref_x, double* ref_y, double* seg_x,
                       double* seg_y, double* M, size_t nb_runtime) {
  const size_t nb = NB != 0 ? NB : nb_runtime, n = nb + 2;
  double total = 0.0;
  for (size_t b = 0; b < nb; ++b) total += mass[b];
  for (size_t b = 0; b < nb; ++b) {
    ref_x[b] = b == 0 ? com_x[0] : pivot_x[b];
    ref_y[b] = b == 0 ? com_y[0] : pivot_y[b];
  }
  for (size_t b = 0; b < nb; ++b) {
    seg_x[b] = b + 1 < nb ? pivot_x[b + 1] - ref_x[b] : 0.0;
    seg_y[b] = b + 1 < nb ? pivot_y[b + 1] - ref_y[b] : 0.0;
  }
  M[0 * n + 0] = total;
  M[1 * n + 1] = total;
  M[0 * n + 1] = M[1 * n + 0] = 0.0;
  double beyond = total;  // sum of the masses of bodies > j
  for (size_t j = 0; j < nb; ++j) {
    beyond -= mass[j];
    const double cx = com_x[j] - ref_x[j], cy = com_y[j] - ref_y[j];  // 0 for body 0
    const double gx = mass[j] * cx + seg_x[j] * beyond, gy = mass[j] * cy + seg_y[j] * beyond;
    const size_t pj = 2 + j;
    M[0 * n + pj] = M[pj * n + 0] = -gy;
    M[1 * n + pj] = M[pj * n + 1] = gx;
    M[pj * n + pj] = izz[j] + mass[j] * (cx * cx + cy * cy) + (seg_x[j] * seg_x[j] + seg_y[j] * seg_y[j]) * beyond;
    for (size_t i = 0; i < j; ++i) {
      const size_t pi = 2 + i;
      M[pi * n + pj] = M[pj * n + pi] = seg_x[i] * gx + seg_y[i] * gy;
    }
  }
}

}  // namespace

bool ChainMassMatrix::set_posture(const double* com_x, const double* com_y, const double* pivot_x,
                                  const double* pivot_y, double hinge_damping_dt) {
  const size_t n = n_;
  double* M = m_.data();
  switch (n) {
    case 4:
      build_mass_matrix<2>(mass_.data(), izz_.data(), com_x, com_y, pivot_x, pivot_y, ref_x_.data(), ref_y_.data(),
                           seg_x_.data(), seg_y_.data(), M, bodies_);
      break;
    case 7:
      build_mass_matrix<5>(mass_.data(), izz_.data(), com_x, com_y, pivot_x, pivot_y, ref_x_.data(), ref_y_.data(),
                           seg_x_.data(), seg_y_.data(), M, bodies_);
      break;
    default:
      build_mass_matrix<0>(mass_.data(), izz_.data(), com_x, com_y, pivot_x, pivot_y, ref_x_.data(), ref_y_.data(),
                           seg_x_.data(), seg_y_.data(), M, bodies_);
  }
  if (hinge_damping_dt != 0.0) {  // skipped at 0: M's bits stay those of the explicit damping's
    for (size_t b = 1; b + 1 < bodies_; ++b) {
      const size_t p = 2 + b, q = 3 + b;
      M[p * n + p] += hinge_damping_dt;
      M[q * n + q] += hinge_damping_dt;
      M[p * n + q] -= hinge_damping_dt;
      M[q * n + p] -= hinge_damping_dt;
    }
  }
  // LDL^T in reversed coordinates: R M R = L D L^T (R reverses the order; unit lower triangle of l_).
  switch (n) {
    case 4: return ldlt_reversed<4>(M, l_.data(), d_.data(), inv_d_.data(), t_.data(), n);
    case 7: return ldlt_reversed<7>(M, l_.data(), d_.data(), inv_d_.data(), t_.data(), n);
    default: return ldlt_reversed<0>(M, l_.data(), d_.data(), inv_d_.data(), t_.data(), n);
  }
}

void ChainMassMatrix::point_jacobian(size_t body, double px, double py, double* jx, double* jy) const {
  jx[0] = 1.0;
  jy[0] = 0.0;
  jx[1] = 0.0;
  jy[1] = 1.0;
  for (size_t i = 0; i < bodies_; ++i) {
    double rx = 0.0, ry = 0.0;
    if (i < body) {
      rx = seg_x_[i];
      ry = seg_y_[i];
    } else if (i == body) {
      rx = px - ref_x_[i];
      ry = py - ref_y_[i];
    }
    jx[2 + i] = -ry;
    jy[2 + i] = rx;
  }
}

void ChainMassMatrix::forward(const double* j, size_t body, double* w) const {
  const size_t first = first_nonzero(body);
  switch (n_) {
    case 4: return forward_reversed<4>(l_.data(), j, first, w, n_);
    case 7: return forward_reversed<7>(l_.data(), j, first, w, n_);
    default: return forward_reversed<0>(l_.data(), j, first, w, n_);
  }
}

void ChainMassMatrix::forward_pair(const double* jx, const double* jy, size_t body, double* wx, double* wy) const {
  const size_t first = first_nonzero(body);
  switch (n_) {
    case 4: return forward_pair_reversed<4>(l_.data(), jx, jy, first, wx, wy, n_);
    case 7: return forward_pair_reversed<7>(l_.data(), jx, jy, first, wx, wy, n_);
    default: return forward_pair_reversed<0>(l_.data(), jx, jy, first, wx, wy, n_);
  }
}

void ChainMassMatrix::back(const double* z, double* out) const {
  switch (n_) {
    case 4: return back_reversed<4>(l_.data(), z, out, n_);
    case 7: return back_reversed<7>(l_.data(), z, out, n_);
    default: return back_reversed<0>(l_.data(), z, out, n_);
  }
}

void ChainMassMatrix::solve(const double* rhs, double* out) const {
  forward(rhs, bodies_ - 1, w_.data());
  for (size_t i = 0; i < n_; ++i) w_[i] *= inv_d_[i];
  back(w_.data(), out);
}

}  // namespace trunk::sim
