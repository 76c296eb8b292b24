"""The search over (K_low, Ts): an Optuna study on SQLite (RDBStorage), seeded TPE with the success
constraint (the Wilson lower bound >= min-success) as Optuna's constraints_func, then a local polish of the
best feasible setting on the grid.

The study's name is derived from the problem (model, robot, uncertainty, objective, min-success, robots,
seed, grid, binary), so the same command resumes its study: finished trials are kept, a trial a killed
process left running is failed by the heartbeat and retried, and a setting already measured in the study
(TPE proposes a grid cell again, the polish reaches it) is taken from it without a SIL run. Several
processes may run the same command on one study file: they share its trials.
"""
from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

SEARCH, POLISH, START = "search", "polish", "start"
PENALTY_TORQUE_NM = 1e9  # a setting with no successful run has no torque figure


@dataclass
class Problem:
    objective: str          # "quickest" | "lowest-peak-torque"
    min_success: float
    kp: list[float]
    ts: list[float]


def study_name(doc: dict) -> str:
    return "tune-" + hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def storage(path: Path):
    """The study file as Optuna's RDBStorage (SQLite), with a heartbeat so that a killed process's running
    trial is failed (and retried) by the next process that works on the study."""
    import warnings

    import optuna
    from optuna.storages import RDBStorage, RetryHeartbeatStaleTrialCallback
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # the heartbeat is "experimental"
        return RDBStorage(url=f"sqlite:///{path}", heartbeat_interval=5, grace_period=15,
                          heartbeat_stale_trial_callback=RetryHeartbeatStaleTrialCallback(max_retry=2),
                          engine_kwargs={"connect_args": {"timeout": 60}})


def objective_value(problem: Problem, ts: float, attrs: dict) -> float:
    if problem.objective == "quickest":
        return ts
    v = attrs.get("peak_p95_success_Nm")
    return float(v) if v is not None else PENALTY_TORQUE_NM


def feasible(attrs: dict, problem: Problem) -> bool:
    return attrs.get("lower_bound", 0.0) >= problem.min_success


def _rank(problem: Problem, t) -> tuple:
    a = t.user_attrs
    if problem.objective == "quickest":  # quickest; among equals the surer, then the gentler, then the softer
        return (t.values[0], -a["lower_bound"], a.get("peak_p95_success_Nm") or PENALTY_TORQUE_NM, a["k_low"])
    return (t.values[0], -a["lower_bound"], a["ts"], a["k_low"])


def completed(study) -> list:
    from optuna.trial import TrialState
    return [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)) if "k_low" in t.user_attrs]


def best_feasible(study, problem: Problem):
    ok = [t for t in completed(study) if feasible(t.user_attrs, problem)]
    return min(ok, key=lambda t: _rank(problem, t)) if ok else None


def measured(study) -> dict[tuple[int, int], dict]:
    """The attrs of every grid cell the study has measured, by (K_low index, Ts index)."""
    out: dict[tuple[int, int], dict] = {}
    for t in completed(study):
        a = t.user_attrs
        out.setdefault((a["k_low_i"], a["ts_i"]), a)
    return out


def run_search(study, problem: Problem, evaluate: Callable[[int, int], dict], trials: int, polish: int,
               start: tuple[int, int] | None, log=sys.stderr) -> dict:
    """TPE trials until the study holds `trials` search trials, then up to `polish` trials on the best
    feasible cell's neighbours. evaluate(i, j) -> attrs of the grid cell (K_low i, Ts j)."""
    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    cache = measured(study)
    counts = {"evaluated": 0, "cached": 0}

    def objective(trial) -> float:
        i = trial.suggest_int("k_low_i", 0, len(problem.kp) - 1)
        j = trial.suggest_int("ts_i", 0, len(problem.ts) - 1)
        if (i, j) in cache:
            attrs = dict(cache[(i, j)], sil_runs=0, cached=True)
            counts["cached"] += 1
        else:
            attrs = dict(evaluate(i, j), cached=False)
            cache[(i, j)] = attrs
            counts["evaluated"] += 1
        attrs["phase"] = trial.user_attrs.get("phase", SEARCH)
        for k, v in attrs.items():
            trial.set_user_attr(k, v)
        # feasible when <= 0: TPE models the feasible trials apart from the others
        trial.set_constraint("success", problem.min_success - attrs["lower_bound"])
        print(f"tune: trial {trial.number} ({attrs['phase']}): K_low {attrs['k_low']:g}, Ts {attrs['ts']:g}: "
              f"{attrs['successes']}/{attrs['robots_run']} succeeded, lower bound {attrs['lower_bound']:.3f}"
              f"{'' if feasible(attrs, problem) else ' (infeasible)'}{' [measured before]' if attrs['cached'] else ''}",
              file=log, flush=True)
        return objective_value(problem, attrs["ts"], attrs)

    def n_phase(phase: str) -> int:
        wanted = (SEARCH, START) if phase == SEARCH else (phase,)
        return sum(1 for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
                   if t.user_attrs.get("phase") in wanted)

    if start is not None and not study.get_trials(deepcopy=False):
        study.enqueue_trial({"k_low_i": start[0], "ts_i": start[1]}, user_attrs={"phase": START})
    left = trials - n_phase(SEARCH)
    if left > 0:
        study.optimize(objective, n_trials=left, gc_after_trial=False,
                       callbacks=[MaxTrialsCallback(trials, states=(TrialState.COMPLETE,))])
    # The polish: the best feasible cell's neighbours not measured yet (quicker Ts first), until none improves;
    # while nothing is feasible, a climb on the lower bound: the surest cell's neighbours, until none is surer.
    spent = n_phase(POLISH)  # the study's polish so far counts (a rerun of a finished study adds none)

    def surest():
        done = completed(study)
        return max(done, key=lambda t: (t.user_attrs["lower_bound"], -t.user_attrs["ts"], -t.user_attrs["k_low"])) \
            if done else None

    while spent < polish:
        best = best_feasible(study, problem)
        climbing = best is None
        if climbing:
            best = surest()
            if best is None:
                break
        i, j = best.user_attrs["k_low_i"], best.user_attrs["ts_i"]
        if climbing:
            around = [(i + di, j + dj) for dj in (1, 0, -1) for di in (0, -1, 1) if (di, dj) != (0, 0)]
        elif problem.objective == "quickest":
            around = [(i, j - 1), (i - 1, j - 1), (i + 1, j - 1)]  # the same Ts elsewhere cannot be quicker
        else:
            around = [(i + di, j + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
        todo = [(a, b) for a, b in around if 0 <= a < len(problem.kp) and 0 <= b < len(problem.ts)
                and (a, b) not in cache]
        if not todo:
            break
        n = min(len(todo), polish - spent)
        for a, b in todo[:n]:
            study.enqueue_trial({"k_low_i": a, "ts_i": b}, user_attrs={"phase": POLISH})
        study.optimize(objective, n_trials=n, gc_after_trial=False)
        spent += n
        after = best_feasible(study, problem)
        if climbing and after is None:
            after = surest()
        if after is not None and after.number == best.number:
            break
    return counts
