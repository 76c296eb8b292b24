// Python binding of the SIL runner for the sweep tools: module trunk_sil_native.
//
//   default_point() -> dict           the parameters of `trunk-sim run` by default (k_low, ts: None)
//   validate(point: dict) -> None     ValueError with trunk-sim's message if the point would not run
//   run_batch(points: list[dict]) -> list[dict]
//       one transition per point, in order, in native code with the GIL released; each result has the
//       fields of `trunk-sim run --json` under the same names (params included), or {"error": message,
//       "invalid": bool} for a point that could not run
//   replay_batch(points: list[dict], ids: list[int]) -> list[dict]
//       the same runs as run_batch (the same bits), each result also with "frames": the frames the bus carried
//       from t = 0 on whose identifier is in ids (all if empty), as numpy arrays t_s (float64, the CAN log's
//       stamps), id (uint32), dlc (uint8), data (uint8, n x 8): what identification compares with a log
//   parameters() -> dict              the robot parameters' table (`trunk-sim parameters --json`)
//   uses_settle_snapshot() -> bool    whether runs start from a settled snapshot (see settled_start.hpp)
//
// A point dict holds any of SweepPoint's fields (sweep_point.hpp); missing ones take the defaults; an
// unknown key is a ValueError (a misspelt parameter must not silently run the default).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "batch/batch_runner.hpp"
#include "batch/sweep_point.hpp"
#include "sil/sil_result_json.hpp"

namespace py = pybind11;
using trunk::sim::PointResult;
using trunk::sim::SweepPoint;

namespace {

py::object number_or_none(double v) {
  if (!std::isfinite(v)) return py::none();
  return py::float_(v);
}

SweepPoint point_from_dict(const py::dict& d) {
  SweepPoint p = trunk::sim::default_sweep_point();
  for (const auto& item : d) {
    const std::string key = py::cast<std::string>(item.first);
    const py::handle v = item.second;
    auto number = [&]() -> double {
      if (v.is_none()) return std::numeric_limits<double>::quiet_NaN();
      if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v))) {
        throw std::invalid_argument(key + " needs a number, got " + py::cast<std::string>(py::repr(v)));
      }
      return py::cast<double>(v);
    };
    auto text = [&]() -> std::string {
      if (!py::isinstance<py::str>(v)) throw std::invalid_argument(key + " needs a string");
      return py::cast<std::string>(v);
    };
    if (key == "model") p.model = text();
    else if (key == "k_low") p.k_low = number();
    else if (key == "ts") p.ts = number();
    else if (key == "k_high") p.k_high = number();
    else if (key == "kd") p.kd = number();
    else if (key == "tension_tau") p.tension_tau = number();
    else if (key == "hip_torque_limit") p.hip_torque_limit = number();
    else if (key == "support") p.support = text();
    else if (key == "friction") p.friction = text();
    else if (key == "settle") p.settle = number();
    else if (key == "hold") p.hold = number();
    else if (key == "decide_success") p.decide_success = number();
    else if (key == "pitch_limit_deg") p.pitch_limit_deg = number();
    else if (key == "upright_fraction") p.upright_fraction = number();
    else if (key == "dt") p.dt = number();
    else if (key == "dt_support") p.dt_support = number();
    else if (key == "robot") p.robot = text();
    else if (key == "control_period_us") {
      if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) {
        throw std::invalid_argument("control_period_us needs an integer");
      }
      p.control_period_us = py::cast<int64_t>(v);
    } else {
      throw std::invalid_argument("unknown sweep parameter '" + key + "'");
    }
  }
  return p;
}

py::dict point_to_dict(const SweepPoint& p) {
  py::dict d;
  d["model"] = p.model;
  d["k_low"] = number_or_none(p.k_low);
  d["ts"] = number_or_none(p.ts);
  d["k_high"] = p.k_high;
  d["kd"] = p.kd;
  d["tension_tau"] = p.tension_tau;
  d["hip_torque_limit"] = p.hip_torque_limit;
  d["support"] = p.support;
  d["friction"] = p.friction;
  d["settle"] = p.settle;
  d["hold"] = p.hold;
  d["decide_success"] = p.decide_success;
  d["pitch_limit_deg"] = p.pitch_limit_deg;
  d["upright_fraction"] = p.upright_fraction;
  d["dt"] = p.dt;
  d["dt_support"] = p.dt_support;
  d["control_period_us"] = p.control_period_us;
  d["robot"] = p.robot;
  return d;
}

// A JSON value as Python objects (non-finite numbers as None, as the JSON writes them: null).
py::object to_python(const nlohmann::ordered_json& j) {
  switch (j.type()) {
    case nlohmann::ordered_json::value_t::object: {
      py::dict d;
      for (const auto& kv : j.items()) d[py::str(kv.key())] = to_python(kv.value());
      return std::move(d);
    }
    case nlohmann::ordered_json::value_t::array: {
      py::list l;
      for (const auto& v : j) l.append(to_python(v));
      return std::move(l);
    }
    case nlohmann::ordered_json::value_t::string: return py::str(j.get<std::string>());
    case nlohmann::ordered_json::value_t::boolean: return py::bool_(j.get<bool>());
    case nlohmann::ordered_json::value_t::number_integer: return py::int_(j.get<int64_t>());
    case nlohmann::ordered_json::value_t::number_unsigned: return py::int_(j.get<uint64_t>());
    case nlohmann::ordered_json::value_t::number_float: return number_or_none(j.get<double>());
    default: return py::none();
  }
}

// The object `trunk-sim run --json` prints (one writer: sil_result_json.hpp), or the point's error.
py::object result_to_python(const PointResult& r) {
  if (!r.error.empty()) {
    py::dict d;
    d["error"] = r.error;
    d["invalid"] = r.invalid;
    return std::move(d);
  }
  return to_python(trunk::sim::sil_run_json(r.sil, r.config));
}

std::vector<SweepPoint> points_from_list(const py::list& dicts, const char* function) {
  std::vector<SweepPoint> points;
  points.reserve(dicts.size());
  for (const auto& d : dicts) {
    if (!py::isinstance<py::dict>(d)) throw std::invalid_argument(std::string(function) + " needs a list of dicts");
    points.push_back(point_from_dict(py::reinterpret_borrow<py::dict>(d)));
  }
  return points;
}

template <typename T>
py::array_t<T> to_array(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  if (!v.empty()) std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::object replay_to_python(const trunk::sim::ReplayResult& r) {
  py::object out = result_to_python(r.point);
  py::dict frames;
  const auto n = static_cast<py::ssize_t>(r.t_s.size());
  frames["t_s"] = to_array(r.t_s, {n});
  frames["id"] = to_array(r.id, {n});
  frames["dlc"] = to_array(r.dlc, {n});
  frames["data"] = to_array(r.data, {n, 8});
  out["frames"] = frames;
  return out;
}

}  // namespace

PYBIND11_MODULE(trunk_sil_native, m) {
  m.doc() = "SIL runs of the trunk-transition firmware against the Bullet twin, in batches (sweeps)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::invalid_argument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.def("default_point", []() { return point_to_dict(trunk::sim::default_sweep_point()); });
  m.def("validate", [](const py::dict& d) { trunk::sim::validate_sweep_point(point_from_dict(d)); }, py::arg("point"));
  m.def(
      "run_batch",
      [](const py::list& dicts) {
        std::vector<SweepPoint> points;
        points.reserve(dicts.size());
        for (const auto& d : dicts) {
          if (!py::isinstance<py::dict>(d)) throw std::invalid_argument("run_batch needs a list of dicts");
          points.push_back(point_from_dict(py::reinterpret_borrow<py::dict>(d)));
        }
        std::vector<PointResult> results;
        {
          py::gil_scoped_release release;
          results = trunk::sim::run_batch(points);
        }
        py::list out;
        for (const auto& r : results) out.append(result_to_python(r));
        return out;
      },
      py::arg("points"));
  m.def(
      "replay_batch",
      [](const py::list& dicts, const std::vector<uint32_t>& ids) {
        const std::vector<SweepPoint> points = points_from_list(dicts, "replay_batch");
        std::vector<trunk::sim::ReplayResult> results;
        {
          py::gil_scoped_release release;
          results = trunk::sim::replay_batch(points, ids);
        }
        py::list out;
        for (const auto& r : results) out.append(replay_to_python(r));
        return out;
      },
      py::arg("points"), py::arg("ids") = std::vector<uint32_t>{});
  m.def("uses_settle_snapshot", []() { return trunk::sim::SettledStart::uses_snapshot(); });
}
