"""Progress of a HIL session on stderr: the session (natively or inside the micro-VM) writes lines that begin
with "hil: " (the bus up, the twin's state changes, and its cycle and time every few seconds); the
`./trunk hil` process follows the session's console and prints those lines as they come, so a user sees the
boot, the settling and the cycles of a run that takes minutes under emulation."""
from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

PREFIX = "hil: "
EVERY_S = 5.0  # wall seconds between two cycle reports in one state


def say(text: str) -> None:
    """One progress line of the session (its stderr goes to the console that `./trunk hil` follows)."""
    print(PREFIX + text, file=sys.stderr, flush=True)


class StatusReporter:
    """Reports the twin's TRUNK_HIL_STATUS: each new state, and the cycle every EVERY_S within a state."""

    def __init__(self, name: str):
        self.name = name
        self._state = None
        self._last = 0.0

    def update(self, st) -> None:
        if st is None:
            return
        now = time.monotonic()
        if st.state != self._state or now - self._last >= EVERY_S:
            detail = f": {st.message}" if st.message and st.state != self._state else ""
            say(f"{self.name}: twin {st.state}, cycle {st.cycle}, t = {st.t_s:.3f} s{detail}")
            self._state, self._last = st.state, now


class ConsoleFollower:
    """Follows a growing console file from a thread and prints its progress lines on stderr."""

    def __init__(self, path: Path, prefix: str = "trunk hil: "):
        self.path, self.prefix = path, prefix
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self.first_line_s: float | None = None  # wall time from start to the session's first line
        self._t0 = time.monotonic()

    def _run(self) -> None:
        pos, buf = 0, ""
        while True:
            stopping = self._stop.is_set()
            try:
                with self.path.open("r", errors="replace") as f:
                    f.seek(pos)
                    chunk = f.read()
                    pos = f.tell()
            except OSError:
                chunk = ""
            buf += chunk
            *lines, buf = buf.split("\n")
            for line in lines:
                i = line.find(PREFIX)
                if i >= 0:
                    if self.first_line_s is None:
                        self.first_line_s = time.monotonic() - self._t0
                    print(self.prefix + line[i + len(PREFIX):].rstrip("\r"), file=sys.stderr, flush=True)
            if stopping:
                return
            self._stop.wait(0.5)

    def __enter__(self) -> ConsoleFollower:
        self._t.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._t.join()
