"""Bus monitor: every frame decoded with the DBC (names, values, units, E2E status) — candump with meaning.

    python -m trunk_tools.bus.monitor [python-can's bus options] [--count N] [--duration S] [--ids 0x181,..]
    python -m trunk_tools.bus.monitor --log FILE          (a candump -L .log, .asc, .blf, .csv, ... file)

--ids (and python-can's --filter) select frames first; --count then counts the frames shown. --json prints
one JSON document at the end ({"frames": [...], "counts": {...}, "bad": n}), --json-lines one JSON object
per frame as it comes; --summary adds per-message counts and E2E verdicts on stderr at the end.
Exit status 0, 1 if a frame failed its DLC or E2E check (with --strict), 2 for a bus or log that cannot be
opened or bad options.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from collections.abc import Iterable, Iterator

import can

from ..protocol.can_log_file import LogFileError, read_can_log
from .args import CONFIG_EPILOG, BusOpenError, add_bus_arguments, open_bus, parse_args
from ..protocol.decode import Decoded, FrameDecoder, format_decoded


def parse_ids(text: str | None) -> set[int] | None:
    if not text:
        return None
    try:
        return {int(x, 0) for x in text.split(",") if x.strip()}
    except ValueError:
        raise SystemExit(f"can-monitor: error: --ids needs identifiers like 0x181,0x202, got {text!r}") from None


def bus_messages(bus: can.BusABC, duration_s: float | None) -> Iterator[can.Message]:
    """What the bus delivers (python-can's --filter applied by the bus) until duration_s, or for ever."""
    end = time.monotonic() + duration_s if duration_s else None
    while True:
        timeout = 0.5 if end is None else end - time.monotonic()
        if timeout <= 0:
            return
        m = bus.recv(timeout=min(timeout, 0.5))
        if m is not None:
            yield m


def matches_filters(m: can.Message, filters: list[dict] | None) -> bool:
    """python-can's filter rule (BusABC._matches_filters) for frames read from a log."""
    if not filters:
        return True
    for f in filters:
        if "extended" in f and f["extended"] != m.is_extended_id:
            continue
        if (m.arbitration_id ^ f["can_id"]) & f["can_mask"] == 0:
            return True
    return False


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
    p = argparse.ArgumentParser(prog="can-monitor", description=__doc__, epilog=CONFIG_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_bus_arguments(p)
    p.add_argument("--log", help="decode a log file (any format python-can reads: candump -L .log, .asc, .blf, "
                                 ".csv, .trc, ...) instead of a live bus")
    p.add_argument("--count", type=int, help="stop after N frames shown (after --ids and --filter)")
    p.add_argument("--duration", type=float, help="stop after S seconds (live bus)")
    p.add_argument("--ids", help="only these identifiers, e.g. 0x181,0x701 (decimal or 0x hex)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true",
                     help='one JSON document at the end: {"frames": [...], "counts": {...}, "bad": n}')
    out.add_argument("--json-lines", action="store_true", help="one JSON object per frame, as it comes")
    p.add_argument("--summary", action="store_true", help="counts per message and E2E verdicts on stderr at the end")
    p.add_argument("--strict", action="store_true", help="exit 1 if any frame failed its DLC or E2E check; a bad "
                   "candump line in --log is an error (exit 2; without --strict it is skipped and counted)")
    a = parse_args(p, argv)
    if a.count is not None and a.count <= 0:
        p.error(f"--count must be a positive number of frames, got {a.count}")
    if a.duration is not None and not 0 < a.duration < float("inf"):
        p.error(f"--duration must be a positive number of seconds, got {a.duration}")
    ids = parse_ids(a.ids)
    bus = None
    counts: Counter[str] = Counter()
    frames: list[dict] = []
    bad = 0
    skipped: list = []
    try:
        if a.log:
            try:
                log = read_can_log(a.log, a.strict, skipped)
            except LogFileError as e:
                print(f"can-monitor: error: {e}", file=sys.stderr)
                return 2
            filters = getattr(a, "can_filters", None)
            source: Iterable[can.Message] = (m for m in log if matches_filters(m, filters))
        else:
            bus = open_bus(a)
            source = bus_messages(bus, a.duration)
        t0 = None
        shown = 0
        for m, d in decode_stream(source, ids=ids):  # --ids and --filter first, then --count
            if a.count is not None and shown >= a.count:
                break
            shown += 1
            t0 = m.timestamp if t0 is None else t0
            t = m.timestamp - t0
            if d is None and m.is_remote_frame and not m.is_error_frame:
                obj: dict = {"t": t, "id": m.arbitration_id, "remote_frame": True, "dlc": m.dlc}
                text = f"{t:12.6f}  {m.arbitration_id:03X}  [{m.dlc}]  REMOTE FRAME (RTR)"
            elif d is None:
                obj = {"t": t, "error_frame": True}
                text = f"{t:12.6f}  ERROR FRAME {m.data.hex()}"
                bad += 1
            elif m.is_extended_id:
                counts["29-bit extended"] += 1
                obj = {"t": t, **d.as_dict(), "extended_id": True}
                text = (f"{t:12.6f}  {m.arbitration_id:08X}  [{len(d.data)}]  {d.data.hex(' ').upper():<24}"
                        "  (29-bit extended id: not in the DBC)")
            else:
                counts[(d.name or f"0x{d.can_id:03X}") + ("" if d.ok else " (bad)")] += 1
                bad += 0 if d.ok or d.name is None else 1
                obj = {"t": t, **d.as_dict()}
                text = format_decoded(d, t)
            if a.json:
                frames.append(obj)
            else:
                print(json.dumps(obj) if a.json_lines else text, flush=True)
    except BusOpenError as e:
        print(f"can-monitor: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        pass
    except (OSError, ValueError, can.CanError) as e:
        print(f"can-monitor: error: {e}", file=sys.stderr)
        return 2
    finally:
        if bus is not None:
            bus.shutdown()
    if skipped:
        print(f"can-monitor: {a.log}: {len(skipped)} bad lines skipped (first: line {skipped[0][0]}: "
              f"{skipped[0][1]}; --strict refuses them)", file=sys.stderr)
    if a.json:
        print(json.dumps({"frames": frames, "counts": dict(sorted(counts.items())), "bad": bad,
                          "skipped_lines": len(skipped)}))
    if a.summary:
        for name, n in sorted(counts.items()):
            print(f"# {name}: {n}", file=sys.stderr)
    return 1 if a.strict and bad else 0


if __name__ == "__main__":
    sys.exit(main())
