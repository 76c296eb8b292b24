// trunk-pil: one transition with the firmware image on the emulated Cortex-M4F (QEMU) against the twin,
// cycle by cycle over SLCAN (pil_runner.hpp). ./trunk pil wraps it.
//   trunk-pil --image trunk_fw_image.elf --model A --kp 200 --ts 0.15 [--json] [twin options]
// Prints the run as `trunk-sim run` does (its JSON object, same keys, trajectory_sha256 included) with a
// "pil" object: the target's steps, instructions per control step (min/median/max: SysTick counts
// under -icount shift=0), the stack's high-water mark, the SLCAN line's counters. Bad options: one line,
// exit 2; a target that fails to start, answer or report: exit 1.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "pil/pil_runner.hpp"
#include "run_result_json.hpp"
#include "sil/sil_result_json.hpp"
#include "twin_cli_options.hpp"

namespace {

[[noreturn]] void usage_error(const std::string& message) {
  std::fprintf(stderr, "trunk-pil: error: %s\n", message.c_str());
  std::exit(2);
}

void on_signal(int) { trunk::sim::pil_request_stop(); }

// The cost estimate for the physical part: an STM32F405-class Cortex-M4F at 168 MHz, assuming 1.5
// cycles per instruction on average (single-cycle ALU and FPU operations, 2-cycle loads and stores,
// taken branches refilling the pipeline, flash wait states mostly hidden by the prefetch/ART cache).
constexpr double kBoardClock_Hz = 168.0e6;
constexpr double kAssumedCyclesPerInstruction = 1.5;
constexpr double kControlPeriod_s = 1.0e-3;

nlohmann::ordered_json pil_json(const trunk::sim::PilResult& r) {
  const auto& t = r.target;
  const uint64_t k = t.instructions_per_systick;
  nlohmann::ordered_json j;
  j["target"] = "qemu-system-arm -M mps2-an386 (Cortex-M4F), -icount shift=0";
  j["target_steps"] = t.steps;
  j["instructions_per_step"] = {{"min", t.step_systick_min * k},
                                {"median", t.step_systick_median * k},
                                {"max", t.step_systick_max * k},
                                {"resolution", k}};
  const double median_s = static_cast<double>(t.step_systick_median * k) * kAssumedCyclesPerInstruction / kBoardClock_Hz;
  const double max_s = static_cast<double>(t.step_systick_max * k) * kAssumedCyclesPerInstruction / kBoardClock_Hz;
  j["at_168_MHz"] = {{"cycles_per_instruction_assumed", kAssumedCyclesPerInstruction},
                     {"median_step_us", median_s * 1e6},
                     {"max_step_us", max_s * 1e6},
                     {"max_fraction_of_1kHz_cycle", max_s / kControlPeriod_s}};
  j["stack_high_water_bytes"] = t.stack_high_water_bytes;
  j["stack_bytes"] = t.stack_bytes;
  j["slcan"] = {{"frames_to_target", t.frames_in},
                {"frames_from_target", t.frames_out},
                {"lines_refused_by_target", t.lines_refused},
                {"target_rx_overflows", t.rx_overflows},
                {"refusals_at_host", r.host_refusals}};
  j["qemu_command"] = r.qemu_command;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  trunk::sim::PilConfig config;
  bool json = false, have_kp = false;
  CLI::App app{"One transition with the firmware on the emulated Cortex-M4F (QEMU mps2-an386) against the twin,\n"
               "cycle by cycle over the board's UART speaking SLCAN. Same twin options as trunk-sim run.",
               "trunk-pil"};
  trunk::sim::configure_cli(app);
  app.add_option("--image", config.image, "the firmware image (build/firmware/arm/trunk_fw_image.elf)")
      ->type_name("ELF")->group("target");
  app.add_option("--qemu", config.qemu, "the QEMU Arm system emulator")->capture_default_str()->group("target");
  trunk::sim::add_number_option(app, "--wait", "S", [&](double v) {
    if (!(v > 0.0)) throw std::invalid_argument("--wait must be > 0 s");
    config.wait_s = v;
  }, "longest wait for a cycle's commands, s (default 20)")->group("target");
  trunk::sim::add_number_option(app, "--kp", "K_LOW", [&](double v) {
    config.sil.k_low_Nm_rad = v;
    have_kp = true;
  }, "trunk stiffness during the transition, N.m/rad (required unless --model rigid)")->group("transition");
  trunk::sim::add_number_option(app, "--k-high", "K_HIGH", [&](double v) { config.sil.k_high_Nm_rad = v; },
                                "stiffness before and after, N.m/rad")
      ->default_str(trunk::sim::cli_number_text(config.sil.k_high_Nm_rad))->group("transition");
  app.add_flag("--json", json, "print one JSON object")->group("output");
  trunk::sim::TwinCliState twin_args;
  trunk::sim::add_twin_options(app, config.sil.twin, twin_args);
  try {
    if (!trunk::sim::parse_cli(app, std::vector<std::string>(argv + 1, argv + argc))) return 0;
    trunk::sim::finish_twin_options(config.sil.twin, twin_args);
  } catch (const std::invalid_argument& e) {
    usage_error(e.what());
  }
  if (config.image.empty()) usage_error("--image is required (the ARM build's trunk_fw_image.elf)");
  if (!twin_args.have_ts) usage_error("--ts is required (the transition time Ts in s)");
  if (!have_kp) {
    if (config.sil.twin.robot.trunk.link_count() > 1) usage_error("--kp is required for a trunk with joints");
    config.sil.k_low_Nm_rad = config.sil.k_high_Nm_rad;
  }
  config.sil.firmware.control_period_us = static_cast<int64_t>(std::llround(config.sil.twin.control_period_s * 1e6));
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGHUP, on_signal);
  trunk::sim::PilResult r;
  try {
    r = trunk::sim::run_pil(config);
  } catch (const std::invalid_argument& e) {
    usage_error(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trunk-pil: %s\n", e.what());
    return 1;
  }
  nlohmann::ordered_json j = trunk::sim::sil_run_json(r.sil, config.sil);
  j["pil"] = pil_json(r);
  if (json) {
    std::cout << trunk::sim::json_text(j) << std::endl;
  } else {
    const auto& p = j["pil"];
    std::cout << "outcome " << j["outcome"].get<std::string>() << ", " << r.sil.cycles << " cycles, firmware "
              << r.sil.firmware_state << "\n"
              << "instructions per control step on the M4F: min " << p["instructions_per_step"]["min"] << ", median "
              << p["instructions_per_step"]["median"] << ", max " << p["instructions_per_step"]["max"] << " (to "
              << r.target.instructions_per_systick << ")\n"
              << "stack high-water mark " << r.target.stack_high_water_bytes << " of " << r.target.stack_bytes
              << " bytes\n"
              << "trajectory_sha256 " << r.sil.run.trajectory_sha256 << "\n";
  }
  return 0;
}
