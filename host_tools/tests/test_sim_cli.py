"""`trunk-sim run` / `./trunk sim run`: the JSON object, figures, and one-line errors on bad input."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from trunk_tools.build_tree import child_env

REQUIRED_KEYS = {
    "outcome", "success", "peak_hip_torque_Nm", "peak_hip_torque_t_s", "peak_trunk_torque_Nm", "static",
    "t_upright_s", "t_end_s", "steps", "wall_s", "total_mass_kg", "settled_vertical_force_N",
    "trajectory_sha256",
}


def run_json(exe, *args):
    proc = subprocess.run([str(exe), "run", *args, "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1, "--json prints exactly one object"
    return json.loads(lines[0])


def test_json_has_every_field_and_physical_values(trunk_sim):
    r = run_json(trunk_sim, "--model", "A", "--kp", "200", "--ts", "0.15", "--hold", "0.5")
    assert REQUIRED_KEYS <= r.keys()
    assert r["outcome"] in {"success", "fell_forward", "fell_backward", "not_upright", "diverged"}
    assert r["success"] == (r["outcome"] == "success")
    assert len(r["peak_trunk_torque_Nm"]) == 3  # model A: three trunk joints
    assert r["total_mass_kg"] == pytest.approx(90.0)
    assert r["settled_vertical_force_N"] == pytest.approx(90.0 * 9.81, rel=0.005)  # m g on the contacts
    assert len(r["trajectory_sha256"]) == 64
    assert r["t_end_s"] <= 8 * 0.15 + 0.5 + 1e-9


def test_rigid_trunk_needs_no_kp_and_has_no_trunk_joints(trunk_sim):
    r = run_json(trunk_sim, "--model", "rigid", "--ts", "0.3", "--hold", "0.5")
    assert r["peak_trunk_torque_Nm"] == []


def test_custom_trunk(trunk_sim):
    r = run_json(trunk_sim, "--links", "0.5,0.3,0.2", "--kp", "400", "--ts", "0.2", "--hold", "0.3")
    assert len(r["peak_trunk_torque_Nm"]) == 2
    assert r["total_mass_kg"] == pytest.approx(90.0)  # 40 kg/m times 1.0 m, by default


@pytest.mark.parametrize("args, words", [
    (["--model", "A", "--kp", "200", "--ts", "-1"], "ts"),
    (["--model", "A", "--kp", "200", "--ts", "nan"], "finite"),
    (["--model", "A", "--kp", "200", "--ts", "0.15", "--dt", "0"], "dt"),
    (["--links", "0.5,-0.5", "--kp", "200", "--ts", "0.15"], "length"),
    (["--links", "0.5,0.5", "--masses", "10,-1", "--kp", "200", "--ts", "0.15"], "mass"),
    (["--model", "Z", "--kp", "200", "--ts", "0.15"], "Z"),
    (["--model", "A", "--kp", "abc", "--ts", "0.15"], "number"),
    (["--model", "A", "--kp", "200", "--ts", "0.1505"], "0.001"),
    (["--model", "A", "--kp", "20", "--ts", "0.15"], "calibration"),
    (["--model", "A", "--ts", "0.15"], "--kp"),
    (["--model", "A", "--kp", "200", "--ts", "0.15", "--control-hz", "3000"], "whole"),
    (["--model", "A", "--kp", "200", "--ts", "0.15", "--frobnicate"], "unknown option"),
])
def test_bad_parameters_get_one_clear_line_and_exit_2(trunk_sim, args, words):
    proc = subprocess.run([str(trunk_sim), "run", *args], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1, proc.stderr
    assert err[0].startswith("trunk-sim: error:")
    assert words.lower() in err[0].lower()
    assert proc.stdout == ""


def test_plot_and_animation_are_written(trunk_sim, build_dir, tmp_path):
    png, gif, csv = tmp_path / "run.png", tmp_path / "run.gif", tmp_path / "trace.csv"
    proc = subprocess.run(
        [sys.executable, "-m", "trunk_tools.sim", "--build", str(build_dir), "run", "--model", "A",
         "--kp", "300", "--ts", "0.2", "--hold", "0.3", "--plot", str(png), "--animate", str(gif),
         "--trace", str(csv)],
        capture_output=True, text=True, timeout=300, env=child_env())
    assert proc.returncode == 0, proc.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    header = csv.read_text().splitlines()[0].split(",")
    for col in ("t_s", "hip_angle_rad", "hip_target_rad", "joint3_angle_rad", "joint1_torque_Nm",
                "stiffness_Nm_rad", "tension_N", "com_x_m", "heel_fy_N", "head_x_m"):
        assert col in header
