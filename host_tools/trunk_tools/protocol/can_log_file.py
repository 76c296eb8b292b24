"""Reading CAN log files (.log candump -L, .asc Vector ASCII, .blf Vector binary, .csv) strictly.

python-can's readers skip what they cannot parse and stop quietly at a cut-off end, so a truncated or
foreign file reads as a shorter, complete recording. read_can_log() refuses those with one LogFileError
line naming the file and what is wrong (the caller prints it and exits 2):
  - not a regular file, empty, or a suffix python-can has no reader for (each also as .gz, as python-can
    compresses them; .blf has no .gz form)
  - .log: read by the one candump parser (candump_log.parse_candump, as can-utils parses a line, bounded):
    strict, a bad line is an error; not strict, it is skipped and counted (never decoded into other bytes);
    no newline at the end (candump ends every line: a missing one means the file was cut), or no frame
    at all, is an error either way
  - .asc: no `Begin Triggerblock`, no final `End TriggerBlock` (truncated), or an event line that does
    not start with its time stamp
  - .blf: not a BLF header, or another size than the header announces (truncated, or never closed)
  - any parse error of python-can's reader
"""
from __future__ import annotations

import gzip
import re
import zlib
from pathlib import Path

import can

from ..outputs import KINDS
from .candump_log import CandumpError, parse_candump

SUFFIXES = KINDS["can_log"]
_ASC_EVENT = re.compile(r"^\s*(\d+\.\d+\s|//|$)")


class LogFileError(ValueError):
    """A CAN log that cannot be read completely: the message names the file and the problem."""


def check_log_suffix(path: str | Path) -> str:
    """The log's format suffix (.log, .asc.gz, ...), or LogFileError."""
    name = Path(path).name.lower()
    for suffix in sorted(SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix) and len(name) > len(suffix):
            return suffix
    got = "".join(Path(path).suffixes[-2:]) or "(no suffix)"
    raise LogFileError(f"{path}: unknown log format {got!r}; use one of {', '.join(SUFFIXES)}")


def _bytes(path: Path) -> bytes:
    data = path.read_bytes()
    if path.name.lower().endswith(".gz"):
        try:
            return gzip.decompress(data)
        except (OSError, EOFError, zlib.error) as e:
            raise LogFileError(f"{path}: not a complete gzip file ({e})") from None
    return data


def _text(path: Path, kind: str) -> str:
    try:
        return _bytes(path).decode("utf-8")
    except UnicodeDecodeError:
        raise LogFileError(f"{path}: not a {kind} file (binary content)") from None


def read_candump_messages(path: Path, strict: bool = True, skipped: list | None = None) -> list[can.Message]:
    try:
        log = parse_candump(_text(path, "candump -L .log"), path, strict)
    except CandumpError as e:
        raise LogFileError(str(e)) from None
    if not log.frames:
        raise LogFileError(f"{path}: no candump -L frame in it" + (f" ({len(log.skipped)} bad lines)" if log.skipped else ""))
    if skipped is not None:
        skipped.extend(log.skipped)
    return [can.Message(timestamp=f.t_s, arbitration_id=f.can_id, is_extended_id=f.extended,
                        is_remote_frame=f.remote, is_error_frame=f.error, is_fd=f.fd,
                        bitrate_switch=bool(f.fd_flags & 0x1), error_state_indicator=bool(f.fd_flags & 0x2),
                        dlc=f.dlc, data=f.data, channel=f.channel, is_rx=f.direction != "T")
            for f in log.frames]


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


def read_can_log(path: str | Path, strict: bool = True, skipped: list | None = None) -> list[can.Message]:
    """Every frame of the log, or LogFileError (see the module's docstring). skipped: a list to which the
    (line, why) of each bad candump line left out (not strict) is added."""
    p = Path(path)
    suffix = check_log_suffix(p)
    if not p.exists():
        raise LogFileError(f"{p}: no such file")
    if not p.is_file():
        raise LogFileError(f"{p}: not a regular file")
    if p.stat().st_size == 0:
        raise LogFileError(f"{p}: empty file (no CAN frames)")
    if suffix in (".log", ".log.gz"):
        return read_candump_messages(p, strict, skipped)
    if suffix in (".asc", ".asc.gz"):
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
