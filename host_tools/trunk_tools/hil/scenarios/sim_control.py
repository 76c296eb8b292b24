"""The HIL session's sim-control scenario: trunk-twin under LCM sim control (--wait-sim-control) on the
session's bus, driven as a tuning script drives it (hil/sim_control.py), the firmware over CAN.

SCENARIO: {"kind": "sim_control", "name": str, "out": DIR, "fw_args": [...], "twin_args": [...],
           "start": {...}, "bad_reset": {...}, "reset": {...}, "stop_at_t_s": t, "sil_args": [...] | null,
           "timeout_s": s}
"""
from __future__ import annotations

import json
import signal
import time
from pathlib import Path

from ... import outputs
from .. import sim_control
from ..host_script import HostScript
from ..lcm_link import CONTROL_CHANNEL
from ..processes import Proc, binaries, fw_key_args, read_json
from .transition import run_sil


def run_sim_control_scenario(sc: dict, build: Path, iface: str) -> dict:
    """trunk-twin under LCM sim control (--wait-sim-control), as a tuning script drives it: a RESET the twin
    must refuse, a RESET to sc["reset"], a whole run started by START, then a second run (the firmware
    brought back by Abort + ResetFaults + Start over CAN) ended by STOP at sc["stop_at_t_s"], after a START
    there that the twin must refuse."""
    out = Path(sc["out"])
    out.mkdir(parents=True, exist_ok=True)
    bins = binaries(build)
    types = sim_control.lcm_types(build)
    timeout_s = float(sc.get("timeout_s", 120.0))
    start = sc["start"]
    result: dict = {"scenario": sc.get("name", out.name), "mode": "lockstep", "kind": "sim_control", "runs": []}
    notes: list[str] = []
    procs: list[Proc] = []
    host = None
    t_session = time.monotonic()

    def publish(command: str, **params) -> None:
        host.lc.publish(CONTROL_CHANNEL, sim_control.make_control(types, command, **params).encode())

    # Every status the twin published, in order: a short-lived state ("finished" just before "idle") may
    # arrive in the same pump as the next one, so each is looked at, not only the latest.
    seen = {"from": 0}

    def mark() -> None:
        seen["from"] = len(host.status_seen)  # what came before is no answer to what is sent next

    def await_status(what: str, pred, each=None):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and twin.alive():
            host.pump(10)
            host.read_fw_frames()
            if each is not None:
                each()
            while seen["from"] < len(host.status_seen):
                st = host.status_seen[seen["from"]]
                seen["from"] += 1
                if pred(st):
                    return st
        last = host.status_seen[-1] if host.status_seen else None
        notes.append(f"no {what} from trunk-twin within {timeout_s:g} s (last: "
                     f"{getattr(last, 'state', None)}: {getattr(last, 'message', None)})")
        return None

    def one_run(stop_at_t_s: float | None) -> bool:
        mark()
        publish("start")
        first = not result["runs"]
        # The first run: armed while the twin settles (HostScript.arm_if_ready), the START at t = 0.
        if not await_status("waiting_start", lambda st: st.state == "waiting_start",
                            each=host.arm_if_ready if first else None):
            return False
        if first:
            end = time.monotonic() + timeout_s
            while not host.start_ready() and time.monotonic() < end:
                host.pump(10)
                host.read_fw_frames()
                host.arm_if_ready()
            if not host.start_ready():
                notes.append("the firmware never armed (FW_AUTH.Armed after the host's ARM)")
                return False
            host.send_start(start)
        else:
            # The firmware ended the last run in Hold, Done or Fault: back to Idle first. The twin waits at
            # t = 0 (no SYNC: a lockstep firmware does not step), so the firmware takes these in one step,
            # in order: Abort, Arm (in Fault: for a ResetFaults), ResetFaults, Arm (in Idle), Start, each
            # authenticated one with its HOST_AUTH (its freshness the next of this boot's).
            for command in ("abort", "arm", "reset", "arm"):
                host.commander.send(command)
                time.sleep(0.05)
            host.send_start(start)
        if stop_at_t_s is not None:
            if not await_status(f"t >= {stop_at_t_s}", lambda st: st.state == "running" and st.t_s >= stop_at_t_s):
                return False
            mark()
            publish("start")  # a START during a run is refused, and the run goes on
            st = await_status("answer to a START during the run", lambda st: sim_control.answered("start", st) is False)
            if st is not None:
                result["start_during_run_answer"] = st.message
            publish("stop")
        st = await_status("end of the run", lambda st: st.state in sim_control.END_STATES)
        if st is None:
            return False
        result["runs"].append({"end_state": st.state, "end_message": st.message, "twin": read_json(out / "twin.json")})
        return True

    try:
        host = HostScript(iface, build, want_t=False)
        fw = Proc("trunk-fw", [str(bins["fw"]), "--iface", iface, "--lockstep", "--status-file",
                               str(out / "fw_status.json"), *fw_key_args(sc), *sc.get("fw_args", [])], out)
        procs.append(fw)
        time.sleep(0.2)
        twin = Proc("trunk-twin", [str(bins["twin"]), "--iface", iface, "--lockstep", "--wait-sim-control",
                                   "--result", str(out / "twin.json"), *sc.get("twin_args", [])], out)
        procs.append(twin)
        def answer(st) -> bool:
            return sim_control.answered("reset", st) is not None

        if (st := await_status("idle", lambda st: st.state == "idle")) is not None:
            result["idle_message"] = st.message
            mark()
            publish("reset", **sc["bad_reset"])
            if (st := await_status("answer to the bad RESET", answer)) is not None:
                result["bad_reset_answer"] = st.message
                mark()
                publish("reset", **sc["reset"])
                if (st := await_status("answer to the RESET", answer)) is not None:
                    result["reset_answer"] = st.message
                    if one_run(None):
                        one_run(float(sc["stop_at_t_s"]))
        result["twin_alive_at_end"] = twin.alive()  # it serves sim control until it is signalled
        result["twin_exit"] = twin.stop(signal.SIGTERM)
        host.read_fw_frames()
        result["fw_exit"] = fw.stop(signal.SIGTERM)
    finally:
        if host is not None:
            host.close()
        for p in reversed(procs):
            p.stop(signal.SIGTERM)
        result["processes"] = {p.name: {"exit": p.p.returncode, "killed": p.killed} for p in procs}
    if sc.get("sil_args") is not None:
        result["sil"] = run_sil(build, sc["sil_args"])
    result["session_wall_s"] = time.monotonic() - t_session
    result["notes"] = notes
    result["fw"] = read_json(out / "fw_status.json")
    result["fw_status_seen_by_host"] = host.fw_status_log[-20:] if host is not None else []
    result["stderr"] = {p.name: p.stderr_text()[-4000:] for p in procs}
    outputs.write_text(out / "result.json", json.dumps(result, indent=1))
    return result
