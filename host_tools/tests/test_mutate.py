"""The mutation runner (./trunk mutate): a planted bug is reported killed and the source restored; a
mutant list that no longer matches the code is refused with one line."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from trunk_tools.build_tree import REPO_ROOT

MUTATE = REPO_ROOT / "tests" / "mutation" / "mutate.py"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(MUTATE), *args], capture_output=True, text=True, timeout=600)


def test_a_python_mutant_is_killed_and_the_source_restored(build_dir: Path) -> None:
    src = REPO_ROOT / "host_tools" / "trunk_tools" / "protocol" / "frame_bits.py"
    before = src.read_bytes()
    p = run("--only", "stuff_bit_not_in_run", "--json", "--build", str(build_dir))
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["killed"] == 1 and doc["ran"] == 1
    assert doc["mutants"][0]["result"] == "killed"
    assert src.read_bytes() == before


def test_a_stale_mutant_is_refused(tmp_path: Path, build_dir: Path) -> None:
    bad = tmp_path / "m.json"
    bad.write_text(json.dumps({"mutants": [{"id": "x", "file": "sim/run_monitor.cpp", "find": "no such code",
                                            "replace": "", "tests": [{"pytest": "tests/test_mutate.py"}]}]}))
    p = run("--mutants", str(bad), "--build", str(build_dir))
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "occurs 0 times" in p.stderr
