"""The HIL transition scenario: the recorders (candump, trunk-lcm-record), trunk-fw, the host script and
trunk-twin on the session's bus; the transition started with a HOST_CMD over CAN when the twin waits at
t = 0; the scenario's fault applied (a node killed mid-transition); everything torn down whatever
happens. Writes OUT/result.json (the twin's JSON, the firmware's summary, the host's view, the measured
bus load), OUT/candump.log and OUT/lcm.log when recorded, and the nodes' stderr.

SCENARIO: {"name": str, "out": DIR, "mode": "lockstep"|"realtime", "twin_args": [...], "fw_args": [...],
           "start": {"k_low": .., "ts": .., "k_high": ..}, "record": bool, "sil_args": [...] | null,
           "kill": null | {"node": "fw"|"twin", "at_t_s": t, "after_s": s}, "timeout_s": s,
           "faults": [SPEC, ...] (optional), "twin_iface": "vcan1" (with faults),
           "attacks": bool (optional: hil/attacks.py's attacks while the twin settles, a replay after the run)}

With faults (lockstep or real time): the fault gateway (trunk-fault-gateway) joins the firmware's bus
(iface) to the twin's (twin_iface), where the twin, the host and the recorders are; candump.log records the
twin's bus, candump_fw.log the firmware's; the gateway's record (gateway.json: faults_injected, the
firmware's fault events) goes into result.json. In lockstep the three nodes go by turn frames
(--lockstep-turns; hal/lockstep_turn.hpp).
"""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

from trunk_can_protocol import dbc as dbc_mod

from ... import outputs
from ...protocol.candump_log import CandumpError, measured_load, read_candump
from ...sim import trunk_sim
from ..attacks import Attacker, RecordingBus, operator_frames, replay_same_boot
from ..host_script import HostScript, session_db
from ..processes import Proc, binaries, fw_key_args, read_json, udp_counters, wait_drained
from ..progress import StatusReporter, say
from ..vcan import candump_buffer_args
from ..vm import EMULATED_ENV

# The twin's wait for a cycle's commands in lockstep (trunk-twin --wait-ms), chosen here only. Natively the
# twin's own 500 ms tells a dead firmware. Under software emulation a loaded machine stalls a node for more
# than that (over 500 ms measured in the micro-VM with two builds beside it). A turn frame (faulted
# lockstep) is never faulted itself: waiting long for it only rides out a stalled machine.
EMULATED_LOCKSTEP_WAIT_MS = 5000
TURNS_LOCKSTEP_WAIT_MS = 10000


def lockstep_wait_ms(*, turns: bool, emulated: bool) -> int | None:
    """The --wait-ms to give the twin, or None for its native default."""
    if turns:
        return TURNS_LOCKSTEP_WAIT_MS
    return EMULATED_LOCKSTEP_WAIT_MS if emulated else None


def run_transition_scenario(sc: dict, build: Path, iface: str) -> dict:
    out = Path(sc["out"])
    out.mkdir(parents=True, exist_ok=True)
    bins = binaries(build)
    mode = sc.get("mode", "lockstep")
    record = sc.get("record", True)
    kill = sc.get("kill")
    timeout_s = float(sc.get("timeout_s", 120.0))
    start = sc["start"]
    faults = list(sc.get("faults") or [])
    fw_iface = iface
    twin_iface = sc.get("twin_iface", "vcan1") if faults else iface
    procs: list[Proc] = []
    host = None
    t_session = time.monotonic()
    result: dict = {"scenario": sc.get("name", out.name), "mode": mode}
    udp_before = udp_counters()
    notes: list[str] = []
    try:
        if record:
            procs.append(Proc("candump", ["candump", "-L", *candump_buffer_args(), twin_iface], out,
                              stdout=out / "candump.log"))
            if faults:
                procs.append(Proc("candump-fw", ["candump", "-L", *candump_buffer_args(), fw_iface], out,
                                  stdout=out / "candump_fw.log"))
            # Not lcm-logger: its 30-message queue drops a backlog silently (tests/test_lcm_record.py).
            procs.append(Proc("lcm-record", [str(bins["lcm_record"]), str(out / "lcm.log")], out))
        t_host = time.monotonic()
        host = HostScript(twin_iface, build, want_t=kill is not None, time_scale=time_scale_of(sc.get("fw_args", [])))
        result["host_init_s"] = time.monotonic() - t_host
        attacker = Attacker(host, start) if sc.get("attacks") else None
        if attacker is not None:
            host.commander.bus = RecordingBus(host.commander.bus)
        turns = ["--lockstep-turns"] if faults and mode == "lockstep" else []
        twin_turn_args = list(turns)
        wait_ms = lockstep_wait_ms(turns=bool(turns), emulated=bool(os.environ.get(EMULATED_ENV)))
        # A scenario that sets its own wait (the dead-firmware one) keeps it.
        if mode == "lockstep" and wait_ms is not None and "--wait-ms" not in sc.get("twin_args", []):
            twin_turn_args += ["--wait-ms", str(wait_ms)]
        fault_args = [a for f in faults for a in ("--fault", f)]
        gateway = None
        if faults:
            gateway = Proc("trunk-fault-gateway", [str(bins["gateway"]), "--fw-iface", fw_iface, "--twin-iface",
                                                   twin_iface, "--result", str(out / "gateway.json"),
                                                   *gateway_args(sc.get("twin_args", [])), *fault_args], out)
            procs.append(gateway)
        fw = Proc("trunk-fw", [str(bins["fw"]), "--iface", fw_iface, *(turns or [f"--{mode}"]), "--status-file",
                               str(out / "fw_status.json"), *fw_key_args(sc), *sc.get("fw_args", [])], out)
        procs.append(fw)
        time.sleep(0.2)  # recorders, the gateway and the firmware up before the robot
        twin = Proc("trunk-twin", [str(bins["twin"]), "--iface", twin_iface, f"--{mode}", *twin_turn_args, "--result",
                                   str(out / "twin.json"), *fault_args, *sc.get("twin_args", [])], out)
        procs.append(twin)
        started = False
        attacks_end = 0
        killed_at = None
        reporter = StatusReporter(result["scenario"])
        deadline = time.monotonic() + timeout_s
        while twin.alive():
            if time.monotonic() > deadline:
                notes.append(f"trunk-twin still running after {timeout_s:g} s: killed (hang)")
                twin.send_signal(signal.SIGKILL)
                break
            host.pump(10)
            host.read_fw_frames()
            if not started and attacker is not None and not attacker.done:
                attacker.step()  # the attacks first, while the twin settles; the operator arms after them
                if attacker.done:
                    attacks_end = len(host.commander.bus.sent)
            elif not started:
                host.arm_if_ready()  # while the twin settles: the START's time stays the twin's t = 0
            st = host.latest_status
            reporter.update(st)
            if not started and st is not None and st.state == "waiting_start" and host.start_ready():
                result["host_arm_sent_unix_s"] = host.arm_sent_unix_s
                result["host_start_sent_unix_s"] = host.send_start(start)
                started = True
                say(f"{result['scenario']}: START sent over CAN (K_low {start['k_low']:g}, Ts {start['ts']:g} s)")
            if kill and killed_at is None and host.twin_t_s is not None and host.twin_t_s >= kill["at_t_s"]:
                victim = fw if kill["node"] == "fw" else twin
                victim.send_signal(signal.SIGKILL)
                killed_at = host.twin_t_s
                result["killed"] = {"node": kill["node"], "at_twin_t_s": killed_at}
                if kill["node"] == "twin":
                    break
            if not fw.alive() and (not kill or kill["node"] != "fw"):
                notes.append("trunk-fw ended by itself")
                break
        twin.p.wait(timeout=10)
        result["twin_exit"] = twin.p.returncode
        if kill and kill["node"] == "twin":
            # The robot is gone: give the firmware's watchdogs their time, watching its frames.
            end = time.monotonic() + float(kill.get("after_s", 3.0))
            while time.monotonic() < end:
                host.read_fw_frames()
                time.sleep(0.02)
        host.read_fw_frames()
        if attacker is not None:
            result["attacks"] = attacker.results
            if started and fw.alive():  # the operator's own Arm and Start of this boot, replayed
                result["attacks"].append(replay_same_boot(host, operator_frames(host.commander, attacks_end)))
        result["fw_exit"] = fw.stop(signal.SIGTERM) if fw.alive() else fw.p.returncode
        if not started:
            notes.append("no START was sent: " + ("the firmware never armed (FW_AUTH.Armed after the host's ARM)"
                                                  if st is not None and st.state == "waiting_start" else
                                                  "the twin never reported waiting_start"))
    finally:
        if host is not None:
            host.close()
        if record:
            # Both recorders may lag behind under emulation: let their logs stop growing first.
            wait_drained(out / "candump.log")
            if faults:
                wait_drained(out / "candump_fw.log")
            wait_drained(out / "lcm.log.part")  # the recorder renames it to lcm.log when it ends
        for p in reversed(procs):
            p.stop(signal.SIGINT if p.name in ("candump", "candump-fw", "lcm-record") else signal.SIGTERM)
        # How each process ended: a recorder killed after its grace time may have lost its buffered tail.
        result["processes"] = {p.name: {"exit": p.p.returncode, "killed": p.killed} for p in procs}
        udp_after = udp_counters()
        result["udp_drops"] = {k: udp_after[k] - udp_before.get(k, 0) for k in udp_after if k != "InDatagrams"}
    if sc.get("sil_args") is not None:
        result["sil"] = run_sil(build, sc["sil_args"])
    result["session_wall_s"] = time.monotonic() - t_session
    result["notes"] = notes
    result["twin"] = read_json(out / "twin.json")
    result["fw"] = read_json(out / "fw_status.json")
    if faults:
        result["gateway"] = read_json(out / "gateway.json")
        if result["gateway"] is None:
            notes.append("trunk-fault-gateway wrote no record")
    result["fw_status_seen_by_host"] = host.fw_status_log[-20:] if host is not None else []
    result["stderr"] = {p.name: p.stderr_text()[-4000:] for p in procs}
    if record and (out / "candump.log").is_file():
        result["bus"] = bus_figures(out / "candump.log", result["twin"])
    outputs.write_text(out / "result.json", json.dumps(result, indent=1))
    return result


def time_scale_of(fw_args: list[str]) -> float:
    """The firmware's --time-scale (a real-time run in the emulated machine), else 1."""
    return float(fw_args[fw_args.index("--time-scale") + 1]) if "--time-scale" in fw_args else 1.0


def gateway_args(twin_args: list[str]) -> list[str]:
    """The twin's clock options the gateway needs to know the time of a cycle (control rate, settling)."""
    out = []
    for opt in ("--control-hz", "--settle"):
        if opt in twin_args:
            out += [opt, twin_args[twin_args.index(opt) + 1]]
    return out


def run_sil(build: Path, args: list[str]) -> dict:
    """The SIL run of the same parameters on this machine (trunk-sim), for the lockstep comparison."""
    try:
        return trunk_sim.run(build, args)
    except trunk_sim.TrunkSimError as e:
        return {"error": str(e)}


def bus_figures(candump: Path, twin: dict | None) -> dict:
    try:
        frames = read_candump(candump)
    except CandumpError as e:
        return {"error": str(e)}
    if not frames:
        return {"frames": 0}
    bitrate_bps = dbc_mod.bitrate_bps(session_db())
    wall = measured_load(frames)
    fig = {"frames": wall.frames, "bits": wall.bits, "log_span_s": wall.duration_s,
           "load_wall_percent": wall.percent(bitrate_bps)}
    if twin and twin.get("cycles"):
        sim_s = twin["cycles"] * twin["params"]["control_period_us"] * 1e-6
        fig["load_nominal_percent"] = 100.0 * wall.bits / (sim_s * bitrate_bps)
    return fig
