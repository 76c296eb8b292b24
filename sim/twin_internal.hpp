// What the twin's stage files (twin_build.cpp, twin.cpp, twin_observe.cpp, twin_snapshot.cpp) share and
// nothing else includes: the definitions of Twin's private types.
#pragma once

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyLink.h>

#include <cmath>
#include <string>
#include <vector>

#include "twin.hpp"

#ifndef BT_USE_DOUBLE_PRECISION
#error "the twin needs Bullet's double-precision build (BT_USE_DOUBLE_PRECISION)"
#endif

namespace trunk::sim {

// A named point fixed to a body, touching a horizontal surface with the penalty model.
struct Twin::PointDef {
  std::string name;
  ContactPointKind kind;
  int body;             // 0 = lower body, k = trunk link k
  double local_x_m;     // in the body's frame (lower body: ankle origin; link: proximal-joint origin)
  double local_y_m;
  double surface_y_m;
  bool is_support;
  bool is_fall;
};

// Per-body planar kinematics: frame origin, angle, rates and centre of mass, in world coordinates.
struct Twin::Kinematics {
  std::vector<double> angle, cos_a, sin_a, omega;  // body angle from world +x (lower body: its pitch)
  std::vector<double> ox, oy, ovx, ovy;            // frame origin position / velocity
  std::vector<double> cx, cy, cvx, cvy;            // centre of mass position / velocity

  void resize(size_t n) {
    for (auto* v : {&angle, &cos_a, &sin_a, &omega, &ox, &oy, &ovx, &ovy, &cx, &cy, &cvx, &cvy}) v->assign(n, 0.0);
  }
};

// The work arrays of Bullet's articulated-body step.
struct Twin::AbaScratch {
  btAlignedObjectArray<btScalar> r;
  btAlignedObjectArray<btVector3> v;
  btAlignedObjectArray<btMatrix3x3> m;
};

}  // namespace trunk::sim
