// The robot as a Bullet btMultiBody (model.md §1): a fixed world base, the lower body on a planar joint
// about the ankle's plane, the trunk links revolute about z from the hip outwards. One construction for
// the twin and for the bench's stock-world comparison, so both step the same multibody.
#pragma once

#include <memory>

#include "robot_spec.hpp"

class btMultiBody;

namespace trunk::sim {

// Bullet-side damping, clamping, sleeping and gyroscopic terms are off: every force is the model's.
std::unique_ptr<btMultiBody> build_robot_multibody(const RobotSpec& robot, const RobotInertia& inertia);

}  // namespace trunk::sim
