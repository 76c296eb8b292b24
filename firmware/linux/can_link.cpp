#include "can_link.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>

namespace trunk::fw {
namespace {

std::string bitrate_fix(const std::string& name, uint32_t bitrate_bps) {
  return "sudo ip link set " + name + " down && sudo ip link set " + name + " up type can bitrate " +
         std::to_string(bitrate_bps) + " restart-ms 100";
}

// The name in single quotes for the shell (a quote inside closes, escapes and reopens).
std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

bool parse_ip_link_json(const std::string& text, CanLink& out) {
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_array() || doc.size() != 1 || !doc[0].is_object()) return false;
  const nlohmann::json& d = doc[0];
  try {
    out = CanLink{};
    out.name = d.at("ifname").get<std::string>();
    for (const auto& flag : d.value("flags", nlohmann::json::array())) out.up = out.up || flag == "UP";
    const nlohmann::json info = d.value("linkinfo", nlohmann::json::object());
    out.kind = info.value("info_kind", "");
    const nlohmann::json timing =
        info.value("info_data", nlohmann::json::object()).value("bittiming", nlohmann::json::object());
    out.bitrate_bps = timing.value("bitrate", 0u);
  } catch (const nlohmann::json::exception&) {
    return false;
  }
  return true;
}

std::string can_link_refusal(const CanLink& link, uint32_t bitrate_bps) {
  if (link.is_controller() && link.bitrate_bps != bitrate_bps) {
    const std::string have =
        link.bitrate_bps != 0 ? "runs at " + std::to_string(link.bitrate_bps) + " bit/s" : "has no bit rate set";
    return link.name + " " + have + ", the bus of the DBC runs at " + std::to_string(bitrate_bps) +
           " bit/s: " + bitrate_fix(link.name, bitrate_bps);
  }
  if (!link.up) {
    return link.name + " is down: " +
           (link.is_controller() ? bitrate_fix(link.name, bitrate_bps) : "sudo ip link set " + link.name + " up");
  }
  return "";
}

bool read_can_link(const std::string& name, CanLink& out) {
  const std::string cmd = "ip -details -json link show dev " + shell_quoted(name) + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return false;
  std::string text;
  char buf[4096];
  size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, n);
  return pclose(p) == 0 && parse_ip_link_json(text, out);
}

}  // namespace trunk::fw
