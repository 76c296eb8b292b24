#include "faults/fault_spec.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "trunk_can_meta.hpp"

namespace trunk::sim::faults {
namespace {

namespace meta = can::meta;

struct KindName {
  const char* kind;
  const char* target;  // nullptr: a bus target
  FaultKind value;
};
// Plant faults are named by kind and part; bus faults by kind alone.
constexpr KindName kKinds[] = {
    {"drop", nullptr, FaultKind::Drop},
    {"delay", nullptr, FaultKind::Delay},
    {"duplicate", nullptr, FaultKind::Duplicate},
    {"reorder", nullptr, FaultKind::Reorder},
    {"corrupt", nullptr, FaultKind::Corrupt},
    {"replay", nullptr, FaultKind::Replay},
    {"dlc", nullptr, FaultKind::WrongDlc},
    {"babble", nullptr, FaultKind::Babble},
    {"busoff", nullptr, FaultKind::BusOff},
    {"silent", nullptr, FaultKind::Silent},
    {"stuck", "hip_encoder", FaultKind::EncoderStuck},
    {"offset", "hip_encoder", FaultKind::EncoderOffset},
    {"noise", "hip_encoder", FaultKind::EncoderNoise},
    {"nan", "hip_encoder", FaultKind::EncoderNan},
    {"saturate", "hip_drive", FaultKind::DriveSaturation},
    {"fault", "hip_drive", FaultKind::DriveFault},
    {"stuck", "tension", FaultKind::TensionStuck},
    {"drift", "tension", FaultKind::TensionDrift},
    {"dropout", "tension", FaultKind::TensionDropout},
    {"jam", "winch", FaultKind::WinchJam},
    {"snap", "string", FaultKind::StringSnap},
    {"stuck", "posture", FaultKind::PostureStuck},
    {"attack", "no-auth", FaultKind::AttackNoAuth},
    {"attack", "no-arm", FaultKind::AttackNoArm},
    {"attack", "replay-same-boot", FaultKind::AttackReplaySameBoot},
    {"attack", "replay-other-boot", FaultKind::AttackReplayOtherBoot},
    {"attack", "forged-mac", FaultKind::AttackForgedMac},
    {"attack", "wrong-key", FaultKind::AttackWrongKey},
};

[[noreturn]] void bad(const std::string& text, const std::string& why) {
  throw std::invalid_argument("fault '" + text + "': " + why +
                              " (form: KIND:TARGET[:KEY=VALUE,...]@START_S[+DURATION_S])");
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(out);
}

bool parse_uint(const std::string& s, uint64_t& out) {
  if (s.empty() || s[0] == '-' || s[0] == '+') return false;
  char* end = nullptr;
  out = std::strtoull(s.c_str(), &end, 0);
  return end == s.c_str() + s.size();
}

Node parse_node(const std::string& s) {
  if (s == "FW") return Node::Fw;
  if (s == "HIP") return Node::Hip;
  if (s == "WINCH") return Node::Winch;
  if (s == "POSTURE") return Node::Posture;
  if (s == "HOST") return Node::Host;
  return Node::None;
}

// A frame name of the DBC, an id, or all (-1). Returns false if none of these.
bool parse_frame(const std::string& s, int32_t& id) {
  if (s == "all") {
    id = -1;
    return true;
  }
  for (const can::MessageMeta& m : meta::kAll) {
    if (s == m.name) {
      id = static_cast<int32_t>(m.frame_id);
      return true;
    }
  }
  uint64_t v = 0;
  if (parse_uint(s, v) && v <= 0x7FF) {
    id = static_cast<int32_t>(v);
    return true;
  }
  return false;
}

}  // namespace

const char* kind_name(FaultKind kind) {
  for (const KindName& k : kKinds) {
    if (k.value == kind) return k.kind;
  }
  return "?";
}

const char* node_name(Node node) {
  switch (node) {
    case Node::Fw: return "FW";
    case Node::Hip: return "HIP";
    case Node::Winch: return "WINCH";
    case Node::Posture: return "POSTURE";
    case Node::Host: return "HOST";
    case Node::None: break;
  }
  return "none";
}

bool node_sends(Node node, uint32_t id) {
  switch (node) {
    case Node::Fw:
      return id == meta::kEmcyFw.frame_id || id == meta::kFwStatus.frame_id || id == meta::kHipCmd.frame_id ||
             id == meta::kWinchCmd.frame_id || id == meta::kFwAuth.frame_id || id == meta::kHbFw.frame_id;
    case Node::Hip:
      return id == meta::kSync.frame_id || id == meta::kEmcyHip.frame_id || id == meta::kHipFb.frame_id ||
             id == meta::kHbHip.frame_id;
    case Node::Winch:
      return id == meta::kEmcyWinch.frame_id || id == meta::kWinchFb.frame_id || id == meta::kHbWinch.frame_id;
    case Node::Posture:
      return id == meta::kEmcyPosture.frame_id || id == meta::kPosture1.frame_id || id == meta::kPosture2.frame_id ||
             id == meta::kHbPosture.frame_id;
    case Node::Host:
      return id == meta::kHostCmd.frame_id || id == meta::kHostAuth.frame_id;
    case Node::None: break;
  }
  return false;
}

FaultSpec parse_fault_spec(const std::string& raw) {
  std::string text;
  for (char c : raw) {
    if (!std::isspace(static_cast<unsigned char>(c))) text += c;
  }
  if (text.empty()) bad(raw, "empty");
  FaultSpec f;
  f.text = text;
  const size_t at = text.rfind('@');
  if (at == std::string::npos) bad(text, "no '@START' (the onset in s of transition time)");
  const std::string head = text.substr(0, at);
  const std::string when = text.substr(at + 1);
  // START[+DURATION]: a '+' after the first character separates them (START may be negative).
  const size_t plus = when.find('+', 1);
  const std::string start = plus == std::string::npos ? when : when.substr(0, plus);
  if (!parse_double(start, f.start_s)) bad(text, "START '" + start + "' is not a number of seconds");
  if (plus != std::string::npos) {
    const std::string dur = when.substr(plus + 1);
    if (!parse_double(dur, f.duration_s) || !(f.duration_s > 0.0)) {
      bad(text, "DURATION '" + dur + "' is not a positive number of seconds");
    }
  }
  const std::vector<std::string> parts = split(head, ':');
  if (parts.size() < 2 || parts.size() > 3 || parts[0].empty() || parts[1].empty()) bad(text, "expected KIND:TARGET");
  const std::string& kind = parts[0];
  f.target = parts[1];
  bool found = false;
  bool kind_known = false;
  for (const KindName& k : kKinds) {
    if (kind != k.kind) continue;
    kind_known = true;
    if (k.target == nullptr || f.target == k.target) {
      f.kind = k.value;
      found = true;
      break;
    }
  }
  if (!kind_known) {
    bad(text, "unknown kind '" + kind +
                  "' (bus: drop delay duplicate reorder corrupt replay dlc babble busoff silent; plant: stuck offset "
                  "noise nan saturate fault drift dropout jam snap; attack)");
  }
  if (!found) bad(text, "'" + kind + "' has no target '" + f.target + "'");
  if (f.kind == FaultKind::BusOff || f.kind == FaultKind::Silent) {
    f.node = parse_node(f.target);
    if (f.node == Node::None) bad(text, "node '" + f.target + "' is not one of FW HIP WINCH POSTURE HOST");
  } else if (f.is_bus()) {
    if (!parse_frame(f.target, f.frame_id)) bad(text, "target '" + f.target + "' is not a DBC frame, an id or all");
    if (f.kind == FaultKind::Babble && f.frame_id < 0) bad(text, "babble needs the babbler's frame id");
  }

  // Parameters: each kind takes its own keys.
  bool have_p = false;
  if (parts.size() == 3) {
    std::vector<std::string> seen;
    for (const std::string& kv : split(parts[2], ',')) {
      const size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) bad(text, "parameter '" + kv + "' is not KEY=VALUE");
      const std::string key = kv.substr(0, eq);
      for (const std::string& k : seen) {
        if (k == key) bad(text, "parameter '" + key + "' is given twice");
      }
      seen.push_back(key);
      const std::string val = kv.substr(eq + 1);
      double d = 0.0;
      uint64_t u = 0;
      auto need = [&](bool ok, const std::string& what) {
        if (!ok) bad(text, key + "=" + val + ": " + what);
      };
      const FaultKind k = f.kind;
      if (key == "seed" && (k == FaultKind::Drop || k == FaultKind::Duplicate || k == FaultKind::Corrupt ||
                            k == FaultKind::EncoderNoise)) {
        need(parse_uint(val, u), "an unsigned integer");
        f.seed = u;
      } else if (key == "p" && (k == FaultKind::Drop || k == FaultKind::Duplicate || k == FaultKind::Corrupt)) {
        need(parse_double(val, d) && d > 0.0 && d <= 1.0, "a probability in (0, 1]");
        f.probability = d;
        have_p = true;
      } else if (key == "burst" && k == FaultKind::Drop) {
        need(parse_uint(val, u) && u >= 1 && u <= 1000000, "a frame count >= 1");
        f.burst = static_cast<uint32_t>(u);
      } else if (key == "ms" && k == FaultKind::Delay) {
        need(parse_double(val, d) && d > 0.0 && d <= 10000.0, "a delay in ms, 0 < ms <= 10000");
        f.delay_ms = d;
      } else if (key == "bits" && k == FaultKind::Corrupt) {
        need(parse_uint(val, u) && u >= 1 && u <= 64, "a number of bits 1..64");
        f.bits = static_cast<uint32_t>(u);
      } else if (key == "age_ms" && k == FaultKind::Replay) {
        need(parse_double(val, d) && d >= 1.0 && d <= 10000.0, "an age in ms, 1..10000");
        f.age_ms = d;
      } else if (key == "dlc" && k == FaultKind::WrongDlc) {
        need(parse_uint(val, u) && u <= 8, "a DLC 0..8");
        f.dlc = static_cast<int32_t>(u);
      } else if (key == "load" && k == FaultKind::Babble) {
        need(parse_double(val, d) && d > 0.0 && d < 1.0, "a bus load fraction, 0 < load < 1");
        f.load = d;
      } else if ((key == "rad" && (k == FaultKind::EncoderOffset || k == FaultKind::EncoderNoise)) ||
                 (key == "Nm" && k == FaultKind::DriveSaturation) ||
                 (key == "N_per_s" && k == FaultKind::TensionDrift)) {
        need(parse_double(val, d), "a finite number");
        if (k == FaultKind::EncoderNoise || k == FaultKind::DriveSaturation) need(d > 0.0, "must be > 0");
        f.value = d;
      } else {
        bad(text, "'" + kind + "' takes no parameter '" + key + "'");
      }
    }
  }
  if (have_p && f.burst > 0) bad(text, "drop takes p or burst, not both");
  if (f.is_attack() && std::isfinite(f.duration_s)) bad(text, "an attack is one burst of frames: no +DURATION");
  if (f.kind == FaultKind::AttackReplaySameBoot && !(f.start_s > 0.0)) {
    bad(text, "a replay of this boot needs START > 0 (after the operator's Arm and Start)");
  }
  const bool needs_value = f.kind == FaultKind::EncoderOffset || f.kind == FaultKind::EncoderNoise ||
                           f.kind == FaultKind::DriveSaturation || f.kind == FaultKind::TensionDrift;
  if (f.kind == FaultKind::Delay && f.delay_ms <= 0.0) bad(text, "delay needs ms=M");
  if (needs_value && f.value == 0.0) {
    const char* key = f.kind == FaultKind::DriveSaturation ? "Nm" : f.kind == FaultKind::TensionDrift ? "N_per_s" : "rad";
    bad(text, std::string("'") + kind + "' needs " + key + "=VALUE (non-zero)");
  }
  return f;
}

std::vector<FaultSpec> read_fault_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot read the fault scenario '" + path + "'");
  std::stringstream buf;
  buf << in.rdbuf();
  const nlohmann::json doc = nlohmann::json::parse(buf.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("faults") || !doc["faults"].is_array()) {
    throw std::invalid_argument("fault scenario '" + path + "': expected JSON {\"faults\": [\"KIND:TARGET@START\", ...]}");
  }
  std::vector<FaultSpec> out;
  if (doc["faults"].size() > kMaxFaultsPerRun) {
    throw std::invalid_argument("fault scenario '" + path + "': " + std::to_string(doc["faults"].size()) +
                                " faults (at most " + std::to_string(kMaxFaultsPerRun) + " in one run)");
  }
  for (const auto& e : doc["faults"]) {
    if (!e.is_string()) throw std::invalid_argument("fault scenario '" + path + "': every entry must be a spec string");
    out.push_back(parse_fault_spec(e.get<std::string>()));
  }
  return out;
}

void note_applied(InjectionRecord& r, double t_s, uint64_t count) {
  if (std::isnan(r.first_applied_t_s)) r.first_applied_t_s = t_s;
  r.last_applied_t_s = t_s;
  r.frames_affected += count;
}

nlohmann::ordered_json injections_json(const std::vector<InjectionRecord>& records) {
  nlohmann::ordered_json arr = nlohmann::ordered_json::array();
  auto num_or_null = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(); };
  for (const InjectionRecord& r : records) {
    nlohmann::ordered_json j;
    j["spec"] = r.spec;
    j["kind"] = r.kind;
    j["target"] = r.target;
    j["start_s"] = r.start_s;
    j["duration_s"] = num_or_null(r.duration_s);  // null: to the end of the run
    j["first_applied_t_s"] = num_or_null(r.first_applied_t_s);
    j["last_applied_t_s"] = num_or_null(r.last_applied_t_s);
    j["count"] = r.frames_affected;
    arr.push_back(j);
  }
  return arr;
}

}  // namespace trunk::sim::faults
