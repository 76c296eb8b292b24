"""`--json` prints one JSON document on stdout and nothing else, through the front door (`./trunk`, whose
build check and notes go to stderr): the whole of stdout goes to json.loads. Also: `./trunk`'s up-to-date
check is silent when nothing changed, and help runs nothing."""
from __future__ import annotations

import json
import os
import subprocess
import uuid
from pathlib import Path

import pytest

from trunk_tools.bus import command as can_command

from test_can_tools import FakeFirmware

ROOT = Path(__file__).resolve().parents[2]
TRUNK = ROOT / "trunk"


def trunk(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("TRUNK_BUILD_DIR", None)  # ./trunk builds and uses build/
    return subprocess.run([str(TRUNK), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env)


def json_of(*args: str, ok_codes: tuple[int, ...] = (0,), **kw) -> object:
    r = trunk(*args, **kw)
    assert r.returncode in ok_codes, r.stderr[-2000:]
    return json.loads(r.stdout)  # all of it: no build lines, notes or progress


@pytest.fixture(scope="module", autouse=True)
def only_with_the_default_build():
    if not (ROOT / "build" / "build.ninja").is_file() or not (ROOT / ".venv" / "bin" / "python").exists():
        pytest.skip("./trunk needs the checkout's build/ and .venv")


def test_sim_run_json(tmp_path):
    doc = json_of("sim", "run", "--model", "A", "--kp", "200", "--ts", "0.15", "--json")
    assert doc["outcome"] in ("success", "fell_forward", "fell_backward", "not_upright", "diverged")
    # With figures the notes ("plot: ...") go to stderr.
    doc2 = json_of("sim", "run", "--model", "A", "--kp", "200", "--ts", "0.15", "--json",
                   "--plot", str(tmp_path / "p.png"))
    assert doc2["trajectory_sha256"] == doc["trajectory_sha256"] and (tmp_path / "p.png").stat().st_size > 0


def test_bus_load_and_firmware_size_json():
    load = json_of("bus-load", "--json")
    assert load
    if (ROOT / "build" / "firmware" / "arm").is_dir():
        size = json_of("firmware-size", "--json")
        assert size


def test_can_monitor_json_on_a_log(tmp_path):
    log = tmp_path / "candump.log"
    log.write_text("(1700000000.000000) vcan0 080#01\n(1700000000.001000) vcan0 181#0000000000000000\n")
    doc = json_of("can-monitor", "--log", str(log), "--json", "--summary")  # --summary's counts: stderr
    assert [f["name"] for f in doc["frames"]] == ["SYNC", "FW_STATUS"]


def test_mutate_list_and_bench_json():
    mutants = json_of("mutate", "--list", "--json")
    assert mutants and all({"id", "quick", "file", "why"} <= set(m) for m in mutants)
    doc = json_of("bench", "--filter", "BM_PhysicsStep/rigid_explicit", "--quick", "--json")
    step = [k for k in doc["figures"] if k.startswith("trunk_sim_bench/")]
    assert step == ["trunk_sim_bench/BM_PhysicsStep/rigid_explicit/real_us",
                    "trunk_sim_bench/BM_PhysicsStep/rigid_explicit/cpu_us"]


def test_sweep_bench_json(build_dir):
    r = subprocess.run([str(ROOT / ".venv/bin/python"), "-m", "trunk_tools.sweep.bench", "--build", str(build_dir),
                        "--points", "2", "--workers", "1", "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["in_process"]["runs"] == 2 and [p["workers"] for p in doc["pool"]] == [1]


def test_can_command_json(capsys):
    chan = f"json-{uuid.uuid4().hex[:8]}"
    fw = FakeFirmware(chan)
    fw.start()
    try:
        assert can_command.main(["-i", "virtual", "-c", chan, "--json", "--test-key", "start", "--kp", "200", "--ts", "0.15"]) == 0
    finally:
        fw.close()
    assert json.loads(capsys.readouterr().out)["cmd_result"] == "Accepted"


def test_the_up_to_date_check_is_silent_and_help_runs_nothing(tmp_path):
    trunk("bus-load", "--json")  # builds if something changed
    r = trunk("bus-load", "--json")
    assert r.returncode == 0 and r.stderr == ""
    for args in (("help",), ("setup", "--help"), ("test", "--help")):
        r = trunk(*args, timeout=20)
        assert r.returncode == 0 and r.stdout.startswith("usage: ./trunk") and r.stderr == "", args
    assert trunk("setup", "--bogus", timeout=20).returncode == 2


def test_dry_run_creates_no_file(tmp_path):
    db = tmp_path / "sub" / "sweeps.sqlite"
    r = trunk("sweep", "--model", "A", "--kp", "200", "--ts", "0.15", "--db", str(db), "--dry-run")
    assert r.returncode == 0, r.stderr
    assert "runs to make" in r.stderr and not (tmp_path / "sub").exists()
    r = trunk("paper", "--db", str(db), "--dry-run")
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "sub").exists()
