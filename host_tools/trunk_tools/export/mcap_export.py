"""A run as MCAP for Foxglove and PlotJuggler: JSON messages, each topic with a JSON schema, every signal a
plottable number (value names beside the numbers, as `<signal>_name`).

Topics:
  /can/<MESSAGE>   every CAN frame of a HIL recording's candump.log, decoded with the DBC (cantools): the
                   signals (physical values), e2e (the receiver's CRC/alive-counter verdict where protected);
                   /can/FW_STATUS is the firmware's status. Frames not in the DBC go to /can/unknown.
  /lcm/<CHANNEL>   every message of the recording's lcm.log (the twin's states, status, parameters, result),
                   decoded with the lcm-gen'd types: the type's fields (arrays as arrays).
  /sim/trace       each row of a `sim run --trace` CSV (the SIL run): its columns.
log_time is the recording's: candump's timestamp, lcm-logger's receive time (publish_time: the message's
utime). A SIL trace has no wall clock: its t_s is put on the HIL recording's time base (t = 0 at the twin's
state of t_s = 0) when both are given, else counted from the trace's first row. NaN and infinities, which
JSON cannot carry, are written as null.
"""
from __future__ import annotations

import heapq
import json
import math
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .. import outputs
from ..protocol.candump_log import CandumpError, read_candump
from ..protocol.decode import FrameDecoder
from ..sim.trace import TraceError, read_trace


class ExportError(ValueError):
    """An input is missing or unreadable, or the output cannot be written."""


@dataclass(frozen=True)
class Topic:
    name: str
    schema_name: str
    schema: dict


@dataclass(frozen=True)
class Record:
    log_time_ns: int
    topic: Topic
    message: dict
    publish_time_ns: int


def _clean(v):
    """JSON-safe: NaN/inf as null, bytes as hex, sequences as lists."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (bytes, bytearray)):
        return bytes(v).hex()
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


NUMBER = {"type": ["number", "null"]}


def _object_schema(title: str, properties: dict, description: str = "") -> dict:
    s = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
         "properties": properties}
    if description:
        s["description"] = description
    return s


# ---- CAN (candump.log) ----

def can_topics(decoder: FrameDecoder) -> dict[int, Topic]:
    """One topic per DBC message: its signals (unit in the description), value names beside, e2e."""
    topics = {}
    for msg in decoder.db.messages:
        props: dict = {"t_s": {"type": "number", "description": "candump timestamp, s since the Unix epoch"}}
        for s in msg.signals:
            desc = " ".join(x for x in [s.comment or "", f"[{s.unit}]" if s.unit else ""] if x)
            props[s.name] = dict(NUMBER, description=desc) if desc else dict(NUMBER)
            if s.choices:
                props[f"{s.name}_name"] = {"type": ["string", "null"],
                                           "description": f"value name of {s.name}",
                                           "enum": [str(c) for c in s.choices.values()] + [None]}
        props["e2e"] = {"type": ["string", "null"], "description": "E2E check as the receiver sees it "
                        "(null: not a protected frame)"}
        props["error"] = {"type": ["string", "null"], "description": "wrong DLC or undecodable"}
        topics[msg.frame_id] = Topic(f"/can/{msg.name}", f"trunk_can.{msg.name}",
                                     _object_schema(msg.name, props, msg.comment or ""))
    return topics


UNKNOWN_CAN = Topic("/can/unknown", "trunk_can.unknown", _object_schema("unknown", {
    "t_s": {"type": "number"}, "id": {"type": "integer"}, "data": {"type": "string", "description": "hex"}},
    "frames whose id is not in the DBC"))


def can_records(candump: Path) -> Iterator[Record]:
    try:
        frames = read_candump(candump)
    except (OSError, CandumpError) as e:
        raise ExportError(f"{candump}: {getattr(e, 'strerror', None) or e}") from None
    decoder = FrameDecoder()
    topics = can_topics(decoder)
    for f in frames:
        t_ns = round(f.t_s * 1e6) * 1000  # candump has µs; the float holds them exactly, not ns
        topic = topics.get(f.can_id)
        if topic is None:
            yield Record(t_ns, UNKNOWN_CAN, {"t_s": f.t_s, "id": f.can_id, "data": f.data.hex()}, t_ns)
            continue
        d = decoder.decode(f.can_id, f.data)
        msg: dict = {"t_s": f.t_s}
        for name, raw in d.raw.items():
            msg[name] = _clean(raw)
            v = d.signals[name]
            if isinstance(v, str):
                msg[f"{name}_name"] = v
        msg["e2e"] = d.e2e.name if d.e2e is not None else None
        msg["error"] = d.error
        yield Record(t_ns, topic, msg, t_ns)


# ---- LCM (lcm.log) ----

_LCM_JSON = {"int8_t": "integer", "int16_t": "integer", "int32_t": "integer", "int64_t": "integer",
             "byte": "integer", "float": "number", "double": "number", "string": "string", "boolean": "boolean"}


def lcm_schema(cls) -> dict:
    """The JSON schema of an lcm-gen'd Python type, from its own field metadata."""
    props = {}
    for name, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        base = _LCM_JSON.get(typename, "object")
        item = {"type": [base, "null"]} if base == "number" else {"type": base}
        for _ in dims or []:
            item = {"type": "array", "items": item}
        props[name] = item
    return _object_schema(cls.__name__, props, (cls.__doc__ or "").strip())


def lcm_message(msg) -> dict:
    return {name: _clean(getattr(msg, name)) for name in msg.__slots__}


def lcm_types_by_fingerprint(types) -> dict[bytes, type]:
    out = {}
    for name in dir(types):
        cls = getattr(types, name)
        if name.startswith("lcmt_") and hasattr(cls, "_get_packed_fingerprint"):
            out[cls._get_packed_fingerprint()] = cls
    return out


def lcm_records(log_path: Path, types, skipped: Counter) -> Iterator[Record]:
    import lcm

    by_fp = lcm_types_by_fingerprint(types)
    topics: dict[tuple[str, type], Topic] = {}
    try:
        log = lcm.EventLog(str(log_path), "r")
    except (OSError, ValueError) as e:
        raise ExportError(f"{log_path}: cannot read the LCM log: {e}") from None
    try:
        for event in log:
            cls = by_fp.get(bytes(event.data[:8]))
            if cls is None:
                skipped[event.channel] += 1
                continue
            try:
                msg = cls.decode(event.data)
            except ValueError:
                skipped[event.channel] += 1
                continue
            key = (event.channel, cls)
            topic = topics.get(key)
            if topic is None:
                name = f"/lcm/{event.channel}" if not any(k[0] == event.channel for k in topics) \
                    else f"/lcm/{event.channel}/{cls.__name__}"
                topic = topics[key] = Topic(name, f"trunk_lcm.{cls.__name__}", lcm_schema(cls))
            t_ns = int(event.timestamp) * 1000
            utime = getattr(msg, "utime", 0)
            yield Record(t_ns, topic, lcm_message(msg), int(utime) * 1000 if utime > 0 else t_ns)
    finally:
        log.close()


def lcm_time_zero_ns(log_path: Path, types) -> int | None:
    """lcm-logger's receive time of the twin's state nearest t_s = 0 (the HIL run's t = 0), if any."""
    from ..hil.lcm_link import STATE_CHANNEL, twin_state_t_s
    import lcm

    best = None
    fp = types.lcmt_twin_state._get_packed_fingerprint()
    log = lcm.EventLog(str(log_path), "r")
    try:
        for event in log:
            if event.channel != STATE_CHANNEL or bytes(event.data[:8]) != fp:
                continue
            t = twin_state_t_s(event.data)
            if best is None or abs(t) < abs(best[0]):
                best = (t, int(event.timestamp) * 1000 - round(t * 1e9))
    finally:
        log.close()
    return best[1] if best is not None else None


# ---- SIL trace (sim run --trace) ----

def trace_records(csv_path: Path, t0_ns: int) -> Iterator[Record]:
    try:
        tr = read_trace(csv_path)
    except TraceError as e:
        raise ExportError(str(e)) from None
    cols = list(tr.columns)
    props = {c: dict(NUMBER) for c in cols}
    props["phase"] = {"type": "string"}
    topic = Topic("/sim/trace", "trunk_sim.trace",
                  _object_schema("trace", props, "one row of `trunk-sim run --trace` per control cycle (SI units)"))
    t = tr.t
    base = t0_ns if t0_ns is not None else -round(float(t[0]) * 1e9)
    for i in range(len(t)):
        msg = {c: _clean(float(tr.columns[c][i])) for c in cols}
        if tr.phase:
            msg["phase"] = tr.phase[i]
        t_ns = base + round(float(t[i]) * 1e9)
        yield Record(t_ns, topic, msg, t_ns)


# ---- The file ----

def export_mcap(out: str | Path, trace: str | Path | None = None, recording: str | Path | None = None,
                lcm_types_dir: str | Path | None = None) -> dict:
    """Writes the MCAP (through a temp file beside it, renamed when complete). Returns a summary:
    {"mcap": path, "messages": n, "topics": {topic: count}, "skipped_lcm": {channel: count}}."""
    if trace is None and recording is None:
        raise ExportError("nothing to export: give a trace CSV (--trace) and/or a HIL recording folder (--hil)")
    out = Path(out)
    rec_files = [Path(recording) / n for n in ("candump.log", "lcm.log")] if recording is not None else []
    try:
        outputs.check([("--mcap", out, "mcap")], inputs=[trace, *rec_files])
    except outputs.OutputError as e:
        raise ExportError(str(e)) from None
    streams: list[Iterator[Record]] = []
    skipped: Counter = Counter()
    t0_ns = None
    if recording is not None:
        rec = Path(recording)
        if not rec.is_dir():
            raise ExportError(f"{rec}: not a folder (a HIL recording: `trunk hil --record DIR`)")
        candump, lcm_log = rec / "candump.log", rec / "lcm.log"
        if not candump.is_file() and not lcm_log.is_file():
            raise ExportError(f"{rec}: neither candump.log nor lcm.log (a HIL recording: `trunk hil --record DIR`)")
        if candump.is_file():
            streams.append(can_records(candump))
        if lcm_log.is_file():
            from .. import build_tree
            from ..hil.lcm_link import LcmMissing, import_types

            try:
                types = import_types(lcm_types_dir if lcm_types_dir is not None else build_tree.lcm_python_dir())
            except LcmMissing as e:
                raise ExportError(str(e)) from None
            streams.append(lcm_records(lcm_log, types, skipped))
            t0_ns = lcm_time_zero_ns(lcm_log, types)
    if trace is not None:
        streams.append(trace_records(Path(trace), t0_ns))

    from mcap.writer import Writer

    counts: Counter = Counter()
    with outputs.open_writing(out, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="trunk_tools.export")
        channels: dict[str, int] = {}
        seq: Counter = Counter()
        for r in heapq.merge(*streams, key=lambda r: r.log_time_ns):
            ch = channels.get(r.topic.name)
            if ch is None:
                sid = w.register_schema(name=r.topic.schema_name, encoding="jsonschema",
                                        data=json.dumps(r.topic.schema).encode())
                ch = channels[r.topic.name] = w.register_channel(topic=r.topic.name, message_encoding="json",
                                                                  schema_id=sid)
            seq[ch] += 1
            w.add_message(channel_id=ch, log_time=r.log_time_ns, publish_time=r.publish_time_ns,
                          sequence=seq[ch], data=json.dumps(r.message, allow_nan=False).encode())
            counts[r.topic.name] += 1
        w.finish()
    return {"mcap": str(out), "messages": sum(counts.values()), "topics": dict(sorted(counts.items())),
            "skipped_lcm": dict(skipped)}
