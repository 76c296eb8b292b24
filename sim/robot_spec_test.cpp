#include "robot_spec.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

namespace trunk::sim {
namespace {

struct PresetCase {
  const char* name;
  std::vector<double> lengths;
  std::vector<double> masses;
};

class PresetTest : public ::testing::TestWithParam<PresetCase> {};

TEST_P(PresetTest, LengthsMassesAndTotalMatchModelMd) {
  const PresetCase& c = GetParam();
  RobotSpec spec;
  spec.trunk = TrunkSpec::preset(c.name);
  ASSERT_EQ(spec.trunk.link_count(), c.lengths.size());
  for (size_t i = 0; i < c.lengths.size(); ++i) {
    EXPECT_NEAR(spec.trunk.link_length_m[i], c.lengths[i], 1e-12) << "link " << i + 1;
    EXPECT_NEAR(spec.trunk.link_mass_kg[i], c.masses[i], 1e-12) << "link " << i + 1;
  }
  EXPECT_NEAR(spec.trunk.total_length_m(), 1.0, 1e-12);
  EXPECT_NEAR(spec.trunk.total_mass_kg(), 40.0, 1e-12);
  EXPECT_NEAR(spec.total_mass_kg(), 90.0, 1e-12);
  const RobotInertia in = compute_inertia(spec);
  double sum = in.lower_body.mass_kg;
  for (const auto& b : in.trunk_links) sum += b.mass_kg;
  EXPECT_NEAR(sum, 90.0, 1e-12);
  EXPECT_NEAR(in.total_mass_kg, 90.0, 1e-12);
  // Upper body (trunk + head) 45 kg; the head's 5 kg is merged into the last link.
  EXPECT_NEAR(in.trunk_links.back().mass_kg, c.masses.back() + 5.0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(
    ModelMd, PresetTest,
    ::testing::Values(PresetCase{"A", {0.25, 0.25, 0.25, 0.25}, {10, 10, 10, 10}},
                      PresetCase{"B", {0.4, 0.3, 0.2, 0.1}, {16, 12, 8, 4}},
                      PresetCase{"C", {0.1, 0.2, 0.3, 0.4}, {4, 8, 12, 16}},
                      PresetCase{"rigid", {1.0}, {40}}),
    [](const ::testing::TestParamInfo<PresetCase>& p) { return std::string(p.param.name); });

TEST(RobotSpec, LowerBodyMassPropertiesByHand) {
  // Foot 5 kg rod on y = 0 over [-0.25, 0.25]; leg 40 kg rod on x = 0 over [0, 1].
  // COM y = 40*0.5/45 = 4/9 m. I_zz = 5*0.5^2/12 + 5*(4/9)^2 + 40*1/12 + 40*(0.5-4/9)^2.
  const RobotInertia in = compute_inertia(RobotSpec{});
  const double yc = 4.0 / 9.0;
  EXPECT_NEAR(in.lower_body.mass_kg, 45.0, 1e-12);
  EXPECT_NEAR(in.lower_body.com_x_m, 0.0, 1e-12);
  EXPECT_NEAR(in.lower_body.com_y_m, yc, 1e-12);
  const double izz = 5.0 * 0.25 / 12.0 + 5.0 * yc * yc + 40.0 / 12.0 + 40.0 * (0.5 - yc) * (0.5 - yc);
  EXPECT_NEAR(in.lower_body.inertia_zz_kg_m2, izz, 1e-12);
}

TEST(RobotSpec, HeadMergedIntoTheLastLinkByParallelAxis) {
  // Model A, link 4: 10 kg rod over [0, 0.25] + 5 kg at 0.25. COM = (10*0.125 + 5*0.25)/15 = 1/6 m.
  // I_zz = 10*0.25^2/12 + 10*(0.125 - 1/6)^2 + 5*(0.25 - 1/6)^2 = 0.104166... kg.m^2
  const RobotInertia in = compute_inertia(RobotSpec{});
  const BodyInertia& last = in.trunk_links.back();
  EXPECT_NEAR(last.com_x_m, 1.0 / 6.0, 1e-12);
  EXPECT_NEAR(last.com_y_m, 0.0, 1e-12);
  const double izz = 10.0 * 0.0625 / 12.0 + 10.0 * (0.125 - 1.0 / 6.0) * (0.125 - 1.0 / 6.0) +
                     5.0 * (0.25 - 1.0 / 6.0) * (0.25 - 1.0 / 6.0);
  EXPECT_NEAR(last.inertia_zz_kg_m2, izz, 1e-12);
  // Link 1: a plain rod, COM at its middle, I = m L^2 / 12.
  EXPECT_NEAR(in.trunk_links[0].com_x_m, 0.125, 1e-12);
  EXPECT_NEAR(in.trunk_links[0].inertia_zz_kg_m2, 10.0 * 0.0625 / 12.0, 1e-12);
}

TEST(RobotSpec, PointMassOptionZeroesTheLinksOwnInertia) {
  RobotSpec spec;
  spec.trunk_links_point_masses = true;
  const RobotInertia in = compute_inertia(spec);
  EXPECT_EQ(in.trunk_links[0].inertia_zz_kg_m2, 0.0);
  // Last link: 10 kg at 0.125 and 5 kg at 0.25 about their COM 1/6.
  const double izz = 10.0 * (0.125 - 1.0 / 6.0) * (0.125 - 1.0 / 6.0) + 5.0 * (0.25 - 1.0 / 6.0) * (0.25 - 1.0 / 6.0);
  EXPECT_NEAR(in.trunk_links.back().inertia_zz_kg_m2, izz, 1e-12);
  // The lower body keeps its rods' inertia.
  EXPECT_GT(in.lower_body.inertia_zz_kg_m2, 4.0);
}

TEST(RobotSpec, WholeBodyComInTheFourLeggedPosture) {
  // model.md: with the trunk horizontal, the COM is about 0.28 m ahead of the ankle: (40*0.5 + 5*1)/90.
  for (const auto& name : TrunkSpec::preset_names()) {
    RobotSpec spec;
    spec.trunk = TrunkSpec::preset(name);
    const RobotInertia in = compute_inertia(spec);
    double mx = in.lower_body.mass_kg * in.lower_body.com_x_m;
    double start = 0.0;
    for (size_t k = 0; k < in.trunk_links.size(); ++k) {
      mx += in.trunk_links[k].mass_kg * (start + in.trunk_links[k].com_x_m);
      start += spec.trunk.link_length_m[k];
    }
    EXPECT_NEAR(mx / 90.0, 25.0 / 90.0, 1e-12) << name;
  }
}

TEST(RobotSpec, UserTrunkFromRatios) {
  const TrunkSpec t = TrunkSpec::from_ratios("mine", {1, 3}, 0.8, 50.0);
  ASSERT_EQ(t.link_count(), 2u);
  EXPECT_NEAR(t.link_length_m[0], 0.2, 1e-12);
  EXPECT_NEAR(t.link_length_m[1], 0.6, 1e-12);
  EXPECT_NEAR(t.link_mass_kg[1], 30.0, 1e-12);
  EXPECT_EQ(t.joint_count(), 1u);
}

TEST(RobotSpec, RejectsBadTrunks) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  TrunkSpec t;
  t.link_length_m = {};
  t.link_mass_kg = {};
  EXPECT_THROW(t.validate(), std::invalid_argument);
  t.link_length_m = {0.5, -0.5};
  t.link_mass_kg = {10, 10};
  EXPECT_THROW(t.validate(), std::invalid_argument);
  t.link_length_m = {0.5, 0.5};
  t.link_mass_kg = {10, nan};
  EXPECT_THROW(t.validate(), std::invalid_argument);
  t.link_mass_kg = {10};
  EXPECT_THROW(t.validate(), std::invalid_argument);
  t.link_mass_kg = {10, 0.0};
  EXPECT_THROW(t.validate(), std::invalid_argument);
  EXPECT_THROW(TrunkSpec::preset("D"), std::invalid_argument);
  EXPECT_THROW(TrunkSpec::from_ratios("x", {1, 0}), std::invalid_argument);
  EXPECT_THROW(TrunkSpec::from_ratios("x", {}), std::invalid_argument);
  RobotSpec r;
  r.head_mass_kg = -1;
  EXPECT_THROW(r.validate(), std::invalid_argument);
  r = RobotSpec{};
  r.lower_body.leg_length_m = 0.0;
  EXPECT_THROW(compute_inertia(r), std::invalid_argument);
}

TEST(RobotSpec, ErrorMessageNamesTheLink) {
  TrunkSpec t = TrunkSpec::preset("A");
  t.link_length_m[2] = -0.1;
  try {
    t.validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("link 3 length"), std::string::npos) << e.what();
  }
}

TEST(RobotSpec, LinkHoldingATrunkPoint) {
  // model.md: the point 0.75 m from the hip is a joint on model A -> the link below it, link 3.
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("A"), 0.75), 2u);
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("B"), 0.75), 2u);  // (0.7, 0.9]
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("C"), 0.75), 3u);  // (0.6, 1.0]
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("rigid"), 0.75), 0u);
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("A"), 0.25), 0u);
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("A"), 0.2501), 1u);
  EXPECT_EQ(trunk_link_holding(TrunkSpec::preset("A"), 1.0), 3u);
  EXPECT_THROW(trunk_link_holding(TrunkSpec::preset("A"), 0.0), std::invalid_argument);
  EXPECT_THROW(trunk_link_holding(TrunkSpec::preset("A"), 1.01), std::invalid_argument);
  EXPECT_NEAR(trunk_link_start_m(TrunkSpec::preset("B"), 2), 0.7, 1e-12);
}

}  // namespace
}  // namespace trunk::sim
