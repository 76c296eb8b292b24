#include "run_result_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace trunk::sim {
namespace {

RunResult a_run() {
  RunResult r;
  r.outcome = RunOutcome::Success;
  r.success = true;
  r.peak_hip_torque_Nm = static_cast<double>(646.3f);
  r.peak_trunk_torque_Nm = {0.1, 2.5};
  r.trajectory_sha256 = "ab";
  return r;
}

TwinConfig a_config() {
  TwinConfig c;
  c.ts_s = 0.15;
  return c;
}

TEST(RunResultJson, AFloatValueIsWrittenAsTheFloatsShortestDecimal) {
  EXPECT_EQ(float_shortest_decimal(static_cast<double>(646.3f)), 646.3);
  EXPECT_EQ(float_shortest_decimal(0.1), 0.1);  // not a float value: unchanged
  EXPECT_EQ(float_shortest_decimal(1e300), 1e300);
  EXPECT_TRUE(std::isnan(float_shortest_decimal(std::numeric_limits<double>::quiet_NaN())));
  const std::string text = run_json(a_run(), a_config(), {}).dump();
  EXPECT_NE(text.find("\"peak_hip_torque_Nm\":646.3,"), std::string::npos) << text;
}

TEST(RunResultJson, DoublesInShortestRoundTripForm) {
  using Json = nlohmann::ordered_json;
  EXPECT_EQ(json_text(Json(0.15)), "0.15");
  EXPECT_EQ(json_text(Json(0.1 + 0.2)), "0.30000000000000004");
  EXPECT_EQ(json_text(Json(std::numeric_limits<double>::infinity())), "null");
  const nlohmann::ordered_json j = run_json(a_run(), a_config(), {});
  EXPECT_EQ(j["params"]["ts"].dump(), "0.15");
  EXPECT_EQ(j["peak_trunk_torque_Nm"].dump(), "[0.1,2.5]");
}

TEST(RunResultJson, ControlCharactersAreEscaped) {
  EXPECT_EQ(json_text(nlohmann::ordered_json("a\"b\\c\nd\x01")), "\"a\\\"b\\\\c\\nd\\u0001\"");
  EXPECT_EQ(json_text(nlohmann::ordered_json("bad \xff byte")), "\"bad \xef\xbf\xbd byte\"");  // U+FFFD
  RunResult r = a_run();
  r.failure_detail = "line\tbreak";
  EXPECT_EQ(nlohmann::json::parse(run_json(r, a_config(), {}).dump())["failure_detail"], "line\tbreak");
}

TEST(RunResultJson, KeysInTheOrderTrunkSimPrintsThem) {
  const nlohmann::ordered_json j = run_json(a_run(), a_config(), {});
  std::string keys;
  for (const auto& kv : j.items()) keys += kv.key() + " ";
  EXPECT_EQ(keys,
            "outcome success failure_detail t_failure_s peak_hip_torque_Nm peak_hip_torque_t_s peak_trunk_torque_Nm "
            "static t_upright_s t_end_s steps cycles wall_s total_mass_kg settled_vertical_force_N trajectory_sha256 "
            "firmware_state firmware_faults firmware_rx_rejected params ");
  std::string params;
  for (const auto& kv : j["params"].items()) params += kv.key() + " ";
  EXPECT_EQ(params, "model k_low ts k_high kd tension_tau support dt dt_support control_period_us ");
}

TEST(RunResultJson, TheObjectTakesFurtherKeys) {
  RunJsonExtras x;
  x.k_low_Nm_rad = 200.0;
  nlohmann::ordered_json j = run_json(a_run(), a_config(), x);
  j["mode"] = "lockstep";
  const nlohmann::json back = nlohmann::json::parse(json_text(j));
  EXPECT_EQ(back["mode"], "lockstep");
  EXPECT_EQ(back["params"]["k_low"], 200.0);
  EXPECT_TRUE(back["params"]["k_high"].is_null());
}

}  // namespace
}  // namespace trunk::sim
