"""The HIL suite: trunk-fw and trunk-twin as two processes on a SocketCAN bus (native vcan, or the micro-VM
booted ONCE for all scenarios here), started by the host's START over CAN, with candump and trunk-lcm-record.

Scenarios (one session): lockstep model A K_low 200 Ts 0.15 against SIL on the same machine; trunk-fw
killed mid-transition; trunk-twin killed mid-transition; a real-time run; the twin under LCM sim control
(a refused RESET, a RESET to model B and its run, a second run ended by STOP). The lockstep and the
real-time runs are `./trunk hil` itself, run natively on the session's kernel bus as a user would: lockstep
where vcan0 already exists and is up (the session made it: `./trunk hil` makes its own in a private
namespace, whose /sys/class/net still lists this one), real time in a fresh network namespace without
vcan0; plus the one-line refusal where the interface asked for is missing; the README's
ecosystem tools (cantools, can_logconvert, lcm-logplayer) on the recording. The checks are independent of
the numbers the code gives today: bit equality with SIL, frame counts against cycle counts, the drive's
timeout against its configured cycles, the firmware's documented fault bits.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

from trunk_tools import build_tree
from trunk_tools.hil import cli as hil
from trunk_tools.hil import vm as vm_mod
from trunk_tools.protocol.decode import FrameDecoder
from trunk_tools.bus.log import convert, read_log
from trunk_tools.protocol.candump_log import read_candump
from trunk_tools.hil.trace import load_run, trace_from_lcm_log
from trunk_tools.export.mcap_export import export_mcap
from trunk_tools.sim import trunk_sim
from trunk_tools.faults import matrix as fault_matrix
from trunk_tools.hil import fault_matrix as hil_matrix

import ecosystem
import ecosystem_live

START = {"k_low": 200.0, "ts": 0.15, "k_high": 5000.0}
SHORT = ["--settle", "0.5", "--hold", "1.0"]
ATTACK_SHORT = ["--settle", "1.0", "--hold", "0.5"]  # the attacks take a few hundred cycles of the settling
RT_SHORT = ["--settle", "0.5", "--hold", "0.3"]  # real time in the VM runs 60x slower: 2000 cycles, 2 min
DRIVE_TIMEOUT_CYCLES = 5  # trunk-twin's default --drive-timeout-cycles
PERIOD_S = 0.001
SILENCE_MS = 3000
SIM_RESET = {"model": "B", "ts_s": 0.15, "kd_Nms_rad": 10.0, "settle_s": 0.5, "hold_s": 1.0}  # = SHORT
# A hidden robot (issue 22): link masses, ground, discs, drive lag and encoder offset all off model.md's.
HIDDEN_ROBOT = {"masses": [25, 25, 20, 15], "contact-stiffness": 15000, "disc-stiffness-scale": 0.9,
                "hip-drive-tau": 0.002, "hip-encoder-offset": 0.003}
STAND_IN_NOISE = "noise:hip_encoder:rad=0.002@-0.5"
RUN_SUBDIR = "run"  # `./trunk hil --record` of a scenario that runs the command itself
# The HIL fault slice: rows of reactions.json's matrix (the shorter run of SHORT) through the fault gateway.
FAULT_DOC = {**fault_matrix.load(), "transition": [*fault_matrix.load()["transition"], *SHORT]}
FAULT_SLICE = [("corrupt:HIP_FB:bits=1", "swing"),  # HIP_FB has no CRC: the alive counter and plausibility
               ("stuck:hip_encoder", "swing"),      # a plant fault played by the twin's drive node
               ("silent:HIP", "swing"),             # the twin's drive (and its SYNC) stops: the watchdogs
               ("silent:WINCH", "swing"),           # the hip loop intact: back to four legs under the PD
               ("busoff:FW", "swing")]              # the firmware lost: the drive's own quick stop
FAULT_CASES = [c for c in fault_matrix.cases(FAULT_DOC) if (c.fault, c.onset) in FAULT_SLICE]


def trunk_hil(build_dir: Path, *args: str) -> list[str]:
    """`./trunk hil` as the session's kernel runs it (the trunk script's command)."""
    return [sys.executable, "-m", "trunk_tools.hil", "--build", str(build_dir), "--transport", "native", *args]


@pytest.fixture(scope="module")
def session(build_dir):
    for exe in (build_tree.trunk_fw(build_dir), build_tree.trunk_twin(build_dir)):
        if not exe.is_file():
            pytest.fail(f"{exe} is missing: build first (./trunk setup)")
    try:
        transport, why = hil.choose_transport("auto")
    except hil.NoBus as e:
        pytest.skip(f"no SocketCAN bus here: {e}")
    scale = hil.VM_TIME_SCALE if transport == "vm" else 1.0
    # TRUNK_HIL_SESSION_DIR=DIR keeps the session's outputs in DIR; a session already complete there is not run
    # again (for changing the assertions without half an hour of the VM).
    kept = os.environ.get("TRUNK_HIL_SESSION_DIR")
    root = Path(kept) if kept else Path(tempfile.mkdtemp(prefix="trunk-hil-test-"))
    root.mkdir(parents=True, exist_ok=True)
    fw_args = ["--silence-ms", str(SILENCE_MS)]
    (root / "hidden.json").write_text(json.dumps(HIDDEN_ROBOT))
    scenarios = [
        # A stand-in physical trunk: the twin plays a robot the firmware does not know, its encoder noisy.
        {"name": "stand_in", "kind": "command", "timeout_s": 400,
         "cmd": trunk_hil(build_dir, "--record", f"{{out}}/{RUN_SUBDIR}", "--json", "--model", "A", "--kp", "200",
                          "--ts", "0.15", *SHORT, "--robot-file", str(root / "hidden.json"),
                          "--fault", STAND_IN_NOISE)},
        # ./trunk hil as root, the session's vcan0 up: its own vcan0 in a private namespace, SIL compared there.
        {"name": "lockstep", "kind": "command", "timeout_s": 400,
         "cmd": trunk_hil(build_dir, "--record", f"{{out}}/{RUN_SUBDIR}", "--json", "--model", "A", "--kp", "200",
                          "--ts", "0.15")},
        {"name": "fw_stop", "mode": "lockstep", "twin_args": ["--model", "A", "--ts", "0.15", "--wait-ms", "300", *SHORT],
         "fw_args": fw_args, "kill": {"node": "fw", "at_t_s": 0.1}},
        {"name": "twin_stop", "mode": "lockstep", "twin_args": ["--model", "A", "--ts", "0.15", *SHORT],
         "fw_args": fw_args, "kill": {"node": "twin", "at_t_s": 0.1, "after_s": SILENCE_MS / 1000 + 2.0}},
        # ./trunk hil in a fresh network namespace: no vcan0 there, though /sys/class/net lists the session's.
        {"name": "realtime", "kind": "command", "timeout_s": 400,
         "cmd": ["unshare", "-n", *trunk_hil(build_dir, "--realtime", "--time-scale", str(scale), "--record",
                                            f"{{out}}/{RUN_SUBDIR}", "--json", "--model", "A", "--kp", "200", "--ts",
                                            "0.15", *RT_SHORT)]},
        # A namespace without the interface asked for: one line, exit 2, before anything starts. As root: the
        # refusal is the same for every user, and an ordinary user cannot read a checkout made with mode 0700
        # (mktemp -d); the refusals that depend on the user are tested on the bus plan (test_hil_link.py).
        {"name": "no_bus", "kind": "command", "timeout_s": 120,
         "cmd": ["unshare", "-n", *trunk_hil(build_dir, "--iface", "vcan7", "--model", "A", "--kp", "200",
                                             "--ts", "0.15")]},
        {"name": "socketcan_tests", "kind": "command",
         "cmd": [str(build_dir / "firmware/hal/trunk_fw_hal_test"), "--gtest_filter=*Vcan0*",
                 "--gtest_output=json:{out}/gtest.json"]},
        # Issue 20's attacks while the twin settles (hil/attacks.py), then the operator's run, then its own Arm and
        # Start replayed; an arming window of 50 cycles for the lapsed-arming attack.
        {"name": "attacks", "mode": "lockstep", "twin_args": ["--model", "A", "--ts", "0.15", *ATTACK_SHORT],
         "fw_args": [*fw_args, "--arm-window-s", "0.05"], "attacks": True,
         "sil_args": ["--model", "A", "--kp", "200", "--ts", "0.15", *ATTACK_SHORT]},
        {"name": "sim_control", "kind": "sim_control", "twin_args": ["--model", "A", "--ts", "0.3"],
         "fw_args": fw_args, "bad_reset": {"ts_s": 0.1234}, "reset": SIM_RESET, "stop_at_t_s": 0.05,
         "sil_args": ["--model", "B", "--kp", "200", "--ts", "0.15", "--kd", "10", *SHORT]},
        # The README's live-bus tools (candump, canbusload, can_logger, cantools monitor, can_player, canplayer)
        # on a short lockstep run on the session's vcan0, then its replays.
        {"name": "ecosystem_live", "kind": "command", "timeout_s": 900,
         "cmd": [sys.executable, str(ecosystem.HERE / "ecosystem_live.py"), "{out}", "--build", str(build_dir),
                 "--iface", "vcan0", *(["--rmem-default", str(8 << 20)] if transport == "vm" else [])]},
    ]
    scenarios += [hil_matrix.scenario(FAULT_DOC, c, root / f"fault_{i}", f"fault_{i}") for i, c in enumerate(FAULT_CASES)]
    for sc in scenarios:
        sc.setdefault("timeout_s", 240)
        sc.update(out=str(root / sc["name"]), start=START, record=True)
    spec = {"build": str(build_dir), "iface": "vcan0", "summary": str(root / "summary.json"), "scenarios": scenarios}
    # The whole boot: generous, since the machine may be shared (each scenario has its own timeout too).
    # With a reaper: a test run killed outright (SIGKILL) takes the VM down too; SIGTERM unwinds (conftest).
    if kept and (root / "facts.json").is_file():
        facts = json.loads((root / "facts.json").read_text())
    else:
        reaper = vm_mod.Reaper()
        try:
            facts = hil.run_session(spec, root / "spec.json", transport, 2700.0, root / "console.log", reaper)
        finally:
            reaper.close()
        if kept:
            (root / "facts.json").write_text(json.dumps(facts))
    results = {}
    for sc in scenarios:
        try:
            results[sc["name"]] = json.loads((Path(sc["out"]) / "result.json").read_text())
            if f"{{out}}/{RUN_SUBDIR}" in sc.get("cmd", []):  # ./trunk hil's own record: the run's result
                results[sc["name"] + "_cmd"] = cmd = results[sc["name"]]
                results[sc["name"]] = None
                results[sc["name"]] = json.loads((Path(sc["out"]) / RUN_SUBDIR / "result.json").read_text())
        except (OSError, ValueError):
            console = (root / "console.log").read_text()[-3000:] if (root / "console.log").exists() else ""
            if results.get(sc["name"], 0) is None:
                console = f"exit {cmd.get('exit')}: {cmd.get('stderr', '')[-3000:]} {cmd.get('error', '')}"
            pytest.fail(f"scenario {sc['name']} left no result (session exit {facts['exit']}):\n{console}")
    print(f"\nHIL session via {transport}: {facts['wall_s']:.1f} s for {len(scenarios)} scenarios")
    rt = (results["realtime"].get("twin") or {}).get("cycle_time_us")
    if rt:
        print(f"real time at scale {scale:g}: cycle p50 {rt['p50']:.0f} us, p99 {rt['p99']:.0f} us, max {rt['max']:.0f} us")
    yield {"transport": transport, "root": root, "results": results, "facts": facts}
    if not kept:
        shutil.rmtree(root, ignore_errors=True)


def out_dir(session, name) -> Path:
    d = session["root"] / name
    return d / RUN_SUBDIR if (d / RUN_SUBDIR).is_dir() else d


def decoded_candump(path: Path):
    dec = FrameDecoder()
    return [(f, dec.decode(f.can_id, f.data)) for f in read_candump(path)]


# ---- lockstep == SIL ---------------------------------------------------------------------------------------

def test_lockstep_hil_equals_sil_bit_for_bit(session):
    r = session["results"]["lockstep"]
    twin, sil = r["twin"], r["sil"]
    assert twin["hil_ok"], twin["hil_failure"]
    assert twin["trajectory_sha256"] == sil["trajectory_sha256"]
    assert twin["outcome"] == sil["outcome"] == "success"
    assert twin["cycles"] == sil["cycles"] and twin["steps"] == sil["steps"]
    assert twin["peak_hip_torque_Nm"] == sil["peak_hip_torque_Nm"]
    assert twin["lockstep_timeouts"] == 0 and twin["missing_frames"] == 0 and twin["late_frames"] == 0
    assert r["fw"]["state"] == sil["firmware_state"] and r["fw"]["fault_flags"] == 0
    assert r["fw"]["rx"]["rejected"] == 0 and r["fw"]["loop"]["silent_steps"] == 0


def test_hil_json_extends_the_sim_run_object(session):
    r = session["results"]["lockstep"]
    out = hil.compose(r, session["transport"], "test", session["facts"])
    assert set(r["sil"]) <= set(out)
    for key in ("transport", "cycles", "late_frames", "missing_frames", "cycle_jitter_us", "bus_load_percent"):
        assert key in out
    assert out["equals_sil"] is True and out["transport"] == session["transport"]
    assert {"p50", "p99", "max"} <= set(out["cycle_jitter_us"])
    assert 0.0 < out["bus_load_percent"] <= 60.0  # the DBC's worst case holds it at 60 %


def test_monitor_decodes_what_candump_recorded(session):
    r = session["results"]["lockstep"]
    frames = decoded_candump(out_dir(session, "lockstep") / "candump.log")
    assert frames and all(d.name is not None and d.error is None for _, d in frames)
    names = [d.name for _, d in frames]
    # One SYNC and one HIP_FB per cycle; the firmware answered each with both commands, all passing E2E.
    assert names.count("SYNC") == r["twin"]["cycles"] == names.count("HIP_FB")
    for name in ("HIP_CMD", "WINCH_CMD"):
        ds = [d for d in (d for _, d in frames) if d.name == name]
        assert len(ds) >= r["twin"]["cycles"] and all(d.e2e.accepted for d in ds)
    # The host's Arm, then its START, each followed by its HOST_AUTH.
    cmds = [(k, d) for k, (_, d) in enumerate(frames) if d.name == "HOST_CMD"]
    assert [d.signals["Command"] for _, d in cmds] == ["Arm", "Start"] and all(d.e2e.accepted for _, d in cmds)
    host = [(k, d.name) for k, (_, d) in enumerate(frames) if d.name in ("HOST_CMD", "HOST_AUTH")]
    assert [name for _, name in host] == ["HOST_CMD", "HOST_AUTH"] * 2
    start = cmds[1][1]
    assert start.signals["KLow"] == pytest.approx(200.0) and start.signals["Ts"] == pytest.approx(0.15)
    # The first FW_STATUS after the START's HOST_AUTH (the firmware decides then) says Running.
    i = host[3][0]
    status = next(d for d in names[i:] if d == "FW_STATUS")
    assert status == "FW_STATUS"
    first = next(d for _, d in frames[i:] if d.name == "FW_STATUS")
    assert first.signals["State"] == "Running" and first.signals["CmdResult"] == "Accepted"


def test_recorders_produce_readable_logs(session, build_dir, tmp_path):
    r = session["results"]["lockstep"]
    d = out_dir(session, "lockstep")
    # candump's log reads with python-can too, and converts to the Vector formats.
    n = len(read_log(d / "candump.log"))
    assert n == len(read_candump(d / "candump.log")) > 0
    for suffix in (".blf", ".asc"):
        assert convert(d / "candump.log", tmp_path / f"bus{suffix}") == n
        assert len(read_log(tmp_path / f"bus{suffix}")) == n
    # The twin published one state per cycle; the recorder's log holds them all (none lost to a backlog),
    # the last at the run's end.
    assert r["twin"]["lcm_states_published"] == r["twin"]["cycles"] and r["twin"]["lcm_publish_failures"] == 0
    # Ts comes from the log itself (TRUNK_RUN_PARAMS), as `hil-trace` reads it without --ts.
    _, ts_s, params = load_run(d / "lcm.log", None, build_tree.lcm_python_dir(build_dir))
    assert (ts_s, params.model, params.mode, params.n_links) == (0.15, "A", "lockstep", 4)
    tr = trace_from_lcm_log(d / "lcm.log", None, build_tree.lcm_python_dir(build_dir))
    assert len(tr.t) == r["twin"]["cycles"], r.get("udp_drops")
    assert tr.t[-1] == pytest.approx(r["twin"]["t_end_s"])
    # The recording as MCAP: every CAN frame and every LCM message on its topic.
    mcap = export_mcap(tmp_path / "run.mcap", recording=d, lcm_types_dir=build_tree.lcm_python_dir(build_dir))
    assert sum(v for k, v in mcap["topics"].items() if k.startswith("/can/")) == n
    assert mcap["topics"]["/lcm/TRUNK_TWIN_STATE"] == r["twin"]["cycles"] and mcap["topics"]["/can/FW_STATUS"] > 0
    assert mcap["topics"]["/lcm/TRUNK_RUN_PARAMS"] == 2 and mcap["topics"]["/lcm/TRUNK_RUN_RESULT"] == 1
    assert (d / "result.json").is_file() and (d / "twin.json").is_file()
    # Every process of the scenario ended on its signal, none had to be killed: a recorder that outlives
    # its scenario loses its log's tail and takes the CPU from the next one.
    procs = session["results"]["lockstep"]["processes"]
    assert set(procs) == {"candump", "lcm-record", "trunk-fw", "trunk-twin"}
    assert all(not p["killed"] and p["exit"] == 0 for p in procs.values()), procs


# ---- faults ------------------------------------------------------------------------------------------------

def test_firmware_stopped_mid_transition_drive_falls_back_to_its_damping_and_run_fails_reported(session, build_dir):
    r = session["results"]["fw_stop"]
    twin = r["twin"]
    # Asked for at t = 0.1 s; the host sees the twin's time over LCM, late by a loaded VM's stall: it must
    # still fall inside the transition (0 .. 2·Ts), which is what this scenario is about.
    assert r["killed"]["node"] == "fw" and 0.1 <= r["killed"]["at_twin_t_s"] < 2 * 0.15
    assert not [n for n in r["notes"] if "hang" in n]
    assert r["twin_exit"] == 1 and twin["hil_ok"] is False and twin["hil_failure"]
    assert twin["drive_zero_torque_t_s"] is not None and twin["last_command_t_s"] is not None
    # Zero torque within the drive's timeout of the last command (counted at SYNCs: one cycle of slack).
    lag = twin["drive_zero_torque_t_s"] - twin["last_command_t_s"]
    assert 0 < lag <= (DRIVE_TIMEOUT_CYCLES + 1) * PERIOD_S + 1e-9
    tr = trace_from_lcm_log(out_dir(session, "fw_stop") / "lcm.log", 0.15, build_tree.lcm_python_dir(build_dir))
    # From then on the drive applies no command, only its own quick-stop damping (-D w, at most its 1 400 N.m).
    after = tr["hip_torque_Nm"][tr.t > twin["drive_zero_torque_t_s"] + 1e-9]
    assert len(after) > 0 and all(abs(x) <= 1400.0 + 1e-6 for x in after)
    # The run went on to its end (the robot on the drive's damping), it did not hang.
    assert twin["outcome"] != "running"


def test_every_attack_is_refused_the_robot_stays_idle_and_the_operators_run_is_sils(session):
    # A START without Arm, without its authenticator, a forged MAC, a second host's key, a START after the
    # arming lapsed, a recording of another boot; after the run, the operator's own Arm and Start replayed.
    from trunk_tools.hil.attacks import ATTACKS, REPLAY_SAME_BOOT
    r = session["results"]["attacks"]
    got = [(a["attack"], a["result"]) for a in r["attacks"]]
    assert got == [*ATTACKS, REPLAY_SAME_BOOT], r["attacks"]
    for a in r["attacks"][:-1]:
        assert a["state"] == "Idle" and a["armed"] is False, a  # refused, nothing applied, nothing armed
    # The replay after the run moved nothing either: the firmware in Hold, or in Fault once the twin, its run
    # over, stopped sending (the sensors' silence watchdog), never Running again, not armed.
    assert r["attacks"][-1]["state"] in ("Hold", "Fault") and r["attacks"][-1]["armed"] is False
    twin, sil = r["twin"], r["sil"]
    assert twin["hil_ok"], twin["hil_failure"]
    assert twin["trajectory_sha256"] == sil["trajectory_sha256"] and twin["outcome"] == "success"
    auth = r["fw"]["auth"]
    assert auth["failed"] == 3 and auth["stale"] >= 1 and auth["missing"] >= 1 and auth["test_key"] is True


def test_twin_stopped_firmware_enters_fault_and_says_so(session):
    r = session["results"]["twin_stop"]
    assert r["killed"]["node"] == "twin"
    fw = r["fw"]
    assert fw["state"] == "Fault" and fw["fault_flags"] & 0x1  # bit 0: SYNC timeout (DBC comment)
    frames = decoded_candump(out_dir(session, "twin_stop") / "candump.log")
    # After the robot's last SYNC: FW_STATUS State Fault with the SYNC-timeout bit, and HB_FW Fault = 1.
    last_sync = max(i for i, (_, d) in enumerate(frames) if d.name == "SYNC")
    tail = [d for _, d in frames[last_sync:]]
    assert any(d.name == "FW_STATUS" and d.signals["State"] == "Fault" and int(d.raw["FaultFlags"]) & 1 for d in tail)
    assert any(d.name == "HB_FW" and d.raw["Fault"] == 1 for d in tail)
    assert any(d.name == "EMCY_FW" and int(d.raw["ErrorCode"]) == 0x8130 for d in tail)  # heartbeat timeout


# ---- the firmware's SocketCAN port on a kernel bus ------------------------------------------------------

def test_socketcan_port_tests_pass_on_the_kernel_bus(session):
    """The C++ tests of SocketCanPort that need vcan0 (skipped on a kernel without CAN) run in the session."""
    r = session["results"]["socketcan_tests"]
    assert r["exit"] == 0, r.get("stdout", "")[-2000:] + r.get("error", "")
    report = json.loads((out_dir(session, "socketcan_tests") / "gtest.json").read_text())
    cases = [t for suite in report["testsuites"] for t in suite["testsuite"]]
    assert len(cases) >= 4 and report["failures"] == 0
    assert all(t["result"] == "COMPLETED" for t in cases), [t["name"] for t in cases if t["result"] != "COMPLETED"]


# ---- LCM sim control -----------------------------------------------------------------------------------

def test_sim_control_resets_runs_and_stops_the_twin(session):
    r = session["results"]["sim_control"]
    assert not r["notes"], r["notes"]
    assert r["idle_message"].startswith("waiting for sim control")
    # A RESET the twin cannot take is refused with its reason, and changes nothing.
    assert r["bad_reset_answer"].startswith("RESET refused") and "multiple of 0.001" in r["bad_reset_answer"]
    assert r["reset_answer"].startswith("reset: model B, Ts 0.15")
    run1, run2 = r["runs"]
    # Run 1 has the RESET's parameters (the twin started as model A, Ts 0.3) and is the SIL run of them.
    t1, sil = run1["twin"], r["sil"]
    assert run1["end_state"] == "finished" and t1["hil_ok"], t1["hil_failure"]
    assert t1["params"]["model"] == "B" and t1["params"]["ts"] == 0.15 and t1["params"]["kd"] == 10.0
    assert t1["trajectory_sha256"] == sil["trajectory_sha256"] and t1["cycles"] == sil["cycles"]
    # Run 2: the firmware, brought back by Abort + ResetFaults, took the second START; STOP ended the run.
    t2 = run2["twin"]
    assert run2["end_state"] == "stopped" and t2["stopped"] and not t2["hil_ok"]
    assert t2["firmware_state"] == "Running"
    assert r["start_during_run_answer"] == "sim control START ignored during a run"
    assert 0.05 <= t2["t_end_s"] < 8 * SIM_RESET["ts_s"]
    # Between runs the twin served sim control; it ended on its signal.
    assert r["twin_alive_at_end"]
    assert all(not p["killed"] for p in r["processes"].values()), r["processes"]


# ---- real time ---------------------------------------------------------------------------------------------

def test_realtime_gives_the_sil_outcome_and_reports_timing(session, build_dir):
    r = session["results"]["realtime"]
    twin = r["twin"]
    sil = trunk_sim.run(build_dir, ["--model", "A", "--kp", "200", "--ts", "0.15", *RT_SHORT])
    assert twin["hil_ok"], twin["hil_failure"]
    assert twin["outcome"] == sil["outcome"] == "success"
    assert twin["cycles"] == sil["cycles"]
    for key in ("cycle_time_us", "cycle_jitter_us", "firmware_response_us"):
        assert twin[key]["count"] > 0 and twin[key]["p50"] <= twin[key]["p99"] <= twin[key]["max"]
    # The wall period is the scaled control period.
    period_us = 1000.0 * twin["time_scale"]
    assert twin["cycle_time_us"]["p50"] == pytest.approx(period_us, rel=0.2)
    assert twin["missing_frames"] >= 0 and twin["late_frames"] >= 0
    fw = r["fw"]
    assert fw["loop"]["ticks"] > 0
    if fw["state"] == "Fault":
        # Only the watchdogs may fault a real-time run, and only if the timing really broke their window
        # (10 cycles): the firmware's own tick came that late, or the twin's cycles did.
        window_us = 10 * period_us
        assert fw["fault_flags"] & ~0xF == 0, fw["fault_flags"]
        assert fw["loop"]["tick_late_us"]["max"] >= window_us or twin["cycle_time_us"]["max"] >= window_us


# ---- the ecosystem's tools on the recorded run (README "With the ecosystem's tools") ---------------------

def test_cantools_decode_and_plot_the_recording(session, tmp_path):
    log = out_dir(session, "lockstep") / "candump.log"
    n = len(ecosystem.frames(log))
    r = ecosystem.run([ecosystem.VENV_BIN / "cantools", "decode", "--single-line", ecosystem.DBC], stdin=log)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == n and all(" :: " in line for line in lines)
    assert any(":: HIP_FB(Angle: " in line for line in lines) and any(":: HOST_CMD(" in line for line in lines)
    png = tmp_path / "hip.png"
    r = ecosystem.run([ecosystem.VENV_BIN / "cantools", "plot", ecosystem.DBC, "HIP_FB.Angle", "HIP_CMD.TorqueCmd",
                       "-o", png], stdin=log, MPLBACKEND="Agg")
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_can_logconvert_and_lcm_logplayer_on_the_recording(session, tmp_path):
    import lcm

    log = out_dir(session, "lockstep") / "candump.log"
    blf = tmp_path / "bus.blf"
    r = ecosystem.run([ecosystem.VENV_BIN / "can_logconvert", log, blf])
    assert r.returncode == 0, r.stderr
    assert ecosystem.frames(blf) == ecosystem.frames(log)
    # lcm-logplayer publishes the twin's log; LCM's file provider writes what it publishes (no network).
    src = out_dir(session, "lockstep") / "lcm.log"
    played = tmp_path / "played.lcm"
    r = ecosystem.run([ecosystem.VENV_BIN / "lcm-logplayer", "-s", "1000", "-l", f"file://{played}?mode=w", src])
    assert r.returncode == 0, r.stderr
    events = lambda p: [(e.channel, e.data) for e in lcm.EventLog(str(p), "r")]
    original = events(src)
    assert original and events(played) == original


# ---- the ecosystem's tools on the live bus (README "With the ecosystem's tools", the session's vcan0) --------

def live(session) -> tuple[dict, Path]:
    r = session["results"]["ecosystem_live"]
    d = session["root"] / "ecosystem_live"
    assert r["exit"] == 0, (r.get("stdout", "") + r.get("stderr", "") + r.get("error", ""))[-3000:]
    facts = json.loads((d / "ecosystem.json").read_text())
    assert facts["run"]["hil_ok"], facts["run"]
    for tool in ("can_logger", "canbusload", "cantools_monitor", "candump_replay", "candump_canplayer"):
        assert facts[tool]["exit"] == 0 and not facts[tool]["killed"], (tool, facts[tool])
    return facts, d


def per_id(frames: list[tuple[int, bytes]]) -> dict[int, list[bytes]]:
    out: dict[int, list[bytes]] = {}
    for can_id, data in frames:
        out.setdefault(can_id, []).append(data)
    return out


def test_candump_and_can_logger_record_every_frame_of_the_live_run(session):
    facts, d = live(session)
    print(f"\necosystem_live: {session['results']['ecosystem_live']['session_wall_s']:.1f} s in the session "
          f"(tools up {facts['wall_s']['tools_up']:.1f} s, run done {facts['wall_s']['run']:.1f} s)")
    cycles = facts["run"]["cycles"]
    dumped = ecosystem.frames(d / "bus_run" / "candump.log")
    # The same frames, each node's in its order (two nodes' frames sent at once on the two CPUs may reach two
    # sockets interleaved differently, so the whole sequence is compared per identifier).
    assert facts["can_logger_connected"] and per_id(ecosystem.frames(d / "can_logger.log")) == per_id(dumped)
    # One SYNC and one HIP_FB per cycle of the twin, both commands answering each (frame counts = cycles).
    dec = FrameDecoder()
    names = [dec.decode(i, data).name for i, data in dumped]
    assert names.count("SYNC") == names.count("HIP_FB") == names.count("WINCH_FB") == cycles == 650
    assert names.count("HIP_CMD") >= cycles and names.count("WINCH_CMD") >= cycles
    assert names.count("HOST_CMD") == 2 and names.count("HOST_AUTH") == 2  # the Arm and the START, signed


def test_canbusload_counts_the_run_and_its_load_is_within_the_dbcs(session):
    from trunk_can_protocol import dbc as dbc_mod
    from trunk_tools.hil.host_script import session_db
    from trunk_tools.protocol import bus_load
    from trunk_tools.protocol.frame_bits import frame_bits

    facts, d = live(session)
    db = session_db()
    bitrate = dbc_mod.bitrate_bps(db)
    assert facts["bitrate_bps"] == bitrate
    rows = [line.split() for line in (d / "canbusload.txt").read_text().splitlines() if line.strip()]
    assert rows and all(r[0] == f"vcan0@{bitrate}" and r[4].endswith("%") for r in rows), rows[:3]
    frames = sum(int(r[1]) for r in rows)
    bits = sum(int(r[2]) for r in rows)
    dumped = ecosystem.frames(d / "bus_run" / "candump.log")
    assert frames == len(dumped)
    # canbusload -e counts each frame's exact stuffed length, as frame_bits does from the same bytes.
    assert bits == sum(frame_bits(i, data) for i, data in dumped)
    # The run's bits per 1 ms control cycle, as a load at the nominal rate: at most the DBC's worst case
    # (58.7 %), at least the frames every cycle carries, unstuffed.
    every_cycle = [m for m in db.messages if dbc_mod.timing(db, m).send_type == "Cyclic"
                   and dbc_mod.timing(db, m).worst_case_period_ms == 1]
    floor_bits = sum(bus_load.STANDARD_FRAME_FIXED_BITS + 8 * m.length for m in every_cycle)
    nominal = 100.0 * bits / (facts["run"]["cycles"] * PERIOD_S * bitrate)
    assert 100.0 * floor_bits / (PERIOD_S * bitrate) <= nominal <= bus_load.compute(db).total_percent
    # Each second's figure is that second's bits at the bit rate (whole percent).
    assert all(abs(int(r[4].rstrip("%")) - 100.0 * int(r[2]) / bitrate) <= 1.0 for r in rows)


def test_cantools_monitor_shows_the_live_run_decoded(session):
    facts, d = live(session)
    assert facts["monitor_up"]
    screen = ecosystem_live.screen((d / "monitor.tty").read_bytes(), *facts["monitor_size"])
    dumped = ecosystem.frames(d / "bus_run" / "candump.log")
    assert screen[0] == f"Received: {len(dumped)}, Discarded: 0, Errors: 0", screen[:3]
    # Each message's block shows its last frame's signals, decoded as cantools decodes the recording.
    import cantools
    db = cantools.database.load_file(str(ecosystem.DBC))
    lines = [line.strip() for line in screen]
    for name, signal, unit in (("SYNC", "SyncCounter", ""), ("HIP_FB", "Angle", " rad"), ("FW_STATUS", "State", "")):
        msg = db.get_message_by_name(name)
        last = db.decode_message(msg.frame_id, [data for i, data in dumped if i == msg.frame_id][-1])
        block = lines[next(k for k, line in enumerate(lines) if line.endswith(f"{name}(")):]
        shown = next(line for line in block if line.startswith(f"{signal}:"))
        assert shown.rstrip(",") == f"{signal}: {last[signal]}{unit}", (name, shown)


def test_can_player_and_canplayer_replay_the_recording_onto_the_bus(session):
    facts, d = live(session)
    assert facts["can_player"]["exit"] == 0 and facts["canplayer"]["exit"] == 0, facts
    recorded = ecosystem.frames(d / "can_logger.log")[:ecosystem_live.REPLAY_FRAMES]
    assert len(recorded) == ecosystem_live.REPLAY_FRAMES
    assert ecosystem.frames(d / "replay.log") == recorded  # python-can's replay of its head, frame for frame
    assert ecosystem.frames(d / "canplayer.log") == ecosystem.frames(d / "bus_run" / "candump.log")  # can-utils'


# ---- ./trunk hil natively on a kernel with SocketCAN ---------------------------------------------------

def hil_json(session, name) -> dict:
    cmd = session["results"][f"{name}_cmd"]
    assert cmd["exit"] == 0, cmd.get("stderr", "")[-3000:]
    return json.loads(cmd["stdout"])


def test_trunk_hil_as_root_beside_an_existing_vcan0_makes_its_own_and_equals_sil(session):
    """The issue's case: vcan0 made and up before, `./trunk hil` as root (a private namespace, where the
    existing vcan0 is not, though /sys/class/net lists it)."""
    out = hil_json(session, "lockstep")
    assert (out["transport"], out["bus_namespace"], out["iface"], out["lcm_isolated"]) == ("native", "private",
                                                                                         "vcan0", True)
    assert out["hil_ok"], out.get("hil_failure")
    assert out["equals_sil"] is True and out["trajectory_sha256"] == out["sil_trajectory_sha256"]


def test_trunk_hil_plays_a_stand_in_physical_trunk_from_a_robot_file(session):
    """`./trunk hil --robot-file hidden.json --fault noise:hip_encoder:...`: the twin is the hidden robot (its
    mass), the firmware only its own configuration, and the run is the SIL run of the same robot and fault."""
    out = hil_json(session, "stand_in")
    assert out["hil_ok"], out.get("hil_failure")
    assert out["total_mass_kg"] == pytest.approx(45 + sum(HIDDEN_ROBOT["masses"]) + 5)
    assert out["equals_sil"] is True and out["trajectory_sha256"] == out["sil_trajectory_sha256"]
    assert out["trajectory_sha256"] != hil_json(session, "lockstep")["trajectory_sha256"]
    assert (out_dir(session, "stand_in") / "candump.log").stat().st_size > 0


def test_trunk_hil_where_no_vcan0_exists_runs_real_time_on_its_own(session):
    out = hil_json(session, "realtime")
    assert (out["transport"], out["bus_namespace"], out["lcm_isolated"]) == ("native", "private", True)
    assert out["hil_ok"], out.get("hil_failure")


def test_trunk_hil_without_the_interface_asked_for_is_one_line_and_exit_2(session):
    r = session["results"]["no_bus"]
    assert r["exit"] == 2, r
    lines = r["stderr"].strip().splitlines()
    assert lines == ["trunk hil: error: no interface vcan7 here (ip link show vcan7); a vcan: sudo modprobe vcan && "
                     "sudo ip link add dev vcan7 type vcan && sudo ip link set vcan7 up"]


# ---- faults through the gateway ----------------------------------------------------------------------------

@pytest.mark.parametrize("i", range(len(FAULT_SLICE)))
def test_hil_fault_reacts_as_specified_and_as_in_sil(session, build_dir, i):
    case = FAULT_CASES[i]
    r = session["results"][f"fault_{i}"]
    res = hil.compose(r, session["transport"], "", {"wall_s": 0.0})
    assert res["hil_ok"], res["hil_failure"]
    assert res["lockstep_turns"] and res["lockstep_timeouts"] == 0
    baseline = trunk_sim.run(build_dir, FAULT_DOC["transition"])
    row = fault_matrix.judge(case, res, baseline)
    sil = fault_matrix.judge(case, trunk_sim.run(build_dir, [*FAULT_DOC["transition"], "--fault", case.spec]), baseline)
    # As the README's table says: a safe-state fault latches one of its flags within its time, ends in Fault.
    assert case.reaction == "safe_state"
    assert row.as_specified, row.why
    assert row.final_state == "Fault" and set(row.detected_flag.split("+")) & set(case.flags)
    assert 0.0 <= row.detected_ms <= case.max_detect_ms
    # The fault reaction of the fault's class, and where it left the robot: as in SIL.
    assert r["fw"]["state"] == "Fault" and r["fw"]["fault_flags"] != 0
    assert (row.fault_class, row.fault_reaction, row.drive_state, row.end_posture) == \
        (sil.fault_class, sil.fault_reaction, sil.drive_state, sil.end_posture)
    assert row.fault_reaction == ("return_to_four_legs" if case.fault_class == "hip_intact" else "drive_quick_stop")
    # The same verdict as SIL for the same fault (same reaction, same first flag, both as specified).
    assert (row.reaction, row.detected_flag, row.as_specified) == (sil.reaction, sil.detected_flag, sil.as_specified)
    # What was injected and when: the fault acted from its onset on.
    injected = [f for f in res["faults_injected"] if f["spec"] == case.spec]
    assert len(injected) == 1 and injected[0]["count"] > 0
    assert injected[0]["first_applied_t_s"] >= case.onset_s - 1e-9
    # The recordings carry it: both sides of the gateway recorded, the twin's side with the turn frames.
    out = out_dir(session, f"fault_{i}")
    twin_side, fw_side = read_candump(out / "candump.log"), read_candump(out / "candump_fw.log")
    assert sum(f.can_id == 0x7F0 for f in twin_side) >= 2 * res["cycles"] - 2
    hip_fb = [f for f in fw_side if f.can_id == 0x182]
    if case.fault.startswith("silent:HIP"):  # the firmware's bus has no HIP_FB after the onset
        assert len(hip_fb) < sum(f.can_id == 0x182 for f in twin_side)
