"""One SIL run from Python, with the command line's names: `run(model="A", kp=200, ts=0.15)` is
`./trunk sim run --model A --kp 200 --ts 0.15`. Re-exported as trunk_tools.run, trunk_tools.RunResult.

The run is trunk-sim's (the same program, so the same parameters give the same trajectory, bit for bit,
and the same checks): a parameter it refuses raises ValueError with its message, word for word.
"""
from __future__ import annotations

import contextlib
import json
import numbers
import os
import subprocess
import tempfile
from pathlib import Path
from typing import Sequence

from ..outputs import check as check_outputs
from ..outputs import writing
from . import trunk_sim
from .run_plots import RunAnimation, default_title, run_animation, run_figure
from .trace import Trace, read_trace

ERROR_PREFIX = "trunk-sim: error: "


class RunResult:
    """One run's result: every key of `trunk-sim run --json` as an attribute (`outcome`, `success`,
    `failure_detail`, `t_failure_s`, `peak_hip_torque_Nm`, `peak_hip_torque_t_s`, `peak_trunk_torque_Nm`,
    `static`, `t_upright_s`, `t_end_s`, `steps`, `cycles`, `wall_s`, `total_mass_kg`,
    `settled_vertical_force_N`, `trajectory_sha256`, `firmware_state`, `firmware_faults`,
    `firmware_rx_rejected`, `params`), JSON's null as None; `trace` the time series (a Trace: numpy arrays
    by column, `trace.to_dataframe()` with pandas) or None when run without one; `json` the dict,
    `json_text` the document as trunk-sim printed it."""

    def __init__(self, data: dict, trace: Trace | None = None, json_text: str | None = None):
        self.__dict__["json"] = data
        self.__dict__["trace"] = trace
        self.__dict__["json_text"] = json_text if json_text is not None else json.dumps(data)

    def __getattr__(self, name: str):
        data = self.__dict__.get("json", {})
        if name in data:
            return data[name]
        raise AttributeError(f"RunResult has no attribute '{name}' (the run's JSON keys: {', '.join(data)})")

    def __setattr__(self, name, value):
        raise AttributeError("RunResult is read-only")

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self.json))

    def __repr__(self) -> str:
        p = self.json.get("params", {})
        return (f"RunResult(outcome={self.json.get('outcome')!r}, model={p.get('model')!r}, k_low={p.get('k_low')!r}, "
                f"ts={p.get('ts')!r}, peak_hip_torque_Nm={self.json.get('peak_hip_torque_Nm')!r}, "
                f"trace={'%d rows' % len(self.trace) if self.trace is not None else None})")

    def summary(self) -> str:
        """What `./trunk sim run` prints without --json."""
        j = self.json
        detail = f" ({j['failure_detail']} at t = {j['t_failure_s']:g} s)" if j.get("failure_detail") else ""
        up = f", upright at t = {j['t_upright_s']:g} s" if j.get("t_upright_s") is not None else ""
        return (f"outcome {j['outcome']}{detail}\n"
                f"peak hip torque {j['peak_hip_torque_Nm']:g} N·m at t = {j['peak_hip_torque_t_s']:g} s\n"
                f"{'static' if j['static'] else 'dynamic'} transition{up}, t_end {j['t_end_s']:g} s, {j['steps']} physics "
                f"steps, {j['cycles']} cycles, wall {j['wall_s']:.3g} s\n"
                f"trajectory_sha256 {j['trajectory_sha256']}")


def _value(option: str, v) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    if isinstance(v, numbers.Real) and not isinstance(v, bool):
        return repr(float(v)) if not isinstance(v, numbers.Integral) else str(int(v))
    if isinstance(v, Sequence) and not isinstance(v, (str, bytes)):
        return ",".join(_value(option, x) for x in v)
    raise ValueError(f"{option}: {v!r} is not a number or text")


def cli_args(**params) -> list[str]:
    """`trunk-sim run` options from keyword arguments with the command line's names (kp -> --kp,
    control_hz -> --control-hz); None leaves an option out (trunk-sim's default), True sets a flag."""
    args: list[str] = []
    for name, v in params.items():
        if v is None or v is False:
            continue
        option = "--" + name.replace("_", "-")
        if v is True:
            args.append(option)
        else:
            args += [option, _value(option, v)]
    return args


def run_args(args: list[str], trace: bool | str | Path = True, build: Path | str | None = None,
             timeout_s: float | None = None, can_log: str | Path | None = None) -> RunResult:
    """`trunk-sim run ARGS` (the command line's options as a list). trace: True for the time series in
    the result, a path to also keep its CSV there, False for none. can_log: a path for the run's CAN
    frames (candump -L, python-can's CanutilsLogReader), there only once the run succeeded. ValueError with trunk-sim's message
    for parameters it refuses; trunk_sim.TrunkSimError (a RuntimeError) when the program is missing or
    the run itself fails."""
    exe = trunk_sim.executable(build)
    with contextlib.ExitStack() as stack:
        csv = None
        if trace is True:
            csv = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="trunk-run-"))) / "trace.csv"
        elif trace:  # the one writer: the trace appears only when the run succeeded and wrote it whole
            check_outputs([("trace", trace, "csv")])
            csv = stack.enter_context(writing(trace))
        if can_log is not None:
            check_outputs([("can_log", can_log, "candump")])
            cmd_log = ["--can-log", str(stack.enter_context(writing(can_log)))]
        else:
            cmd_log = []
        cmd = [str(exe), "run", *args, "--json"] + (["--trace", str(csv)] if csv is not None else []) + cmd_log
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        if proc.returncode == 2:
            lines = proc.stderr.strip().splitlines() or [f"trunk-sim refused the parameters: {' '.join(args)}"]
            msg = lines[-1]
            raise ValueError(msg[len(ERROR_PREFIX):] if msg.startswith(ERROR_PREFIX) else msg)
        if proc.returncode != 0:
            raise trunk_sim.TrunkSimError(proc.stderr.strip() or f"trunk-sim exited with {proc.returncode}")
        text = proc.stdout.strip()
        return RunResult(json.loads(text), read_trace(csv) if csv is not None else None, text)


def run(model: str | None = None, kp: float | None = None, ts: float | None = None, *,
        k_high: float | None = None, kd: float | None = None, tension_tau: float | None = None,
        hip_torque_limit: float | None = None, links: Sequence[float] | None = None,
        masses: Sequence[float] | None = None, head_mass: float | None = None, point_mass_links: bool = False,
        support: str | None = None, keep_support: bool = False, friction: str | None = None,
        contact_integration: str | None = None, settle: float | None = None, hold: float | None = None,
        pitch_limit_deg: float | None = None, upright_fraction: float | None = None,
        no_stop_at_failure: bool = False, dt: float | None = None, dt_support: float | None = None,
        control_hz: float | None = None, robot_file: str | Path | None = None,
        disc_stiffness_scale: float | None = None, contact_stiffness: float | None = None,
        contact_damping: float | None = None, friction_coefficient: float | None = None,
        hip_drive_delay: float | None = None, hip_drive_tau: float | None = None,
        hip_torque_scale: float | None = None, hip_encoder_offset: float | None = None,
        can_log: str | Path | None = None, trace: bool | str | Path = True, build: Path | str | None = None,
        timeout_s: float | None = None) -> RunResult:
    """One SIL transition: the firmware core and the Bullet twin over the in-memory CAN bus.

    Every parameter is `./trunk sim run`'s option of the same name (see `./trunk sim run --help`), in the
    same units (s, N·m/rad, N·m·s/rad, N·m, kg, m, Hz); None keeps trunk-sim's default. model: "A", "B",
    "C" or "rigid" (default A), or `links` (lengths in m from the hip) for a trunk of your own. kp: K_low,
    required unless the trunk is rigid. ts: the transition time Ts, required.

    robot_file: a robot that is not the model's (a JSON object of these options' names with dashes,
    `./trunk sim run --help`); a parameter also given here wins. The physical parameters (disc_stiffness_scale,
    contact_stiffness, ..., hip_encoder_offset) and their defaults, units and ranges: trunk_tools.robot_parameters().
    can_log: write the run's CAN frames there (candump -L).

    trace: True (default) to return the time series as result.trace, a path to keep its CSV there too,
    False for none (a little quicker). Raises ValueError with trunk-sim's message when it refuses a
    parameter (e.g. ts=0.1505: "--ts: 0.1505 is not a multiple of 0.001 s ...")."""
    args = cli_args(model=model, kp=kp, ts=ts, k_high=k_high, kd=kd, tension_tau=tension_tau,
                    hip_torque_limit=hip_torque_limit, links=links, masses=masses, head_mass=head_mass,
                    point_mass_links=point_mass_links, support=support, keep_support=keep_support, friction=friction,
                    contact_integration=contact_integration, settle=settle, hold=hold, pitch_limit_deg=pitch_limit_deg,
                    upright_fraction=upright_fraction, no_stop_at_failure=no_stop_at_failure, dt=dt,
                    dt_support=dt_support, control_hz=control_hz, robot_file=robot_file,
                    disc_stiffness_scale=disc_stiffness_scale, contact_stiffness=contact_stiffness,
                    contact_damping=contact_damping, friction_coefficient=friction_coefficient,
                    hip_drive_delay=hip_drive_delay, hip_drive_tau=hip_drive_tau, hip_torque_scale=hip_torque_scale,
                    hip_encoder_offset=hip_encoder_offset)
    return run_args(args, trace=trace, build=build, timeout_s=timeout_s, can_log=can_log)


def _trace_of(result: RunResult) -> Trace:
    if result.trace is None:
        raise ValueError("this result has no trace: run it with trace=True")
    return result.trace


def plot_run(result: RunResult, title: str | None = None):
    """The run's figure (a matplotlib Figure, through pyplot): hip angle and torque, trunk pitch and
    head height, trunk joint angles, torques and Kp(t), with t = 0, Ts, the outcome (the fall's instant
    and point, or when the trunk came upright) marked. See sim/run_plots.py."""
    return run_figure(_trace_of(result), result.params["ts"], title or default_title(result.json), result.json)


def animate_run(result: RunResult, title: str | None = None, fps: int = 25) -> RunAnimation:
    """The robot as a stick figure through the run (RunAnimation: .figure, .animation, .save(path))."""
    return run_animation(_trace_of(result), title or default_title(result.json), fps)
