#include "robot_parameters.hpp"

#include <charconv>
#include <stdexcept>

namespace trunk::sim {
namespace {

std::string number_text(double v) {
  char text[32];
  const auto written = std::to_chars(text, text + sizeof text, v, std::chars_format::general);
  return std::string(text, written.ptr);
}

}  // namespace

const RobotParameter* find_robot_parameter(const std::string& name) {
  for (const RobotParameter& p : kRobotParameters) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

void check_robot_parameter(const RobotParameter& p, double v) {
  if (!(v >= p.min && v <= p.max)) {
    throw std::invalid_argument(std::string("--") + p.name + " must be in [" + number_text(p.min) + ", " +
                                number_text(p.max) + "] " + p.unit + ", got " + number_text(v));
  }
}

void check_robot_parameter(const std::string& name, double v) {
  const RobotParameter* p = find_robot_parameter(name);
  if (p == nullptr) throw std::invalid_argument("unknown robot parameter '" + name + "'");
  check_robot_parameter(*p, v);
}

}  // namespace trunk::sim
