"""The HIL session's sim-control scenario: trunk-twin under LCM sim control (--wait-sim-control) on the
session's bus, driven as a tuning script drives it (trunk_tools.sim_control), the firmware over CAN."""
from __future__ import annotations

import json
import signal
import time
from pathlib import Path

from . import sim_control
from .hil_session import HostScript, Proc, read_json, binaries, run_sil


def run_sim_control_scenario(sc: dict, build: Path, iface: str) -> dict:
    """trunk-twin under LCM sim control (--wait-sim-control), as a tuning script drives it: a RESET the twin
    must refuse, a RESET to sc["reset"], a whole run started by START, then a second run (the firmware
    brought back by Abort + ResetFaults + Start over CAN) ended by STOP at sc["stop_at_t_s"]."""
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
        host.lc.publish(sim_control.CONTROL_CHANNEL, sim_control.make_control(types, command, **params).encode())

    def await_status(what: str, pred) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and twin.alive():
            host.pump(10)
            host.read_fw_frames()
            if host.twin_state is not None and pred(host.twin_state):
                return True
        notes.append(f"no {what} from trunk-twin within {timeout_s:g} s (last: "
                     f"{getattr(host.twin_state, 'state', None)}: {getattr(host.twin_state, 'message', None)})")
        return False

    def one_run(stop_at_t_s: float | None) -> bool:
        host.twin_state = None
        publish("start")
        if not await_status("waiting_start", lambda st: st.state == "waiting_start"):
            return False
        if result["runs"]:  # the firmware ended the last run in Hold, Done or Fault: back to Idle first
            for command in ("abort", "reset"):
                host.commander.send(command)
                time.sleep(0.05)
        host.commander.send("start", k_low=start["k_low"], ts=start["ts"], k_high=start["k_high"])
        if stop_at_t_s is not None:
            if not await_status(f"t >= {stop_at_t_s}", lambda st: st.state == "running" and st.t_s >= stop_at_t_s):
                return False
            publish("stop")
        if not await_status("end of the run", lambda st: st.state in sim_control.END_STATES):
            return False
        run = read_json(out / "twin.json")
        result["runs"].append({"end_state": host.twin_state.state, "end_message": host.twin_state.message,
                               "twin": run})
        return True

    try:
        host = HostScript(iface, build, want_t=False)
        fw = Proc("trunk-fw", [str(bins["fw"]), "--iface", iface, "--lockstep", "--status-file",
                               str(out / "fw_status.json"), *sc.get("fw_args", [])], out)
        procs.append(fw)
        time.sleep(0.2)
        twin = Proc("trunk-twin", [str(bins["twin"]), "--iface", iface, "--lockstep", "--wait-sim-control",
                                   "--result", str(out / "twin.json"), *sc.get("twin_args", [])], out)
        procs.append(twin)
        if await_status("idle", lambda st: st.state == "idle"):
            result["idle_message"] = host.twin_state.message
            host.twin_state = None
            publish("reset", **sc["bad_reset"])
            if await_status("answer to the bad RESET", lambda st: sim_control.answered("reset", st) is not None):
                result["bad_reset_answer"] = host.twin_state.message
                host.twin_state = None
                publish("reset", **sc["reset"])
                if await_status("answer to the RESET", lambda st: sim_control.answered("reset", st) is not None):
                    result["reset_answer"] = host.twin_state.message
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
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return result
