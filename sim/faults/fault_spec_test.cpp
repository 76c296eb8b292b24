#include "faults/fault_spec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "trunk_can_meta.hpp"

namespace trunk::sim::faults {
namespace {

TEST(FaultSpec, ParsesKindTargetParamsStartAndDuration) {
  const FaultSpec f = parse_fault_spec("drop:HIP_FB:p=0.25,seed=7@0.1+0.05");
  EXPECT_EQ(f.kind, FaultKind::Drop);
  EXPECT_EQ(f.frame_id, static_cast<int32_t>(can::meta::kHipFb.frame_id));
  EXPECT_DOUBLE_EQ(f.probability, 0.25);
  EXPECT_EQ(f.seed, 7u);
  EXPECT_DOUBLE_EQ(f.start_s, 0.1);
  EXPECT_DOUBLE_EQ(f.duration_s, 0.05);
  EXPECT_TRUE(f.is_bus());
  EXPECT_TRUE(f.active_at(0.1));
  EXPECT_TRUE(f.active_at(0.149));
  EXPECT_FALSE(f.active_at(0.15));
  EXPECT_FALSE(f.active_at(0.0999));
}

TEST(FaultSpec, NegativeStartIsBeforeTheTransitionAndNoDurationLastsToTheEnd) {
  const FaultSpec f = parse_fault_spec("jam:winch@-0.5");
  EXPECT_EQ(f.kind, FaultKind::WinchJam);
  EXPECT_FALSE(f.is_bus());
  EXPECT_DOUBLE_EQ(f.start_s, -0.5);
  EXPECT_TRUE(std::isinf(f.duration_s));
  EXPECT_TRUE(f.active_at(1e6));
}

TEST(FaultSpec, TargetsByNameIdAllAndNode) {
  EXPECT_EQ(parse_fault_spec("corrupt:0x202:bits=2@0").frame_id, 0x202);
  EXPECT_EQ(parse_fault_spec("corrupt:0x202:bits=2@0").bits, 2u);
  EXPECT_EQ(parse_fault_spec("duplicate:all@0").frame_id, -1);
  EXPECT_EQ(parse_fault_spec("silent:WINCH@0.2").node, Node::Winch);
  EXPECT_EQ(parse_fault_spec("busoff:FW@0.2+0.01").node, Node::Fw);
  EXPECT_EQ(parse_fault_spec("babble:0x001:load=0.9@0").load, 0.9);
  EXPECT_EQ(parse_fault_spec("offset:hip_encoder:rad=-0.1@0").value, -0.1);
  EXPECT_EQ(parse_fault_spec("saturate:hip_drive:Nm=100@0").kind, FaultKind::DriveSaturation);
  EXPECT_EQ(parse_fault_spec(" stuck : tension @ 0.3 ").kind, FaultKind::TensionStuck);
  EXPECT_EQ(parse_fault_spec("stuck:posture@0").kind, FaultKind::PostureStuck);
}

TEST(FaultSpec, BadSpecsAreOneLineErrorsThatSayWhat) {
  const char* bad[] = {"",
                       "drop:HIP_FB",                 // no onset
                       "drop@0",                      // no target
                       "explode:HIP_FB@0",            // unknown kind
                       "drop:NO_SUCH_FRAME@0",        // unknown frame
                       "drop:0x800@0",                // not an 11-bit id
                       "drop:HIP_FB:p=2@0",           // probability > 1
                       "drop:HIP_FB:p=0.5,burst=2@0", // both
                       "drop:HIP_FB:ms=3@0",          // a key of another kind
                       "delay:HIP_FB@0",              // needs ms
                       "stuck:hip_drive@0",           // no such plant part for stuck
                       "silent:ROBOT@0",              // not a node
                       "babble:all@0",                // babble needs an id
                       "drop:SYNC@abc",               // not a number
                       "drop:SYNC@0+0",               // duration must be > 0
                       "drop:SYNC@nan",
                       "noise:hip_encoder@0",         // needs rad
                       "corrupt:HIP_CMD:bits=65@0"};
  for (const char* s : bad) {
    try {
      parse_fault_spec(s);
      ADD_FAILURE() << "accepted: " << s;
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
      EXPECT_NE(what.find("fault '"), std::string::npos) << what;
    }
  }
}

TEST(FaultSpec, EveryParametersRangeHoldsAtBothEdgesAsInThePythonParser) {
  std::ifstream in(TRUNK_FAULT_SPEC_EDGES);
  ASSERT_TRUE(in) << TRUNK_FAULT_SPEC_EDGES;
  const nlohmann::json doc = nlohmann::json::parse(in);
  ASSERT_GT(doc["cases"].size(), 0u);
  for (const auto& c : doc["cases"]) {
    const std::string spec = c["spec"].get<std::string>();
    bool accepted = true;
    try {
      parse_fault_spec(spec);
    } catch (const std::invalid_argument&) {
      accepted = false;
    }
    EXPECT_EQ(accepted, c["valid"].get<bool>()) << spec;
  }
}

TEST(FaultSpec, ScenarioFileListsSeveralAndRejectsOtherShapes) {
  const std::string path = ::testing::TempDir() + "/faults_scenario.json";
  {
    std::ofstream f(path);
    f << R"({"faults": ["drop:SYNC:burst=1@0.1", "stuck:hip_encoder@0.3+0.2"]})";
  }
  const auto faults = read_fault_file(path);
  ASSERT_EQ(faults.size(), 2u);
  EXPECT_EQ(faults[0].burst, 1u);
  EXPECT_EQ(faults[1].kind, FaultKind::EncoderStuck);
  {
    std::ofstream f(path);
    f << R"({"faults": [3]})";
  }
  EXPECT_THROW(read_fault_file(path), std::invalid_argument);
  {
    std::ofstream f(path);
    f << "not json";
  }
  EXPECT_THROW(read_fault_file(path), std::invalid_argument);
  EXPECT_THROW(read_fault_file(path + ".missing"), std::invalid_argument);
  std::remove(path.c_str());
}

TEST(FaultSpec, NodesSendTheirOwnFramesOnly) {
  EXPECT_TRUE(node_sends(Node::Hip, can::meta::kSync.frame_id));
  EXPECT_TRUE(node_sends(Node::Hip, can::meta::kHipFb.frame_id));
  EXPECT_FALSE(node_sends(Node::Hip, can::meta::kHipCmd.frame_id));
  EXPECT_TRUE(node_sends(Node::Fw, can::meta::kHipCmd.frame_id));
  EXPECT_TRUE(node_sends(Node::Winch, can::meta::kWinchFb.frame_id));
  EXPECT_TRUE(node_sends(Node::Host, can::meta::kHostCmd.frame_id));
}

}  // namespace
}  // namespace trunk::sim::faults
