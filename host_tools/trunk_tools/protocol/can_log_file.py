"""Reading CAN log files (.log candump -L, .asc Vector ASCII, .blf Vector binary, .csv) strictly.

python-can's readers skip what they cannot parse and stop quietly at a cut-off end, so a truncated or
foreign file reads as a shorter, complete recording. read_can_log() refuses those with one LogFileError
line naming the file and what is wrong (the caller prints it and exits 2):
  - not a regular file, empty, or a suffix python-can has no reader for
  - .log: a line that is not candump -L (with python-can's R/T direction), or no newline at the end
    (candump ends every line: a missing one means the file was cut)
  - .asc: no `Begin Triggerblock`, no final `End TriggerBlock` (truncated), or an event line that does
    not start with its time stamp
  - .blf: not a BLF header, or another size than the header announces (truncated, or never closed)
  - any parse error of python-can's reader
"""
from __future__ import annotations

import re
from pathlib import Path

import can

SUFFIXES = (".asc", ".blf", ".log", ".csv")

# candump -L: (seconds) interface id#data, id#R[len], id##flags+data (CAN FD); python-can adds R/T.
_CANDUMP_LINE = re.compile(
    r"^\(\d+\.\d+\)\s+\S+\s+[0-9A-Fa-f]{3,8}#(R\d?|[0-9A-Fa-f]*|#[0-9A-Fa-f][0-9A-Fa-f]*)(\s+[RT])?\s*$")
_ASC_EVENT = re.compile(r"^\s*(\d+\.\d+\s|//|$)")


class LogFileError(ValueError):
    """A CAN log that cannot be read completely: the message names the file and the problem."""


def check_log_suffix(path: str | Path) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise LogFileError(f"{path}: unknown log format {suffix or '(no suffix)'!r}; use one of {', '.join(SUFFIXES)}")
    return suffix


def _text(path: Path, kind: str) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise LogFileError(f"{path}: not a {kind} file (binary content)") from None


def _check_candump(path: Path) -> None:
    text = _text(path, "candump -L .log")
    for n, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not _CANDUMP_LINE.match(line):
            raise LogFileError(f"{path}:{n}: not a candump -L frame: {line[:60]!r}")
    if not text.endswith("\n"):
        raise LogFileError(f"{path}: truncated (the last line has no end)")


def _check_asc(path: Path) -> None:
    text = _text(path, "Vector ASCII .asc")
    lines = text.splitlines()
    begin = next((i for i, line in enumerate(lines) if line.lower().startswith("begin triggerblock")), None)
    if begin is None:
        raise LogFileError(f"{path}: not a Vector ASCII log (no 'Begin Triggerblock')")
    end = next((i for i in range(len(lines) - 1, begin, -1) if lines[i].strip()), None)
    if end is None or lines[end].strip().lower() != "end triggerblock":
        raise LogFileError(f"{path}: truncated (no 'End TriggerBlock' at the end)")
    for i in range(begin + 1, end):
        if not _ASC_EVENT.match(lines[i]):
            raise LogFileError(f"{path}:{i + 1}: not an ASC event line: {lines[i][:60]!r}")


def _check_blf(path: Path) -> None:
    from can.io.blf import BLFReader
    try:
        reader = BLFReader(str(path))
    except Exception as e:  # python-can raises struct.error, BLFParseError, ...
        raise LogFileError(f"{path}: not a BLF file ({e})") from None
    try:
        size = path.stat().st_size
        if reader.file_size != size:
            raise LogFileError(f"{path}: truncated or not closed ({size} bytes, the header says {reader.file_size})")
    finally:
        reader.stop()


def read_can_log(path: str | Path) -> list[can.Message]:
    """Every frame of the log, or LogFileError (see the module's docstring)."""
    p = Path(path)
    suffix = check_log_suffix(p)
    if not p.exists():
        raise LogFileError(f"{p}: no such file")
    if not p.is_file():
        raise LogFileError(f"{p}: not a regular file")
    if p.stat().st_size == 0:
        raise LogFileError(f"{p}: empty file (no CAN frames)")
    if suffix == ".log":
        _check_candump(p)
    elif suffix == ".asc":
        _check_asc(p)
    elif suffix == ".blf":
        _check_blf(p)
    try:
        reader = can.LogReader(str(p))
        try:
            messages = list(reader)
        finally:
            reader.stop()
    except LogFileError:
        raise
    except Exception as e:  # each python-can reader raises its own types on bad content
        raise LogFileError(f"{p}: unreadable {suffix} log ({type(e).__name__}: {e})") from None
    return messages
