"""`trunk_tools.tune(...)`: `./trunk tune` from Python, with the command line's names; returns the answer's
document (the dict `--json` prints). Bad input raises ValueError with the command line's message."""
from __future__ import annotations

import io
from pathlib import Path


def tune(model: str = "A", *, robot_file: str | Path | None = None, uncertainty: str | Path | None = None,
         spread: str | None = None, objective: str = "quickest", min_success: float = 0.99, seed: int = 1,
         robots: int | None = None, verify_robots: int = 1000, trials: int = 30, polish: int = 12,
         kp: str = "100:2000:100", ts: str = "0.05:1.0:0.01", study: str | Path = "out/tune.db",
         report: str | Path | None = None, workers: int | None = None, scheduler: str | None = None,
         build: str | Path | None = None, quiet: bool = True) -> dict:
    """The recommended (K_low, Ts, K_high) for the robot under the uncertainty, with its re-measured success
    probability, peak hip torque, margin and the deterministic optimum beside it (README: "Tuning for the robot
    you have"). quiet: the progress lines are dropped (else on stderr)."""
    import sys

    from .cli import build_parser, solve
    argv = ["--model", model, "--objective", objective, "--min-success", repr(min_success), "--seed", str(seed),
            "--verify-robots", str(verify_robots), "--trials", str(trials), "--polish", str(polish), "--kp", kp,
            "--ts", ts, "--study", str(study)]
    for opt, v in (("--robot-file", robot_file), ("--uncertainty", uncertainty), ("--spread", spread),
                   ("--robots", robots), ("--report", report), ("--workers", workers), ("--scheduler", scheduler),
                   ("--build", build)):
        if v is not None:
            argv += [opt, str(v)]
    args = build_parser().parse_args(argv)
    try:
        return solve(args, io.StringIO() if quiet else sys.stderr)
    except ValueError as e:
        raise ValueError(str(e)) from None
