"""Sim control of a running trunk-twin over LCM: reset it with parameters, start a run, stop it.

Commands go on TRUNK_SIM_CONTROL; the twin's answer is read from its session state (TRUNK_HIL_STATUS).

    python -m trunk_tools.hil.sim_control reset --model B --ts 0.2 --kd 10
    python -m trunk_tools.hil.sim_control start | stop | status [--timeout S] [--json] [--lcm-url URL]

The twin must run with --wait-sim-control (it idles between runs). A RESET rebuilds the twin at t = -settle
with the given parameters (those not given keep their values) and is answered "reset: ..." or "RESET
refused: ..."; START begins a run (settling, then t = 0 at the host's START over CAN, see can-command);
STOP ends the run in progress. The firmware's parameters never travel here: they go over CAN.
Exit status: 0 the twin acted on it, 1 it refused, 3 no answer within --timeout, 2 bad options or no LCM.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import build_tree
from .lcm_link import CONTROL_CHANNEL, STATUS_CHANNEL, LcmMissing, import_types

MODELS = ("A", "B", "C", "rigid")
SUPPORTS = ("arm+ground", "arm", "ground", "trunk", "both", "none")
RUN_STATES = ("settling", "waiting_start", "running")  # what the status says while a run is in progress
END_STATES = ("finished", "failed", "stopped")


class SimControlError(ValueError):
    """A sim-control request that cannot be sent (bad parameter, no generated types)."""


@dataclass
class TwinStatus:
    state: str
    message: str


def lcm_types(build: Path):
    """The generated Python LCM types (trunk_lcm) of the build."""
    try:
        return import_types(build_tree.lcm_python_dir(build))
    except LcmMissing as e:
        raise SimControlError(str(e)) from None


def _positive(name: str, v: float | None, allow_zero: bool = False) -> float:
    if v is None:
        return math.nan  # the twin keeps its value
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise SimControlError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {v!r}")
    return float(v)


def make_control(types, command: str, model: str | None = None, support: str | None = None,
                 ts_s: float | None = None, kd_Nms_rad: float | None = None, tension_tau_s: float | None = None,
                 settle_s: float | None = None, hold_s: float | None = None, head_mass_kg: float | None = None):
    """An lcmt_sim_control; RESET parameters not given are NaN / "" (the twin keeps them)."""
    codes = {"reset": types.lcmt_sim_control.RESET, "start": types.lcmt_sim_control.START,
             "stop": types.lcmt_sim_control.STOP}
    if command not in codes:
        raise SimControlError(f"unknown sim-control command {command!r} (reset, start, stop)")
    params = (model, support, ts_s, kd_Nms_rad, tension_tau_s, settle_s, hold_s, head_mass_kg)
    if command != "reset" and any(p is not None for p in params):
        raise SimControlError(f"{command} takes no parameters (they belong to reset)")
    if model is not None and model not in MODELS:
        raise SimControlError(f"unknown model {model!r} (one of {', '.join(MODELS)})")
    if support is not None and support not in SUPPORTS:
        raise SimControlError(f"unknown support {support!r} (one of {', '.join(SUPPORTS)})")
    m = types.lcmt_sim_control()
    m.utime = int(time.time() * 1e6)
    m.command = codes[command]
    m.model = model or ""
    m.support = support or ""
    m.ts_s = _positive("ts", ts_s)
    m.kd_Nms_rad = _positive("kd", kd_Nms_rad, allow_zero=True)
    m.tension_tau_s = _positive("tension-tau", tension_tau_s, allow_zero=True)
    m.settle_s = _positive("settle", settle_s, allow_zero=True)
    m.hold_s = _positive("hold", hold_s, allow_zero=True)
    m.head_mass_kg = _positive("head-mass", head_mass_kg, allow_zero=True)
    return m


def answered(command: str, st: TwinStatus) -> bool | None:
    """True: the twin acted on the command; False: it refused; None: this status is no answer (yet)."""
    if command == "reset":
        if st.message.startswith("RESET refused"):
            return False
        if st.message.startswith("sim control RESET ignored"):
            return False
        return True if st.message.startswith("reset:") else None
    if command == "start":
        if st.message.startswith("sim control START ignored"):
            return False  # a run is already in progress
        return True if st.state in RUN_STATES else None
    if command == "stop":
        if st.state == "idle":
            return False  # no run in progress: nothing was stopped
        return True if st.state in END_STATES else None
    return True


class SimController:
    """The host's side of sim control: publishes commands, follows the twin's status."""

    def __init__(self, lc, types):
        self.lc = lc
        self.types = types
        self.seen: list[TwinStatus] = []  # all, in order: a short-lived state may come with the next one
        self._sub = lc.subscribe(STATUS_CHANNEL, self._on_status)

    @property
    def status(self) -> TwinStatus | None:
        """The latest status."""
        return self.seen[-1] if self.seen else None

    def _on_status(self, channel: str, data: bytes) -> None:
        m = self.types.lcmt_hil_status.decode(data)
        self.seen.append(TwinStatus(m.state, m.message))

    def pump(self, timeout_ms: int = 10) -> None:
        self.lc.handle_timeout(timeout_ms)
        while self.lc.handle_timeout(0) > 0:
            pass

    def send(self, command: str, **params: Any) -> None:
        self.lc.publish(CONTROL_CHANNEL, make_control(self.types, command, **params).encode())

    def request(self, command: str, timeout_s: float, **params: Any) -> tuple[bool | None, TwinStatus | None]:
        """Sends the command and waits for the status that answers it: (verdict, that status)."""
        i0 = i = len(self.seen)
        self.send(command, **params)
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.pump(20)
            for st in self.seen[i:]:
                verdict = answered(command, st)
                if verdict is not None:
                    return verdict, st
            i = len(self.seen)
        return None, (self.status if len(self.seen) > i0 else None)  # the last status since the command

    def close(self) -> None:
        self.lc.unsubscribe(self._sub)


def main(argv: list[str] | None = None) -> int:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--lcm-url", default=None, help="LCM provider (default: LCM_DEFAULT_URL or LCM's own)")
    common.add_argument("--build", type=Path, default=build_tree.build_dir(), help="build directory (generated LCM types)")
    common.add_argument("--timeout", type=float, default=2.0, help="wait this long for the twin's answer (default 2 s)")
    common.add_argument("--json", action="store_true", help="print the answer as JSON")
    p = argparse.ArgumentParser(prog="sim-control", description=__doc__.split("\n")[0],
                                epilog="The twin must run with --wait-sim-control. Exit status: 0 done, 1 refused, "
                                       "3 no answer, 2 bad options or no LCM.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("reset", parents=[common],
                       help="rebuild the twin with these parameters (the others keep their values)")
    r.add_argument("--model", choices=MODELS, help="trunk preset")
    r.add_argument("--support", choices=SUPPORTS, help="what touches the ground (model.md)")
    r.add_argument("--ts", type=float, help="transition time Ts [s] (a multiple of 1 ms)")
    r.add_argument("--kd", type=float, help="trunk joint damping Kd [N.m.s/rad]")
    r.add_argument("--tension-tau", type=float, help="winch first-order lag [s]")
    r.add_argument("--settle", type=float, help="settling time before t = 0 [s]")
    r.add_argument("--hold", type=float, help="time after 8 Ts the run goes on [s]")
    r.add_argument("--head-mass", type=float, help="head mass [kg]")
    sub.add_parser("start", parents=[common],
                   help="begin a run (the twin settles, then waits for the host's START over CAN)")
    sub.add_parser("stop", parents=[common], help="end the run in progress (reported as stopped)")
    sub.add_parser("status", parents=[common], help="print the twin's session state")
    a = p.parse_args(argv)
    if not (a.timeout > 0 and math.isfinite(a.timeout)):
        p.error(f"--timeout must be > 0, got {a.timeout}")
    params = {}
    if a.command == "reset":
        params = {"model": a.model, "support": a.support, "ts_s": a.ts, "kd_Nms_rad": a.kd,
                  "tension_tau_s": a.tension_tau, "settle_s": a.settle, "hold_s": a.hold, "head_mass_kg": a.head_mass}
    try:
        types = lcm_types(a.build)
        if a.command != "status":
            make_control(types, a.command, **params)  # refuse bad parameters before touching the network
        import lcm

        lc = lcm.LCM(a.lcm_url) if a.lcm_url else lcm.LCM()
    except (SimControlError, RuntimeError) as e:
        print(f"sim-control: error: {e}", file=sys.stderr)
        return 2
    ctl = SimController(lc, types)
    try:
        if a.command == "status":
            end = time.monotonic() + a.timeout
            while ctl.status is None and time.monotonic() < end:
                ctl.pump(20)
            verdict, st = (True if ctl.status else None), ctl.status
        else:
            verdict, st = ctl.request(a.command, a.timeout, **params)
    finally:
        ctl.close()
    if verdict is None:
        seen = f" (last status: {st.state}: {st.message})" if st else " (no status seen: is trunk-twin running?)"
        print(f"sim-control: no answer to {a.command} within {a.timeout:g} s{seen}", file=sys.stderr)
        return 3
    if a.json:
        print(json.dumps({"command": a.command, "accepted": verdict, "state": st.state, "message": st.message}))
    else:
        print(f"{a.command}: {'done' if verdict else 'refused'}; twin {st.state}" + (f": {st.message}" if st.message else ""))
    return 0 if verdict else 1


if __name__ == "__main__":
    sys.exit(main())
