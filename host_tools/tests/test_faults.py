"""Faults: the vocabulary parsed alike in Python and C++, the fault matrix against the specified
reactions (a slice of it; ./trunk faults runs it all), the README's table generated from the same data."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from trunk_tools import build_tree
from trunk_tools.faults import matrix, spec

ROOT = Path(__file__).resolve().parents[2]

SPECS = [
    ("drop:SYNC:burst=1@0.1", True), ("drop:HIP_FB:p=0.5,seed=3@0+0.05", True), ("delay:all:ms=2@-0.5", True),
    ("corrupt:0x202:bits=2@0", True), ("replay:WINCH_FB:age_ms=20@0.2", True), ("dlc:HIP_FB:dlc=7@0", True),
    ("babble:0x001:load=0.5@0", True), ("busoff:FW@0+0.01", True), ("silent:POSTURE@1", True),
    ("stuck:hip_encoder@0", True), ("offset:hip_encoder:rad=-0.1@0", True), ("noise:hip_encoder:rad=0.01@0", True),
    ("nan:hip_encoder@0", True), ("saturate:hip_drive:Nm=100@0", True), ("fault:hip_drive@0", True),
    ("stuck:tension@0", True), ("drift:tension:N_per_s=50@0", True), ("dropout:tension@0", True),
    ("jam:winch@-0.5", True), ("snap:string@0.3", True), ("stuck:posture@0", True),
    ("drop:HIP_FB", False), ("explode:SYNC@0", False), ("drop:NOPE@0", False), ("drop:0x800@0", False),
    ("drop:SYNC:p=2@0", False), ("drop:SYNC:p=0.5,burst=1@0", False), ("delay:SYNC@0", False),
    ("stuck:hip_drive@0", False), ("silent:ROBOT@0", False), ("babble:all@0", False), ("drop:SYNC@x", False),
    ("drop:SYNC@0+0", False), ("drop:SYNC@nan", False), ("noise:hip_encoder@0", False),
    ("corrupt:HIP_CMD:bits=65@0", False), ("drop:SYNC:ms=3@0", False), ("saturate:hip_drive:Nm=-5@0", False),
    ("attack:no-auth@-0.5", True), ("attack:wrong-key@0.9", True), ("attack:replay-same-boot@0.05", True),
    ("attack:replay-same-boot@0", False), ("attack:forged-mac@0+1", False), ("attack:guess@0", False),
    ("attack:no-arm:p=1@0", False),
]


def trunk_sim() -> Path:
    exe = build_tree.trunk_sim(ROOT / "build")
    if not exe.exists():
        pytest.skip("trunk-sim is not built")
    return exe


@pytest.mark.parametrize("text,valid", SPECS)
def test_python_and_cpp_parsers_agree(text, valid):
    if valid:
        assert spec.parse(text).text == text
    else:
        with pytest.raises(spec.FaultSpecError) as e:
            spec.parse(text)
        assert "\n" not in str(e.value) and str(e.value).startswith("fault '")
    proc = subprocess.run([str(trunk_sim()), "run", "--model", "rigid", "--ts", "0.05", "--settle", "0.2",
                           "--hold", "0", "--fault", text, "--json"], capture_output=True, text=True)
    if valid:
        assert proc.returncode == 0, proc.stderr
        doc = json.loads(proc.stdout)
        assert [f["spec"] for f in doc["faults_injected"]] == [text]
    else:
        assert proc.returncode == 2 and proc.stdout == ""
        assert len(proc.stderr.strip().splitlines()) == 1 and "fault '" in proc.stderr


EDGES = json.loads((ROOT / "sim" / "faults" / "fault_spec_edges.json").read_text())["cases"]


@pytest.mark.parametrize("case", EDGES, ids=[c["spec"] for c in EDGES])
def test_every_parameters_range_holds_at_both_edges_as_in_the_cpp_parser(case):
    # The same list is held against the C++ parser by FaultSpec.EveryParametersRangeHoldsAtBothEdges...
    if case["valid"]:
        assert spec.parse(case["spec"]).text == case["spec"]
    else:
        with pytest.raises(spec.FaultSpecError):
            spec.parse(case["spec"])


def test_scenario_files_list_several_and_bad_ones_are_one_line(tmp_path):
    good = tmp_path / "s.json"
    good.write_text(json.dumps({"faults": ["drop:SYNC:burst=1@0.1", "stuck:posture@0"]}))
    assert [f.kind for f in spec.read_file(good)] == ["drop", "stuck"]
    for content in ("nope", '{"faults": [1]}', "[]", '{"faults": "drop:SYNC@0"}'):
        bad = tmp_path / "b.json"
        bad.write_text(content)
        with pytest.raises(spec.FaultSpecError) as e:
            spec.read_file(bad)
        assert "\n" not in str(e.value)
    proc = subprocess.run([str(trunk_sim()), "run", "--model", "A", "--kp", "200", "--ts", "0.15",
                           "--fault-file", str(good), "--json"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    injected = {f["spec"]: f for f in doc["faults_injected"]}
    assert injected["drop:SYNC:burst=1@0.1"]["count"] == 1
    assert injected["drop:SYNC:burst=1@0.1"]["first_applied_t_s"] == pytest.approx(0.1)
    assert doc["outcome"] == "success" and doc["firmware_fault_events"] == []  # one SYNC is ridden through


def run_faults(*args: str) -> subprocess.CompletedProcess:
    trunk_sim()
    env_path = f"{ROOT / 'host_tools'}:{ROOT / 'can_protocol' / 'python'}"
    return subprocess.run([sys.executable, "-m", "trunk_tools.fault_campaign", "--build", str(ROOT / "build"), *args],
                          capture_output=True, text=True, env={"PYTHONPATH": env_path, "PATH": "/usr/bin:/bin"})


def test_matrix_slice_is_as_specified_and_json_has_the_rows(tmp_path):
    # The CI slice: every fault at the swing onset (the full matrix: ./trunk faults, all four onsets), each
    # safe_state row compared with the same fault under the zero-torque reaction.
    proc = run_faults("--onset", "swing", "--json", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    doc = json.loads(proc.stdout)
    rows = doc["faults"]
    assert len(rows) == len(matrix.load()["faults"])
    keys = {"fault", "onset", "detected_flag", "detected_ms", "reaction", "final_state", "outcome",
            "peak_hip_torque_Nm", "as_specified", "fault_class", "fault_reaction", "end_posture", "zero_torque"}
    for r in rows:
        assert keys <= set(r) and r["as_specified"], r
        if r["reaction"] == "safe_state":
            assert r["final_state"] == "Fault" and r["detected_ms"] is not None and r["detected_ms"] >= 0
            assert r["not_worse"] is True and r["zero_torque"]["end_posture"] in matrix.POSTURES
            if r["fault_class"] == "hip_lost":
                assert r["fault_reaction"] == "drive_quick_stop", r
        else:
            assert r["outcome"] == "success" and r["end_posture"] == "upright" and r["zero_torque"] is None
    by = {r["fault"]: r for r in rows}
    assert by["silent:HIP"]["detected_flag"].startswith("sync_timeout")
    assert by["corrupt:HIP_CMD:bits=1"]["detected_flag"] == "command_link"
    # In the swing the hand is still down: a hip-intact fault takes the hip back to four legs, onto it.
    assert by["silent:WINCH"]["fault_reaction"] == "return_to_four_legs"
    assert by["silent:WINCH"]["end_posture"] == "four_legs"
    s = doc["summary"]
    assert s["rows"] == len(rows) and sum(s["end_posture"].values()) == len(rows)
    assert s["compared"] == sum(1 for r in rows if r["reaction"] == "safe_state") == s["not_worse"]
    # The picture and the rows' file, for the report's page.
    assert (tmp_path / "fault_matrix.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "fault_matrix.json").read_text())["summary"] == s


def sim_run(*args: str) -> dict:
    proc = subprocess.run([str(trunk_sim()), "run", "--model", "A", "--kp", "200", "--ts", "0.15", *args, "--json"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


# One fault of each class at each phase: the reaction the firmware takes and where it leaves the robot, against
# the same fault under the zero-torque reaction (the one before it). Model A, K_low 200, Ts 0.15: the swing
# ends at Ts, the schedules at 8 Ts = 1.2 s.
@pytest.mark.parametrize("fault,reaction,posture,support_left", [
    ("silent:WINCH@-0.5", "hold_four_legs", "four_legs", True),       # Idle: the START is refused, the hand stays
    ("silent:WINCH@0.05", "return_to_four_legs", "four_legs", True),  # swing: back onto the hand, never pulled
    ("silent:WINCH@0.9", "finish", "upright", False),                 # after Ts, the hand gone: finish as planned
    ("silent:WINCH@2", "hold_upright", "upright", False),             # Hold: keep holding
])
def test_a_hip_intact_fault_keeps_the_hip_in_every_phase(fault, reaction, posture, support_left):
    graded = sim_run("--fault", fault)
    assert graded["firmware_state"] == "Fault" and graded["fault_reaction"] == reaction
    assert matrix.end_posture(graded) == posture and graded["impact"] is None
    assert graded["end_support_active"] is support_left
    assert graded["drive_state"] == "Enabled"  # the drive still follows the firmware
    zero = sim_run("--fault", fault, "--fault-reaction", "zero-torque")
    assert zero["fault_reaction"] == "zero_torque" and zero["drive_state"] == "Disabled"
    if posture == "upright":  # upright, a dropped hip is a fall from 2 m
        assert matrix.end_posture(zero) == "fall" and zero["impact"]["head_speed_m_s"] > 4.0


@pytest.mark.parametrize("fault,drive_states", [
    ("silent:HIP@0.9", ("QuickStop", "Braked")),   # the hip's loop lost: the firmware commands the quick stop
    ("silent:FW@0.9", ("CommandTimeout",)),        # the firmware lost: the drive's own timeout, the same damping
])
def test_a_lost_hip_loop_is_slowed_by_the_drive_instead_of_dropped(fault, drive_states):
    graded = sim_run("--fault", fault)
    assert graded["fault_reaction"] == "drive_quick_stop" and graded["drive_state"] in drive_states
    zero = sim_run("--fault", fault, "--fault-reaction", "zero-torque")
    assert matrix.end_posture(zero) == "fall"
    assert matrix.no_worse(matrix.end_posture(graded), (graded["impact"] or {}).get("head_speed_m_s"),
                           "fall", zero["impact"]["head_speed_m_s"])
    # Upright after the swing the damped hip sinks slowly enough to stay up (on the model; the aim's figure).
    assert matrix.end_posture(graded) == "upright"
    # The drive damps with at most its peak torque.
    assert graded["peak_hip_torque_Nm"] <= 1400.0 + 1e-9


def test_the_stand_stays_under_a_robot_that_did_not_start():
    refused = sim_run("--fault", "fault:hip_drive@-0.5")
    assert refused["start_result"] != "Accepted" and refused["end_support_active"] is True
    assert refused["outcome"] == "not_upright" and refused["impact"] is None


def test_the_reaction_changes_nothing_in_a_fault_free_run():
    # The reaction acts only in Fault: the fault-free trajectory is the same bit for bit under either.
    assert sim_run()["trajectory_sha256"] == sim_run("--fault-reaction", "zero-torque")["trajectory_sha256"]


def test_the_hip_lost_flags_are_the_firmwares():
    header = (ROOT / "firmware" / "app" / "fault_flags.hpp").read_text()
    body = re.search(r"kFaultsHipLoopLost\s*=([^;]*);", header).group(1)
    names = [re.sub(r"(?<!^)(?=[A-Z])", "_", n).lower() for n in re.findall(r"kFault(\w+)", body)]
    assert tuple(names) == matrix.HIP_LOST_FLAGS


def test_reaction_options_refuse_bad_words():
    for args in (["--fault-reaction", "zero"], ["--swing-reaction", "hold"], ["--drive-quick-stop-damping", "-1"],
                 ["--drive-quick-stop-damping", "400"]):
        proc = subprocess.run([str(trunk_sim()), "run", "--model", "A", "--kp", "200", "--ts", "0.15", *args],
                              capture_output=True, text=True)
        assert proc.returncode == 2 and proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1, args


def test_a_row_against_a_wrong_specification_fails_the_command(tmp_path):
    doc = matrix.load()
    doc["faults"] = [{"fault": "silent:HIP", "what": "x", "reaction": "ride_through"}]
    wrong = tmp_path / "r.json"
    wrong.write_text(json.dumps(doc))
    proc = run_faults("--reactions", str(wrong), "--onset", "swing")
    assert proc.returncode == 1
    assert "NO (ride_through: a fault latched" in proc.stdout and "0/1 rows as specified" in proc.stdout
    wrong.write_text("{")
    proc = run_faults("--reactions", str(wrong))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


def test_the_readme_shows_the_table_of_the_specified_reactions():
    readme = (ROOT / "README.md").read_text()
    assert matrix.readme_table(matrix.load()) in readme


def test_the_hil_table_prints_rows_without_a_result_or_a_detection_time():
    from trunk_tools.hil import fault_matrix

    base = {"fault": "corrupt:HIP_FB:bits=1", "onset": "swing", "onset_s": 0.05, "reaction": "safe_state",
            "final_state": "Fault", "outcome": "fell_forward", "peak_hip_torque_Nm": 325.0, "as_specified": True,
            "specified": "safe_state", "why": "", "same_verdict": True}
    rows = [{**base, "detected_flag": "hip_drive", "detected_ms": 2.0},
            {**base, "detected_flag": "hip_drive", "detected_ms": None},  # detected, time unknown
            {**base, "detected_flag": None, "detected_ms": None, "reaction": None, "final_state": None,
             "outcome": None, "as_specified": False, "same_verdict": False}]  # the HIL run left no result
    lines = fault_matrix.table(rows).splitlines()
    assert len(lines) == 5
    assert "hip_drive, 2" in lines[2] and lines[2].endswith("yes")
    assert "hip_drive, ?" in lines[3]
    assert lines[4].endswith("NO") and " - " in lines[4]


@pytest.mark.parametrize("attack,result", [("no-auth", "AuthMissing"), ("no-arm", "NotArmed"),
                                           ("replay-other-boot", "AuthFailed"), ("forged-mac", "AuthFailed"),
                                           ("wrong-key", "AuthFailed")])
def test_an_attack_in_idle_is_refused_and_the_operators_run_is_the_fault_free_one(attack, result):
    # Before the operator's own Arm and Start (idle, t = -0.5 s): refused with its CmdResult, nothing applied,
    # and the operator's run afterwards is bit for bit the run without the attack.
    free = sim_run()
    attacked = sim_run("--fault", f"attack:{attack}@-0.5")
    assert [a["result"] for a in attacked["attacks"]] == [result]
    assert attacked["trajectory_sha256"] == free["trajectory_sha256"]
    assert attacked["firmware_fault_events"] == [] and attacked["outcome"] == "success"


def test_a_replay_of_this_boot_is_stale_and_the_judge_sees_an_applied_command():
    free = sim_run()
    replayed = sim_run("--fault", "attack:replay-same-boot@2")
    assert [a["result"] for a in replayed["attacks"]] == ["AuthStale"]
    assert replayed["trajectory_sha256"] == free["trajectory_sha256"]
    case = next(c for c in matrix.cases(matrix.load(), only="attack:replay-same-boot") if c.onset == "hold")
    assert matrix.judge(case, replayed, free).as_specified
    # Had anything been applied, the trajectory would differ: the judge says so.
    applied = {**replayed, "trajectory_sha256": "0" * 64}
    row = matrix.judge(case, applied, free)
    assert not row.as_specified and "something was applied" in row.why
    answered = {**replayed, "attacks": [{"spec": "x", "t_s": 2.0, "result": "Accepted"}]}
    assert "answered Accepted, not AuthStale" in matrix.judge(case, answered, free).why
