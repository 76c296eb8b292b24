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
    proc = subprocess.run([str(trunk_sim()), "run", "--model", "rigid", "--ts", "0.05", "--settle", "0.01",
                           "--hold", "0", "--fault", text, "--json"], capture_output=True, text=True)
    if valid:
        assert proc.returncode == 0, proc.stderr
        doc = json.loads(proc.stdout)
        assert [f["spec"] for f in doc["faults_injected"]] == [text]
    else:
        assert proc.returncode == 2 and proc.stdout == ""
        assert len(proc.stderr.strip().splitlines()) == 1 and "fault '" in proc.stderr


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


def test_matrix_slice_is_as_specified_and_json_has_the_rows():
    # The CI slice: every fault at the swing onset (the full matrix: ./trunk faults, all four onsets).
    proc = run_faults("--onset", "swing", "--json")
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    rows = json.loads(proc.stdout)["faults"]
    assert len(rows) == len(matrix.load()["faults"])
    keys = {"fault", "onset", "detected_flag", "detected_ms", "reaction", "final_state", "outcome",
            "peak_hip_torque_Nm", "as_specified"}
    for r in rows:
        assert keys <= set(r) and r["as_specified"], r
        if r["reaction"] == "safe_state":
            assert r["final_state"] == "Fault" and r["detected_ms"] is not None and r["detected_ms"] >= 0
        else:
            assert r["outcome"] == "success"
    by = {r["fault"]: r for r in rows}
    assert by["silent:HIP"]["detected_flag"].startswith("sync_timeout")
    assert by["corrupt:HIP_CMD:bits=1"]["detected_flag"] == "command_link"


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
