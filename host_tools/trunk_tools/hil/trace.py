"""The twin's LCM log (lcm-logger of TRUNK_TWIN_STATE) as a trace: the same columns as `trunk-sim run
--trace`, so the figures of `sim run --plot/--animate` (sim/run_plots.py) come out of a HIL run too.

Ground truth comes from the twin; what only the firmware knows is not on LCM (the firmware never speaks
it): hip_target_rad is model.md's closed form θd(t) for the run's Ts (the firmware computes the same law
in float), kp_setpoint_Nm_rad and tension_setpoint_N are left empty (NaN). The run's Ts comes from the
log's TRUNK_RUN_PARAMS message (the twin publishes it when a run begins); --ts overrides it, and is
needed for a log recorded before the twin published its parameters.

    python -m trunk_tools.hil.trace LCM_LOG [--ts 0.15] [--csv trace.csv] [--plot f.png] [--animate f.gif]
"""
from __future__ import annotations

import argparse
import csv
import math
import struct
import sys
from pathlib import Path

import numpy as np

from .. import build_tree, outputs
from ..outputs import open_writing
from ..sim.trace import Trace, TraceError
from .lcm_link import PARAMS_CHANNEL, STATE_CHANNEL, LcmMissing, import_types

THETA_MAX_RAD = math.pi / 2  # model.md: θmax = 90°


def theta_d(t_s: float, ts_s: float) -> float:
    """model.md's θd(t): 0 before the start, θmax/2·(1 − cos(π t/Ts)) on [0, Ts], θmax after."""
    if t_s <= 0.0:
        return 0.0
    if t_s >= ts_s:
        return THETA_MAX_RAD
    return THETA_MAX_RAD * math.sin(math.pi * t_s / (2.0 * ts_s)) ** 2


# lcm-logger's event framing: sync word, event number, time stamp (µs), channel length, data length
# (all big-endian), then the channel name and the data.
LCM_SYNC = 0xEDA1DA01
_LCM_EVENT_HEADER = struct.Struct(">IqqII")


def check_lcm_log(log_path: str | Path) -> int:
    """Walks the event framing of the whole file: TraceError for a path that is not a file, a file that
    is not an LCM log, or one cut in the middle of an event (lcm's reader would stop there without a
    word). Returns the number of events."""
    p = Path(log_path)
    if not p.exists():
        raise TraceError(f"{p}: no such file")
    if not p.is_file():
        raise TraceError(f"{p}: not a regular file")
    try:
        data = p.read_bytes()
    except OSError as e:
        raise TraceError(f"{p}: cannot be read ({e.strerror})") from None
    pos = n = 0
    while pos < len(data):
        if len(data) - pos < _LCM_EVENT_HEADER.size:
            raise TraceError(f"{p}: truncated (event {n + 1} is cut in its header at byte {pos})")
        sync, _, _, channel_len, data_len = _LCM_EVENT_HEADER.unpack_from(data, pos)
        if sync != LCM_SYNC:
            raise TraceError(f"{p}: not an LCM log (no event at byte {pos})" if n == 0 else
                             f"{p}: corrupt (event {n + 1} at byte {pos} has no sync word)")
        end = pos + _LCM_EVENT_HEADER.size + channel_len + data_len
        if end > len(data):
            raise TraceError(f"{p}: truncated (event {n + 1} at byte {pos} needs {end - pos} bytes, "
                             f"{len(data) - pos} are left)")
        pos = end
        n += 1
    return n


def read_log(log_path: str | Path, python_dir: str | Path | None = None) -> tuple[list, list]:
    """(states, params) of a log: the decoded lcmt_twin_state messages in order, one per cycle (a repeated
    cycle keeps the last), and the distinct lcmt_run_params messages (utime aside) in the order seen.
    The log is checked whole first (check_lcm_log): a garbled or truncated log is an error, not a short run."""
    import lcm

    types = import_types(python_dir)
    check_lcm_log(log_path)
    try:
        log = lcm.EventLog(str(log_path), "r")
    except (OSError, ValueError) as e:
        raise TraceError(f"{log_path}: cannot read the LCM log: {e}") from None
    by_cycle: dict[int, object] = {}
    params: list = []
    seen: set[bytes] = set()
    for event in log:
        try:
            if event.channel == STATE_CHANNEL:
                msg = types.lcmt_twin_state.decode(event.data)
                by_cycle[msg.cycle] = msg
            elif event.channel == PARAMS_CHANNEL:
                msg = types.lcmt_run_params.decode(event.data)
                msg.utime = 0  # the same run's parameters published twice are one
                key = msg.encode()
                if key not in seen:
                    seen.add(key)
                    params.append(msg)
        except ValueError:
            continue  # another type on that channel (its fingerprint differs): not ours
        except Exception as e:  # our fingerprint, garbled content (struct.error, UnicodeDecodeError, ...)
            log.close()
            raise TraceError(f"{log_path}: a corrupt {event.channel} message ({type(e).__name__})") from None
    log.close()
    return [by_cycle[k] for k in sorted(by_cycle)], params


def read_states(log_path: str | Path, python_dir: str | Path | None = None) -> list:
    """The decoded lcmt_twin_state messages of a log, in order, one per cycle (a repeated cycle keeps the last)."""
    states, _ = read_log(log_path, python_dir)
    if not states:
        raise TraceError(f"{log_path}: no {STATE_CHANNEL} messages")
    return states


def run_params(log_path: str | Path, params: list):
    """The one run's lcmt_run_params of a log; TraceError when the log has none or several different ones."""
    if not params:
        raise TraceError(f"{log_path}: no {PARAMS_CHANNEL} message (a log recorded before the twin published "
                         "its parameters): give the run's Ts with --ts")
    if len(params) > 1:
        raise TraceError(f"{log_path}: holds {len(params)} runs with different parameters (sim-control RESETs): "
                         "give the run's Ts with --ts, or split the log")
    return params[0]


def load_run(log_path: str | Path, ts_s: float | None = None,
             python_dir: str | Path | None = None) -> tuple[list, float, object | None]:
    """(states, Ts, params) of a log: Ts is ts_s when given (an override), else the log's TRUNK_RUN_PARAMS.
    params is None when the log has no (single) parameters message and ts_s was given."""
    states, params = read_log(log_path, python_dir)
    if not states:
        raise TraceError(f"{log_path}: no {STATE_CHANNEL} messages")
    if ts_s is not None:
        if not (math.isfinite(ts_s) and ts_s > 0):
            raise TraceError(f"--ts must be a positive number of seconds (got {ts_s})")
        return states, ts_s, params[0] if len(params) == 1 else None
    p = run_params(log_path, params)
    return states, p.ts_s, p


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


def rows_to_trace(header: list[str], rows: list[list]) -> Trace:
    cols = {h: np.asarray([r[i] for r in rows], dtype=float) for i, h in enumerate(header) if h != "phase"}
    return Trace(cols, [r[1] for r in rows])


def write_rows_csv(header: list[str], rows: list[list], out: str | Path) -> Path:
    """The rows as CSV (the reader of `sim run --trace` reads it back), through the one writer (outputs.py)."""
    with open_writing(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["nan" if isinstance(v, float) and math.isnan(v) else v for v in r])
    return Path(out)


def trace_from_lcm_log(log_path: str | Path, ts_s: float | None = None, python_dir: str | Path | None = None) -> Trace:
    """The log as a trace; ts_s None: the run's Ts from the log's parameters."""
    states, ts_s, _ = load_run(log_path, ts_s, python_dir)
    return rows_to_trace(*states_to_rows(states, ts_s))


def write_csv(log_path: str | Path, ts_s: float | None, out: str | Path, python_dir: str | Path | None = None) -> Path:
    states, ts_s, _ = load_run(log_path, ts_s, python_dir)
    return write_rows_csv(*states_to_rows(states, ts_s), out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="hil-trace", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", help="an lcm-logger file of a HIL run")
    p.add_argument("--ts", type=float, help="the run's Ts (for the reference θd); default: the log's TRUNK_RUN_PARAMS")
    p.add_argument("--lcm-types", help="folder of the generated trunk_lcm package (default: the build's)")
    p.add_argument("--csv", help="write the trace as CSV")
    p.add_argument("--plot", help="torques and angles (PNG)")
    p.add_argument("--animate", help="stick figure (GIF)")
    p.add_argument("--title", default="", help="title of the plot and the animation (default none)")
    a = p.parse_args(argv)
    types = a.lcm_types or build_tree.lcm_python_dir()
    try:
        outputs.check([("--csv", a.csv, "csv"), ("--plot", a.plot, "plot"), ("--animate", a.animate, "animation")],
                      inputs=[a.log])
        states, ts_s, params = load_run(a.log, a.ts, types)
        title = a.title or (f"HIL {params.mode}: model {params.model}, Ts {ts_s:g} s" if params is not None else "")
        header, rows = states_to_rows(states, ts_s)
        if a.csv:
            write_rows_csv(header, rows, a.csv)
            print(f"trace: {a.csv}")
        if a.plot or a.animate:
            from ..sim.run_plots import save_run_animation, save_run_plot

            tr = rows_to_trace(header, rows)
            if a.plot:
                print(f"plot: {save_run_plot(tr, a.plot, ts_s, title)}")
            if a.animate:
                print(f"animation: {save_run_animation(tr, a.animate, title)}")
    except (TraceError, LcmMissing, outputs.OutputError) as e:
        print(f"hil-trace: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"hil-trace: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
