// trunk-sim: one SIL transition (firmware core + twin over the in-memory CAN bus), from the command line.
//   trunk-sim run --model A --kp 200 --ts 0.15 [--json] [--trace FILE.csv] [--can-log FILE.log] [options]
//   trunk-sim parameters --json    the robot file's physical parameters (robot_parameters.hpp) as JSON
// Every model.md parameter is an option (trunk-sim run --help). Bad parameters: one error line on
// stderr, exit status 2. ./trunk sim wraps this program and adds --plot and --animate.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include "robot_parameters.hpp"
#include "run_result_json.hpp"
#include "sil/candump_log.hpp"
#include "sil/sil_result_json.hpp"
#include "sil/sil_runner.hpp"
#include "twin_cli_options.hpp"

namespace {

using trunk::sim::SilConfig;

const char* kDescription =
    "One transition of model.md in SIL: the firmware core and the Bullet twin exchanging the real CAN\n"
    "frames. Times in seconds, stiffness in N.m/rad.";

[[noreturn]] void fail(const std::string& message) {
  std::fprintf(stderr, "trunk-sim: error: %s\n", message.c_str());
  std::exit(2);
}

struct Options {
  SilConfig sil;
  bool json = false;
  bool check_only = false;
  std::string trace_path;
  std::string can_log_path;
  bool zero_torque_reaction = false;  // --fault-reaction zero-torque: the drive without its damping too
};

// The fault reaction's options (fault_reaction.hpp): the graded reaction with its two policies, or the
// reaction before it (zero torque, the drive without its damping) for comparison.
void add_reaction_options(CLI::App& app, Options& o) {
  const std::string group = "fault reaction (firmware/app/fault_reaction.hpp)";
  using Policy = trunk::fw::FaultReaction::Policy;
  const auto policy = [](const std::string& flag, const std::string& word) {
    if (word == "return") return Policy::ReturnToFourLegs;
    if (word == "finish") return Policy::Finish;
    throw std::invalid_argument(flag + " must be 'return' or 'finish', got '" + word + "'");
  };
  auto& reaction = o.sil.firmware.fault_reaction;
  app.add_option_function<std::string>(
         "--fault-reaction",
         [&o, &reaction](const std::string& word) {
           if (word == "graded") {
             reaction.graded = true;
           } else if (word == "zero-torque") {
             reaction.graded = false;
             o.zero_torque_reaction = true;
           } else {
             throw std::invalid_argument("--fault-reaction must be 'graded' or 'zero-torque', got '" + word + "'");
           }
         },
         "graded: by what the fault leaves (hold, return or finish; the drive's quick stop when the hip\n"
         "loop is lost); zero-torque: the hip dropped on every fault, the drive without its damping")
      ->type_name("graded|zero-torque")
      ->default_str("graded")
      ->group(group);
  app.add_option_function<std::string>(
         "--swing-reaction", [&, policy](const std::string& w) { reaction.swing = policy("--swing-reaction", w); },
         "a hip-intact fault while Running before Ts: return to four legs or finish the transition")
      ->type_name("return|finish")
      ->default_str(reaction.swing == Policy::Finish ? "finish" : "return")
      ->group(group);
  app.add_option_function<std::string>(
         "--after-swing-reaction",
         [&, policy](const std::string& w) { reaction.after_swing = policy("--after-swing-reaction", w); },
         "a hip-intact fault while Running from Ts on: return to four legs or finish the transition")
      ->type_name("return|finish")
      ->default_str(reaction.after_swing == Policy::Finish ? "finish" : "return")
      ->group(group);
  trunk::sim::add_number_option(app, "--drive-quick-stop-damping", "D",
                                [&](double d) {
                                  if (!(d >= 0.0) || !std::isfinite(d)) {
                                    throw std::invalid_argument(
                                        "--drive-quick-stop-damping must be a finite number >= 0 N.m.s/rad");
                                  }
                                  o.sil.drive_quick_stop_damping_Nms_rad = d;
                                },
                                "the hip drive's quick-stop damping, N.m.s/rad (its fallback; 0: zero torque)")
      ->default_str(trunk::sim::cli_number_text(o.sil.drive_quick_stop_damping_Nms_rad))
      ->group(group);
}

// The options of `trunk-sim run`: the twin's (twin_cli_options.hpp), the START's and the firmware's.
void add_run_options(CLI::App& app, Options& o, bool& have_kp) {
  const std::string transition = "transition (sent to the firmware in the host's START command)";
  trunk::sim::add_number_option(app, "--kp", "K_LOW",
                                [&](double v) {
                                  o.sil.k_low_Nm_rad = v;
                                  have_kp = true;
                                },
                                "trunk stiffness during the transition, N.m/rad (required unless --model rigid)\n"
                                "(--ts is sent too: 0.01..60 s on a 1 ms grid)")
      ->group(transition);
  trunk::sim::add_number_option(app, "--k-high", "K_HIGH", [&](double v) { o.sil.k_high_Nm_rad = v; },
                                "stiffness before and after, N.m/rad")
      ->default_str(trunk::sim::cli_number_text(o.sil.k_high_Nm_rad))
      ->group(transition);
  trunk::sim::add_number_option(app, "--hip-torque-limit", "NM",
                                [&](double limit) {
                                  if (!(limit > 0.0)) {
                                    throw std::invalid_argument(
                                        "--hip-torque-limit must be > 0 N.m (leave it out for no limit)");
                                  }
                                  o.sil.firmware.hip_pd.torque_limit_Nm = static_cast<float>(limit);
                                },
                                "hip torque saturation, N.m (default: none)")
      ->group("firmware");
  add_reaction_options(app, o);
  const std::string faults = "faults (KIND:TARGET[:KEY=VALUE,...]@START_S[+DURATION_S], t = 0 at the START)";
  app.add_option_function<std::vector<std::string>>(
         "--fault",
         [&](const std::vector<std::string>& specs) {
           for (const std::string& s : specs) o.sil.faults.push_back(trunk::sim::faults::parse_fault_spec(s));
           if (o.sil.faults.size() > trunk::sim::faults::kMaxFaultsPerRun) {
             throw std::invalid_argument("more than " + std::to_string(trunk::sim::faults::kMaxFaultsPerRun) +
                                         " faults in one run");
           }
         },
         "inject a fault (repeatable), e.g. drop:SYNC:burst=3@0.1, corrupt:HIP_CMD@0.2+0.05,\n"
         "stuck:hip_encoder@0.3, jam:winch@-0.5 (bus: drop delay duplicate reorder corrupt replay dlc\n"
         "babble busoff silent; plant: stuck/offset/noise/nan:hip_encoder saturate/fault:hip_drive\n"
         "stuck/drift/dropout:tension jam:winch snap:string stuck:posture; sim/faults/fault_spec.hpp)")
      ->type_name("SPEC")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->group(faults);
  app.add_option_function<std::string>(
         "--fault-file",
         [&](const std::string& path) {
           for (auto& f : trunk::sim::faults::read_fault_file(path)) o.sil.faults.push_back(f);
         },
         "a JSON scenario {\"faults\": [SPEC, ...]}")
      ->type_name("FILE.json")
      ->group(faults);
  const std::string output = "output";
  app.add_flag("--json", o.json, "print one JSON object with the outcome and metrics")->group(output);
  app.add_flag("--check", o.check_only,
               "check every parameter as a run would (the same checks, the same messages), run nothing:\n"
               "exit 0 if the run would start, 2 with its error line (./trunk hil asks this before it boots)")
      ->group(output);
  app.add_option("--trace", o.trace_path, "write the time series, one row per control cycle")
      ->type_name("FILE.csv")
      ->group(output);
  app.add_option("--can-log", o.can_log_path,
                 "write the frames on the bus, candump -L format (python-can's CanutilsLogReader)")
      ->type_name("FILE.log")
      ->group(output);
}

// The physical parameters' table, for the host tools (trunk_tools/robot_file.py): one JSON document.
void print_parameters() {
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const trunk::sim::RobotParameter& p : trunk::sim::kRobotParameters) {
    list.push_back({{"name", p.name}, {"default", p.default_value}, {"unit", p.unit}, {"min", p.min},
                    {"max", p.max}, {"help", p.help}});
  }
  nlohmann::ordered_json masses = {{"name", "masses"}, {"unit", "kg"}, {"min", trunk::sim::kLinkMassMin_kg},
                                   {"max", trunk::sim::kLinkMassMax_kg},
                                   {"help", "per-link masses from the hip (a list; default: the model's)"}};
  std::cout << nlohmann::ordered_json{{"parameters", list}, {"lists", {masses}}}.dump() << std::endl;
}

Options parse(int argc, char** argv) {
  Options o;
  const std::vector<std::string> args(argv + 1, argv + argc);
  CLI::App app{kDescription, "trunk-sim run"};
  trunk::sim::configure_cli(app);
  bool have_kp = false;
  add_run_options(app, o, have_kp);
  auto& tw = o.sil.twin;
  trunk::sim::TwinCliState twin_args;
  trunk::sim::add_twin_options(app, tw, twin_args);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << app.help();
    std::exit(0);
  }
  if (args[0] == "parameters") {
    print_parameters();
    std::exit(0);
  }
  if (args[0] != "run") fail("unknown command '" + args[0] + "' (try: trunk-sim run --help)");
  try {
    const std::vector<std::string> run_args(args.begin() + 1, args.end());
    if (!trunk::sim::parse_cli(app, trunk::sim::with_robot_file(run_args, twin_args))) std::exit(0);
    trunk::sim::finish_twin_options(tw, twin_args);
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }
  if (o.zero_torque_reaction) o.sil.drive_quick_stop_damping_Nms_rad = 0.0;  // whatever else was given
  if (!twin_args.have_ts) fail("--ts is required (the transition time Ts in s)");
  if (!have_kp) {
    if (tw.robot.trunk.link_count() > 1) fail("--kp is required for a trunk with joints (K_low in N.m/rad)");
    o.sil.k_low_Nm_rad = o.sil.k_high_Nm_rad;  // rigid: no trunk joint, the stiffness is irrelevant
  }
  o.sil.firmware.control_period_us = static_cast<int64_t>(std::llround(tw.control_period_s * 1e6));
  if (o.check_only) {
    try {
      trunk::sim::validate_sil_config(o.sil);
    } catch (const std::invalid_argument& e) {
      fail(e.what());
    }
    std::exit(0);
  }
  return o;
}

void write_trace_header(std::ofstream& f, const trunk::sim::Twin& twin) {
  f << "t_s,phase,hip_angle_rad,hip_target_rad,hip_velocity_rad_s,hip_torque_Nm,hip_torque_cmd_Nm";
  for (size_t j = 1; j <= twin.trunk_joints(); ++j) f << ",joint" << j << "_angle_rad";
  for (size_t j = 1; j <= twin.trunk_joints(); ++j) f << ",joint" << j << "_torque_Nm";
  f << ",stiffness_Nm_rad,kp_setpoint_Nm_rad,tension_N,tension_setpoint_N,tension_command_N";
  f << ",com_x_m,com_y_m,lower_body_pitch_rad,support_active";
  const auto gt = twin.ground_truth();
  for (const auto& c : gt.contacts) f << "," << c.name << "_x_m," << c.name << "_y_m," << c.name << "_fx_N," << c.name << "_fy_N";
  f << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  Options o = parse(argc, argv);
  std::ofstream trace;
  bool header_written = false;
  std::function<void(const trunk::sim::SilCycleView&)> on_cycle;
  if (!o.trace_path.empty()) {
    trace.open(o.trace_path);
    if (!trace) fail("cannot write the trace file '" + o.trace_path + "'");
    trace << std::setprecision(9);
    on_cycle = [&](const trunk::sim::SilCycleView& v) {
      if (!header_written) {
        write_trace_header(trace, v.twin);
        header_written = true;
      }
      const auto gt = v.twin.ground_truth();
      const auto& fw = v.firmware;
      trace << gt.t_s << ',' << trunk::fw::to_string(fw.state) << ',' << gt.joints.hip_angle_rad << ','
            << fw.theta_d_rad << ',' << gt.joints.hip_velocity_rad_s << ',' << v.applied.hip_torque_Nm << ','
            << fw.hip_torque_cmd_Nm;
      for (double a : gt.joints.trunk_joint_angle_rad) trace << ',' << a;
      for (double t : gt.trunk_joint_torque_Nm) trace << ',' << t;
      trace << ',' << gt.stiffness_Nm_rad << ',' << fw.stiffness_setpoint_Nm_per_rad << ',' << gt.tension_N << ','
            << fw.tension_setpoint_N << ',' << gt.tension_command_N << ',' << gt.com_x_m << ',' << gt.com_y_m << ','
            << gt.joints.lower_body_pitch_rad << ',' << (gt.support_active ? 1 : 0);
      for (const auto& c : gt.contacts) trace << ',' << c.x_m << ',' << c.y_m << ',' << c.fx_N << ',' << c.fy_N;
      trace << '\n';
    };
  }
  trunk::sim::SilResult r;
  try {
    std::unique_ptr<trunk::sim::CandumpLog> can_log;
    trunk::sim::SilFrameObserver on_frame;
    if (!o.can_log_path.empty()) {
      can_log = std::make_unique<trunk::sim::CandumpLog>(o.can_log_path);
      on_frame = [&can_log](double t_s, const trunk::fw::CanFrame& f) { can_log->write(t_s, f); };
    }
    r = trunk::sim::run_sil(o.sil, on_cycle, on_frame);
    if (can_log) can_log->commit();
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trunk-sim: run failed: %s\n", e.what());
    return 1;
  }
  if (trace.is_open()) {
    trace.close();
    if (!trace) fail("writing the trace file '" + o.trace_path + "' failed");
  }
  const auto& run = r.run;
  if (o.json) {
    std::cout << trunk::sim::json_text(trunk::sim::sil_run_json(r, o.sil)) << std::endl;
  } else {
    std::cout << "outcome " << trunk::sim::outcome_name(run.outcome)
              << (run.failure_detail.empty() ? "" : " (" + run.failure_detail + ")") << "\n"
              << "peak hip torque " << run.peak_hip_torque_Nm << " N.m at t = " << run.peak_hip_torque_t_s << " s\n"
              << (run.is_static ? "static" : "dynamic") << " transition, t_end " << run.t_end_s << " s, "
              << run.physics_steps << " physics steps, " << r.cycles << " cycles, wall " << r.wall_s << " s\n"
              << "trajectory_sha256 " << run.trajectory_sha256 << "\n";
  }
  return 0;
}
