"""Bus monitor: every frame decoded with the DBC (names, values, units, E2E status) — candump with meaning.

    python -m trunk_tools.bus.monitor [-i socketcan -c vcan0] [--count N] [--duration S] [--ids 0x181,..]
    python -m trunk_tools.bus.monitor --log FILE          (a candump -L .log, .asc or .blf file)

--json prints one JSON object per frame; --summary adds per-message counts and E2E verdicts at the end.
Exit status 0, 1 if a frame failed its DLC or E2E check (with --strict), 2 for a bus that cannot be opened.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from collections.abc import Iterable, Iterator

import can

from .args import BusOpenError, add_bus_arguments, open_bus
from ..protocol.can_log_file import LogFileError, read_can_log
from ..protocol.decode import Decoded, FrameDecoder, format_decoded


def parse_ids(text: str | None) -> set[int] | None:
    if not text:
        return None
    try:
        return {int(x, 0) for x in text.split(",") if x.strip()}
    except ValueError:
        raise SystemExit(f"can-monitor: error: --ids needs identifiers like 0x181,0x202, got {text!r}") from None


def bus_messages(bus: can.BusABC, count: int | None, duration_s: float | None) -> Iterator[can.Message]:
    end = time.monotonic() + duration_s if duration_s else None
    n = 0
    while count is None or n < count:
        timeout = 0.5 if end is None else end - time.monotonic()
        if timeout <= 0:
            return
        m = bus.recv(timeout=min(timeout, 0.5))
        if m is None:
            continue
        n += 1
        yield m


def decode_stream(messages: Iterable[can.Message], decoder: FrameDecoder | None = None,
                  ids: set[int] | None = None) -> Iterator[tuple[can.Message, Decoded | None]]:
    """(message, decoded) for every data frame; error and remote (RTR) frames come with None (the caller
    labels them from the message). The DBC's frames are all 11-bit: a 29-bit (extended) frame is never
    one of them, whatever its number, and comes as not in the DBC. E2E state spans all frames, filtered
    or not, as a receiver's would."""
    decoder = decoder or FrameDecoder()
    for m in messages:
        if m.is_error_frame or m.is_remote_frame:
            if ids is None:
                yield m, None
            continue
        if m.is_extended_id:
            if ids is None or m.arbitration_id in ids:
                yield m, Decoded(m.arbitration_id, bytes(m.data), error="29-bit extended id")
            continue
        d = decoder.decode(m.arbitration_id, m.data)
        if ids is None or m.arbitration_id in ids:
            yield m, d


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="can-monitor", description=__doc__.split("\n")[0])
    add_bus_arguments(p)
    p.add_argument("--log", help="decode a log file (candump -L .log, .asc, .blf) instead of a live bus")
    p.add_argument("--count", type=int, help="stop after N frames")
    p.add_argument("--duration", type=float, help="stop after S seconds (live bus)")
    p.add_argument("--ids", help="only these identifiers, e.g. 0x181,0x701")
    p.add_argument("--json", action="store_true", help="one JSON object per frame")
    p.add_argument("--summary", action="store_true", help="counts per message and E2E verdicts at the end")
    p.add_argument("--strict", action="store_true", help="exit 1 if any frame failed its DLC or E2E check")
    a = p.parse_args(argv)
    if a.count is not None and a.count <= 0:
        p.error(f"--count must be a positive number of frames, got {a.count}")
    if a.duration is not None and not 0 < a.duration < float("inf"):
        p.error(f"--duration must be a positive number of seconds, got {a.duration}")
    ids = parse_ids(a.ids)
    bus = None
    try:
        if a.log:
            try:
                source: Iterable[can.Message] = read_can_log(a.log)
            except LogFileError as e:
                print(f"can-monitor: error: {e}", file=sys.stderr)
                return 2
            if a.count:
                source = (m for i, m in zip(range(a.count), source))
        else:
            bus = open_bus(a)
            source = bus_messages(bus, a.count, a.duration)
        counts: Counter[str] = Counter()
        bad = 0
        t0 = None
        for m, d in decode_stream(source, ids=ids):
            t0 = m.timestamp if t0 is None else t0
            t = m.timestamp - t0
            if d is None and m.is_remote_frame and not m.is_error_frame:
                print(json.dumps({"t": t, "id": m.arbitration_id, "remote_frame": True, "dlc": m.dlc}) if a.json
                      else f"{t:12.6f}  {m.arbitration_id:03X}  [{m.dlc}]  REMOTE FRAME (RTR)")
                continue
            if d is None:
                print(json.dumps({"t": t, "error_frame": True}) if a.json else f"{t:12.6f}  ERROR FRAME {m.data.hex()}")
                bad += 1
                continue
            if m.is_extended_id:
                counts["29-bit extended"] += 1
                print(json.dumps({"t": t, **d.as_dict(), "extended_id": True}) if a.json else
                      f"{t:12.6f}  {m.arbitration_id:08X}  [{len(d.data)}]  {d.data.hex(' ').upper():<24}"
                      "  (29-bit extended id: not in the DBC)", flush=True)
                continue
            counts[(d.name or f"0x{d.can_id:03X}") + ("" if d.ok else " (bad)")] += 1
            bad += 0 if d.ok or d.name is None else 1
            print(json.dumps({"t": t, **d.as_dict()}) if a.json else format_decoded(d, t), flush=True)
        if a.summary:
            for name, n in sorted(counts.items()):
                print(f"# {name}: {n}", file=sys.stderr)
        return 1 if a.strict and bad else 0
    except BusOpenError as e:
        print(f"can-monitor: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    finally:
        if bus is not None:
            bus.shutdown()


if __name__ == "__main__":
    sys.exit(main())
