#include "robot_multibody.hpp"

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyLink.h>

#include <limits>

namespace trunk::sim {

std::unique_ptr<btMultiBody> build_robot_multibody(const RobotSpec& robot, const RobotInertia& inertia) {
  const BodyInertia& lb = inertia.lower_body;
  const auto& trunk = robot.trunk;
  const size_t n_links = inertia.trunk_links.size();
  // The base is the fixed world; its mass and inertia never enter the dynamics of a fixed base.
  auto mb = std::make_unique<btMultiBody>(static_cast<int>(n_links) + 1, btScalar(1), btVector3(1, 1, 1), true,
                                          false);
  mb->setBasePos(btVector3(0, 0, 0));
  mb->setWorldToBaseRot(btQuaternion(0, 0, 0, 1));
  const btVector3 z(0, 0, 1);
  const btQuaternion identity(0, 0, 0, 1);

  // Lower body: planar joint; its position variables are then (pitch, y_com, x_com) in world terms.
  mb->setupPlanar(0, lb.mass_kg, btVector3(lb.inertia_xx_kg_m2, lb.inertia_yy_kg_m2, lb.inertia_zz_kg_m2), -1,
                  identity, z, btVector3(0, 0, 0), true);
  for (size_t k = 0; k < n_links; ++k) {
    const BodyInertia& b = inertia.trunk_links[k];
    btVector3 parent_com_to_pivot;
    if (k == 0) {
      // hip: the leg's top, 'leg length' above the ankle, in the lower body's COM frame
      parent_com_to_pivot = btVector3(-lb.com_x_m, robot.lower_body.leg_length_m - lb.com_y_m, 0);
    } else {
      const BodyInertia& p = inertia.trunk_links[k - 1];
      parent_com_to_pivot = btVector3(trunk.link_length_m[k - 1] - p.com_x_m, -p.com_y_m, 0);
    }
    mb->setupRevolute(static_cast<int>(k) + 1, b.mass_kg,
                      btVector3(b.inertia_xx_kg_m2, b.inertia_yy_kg_m2, b.inertia_zz_kg_m2), static_cast<int>(k),
                      identity, z, parent_com_to_pivot, btVector3(b.com_x_m, b.com_y_m, 0), true);
  }
  mb->finalizeMultiDof();
  mb->setLinearDamping(0);
  mb->setAngularDamping(0);
  mb->setUseGyroTerm(false);  // exactly zero for planar motion anyway (omega parallel to a principal axis)
  mb->setMaxCoordinateVelocity(std::numeric_limits<btScalar>::infinity());
  mb->setCanSleep(false);
  mb->setHasSelfCollision(false);
  return mb;
}

}  // namespace trunk::sim
