"""Bus logger and replayer (python-can's writers and readers), with python-can's bus options and configuration.

    python -m trunk_tools.bus.log record FILE.asc|FILE.blf|FILE.log [bus options] [--duration S] [--count N]
    python -m trunk_tools.bus.log replay FILE [bus options] [--speed X | --ignore-timestamps] [--skip S] [--start S]
    python -m trunk_tools.bus.log convert IN OUT          (e.g. a candump .log to .blf)

The format follows the file's suffix (.asc Vector ASCII, .blf Vector binary, .log candump -L, .csv; .asc.gz,
.log.gz and .csv.gz compressed, as python-can's own loggers offer them). replay's options mean what python-can's `can_player` options
mean: --skip S shortens every silence longer than S seconds to S, --ignore-timestamps (alias --fast) sends
back to back, --error-frames also sends error frames; --start S begins S seconds into the file, --speed X
plays X times as fast. A file written (record, convert) appears under its name only once complete.
Replayed command frames keep their recorded E2E counters: a firmware that heard them once rejects them
as repeated, as it should.

A recording's host frames (the DBC's frames the HOST sends: HOST_CMD, HOST_AUTH) are not replayed onto a
bus where the robot is, unless --allow-commands: before sending anything, replay listens for --listen-ms
(default 250 ms: 2.5 periods of the nodes' 100 ms heartbeats) and refuses (exit 2, one line) when it hears
a frame a robot node sends (the firmware's, the hip drive's, the winch's, the posture sensors': SYNC, HB_*,
HIP_FB, FW_STATUS, ...), as trunk-twin refuses a bus that already has the robot on it. The firmware would
refuse a replayed Arm/Start anyway (its freshness is not newer, or another boot's), but a replay that
commands a robot is never what a recording is for. can-utils' canplayer replays without any check.

Files are read strictly (protocol/can_log_file.py: a truncated, foreign or garbled log is an error, exit 2,
never a shorter recording) and written to a temporary file beside the destination that is renamed over it
only when complete: a failed conversion leaves an existing destination as it was, and converting a file
onto itself is refused.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import can
from can.util import channel2int

from trunk_can_protocol import dbc as dbc_mod

from .. import outputs
from ..protocol.can_log_file import LogFileError, read_can_log
from .args import CONFIG_EPILOG, BusOpenError, add_bus_arguments, describe, open_bus, parse_args


def record(bus: can.BusABC, path: str | Path, duration_s: float | None = None, count: int | None = None) -> int:
    """Writes what the bus carries to `path` until duration/count (or Ctrl-C); returns the number of frames.
    The file appears under its name when complete (an existing one is replaced only then)."""
    path = Path(path)
    n = 0
    end = time.monotonic() + duration_s if duration_s else None
    with outputs.writing(path) as tmp, can.Logger(str(tmp)) as writer:
        while count is None or n < count:
            timeout = 0.2 if end is None else min(0.2, end - time.monotonic())
            if timeout <= 0:
                break
            try:
                m = bus.recv(timeout=timeout)
            except KeyboardInterrupt:
                break  # Ctrl-C ends the recording: what was recorded is kept
            if m is not None:
                # BLF stores 16-bit channel numbers, taken from the digits of the channel's name: a name
                # whose digits do not fit (e.g. "test-…1234567") goes on the writer's default channel.
                c = channel2int(m.channel)
                if c is not None and not 0 <= c <= 0xFFFF:
                    m.channel = None
                writer(m)
                n += 1
    return n


def read_log(path: str | Path, strict: bool = True) -> list[can.Message]:
    """Every frame of the file; LogFileError if it is not a complete log (strict: a bad candump line too;
    else it is skipped, and the count said on stderr)."""
    skipped: list = []
    messages = read_can_log(path, strict, skipped)
    if skipped:
        print(f"can-log: {path}: {len(skipped)} bad lines skipped (first: line {skipped[0][0]}: {skipped[0][1]}; "
              "--strict refuses them)", file=sys.stderr)
    return messages


NODE_PHRASES = {"FW": "firmware", "HIP": "hip drive", "WINCH": "winch", "POSTURE": "posture sensors"}
DEFAULT_LISTEN_MS = 250.0  # 2.5 periods of the robot nodes' heartbeats (GenMsgCycleTime 100 ms), as trunk-twin's


def host_frame_ids(db) -> dict[int, str]:
    """The ids of the frames the host sends (the DBC's senders), and their names."""
    return {m.frame_id: m.name for m in db.messages if "HOST" in m.senders}


def robot_frame_ids(db) -> dict[int, tuple[str, str]]:
    """The ids of the frames the robot's nodes send: id -> (name, the node as a phrase)."""
    return {m.frame_id: (m.name, NODE_PHRASES.get(m.senders[0], m.senders[0]))
            for m in db.messages if m.senders and "HOST" not in m.senders}


def listen_for_robot(bus: can.BusABC, db, window_s: float) -> tuple[str, int, str] | None:
    """Receives for window_s (sends nothing); the first robot frame heard as (name, id, node), else None."""
    robot = robot_frame_ids(db)
    end = time.monotonic() + window_s
    while (left := end - time.monotonic()) > 0:
        m = bus.recv(timeout=left)
        if m is not None and not m.is_error_frame and not m.is_extended_id and m.arbitration_id in robot:
            name, node = robot[m.arbitration_id]
            return name, m.arbitration_id, node
    return None


class RobotOnBus(RuntimeError):
    """A replay that would send host command frames onto a bus where the robot is (one line)."""


def check_no_robot(bus: can.BusABC, messages: list[can.Message], where: str, path: str | Path,
                   listen_ms: float, start_s: float = 0.0) -> None:
    """RobotOnBus when the frames to be replayed hold host frames and a robot node is heard within listen_ms."""
    db = dbc_mod.load_db()
    host = host_frame_ids(db)
    t0 = messages[0].timestamp if messages else 0.0
    ours = [m for m in messages if m.arbitration_id in host and not m.is_extended_id and m.timestamp - t0 >= start_s]
    if not ours or listen_ms <= 0:
        return
    heard = listen_for_robot(bus, db, listen_ms / 1000.0)
    if heard is None:
        return
    name, frame_id, node = heard
    kinds = ", ".join(sorted({host[m.arbitration_id] for m in ours}))
    raise RobotOnBus(f"{name} heard on {where} (id 0x{frame_id:03x}, the {node}'s): this bus has the robot on it, "
                     f"and {path} holds {len(ours)} host command frames ({kinds}) that would command it; they are "
                     "not replayed (--allow-commands sends them; --listen-ms 0 skips this check)")


def replay(bus: can.BusABC, path: str | Path, speed: float | None = 1.0, skip_s: float = 86400.0,
           start_s: float = 0.0, error_frames: bool = False, strict: bool = True) -> int:
    """Sends the file's frames with their recorded spacing, `speed` times as fast (None: back to back),
    every silence longer than skip_s (file time) shortened to skip_s as can_player does, from start_s seconds
    into the file; error frames only with error_frames. Returns the number of frames sent."""
    messages = read_log(path, strict)
    if not messages:
        return 0
    t_file0 = messages[0].timestamp
    t0 = None          # file time of the first frame sent
    prev = None        # file time of the previous frame sent
    skipped = 0.0      # file seconds cut out of long silences
    wall0 = time.monotonic()
    n = 0
    for m in messages:
        if m.timestamp - t_file0 < start_s:
            continue
        if m.is_error_frame and not error_frames:
            continue
        if t0 is None:
            t0 = prev = m.timestamp
        if m.timestamp - prev > skip_s:
            skipped += (m.timestamp - prev) - skip_s
        prev = m.timestamp
        if speed:
            delay = (m.timestamp - t0 - skipped) / speed - (time.monotonic() - wall0)
            if delay > 0:
                time.sleep(delay)
        bus.send(can.Message(arbitration_id=m.arbitration_id, is_extended_id=m.is_extended_id,
                             is_remote_frame=m.is_remote_frame, is_error_frame=m.is_error_frame, dlc=m.dlc,
                             data=m.data, is_fd=m.is_fd, bitrate_switch=m.bitrate_switch))
        n += 1
    return n


def convert(src: str | Path, dst: str | Path, strict: bool = True) -> int:
    """Writes every frame of `src` to `dst` (formats from the suffixes); returns the number of frames.
    `src` is read completely first; `dst` is replaced only once the new file is complete."""
    outputs.check([("", dst, "can_log")], inputs=[src])
    messages = read_log(src, strict)
    with outputs.writing(dst) as tmp, can.Logger(str(tmp)) as writer:
        for m in messages:
            writer(m)
    return len(messages)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="can-log", description=__doc__, epilog=CONFIG_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("record", help="record the bus to a file", epilog=CONFIG_EPILOG)
    r.add_argument("file", help="the log to write; its suffix gives the format (.asc, .blf, .log, .csv, or .asc.gz, "
                                ".log.gz, .csv.gz compressed)")
    r.add_argument("--duration", type=float, help="stop after S seconds (default: until Ctrl-C)")
    r.add_argument("--count", type=int, help="stop after N frames")
    add_bus_arguments(r)
    pl = sub.add_parser("replay", help="send a recorded file onto the bus", epilog=CONFIG_EPILOG)
    pl.add_argument("file", help="the log to replay (any format python-can reads)")
    pl.add_argument("--speed", type=float, default=1.0, help="time scale: 2 plays twice as fast (default 1: as recorded)")
    pl.add_argument("--ignore-timestamps", "--fast", dest="fast", action="store_true",
                    help="send back to back, ignoring the timestamps (can_player --ignore-timestamps)")
    pl.add_argument("-s", "--skip", type=float, default=86400.0,
                    help="shorten every silence longer than S seconds to S, as can_player --skip (default 86400)")
    pl.add_argument("--start", type=float, default=0.0, help="begin S seconds into the file (default 0)")
    pl.add_argument("--error-frames", action="store_true", help="also send the file's error frames (as can_player)")
    pl.add_argument("--strict", action="store_true", help="a bad candump line is an error (default: skipped and counted)")
    pl.add_argument("--allow-commands", action="store_true",
                    help="send the recording's host frames (HOST_CMD, HOST_AUTH) even onto a bus where the robot's "
                         "nodes are heard (default: refused, exit 2)")
    pl.add_argument("--listen-ms", type=float, default=DEFAULT_LISTEN_MS,
                    help=f"listen this long for the robot's nodes before replaying host frames (default "
                         f"{DEFAULT_LISTEN_MS:g}; 0: no check)")
    add_bus_arguments(pl, filter_arg=False)
    c = sub.add_parser("convert", help="convert between log formats (by the files' suffixes)")
    c.add_argument("src", help="the log to read")
    c.add_argument("dst", help="the log to write (replaced only once complete)")
    c.add_argument("--strict", action="store_true", help="a bad candump line is an error (default: skipped and counted)")
    a = parse_args(p, argv)
    try:
        if a.command == "record":
            outputs.check([("", a.file, "can_log")])
            if a.duration is not None and not 0 < a.duration < float("inf"):
                raise LogFileError(f"--duration must be a positive number of seconds, got {a.duration}")
            if a.count is not None and a.count <= 0:
                raise LogFileError(f"--count must be a positive number of frames, got {a.count}")
        if a.command == "replay":
            if not (a.fast or 0 < a.speed < float("inf")):
                p.error("--speed must be > 0")
            if not (a.skip > 0 and 0 <= a.start < float("inf")):
                p.error("--skip must be > 0 and --start >= 0")
            if not 0 <= a.listen_ms < float("inf"):
                p.error(f"--listen-ms must be a number of milliseconds >= 0, got {a.listen_ms}")
            messages = read_log(a.file, a.strict)  # a bad file is refused before the bus is opened
        if a.command == "convert":
            if not Path(a.src).is_file():
                print(f"can-log: error: {a.src} does not exist", file=sys.stderr)
                return 2
            print(f"{convert(a.src, a.dst, a.strict)} frames written to {a.dst}")
            return 0
        bus = open_bus(a)
    except (BusOpenError, LogFileError, outputs.OutputError) as e:
        print(f"can-log: error: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        print(f"can-log: error: {e}", file=sys.stderr)
        return 2
    try:
        if a.command == "replay" and not a.allow_commands:
            check_no_robot(bus, messages, describe(a), a.file, a.listen_ms, a.start)
    except RobotOnBus as e:
        bus.shutdown()
        print(f"can-log: error: {e}", file=sys.stderr)
        return 2
    try:
        if a.command == "record":
            n = record(bus, a.file, a.duration, a.count)
            print(f"{n} frames recorded to {a.file}")
        else:
            n = replay(bus, a.file, None if a.fast else a.speed, a.skip, a.start, a.error_frames, a.strict)
            print(f"{n} frames replayed from {a.file}")
    except KeyboardInterrupt:
        pass
    except (OSError, ValueError) as e:
        print(f"can-log: error: {e}", file=sys.stderr)
        return 2
    finally:
        bus.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
