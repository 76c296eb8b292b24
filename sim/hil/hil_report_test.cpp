#include "hil/hil_report.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>

namespace trunk::sim {
namespace {

HilReport report() {
  HilReport r;
  r.twin.ts_s = 0.15;
  r.start = HostStart{static_cast<double>(646.3f), 0.15, static_cast<double>(4000.0f)};
  r.run.peak_hip_torque_Nm = static_cast<double>(123.4f);
  r.sync_interval_us = {1000.0, 1250.0, 1400.0, 2000};
  r.sync_interval_deviation_us = {3.0, 250.0, 400.0, 2000};
  return r;
}

TEST(HilReport, TheStartsFloatsAreWrittenAsTheirShortestDecimal) {
  const std::string js = report_json(report());
  EXPECT_NE(js.find("\"k_low\":646.3,"), std::string::npos) << js;
  EXPECT_EQ(js.find("646.29998"), std::string::npos) << js;
  const nlohmann::json doc = nlohmann::json::parse(js);
  EXPECT_EQ(doc["params"]["k_low"].get<double>(), 646.3);
  EXPECT_EQ(doc["params"]["k_high"].get<double>(), 4000.0);
  EXPECT_EQ(doc["params"]["ts"].get<double>(), 0.15);
  // The peak hip torque is the drive's float command, written as trunk-sim writes it (one writer).
  EXPECT_EQ(doc["peak_hip_torque_Nm"].get<double>(), 123.4);
}

TEST(HilReport, StringsAreEscapedAndReadBackUnchanged) {
  HilReport r = report();
  r.hil_failure = "line one\nline \"two\"\t\\ end";
  const nlohmann::json doc = nlohmann::json::parse(report_json(r));
  EXPECT_EQ(doc["hil_failure"].get<std::string>(), r.hil_failure);
}

TEST(HilReport, TheKeysTheToolsReadKeepTheirNames) {
  const nlohmann::json doc = nlohmann::json::parse(report_json(report()));
  EXPECT_EQ(doc["cycle_time_us"]["p99"].get<double>(), 1250.0);
  EXPECT_EQ(doc["cycle_jitter_us"]["max"].get<double>(), 400.0);
  EXPECT_EQ(doc["cycle_jitter_us"]["count"].get<size_t>(), 2000u);
  for (const char* key : {"outcome", "params", "mode", "hil_ok", "late_frames", "missing_frames",
                          "firmware_response_us", "nodes", "lcm_states_published"}) {
    EXPECT_TRUE(doc.contains(key)) << key;
  }
  EXPECT_TRUE(doc["last_command_t_s"].is_null());
}

}  // namespace
}  // namespace trunk::sim
