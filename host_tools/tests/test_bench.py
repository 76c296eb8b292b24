"""`./trunk bench --quick --json`: one JSON document on stdout with the figures (no timing asserted:
benchmarks measure, tests don't); bad input is one error line and exit 2."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from trunk_tools import bench_table

HOST_TOOLS = Path(__file__).resolve().parents[1]


def bench(build_dir: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trunk_tools.bench", "--build", str(build_dir), *args],
                          cwd=HOST_TOOLS, capture_output=True, text=True, timeout=600)


def test_quick_json_is_one_document_with_the_figures(build_dir: Path):
    if not (build_dir / "sim" / "trunk_sim_bench").exists():
        pytest.skip("no benchmark programs in this build")
    r = bench(build_dir, "--quick", "--json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)  # the whole of stdout
    assert set(doc) >= {"figures", "machine"}
    assert doc["quick"] is True
    f = doc["figures"]
    for name in ("A_implicit", "A_explicit", "A_implicit_light"):
        assert f[f"trunk_sim_bench/BM_PhysicsStep/{name}/cpu_us"] > 0
    assert any(k.startswith("trunk_sil_bench/") for k in f)
    # The computed bus load is the DBC's (the protocol tests hold its value); measured needs a HIL run.
    assert 0 < f["bus/load_computed_percent"] < 100
    assert f["bus/load_measured_percent"] is None
    for k, v in f.items():
        assert v is None or isinstance(v, (int, float, str)), k
    # Side by side (sim/compare): every engine's step measured, the ratios are their parts' quotients.
    from trunk_tools.bench import COMPARE_RATIOS
    for k in ("compare/twin_step_us", "compare/twin_default_step_us", "compare/bullet_world_step_us",
              "firmware/step_host_ns", "sweep/dask2_runs_per_s", "sweep/pool1_runs_per_s"):
        assert f[k] > 0, k
    if f["compare/mujoco_step_us"] is None:  # a build without the mujoco wheel: its ratios are null too
        assert f["compare/twin_over_mujoco"] is None and f["compare/twin_default_over_mujoco"] is None
    for ratio, (num, den) in COMPARE_RATIOS.items():
        if f[den] is not None:
            assert f[den] > 0 and f[ratio] == pytest.approx(f[num] / f[den], rel=1e-12), ratio
    assert f["sweep/dask2_speedup"] == pytest.approx(f["sweep/dask2_runs_per_s"] / f["sweep/pool1_runs_per_s"])


def test_hil_json_figures_are_read_from_a_run(build_dir: Path, tmp_path: Path):
    if not (build_dir / "sim" / "trunk_sim_bench").exists():
        pytest.skip("no benchmark programs in this build")
    # The keys as `./trunk hil --json` prints them (trimmed from a real-time run in the micro-VM and a
    # lockstep one); the figures must come from these, not from names the bench invents.
    realtime = tmp_path / "realtime.json"
    realtime.write_text(json.dumps({
        "outcome": "success", "mode": "realtime", "time_scale": 60.0, "cycles": 4200, "wall_s": 252.07,
        "cycle_time_us": {"p50": 60002.0, "p99": 61880.0, "max": 67901.0, "count": 4201},
        "cycle_jitter_us": {"p50": 160.0, "p99": 2592.0, "max": 8169.0, "count": 4201},
        "bus_load_percent": 49.71, "bus_load_wall_percent": 0.83, "transport": "vm"}))
    lockstep = tmp_path / "lockstep.json"
    lockstep.write_text(json.dumps({"outcome": "success", "mode": "lockstep", "cycles": 4200, "wall_s": 28.0,
                                    "transport": "native"}))
    r = bench(build_dir, "--quick", "--json", "--filter", "BuildTwin", "--hil-json", str(realtime),
              "--hil-json", str(lockstep))
    assert r.returncode == 0, r.stderr
    f = json.loads(r.stdout)["figures"]
    assert (f["hil/transport"], f["hil/time_scale"], f["bus/load_measured_percent"]) == ("vm", 60.0, 49.71)
    assert (f["hil/jitter_p50_ms"], f["hil/jitter_p99_ms"], f["hil/jitter_max_ms"]) == pytest.approx((0.16, 2.592, 8.169))
    assert f["hil/lockstep_transport"] == "native"
    assert f["hil/lockstep_cycles_per_s"] == pytest.approx(150.0)
    table = bench_table.table(json.loads(r.stdout))
    assert "| HIL real-time cycle jitter p99 | 2.59 ms |" in table
    assert "| HIL real-time run: where (native, or vm: the micro-VM's emulated kernel) | vm |" in table


def test_a_hil_json_that_is_not_a_hil_result_is_refused(build_dir: Path, tmp_path: Path):
    if not (build_dir / "sim" / "trunk_sim_bench").exists():
        pytest.skip("no benchmark programs in this build")
    other = tmp_path / "pil.json"
    other.write_text(json.dumps({"outcome": "success", "pil": {}}))
    r = bench(build_dir, "--quick", "--json", "--filter", "BuildTwin", "--hil-json", str(other))
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and "not a `./trunk hil --json` result" in r.stderr


@pytest.mark.parametrize("args", [["--repetitions", "0"], ["--hil-json", "/nonexistent/hil.json"]])
def test_bad_input_is_one_line_and_exit_2(build_dir: Path, args: list[str]):
    r = bench(build_dir, *args)
    assert r.returncode == 2
    assert r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and "error" in r.stderr


def test_the_readme_table_is_written_between_the_markers_only(tmp_path: Path):
    sys.path.insert(0, str(HOST_TOOLS))
    from trunk_tools import bench_table
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{bench_table.BEGIN}\nold table\n{bench_table.END}\nafter\n")
    doc = tmp_path / "bench.json"
    doc.write_text(json.dumps({"figures": {"trunk_sim_bench/BM_PhysicsStep/A_implicit/cpu_us": 2.345,
                                           "compare/mujoco_step_us": None}, "machine": "test box"}))
    assert bench_table.main([str(doc), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("\nafter\n") and "old table" not in text
    assert "test box" in text and "| 2.35 µs |" in text and "| n/a |" in text
    readme.write_text("no markers\n")
    assert bench_table.main([str(doc), "--readme", str(readme)]) == 2
    assert readme.read_text() == "no markers\n"  # untouched


def test_pil_figures_read_trunk_pil_json_as_the_command_prints_it():
    from trunk_tools.bench import pil_figures

    run = {"outcome": "success", "pil": {"instructions_per_step": {"min": 1520, "median": 1680, "max": 2000}}}
    assert pil_figures(run) == {"pil/instructions_per_step_median": 1680}
    assert pil_figures(run["pil"]) == {"pil/instructions_per_step_median": 1680}  # trunk-pil's own result
    assert pil_figures(None) == pil_figures({"pil": {}}) == {"pil/instructions_per_step_median": None}
