"""identify(): recorded runs in, the identified robot and its uncertainty out (the document `--json` prints).

The document (issue 23's `--uncertainty FILE` reads it):
    {"parameters": {KEY: {"nominal", "estimate", "ci95": [lo, hi], "std", "identifiable", "unit", ...}},
     "covariance": {"names": [...], "matrix": [[...]]}, "correlation": {"names": [...], "matrix": [[...]]},
     "robot_file": path or None, "model": "A", "runs": [...], "cost": {...}, ...}
KEY is a robot-file key; a link mass is masses[0], masses[1], ... The covariance and correlation are those
of the fitted identifiable parameters, in their physical units.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .fit import (CHI2_POOR, NOT_FITTED, PRIMARY, Analysis, FitParam, Problem, _experiment, analyse, candidate_names, parameter_space,
                  robot_with, solve)
from .replay import Replayer, ReplayError, make_point
from .series import RecordedRun, difference

LINKS = {"A": 4, "B": 4, "C": 4, "rigid": 1}
DELAY = "hip-drive-delay"  # whole control periods: profiled, not a least-squares coordinate
DELAY_CYCLES = 4           # the dead times tried: 0 .. 3 control periods (and the nominal's)
FALLBACK_NFEV = 4        # its evaluations per horizon, times --max-evaluations (the valley is long)
COARSE_STEP = 10.0       # the fallback fit's Jacobian steps, times the usual (see identify)
DELAY_EVALUATIONS = 4      # least-squares evaluations per horizon of each dead time's fit


def delay_profile(runs: Sequence[RecordedRun], model: str, base: dict, table: dict, fitted: Sequence[FitParam],
                  fx: np.ndarray, fan: Analysis | None, replayer: Replayer, link_count: int, opts: "Options",
                  log: Callable[[str], None]) -> tuple[dict, np.ndarray]:
    """The drive's dead time by profile: for each whole number of control periods the fitted parameters are
    fitted again from their estimate (a dead time and the drive's lag trade against each other: a profile at
    fixed values picks the one the fit was made at); the lowest cost wins, and the interval holds every dead
    time whose cost is within the 95 % likelihood-ratio margin (0.5 * 3.84 * s^2) of it: identifiable when that
    is the winner alone. Returns (its document entry, the fitted values at the winner)."""
    period = runs[0].series.period_s
    nominal = float(base.get(DELAY, table[DELAY].default))
    cands = sorted({round(i * period, 9) for i in range(DELAY_CYCLES)} | {nominal})
    costs, xs = [], []
    for d in cands:
        base_d = dict(base, **{DELAY: d})
        p_d = Problem(runs, model, base_d, fitted, replayer, link_count)
        if fitted and d != nominal:  # (at the nominal the fit is made)
            x0 = np.array(fx, dtype=np.float64)
            for j, q in enumerate(fitted):  # the drive's lag starts where lag + dead time is the fitted one's
                if q.name == "hip-drive-tau":
                    x0[j] = q.to_x(min(max(q.from_x(float(fx[j])) - (d - nominal), q.lo), q.hi))
            x_d, c_d, _ = solve(p_d, x0, 1, opts.seed, DELAY_EVALUATIONS, lambda m: None, horizons=(1.0, None))
        else:
            x_d = fx
            f = p_d.fun(fx)
            c_d = float(0.5 * f @ f)
        costs.append(c_d)
        xs.append(x_d)
        log(f"{DELAY} {d * 1e3:g} ms: cost {c_d:.6g}")
    best = int(np.argmin(costs))
    m = Problem(runs, model, base, [], replayer, link_count).m
    s2 = max(1.0, 2.0 * costs[best] / max(1, m - len(fitted)))
    within = [d for d, c in zip(cands, costs) if c <= costs[best] + 0.5 * 3.84 * s2]
    ident = len(within) == 1 and s2 <= CHI2_POOR
    out = {"nominal": nominal, "estimate": cands[best], "ci95": [min(within), max(within)],
           "std": (max(within) - min(within) + period) / math.sqrt(12.0), "identifiable": bool(ident),
           "unit": table[DELAY].unit, "fitted": True, "profile": {"delay_s": cands, "cost": costs}}
    if not ident:  # kept at its nominal, as every unidentifiable parameter is (the profile's best in "best_s")
        out["estimate"] = nominal
        out["ci95"] = [min(cands), max(cands)]  # every dead time profiled: the runs cannot tell them apart
        out["std"] = (max(cands) - min(cands) + period) / math.sqrt(12.0)
        out["profile"]["best_s"] = cands[best]
        out["why"] = ("the fit does not explain the runs" if s2 > CHI2_POOR
                      else f"{len(within)} dead times within the 95 % margin of the best")
        out["experiment"] = _experiment(DELAY)
    return out, xs[best]


@dataclass
class Options:
    model: str = "A"
    fit: Sequence[str] | None = None       # None: every identifiable one
    bounds: dict | None = None
    starts: int = 2
    seed: int = 0
    max_nfev: int = 15


def _phys_std(p: FitParam, x: float, std_x: float) -> float:
    v = p.from_x(x)
    return v * std_x if p.log else p.scale * std_x


def _ci(p: FitParam, x: float, std_x: float, lo: float | None = None, hi: float | None = None) -> list[float]:
    lo = p.lo if lo is None else lo
    hi = p.hi if hi is None else hi
    if not math.isfinite(std_x) or std_x > 1e6:
        return [lo, hi]
    half = 1.96 * std_x
    if p.log:
        v = p.nominal * math.exp(x)
        a, b = v * math.exp(-half), v * math.exp(half)
    else:
        a, b = (x - half) * p.scale, (x + half) * p.scale
    return [max(lo, a), min(hi, b)]


def _rms(problem: Problem, sims: list[dict]) -> list[dict]:
    out = []
    for i, (r, s) in enumerate(zip(problem.runs, sims)):
        a = problem.aligned(i, s)
        d = {}
        for k in problem.keys:
            m = problem.masks[i][k]
            diff = difference(k, a[k][m], r.series.values[k][m])
            d[k] = float(np.sqrt(np.mean(diff ** 2))) if m.any() and np.isfinite(diff).all() else None
        out.append(d)
    return out


def _outcome(s: dict) -> str | None:
    return (s.get("result") or {}).get("outcome")


def identify(runs: Sequence[RecordedRun], base: dict, table: dict, replayer: Replayer, opts: Options,
             log: Callable[[str], None] = lambda s: None) -> dict:
    t_start = time.monotonic()
    model = base.get("model", opts.model)
    link_count = len(base["masses"]) if "masses" in base else LINKS[model]
    explicit = opts.fit is not None
    names = [n for n in opts.fit if n != DELAY] if explicit else candidate_names(model, table)
    profile_delay = DELAY in table and (not explicit or DELAY in opts.fit)
    bounds = opts.bounds or {}
    params = parameter_space(model, base, table, names, bounds)
    problem = Problem(runs, model, base, params, replayer, link_count, log)
    x_nom = np.array([p.to_x(p.nominal) for p in params])
    sims_before = problem.sims(x_nom)
    for r, s in zip(runs, sims_before):
        if "error" in s:
            raise ReplayError(f"the twin cannot replay {r.path}: {s['error']}")
    f_before = problem.fun(x_nom)
    log(f"{len(runs)} run(s), {problem.m} samples, {len(params)} parameter(s); nominal cost {0.5 * f_before @ f_before:.6g}"
        f" ({replayer.name})")

    rounds = []
    first_an = None
    fitted, fx, fan = [], np.zeros(0), None
    if params:
        x_start = x_nom
        primary = [j for j, p in enumerate(params) if p.name in PRIMARY]
        if not explicit and 0 < len(primary) < len(params):
            sub = [params[j] for j in primary]
            p0 = Problem(runs, model, base, sub, replayer, link_count, log)
            log(f"first the main parameters: {', '.join(p.name for p in sub)}")
            x0, cost0, info0 = solve(p0, x_nom[primary], opts.starts, opts.seed, opts.max_nfev, log)
            rounds.append({"parameters": [p.name for p in sub], "cost": cost0, **info0})
            x_start = x_nom.copy()
            x_start[primary] = x0
            log("then every candidate from there")
            x, cost, info = solve(problem, x_start, 1, opts.seed, opts.max_nfev, log, horizons=(1.0, None))
            # Measured on hidden robots whose other parameters moved too (a softer ground's damping, other link
            # masses): the main parameters' fit then ends far from the truth (they absorb what the others
            # explain: at their truth the cost is higher, even on 0.5 s), and a fit of every candidate from the
            # nominal stalls in the head-mass / link-mass valley, where the cost falls all the way to the truth
            # but a Jacobian over the usual steps sees only its ripples. A fit the guard would reject is made
            # again: every candidate from the nominal on 0.5 s, then there with COARSE_STEP times the Jacobian's
            # steps, then the usual steps over 1 s and every cycle; the lower cost over every cycle wins.
            if 2.0 * cost / max(1, problem.m - len(params)) > CHI2_POOR:
                log(f"reduced chi^2 {2.0 * cost / max(1, problem.m - len(params)):.3g} > {CHI2_POOR:g}: every "
                    "candidate again from the nominal, with coarse Jacobian steps")
                n = FALLBACK_NFEV * opts.max_nfev
                xa, _, info_a = solve(problem, x_nom, opts.starts, opts.seed, n, log, horizons=(0.5,))
                problem.fd_scale = COARSE_STEP
                try:
                    xa, _, info_c = solve(problem, xa, 1, opts.seed, n // 2, log, horizons=(0.5,))
                finally:
                    problem.fd_scale = 1.0
                info_a["starts"] += info_c["starts"]
                xa, cost_a, info_b = solve(problem, xa, 1, opts.seed, n, log, horizons=(1.0, None))
                info_a = {"starts": info_a["starts"] + info_b["starts"]}
                if cost_a < cost:
                    rounds.append({"parameters": [p.name for p in params], "cost": cost, **info})
                    x, cost, info = xa, cost_a, info_a
                else:
                    rounds.append({"parameters": [p.name for p in params], "cost": cost_a, **info_a})
        else:
            x, cost, info = solve(problem, x_start, opts.starts, opts.seed, opts.max_nfev, log)
        J = problem.jac(x)
        an = analyse(params, x, problem.fun(x), J, problem.blocks())
        rounds.append({"parameters": [p.name for p in params], "cost": cost, **info})
        first_an, first_x = an, x

        fitted, fx, fan, fproblem = params, x, an, problem
        if not explicit and not all(an.identifiable):
            keep = [j for j, ok in enumerate(an.identifiable) if ok]
            dropped = [params[j].name for j in range(len(params)) if not an.identifiable[j]]
            log(f"not identifiable from these runs: {', '.join(dropped)}; fitting the other {len(keep)} again")
            if keep:
                sub = [params[j] for j in keep]
                p2 = Problem(runs, model, base, sub, replayer, link_count, log)
                x0 = np.array([x[j] for j in keep])
                x2, cost2, info2 = solve(p2, x0, 1, opts.seed, opts.max_nfev, log, horizons=(None,))
                J2 = p2.jac(x2)
                an2 = analyse(sub, x2, p2.fun(x2), J2, p2.blocks())
                rounds.append({"parameters": [p.name for p in sub], "cost": cost2, **info2})
                fitted, fx, fan, fproblem = sub, x2, an2, p2
            else:
                fitted, fx, fan, fproblem = [], np.zeros(0), None, None

    delay_doc = None
    if profile_delay:
        delay_doc, x_d = delay_profile(runs, model, base, table, fitted, fx, fan, replayer, link_count, opts, log)
        # an unidentifiable dead time stays at its nominal, as every unidentifiable parameter does
        if delay_doc["identifiable"] and delay_doc["estimate"] != delay_doc["nominal"]:
            base = dict(base, **{DELAY: delay_doc["estimate"]})
            if fitted:
                log(f"with the drive's dead time {delay_doc['estimate'] * 1e3:g} ms: fitting again")
                p3 = Problem(runs, model, base, fitted, replayer, link_count, log)
                fx, cost3, info3 = solve(p3, x_d, 1, opts.seed, opts.max_nfev, log, horizons=(None,))
                fan = analyse(fitted, fx, p3.fun(fx), p3.jac(fx), p3.blocks())
                rounds.append({"parameters": [p.name for p in fitted], "cost": cost3, **info3})

    # the identified robot: the fitted values, the rest at their nominal (the base file's)
    est = {p.name: p.from_x(float(xi)) for p, xi in zip(fitted, fx)}
    ident_fitted = [j for j, p in enumerate(fitted) if fan is not None and fan.identifiable[j]]
    robot = robot_with(base, model, fitted, [est[p.name] for p in fitted])
    final_problem = Problem(runs, model, base, params, replayer, link_count, log)
    x_after = np.array([p.to_x(est.get(p.name, p.nominal)) for p in params])
    sims_after = final_problem.sims(x_after)
    f_after = final_problem.fun(x_after)

    doc_params: dict[str, dict] = {}
    for j, p in enumerate(params):
        if p.name in est:
            k = [q.name for q in fitted].index(p.name)
            sx = float(fan.std_x[k])
            xk = float(fx[k])
            ident = bool(fan.identifiable[k])
            why = fan.why[k]
        else:
            sx = float(first_an.std_x[j])
            xk = float(x_nom[j])
            ident = False
            why = first_an.why[j]
        value = est.get(p.name, p.nominal)
        ci = _ci(p, xk, sx)
        # an interval without bounds of its own is the physical range: its std that of a uniform spread over it
        std = _phys_std(p, xk, sx) if math.isfinite(sx) and sx < 1e6 else (ci[1] - ci[0]) / math.sqrt(12.0)
        doc_params[p.name] = {
            "nominal": p.nominal, "estimate": value, "ci95": ci, "std": std,
            "identifiable": ident, "unit": p.unit, "fitted": p.name in est,
            "bounds": [p.lo, p.hi],
            "first_fit_estimate": p.from_x(float(first_x[j])),
            **({"why": why, "experiment": _experiment(p.name)} if not ident else {}),
        }
    if delay_doc is not None:
        doc_params[DELAY] = {k: v for k, v in delay_doc.items()}
    for n, why in NOT_FITTED.items():
        if n in table and n not in doc_params:
            doc_params.setdefault(n, {"nominal": float(base.get(n, table[n].default)),
                                      "estimate": float(base.get(n, table[n].default)),
                                      "ci95": [table[n].min, table[n].max],
                                      "std": (table[n].max - table[n].min) / math.sqrt(12.0),
                                      "identifiable": False, "unit": table[n].unit, "fitted": False,
                                      "why": why, "experiment": _experiment(n)})

    cov_names = [fitted[j].name for j in ident_fitted]
    if fan is not None and cov_names:
        idx = [[q.name for q in fitted].index(n) for n in cov_names]
        # physical covariance: J_phys = diag(dv/dx)
        d = np.array([(fitted[i].from_x(float(fx[i])) if fitted[i].log else fitted[i].scale) for i in idx])
        cov = fan.cov_x[np.ix_(idx, idx)] * np.outer(d, d)
        corr = fan.corr[np.ix_(idx, idx)]
    else:
        cov = np.zeros((0, 0))
        corr = np.zeros((0, 0))

    rms_b, rms_a = _rms(final_problem, sims_before), _rms(final_problem, sims_after)
    doc_runs = []
    for r, sb, sa, rb, ra in zip(runs, sims_before, sims_after, rms_b, rms_a):
        doc_runs.append({"file": r.path, "k_low": r.k_low, "ts": r.ts, "k_high": r.k_high, "cycles": r.series.cycles,
                         "noise": r.noise, "rms_before": rb, "rms_after": ra,
                         "outcome_before": _outcome(sb), "outcome_after": _outcome(sa)})
    doc = {
        "parameters": doc_params,
        "covariance": {"names": cov_names, "matrix": cov.tolist()},
        "correlation": {"names": cov_names, "matrix": corr.tolist()},
        "robot_file": None,
        "model": model,
        "runs": doc_runs,
        "cost": {"before": float(0.5 * f_before @ f_before), "after": float(0.5 * f_after @ f_after),
                 "samples": int(problem.m), "chi2_reduced": float(fan.s2) if fan is not None else None,
                 "singular_values": fan.singular_values.tolist() if fan is not None else [],
                 "rounds": rounds, "replays": replayer.runs, "wall_s": round(time.monotonic() - t_start, 3),
                 "workers": replayer.workers},
        "identified_robot": robot,
        "signals": {"sigma": {r.path: problem.sigma[i] for i, r in enumerate(runs)}},
        "first_fit": {"names": first_an.names if first_an else [],
                      "identifiable": first_an.identifiable if first_an else [],
                      "correlation": first_an.corr.tolist() if first_an else []},
    }
    doc["_series"] = {"before": sims_before, "after": sims_after}  # for the report; removed before printing
    return doc
