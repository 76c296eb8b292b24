"""PIL: the firmware image on the emulated Cortex-M4F (QEMU) against the twin, over SLCAN. One short run
(short settle and hold, about 1 400 cycles) must equal the SIL run bit for bit; bad options exit 2."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HOST_TOOLS = Path(__file__).resolve().parents[1]
SHORT = ["--model", "A", "--kp", "200", "--ts", "0.15", "--settle", "0.2", "--hold", "0.05"]


def pil(build_dir: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(HOST_TOOLS))
    return subprocess.run([sys.executable, "-m", "trunk_tools.pil", "--build", str(build_dir), *args],
                          capture_output=True, text=True, timeout=900, env=env, cwd=HOST_TOOLS)


def test_pil_run_equals_sil_bit_for_bit_and_reports_the_target_cost(build_dir: Path) -> None:
    p = pil(build_dir, *SHORT, "--json", "--compare-sil")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    t = r["pil"]
    assert t["equal_to_sil"] is True
    assert r["trajectory_sha256"] == t["sil_trajectory_sha256"]
    assert r["outcome"] == "success"
    # The target stepped once per cycle: no silent step, no cycle lost on the line.
    assert t["target_steps"] == r["cycles"]
    assert t["slcan"]["lines_refused_by_target"] == 0 and t["slcan"]["target_rx_overflows"] == 0
    assert t["slcan"]["refusals_at_host"] == 0
    ips = t["instructions_per_step"]
    assert ips["resolution"] == 40
    assert 0 < ips["min"] <= ips["median"] <= ips["max"]
    assert 0 < t["stack_high_water_bytes"] < t["stack_bytes"]
    est = t["at_168_MHz"]
    assert est["max_step_us"] == pytest.approx(ips["max"] * 1.5 / 168.0, rel=1e-9)


@pytest.mark.parametrize("args, message", [
    (["--model", "A", "--ts", "0.15"], "--kp is required"),
    ([*SHORT, "--hip-torque-limit", "100"], "--hip-torque-limit"),
    ([*SHORT, "--control-hz", "500"], "own firmware configuration"),
])
def test_bad_options_exit_2_with_one_line(build_dir: Path, args: list[str], message: str) -> None:
    p = pil(build_dir, *args)
    assert p.returncode == 2
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1
