// lcm-gen's decode() reads its hash through a helper GCC cannot see through when inlined into a test:
// a false -Wmaybe-uninitialized in generated code, silenced for the generated header only.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include "hil/lcm_link.hpp"
#pragma GCC diagnostic pop

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "hil/twin_options.hpp"

namespace trunk::sim {
namespace {

// The run's parameters as the options give them, and as they come back out of an LCM encoding.
TEST(RunParamsMessage, CarriesTheTwinsParametersThroughTheEncoding) {
  const TwinOptions o = parse_twin_options({"--realtime", "--model", "B", "--ts", "0.4", "--kd", "1",
                                            "--tension-tau", "0.02", "--settle", "0.5", "--hold", "1",
                                            "--support", "arm", "--time-scale", "60"});
  ASSERT_NO_THROW(o.twin.validate());
  const trunk_lcm::lcmt_run_params m = make_run_params(o.twin, hil_mode_name(o.mode), o.time_scale);
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  ASSERT_EQ(m.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  trunk_lcm::lcmt_run_params back;
  ASSERT_EQ(back.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));

  EXPECT_GT(back.utime, 1600000000000000);  // wall time in µs
  EXPECT_EQ(back.mode, "realtime");
  EXPECT_DOUBLE_EQ(back.time_scale, 60.0);
  EXPECT_EQ(back.model, "B");
  ASSERT_EQ(back.n_links, 4);
  EXPECT_EQ(back.link_length_m, o.twin.robot.trunk.link_length_m);
  EXPECT_DOUBLE_EQ(back.link_length_m[0], 0.4);  // B is 4:3:2:1 of 1 m
  EXPECT_DOUBLE_EQ(back.link_mass_kg[3], 4.0);   // 0.1 m at 40 kg/m
  EXPECT_DOUBLE_EQ(back.total_mass_kg, o.twin.robot.total_mass_kg());
  EXPECT_DOUBLE_EQ(back.ts_s, 0.4);
  EXPECT_DOUBLE_EQ(back.settle_s, 0.5);
  EXPECT_DOUBLE_EQ(back.hold_s, 1.0);
  EXPECT_DOUBLE_EQ(back.t_end_s, 8 * 0.4 + 1.0);
  EXPECT_EQ(back.support, "arm");
  EXPECT_DOUBLE_EQ(back.kd_Nms_rad, 1.0);
  EXPECT_DOUBLE_EQ(back.tension_tau_s, 0.02);
  EXPECT_DOUBLE_EQ(back.tension_max_N, o.twin.tension_max_N);
  EXPECT_DOUBLE_EQ(back.control_period_s, 0.001);
  EXPECT_DOUBLE_EQ(back.dt_s, o.twin.dt_s);
  EXPECT_DOUBLE_EQ(back.dt_support_s, o.twin.dt_support_s);
}

}  // namespace
}  // namespace trunk::sim
