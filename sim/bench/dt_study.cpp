// The physics-step study of model.md's integration choice: for a set of runs (test-side controller),
// compares each step size with its half: how many outcomes change and by how much the peak hip torque
// moves. Varies dt_s (after the support is removed) with dt_support_s fixed, then dt_support_s with
// dt_s fixed.   trunk_sim_dt_study [--quick] [--regularised] [--kd Kd] [--only-dt | --only-support]
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "reference_controller.hpp"
#include "twin.hpp"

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
double g_kd = kTrunkDamping_Nms_rad;
bool g_only_dt = false, g_only_support = false;

std::vector<Result> run_all(const std::vector<Case>& cases, double dt_support, double dt) {
  std::vector<Result> out;
  for (const Case& c : cases) {
    TwinConfig cfg;
    cfg.robot.trunk = TrunkSpec::preset(c.model);
    cfg.ts_s = c.ts;
    cfg.dt_support_s = dt_support;
    cfg.dt_s = dt;
    cfg.contact.friction_law = g_law;
    cfg.trunk_damping_Nms_rad = g_kd;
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

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    if (std::strcmp(argv[i], "--regularised") == 0) g_law = FrictionLaw::Regularised;
    if (std::strcmp(argv[i], "--kd") == 0 && i + 1 < argc) g_kd = std::atof(argv[++i]);
    if (std::strcmp(argv[i], "--only-dt") == 0) g_only_dt = true;
    if (std::strcmp(argv[i], "--only-support") == 0) g_only_support = true;
  }
  std::vector<Case> cases;
  const std::vector<double> ks = quick ? std::vector<double>{200, 1000} : std::vector<double>{200, 600, 1000, 1500, 2000};
  const std::vector<double> tss =
      quick ? std::vector<double>{0.15, 1.0} : std::vector<double>{0.1, 0.15, 0.2, 0.3, 0.5, 0.8, 1.2, 2.0, 3.0};
  for (const char* m : {"A", "B", "C"}) {
    for (double k : ks) {
      for (double ts : tss) cases.push_back({m, k, ts});
    }
  }
  for (double ts : tss) cases.push_back({"rigid", 1000.0, ts});

  int success = 0;
  std::printf("%zu runs (models A, B, C x K_low x Ts, and rigid; Kd %g, %s friction)\n", cases.size(), g_kd,
              g_law == FrictionLaw::TwoBranch ? "two-branch" : "regularised");
  if (!g_only_support) {
  const double dt_support = kDtSupport_s;
  const std::vector<double> dts = {1e-3, 0.5e-3, 0.25e-3, 0.125e-3};
  std::vector<std::vector<Result>> by_dt;
  for (double dt : dts) by_dt.push_back(run_all(cases, dt_support, dt));
  for (const Result& r : by_dt.back()) success += r.outcome == RunOutcome::Success;
  std::printf("%d succeed at the finest step\n", success);
  for (size_t i = 0; i + 1 < dts.size(); ++i) compare("dt_s", dts[i], dts[i + 1], cases, by_dt[i], by_dt[i + 1]);

  }
  if (g_only_dt) return 0;
  const double dt_s = kDt_s;
  const std::vector<double> dss = {0.25e-3, 0.125e-3, 0.0625e-3};
  std::vector<std::vector<Result>> by_ds;
  for (double ds : dss) by_ds.push_back(run_all(cases, ds, dt_s));
  for (size_t i = 0; i + 1 < dss.size(); ++i) {
    compare("dt_support_s (dt_s = default)", dss[i], dss[i + 1], cases, by_ds[i], by_ds[i + 1]);
  }
  return 0;
}
