"""The HIL session's child processes and what it reads of the kernel around them: each node and recorder
as a Proc (stderr in a file, stopped by its own pid only), the wait for a recorder's log to drain, the
kernel's UDP drop counters, and the JSON files the nodes leave."""
from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

from .. import build_tree


class SessionError(RuntimeError):
    """The session could not be set up (no CAN, no binaries, ...)."""


def binaries(build: Path) -> dict[str, Path]:
    out = {"fw": build_tree.trunk_fw(build), "twin": build_tree.trunk_twin(build),
           "gateway": build_tree.fault_gateway(build), "lcm_record": build_tree.lcm_record(build)}
    for p in out.values():
        if not p.is_file():
            raise SessionError(f"{p} is missing: build the project (./trunk setup)")
    return out


class Proc:
    """A child process with its stderr in a file; stopped by its own pid only."""

    def __init__(self, name: str, cmd: list[str], out_dir: Path, stdout: Path | None = None):
        self.name = name
        self.cmd = cmd
        self.err_path = out_dir / f"{name}.stderr"
        self._err = self.err_path.open("w")
        self._out = stdout.open("w") if stdout else subprocess.DEVNULL
        self.p = subprocess.Popen(cmd, stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL)
        self.killed = False

    def alive(self) -> bool:
        return self.p.poll() is None

    def send_signal(self, sig: int) -> None:
        if self.alive():
            self.p.send_signal(sig)
            if sig == signal.SIGKILL:
                self.killed = True

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 5.0) -> int:
        if self.alive():
            self.p.send_signal(sig)
            try:
                self.p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.killed = True
                self.p.wait()
        self.close()
        return self.p.returncode

    def close(self) -> None:
        for f in (self._err, self._out):
            if hasattr(f, "close"):
                f.close()

    def stderr_text(self) -> str:
        try:
            return self.err_path.read_text()
        except OSError:
            return ""


def udp_counters() -> dict[str, int]:
    """The kernel's UDP drop counters (/proc/net/snmp) and the packets dropped at the network backlog
    (/proc/net/softnet_stat, second column, summed over CPUs): where LCM's best-effort datagrams are lost."""
    out: dict[str, int] = {}
    try:
        lines = [l.split() for l in Path("/proc/net/snmp").read_text().splitlines() if l.startswith("Udp:")]
        names, values = lines[0][1:], lines[1][1:]
        for k in ("InDatagrams", "InErrors", "RcvbufErrors", "SndbufErrors", "MemErrors"):
            if k in names:
                out[k] = int(values[names.index(k)])
        out["BacklogDrops"] = sum(int(l.split()[1], 16) for l in Path("/proc/net/softnet_stat").read_text().splitlines())
    except (OSError, IndexError, ValueError):
        pass
    return out


def wait_drained(log: Path, quiet_s: float = 1.5, limit_s: float = 120.0) -> None:
    """A recorder (candump, trunk-lcm-record) may lag behind (a slow emulated CPU, a deep socket buffer):
    stopping it before its backlog is written would lose frames or messages. Wait until its log stops
    growing."""
    end = time.monotonic() + limit_s
    last, since = -1, time.monotonic()
    while time.monotonic() < end:
        size = log.stat().st_size if log.exists() else 0
        if size != last:
            last, since = size, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.2)


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None



def fw_key_args(sc: dict) -> list[str]:
    """trunk-fw's key: the published test key (a simulated robot; HostScript signs with it), unless the
    scenario gives its own --key-file / --test-key in fw_args."""
    given = sc.get("fw_args", [])
    return [] if "--key-file" in given or "--test-key" in given else ["--test-key"]
