"""`./trunk paper --dry-run`: the article's study set and its expected duration, nothing run."""
from __future__ import annotations

import re
import subprocess
import sys

from test_sweep import HOST_TOOLS, sweep_env


def test_paper_plans_the_article_study_set(build_dir, tmp_path):
    db = tmp_path / "p.sqlite"
    p = subprocess.run([sys.executable, "-m", "trunk_tools.paper", "--build", str(build_dir), "--db", str(db),
                        "--dry-run", "--workers", "2"], capture_output=True, text=True, timeout=300,
                       env=sweep_env(build_dir), cwd=HOST_TOOLS)
    assert p.returncode == 0, p.stderr
    # A, B, C: 20 K_low x 496 Ts; rigid: 496; model A again at Kd 1 and 50
    n = 3 * 20 * 496 + 496 + 2 * 20 * 496
    assert f"2 studies, {n} grid points, {n} not yet in" in p.stdout
    m = re.search(r"full grid at most ([\d.]+) (s|min|h); with --adaptive about ([\d.]+) (s|min|h)", p.stdout)
    assert m, p.stdout
    to_s = {"s": 1, "min": 60, "h": 3600}
    full, adaptive = float(m[1]) * to_s[m[2]], float(m[3]) * to_s[m[4]]
    assert 0 < adaptive < full
    assert not db.exists()  # nothing ran, no file created
