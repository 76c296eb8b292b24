#include "chain_mass_matrix.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace trunk::sim {
namespace {

// A posture of a chain: COMs and pivots (pivot[0] unused).
struct Posture {
  std::vector<double> com_x, com_y, pivot_x, pivot_y;
};

// Kinetic energy from each body's COM velocity, written independently of the G_j form in the header:
// the COM of body b moves with (X', Y') plus phi_i' x (the vector from the rotation centre of body i to
// where body i carries body b's COM), i.e. for i < b the segment from body i's reference to the next
// pivot, for i = b the offset of its own COM.
double kinetic_energy(const Posture& p, const std::vector<double>& m, const std::vector<double>& izz,
                      const std::vector<double>& xi_dot) {
  const size_t nb = m.size();
  auto ref_x = [&](size_t b) { return b == 0 ? p.com_x[0] : p.pivot_x[b]; };
  auto ref_y = [&](size_t b) { return b == 0 ? p.com_y[0] : p.pivot_y[b]; };
  double t = 0.0;
  for (size_t b = 0; b < nb; ++b) {
    double vx = xi_dot[0], vy = xi_dot[1];
    for (size_t i = 0; i <= b; ++i) {
      const double tx = i < b ? p.pivot_x[i + 1] : p.com_x[b];
      const double ty = i < b ? p.pivot_y[i + 1] : p.com_y[b];
      const double rx = tx - ref_x(i), ry = ty - ref_y(i);
      vx += -xi_dot[2 + i] * ry;
      vy += xi_dot[2 + i] * rx;
    }
    t += 0.5 * m[b] * (vx * vx + vy * vy) + 0.5 * izz[b] * xi_dot[2 + b] * xi_dot[2 + b];
  }
  return t;
}

// A bent three-body chain (lower body, two links) in a general posture.
struct Fixture {
  std::vector<double> mass{45.0, 10.0, 15.0};
  std::vector<double> izz{4.5, 0.052, 0.3};
  Posture posture{{0.03, 0.20, 0.52}, {0.44, 1.05, 1.31}, {0.0, -0.02, 0.38}, {0.0, 0.98, 1.22}};
};

TEST(ChainMassMatrix, OneFreeBodyPointResponseIsOneOverMassPlusLeverSquaredOverInertia) {
  // A free rigid body, m = 2 kg, I = 0.5 kg m^2, point 0.3 m right of and 0.4 m above the COM:
  // a force along x sees 1/m + r_y^2/I = 0.5 + 0.32 = 0.82 /kg, along y 1/m + r_x^2/I = 0.5 + 0.18 = 0.68,
  // coupling -r_x r_y / I = -0.24.
  ChainMassMatrix c({2.0}, {0.5});
  const double com_x = 1.0, com_y = 2.0, unused = 0.0;
  ASSERT_TRUE(c.set_posture(&com_x, &com_y, &unused, &unused));
  double jx[3], jy[3], ux[3], uy[3];
  c.point_jacobian(0, 1.3, 2.4, jx, jy);
  c.solve(jx, ux);
  c.solve(jy, uy);
  auto dot = [](const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  EXPECT_NEAR(dot(jx, ux), 0.82, 1e-12);
  EXPECT_NEAR(dot(jy, uy), 0.68, 1e-12);
  EXPECT_NEAR(dot(jx, uy), -0.24, 1e-12);
}

TEST(ChainMassMatrix, EntriesAreTheKineticEnergysSecondDerivatives) {
  const Fixture f;
  ChainMassMatrix c(f.mass, f.izz);
  const Posture& p = f.posture;
  ASSERT_TRUE(c.set_posture(p.com_x.data(), p.com_y.data(), p.pivot_x.data(), p.pivot_y.data()));
  const size_t n = c.size();
  ASSERT_EQ(n, 5u);
  // T is quadratic: M_ij = T(e_i + e_j) - T(e_i) - T(e_j) (i != j), M_ii = 2 T(e_i).
  auto unit = [n](size_t i, size_t j) {
    std::vector<double> v(n, 0.0);
    v[i] += 1.0;
    v[j] += 1.0;
    return v;
  };
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < n; ++j) {
      std::vector<double> ei(n, 0.0), ej(n, 0.0);
      ei[i] = 1.0;
      ej[j] = 1.0;
      const double expected = i == j ? 2.0 * kinetic_energy(p, f.mass, f.izz, ei)
                                     : kinetic_energy(p, f.mass, f.izz, unit(i, j)) -
                                           kinetic_energy(p, f.mass, f.izz, ei) - kinetic_energy(p, f.mass, f.izz, ej);
      EXPECT_NEAR(c.entry(i, j), expected, 1e-12) << i << "," << j;
    }
  }
}

// M x = rhs for x = solve(rhs), M the matrix entry() shows: the factorisation is of that matrix (5 coordinates).
void expect_solve_inverts(const ChainMassMatrix& c) {
  const size_t n = c.size();
  const std::vector<double> rhs{1.0, -2.0, 0.5, 3.0, -0.7};
  ASSERT_EQ(rhs.size(), n);
  std::vector<double> x(n);
  c.solve(rhs.data(), x.data());
  for (size_t i = 0; i < n; ++i) {
    double mx = 0.0;
    for (size_t j = 0; j < n; ++j) mx += c.entry(i, j) * x[j];
    EXPECT_NEAR(mx, rhs[i], 1e-12) << i;
  }
}

TEST(ChainMassMatrix, HingeDampingAddsDtKdOnTheTrunkJointsRelativeRateOnly) {
  const Fixture f;
  ChainMassMatrix plain(f.mass, f.izz), damped(f.mass, f.izz);
  const Posture& p = f.posture;
  constexpr double c = 0.37;  // dt * Kd
  ASSERT_TRUE(plain.set_posture(p.com_x.data(), p.com_y.data(), p.pivot_x.data(), p.pivot_y.data()));
  ASSERT_TRUE(damped.set_posture(p.com_x.data(), p.com_y.data(), p.pivot_x.data(), p.pivot_y.data(), c));
  const size_t n = plain.size();
  ASSERT_EQ(n, 5u);  // bodies 0, 1, 2: the hip between 0 and 1 (no damping here), one trunk joint between 1 and 2
  // v^T (dt Kd H) v = dt Kd (phi_2' - phi_1')^2 for every v: H is that joint's relative rate squared.
  const std::vector<std::vector<double>> vs{{1, 0, 0, 0, 0}, {0, 0, 1, 0, 0}, {0, 0, 0, 1, 0}, {0, 0, 0, 0, 1},
                                            {0.3, -1, 2, 0.5, -1.5}};
  for (const std::vector<double>& v : vs) {
    double added = 0.0;
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < n; ++j) added += v[i] * (damped.entry(i, j) - plain.entry(i, j)) * v[j];
    EXPECT_NEAR(added, c * (v[4] - v[3]) * (v[4] - v[3]), 1e-12);
  }
  // And the factorisation is of that matrix.
  expect_solve_inverts(damped);
}

TEST(ChainMassMatrix, SolveInvertsTheMatrixAndTheFactorSpaceGivesTheSameResponse) {
  const Fixture f;
  ChainMassMatrix c(f.mass, f.izz);
  const Posture& p = f.posture;
  ASSERT_TRUE(c.set_posture(p.com_x.data(), p.com_y.data(), p.pivot_x.data(), p.pivot_y.data()));
  const size_t n = c.size();
  expect_solve_inverts(c);
  // Two points, on body 0 and body 2: j M^-1 j'^T from solve() and from the factor space agree, and
  // back(D^-1 w F) = M^-1 j^T F.
  std::vector<double> jx0(n), jy0(n), jx2(n), jy2(n), w0(n), w2(n), u2(n), z(n), out(n);
  c.point_jacobian(0, 0.25, 0.0, jx0.data(), jy0.data());
  c.point_jacobian(2, 0.6, 0.3, jx2.data(), jy2.data());
  c.forward(jx0.data(), 0, w0.data());
  c.forward(jx2.data(), 2, w2.data());
  for (size_t i = 0; i < c.first_nonzero(0); ++i) EXPECT_EQ(w0[i], 0.0);
  c.solve(jx2.data(), u2.data());
  double via_solve = 0.0, via_factor = 0.0;
  for (size_t i = 0; i < n; ++i) {
    via_solve += jx0[i] * u2[i];
    via_factor += w0[i] * w2[i] * c.inverse_pivots()[i];
    z[i] = c.inverse_pivots()[i] * w2[i] * 3.0;
  }
  EXPECT_NEAR(via_factor, via_solve, 1e-12);
  c.back(z.data(), out.data());
  for (size_t i = 0; i < n; ++i) EXPECT_NEAR(out[i], 3.0 * u2[i], 1e-12) << i;
}

TEST(ChainMassMatrix, PointJacobianIsTheVelocityOfTheMovingPoint) {
  // Move every coordinate a little (rigidly rotating the bodies about their references) and compare the
  // point's displacement with J * d(xi).
  const Fixture f;
  ChainMassMatrix c(f.mass, f.izz);
  const Posture& p = f.posture;
  ASSERT_TRUE(c.set_posture(p.com_x.data(), p.com_y.data(), p.pivot_x.data(), p.pivot_y.data()));
  const double px = 0.9, py = 0.4;  // a point fixed to body 2
  std::vector<double> jx(5), jy(5);
  c.point_jacobian(2, px, py, jx.data(), jy.data());
  const std::vector<double> d{1e-7, -2e-7, 3e-7, -1e-7, 2e-7};  // dX, dY, dphi_0..2
  // Forward kinematics with absolute angle increments: positions relative to the references rotate.
  auto rot = [](double x, double y, double a, double& ox, double& oy) {
    ox = std::cos(a) * x - std::sin(a) * y;
    oy = std::sin(a) * x + std::cos(a) * y;
  };
  double hx, hy, kx, ky, qx, qy;
  rot(p.pivot_x[1] - p.com_x[0], p.pivot_y[1] - p.com_y[0], d[2], hx, hy);  // hip from com_0
  rot(p.pivot_x[2] - p.pivot_x[1], p.pivot_y[2] - p.pivot_y[1], d[3], kx, ky);
  rot(px - p.pivot_x[2], py - p.pivot_y[2], d[4], qx, qy);
  const double moved_x = p.com_x[0] + d[0] + hx + kx + qx, moved_y = p.com_y[0] + d[1] + hy + ky + qy;
  double jdx = 0.0, jdy = 0.0;
  for (size_t i = 0; i < 5; ++i) {
    jdx += jx[i] * d[i];
    jdy += jy[i] * d[i];
  }
  EXPECT_NEAR(moved_x - px, jdx, 1e-12);
  EXPECT_NEAR(moved_y - py, jdy, 1e-12);
}

TEST(ChainMassMatrix, RejectsBadBodiesAndReportsADegenerateChain) {
  EXPECT_THROW(ChainMassMatrix({}, {}), std::invalid_argument);
  EXPECT_THROW(ChainMassMatrix({1.0, 0.0}, {1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(ChainMassMatrix({1.0}, {-1.0}), std::invalid_argument);
  EXPECT_THROW(ChainMassMatrix({1.0}, {1.0, 2.0}), std::invalid_argument);
  // A link with no inertia whose COM is on its pivot cannot be turned: M is singular.
  ChainMassMatrix c({1.0, 1.0}, {1.0, 0.0});
  const double cx[2] = {0.0, 1.0}, cy[2] = {0.0, 0.0}, px[2] = {0.0, 1.0}, py[2] = {0.0, 0.0};
  EXPECT_FALSE(c.set_posture(cx, cy, px, py));
}

// A bent chain of nb bodies (a lower body and nb - 1 links of 0.3 m, each 0.2 rad more than the last).
Posture bent_chain(size_t nb) {
  Posture p{{0.03}, {0.44}, {0.0}, {0.0}};
  double x = 0.0, y = 0.98, a = 1.2;
  for (size_t b = 1; b < nb; ++b, a -= 0.2) {
    p.pivot_x.push_back(x);
    p.pivot_y.push_back(y);
    p.com_x.push_back(x + 0.15 * std::cos(a) - 0.01 * std::sin(a));
    p.com_y.push_back(y + 0.15 * std::sin(a) + 0.01 * std::cos(a));
    x += 0.3 * std::cos(a);
    y += 0.3 * std::sin(a);
  }
  return p;
}

TEST(ChainMassMatrix, EverySizeSolvesAndForwardPairEqualsForwardBitForBit) {
  // 2 and 5 bodies take the loops of fixed length (the presets), 3 and 6 the run-time ones: each solves
  // M x = rhs, and forward_pair() gives exactly forward()'s values for points on every body.
  for (size_t nb : {2u, 3u, 5u, 6u}) {
    std::vector<double> mass{45.0}, izz{4.5};
    for (size_t b = 1; b < nb; ++b) {
      mass.push_back(3.0 + static_cast<double>(b));
      izz.push_back(0.02 * static_cast<double>(b));
    }
    ChainMassMatrix c(mass, izz);
    const Posture p = bent_chain(nb);
    ASSERT_TRUE(c.set_posture(p.com_x.data(), p.com_y.data(), p.pivot_x.data(), p.pivot_y.data())) << nb;
    const size_t n = c.size();
    std::vector<double> rhs(n), x(n);
    for (size_t i = 0; i < n; ++i) rhs[i] = 1.0 - 0.37 * static_cast<double>(i);
    c.solve(rhs.data(), x.data());
    for (size_t i = 0; i < n; ++i) {
      double mx = 0.0;
      for (size_t j = 0; j < n; ++j) mx += c.entry(i, j) * x[j];
      EXPECT_NEAR(mx, rhs[i], 1e-12) << nb << " bodies, row " << i;
    }
    for (size_t body = 0; body < nb; ++body) {
      std::vector<double> jx(n), jy(n), wx(n), wy(n), px(n, -1.0), py(n, -1.0);
      c.point_jacobian(body, p.com_x[body] + 0.05, p.com_y[body] - 0.02, jx.data(), jy.data());
      c.forward(jx.data(), body, wx.data());
      c.forward(jy.data(), body, wy.data());
      c.forward_pair(jx.data(), jy.data(), body, px.data(), py.data());
      for (size_t i = 0; i < n; ++i) {
        EXPECT_EQ(px[i], wx[i]) << nb << " bodies, body " << body << ", " << i;
        EXPECT_EQ(py[i], wy[i]) << nb << " bodies, body " << body << ", " << i;
      }
    }
  }
}

}  // namespace
}  // namespace trunk::sim
