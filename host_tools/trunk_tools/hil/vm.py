"""The micro-VM that gives a SocketCAN bus on machines whose kernel has none (architecture.md).

virtme-ng (`vng`, pinned in requirements.txt) boots Debian's kernel image (linux-image-amd64, with
can, can-raw and vcan as modules) with the host's own filesystem, read-only, plus the --rwdir folders:
the build tree and the venv are used inside as they are. QEMU runs in software emulation unless KVM is
known to work here: a KVM guest hung at boot on the project's machines, so KVM is probed once (a boot
with a timeout) and the verdict kept in .venv/.trunk-kvm-probe; TRUNK_VM_KVM=0/1 overrides it.

    python -m trunk_tools.hil.vm check          what is there, what is missing
    python -m trunk_tools.hil.vm run 'CMD'      run CMD in one VM boot (the repo's out/ is writable)
"""
from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..build_tree import OUT_DIR, VENV_DIR as VENV

# Set in the micro-VM's environment: everything there runs under software emulation (~70x slower, with
# stalls), which a node's timeouts must allow for.
EMULATED_ENV = "TRUNK_HIL_EMULATED"

KVM_PROBE_FILE = VENV / ".trunk-kvm-probe"
KVM_PROBE_TIMEOUT_S = 45.0


@dataclass(frozen=True)
class VmSupport:
    ok: bool
    kernel: Path | None
    reason: str  # what is missing, "" when ok


def _kernel_version(vmlinuz: Path) -> str:
    return vmlinuz.name[len("vmlinuz-"):]


def has_vcan_module(version: str) -> bool:
    base = Path("/lib/modules") / version / "kernel" / "drivers" / "net" / "can"
    return any(base.glob("vcan.ko*"))


def find_kernel() -> Path | None:
    """The newest /boot/vmlinuz-* whose modules include vcan."""
    candidates = sorted(Path("/boot").glob("vmlinuz-*"), key=lambda p: p.stat().st_mtime, reverse=True)
    for k in candidates:
        if has_vcan_module(_kernel_version(k)):
            return k
    return None


def vng_path() -> Path | None:
    p = VENV / "bin" / "vng"
    return p if p.is_file() else None


def support() -> VmSupport:
    missing = []
    kernel = find_kernel()
    if kernel is None:
        missing.append("a kernel image with vcan in /boot (Debian: linux-image-amd64)")
    if shutil.which("qemu-system-x86_64") is None:
        missing.append("qemu-system-x86_64 (Debian: qemu-system-x86)")
    if shutil.which("busybox") is None:
        missing.append("busybox (Debian: busybox-static), for the VM's initramfs")
    if vng_path() is None:
        missing.append("vng (virtme-ng in the venv)")
    if missing:
        return VmSupport(False, kernel, "missing " + "; ".join(missing) + ": run ./trunk setup")
    return VmSupport(True, kernel, "")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{VENV / 'bin'}:{env.get('PATH', '/usr/bin:/bin')}"  # vng calls virtme-run from there
    return env


def vng_command(kernel: Path, exec_cmd: str, rwdirs: list[Path], kvm: bool, memory: str = "1G",
                cpus: int = 2) -> list[str]:
    cmd = [str(vng_path()), "--run", str(kernel)]
    if not kvm:
        cmd.append("--disable-kvm")
    cmd += ["--force-9p", "--memory", memory, "--cpus", str(cpus)]
    for d in rwdirs:
        cmd += ["--rwdir", str(d)]
    return cmd + ["--exec", exec_cmd]


def kvm_usable(kernel: Path) -> bool:
    """Whether a KVM guest boots here (probed once with a timeout, then remembered)."""
    forced = os.environ.get("TRUNK_VM_KVM")
    if forced in ("0", "1"):
        return forced == "1"
    if not os.access("/dev/kvm", os.R_OK | os.W_OK):
        return False
    if KVM_PROBE_FILE.is_file():
        return KVM_PROBE_FILE.read_text().strip() == "ok"
    ok = False
    try:
        r = _run_group(vng_command(kernel, "true", [], kvm=True), KVM_PROBE_TIMEOUT_S)
        ok = r == 0
    except OSError:
        ok = False
    try:
        KVM_PROBE_FILE.write_text("ok\n" if ok else "hangs or fails\n")
    except OSError:
        pass
    return ok


# The reaper: a helper process in its own session that outlives this one. It reads lines on a pipe
# from this process ("group PGID", "ungroup PGID", "dir PATH", "done"); at end of file without "done"
# (this process ended in any way, SIGKILL included) it kills the process groups still registered (the
# VM, QEMU included) and removes the folders. Nothing a command starts outlives it.
_REAPER = r"""
import os, shutil, signal, sys

groups, dirs, done = set(), [], False
for line in sys.stdin:
    kind, _, arg = line.strip().partition(" ")
    if kind == "group": groups.add(int(arg))
    elif kind == "ungroup": groups.discard(int(arg))
    elif kind == "dir": dirs.append(arg)
    elif kind == "done": done = True
if not done:
    for g in groups:
        try: os.killpg(g, signal.SIGKILL)
        except OSError: pass
    for d in dirs: shutil.rmtree(d, ignore_errors=True)
"""


class Reaper:
    """Cleans up after this process even when it is killed (see _REAPER). close() ends it without effect."""

    def __init__(self, dirs: list[Path] | tuple = ()):
        r, w = os.pipe()
        try:
            self._proc = subprocess.Popen([sys.executable, "-c", _REAPER], stdin=r, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True)
        finally:
            os.close(r)
        self._w = os.fdopen(w, "w", buffering=1)
        for d in dirs:
            self.add_dir(d)

    def _send(self, line: str) -> None:
        try:
            self._w.write(line + "\n")
        except (OSError, ValueError):
            pass

    def add_dir(self, path: Path | str) -> None:
        self._send(f"dir {path}")

    def add_group(self, pgid: int) -> None:
        self._send(f"group {pgid}")

    def fileno(self) -> int:
        """The pipe's write end: a child registers its own group on it before it execs (run_supervised)."""
        return self._w.fileno()

    def remove_group(self, pgid: int) -> None:
        self._send(f"ungroup {pgid}")

    def close(self) -> None:
        self._send("done")
        try:
            self._w.close()
        except OSError:
            pass
        self._proc.wait()


_PR_SET_PDEATHSIG = 1


def _child_setup(reaper_fd: int | None = None) -> None:
    """In the child before exec: its own session (its group is killed as one), registered with the reaper
    from here (so no moment exists where the group runs unregistered), and SIGKILL when its parent dies
    (Linux prctl PR_SET_PDEATHSIG)."""
    os.setsid()
    if reaper_fd is not None:
        try:
            os.write(reaper_fd, f"group {os.getpid()}\n".encode())
        except OSError:
            pass
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        pass


def run_supervised(cmd: list[str], timeout_s: float, stdout=None, stderr=None, env: dict | None = None,
                   reaper: Reaper | None = None) -> int:
    """Runs cmd in its own process group and waits. On timeout, on any exception in this process (Ctrl-C,
    SIGTERM turned into KeyboardInterrupt/SystemExit by the command's handlers) the whole group (QEMU
    included) is killed; a reaper kills it when this process is killed outright. Returns the exit status,
    or -9 after a timeout."""
    reaper_fd = reaper.fileno() if reaper is not None else None
    p = subprocess.Popen(cmd, env=env if env is not None else _env(), stdout=stdout or subprocess.DEVNULL,
                         stderr=stderr or subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                         preexec_fn=lambda: _child_setup(reaper_fd))
    try:
        return p.wait(timeout_s)
    except subprocess.TimeoutExpired:
        _kill_group(p)
        return -9
    except BaseException:
        _kill_group(p)
        raise
    finally:
        if reaper is not None:
            reaper.remove_group(p.pid)


def _kill_group(p: subprocess.Popen) -> None:
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except OSError:
        pass
    p.wait()


def _run_group(cmd: list[str], timeout_s: float, stdout=None, stderr=None, reaper: Reaper | None = None) -> int:
    return run_supervised(cmd, timeout_s, stdout, stderr, reaper=reaper)


@dataclass(frozen=True)
class VmRun:
    exit_code: int      # of vng (the VM's command's status), -9 when it timed out
    wall_s: float
    kvm: bool
    log: Path           # the VM's console output


def run(exec_cmd: str, rwdirs: list[Path], log: Path, timeout_s: float = 900.0, reaper: Reaper | None = None) -> VmRun:
    """Boots the VM once and runs exec_cmd (a shell command line) in it; the VM ends with this process."""
    s = support()
    if not s.ok:
        raise RuntimeError(s.reason)
    kvm = kvm_usable(s.kernel)
    t0 = time.monotonic()
    with log.open("w") as f:
        code = _run_group(vng_command(s.kernel, exec_cmd, rwdirs, kvm), timeout_s, stdout=f, stderr=subprocess.STDOUT,
                          reaper=reaper)
    return VmRun(code, time.monotonic() - t0, kvm, log)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in ("check", "run"):
        print(__doc__)
        return 2
    s = support()
    if argv[0] == "check":
        print(f"kernel: {s.kernel}" if s.kernel else "kernel: none with vcan")
        print("micro-VM: ready" if s.ok else f"micro-VM: {s.reason}")
        return 0 if s.ok else 1
    out = OUT_DIR
    out.mkdir(exist_ok=True)
    r = run(" ".join(argv[1:]), [out], out / "vm-console.log")
    sys.stdout.write(r.log.read_text())
    print(f"(VM {'KVM' if r.kvm else 'software emulation'}, {r.wall_s:.1f} s, exit {r.exit_code})", file=sys.stderr)
    return r.exit_code


if __name__ == "__main__":
    sys.exit(main())
