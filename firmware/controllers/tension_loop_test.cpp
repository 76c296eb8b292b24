#include "controllers/tension_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace trunk::fw {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kDt_s = 0.001f;  // 1 kHz

// A set-point schedule with steps, holds and a ramp, all inside 0..5000 N.
std::vector<float> step_schedule() {
  std::vector<float> sp;
  for (int k = 0; k < 200; ++k) sp.push_back(2000.0f);   // K_high
  for (int k = 0; k < 300; ++k) sp.push_back(0.0f);      // switch to the slack end at once
  for (int k = 0; k < 300; ++k) sp.push_back(816.3f);    // K_low = 2100 N·m/rad on the default table
  for (int k = 0; k < 300; ++k) sp.push_back(static_cast<float>(k) * 4.1f);  // ramp
  for (int k = 0; k < 200; ++k) sp.push_back(5000.0f);  // the command range's top, exactly
  for (int k = 0; k < 200; ++k) sp.push_back(1234.5f);
  return sp;
}

TEST(TensionLoop, DefaultsFromTheInterface) {
  const TensionLoop::Config c;
  EXPECT_EQ(c.kp, 0.5f);
  EXPECT_EQ(c.ki_per_s, 20.0f);
  EXPECT_EQ(c.command_min_N, 0.0f);
  EXPECT_EQ(c.command_max_N, 5000.0f);
  EXPECT_TRUE(TensionLoop().valid());
}

TEST(TensionLoop, IdealWinchGetsTheSetPointExactly) {
  TensionLoop loop;
  ASSERT_TRUE(loop.reset(2000.0f));
  float previous_command_N = 2000.0f;  // the winch reached the reset value
  for (float sp : step_schedule()) {
    const float measured_N = previous_command_N;  // ideal winch: meas(k) = cmd(k−1)
    const TensionLoop::Outputs out = loop.step({sp, measured_N, kDt_s});
    ASSERT_EQ(out.command_N, sp);
    EXPECT_FALSE(out.saturated);
    EXPECT_FALSE(out.invalid);
    EXPECT_EQ(out.error_N, 0.0f);
    EXPECT_EQ(out.integral_N, 0.0f);
    previous_command_N = out.command_N;
  }
}

// Winch model in the test: first-order lag with time constant tau_s, a DC gain and an offset
// (loss in the winch and the string's friction): meas(k) reflects cmd(k−1).
struct LagWinch {
  double tau_s;
  double gain;
  double offset_N;
  double tension_N;
  double step(double command_N) {  // returns the reading of the next cycle
    const double alpha = 1.0 - std::exp(-static_cast<double>(kDt_s) / tau_s);
    tension_N += alpha * (gain * command_N + offset_N - tension_N);
    return tension_N;
  }
};

TEST(TensionLoop, LaggingWinchConvergesWithZeroSteadyStateError) {
  struct Case {
    double tau_s, gain, offset_N;
  };
  for (const Case& c : {Case{0.02, 1.0, 0.0}, Case{0.05, 0.9, -20.0}, Case{0.2, 1.1, 35.0}}) {
    TensionLoop loop;
    ASSERT_TRUE(loop.reset(2000.0f));
    // Start settled on 2000 N for this winch.
    LagWinch winch{c.tau_s, c.gain, c.offset_N, 2000.0};
    float measured_N = 2000.0f;
    const float sp = 600.0f;
    TensionLoop::Outputs out;
    for (int k = 0; k < 8000; ++k) {  // 8 s
      out = loop.step({sp, measured_N, kDt_s});
      ASSERT_FALSE(out.invalid);
      measured_N = static_cast<float>(winch.step(out.command_N));
    }
    EXPECT_NEAR(measured_N, sp, 0.01) << c.tau_s;  // sensor resolution is 0.1 N
    EXPECT_NEAR(out.error_N, 0.0, 0.01);
    // The command settles where the winch holds sp: (sp − offset)/gain.
    EXPECT_NEAR(out.command_N, (sp - c.offset_N) / c.gain, 0.05) << c.tau_s;
    EXPECT_FALSE(out.saturated);
  }
}

TEST(TensionLoop, FeedForwardAloneLeavesTheWinchsError) {
  // The same winch without feedback keeps the error (1 − gain)·sp − offset: the PI above is what
  // removed it.
  TensionLoop loop(TensionLoop::Config{0.0f, 0.0f, 0.0f, 5000.0f});
  ASSERT_TRUE(loop.reset(600.0f));
  LagWinch winch{0.05, 0.9, -20.0, 0.0};
  float measured_N = 0.0f;
  for (int k = 0; k < 8000; ++k) {
    measured_N = static_cast<float>(winch.step(loop.step({600.0f, measured_N, kDt_s}).command_N));
  }
  EXPECT_NEAR(measured_N, 0.9 * 600.0 - 20.0, 0.01);
}

TEST(TensionLoop, CommandIsClampedToItsRange) {
  TensionLoop loop;
  loop.reset(2000.0f);
  TensionLoop::Outputs out = loop.step({6000.0f, 2000.0f, kDt_s});
  EXPECT_EQ(out.command_N, 5000.0f);
  EXPECT_TRUE(out.saturated);
  loop.reset(0.0f);
  out = loop.step({-10.0f, 0.0f, kDt_s});
  EXPECT_EQ(out.command_N, 0.0f);
  EXPECT_TRUE(out.saturated);
  // A narrower range.
  TensionLoop narrow(TensionLoop::Config{0.5f, 20.0f, 50.0f, 3000.0f});
  narrow.reset(50.0f);
  out = narrow.step({10.0f, 50.0f, kDt_s});
  EXPECT_EQ(out.command_N, 50.0f);
  EXPECT_TRUE(out.saturated);
  // An out-of-range set-point that the ideal winch reaches clamped: no error, no windup.
  narrow.reset(3000.0f);
  for (int k = 0; k < 100; ++k) {
    out = narrow.step({4000.0f, 3000.0f, kDt_s});
    EXPECT_EQ(out.command_N, 3000.0f);
    EXPECT_EQ(out.error_N, 0.0f);
  }
  EXPECT_EQ(loop.integral_N(), 0.0f);
}

TEST(TensionLoop, NoIntegratorGrowthWhileSaturatedHigh) {
  TensionLoop loop;
  loop.reset(4000.0f);
  // The winch is stalled at 3000 N under a 4000 N set-point: e = 1000 N every cycle.
  // u = 4000 + 0.5·1000 + I, I grows by 20·1000·0.001 = 20 N per cycle: 25 cycles reach u = 5000
  // exactly (not yet clipped); from the 26th the command would exceed 5000 N, so I stays at 500 N.
  for (int k = 1; k <= 25; ++k) {
    const TensionLoop::Outputs out = loop.step({4000.0f, 3000.0f, kDt_s});
    EXPECT_NEAR(out.integral_N, 20.0 * k, 1e-3) << k;
    EXPECT_FALSE(out.saturated) << k;
  }
  for (int k = 26; k <= 2000; ++k) {
    const TensionLoop::Outputs out = loop.step({4000.0f, 3000.0f, kDt_s});
    ASSERT_NEAR(out.integral_N, 500.0, 1e-3) << k;  // without anti-windup: 20·k
    ASSERT_EQ(out.command_N, 5000.0f);
    ASSERT_TRUE(out.saturated);
  }
  // Saturated high but the error points back (the winch overshoots): the integrator unwinds.
  const TensionLoop::Outputs out = loop.step({6000.0f, 5100.0f, kDt_s});
  // r = clamp(4000) = 4000, e = −1100: u = 6000 − 550 + 500 − 22 = 5928 -> 5000, I = 478.
  EXPECT_TRUE(out.saturated);
  EXPECT_NEAR(out.integral_N, 478.0, 1e-3);
}

TEST(TensionLoop, NoIntegratorGrowthWhileSaturatedLow) {
  TensionLoop loop;
  loop.reset(100.0f);
  // The string is stuck tight at 1000 N under a 100 N set-point: e = −900 N, u < 0 at once.
  for (int k = 0; k < 2000; ++k) {
    const TensionLoop::Outputs out = loop.step({100.0f, 1000.0f, kDt_s});
    ASSERT_EQ(out.command_N, 0.0f);
    ASSERT_TRUE(out.saturated);
    ASSERT_EQ(out.integral_N, 0.0f);
  }
}

TEST(TensionLoop, UnusableInputHoldsTheCommandAndTheState) {
  const TensionLoop::Inputs bad_inputs[] = {
      {kNan, 1500.0f, kDt_s}, {kInf, 1500.0f, kDt_s},  {1500.0f, kNan, kDt_s},
      {1500.0f, -kInf, kDt_s}, {1500.0f, 1500.0f, kNan}, {1500.0f, 1500.0f, 0.0f},
      {1500.0f, 1500.0f, -0.001f}, {1500.0f, 1500.0f, kInf},
  };
  for (const TensionLoop::Inputs& bad : bad_inputs) {
    TensionLoop loop;
    TensionLoop reference;  // never sees the bad step
    loop.reset(2000.0f);
    reference.reset(2000.0f);
    // Build some state first: a lagging measurement.
    for (int k = 0; k < 10; ++k) {
      loop.step({1500.0f, 1800.0f, kDt_s});
      reference.step({1500.0f, 1800.0f, kDt_s});
    }
    const float held = loop.last_command_N();
    const TensionLoop::Outputs out = loop.step(bad);
    EXPECT_TRUE(out.invalid);
    EXPECT_EQ(out.command_N, held);
    EXPECT_EQ(loop.integral_N(), reference.integral_N());
    // The next good step is exactly what it would have been without the bad one.
    const TensionLoop::Outputs a = loop.step({1400.0f, 1700.0f, kDt_s});
    const TensionLoop::Outputs b = reference.step({1400.0f, 1700.0f, kDt_s});
    EXPECT_EQ(a.command_N, b.command_N);
    EXPECT_EQ(a.integral_N, b.integral_N);
    EXPECT_FALSE(a.invalid);
  }
  // Absurd finite measurement whose proportional feedback overflows float: held and flagged.
  TensionLoop loop(TensionLoop::Config{10.0f, 20.0f, 0.0f, 5000.0f});
  loop.reset(1000.0f);
  const TensionLoop::Outputs out = loop.step({1000.0f, -3.0e38f, kDt_s});
  EXPECT_TRUE(out.invalid);
  EXPECT_EQ(out.command_N, 1000.0f);
  EXPECT_EQ(loop.integral_N(), 0.0f);
  // With the default gains the same reading is finite arithmetic: the command clips at the top
  // and the integration is dropped (anti-windup), no flag needed.
  TensionLoop plain;
  plain.reset(1000.0f);
  const TensionLoop::Outputs clipped = plain.step({1000.0f, -3.0e38f, kDt_s});
  EXPECT_FALSE(clipped.invalid);
  EXPECT_TRUE(clipped.saturated);
  EXPECT_EQ(clipped.command_N, 5000.0f);
  EXPECT_EQ(plain.integral_N(), 0.0f);
}

TEST(TensionLoop, ResetStartsFromTheGivenSetPoint) {
  TensionLoop loop;
  for (int k = 0; k < 50; ++k) loop.step({4000.0f, 3000.0f, kDt_s});  // wind the integrator
  ASSERT_GT(loop.integral_N(), 0.0f);
  EXPECT_TRUE(loop.reset(3000.0f));
  EXPECT_EQ(loop.integral_N(), 0.0f);
  EXPECT_EQ(loop.last_command_N(), 3000.0f);
  const TensionLoop::Outputs out = loop.step({3000.0f, 3000.0f, kDt_s});
  EXPECT_EQ(out.command_N, 3000.0f);
  EXPECT_EQ(out.error_N, 0.0f);
  // Non-finite reset: refused, starts from the range's bottom.
  EXPECT_FALSE(loop.reset(kNan));
  EXPECT_EQ(loop.last_command_N(), 0.0f);
  // Out-of-range reset value: clamped.
  EXPECT_TRUE(loop.reset(9000.0f));
  EXPECT_EQ(loop.last_command_N(), 5000.0f);
}

TEST(TensionLoop, InvalidConfigCommandsZeroAndFlags) {
  for (const TensionLoop::Config c :
       {TensionLoop::Config{kNan, 20.0f, 0.0f, 5000.0f}, TensionLoop::Config{0.5f, -1.0f, 0.0f, 5000.0f},
        TensionLoop::Config{-0.5f, 20.0f, 0.0f, 5000.0f}, TensionLoop::Config{0.5f, 20.0f, 10.0f, 5.0f},
        TensionLoop::Config{0.5f, 20.0f, -kInf, 5000.0f}, TensionLoop::Config{0.5f, 20.0f, 0.0f, kNan}}) {
    EXPECT_FALSE(TensionLoop::config_valid(c));
    TensionLoop loop(c);
    EXPECT_FALSE(loop.valid());
    EXPECT_FALSE(loop.reset(1000.0f));
    const TensionLoop::Outputs out = loop.step({1000.0f, 1000.0f, kDt_s});
    EXPECT_TRUE(out.invalid);
    EXPECT_EQ(out.command_N, 0.0f);
  }
}

}  // namespace
}  // namespace trunk::fw
