"""Tuning with the Python API: for one trunk model and K_low, the quickest Ts (on the protocol's 1 ms grid)
at which the transition succeeds, from a coarse sweep refined by single runs, the run's figure, and its
trace per firmware phase as a pandas DataFrame.

    .venv/bin/python host_tools/examples/tune_ts.py --model A --kp 200 --plot out/tuned.png --phases

(From a checkout set up by ./trunk setup: the host tools are installed in .venv.)
"""
from __future__ import annotations

import argparse
import sys

import trunk_tools


def quickest_ts(model: str, kp: float, ts_grid: str, hold: float) -> tuple[float, trunk_tools.RunResult] | None:
    rows = trunk_tools.sweep(model=model, kp=kp, ts=ts_grid, hold=hold)  # the range text as ./trunk sweep takes it
    ok = [r["ts"] for r in rows if r["success"]]
    ts_grid = [r["ts"] for r in rows]
    if not ok:
        return None
    best = min(ok)
    # refine between the last failing grid value below it and it, one run per 1 ms step (smallest first)
    below = [t for t in ts_grid if t < best]
    lo_ms = round((max(below) if below else best) * 1000) + 1
    for ms in range(lo_ms, round(best * 1000)):
        r = trunk_tools.run(model=model, kp=kp, ts=ms / 1000, hold=hold)
        if r.success:
            return ms / 1000, r
    return best, trunk_tools.run(model=model, kp=kp, ts=best, hold=hold)


def phase_table(r: trunk_tools.RunResult) -> str:
    """The run's trace grouped by the firmware's phase, in the order the phases came (a pandas DataFrame)."""
    df = r.trace.to_dataframe()
    df["abs_hip_torque_Nm"] = df["hip_torque_Nm"].abs()
    table = df.groupby("phase", sort=False).agg(
        t_from_s=("t_s", "min"), t_to_s=("t_s", "max"), rows=("t_s", "size"),
        peak_hip_torque_Nm=("abs_hip_torque_Nm", "max"), tension_min_N=("tension_N", "min"),
        tension_max_N=("tension_N", "max"))
    return table.to_string(float_format=lambda x: f"{x:.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="A", help="trunk model A, B, C or rigid (default A)")
    ap.add_argument("--kp", type=float, default=200.0, help="K_low in N·m/rad (default 200)")
    ap.add_argument("--ts", default="0.1:0.4:0.05", help="the coarse Ts grid, start:stop:step in s (default 0.1:0.4:0.05)")
    ap.add_argument("--hold", type=float, default=2.0, help="simulated time after 8·Ts, s (default 2)")
    ap.add_argument("--plot", help="save the quickest run's figure here (PNG)")
    ap.add_argument("--phases", action="store_true",
                    help="print the quickest run's trace per firmware phase (pandas): start and end time, rows, "
                         "peak |hip torque|, tension range")
    a = ap.parse_args(argv)
    try:
        found = quickest_ts(a.model, a.kp, a.ts, a.hold)
    except ValueError as e:  # the CLI's message for a parameter trunk-sim refuses
        print(f"tune_ts: error: {e}", file=sys.stderr)
        return 2
    if found is None:
        print(f"model {a.model}, K_low {a.kp:g} N·m/rad: no success on the grid {a.ts}")
        return 1
    ts, r = found
    print(f"model {a.model}, K_low {a.kp:g} N·m/rad: quickest successful Ts {ts:g} s, peak hip torque "
          f"{r.peak_hip_torque_Nm:g} N·m, " + (f"within 5° of upright at t = {r.t_upright_s:g} s" if r.t_upright_s
                                              is not None else "never within 5° of upright"))
    if a.phases:
        print(phase_table(r))
    if a.plot:
        import matplotlib
        matplotlib.use("Agg")  # a script that only saves: no window
        trunk_tools.plot_run(r).savefig(a.plot, dpi=100)
        print(f"plot: {a.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
