#include "winch_lag.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace trunk::sim {
namespace {

// The step response of tau_T dT/dt = u - T from T0: T(t) = u + (T0 - u) exp(-t / tau_T).
double analytic_N(double t0_N, double u_N, double tau_s, double t_s) { return u_N + (t0_N - u_N) * std::exp(-t_s / tau_s); }

TEST(WinchLag, StepResponseIsTheAnalyticExponentialAtEveryStep) {
  const double tau_s = 0.05, dt_s = 1e-3, t0_N = 2000.0, u_N = 500.0;
  const WinchLag lag(tau_s, dt_s);
  double t_N = t0_N;
  for (int i = 1; i <= 300; ++i) {
    t_N = lag.step(t_N, u_N);
    EXPECT_NEAR(t_N, analytic_N(t0_N, u_N, tau_s, i * dt_s), 1e-9) << "step " << i;
  }
}

TEST(WinchLag, TimeConstantIsWhereTheResponseHasCoveredOneMinusOneOverE) {
  const double tau_s = 0.2, dt_s = 0.5e-3;
  const WinchLag lag(tau_s, dt_s);
  double t_N = 0.0;
  for (int i = 0; i < 400; ++i) t_N = lag.step(t_N, 1000.0);  // 400 * 0.5 ms = tau
  EXPECT_NEAR(t_N, 1000.0 * (1.0 - std::exp(-1.0)), 1e-9);
}

TEST(WinchLag, ExactWhateverTheStepSize) {
  // Exact for a held command: one step of 4 ms lands where four of 1 ms do.
  const WinchLag coarse(0.05, 4e-3), fine(0.05, 1e-3);
  double a_N = 1500.0, b_N = 1500.0;
  a_N = coarse.step(a_N, 300.0);
  for (int i = 0; i < 4; ++i) b_N = fine.step(b_N, 300.0);
  EXPECT_NEAR(a_N, b_N, 1e-9);
}

TEST(WinchLag, ZeroTimeConstantIsTheIdealWinch) {
  const WinchLag ideal(0.0, 1e-3);
  EXPECT_EQ(ideal.decay(), 0.0);
  EXPECT_EQ(ideal.step(2000.0, 500.0), 500.0);
}

}  // namespace
}  // namespace trunk::sim
