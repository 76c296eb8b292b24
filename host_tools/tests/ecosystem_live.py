"""The README's live-bus lines of "With the ecosystem's tools", run on the HIL session's SocketCAN bus (a
scenario of kind "command" in test_hil.py: inside the micro-VM where the machine's kernel has no CAN).

    python ecosystem_live.py OUT --build BUILD [--iface vcan0]

1. While a short lockstep run goes over the bus (the transition scenario itself: trunk-fw, trunk-twin, the
   host's START, candump -L recording OUT/bus_run/candump.log), can-utils' `canbusload -e IFACE@BITRATE` prints
   the load each second (OUT/canbusload.txt), python-can's `can_logger` records (OUT/can_logger.log) and
   `cantools monitor` shows the decoded frames under a pseudo-terminal (its bytes in OUT/monitor.tty;
   screen() below reads its last screen from them).
2. With the nodes gone, python-can's `can_player --ignore-timestamps` replays can_logger's recording (its
   first REPLAY_FRAMES frames: python sends slowly in the VM) onto the bus while candump records what
   arrives (OUT/replay.log); then can-utils' `canplayer -t -I` replays candump's whole recording
   (OUT/canplayer.log).
OUT/ecosystem.json says how each tool ended; the frames are compared by the tests (test_hil.py).
"""
from __future__ import annotations

import argparse
import json
import os
import pty
import signal
import struct
import subprocess
import sys
import termios
import fcntl
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # this worktree's trunk_tools, whatever the venv points at

from trunk_tools.hil.processes import Proc, wait_drained  # noqa: E402
from trunk_tools.hil.scenarios.transition import EMULATED_LOCKSTEP_WAIT_MS, run_transition_scenario  # noqa: E402
from trunk_tools.hil.vcan import candump_buffer_args  # noqa: E402

DBC = HERE.parents[1] / "can_protocol" / "trunk.dbc"
BITRATE_BPS = 1_000_000  # the DBC's Baudrate (the tests read it from the DBC and compare)
# A short run (550 cycles: settle 0.1 s, 8·Ts = 0.4 s, hold 0.05 s); the firmware ends it in Hold. The twin
# waits as long as under emulation for the commands of a cycle, in the micro-VM or not: the python tools
# beside it starve the machine's two CPUs.
START = {"k_low": 200.0, "ts": 0.05, "k_high": 5000.0}
RUN = {"name": "ecosystem_run", "mode": "lockstep", "record": True, "timeout_s": 300, "start": START,
       "twin_args": ["--model", "A", "--ts", "0.05", "--settle", "0.2", "--hold", "0.05",
                     "--wait-ms", str(EMULATED_LOCKSTEP_WAIT_MS)],
       "fw_args": ["--silence-ms", "10000"]}
MONITOR_SIZE = (100, 160)  # rows, columns: every message of the run fits on the screen, a signal a line
CANBUSLOAD_INTERVAL_S = 1.0
REPLAY_FRAMES = 1000  # can_player's share of the recording (the whole run is canplayer's)


def venv_tool(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def wait_for_text(path: Path, text: str, limit_s: float) -> bool:
    end = time.monotonic() + limit_s
    while time.monotonic() < end:
        if path.exists() and text in path.read_text(errors="replace"):
            return True
        time.sleep(0.1)
    return False


class PtyProc:
    """A curses program on a pseudo-terminal of a fixed size; everything it writes is kept (read by a thread,
    so the program never blocks on a full terminal)."""

    def __init__(self, cmd: list[str], tty_log: Path, size: tuple[int, int]):
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", size[0], size[1], 0, 0))
        env = dict(os.environ, TERM="xterm", LINES=str(size[0]), COLUMNS=str(size[1]))
        self.p = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave, env=env, start_new_session=True)
        os.close(slave)
        self.master = master
        self.size = size
        self.data = bytearray()
        self.tty_log = tty_log
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except OSError:  # the program ended and closed its side
                return
            if not chunk:
                return
            with self._lock:
                self.data += chunk

    def screen(self) -> list[str]:
        with self._lock:
            data = bytes(self.data)
        return screen(data, *self.size)

    def wait_screen(self, pred, limit_s: float) -> bool:
        end = time.monotonic() + limit_s
        while time.monotonic() < end and self.p.poll() is None:
            if pred(self.screen()):
                return True
            time.sleep(0.5)
        return pred(self.screen())

    def quit(self, key: bytes, timeout_s: float) -> dict:
        """The program's own quit key, then its exit; SIGTERM, then SIGKILL, if it does not end."""
        killed = False
        try:
            os.write(self.master, key)
        except OSError:
            pass
        try:
            self.p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.p.terminate()
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                killed = True
                self.p.wait()
        self._reader.join(2.0)
        os.close(self.master)
        with self._lock:
            self.tty_log.write_bytes(bytes(self.data))
        return {"exit": self.p.returncode, "killed": killed}


def screen(tty: bytes, rows: int, cols: int) -> list[str]:
    """The text on the screen after a curses program (TERM=xterm) wrote `tty`: the VT100/xterm controls
    ncurses uses (cursor moves, erases, scroll region, insert/delete, repeat), attributes ignored. Enough to
    read cantools monitor's last screen; not a terminal emulator for anything else."""
    grid = [[" "] * cols for _ in range(rows)]
    y = x = 0
    top, bottom = 0, rows - 1
    saved = (0, 0)
    last = " "
    text = tty.decode("utf-8", errors="replace")
    i, n = 0, len(text)

    def scroll_up(k: int = 1) -> None:
        for _ in range(k):
            del grid[top]
            grid.insert(bottom, [" "] * cols)

    def scroll_down(k: int = 1) -> None:
        for _ in range(k):
            del grid[bottom]
            grid.insert(top, [" "] * cols)

    def put(ch: str) -> None:
        nonlocal x, y
        if x >= cols:  # xterm's pending wrap
            x = 0
            if y == bottom:
                scroll_up()
            else:
                y = min(y + 1, rows - 1)
        grid[y][x] = ch
        x += 1

    while i < n:
        c = text[i]
        i += 1
        if c == "\x1b":
            if i >= n:
                break
            c2 = text[i]
            i += 1
            if c2 == "[":
                j = i
                while j < n and not ("@" <= text[j] <= "~"):
                    j += 1
                if j >= n:
                    break
                params, final = text[i:j], text[j]
                i = j + 1
                priv = params.startswith("?")
                nums = [int(v) if v.isdigit() else 0 for v in params.lstrip("?>").split(";")] if params else []
                a = nums[0] if nums else 0
                a1 = max(a, 1)
                if priv or final in "mhlnc":
                    continue
                if final in "Hf":
                    y = min(max((nums[0] if nums and nums[0] else 1) - 1, 0), rows - 1)
                    x = min(max((nums[1] if len(nums) > 1 and nums[1] else 1) - 1, 0), cols - 1)
                elif final == "A":
                    y = max(y - a1, 0)
                elif final == "B":
                    y = min(y + a1, rows - 1)
                elif final == "C":
                    x = min(x + a1, cols - 1)
                elif final == "D":
                    x = max(min(x, cols - 1) - a1, 0)
                elif final == "G":
                    x = min(a1 - 1, cols - 1)
                elif final == "d":
                    y = min(a1 - 1, rows - 1)
                elif final == "K":
                    xs = {0: range(min(x, cols), cols), 1: range(0, min(x + 1, cols)), 2: range(cols)}.get(a, ())
                    for k in xs:
                        grid[y][k] = " "
                elif final == "J":
                    if a == 0:
                        for k in range(min(x, cols), cols):
                            grid[y][k] = " "
                        for r in range(y + 1, rows):
                            grid[r] = [" "] * cols
                    elif a in (2, 3):
                        grid = [[" "] * cols for _ in range(rows)]
                elif final == "X":
                    for k in range(min(x, cols), min(x + a1, cols)):
                        grid[y][k] = " "
                elif final == "@":
                    row = grid[y]
                    grid[y] = (row[:x] + [" "] * a1 + row[x:])[:cols]
                elif final == "P":
                    row = grid[y]
                    grid[y] = row[:x] + row[x + a1:] + [" "] * a1
                elif final == "L" and top <= y <= bottom:
                    for _ in range(a1):
                        del grid[bottom]
                        grid.insert(y, [" "] * cols)
                elif final == "M" and top <= y <= bottom:
                    for _ in range(a1):
                        del grid[y]
                        grid.insert(bottom, [" "] * cols)
                elif final == "S":
                    scroll_up(a1)
                elif final == "T":
                    scroll_down(a1)
                elif final == "r":
                    top = (nums[0] - 1) if nums and nums[0] else 0
                    bottom = (nums[1] - 1) if len(nums) > 1 and nums[1] else rows - 1
                    y = x = 0
                elif final == "b":
                    for _ in range(a1):
                        put(last)
            elif c2 == "7":
                saved = (y, x)
            elif c2 == "8":
                y, x = saved
            elif c2 == "M":
                if y == top:
                    scroll_down()
                else:
                    y = max(y - 1, 0)
            elif c2 == "D":
                if y == bottom:
                    scroll_up()
                else:
                    y += 1
            elif c2 == "E":
                x = 0
                if y == bottom:
                    scroll_up()
                else:
                    y += 1
            elif c2 in "()":
                i += 1  # the character set's designator
            elif c2 == "]":  # an OSC string, to BEL or ST
                while i < n and text[i] not in "\x07\x1b":
                    i += 1
                i += 1
            continue
        if c == "\r":
            x = 0
        elif c == "\n":
            if y == bottom:
                scroll_up()
            else:
                y = min(y + 1, rows - 1)
        elif c == "\b":
            x = max(min(x, cols - 1) - 1, 0)
        elif c == "\t":
            x = min((x // 8 + 1) * 8, cols - 1)
        elif c >= " " and c != "\x7f":
            put(c)
            last = c
    return ["".join(r).rstrip() for r in grid]


def ended(p: Proc) -> dict:
    return {"exit": p.p.returncode, "killed": p.killed, "stderr": p.stderr_text()[-2000:]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path, help="folder for the logs and ecosystem.json")
    ap.add_argument("--build", type=Path, required=True, help="the build folder (trunk-fw, trunk-twin)")
    ap.add_argument("--iface", default="vcan0", help="the session's SocketCAN interface (default vcan0)")
    ap.add_argument("--rmem-default", type=int, metavar="BYTES",
                    help="set the kernel's default socket receive buffer (net.core.rmem_default) for the python-can "
                         "tools while they run, and put it back after: under emulation a stalled python reader "
                         "would lose frames from the default 208 KiB (only in the micro-VM: it is global)")
    args = ap.parse_args(argv)
    out, iface = args.out, args.iface
    out.mkdir(parents=True, exist_ok=True)
    os.environ["PYTHONUNBUFFERED"] = "1"  # can_logger's "Connected to" line reaches its file at once
    facts: dict = {"iface": iface, "bitrate_bps": BITRATE_BPS, "monitor_size": MONITOR_SIZE, "wall_s": {}}
    procs: list[Proc] = []
    mon = None
    rmem = Path("/proc/sys/net/core/rmem_default")
    rmem_before = rmem.read_text().strip() if args.rmem_default else None
    t0 = time.monotonic()
    try:
        if args.rmem_default:
            rmem.write_text(str(args.rmem_default))
        # ---- 1. on the live run: canbusload, can_logger and cantools monitor ----
        busload = Proc("canbusload", ["canbusload", "-e", f"{iface}@{BITRATE_BPS}"], out,
                       stdout=out / "canbusload.txt")
        procs.append(busload)
        logger = Proc("can_logger", [venv_tool("can_logger"), "-i", "socketcan", "-c", iface, "-f",
                                     str(out / "can_logger.log")], out, stdout=out / "can_logger.stdout")
        procs.append(logger)
        mon = PtyProc([venv_tool("cantools"), "monitor", str(DBC), "-i", "socketcan", "-c", iface],
                      out / "monitor.tty", MONITOR_SIZE)
        facts["can_logger_connected"] = wait_for_text(out / "can_logger.stdout", "Connected to", 180.0)
        facts["monitor_up"] = mon.wait_screen(lambda sc: sc[0].startswith("Received: 0"), 180.0)
        facts["wall_s"]["tools_up"] = time.monotonic() - t0
        run = run_transition_scenario(dict(RUN, out=str(out / "bus_run")), args.build, iface)
        twin = run.get("twin") or {}
        facts["run"] = {"twin_exit": run.get("twin_exit"), "fw_exit": run.get("fw_exit"), "notes": run["notes"],
                        "cycles": twin.get("cycles"), "hil_ok": twin.get("hil_ok"),
                        "hil_failure": twin.get("hil_failure")}
        facts["wall_s"]["run"] = time.monotonic() - t0
        wait_drained(out / "can_logger.log", quiet_s=1.5, limit_s=120.0)
        time.sleep(CANBUSLOAD_INTERVAL_S * 1.5)  # canbusload prints the last second with frames
        logger.stop(signal.SIGINT, timeout_s=30.0)
        busload.stop(signal.SIGINT, timeout_s=10.0)
        facts["can_logger"], facts["canbusload"] = ended(logger), ended(busload)
        # The monitor's screen once it stops changing (it redraws when a frame came), then its own quit key.
        last, since = None, time.monotonic()
        while time.monotonic() - since < 2.0 and time.monotonic() - t0 < 600:
            cur = mon.screen()
            if cur != last:
                last, since = cur, time.monotonic()
            time.sleep(0.3)
        facts["cantools_monitor"] = mon.quit(b"q", 20.0)
        mon = None
        facts["wall_s"]["recorded"] = time.monotonic() - t0

        # ---- 2. replays onto the bus, recorded by candump ----
        dump = Proc("candump", ["candump", "-L", *candump_buffer_args(), iface], out, stdout=out / "replay.log")
        procs.append(dump)
        time.sleep(0.5)
        # can_player: the first REPLAY_FRAMES frames of can_logger's log (python sends slowly under emulation).
        head = (out / "can_logger.log").read_text().splitlines(keepends=True)[:REPLAY_FRAMES]
        (out / "can_logger_head.log").write_text("".join(head))
        player = subprocess.run([venv_tool("can_player"), "-i", "socketcan", "-c", iface, "--ignore-timestamps",
                                 str(out / "can_logger_head.log")], capture_output=True, text=True, timeout=300)
        facts["can_player"] = {"exit": player.returncode, "stderr": player.stderr[-2000:]}
        wait_drained(out / "replay.log", quiet_s=1.0)
        dump.stop(signal.SIGINT)
        facts["candump_replay"] = ended(dump)
        facts["wall_s"]["can_player"] = time.monotonic() - t0
        dump2 = Proc("candump2", ["candump", "-L", *candump_buffer_args(), iface], out,
                     stdout=out / "canplayer.log")
        procs.append(dump2)
        time.sleep(0.5)
        cp = subprocess.run(["canplayer", "-t", "-g", "0", "-I", str(out / "bus_run" / "candump.log")],
                            capture_output=True, text=True, timeout=300)
        facts["canplayer"] = {"exit": cp.returncode, "stderr": cp.stderr[-2000:]}
        wait_drained(out / "canplayer.log", quiet_s=1.0)
        dump2.stop(signal.SIGINT)
        facts["candump_canplayer"] = ended(dump2)
        facts["wall_s"]["canplayer"] = time.monotonic() - t0
    except (OSError, subprocess.TimeoutExpired) as e:
        facts["error"] = str(e)
    finally:
        if mon is not None:
            mon.quit(b"q", 5.0)
        for p in reversed(procs):
            p.stop(signal.SIGINT)
        if rmem_before is not None:
            rmem.write_text(rmem_before)
    facts["wall_s"]["total"] = time.monotonic() - t0
    (out / "ecosystem.json").write_text(json.dumps(facts, indent=1))
    return 0 if "error" not in facts else 1


if __name__ == "__main__":
    sys.exit(main())
