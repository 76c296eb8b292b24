"""A change of structure changes nothing a user sees: the runs, codec vectors and sweep rows recorded in
tests/invariant/baseline.json (before the architecture change) are reproduced bit for bit."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from trunk_tools.build_tree import REPO_ROOT

RECORDER = REPO_ROOT / "tests" / "invariant" / "record.py"


def test_behaviour_equals_the_recorded_baseline(build_dir: Path) -> None:
    proc = subprocess.run([sys.executable, str(RECORDER), "--build", str(build_dir), "--check"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, f"behaviour changed:\n{proc.stdout[-4000:]}\n{proc.stderr[-2000:]}"
