#include "robot_spec.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace trunk::sim {
namespace {

bool positive_finite(double v) { return std::isfinite(v) && v > 0.0; }

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument(what); }

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// Second moments of a body made of uniform rods and point masses, accumulated about the frame origin,
// then shifted to the centre of mass.
struct MassAccumulator {
  double m = 0, mx = 0, my = 0, mxx = 0, myy = 0;

  void point(double mass, double x, double y) {
    m += mass;
    mx += mass * x;
    my += mass * y;
    mxx += mass * x * x;
    myy += mass * y * y;
  }
  // Uniform rod from (x0, y0) to (x1, y1); with_own_inertia = false treats it as a point at its middle.
  void rod(double mass, double x0, double y0, double x1, double y1, bool with_own_inertia) {
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    point(mass, cx, cy);
    if (with_own_inertia) {
      const double dx = x1 - x0, dy = y1 - y0;
      mxx += mass * dx * dx / 12.0;
      myy += mass * dy * dy / 12.0;
    }
  }
  BodyInertia result() const {
    BodyInertia b;
    b.mass_kg = m;
    b.com_x_m = mx / m;
    b.com_y_m = my / m;
    const double sxx = mxx - m * b.com_x_m * b.com_x_m;  // integral of (x - xc)^2 dm
    const double syy = myy - m * b.com_y_m * b.com_y_m;
    b.inertia_xx_kg_m2 = std::max(0.0, syy);  // about the x axis: y^2 (+ z^2 = 0)
    b.inertia_yy_kg_m2 = std::max(0.0, sxx);
    b.inertia_zz_kg_m2 = b.inertia_xx_kg_m2 + b.inertia_yy_kg_m2;
    return b;
  }
};

}  // namespace

std::vector<std::string> TrunkSpec::preset_names() { return {"A", "B", "C", "rigid"}; }

TrunkSpec TrunkSpec::preset(const std::string& name) {
  const std::string n = lower(name);
  if (n == "a") return from_ratios("A", {1, 1, 1, 1});
  if (n == "b") return from_ratios("B", {4, 3, 2, 1});
  if (n == "c") return from_ratios("C", {1, 2, 3, 4});
  if (n == "rigid") return from_ratios("rigid", {1});
  fail("unknown trunk preset '" + name + "' (expected A, B, C or rigid)");
}

TrunkSpec TrunkSpec::from_ratios(std::string name, const std::vector<double>& ratios,
                                 double total_length_m, double mass_per_length_kg_m) {
  if (ratios.empty()) fail("trunk '" + name + "': at least one link ratio is needed");
  if (!positive_finite(total_length_m)) fail("trunk '" + name + "': total length must be positive finite (got " + num(total_length_m) + " m)");
  if (!positive_finite(mass_per_length_kg_m)) fail("trunk '" + name + "': mass per length must be positive finite (got " + num(mass_per_length_kg_m) + " kg/m)");
  double sum = 0;
  for (size_t i = 0; i < ratios.size(); ++i) {
    if (!positive_finite(ratios[i])) fail("trunk '" + name + "': link " + std::to_string(i + 1) + " ratio must be positive finite (got " + num(ratios[i]) + ")");
    sum += ratios[i];
  }
  TrunkSpec t;
  t.name = std::move(name);
  for (double r : ratios) {
    const double length = total_length_m * r / sum;
    t.link_length_m.push_back(length);
    t.link_mass_kg.push_back(mass_per_length_kg_m * length);
  }
  return t;
}

double TrunkSpec::total_length_m() const {
  double s = 0;
  for (double l : link_length_m) s += l;
  return s;
}

double TrunkSpec::total_mass_kg() const {
  double s = 0;
  for (double m : link_mass_kg) s += m;
  return s;
}

void TrunkSpec::validate() const {
  if (link_length_m.empty()) fail("trunk '" + name + "': at least one link is needed");
  if (link_mass_kg.size() != link_length_m.size()) {
    fail("trunk '" + name + "': " + std::to_string(link_length_m.size()) + " link lengths but " +
         std::to_string(link_mass_kg.size()) + " link masses");
  }
  for (size_t i = 0; i < link_length_m.size(); ++i) {
    if (!positive_finite(link_length_m[i])) fail("trunk '" + name + "': link " + std::to_string(i + 1) + " length must be positive finite (got " + num(link_length_m[i]) + " m)");
    if (!positive_finite(link_mass_kg[i])) fail("trunk '" + name + "': link " + std::to_string(i + 1) + " mass must be positive finite (got " + num(link_mass_kg[i]) + " kg)");
  }
}

void LowerBodySpec::validate() const {
  if (!positive_finite(foot_length_m)) fail("lower body: foot length must be positive finite (got " + num(foot_length_m) + " m)");
  if (!positive_finite(foot_mass_kg)) fail("lower body: foot mass must be positive finite (got " + num(foot_mass_kg) + " kg)");
  if (!positive_finite(leg_length_m)) fail("lower body: leg length must be positive finite (got " + num(leg_length_m) + " m)");
  if (!positive_finite(leg_mass_kg)) fail("lower body: leg mass must be positive finite (got " + num(leg_mass_kg) + " kg)");
}

void RobotSpec::validate() const {
  trunk.validate();
  lower_body.validate();
  if (!std::isfinite(head_mass_kg) || head_mass_kg < 0.0) fail("head mass must be finite and >= 0 (got " + num(head_mass_kg) + " kg)");
}

RobotInertia compute_inertia(const RobotSpec& spec) {
  spec.validate();
  RobotInertia r;
  {
    MassAccumulator acc;
    const auto& lb = spec.lower_body;
    acc.rod(lb.foot_mass_kg, -0.5 * lb.foot_length_m, 0.0, 0.5 * lb.foot_length_m, 0.0, true);
    acc.rod(lb.leg_mass_kg, 0.0, 0.0, 0.0, lb.leg_length_m, true);
    r.lower_body = acc.result();
  }
  const size_t n = spec.trunk.link_count();
  for (size_t k = 0; k < n; ++k) {
    MassAccumulator acc;
    const double length = spec.trunk.link_length_m[k];
    acc.rod(spec.trunk.link_mass_kg[k], 0.0, 0.0, length, 0.0, !spec.trunk_links_point_masses);
    if (k + 1 == n && spec.head_mass_kg > 0.0) acc.point(spec.head_mass_kg, length, 0.0);
    r.trunk_links.push_back(acc.result());
  }
  r.total_mass_kg = spec.total_mass_kg();
  return r;
}

double trunk_link_start_m(const TrunkSpec& trunk, size_t k) {
  double s = 0;
  for (size_t i = 0; i < k && i < trunk.link_count(); ++i) s += trunk.link_length_m[i];
  return s;
}

size_t trunk_link_holding(const TrunkSpec& trunk, double distance_from_hip_m) {
  trunk.validate();
  const double total = trunk.total_length_m();
  // A relative tolerance keeps "exactly at a joint" (0.75 on model A) robust to the sum's rounding.
  const double eps = 1e-12 * total;
  if (!std::isfinite(distance_from_hip_m) || distance_from_hip_m <= 0.0 || distance_from_hip_m > total + eps) {
    fail("trunk point " + num(distance_from_hip_m) + " m from the hip is not on the trunk (0, " + num(total) + "] m");
  }
  double end = 0;
  for (size_t k = 0; k < trunk.link_count(); ++k) {
    end += trunk.link_length_m[k];
    if (distance_from_hip_m <= end + eps) return k;
  }
  return trunk.link_count() - 1;
}

}  // namespace trunk::sim
