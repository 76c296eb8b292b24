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

import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..build_tree import OUT_DIR, VENV_DIR as VENV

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


def _run_group(cmd: list[str], timeout_s: float, stdout=None, stderr=None) -> int:
    """Runs cmd in its own process group; on timeout that group (QEMU included) is killed. Returns the exit
    status, or -9 after a timeout."""
    p = subprocess.Popen(cmd, env=_env(), stdout=stdout or subprocess.DEVNULL, stderr=stderr or subprocess.DEVNULL,
                         stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        return p.wait(timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, 9)
        p.wait()
        return -9


@dataclass(frozen=True)
class VmRun:
    exit_code: int      # of vng (the VM's command's status), -9 when it timed out
    wall_s: float
    kvm: bool
    log: Path           # the VM's console output


def run(exec_cmd: str, rwdirs: list[Path], log: Path, timeout_s: float = 900.0) -> VmRun:
    """Boots the VM once and runs exec_cmd (a shell command line) in it."""
    s = support()
    if not s.ok:
        raise RuntimeError(s.reason)
    kvm = kvm_usable(s.kernel)
    t0 = time.monotonic()
    with log.open("w") as f:
        code = _run_group(vng_command(s.kernel, exec_cmd, rwdirs, kvm), timeout_s, stdout=f, stderr=subprocess.STDOUT)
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
