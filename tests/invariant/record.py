"""Records (or checks) what a user sees of the stack, so that a change of structure can be shown to
change no behaviour, bit for bit: the JSON of a fixed list of `trunk-sim run`s (trajectory hashes
included), the shared codec vectors, and a small sweep database.

    .venv/bin/python tests/invariant/record.py --build build            # writes tests/invariant/baseline.json
    .venv/bin/python tests/invariant/record.py --build build --check    # compares; exit 1 on a difference

The baseline belongs to the machine type CI runs on (glibc's maths may take other paths on another CPU).
A deliberate change of behaviour re-records it, in its own commit that says why.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import sqlite3
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BASELINE = Path(__file__).with_name("baseline.json")

# Every model, both contact integrations, a user trunk, the hip torque limit, the winch lag, other
# supports and friction laws, other step sizes, a failing run of each kind.
RUNS: list[list[str]] = [
    ["--model", "A", "--kp", "200", "--ts", "0.15"],
    ["--model", "A", "--kp", "1000", "--ts", "3"],
    ["--model", "A", "--kp", "600", "--ts", "0.3", "--kd", "1"],
    ["--model", "A", "--kp", "600", "--ts", "0.3", "--kd", "50"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--contact-integration", "explicit", "--dt", "0.000125",
     "--dt-support", "0.000125"],
    ["--model", "B", "--kp", "600", "--ts", "0.3"],
    ["--model", "B", "--kp", "200", "--ts", "0.2", "--kd", "10"],
    ["--model", "B", "--kp", "600", "--ts", "0.3", "--contact-integration", "explicit", "--dt", "0.000125",
     "--dt-support", "0.000125"],
    ["--model", "C", "--kp", "400", "--ts", "0.25"],
    ["--model", "C", "--kp", "1500", "--ts", "1.0"],
    ["--model", "C", "--kp", "400", "--ts", "0.25", "--contact-integration", "explicit", "--dt", "0.000125",
     "--dt-support", "0.000125"],
    ["--model", "rigid", "--ts", "0.3"],
    ["--model", "rigid", "--ts", "1.5"],
    ["--links", "0.5,0.3,0.2", "--kp", "400", "--ts", "0.2"],
    ["--links", "0.6,0.6", "--kp", "800", "--ts", "0.4"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--hip-torque-limit", "300"],
    ["--model", "B", "--kp", "600", "--ts", "0.3", "--hip-torque-limit", "150"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--tension-tau", "0.05"],
    ["--model", "C", "--kp", "400", "--ts", "0.25", "--tension-tau", "0.2"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--support", "both"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--support", "trunk"],
    ["--model", "B", "--kp", "600", "--ts", "0.3", "--friction", "regularised"],
    ["--model", "A", "--kp", "300", "--ts", "0.2", "--point-mass-links"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--dt", "0.00025", "--dt-support", "0.00025"],
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--control-hz", "500"],
    ["--model", "B", "--kp", "200", "--ts", "0.15", "--k-high", "4000", "--settle", "0.3", "--hold", "1.0"],
    # The defaults before the trunk joints' damping was stepped implicitly at 1 ms: the same bits as then.
    ["--model", "A", "--kp", "200", "--ts", "0.15", "--trunk-damping", "explicit", "--dt", "0.0005",
     "--dt-support", "0.0005"],
    ["--model", "A", "--kp", "600", "--ts", "0.3", "--kd", "50", "--trunk-damping", "explicit", "--dt", "0.0005",
     "--dt-support", "0.0005"],
    ["--model", "B", "--kp", "600", "--ts", "0.3", "--kd", "50"],
]
# Fields that are timing, not behaviour.
VOLATILE = {"wall_s", "real_time_factor"}

SWEEP = ["--model", "A,B", "--kp", "200:600:200", "--ts", "0.1:0.3:0.1", "--kd", "10", "--workers", "1"]
SWEEP_VOLATILE = {"id", "wall_s", "code_version", "git_commit", "binary_sha256", "sweep_id", "worker",
                  "created_at"}


def run_json(build: Path, args: list[str]) -> dict:
    exe = build / "sim" / "apps" / "trunk-sim"
    proc = subprocess.run([str(exe), "run", *args, "--json"], capture_output=True, text=True)
    if proc.returncode not in (0, 1):
        raise SystemExit(f"trunk-sim {' '.join(args)}: exit {proc.returncode}: {proc.stderr.strip()}")
    doc = json.loads(proc.stdout)
    return {k: v for k, v in doc.items() if k not in VOLATILE}


def sweep_rows(build: Path) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        db = Path(tmp) / "s.sqlite"
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(str(ROOT / p) for p in ("host_tools", "can_protocol/python")))
        proc = subprocess.run([sys.executable, "-m", "trunk_tools.sweep", "--build", str(build), *SWEEP,
                               "--db", str(db)], capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise SystemExit(f"sweep failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
        con = sqlite3.connect(db)
        con.row_factory = sqlite3.Row
        rows = [{k: r[k] for k in r.keys() if k not in SWEEP_VOLATILE}
                for r in con.execute("SELECT * FROM runs ORDER BY model, k_low, ts")]
        con.close()
    return rows


def codec_vectors() -> str:
    return hashlib.sha256((ROOT / "can_protocol" / "test_vectors.json").read_bytes()).hexdigest()


def record(build: Path) -> dict:
    return {
        "runs": [{"args": a, "result": run_json(build, a)} for a in RUNS],
        "codec_vectors_sha256": codec_vectors(),
        "sweep": {"args": SWEEP, "rows": sweep_rows(build)},
    }


def same_number(a, b) -> bool:
    """Equal as doubles, or as the single-precision value a float field holds (the JSON writer may print
    a float widened to double, 646.29998779296875, or in shortest form, 646.3)."""
    if a == b:
        return True
    import numpy as np
    return bool(np.float32(a) == np.float32(b))


def diff(path: str, old, new, out: list[str]) -> None:
    if isinstance(old, dict) and isinstance(new, dict):
        for k in sorted(set(old) | set(new)):
            if k not in old or k not in new:
                out.append(f"{path}.{k}: {'missing now' if k in old else 'new field'}")
            else:
                diff(f"{path}.{k}", old[k], new[k], out)
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            out.append(f"{path}: {len(old)} items, now {len(new)}")
        for i, (o, n) in enumerate(zip(old, new)):
            diff(f"{path}[{i}]", o, n, out)
    elif isinstance(old, (int, float)) and isinstance(new, (int, float)) and not isinstance(old, bool):
        if not same_number(old, new):
            out.append(f"{path}: {old!r} -> {new!r}")
    elif old != new:
        out.append(f"{path}: {old!r} -> {new!r}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=ROOT / "build", help="the CMake build tree (default build/)")
    ap.add_argument("--check", action="store_true", help="compare with baseline.json instead of writing it")
    ns = ap.parse_args()
    now = record(ns.build)
    if not ns.check:
        tmp = BASELINE.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(now, indent=1, sort_keys=True) + "\n")
        tmp.replace(BASELINE)
        print(f"wrote {BASELINE} ({len(now['runs'])} runs, {len(now['sweep']['rows'])} sweep rows)", file=sys.stderr)
        return 0
    old = json.loads(BASELINE.read_text())
    out: list[str] = []
    diff("baseline", old, now, out)
    for line in out:
        print(line)
    print(f"{len(out)} differences from {BASELINE.name}", file=sys.stderr)
    return 1 if out else 0


if __name__ == "__main__":
    sys.exit(main())
