"""The robot's key on the host: `./trunk keygen` makes one, every host command that sends an authenticated
HOST_CMD (Arm, Start, ResetFaults; can_protocol/README.md) loads it here.

    ./trunk keygen [--out FILE] [--force]

A key is 128 random bits (os.urandom via secrets), stored as one line of 32 hex digits in a file readable by
its owner alone (mode 0600). keygen writes it to a temporary file of mode 0600 beside the destination and
links it in under its name only when complete, never over an existing file unless --force (the robot's
firmware holds a copy: replacing the host's locks the operator out until the firmware is flashed again).

Where the host's commands find it (add_key_arguments, key_from_args): --key-file FILE, else the file
$TRUNK_KEY_FILE names, else ~/.config/trunk/robot.key ($XDG_CONFIG_HOME/trunk/robot.key where that is set).
A file others may read or write (mode & 0o077) is refused with the fix (chmod 600 FILE); a malformed one is
refused with one line. --test-key selects the published test key (trunk_can_protocol.secoc.TEST_KEY) for a
simulated robot (SIL, HIL, PIL) and says so on stderr. A key is never printed, logged or recorded: HostKey's
repr shows where it came from, not its bytes.
"""
from __future__ import annotations

import argparse
import os
import re
import secrets
import stat
import sys
from dataclasses import dataclass, field
from pathlib import Path

from trunk_can_protocol import secoc

from . import outputs

KEY_ENV = "TRUNK_KEY_FILE"
KEY_MODE = 0o600
_HEX_LINE = re.compile(r"[0-9a-fA-F]{%d}" % (2 * secoc.KEY_BYTES))


class KeyFileError(ValueError):
    """A key that cannot be used: one line that says why and what fixes it."""


@dataclass(frozen=True)
class HostKey:
    """The key the host authenticates with, and where it came from (for messages: never the key)."""
    key: bytes = field(repr=False)
    is_test: bool
    source: str  # "the published test key (--test-key)" or the file's path

    def __post_init__(self) -> None:
        if len(self.key) != secoc.KEY_BYTES:
            raise KeyFileError(f"a robot key is {secoc.KEY_BYTES} bytes, got {len(self.key)}")


def published_test_key() -> HostKey:
    return HostKey(secoc.TEST_KEY, True, "the published test key (--test-key)")


def default_key_path() -> Path:
    """$TRUNK_KEY_FILE, else $XDG_CONFIG_HOME/trunk/robot.key, else ~/.config/trunk/robot.key."""
    if os.environ.get(KEY_ENV):
        return Path(os.environ[KEY_ENV]).expanduser()
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "trunk" / "robot.key"


def load_key_file(path: str | Path) -> HostKey:
    """The key in `path` (see the module's text), or KeyFileError with one line and the fix."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise KeyFileError(f"no key file {p}: make one with `./trunk keygen --out {p}` (and flash the same key into "
                           "the robot), or give --key-file FILE; a simulated robot takes --test-key") from None
    except OSError as e:
        raise KeyFileError(f"key file {p}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError(f"key file {p}: not a regular file")
    if st.st_mode & 0o077:
        raise KeyFileError(f"key file {p}: mode {stat.S_IMODE(st.st_mode):04o} lets others read or write it; "
                           f"a robot key must be readable by its owner alone: chmod 600 {p}")
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise KeyFileError(f"key file {p}: {e.strerror}") from None
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError:
        text = None
    line = text[:-1] if text is not None and text.endswith("\n") else text
    if line is None or not _HEX_LINE.fullmatch(line):
        # Never quote the content: it may be a key in another format.
        raise KeyFileError(f"key file {p}: not one line of {2 * secoc.KEY_BYTES} hex digits (a 128-bit key, as "
                           "`./trunk keygen` writes it)")
    return HostKey(bytes.fromhex(line), False, str(p))


def add_key_arguments(parser: argparse.ArgumentParser) -> None:
    """--key-file FILE and --test-key (exclusive)."""
    g = parser.add_argument_group("key (authenticated commands: Arm, Start, ResetFaults)")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--key-file", metavar="FILE",
                   help=f"the robot's key (default: ${KEY_ENV}, else ~/.config/trunk/robot.key; made by "
                        "`./trunk keygen`, mode 0600)")
    x.add_argument("--test-key", action="store_true",
                   help="the published test key, for a simulated robot (SIL, HIL, PIL) only; said on stderr")


def key_from_args(args: argparse.Namespace, prog: str) -> HostKey:
    """The key the options select (KeyFileError if it cannot be used); the test key is said on stderr."""
    if getattr(args, "test_key", False):
        print(f"{prog}: note: using the published test key (--test-key): for a simulated robot only",
              file=sys.stderr)
        return published_test_key()
    path = args.key_file if getattr(args, "key_file", None) else default_key_path()
    return load_key_file(path)


def generate() -> bytes:
    return secrets.token_bytes(secoc.KEY_BYTES)


def write_key_file(path: str | Path, key: bytes, force: bool = False) -> Path:
    """Writes `key` to `path` (mode 0600 from the start, complete before it appears; never over an
    existing file unless force). OutputError if the path cannot be written."""
    p = Path(path)
    outputs.check([("--out", p, "key")])
    if p.exists() and not force:
        raise outputs.OutputError(f"--out {p}: exists; a robot's key is not replaced without --force (the firmware "
                                  "holds a copy: the host would no longer match it)")
    with outputs.writing(p, mode=KEY_MODE, replace=force) as tmp:
        tmp.write_text(key.hex() + "\n", encoding="ascii")
    return p


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="trunk keygen", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", metavar="FILE",
                   help=f"where to write the key (default: ${KEY_ENV}, else ~/.config/trunk/robot.key, its folder "
                        "made with mode 0700)")
    p.add_argument("--force", action="store_true", help="replace an existing key file (the robot needs the new key)")
    a = p.parse_args(argv)
    path = Path(a.out) if a.out else default_key_path()
    try:
        if not a.out and not path.parent.exists():
            path.parent.mkdir(mode=0o700, parents=True)
        write_key_file(path, generate(), a.force)
    except outputs.OutputError as e:
        print(f"trunk keygen: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"trunk keygen: error: {path}: {e.strerror}", file=sys.stderr)
        return 2
    print(f"a new 128-bit key written to {path} (mode 0600); flash the same key into the robot's firmware")
    return 0


if __name__ == "__main__":
    sys.exit(main())
