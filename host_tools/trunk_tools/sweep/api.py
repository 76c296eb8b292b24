"""SIL runs over a grid from Python, with the command line's names: `sweep(model="A", kp="200:1000:200",
ts=[0.15, 0.2])` runs what `./trunk sweep --model A --kp 200:1000:200 --ts 0.15,0.2` would, and returns
the rows instead of storing them. Re-exported as trunk_tools.sweep.

Every point runs in native code (the trunk_sil_native binding), in this process or, with workers > 1, in
a pool of processes. The binding's own parameter names (k_low, control_period_us) and its way of
returning an invalid point (a dict with "error") stay inside: every point is checked before any runs, and
a point that cannot run raises ValueError with trunk-sim's message.
"""
from __future__ import annotations

import itertools
from pathlib import Path
from typing import Sequence, Union

from .grid import KEY_NAMES, MODELS, SweepError, check_resolution, native_point, parse_range, to_float
from .native import load, module_dir

Values = Union[float, str, Sequence[float], None]

# the binding's name -> the command line's (the rows use the command line's)
CLI_NAME = {"k_low": "kp", "control_period_us": "control_hz"}


def _axis(option: str, name: str, v: Values) -> list:
    """A parameter's values: one number, a sequence, or the command line's text (start:stop:step, a,b,c)."""
    if isinstance(v, str):
        try:
            vals = parse_range(option, v)
            check_resolution(name, option, vals)
        except SweepError as e:
            raise ValueError(str(e)) from None
        return [to_float(x) for x in vals]
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return [float(v)]
    if isinstance(v, Sequence):
        out = [float(x) for x in v]
        if not out:
            raise ValueError(f"{option}: no value given")
        return out
    raise ValueError(f"{option}: {v!r} is not a number, a list of numbers or a range text")


def sweep(model: str | Sequence[str] = "A", kp: Values = None, ts: Values = None, *, kd: Values = None,
          tension_tau: Values = None, hip_torque_limit: Values = None, k_high: float | None = None,
          support: str | None = None, friction: str | None = None, settle: float | None = None,
          hold: float | None = None, pitch_limit_deg: float | None = None, upright_fraction: float | None = None,
          dt: float | None = None, dt_support: float | None = None, control_hz: float | None = None,
          workers: int = 1, build: Path | str | None = None) -> list[dict]:
    """Every combination of the values given, one SIL run each; one row (a dict) per run, in grid order
    (model, kd, tension_tau, hip_torque_limit, kp, ts).

    model: one of A, B, C, rigid or a list; kp (K_low, N·m/rad; ignored for the rigid trunk), ts (s), kd,
    tension_tau, hip_torque_limit (0: none): a number, a list, or a range text as the command line takes
    it ("100:2000:100", "0.1,0.2"). The other parameters are `./trunk sweep`'s fixed ones; None keeps
    trunk-sim's default. workers: processes to run on (1: this process).

    A row holds the parameters under the command line's names (model, kp, ts, kd, k_high, tension_tau,
    hip_torque_limit, support, friction, settle, hold, pitch_limit_deg, upright_fraction, dt, dt_support,
    control_hz) and the run's results under `trunk-sim run --json`'s names (outcome, success, static,
    failure_detail, t_failure_s, peak_hip_torque_Nm, peak_hip_torque_t_s, peak_trunk_torque_Nm,
    t_upright_s, t_end_s, steps, cycles, wall_s, trajectory_sha256, ...): `pandas.DataFrame(rows)` makes
    a table of it. ValueError (trunk-sim's message, naming the point) before anything runs when a point
    cannot run."""
    mod_dir = module_dir(build)
    mod = load(mod_dir)
    models = [model] if isinstance(model, str) else list(model)
    for m in models:
        if m not in MODELS:
            raise ValueError(f"--model: unknown trunk model '{m}' (expected {', '.join(MODELS)})")
    if ts is None:
        raise ValueError("--ts is required (the transition time Ts in s)")
    if kp is None and any(m != "rigid" for m in models):
        raise ValueError("--kp is required for a trunk with joints (K_low in N·m/rad)")
    defaults = mod.default_point()
    k_low = _axis("--kp", "k_low", kp) if kp is not None else [None]
    ts_v = _axis("--ts", "ts", ts)
    kd_v = _axis("--kd", "kd", kd) if kd is not None else [defaults["kd"]]
    tau_v = _axis("--tension-tau", "tension_tau", tension_tau) if tension_tau is not None else [defaults["tension_tau"]]
    lim_v = (_axis("--hip-torque-limit", "hip_torque_limit", hip_torque_limit) if hip_torque_limit is not None
             else [defaults["hip_torque_limit"]])
    fixed = {n: defaults[n] for n in KEY_NAMES if n not in ("model", "k_low", "ts", "kd", "tension_tau", "hip_torque_limit")}
    for name, v in (("k_high", k_high), ("support", support), ("friction", friction), ("settle", settle),
                    ("hold", hold), ("pitch_limit_deg", pitch_limit_deg), ("upright_fraction", upright_fraction),
                    ("dt", dt), ("dt_support", dt_support)):
        if v is not None:
            fixed[name] = v if isinstance(v, str) else float(v)
    if control_hz is not None:
        period = 1e6 / float(control_hz) if float(control_hz) > 0 else float("nan")
        if not (period == period and abs(period - round(period)) < 1e-9):
            raise ValueError("--control-hz must be > 0 and give a whole number of microseconds")
        fixed["control_period_us"] = int(round(period))

    points = []
    for m, d, tau, lim in itertools.product(models, kd_v, tau_v, lim_v):
        for k in ([fixed["k_high"]] if m == "rigid" else k_low):
            for t in ts_v:
                points.append(dict(fixed, model=m, kd=d, tension_tau=tau, hip_torque_limit=lim, k_low=k, ts=t))
    checked: set = set()
    for p in points:  # the checks are per parameter value: each distinct value once, in a full point
        new = {(p["model"], n, p[n]) for n in KEY_NAMES} - checked
        if not new:
            continue
        checked |= new
        try:
            mod.validate(native_point(p))
        except ValueError as e:
            raise ValueError(f"model {p['model']}, K_low {p['k_low']:g}, Ts {p['ts']:g}: {e}") from None
    results = _run(mod, str(mod_dir), [native_point(p) for p in points], workers)
    rows = []
    for p, r in zip(points, results):
        if "error" in r:  # a point that validated but could not run: still an error, never a row
            raise RuntimeError(f"model {p['model']}, K_low {p['k_low']:g}, Ts {p['ts']:g}: {r['error']}")
        rows.append(_row(p, r))
    return rows


def _run(mod, mod_dir: str, points: list[dict], workers: int) -> list[dict]:
    if workers <= 1 or len(points) < 2:
        return list(mod.run_batch(points))
    from .executors import make_pool, run_chunks
    size = max(1, len(points) // (4 * workers))
    chunks = [list(range(i, min(i + size, len(points)))) for i in range(0, len(points), size)]
    out: list = [None] * len(points)
    pool = make_pool(mod_dir, workers)
    try:
        by_first = {c[0]: c for c in chunks}

        def on_done(chunk: list[dict], payload: dict) -> None:
            for i, r in zip(by_first[chunk[0]["_index"]], payload["results"]):
                out[i] = r

        run_chunks(pool, [[dict(points[i], _index=i) for i in c] for c in chunks], on_done,
                   prepare=lambda p: {k: v for k, v in p.items() if k != "_index"})
    finally:
        pool.close()
    return out


def _row(p: dict, r: dict) -> dict:
    row = {CLI_NAME.get(n, n): p[n] for n in KEY_NAMES}
    row["control_hz"] = 1e6 / p["control_period_us"]
    if p["model"] == "rigid":
        row["kp"] = None  # no trunk joint: K_low means nothing (the run used K_high throughout)
    row.update({k: v for k, v in r.items() if k != "params"})
    return row
