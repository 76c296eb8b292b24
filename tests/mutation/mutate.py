"""Mutation run: plants one plausible bug at a time in the source and checks that a test catches it.

Each mutant in mutants.json names a file, a snippet that occurs in it exactly once, its replacement, and
the tests that should catch it (a GoogleTest executable with its build target and filter, or a pytest
node). For each mutant the file is changed in place, the target rebuilt, the tests run; the mutant is
*killed* when a test fails, *survived* when all pass, *build_error* when it does not compile (a mutant to
mend). The file is restored after every mutant, on any error and on SIGINT/SIGTERM, and the touched targets
are rebuilt at the end.

    ./trunk mutate --quick          # the quick subset (a few minutes)
    ./trunk mutate                  # every mutant
    ./trunk mutate --only hip_pd_sign --json

Exit status: 0 every mutant killed, 1 some survived or did not build, 2 bad input (unknown mutant, a
snippet not found exactly once, uncommitted changes in a file to mutate).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MUTANTS = Path(__file__).with_name("mutants.json")
TEST_TIMEOUT_S = 600


class BadInput(Exception):
    pass


@dataclass
class Mutant:
    id: str
    file: str
    find: str
    replace: str
    tests: list[dict]
    quick: bool = False
    why: str = ""
    result: str = "not_run"
    seconds: float = 0.0
    detail: str = field(default="", repr=False)


# What a mutant in the list may say, and its JSON type (the rest are Mutant's results).
FIELD_TYPES = {"id": str, "file": str, "find": str, "replace": str, "tests": list, "quick": bool, "why": str}
JSON_NAMES = {str: "string", list: "list", bool: "true or false", dict: "object", int: "number", float: "number"}


def load(path: Path) -> list[Mutant]:
    try:
        raw = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise BadInput(f"cannot read {path}: {e}") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("mutants"), list):
        raise BadInput(f'{path}: not a mutant list (an object with a "mutants" list)')
    out = []
    for i, m in enumerate(raw["mutants"]):
        if not isinstance(m, dict):
            raise BadInput(f"{path.name}: mutant #{i}: not an object")
        for key, want in FIELD_TYPES.items():
            if key in m and not isinstance(m[key], want):
                raise BadInput(f"{path.name}: mutant #{i}: {key} must be {JSON_NAMES[want]}, not "
                               f"{JSON_NAMES.get(type(m[key]), 'null')}")
        if not all(isinstance(t, dict) for t in m.get("tests", [])):
            raise BadInput(f"{path.name}: mutant #{i}: each of its tests must be an object")
        try:
            out.append(Mutant(**m))
        except TypeError as e:
            raise BadInput(f"{path.name}: mutant #{i}: {e}") from None
    ids = [m.id for m in out]
    if len(set(ids)) != len(ids):
        raise BadInput(f"{path.name}: duplicate mutant ids")
    return out


def check(mutants: list[Mutant]) -> None:
    for m in mutants:
        src = ROOT / m.file
        if not src.is_file():
            raise BadInput(f"mutant {m.id}: no file {m.file}")
        n = src.read_text().count(m.find)
        if n != 1:
            raise BadInput(f"mutant {m.id}: its snippet occurs {n} times in {m.file} (must be once: mend the list)")
        if not m.tests:
            raise BadInput(f"mutant {m.id}: names no test")
    files = sorted({m.file for m in mutants})
    dirty = subprocess.run(["git", "status", "--porcelain", "--", *files], cwd=ROOT, capture_output=True,
                           text=True).stdout.strip()
    if dirty:
        raise BadInput(f"uncommitted changes in files to mutate (commit or stash them first): {dirty.splitlines()[0]}")


def build(build_dir: Path, targets: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(["cmake", "--build", str(build_dir), "-j", str(os.cpu_count() or 2), "--target", *targets],
                          capture_output=True, text=True)


def run_tests(m: Mutant, build_dir: Path, python: str) -> tuple[bool, str]:
    """True when every test passed (the mutant survived)."""
    for t in m.tests:
        if "gtest" in t:
            cmd = [str(build_dir / t["gtest"])]
            if t.get("filter"):
                cmd.append(f"--gtest_filter={t['filter']}")
            cwd = ROOT
        else:
            cmd = [python, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", t["pytest"]]
            cwd = ROOT / "host_tools"
        env = dict(os.environ, TRUNK_BUILD_DIR=str(build_dir))
        try:
            p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=TEST_TIMEOUT_S, env=env)
        except subprocess.TimeoutExpired:
            return False, f"{' '.join(cmd[-2:])}: timed out (counted as killed)"
        if p.returncode != 0:
            lines = (p.stdout + p.stderr).strip().splitlines()
            return False, lines[-1] if lines else f"exit {p.returncode}"
    return True, ""


def mutate_one(m: Mutant, build_dir: Path, python: str) -> None:
    src = ROOT / m.file
    original = src.read_text()
    t0 = time.monotonic()
    try:
        src.write_text(original.replace(m.find, m.replace, 1))
        targets = sorted({t["target"] for t in m.tests if "target" in t})
        if targets:
            b = build(build_dir, targets)
            if b.returncode != 0:
                m.result, m.detail = "build_error", (b.stdout + b.stderr).strip().splitlines()[-1]
                return
        survived, detail = run_tests(m, build_dir, python)
        m.result, m.detail = ("survived" if survived else "killed"), detail
    finally:
        src.write_text(original)
        m.seconds = time.monotonic() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="trunk mutate", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="only the mutants marked quick")
    ap.add_argument("--only", metavar="ID[,ID...]", help="only these mutants")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    ap.add_argument("--build", type=Path, default=ROOT / "build", help="the CMake build tree (default build/)")
    ap.add_argument("--mutants", type=Path, default=MUTANTS, help="the mutant list (default tests/mutation/mutants.json)")
    ns = ap.parse_args(argv)
    try:
        mutants = load(ns.mutants)
        if ns.only:
            want = ns.only.split(",")
            unknown = sorted(set(want) - {m.id for m in mutants})
            if unknown:
                raise BadInput(f"unknown mutant(s): {', '.join(unknown)} (see --list)")
            mutants = [m for m in mutants if m.id in want]
        elif ns.quick:
            mutants = [m for m in mutants if m.quick]
        if ns.list and ns.json:
            print(json.dumps([{"id": m.id, "quick": m.quick, "file": m.file, "why": m.why} for m in mutants]))
            return 0
        if ns.list:
            for m in mutants:
                print(f"{m.id:28s} {'quick' if m.quick else '     '} {m.file}: {m.why}")
            return 0
        check(mutants)
    except BadInput as e:
        print(f"trunk mutate: error: {e}", file=sys.stderr)
        return 2

    # The tests must pass on the unmutated code, or a "kill" means nothing.
    targets = sorted({t["target"] for m in mutants for t in m.tests if "target" in t})
    if targets and build(ns.build, targets).returncode != 0:
        print("trunk mutate: error: the unmutated targets do not build", file=sys.stderr)
        return 2
    specs = {json.dumps(t, sort_keys=True): t for m in mutants for t in m.tests}
    for key, t in specs.items():
        ok, detail = run_tests(Mutant("baseline", "", "", "", [t]), ns.build, sys.executable)
        if not ok:
            print(f"trunk mutate: error: a test fails without any mutant: {key}: {detail}", file=sys.stderr)
            return 2

    def on_signal(signum, _frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)
    signal.signal(signal.SIGTERM, on_signal)
    t0 = time.monotonic()
    interrupted = False
    try:
        for i, m in enumerate(mutants, 1):
            print(f"[{i}/{len(mutants)}] {m.id} ({m.file}) ...", end=" ", file=sys.stderr, flush=True)
            mutate_one(m, ns.build, sys.executable)
            print(f"{m.result} in {m.seconds:.0f} s", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        interrupted = True
        print("\ntrunk mutate: interrupted; sources restored", file=sys.stderr)
    finally:
        targets = sorted({t["target"] for m in mutants if m.result != "not_run" for t in m.tests if "target" in t})
        if targets:
            print("trunk mutate: rebuilding the unmutated targets", file=sys.stderr)
            build(ns.build, targets)
    ran = [m for m in mutants if m.result in ("killed", "survived")]
    killed = sum(m.result == "killed" for m in ran)
    rate = killed / len(ran) if ran else 0.0
    if ns.json:
        print(json.dumps({"kill_rate": rate, "killed": killed, "ran": len(ran), "wall_s": time.monotonic() - t0,
                          "mutants": [{"id": m.id, "file": m.file, "result": m.result, "seconds": round(m.seconds, 1),
                                       "detail": m.detail} for m in mutants]}, indent=1))
    else:
        for m in mutants:
            print(f"{m.id:28s} {m.result:12s} {m.seconds:6.0f} s  {m.file}")
        print(f"killed {killed} of {len(ran)} ({100 * rate:.0f} %) in {time.monotonic() - t0:.0f} s")
    if interrupted:
        return 130
    return 0 if killed == len(mutants) else 1


if __name__ == "__main__":
    sys.exit(main())
