"""The native SIL binding (`trunk_sil_native`, built by CMake into the build tree) and the code version
that every stored row carries: `git describe` of the checkout plus the SHA-256 of the binary itself, so
rows made by different code can be told apart even when the checkout is dirty.

Workers (local processes or Dask workers) call `run_chunk`, which imports the module from the folder
it is given once per process and returns the results with the worker's own binary hash.
"""
from __future__ import annotations

import hashlib
import importlib
import os
import socket
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

# build_tree's names, not the trunk_tools package: the package's API (api.py) imports this module
from ..build_tree import REPO_ROOT, native_module_dir

MODULE = "trunk_sil_native"


class NativeMissing(RuntimeError):
    """The binding is not built (or not importable)."""


def module_dir(build: Path | None = None) -> Path:
    return native_module_dir(build)


_loaded: dict[str, object] = {}


def load(mod_dir: Path | str):
    """Import trunk_sil_native from mod_dir (once per process)."""
    key = str(mod_dir)
    if key in _loaded:
        return _loaded[key]
    mod_dir = Path(mod_dir)
    if not any(mod_dir.glob(f"{MODULE}*.so")):
        raise NativeMissing(f"the SIL binding is not built in {mod_dir} (run ./trunk setup)")
    if key not in sys.path:
        sys.path.insert(0, key)
    try:
        mod = importlib.import_module(MODULE)
    except ImportError as e:
        raise NativeMissing(f"cannot import {MODULE} from {mod_dir}: {e}") from None
    if Path(mod.__file__).resolve().parent != mod_dir.resolve():
        raise NativeMissing(f"{MODULE} was already imported from {Path(mod.__file__).parent}, not {mod_dir}")
    _loaded[key] = mod
    return mod


def binary_sha256(mod) -> str:
    h = hashlib.sha256()
    with open(mod.__file__, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def git_describe() -> tuple[str, str]:
    """(describe, commit) of the checkout; 'unknown' outside git."""
    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True, text=True,
                                  timeout=10, check=True).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return "unknown"
    return git("describe", "--always", "--dirty", "--tags"), git("rev-parse", "HEAD")


@dataclass(frozen=True)
class CodeVersion:
    describe: str
    commit: str
    binary_sha256: str
    settle_snapshot: bool

    @property
    def label(self) -> str:
        return f"{self.describe}+bin.{self.binary_sha256[:12]}"


def code_version(mod) -> CodeVersion:
    describe, commit = git_describe()
    return CodeVersion(describe, commit, binary_sha256(mod), bool(mod.uses_settle_snapshot()))


def run_chunk(mod_dir: str, points: list[dict]) -> dict:
    """Worker entry: run the points (binding format) in order; results in the same order."""
    mod = load(mod_dir)
    sha = _loaded.setdefault(f"{mod_dir}#sha", binary_sha256(mod))
    results = mod.run_batch(points)
    return {"results": results, "binary_sha256": sha, "worker": f"{socket.gethostname()}:{os.getpid()}"}
