"""Run the project's Google Benchmark programs and print their medians.

Used by `./trunk bench`. Each benchmark runs with repetitions; the median is what we quote, since
the machines are noisy (compare figures as ratios within one run, not across sessions).

`--json` prints one document, {"figures": {...}, "machine": "..."}, and nothing else on stdout:
every benchmark's median (real and CPU time, µs), the sweep throughput (in-process on one core and over
pools of workers), the bus load computed from the DBC and, when given HIL runs' JSON (`--hil-json`, once
for a real-time run and once for a lockstep one), the measured one with the real-time cycle jitter, the
transport and time scale it ran at, and the lockstep cycle rate; the twin's physics step beside
the same robot in MuJoCo and in Bullet's stock btMultiBodyDynamicsWorld (CPU µs, one process, and their
ratios: compare/*), the sweep over a Dask LocalCluster of 2 worker processes (and its runs/s against the local
pool's of 2 on the same chunks, measured in turns: sweep/dask2_over_pool2), the firmware's control step
on the host (ns); the target's instructions per control step come from a PIL result file (`--pil-json`).
`--tune` adds the tuner against the full-grid Monte Carlo of the same robots (tune/bench.py: wall time, SIL runs,
both answers). A figure that was not measured is null (MuJoCo's where the build has no MuJoCo).
`--quick` (for CI: checks that the command works, no figure is meaningful) runs each program once,
briefly, and the sweep on two points with one pool worker and the 2-worker Dask cluster.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from .build_tree import BENCHMARKS


def machine_line() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = f", load average {os.getloadavg()[0]:.1f} at start"
    except OSError:
        load = ""
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}{load}"


class BenchFailed(RuntimeError):
    """A benchmark program failed or printed no JSON."""


def run_one(exe: Path, repetitions: int, filt: str | None, quick: bool = False) -> list[dict]:
    cmd = [str(exe), f"--benchmark_repetitions={repetitions}", "--benchmark_report_aggregates_only=true",
           "--benchmark_format=json"]
    if quick:
        cmd.append("--benchmark_min_time=0.001")
    if filt:
        cmd.append(f"--benchmark_filter={filt}")
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BenchFailed(f"{exe.name} exited with {proc.returncode}: {proc.stderr.strip()[-200:]}")
    if not proc.stdout.strip():  # the filter matched none of this program's benchmarks
        return []
    try:
        data = json.loads(proc.stdout)
    except ValueError as e:
        raise BenchFailed(f"{exe.name} printed no JSON: {e}")
    if repetitions == 1:  # Google Benchmark writes no aggregates for a single repetition
        return [dict(b, run_name=b.get("run_name", b["name"])) for b in data["benchmarks"]
                if b.get("run_type", "iteration") == "iteration"]
    return [b for b in data["benchmarks"] if b.get("aggregate_name") == "median"]


_UNIT_US = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}


def benchmark_figures(b: dict, program: str) -> dict[str, float]:
    """The figures of one median: its real and CPU time in µs and its counters."""
    name = f"{program}/{b['run_name']}"
    scale = _UNIT_US[b["time_unit"]]
    out = {f"{name}/real_us": b["real_time"] * scale, f"{name}/cpu_us": b["cpu_time"] * scale}
    for k, v in b.items():
        if k in ("sim_s_per_run", "steps_per_run", "realtime_x", "x_real_time") and isinstance(v, (int, float)):
            out[f"{name}/{k}"] = float(v)
    return out


def sweep_figures(build: Path, quick: bool, dask: bool = True) -> dict[str, float | None]:
    from .sweep.bench import bench_inprocess, bench_pool, sample_points
    from .sweep.native import NativeMissing, load, module_dir
    try:
        mdir = module_dir(build)
        mod = load(mdir)
    except NativeMissing as e:
        print(f"trunk bench: sweep skipped: {e}", file=sys.stderr)
        return {"sweep/in_process_runs_per_s": None}
    pts = sample_points(mod, 2 if quick else 40)
    one = bench_inprocess(mod, pts)
    out: dict[str, float | None] = {"sweep/in_process_runs_per_s": one["runs_per_s"],
                                    "sweep/in_process_realtime_x": one["sim_s_per_wall_s"]}
    for w in ([1] if quick else [1, 2]):
        r = bench_pool(str(mdir), pts, w)
        out[f"sweep/pool{w}_runs_per_s"] = r["runs_per_s"]
    if "sweep/pool2_runs_per_s" in out and out["sweep/pool1_runs_per_s"]:
        out["sweep/pool2_speedup"] = out["sweep/pool2_runs_per_s"] / out["sweep/pool1_runs_per_s"]
    # A local Dask scheduler with 2 worker processes (its dashboard's address on stderr), the same work;
    # not started under --filter (a few seconds of start-up for a figure the filter did not ask for).
    out["sweep/dask2_runs_per_s"] = None if not dask else bench_pool(str(mdir), pts, 2, dask_local=True)["runs_per_s"]
    if out["sweep/dask2_runs_per_s"] and out["sweep/pool1_runs_per_s"]:
        out["sweep/dask2_speedup"] = out["sweep/dask2_runs_per_s"] / out["sweep/pool1_runs_per_s"]
    # the same chunks on a Dask scheduler of 2 workers and on the local pool of 2, in turns (the aim: >= 0.9)
    out["sweep/dask2_over_pool2"] = None
    if dask and not quick:
        from .sweep.bench import dask_against_pool
        out["sweep/dask2_over_pool2"] = dask_against_pool(str(mdir), pts, 2)["dask_over_pool"]
    return out


# The side-by-side figures (sim/compare/compare_bench.cpp, one process): CPU time, since the real time of a
# shared machine counts the waits for a core. The twin beside the rigs is its explicit-contact step, the same
# law at the same dt as theirs; its default (implicit contacts, default dt) is quoted beside MuJoCo too.
_COMPARE = "trunk_compare_bench"
_COMPARE_PARTS = {
    "compare/twin_step_us": f"{_COMPARE}/BM_Twin/A_explicit/cpu_us",
    "compare/twin_default_step_us": f"{_COMPARE}/BM_Twin/A_default/cpu_us",
    "compare/mujoco_step_us": f"{_COMPARE}/BM_MuJoCo/A/cpu_us",
    "compare/bullet_world_step_us": f"{_COMPARE}/BM_BulletWorld/A/cpu_us",
}
COMPARE_RATIOS = {  # ratio: (numerator, denominator)
    "compare/twin_over_mujoco": ("compare/twin_step_us", "compare/mujoco_step_us"),
    "compare/twin_over_bullet_world": ("compare/twin_step_us", "compare/bullet_world_step_us"),
    "compare/twin_default_over_mujoco": ("compare/twin_default_step_us", "compare/mujoco_step_us"),
}


def compare_figures(figures: dict[str, Any]) -> dict[str, float | None]:
    """The engines' step times and their ratios (null where a part was not measured, e.g. no MuJoCo), and
    the firmware's control step on the host in ns."""
    out: dict[str, float | None] = {k: figures.get(src) for k, src in _COMPARE_PARTS.items()}
    for k, (num, den) in COMPARE_RATIOS.items():
        out[k] = out[num] / out[den] if out[num] is not None and out[den] else None
    step = figures.get("trunk_fw_step_bench/BM_TransitionCoreStep/cpu_us")
    out["firmware/step_host_ns"] = None if step is None else 1e3 * step
    return out


def _number(d: dict, key: str) -> float | None:
    v = d.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


# `./trunk identify` on five runs of the default robot (with hip encoder noise, as a bench gives them).
IDENTIFY_RUNS = (("600", "0.3"), ("1000", "0.25"), ("400", "0.4"), ("800", "0.35"), ("1500", "0.2"))


def identify_figures(build: Path, run: bool) -> dict[str, Any]:
    """Wall time of identifying the default robot from five recorded runs (every candidate parameter, 2 workers)."""
    out: dict[str, Any] = {"identify/five_runs_wall_s": None, "identify/five_runs_replays": None,
                           "identify/identifiable": None}
    if not run:
        return out
    import tempfile
    import time

    from .build_tree import child_env
    from .build_tree import trunk_sim as trunk_sim_path
    exe = trunk_sim_path(build)
    with tempfile.TemporaryDirectory() as d:
        logs = []
        for i, (kp, ts) in enumerate(IDENTIFY_RUNS):
            logs.append(str(Path(d) / f"run{i}.log"))
            subprocess.run([str(exe), "run", "--kp", kp, "--ts", ts, "--can-log", logs[-1], "--fault",
                            "noise:hip_encoder:rad=0.0005@-0.5"], check=True, capture_output=True, timeout=300)
        t0 = time.monotonic()
        proc = subprocess.run([sys.executable, "-m", "trunk_tools.identify", *logs, "--json", "--workers", "2",
                               "--build", str(build)], capture_output=True, text=True, timeout=3600, env=child_env())
        wall = time.monotonic() - t0
    if proc.returncode != 0:
        print(f"trunk bench: identify failed: {proc.stderr.strip().splitlines()[-1:]}", file=sys.stderr)
        return out
    doc = json.loads(proc.stdout)
    out["identify/five_runs_wall_s"] = wall
    out["identify/five_runs_replays"] = doc["cost"]["replays"]
    out["identify/identifiable"] = ",".join(n for n, p in doc["parameters"].items() if p["identifiable"])
    return out


def bus_figures(realtime: dict | None) -> dict[str, Any]:
    """The DBC's worst-case load, and the load a real-time HIL run measured (`bus_load_percent`: the bus's
    bits per simulated second, so that a run paced slower than the wall clock is comparable)."""
    from trunk_can_protocol import dbc as dbc_mod
    from .protocol.bus_load import compute
    return {"bus/load_computed_percent": compute(dbc_mod.load_db()).total_percent,
            "bus/load_measured_percent": None if realtime is None else _number(realtime, "bus_load_percent")}


def pil_figures(pil: dict | None) -> dict[str, Any]:
    """The target's instructions per control step from `./trunk pil --json` (under "pil") or trunk-pil's own
    result (at the top)."""
    src = pil.get("pil", pil) if isinstance(pil, dict) else None
    ips = src.get("instructions_per_step") if isinstance(src, dict) else None
    median = ips.get("median") if isinstance(ips, dict) else None
    return {"pil/instructions_per_step_median": median if isinstance(median, (int, float)) else None}


def hil_figures(realtime: dict | None, lockstep: dict | None) -> dict[str, Any]:
    """From `./trunk hil --json` runs: the real-time one's transport, time scale and cycle jitter
    (`cycle_jitter_us`), the lockstep one's transport and cycles per wall-clock second."""
    out: dict[str, Any] = {"hil/transport": None, "hil/time_scale": None, "hil/jitter_p50_ms": None,
                           "hil/jitter_p99_ms": None, "hil/jitter_max_ms": None,
                           "hil/lockstep_transport": None, "hil/lockstep_cycles_per_s": None}
    if realtime is not None:
        out["hil/transport"] = realtime.get("transport")
        out["hil/time_scale"] = _number(realtime, "time_scale")
        jitter = realtime.get("cycle_jitter_us")
        if isinstance(jitter, dict):
            for q in ("p50", "p99", "max"):
                v = _number(jitter, q)
                out[f"hil/jitter_{q}_ms"] = None if v is None else v * 1e-3
    if lockstep is not None:
        out["hil/lockstep_transport"] = lockstep.get("transport")
        cycles, wall = _number(lockstep, "cycles"), _number(lockstep, "wall_s")
        out["hil/lockstep_cycles_per_s"] = cycles / wall if cycles is not None and wall else None
    return out


def hil_runs(paths: list[Path]) -> tuple[dict | None, dict | None]:
    """The real-time and the lockstep run among the --hil-json files (at most one of each), by their "mode"."""
    runs: dict[str, dict] = {}
    for path in paths:
        run = read_json_file(path, "HIL")
        mode = run.get("mode")
        if mode not in ("realtime", "lockstep"):
            raise SystemExit(f"trunk bench: error: {path} is not a `./trunk hil --json` result "
                             f"(its \"mode\" is {mode!r}, expected realtime or lockstep)")
        if mode in runs:
            raise SystemExit(f"trunk bench: error: two {mode} HIL runs given ({path}); give one of each")
        runs[mode] = run
    return runs.get("realtime"), runs.get("lockstep")


def read_json_file(path: Path | None, what: str) -> dict | None:
    if path is None:
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise SystemExit(f"trunk bench: error: cannot read the {what} JSON {path}: {e}")
    if not isinstance(data, dict):
        raise SystemExit(f"trunk bench: error: the {what} JSON {path} is not an object")
    return data


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="trunk bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=Path("build"), help="CMake build directory (default: build)")
    ap.add_argument("--repetitions", type=int, default=5, help="repetitions per benchmark (median quoted)")
    ap.add_argument("--filter", default=None, help="Google Benchmark regex filter (the Dask cluster is then "
                    "not started: its figure is null)")
    ap.add_argument("--sweep", action="store_true", help="also sweep throughput and its scaling over workers "
                    "(sweep/bench.py; always part of --json)")
    ap.add_argument("--tune", action="store_true", help="also the tuner against the full-grid Monte Carlo of the "
                    "same robots: wall time, SIL runs, the two answers (tune/bench.py; minutes)")
    ap.add_argument("--json", action="store_true", help="print every figure as one JSON document")
    ap.add_argument("--identify", action="store_true", help="also `./trunk identify` on five runs of the default "
                    "robot: its wall time on 2 workers (a few minutes; with --json unless --quick)")
    ap.add_argument("--quick", action="store_true", help="one short repetition of everything (CI: the command "
                    "works; the figures mean nothing)")
    ap.add_argument("--hil-json", type=Path, action="append", default=[], metavar="FILE",
                    help="a HIL run's JSON (`./trunk hil --json`), given once for a --realtime run (transport, "
                    "time scale, cycle jitter, measured bus load) and once for a lockstep one (cycles/s)")
    ap.add_argument("--pil-json", type=Path, default=None, metavar="FILE",
                    help="a PIL result file: the target's instructions per control step")
    args = ap.parse_args(argv)
    if args.repetitions < 1:
        print("trunk bench: error: --repetitions must be >= 1", file=sys.stderr)
        return 2
    try:
        hil_realtime, hil_lockstep = hil_runs(args.hil_json)
        pil = read_json_file(args.pil_json, "PIL")
    except SystemExit as e:
        print(e, file=sys.stderr)
        return 2
    reps = 1 if args.quick else args.repetitions
    log = sys.stderr if args.json else sys.stdout
    machine = machine_line()
    print(f"machine: {machine}", file=log)
    figures: dict[str, Any] = {}
    found = False
    for rel, what in BENCHMARKS:
        exe = args.build / rel
        if not exe.exists():
            continue
        found = True
        print(f"\n{what} ({rel}), medians of {reps}:", file=log)
        try:
            medians = run_one(exe, reps, args.filter, args.quick)
        except BenchFailed as e:
            print(f"trunk bench: error: {e}", file=sys.stderr)
            return 1
        for b in medians:
            figures.update(benchmark_figures(b, rel.name))
            name = b["run_name"]
            extra = "".join(f"  {k}={v:.4g}" for k, v in b.items()
                            if k not in ("name", "run_name", "run_type", "repetitions", "threads",
                                         "aggregate_name", "aggregate_unit", "family_index",
                                         "per_family_instance_index", "repetition_index",
                                         "real_time", "cpu_time", "time_unit", "iterations")
                            and isinstance(v, (int, float)))
            print(f"  {name:50s} {b['real_time']:12.3f} {b['time_unit']} (CPU {b['cpu_time']:.3f}){extra}", file=log)
    if not found:
        print("trunk bench: no benchmark programs in the build (TRUNK_BUILD_BENCH off?)", file=sys.stderr)
        return 1
    if args.json or args.sweep:
        figures.update(sweep_figures(args.build, args.quick, dask=args.filter is None))
    if args.tune:
        from .tune.bench import tune_figures
        figures.update(tune_figures(args.build, args.quick))
    figures.update(identify_figures(args.build, args.identify or (args.json and not args.quick)))
    figures.update(bus_figures(hil_realtime))
    figures.update(hil_figures(hil_realtime, hil_lockstep))
    figures.update(pil_figures(pil))
    figures.update(compare_figures(figures))
    if args.json:
        print(json.dumps({"figures": figures, "machine": machine, "quick": args.quick}))
    else:
        for k, v in figures.items():
            if k.startswith(("sweep/", "bus/", "hil/", "pil/", "compare/", "firmware/", "tune/", "identify/")):
                print(f"  {k:50s} {'n/a' if v is None else (f'{v:.4g}' if isinstance(v, float) else v)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
