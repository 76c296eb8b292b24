"""The twin's LCM log (lcm-logger of TRUNK_TWIN_STATE) as a trace: the same columns as `trunk-sim run
--trace`, so the figures of `sim run --plot/--animate` (sim/run_plots.py) come out of a HIL run too.

Ground truth comes from the twin; what only the firmware knows is not on LCM (the firmware never speaks
it): hip_target_rad is model.md's closed form θd(t) for the run's Ts (the firmware computes the same law
in float), kp_setpoint_Nm_rad and tension_setpoint_N are left empty (NaN).

    python -m trunk_tools.hil.trace LCM_LOG --ts 0.15 [--csv trace.csv] [--plot f.png] [--animate f.gif]
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from .. import build_tree
from ..sim.trace import Trace, TraceError
from .lcm_link import STATE_CHANNEL, LcmMissing, import_types

THETA_MAX_RAD = math.pi / 2  # model.md: θmax = 90°


def theta_d(t_s: float, ts_s: float) -> float:
    """model.md's θd(t): 0 before the start, θmax/2·(1 − cos(π t/Ts)) on [0, Ts], θmax after."""
    if t_s <= 0.0:
        return 0.0
    if t_s >= ts_s:
        return THETA_MAX_RAD
    return THETA_MAX_RAD * math.sin(math.pi * t_s / (2.0 * ts_s)) ** 2


def read_states(log_path: str | Path, python_dir: str | Path | None = None) -> list:
    """The decoded lcmt_twin_state messages of a log, in order, one per cycle (a repeated cycle keeps the last)."""
    import lcm

    types = import_types(python_dir)
    try:
        log = lcm.EventLog(str(log_path), "r")
    except (OSError, ValueError) as e:
        raise TraceError(f"{log_path}: cannot read the LCM log: {e}") from None
    by_cycle: dict[int, object] = {}
    for event in log:
        if event.channel != STATE_CHANNEL:
            continue
        try:
            msg = types.lcmt_twin_state.decode(event.data)
        except ValueError:
            continue  # another type on that channel: not ours
        by_cycle[msg.cycle] = msg
    log.close()
    if not by_cycle:
        raise TraceError(f"{log_path}: no {STATE_CHANNEL} messages")
    return [by_cycle[k] for k in sorted(by_cycle)]


def states_to_rows(states: list, ts_s: float) -> tuple[list[str], list[list]]:
    first = states[0]
    nj = first.n_joints
    header = ["t_s", "phase", "hip_angle_rad", "hip_target_rad", "hip_velocity_rad_s", "hip_torque_Nm",
              "hip_torque_cmd_Nm"]
    header += [f"joint{j}_angle_rad" for j in range(1, nj + 1)]
    header += [f"joint{j}_torque_Nm" for j in range(1, nj + 1)]
    header += ["stiffness_Nm_rad", "kp_setpoint_Nm_rad", "tension_N", "tension_setpoint_N", "tension_command_N",
               "com_x_m", "com_y_m", "lower_body_pitch_rad", "support_active"]
    for name in first.contact_name:
        header += [f"{name}_x_m", f"{name}_y_m", f"{name}_fx_N", f"{name}_fy_N"]
    rows = []
    nan = float("nan")
    for s in states:
        if s.n_joints != nj or list(s.contact_name) != list(first.contact_name):
            raise TraceError("the log mixes runs of different robots (a sim-control RESET?): split it first")
        row = [s.t_s, s.phase, s.hip_angle_rad, theta_d(s.t_s, ts_s), s.hip_velocity_rad_s, s.hip_torque_Nm,
               s.hip_torque_cmd_Nm]
        row += list(s.trunk_joint_angle_rad) + list(s.trunk_joint_torque_Nm)
        row += [s.stiffness_Nm_rad, nan, s.tension_N, nan, s.tension_command_N, s.com_x_m, s.com_y_m,
                s.lower_body_pitch_rad, 1 if s.support_active else 0]
        for i in range(s.n_contacts):
            row += [s.contact_x_m[i], s.contact_y_m[i], s.contact_fx_N[i], s.contact_fy_N[i]]
        rows.append(row)
    return header, rows


def trace_from_lcm_log(log_path: str | Path, ts_s: float, python_dir: str | Path | None = None) -> Trace:
    header, rows = states_to_rows(read_states(log_path, python_dir), ts_s)
    cols = {h: np.asarray([r[i] for r in rows], dtype=float) for i, h in enumerate(header) if h != "phase"}
    return Trace(cols, [r[1] for r in rows])


def write_csv(log_path: str | Path, ts_s: float, out: str | Path, python_dir: str | Path | None = None) -> Path:
    header, rows = states_to_rows(read_states(log_path, python_dir), ts_s)
    out = Path(out)
    with out.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["nan" if isinstance(v, float) and math.isnan(v) else v for v in r])
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="hil-trace", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="an lcm-logger file of a HIL run")
    p.add_argument("--ts", type=float, required=True, help="the run's Ts (for the reference θd)")
    p.add_argument("--lcm-types", help="folder of the generated trunk_lcm package (default: the build's)")
    p.add_argument("--csv", help="write the trace as CSV")
    p.add_argument("--plot", help="torques and angles (PNG)")
    p.add_argument("--animate", help="stick figure (GIF)")
    p.add_argument("--title", default="", help="title of the plot and the animation (default none)")
    a = p.parse_args(argv)
    types = a.lcm_types or build_tree.lcm_python_dir()
    try:
        if a.csv:
            write_csv(a.log, a.ts, a.csv, types)
            print(f"trace: {a.csv}")
        if a.plot or a.animate:
            from ..sim.run_plots import animate_run, plot_run

            tr = trace_from_lcm_log(a.log, a.ts, types)
            if a.plot:
                print(f"plot: {plot_run(tr, a.plot, a.ts, a.title)}")
            if a.animate:
                print(f"animation: {animate_run(tr, a.animate, a.title)}")
    except (TraceError, LcmMissing) as e:
        print(f"hil-trace: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
