"""trunk-sim, the SIL program, as every host tool runs it: `trunk-sim run ARGS --json [--trace CSV]`, the
result as a dict."""
from __future__ import annotations

import contextlib
import json
import subprocess
from pathlib import Path

# build_tree's names, not the trunk_tools package: the package's API (api.py) imports this module
from ..build_tree import BuildMissing, require
from ..build_tree import trunk_sim as trunk_sim_path
from ..outputs import writing


class TrunkSimError(RuntimeError):
    """trunk-sim is missing or did not give a result."""


def executable(build: Path | str | None = None) -> Path:
    try:
        return require(trunk_sim_path(build))
    except BuildMissing as e:
        raise TrunkSimError(str(e)) from None


def run(build: Path | str | None, args: list[str], trace: Path | None = None,
        timeout_s: float | None = None) -> dict:
    """The JSON result of `trunk-sim run ARGS` (with --trace when given). A run that ends in a failure
    outcome is a result; TrunkSimError when the program itself fails."""
    cmd = [str(executable(build)), "run", *args, "--json"]
    with contextlib.ExitStack() as stack:
        if trace is not None:  # through the one writer: the file appears only when the run wrote it whole
            cmd += ["--trace", str(stack.enter_context(writing(trace)))]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
        if proc.returncode != 0:
            raise TrunkSimError(proc.stderr.strip() or f"trunk-sim exited with {proc.returncode}")
        return json.loads(proc.stdout)


def check(build: Path | str | None, args: list[str]) -> None:
    """`trunk-sim run ARGS --check`: the run's own validation of every value (the same checks and messages
    as `sim run`), nothing run. ValueError with trunk-sim's error line when it refuses; the one validator
    every command that takes these values (sim run, hil, pil) asks before any work."""
    proc = subprocess.run([str(executable(build)), "run", *args, "--check"], capture_output=True, text=True,
                          timeout=60)
    if proc.returncode == 2:
        lines = proc.stderr.strip().splitlines() or ["trunk-sim refused the parameters"]
        raise ValueError(lines[-1].removeprefix("trunk-sim: error: "))
    if proc.returncode != 0:
        raise TrunkSimError(proc.stderr.strip() or f"trunk-sim --check exited with {proc.returncode}")
