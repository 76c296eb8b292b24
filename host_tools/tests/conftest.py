"""Shared fixtures: where the CMake build is (./trunk uses build/; TRUNK_BUILD_DIR overrides)."""
from __future__ import annotations

from pathlib import Path

import pytest

from trunk_tools import build_tree


@pytest.fixture(scope="session")
def build_dir() -> Path:
    return build_tree.build_dir()


@pytest.fixture(scope="session")
def trunk_sim(build_dir: Path) -> Path:
    exe = build_tree.trunk_sim(build_dir)
    if not exe.exists():
        pytest.fail(f"{exe} is missing: build first (./trunk setup)")
    return exe


def pytest_configure(config):
    """SIGTERM to the test run unwinds it as Ctrl-C does (pytest's KeyboardInterrupt path): fixtures and
    finally blocks run, so a HIL test's session and its micro-VM (run_supervised) are killed with it."""
    import signal

    def on_term(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the run at once
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, on_term)
