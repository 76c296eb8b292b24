"""The CLI's own list of commands, read from the `./trunk` script (its `main` dispatch), for the tests that
walk every command (test_outputs, test_exits): a command added to `./trunk` is walked by itself, and a
test fails until its outputs are declared in OUTPUTS (or it is declared to write none)."""
from __future__ import annotations

import ctypes
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from trunk_tools.build_tree import REPO_ROOT, child_env

TRUNK = REPO_ROOT / "trunk"
_DISPATCH = re.compile(r'^\s+([a-z][a-z-]*)\)\s.*exec "\$PY" -m trunk_tools\.entry (\S+)( --build "\$BUILD")?', re.M)
_ANY = re.compile(r"^\s+([a-z][a-z|-]*)\)", re.M)


@dataclass(frozen=True)
class Command:
    name: str
    target: str         # the module (or script) trunk_tools.entry runs
    takes_build: bool   # ./trunk adds --build


def commands() -> dict[str, Command]:
    """Every Python command of ./trunk, as its dispatch runs it."""
    text = TRUNK.read_text()
    main = text[text.index("\nmain() {"):]
    out = {}
    for m in _DISPATCH.finditer(main):
        target = m.group(2).replace('"$ROOT', str(REPO_ROOT)).strip('"')
        out[m.group(1)] = Command(m.group(1), target, bool(m.group(3)))
    return out


def all_names() -> set[str]:
    """Every command the dispatch knows (the shell's own ones too)."""
    text = TRUNK.read_text()
    main = text[text.index("\nmain() {"):]
    names = set()
    for m in _ANY.finditer(main):
        names |= {n for n in m.group(1).split("|") if not n.startswith("-")}
    return names - {"help"}


_PR_CAPBSET_DROP = 24
_CAP_DAC_OVERRIDE, _CAP_DAC_READ_SEARCH = 1, 2


def obey_modes() -> None:
    """In a child before its exec: a root process loses the capabilities that let it write into any
    folder, so it obeys a folder's mode bits as any user does (a 0555 folder is unwritable to it, and
    access() says so). Nothing for other users."""
    if os.geteuid() != 0:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (_CAP_DAC_OVERRIDE, _CAP_DAC_READ_SEARCH):
        if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def run(cmd: Command, args: list[str], build_dir: Path, umask: int | None = None, timeout: float = 300,
        modes_bind_root: bool = False, env_extra: dict[str, str] | None = None, **kw) -> subprocess.CompletedProcess:
    """The command as ./trunk runs it (through trunk_tools.entry), without the set-up check; under `umask`,
    with modes_bind_root a root process obeys folder modes (obey_modes); env_extra added to its environment."""
    argv = [sys.executable, "-m", "trunk_tools.entry", cmd.target]
    if cmd.takes_build:
        argv += ["--build", str(build_dir)]
    env = child_env()
    env["TRUNK_PROG"] = f"trunk {cmd.name}"
    env.update(env_extra or {})

    def pre():
        if umask is not None:
            os.umask(umask)
        if modes_bind_root:
            obey_modes()

    return subprocess.run(argv + args, capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=REPO_ROOT / "host_tools", preexec_fn=pre, **kw)
