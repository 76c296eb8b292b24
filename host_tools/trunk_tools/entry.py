"""The one way every Python command of `./trunk` starts and ends: `python -m trunk_tools.entry MODULE ARGS`
(MODULE a dotted name or a .py path with a main(argv)). Before the command is even imported:

- SIGINT is Ctrl-C (KeyboardInterrupt) even where the process was started with it ignored (a background
  job of a script, a supervisor), SIGTERM and SIGHUP unwind the same way (finally blocks run: temporary
  files removed, the HIL session's micro-VM killed); the command then exits 130 (SIGINT) or 128 + the
  signal's number (SIGTERM 143) without a traceback;
- this process is the subreaper of everything it starts (Linux PR_SET_CHILD_SUBREAPER): after a signal
  or a failure every process still beneath it, in its own session or not, is ended (SIGTERM, then SIGKILL),
  so a signal to the pid a user or a supervisor knows (`./trunk`'s: the script execs this) ends it all;
- a failure the command did not report is one line `trunk MODULE: error: ...` (exit 1, never a
  traceback); with --json stdout is held and printed at the end, and after a failure (exit status other
  than 0 and 2, usage errors) it is one JSON document with an `error` field: the command's own with the
  field added (its last error line), or {"error", "exit"} where it printed no whole object.
"""
from __future__ import annotations

import ctypes
import importlib
import importlib.util
import io
import json
import os
import signal
import sys
import time

_PR_SET_CHILD_SUBREAPER = 36


class Terminated(BaseException):
    """SIGTERM / SIGHUP, raised where the command is, so it unwinds as for Ctrl-C."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum, frame):
    raise Terminated(signum)


def install_signals() -> None:
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for s in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, _on_signal)


def become_subreaper() -> None:
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def children(pid: int | None = None) -> list[int]:
    """The live processes whose parent is pid (default this one), from /proc."""
    pid = os.getpid() if pid is None else pid
    out = []
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for n in names:
        if not n.isdigit():
            continue
        try:
            fields = open(f"/proc/{n}/stat").read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(n))
    return out


def _reap() -> None:
    while True:
        try:
            if os.waitpid(-1, os.WNOHANG)[0] == 0:
                return
        except ChildProcessError:
            return


def end_descendants(grace_s: float = 3.0) -> None:
    """SIGTERM to every process beneath this one (their orphans come to this subreaper), SIGKILL after
    grace_s to what is left; reaped."""
    deadline = time.monotonic() + grace_s
    sig = signal.SIGTERM
    while True:
        _reap()
        kids = children()
        if not kids:
            return
        if time.monotonic() > deadline:
            sig = signal.SIGKILL
        for k in kids:
            try:
                os.kill(k, sig)
            except OSError:
                pass
        time.sleep(0.05)
        if sig == signal.SIGKILL and time.monotonic() > deadline + 2.0:
            _reap()
            return


class _Tee(io.TextIOBase):
    """Passes writes through (or, hold: keeps them until release()) and remembers whether anything was
    written (stdout) and the last line (stderr)."""

    def __init__(self, inner, hold: bool = False):
        self.inner, self.written, self.last = inner, False, ""
        self.held: list[str] | None = [] if hold else None

    def write(self, s):
        if s:
            self.written = True
            lines = [x for x in s.splitlines() if x.strip()]
            if lines:
                self.last = lines[-1]
        if self.held is not None:
            self.held.append(s)
            return len(s)
        return self.inner.write(s)

    def text(self) -> str:
        return "".join(self.held or ())

    def release(self, text: str) -> None:
        self.held = None
        self.inner.write(text)

    def flush(self):
        if self.held is None:
            return self.inner.flush()

    def fileno(self):
        return self.inner.fileno()

    def isatty(self):
        return self.inner.isatty()

    @property
    def encoding(self):
        return self.inner.encoding


def json_failure(text: str, code: int, reason: str) -> str:
    """What a --json command that failed (exit status other than 0 and 2) prints: its own document with
    an `error` field (and `exit`) added where it has none, or {"error", "exit"} where it printed no whole
    JSON object (nothing, or a document cut by a signal)."""
    try:
        doc = json.loads(text) if text.strip() else None
    except ValueError:
        doc = None
    if not isinstance(doc, dict):
        return json.dumps({"error": reason, "exit": code}) + "\n"
    doc.setdefault("error", reason)
    doc.setdefault("exit", code)
    return json.dumps(doc, indent=2 if "\n" in text.strip() else None) + "\n"


def load_main(target: str):
    if target.endswith(".py"):
        spec = importlib.util.spec_from_file_location(os.path.basename(target)[:-3], target)
        mod = importlib.util.module_from_spec(spec)
        sys.path.insert(0, os.path.dirname(os.path.abspath(target)))
        sys.modules[spec.name] = mod  # as an import does: dataclasses and pickle look the module up by name
        spec.loader.exec_module(mod)
    else:
        mod = importlib.import_module(target)
        if not hasattr(mod, "main"):  # a package run as `-m package`: its __main__'s main
            mod = importlib.import_module(f"{target}.__main__")
    return mod.main


def run(target: str, argv: list[str], prog: str | None = None) -> int:
    prog = prog or f"trunk {os.path.basename(target)[:-3] if target.endswith('.py') else target.rsplit('.', 1)[-1]}"
    wants_json = "--json" in argv
    out, err = _Tee(sys.stdout, hold=wants_json), _Tee(sys.stderr)  # --json: the document printed at the end
    sys.stdout, sys.stderr = out, err
    code: int
    clean = True
    try:
        main = load_main(target)
        r = main(argv)
        code = r if isinstance(r, int) else (0 if r is None else 1)
    except SystemExit as e:
        if e.code is None or isinstance(e.code, int):
            code = e.code or 0
        else:  # SystemExit("message"): the message is the error line
            print(e.code, file=sys.stderr)
            code = 1
    except KeyboardInterrupt:
        code, clean = 130, False
    except Terminated as e:
        code, clean = 128 + e.signum, False
    except BrokenPipeError:
        code, clean = 141, False
    except Exception as e:  # not reported by the command: one line, no traceback
        print(f"{prog}: error: {type(e).__name__}: {e}", file=sys.stderr)
        code, clean = 1, False
    finally:
        # The command is over: a second Ctrl-C or SIGTERM must not interrupt the clean-up below.
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)
    if not clean or children():
        end_descendants()
    text = out.text()
    if wants_json and code not in (0, 2):
        reason = {130: "interrupted (SIGINT)", 143: "terminated (SIGTERM)", 129: "hung up (SIGHUP)"}.get(code)
        text = json_failure(text, code, reason or err.last or f"exit status {code}")
    try:
        if wants_json:
            out.release(text)
        sys.stdout.flush()
    except (BrokenPipeError, ValueError):
        pass
    return code


def main() -> None:
    install_signals()
    become_subreaper()
    if len(sys.argv) < 2:
        print("usage: python -m trunk_tools.entry MODULE [ARGS...]", file=sys.stderr)
        sys.exit(2)
    target = sys.argv[1]
    prog = os.environ.pop("TRUNK_PROG", None)
    sys.argv = [target, *sys.argv[2:]]
    code = run(target, sys.argv[1:], prog)
    sys.stdout, sys.stderr = sys.__stdout__, sys.__stderr__
    if code in (129, 130, 141, 143):  # interrupted: no atexit hook of a library may print a traceback now
        for f in (sys.stdout, sys.stderr):
            try:
                f.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    main()
