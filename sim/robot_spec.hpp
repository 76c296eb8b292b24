// The robot's description (model.md, Bodies and Joints): the lower body (foot + leg, one rigid body), a
// trunk of n >= 1 rigid links from the hip (bottom) to the tip, and the head, a point mass at the tip.
// Presets A, B, C and rigid are model.md's; any user trunk is accepted after validation.
//
// Body frames (planar, x forward, y up, angles counter-clockwise about +z):
//   lower body: origin at the ankle (the middle of the foot), x toward the toe, y up the leg to the hip.
//   trunk link k (k = 1..n): origin at its proximal joint (the hip for link 1), x along the link toward
//   the tip. Link k's mass is a uniform rod over [0, L_k] (or a point at L_k/2, option), and the head's
//   point mass is merged into the last link at x = L_n (parallel-axis theorem, exact).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "robot_constants.hpp"

namespace trunk::sim {

struct TrunkSpec {
  std::string name = "A";
  std::vector<double> link_length_m;  // from the hip (bottom) to the tip
  std::vector<double> link_mass_kg;   // same order

  // "A" (1:1:1:1), "B" (4:3:2:1), "C" (1:2:3:4) or "rigid" (one link); 1.0 m, 40 kg/m. Throws
  // std::invalid_argument on an unknown name.
  static TrunkSpec preset(const std::string& name);
  static std::vector<std::string> preset_names();
  // Links in the given length ratios, scaled to total_length_m, each with mass_per_length * its length.
  static TrunkSpec from_ratios(std::string name, const std::vector<double>& ratios,
                               double total_length_m = kTrunkLength_m,
                               double mass_per_length_kg_m = kTrunkMassPerLength_kg_m);

  size_t link_count() const { return link_length_m.size(); }
  size_t joint_count() const { return link_length_m.empty() ? 0 : link_length_m.size() - 1; }
  double total_length_m() const;
  double total_mass_kg() const;
  // Throws std::invalid_argument: no link, mismatched list sizes, a length or mass not positive finite.
  void validate() const;
};

struct LowerBodySpec {
  double foot_length_m = kFootLength_m;
  double foot_mass_kg = kFootMass_kg;
  double leg_length_m = kLegLength_m;
  double leg_mass_kg = kLegMass_kg;

  double mass_kg() const { return foot_mass_kg + leg_mass_kg; }
  void validate() const;  // every value positive finite
};

struct RobotSpec {
  TrunkSpec trunk = TrunkSpec::preset("A");
  LowerBodySpec lower_body{};
  double head_mass_kg = kHeadMass_kg;      // >= 0
  bool trunk_links_point_masses = false;   // [choice option] trunk links' own inertia zero

  double total_mass_kg() const { return lower_body.mass_kg() + trunk.total_mass_kg() + head_mass_kg; }
  void validate() const;
};

// Mass, centre of mass and rotational inertia (about the COM, body axes) of one body in its own frame.
struct BodyInertia {
  double mass_kg = 0.0;
  double com_x_m = 0.0;
  double com_y_m = 0.0;
  double inertia_xx_kg_m2 = 0.0;  // planar bodies: I_zz = I_xx + I_yy
  double inertia_yy_kg_m2 = 0.0;
  double inertia_zz_kg_m2 = 0.0;
};

struct RobotInertia {
  BodyInertia lower_body;
  std::vector<BodyInertia> trunk_links;  // link 1..n; the last one carries the head
  double total_mass_kg = 0.0;
};

// Validates the spec (throws std::invalid_argument) and computes every body's mass properties.
RobotInertia compute_inertia(const RobotSpec& spec);

// 0-based index of the trunk link that holds the trunk point at distance_from_hip_m, measured along the
// straight trunk from the hip: the link whose span (start, end] contains it, so a point exactly at a
// joint belongs to the link below the joint (model.md: model A's 0.75 m point -> link 3, index 2).
// Throws std::invalid_argument unless 0 < distance <= trunk length.
size_t trunk_link_holding(const TrunkSpec& trunk, double distance_from_hip_m);
// Distance from the hip to the proximal joint of link index k (0 for k = 0).
double trunk_link_start_m(const TrunkSpec& trunk, size_t k);

}  // namespace trunk::sim
