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
