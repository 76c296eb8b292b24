// The physics-step study of model.md's integration choice: for a set of runs (test-side controller),
// compares each step size with its half: how many outcomes change and by how much the peak hip torque
// moves. Varies dt_s (after the support is removed) with dt_support_s fixed, then dt_support_s with
// dt_s fixed.
//   trunk_sim_dt_study [--quick] [--regularised] [--kd Kd] [--only-dt | --only-support]
//                      [--integration explicit|implicit-damping|implicit] [--support-dts 1,0.5,0.25,0.125 (ms)]
//                      [--versus-explicit 0.03125 (ms)] [--models A,B,C,rigid] [--against implicit-light]
//                      [--trunk-damping explicit|implicit] [--against-steps 0.5 (ms) --against-trunk-damping M]
// --against M only compares, at the default steps, the runs with --integration's mode and with M (how many
// outcomes change and by how much the peak hip torque moves when the integration of the contacts changes).
// --against-steps / --against-trunk-damping likewise compare the default steps and damping with others (the
// previous default: --against-steps 0.5 --against-trunk-damping explicit).
// --versus-explicit also compares every dt_support_s level with the explicit contact integration at that
// (fine) dt_support_s: the limit both integrations approach. Options as `--opt value` or `--opt=value`.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "reference_controller.hpp"
#include "twin.hpp"
#include "twin_cli_options.hpp"

using namespace trunk::sim;

namespace {

struct Case {
  std::string model;
  double k_low, ts;
};

struct Result {
  RunOutcome outcome;
  double peak;
};

FrictionLaw g_law = FrictionLaw::TwoBranch;
ContactIntegration g_integration = TwinConfig{}.contact_integration;
std::vector<double> g_support_dts_ms = {1.0, 0.5, 0.25, 0.125};
double g_kd = kTrunkDamping_Nms_rad;
bool g_only_dt = false, g_only_support = false;
double g_versus_explicit_s = 0.0;
std::string g_models = "A,B,C,rigid";
bool g_against_set = false;
ContactIntegration g_against = ContactIntegration::ImplicitLight;
bool g_implicit_damping = TwinConfig{}.implicit_trunk_damping;
double g_against_steps_s = 0.0;  // 0: the default steps
int g_against_damping = -1;      // -1: as --trunk-damping, else 0 explicit / 1 implicit

bool model_selected(const std::string& m) { return ("," + g_models + ",").find("," + m + ",") != std::string::npos; }

std::vector<Result> run_all(const std::vector<Case>& cases, double dt_support, double dt,
                            ContactIntegration integration = g_integration, bool implicit_damping = g_implicit_damping) {
  std::vector<Result> out;
  for (const Case& c : cases) {
    TwinConfig cfg;
    cfg.robot.trunk = TrunkSpec::preset(c.model);
    cfg.ts_s = c.ts;
    cfg.dt_support_s = dt_support;
    cfg.dt_s = dt;
    cfg.contact.friction_law = g_law;
    cfg.contact_integration = integration;
    cfg.trunk_damping_Nms_rad = g_kd;
    cfg.implicit_trunk_damping = implicit_damping;
    testing::ReferenceControllerConfig ctl;
    ctl.k_low_Nm_rad = c.k_low;
    const RunResult r = testing::run_reference_transition(cfg, ctl);
    out.push_back({r.outcome, r.peak_hip_torque_Nm});
  }
  return out;
}

void compare(const char* what, double a, double b, const std::vector<Case>& cases, const std::vector<Result>& ra,
             const std::vector<Result>& rb) {
  int changed = 0, over = 0;
  double worst = 0.0, sum = 0.0;
  size_t worst_i = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    if (ra[i].outcome != rb[i].outcome) ++changed;
    const double rel = std::fabs(ra[i].peak / rb[i].peak - 1.0);
    sum += rel;
    over += rel >= 0.01;
    if (rel > worst) {
      worst = rel;
      worst_i = i;
    }
  }
  std::printf("%s %.4g ms vs %.4g ms: %d of %zu outcomes change; peak hip torque |change| max %.2f %% (%s K=%g Ts=%g), "
              "mean %.2f %%, >= 1 %% in %d runs\n",
              what, a * 1e3, b * 1e3, changed, cases.size(), 100.0 * worst, cases[worst_i].model.c_str(),
              cases[worst_i].k_low, cases[worst_i].ts, 100.0 * sum / static_cast<double>(cases.size()), over);
  for (size_t i = 0; i < cases.size(); ++i) {
    if (ra[i].outcome != rb[i].outcome) {
      std::printf("    changed: %s K=%g Ts=%g: %s -> %s\n", cases[i].model.c_str(), cases[i].k_low, cases[i].ts,
                  outcome_name(ra[i].outcome), outcome_name(rb[i].outcome));
    }
  }
}

// The study's options; returns false after --help.
bool parse_options(int argc, char** argv, bool& quick) {
  CLI::App app{"The physics-step study: each step size against its half (outcomes, peak hip torque).",
               "trunk_sim_dt_study"};
  configure_cli(app);
  app.add_flag("--quick", quick, "2 K_low x 2 Ts per model instead of 5 x 9");
  app.add_flag_callback("--regularised", [] { g_law = FrictionLaw::Regularised; }, "regularised friction law");
  add_number_option(app, "--kd", "KD", [](double v) { g_kd = v; }, "trunk joint damping, N.m.s/rad")
      ->default_str(cli_number_text(g_kd));
  app.add_flag("--only-dt", g_only_dt, "vary dt_s only");
  app.add_flag("--only-support", g_only_support, "vary dt_support_s only");
  app.add_option_function<std::string>(
         "--integration", [](const std::string& s) { g_integration = parse_contact_integration(s); },
         "contact integration: explicit, implicit-damping or implicit")
      ->type_name("M")
      ->default_str(contact_integration_name(g_integration));
  std::string default_support_dts;
  for (double ms : g_support_dts_ms) {
    default_support_dts += (default_support_dts.empty() ? "" : ",") + cli_number_text(ms);
  }
  app.add_option_function<std::string>(
         "--support-dts", [](const std::string& s) { g_support_dts_ms = parse_cli_list("--support-dts", s); },
         "the dt_support_s levels, ms")
      ->type_name("MS,MS,...")
      ->default_str(default_support_dts);
  add_number_option(app, "--versus-explicit", "MS", [](double ms) { g_versus_explicit_s = ms * 1e-3; },
                    "also compare every dt_support_s level with the explicit integration at this step, ms\n"
                    "(default: off)");
  app.add_option_function<std::string>(
         "--against",
         [](const std::string& s) {
           g_against = parse_contact_integration(s);
           g_against_set = true;
         },
         "only compare --integration's mode with this one at the default steps")
      ->type_name("M");
  app.add_option("--models", g_models, "trunk models, comma-separated")->type_name("A,B,...")->capture_default_str();
  app.add_option_function<std::string>(
         "--trunk-damping",
         [](const std::string& s) { g_implicit_damping = parse_trunk_damping("--trunk-damping", s); },
         "the trunk joints' damping: explicit or implicit")
      ->type_name("M")
      ->default_str(trunk_damping_name(g_implicit_damping));
  add_number_option(app, "--against-steps", "MS", [](double ms) { g_against_steps_s = ms * 1e-3; },
                    "only compare the default steps with both steps at this size, ms");
  app.add_option_function<std::string>(
         "--against-trunk-damping",
         [](const std::string& s) { g_against_damping = parse_trunk_damping("--against-trunk-damping", s) ? 1 : 0; },
         "... and/or with the trunk joints' damping stepped this way")
      ->type_name("M");
  return parse_cli(app, std::vector<std::string>(argv + 1, argv + argc));
}

}  // namespace

int study(int argc, char** argv) {
  bool quick = false;
  if (!parse_options(argc, argv, quick)) return 0;
  std::vector<Case> cases;
  const std::vector<double> ks = quick ? std::vector<double>{200, 1000} : std::vector<double>{200, 600, 1000, 1500, 2000};
  const std::vector<double> tss =
      quick ? std::vector<double>{0.15, 1.0} : std::vector<double>{0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0};
  for (const char* m : {"A", "B", "C"}) {
    if (!model_selected(m)) continue;
    for (double k : ks) {
      for (double ts : tss) cases.push_back({m, k, ts});
    }
  }
  if (model_selected("rigid")) {
    for (double ts : tss) cases.push_back({"rigid", 1000.0, ts});
  }
  if (cases.empty()) {
    std::fprintf(stderr, "no runs: --models takes A, B, C and rigid\n");
    return 2;
  }

  int success = 0;
  std::printf("%zu runs (models %s; A, B, C x K_low x Ts, rigid x Ts; Kd %g, %s friction, %s contact integration)\n",
              cases.size(), g_models.c_str(), g_kd, g_law == FrictionLaw::TwoBranch ? "two-branch" : "regularised",
              contact_integration_name(g_integration));
  if (g_against_steps_s > 0.0 || g_against_damping >= 0) {
    const TwinConfig d;
    const double other_support = g_against_steps_s > 0.0 ? g_against_steps_s : d.dt_support_s;
    const double other_dt = g_against_steps_s > 0.0 ? g_against_steps_s : d.dt_s;
    const bool other_damping = g_against_damping >= 0 ? g_against_damping == 1 : g_implicit_damping;
    const std::vector<Result> mine = run_all(cases, d.dt_support_s, d.dt_s);
    const std::vector<Result> other = run_all(cases, other_support, other_dt, g_integration, other_damping);
    for (const Result& r : mine) success += r.outcome == RunOutcome::Success;
    std::printf("%d succeed at the default steps, trunk damping %s\n", success, trunk_damping_name(g_implicit_damping));
    const std::string what = std::string("default steps and damping against trunk damping ") +
                             trunk_damping_name(other_damping) + ", both steps";
    compare(what.c_str(), d.dt_s, other_dt, cases, mine, other);
    return 0;
  }
  if (g_against_set) {
    const TwinConfig d;
    const std::vector<Result> mine = run_all(cases, d.dt_support_s, d.dt_s);
    const std::vector<Result> other = run_all(cases, d.dt_support_s, d.dt_s, g_against);
    for (const Result& r : mine) success += r.outcome == RunOutcome::Success;
    std::printf("%d succeed with %s contacts\n", success, contact_integration_name(g_integration));
    const std::string what = std::string(contact_integration_name(g_integration)) + " against " +
                             contact_integration_name(g_against) + ", dt_support_s";
    compare(what.c_str(), d.dt_support_s, d.dt_support_s, cases, mine, other);
    return 0;
  }
  if (!g_only_support) {
  const double dt_support = TwinConfig{}.dt_support_s;
  const std::vector<double> dts = {1e-3, 0.5e-3, 0.25e-3, 0.125e-3};
  std::vector<std::vector<Result>> by_dt;
  for (double dt : dts) by_dt.push_back(run_all(cases, dt_support, dt));
  for (const Result& r : by_dt.back()) success += r.outcome == RunOutcome::Success;
  std::printf("%d succeed at the finest step\n", success);
  for (size_t i = 0; i + 1 < dts.size(); ++i) compare("dt_s", dts[i], dts[i + 1], cases, by_dt[i], by_dt[i + 1]);

  }
  if (g_only_dt) return 0;
  const double dt_s = TwinConfig{}.dt_s;
  std::vector<double> dss;
  for (double ms : g_support_dts_ms) dss.push_back(ms * 1e-3);
  std::vector<std::vector<Result>> by_ds;
  for (double ds : dss) by_ds.push_back(run_all(cases, ds, dt_s));
  for (size_t i = 0; i + 1 < dss.size(); ++i) {
    compare("dt_support_s (dt_s = default)", dss[i], dss[i + 1], cases, by_ds[i], by_ds[i + 1]);
  }
  if (g_versus_explicit_s > 0.0) {
    const std::vector<Result> reference = run_all(cases, g_versus_explicit_s, dt_s, ContactIntegration::Explicit);
    std::printf("against the explicit contact integration at dt_support_s %.4g ms:\n", g_versus_explicit_s * 1e3);
    for (size_t i = 0; i < dss.size(); ++i) {
      compare("  dt_support_s", dss[i], g_versus_explicit_s, cases, by_ds[i], reference);
    }
  }
  return 0;
}

int main(int argc, char** argv) {
  try {
    return study(argc, argv);
  } catch (const std::exception& e) {  // a bad option value or step size: TwinConfig's one-line message
    std::fprintf(stderr, "trunk_sim_dt_study: error: %s\n", e.what());
    return 2;
  }
}
