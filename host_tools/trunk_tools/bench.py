"""Run the project's Google Benchmark programs and print their medians.

Used by `./trunk bench`. Each benchmark runs with repetitions; the median is what we quote, since
the machines are noisy (compare figures as ratios within one run, not across sessions).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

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
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def run_one(exe: Path, repetitions: int, filt: str | None) -> list[dict]:
    cmd = [str(exe), f"--benchmark_repetitions={repetitions}", "--benchmark_report_aggregates_only=true",
           "--benchmark_format=json"]
    if filt:
        cmd.append(f"--benchmark_filter={filt}")
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    if not out.strip():  # the filter matches none of this program's benchmarks
        return []
    data = json.loads(out)
    medians = [b for b in data["benchmarks"] if b.get("aggregate_name") == "median"]
    # One repetition has no aggregates: its single measurement is the figure.
    return medians if repetitions > 1 else [b for b in data["benchmarks"] if b.get("run_type") == "iteration"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="trunk bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=Path("build"), help="CMake build directory (default: build)")
    ap.add_argument("--repetitions", type=int, default=5, help="repetitions per benchmark (median quoted)")
    ap.add_argument("--filter", default=None, help="Google Benchmark regex filter")
    ap.add_argument("--sweep", action="store_true", help="also sweep throughput and its scaling over workers "
                    "(sweep/bench.py)")
    ap.add_argument("--json", action="store_true",
                    help="print the medians as one JSON document on stdout (the text goes to stderr)")
    args = ap.parse_args(argv)
    if args.repetitions < 1:
        ap.error("--repetitions must be >= 1")
    text = sys.stderr if args.json else sys.stdout
    doc: dict = {"machine": machine_line(), "repetitions": args.repetitions, "benchmarks": {}}
    print(f"machine: {doc['machine']}", file=text)
    found = False
    for rel, what in BENCHMARKS:
        exe = args.build / rel
        if not exe.exists():
            continue
        found = True
        print(f"\n{what} ({rel}), medians of {args.repetitions}:", file=text)
        medians = run_one(exe, args.repetitions, args.filter)
        doc["benchmarks"][str(rel)] = medians
        for b in medians:
            name = b["run_name"]
            extra = "".join(f"  {k}={v:.4g}" for k, v in b.items()
                            if k not in ("name", "run_name", "run_type", "repetitions", "threads",
                                         "aggregate_name", "aggregate_unit", "family_index",
                                         "per_family_instance_index", "repetition_index",
                                         "real_time", "cpu_time", "time_unit", "iterations")
                            and isinstance(v, (int, float)))
            print(f"  {name:50s} {b['real_time']:12.3f} {b['time_unit']}{extra}", file=text)
    if args.sweep:
        import contextlib
        import io

        from .sweep.bench import main as sweep_bench
        print(file=text)
        captured = io.StringIO()
        with contextlib.redirect_stdout(captured if args.json else sys.stdout):
            code = sweep_bench(["--build", str(args.build)] + (["--json"] if args.json else []))
        if code != 0:
            return 1
        if args.json:
            doc["sweep"] = json.loads(captured.getvalue())
        found = True
    if not found:
        print("trunk bench: no benchmark programs in the build (TRUNK_BUILD_BENCH off?)", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
