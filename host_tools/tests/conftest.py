"""Shared fixtures: where the CMake build is (./trunk uses build/; TRUNK_BUILD_DIR overrides)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from trunk_tools import REPO_ROOT


@pytest.fixture(scope="session")
def build_dir() -> Path:
    return Path(os.environ.get("TRUNK_BUILD_DIR", REPO_ROOT / "build")).resolve()


@pytest.fixture(scope="session")
def trunk_sim(build_dir: Path) -> Path:
    exe = build_dir / "sim" / "apps" / "trunk-sim"
    if not exe.exists():
        pytest.fail(f"{exe} is missing: build first (./trunk setup)")
    return exe
