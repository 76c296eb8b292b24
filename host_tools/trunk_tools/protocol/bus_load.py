"""Worst-case CAN bus load computed from the DBC.

Every frame is counted at its shortest period: cyclic frames at GenMsgCycleTime, event frames at their
minimum interval GenMsgDelayTime. Frame length is the worst case with bit stuffing for a classical CAN 2.0A
(11-bit id) data frame, including the 3-bit intermission:

    bits(DLC) = 47 + 8*DLC + floor((34 + 8*DLC - 1) / 4)

47 = SOF 1 + id 11 + RTR 1 + IDE 1 + r0 1 + DLC 4 + CRC 15 + CRC delimiter 1 + ACK 2 + EOF 7 + intermission 3;
34 + 8*DLC bits (SOF .. CRC) are subject to stuffing, worst case one stuff bit per 4 after the first
(Davis, Burns, Bril, Lukkien: "Controller Area Network (CAN) schedulability analysis: refuted, revisited and
revised", 2007). The bitrate is the DBC's Baudrate attribute.

Every frame in the DBC is counted, including POSTURE_2 (only sent by trunks of more than four links).
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass

from trunk_can_protocol import dbc as dbc_mod

STANDARD_FRAME_FIXED_BITS = 47  # incl. 3 intermission bits
STUFFED_FIXED_BITS = 34


def worst_case_frame_bits(dlc: int) -> int:
    """Worst-case length on the wire of a standard (11-bit id) classical data frame, incl. intermission."""
    if not 0 <= dlc <= 8:
        raise ValueError(f"classical CAN DLC must be 0..8, got {dlc}")
    return STANDARD_FRAME_FIXED_BITS + 8 * dlc + (STUFFED_FIXED_BITS + 8 * dlc - 1) // 4


@dataclass(frozen=True)
class FrameLoad:
    name: str
    frame_id: int
    dlc: int
    send_type: str
    period_ms: int
    bits: int
    bits_per_s: float
    share_percent: float


@dataclass(frozen=True)
class BusLoad:
    bitrate_bps: int
    frames: list[FrameLoad]
    total_bits_per_s: float
    total_percent: float


def compute(db) -> BusLoad:
    bitrate = dbc_mod.bitrate_bps(db)
    frames = []
    for msg in sorted(db.messages, key=lambda m: m.frame_id):
        if msg.is_extended_frame or msg.is_fd:
            raise dbc_mod.DbcError(f"{msg.name}: only classical CAN 2.0A frames are supported")
        t = dbc_mod.timing(db, msg)
        bits = worst_case_frame_bits(msg.length)
        bits_per_s = bits * 1000.0 / t.worst_case_period_ms
        frames.append(FrameLoad(msg.name, msg.frame_id, msg.length, t.send_type, t.worst_case_period_ms,
                                bits, bits_per_s, 100.0 * bits_per_s / bitrate))
    total = sum(f.bits_per_s for f in frames)
    return BusLoad(bitrate, frames, total, 100.0 * total / bitrate)


def format_table(load: BusLoad) -> str:
    lines = [f"{'frame':<14}{'id':>7}{'dlc':>5}  {'type':<7}{'period ms':>10}{'bits':>6}{'bit/s':>10}{'share %':>9}"]
    for f in load.frames:
        lines.append(f"{f.name:<14}{f'0x{f.frame_id:03X}':>7}{f.dlc:>5}  {f.send_type:<7}{f.period_ms:>10}"
                     f"{f.bits:>6}{f.bits_per_s:>10.0f}{f.share_percent:>9.2f}")
    lines.append(f"total: {load.total_bits_per_s:.0f} bit/s of {load.bitrate_bps} bit/s = {load.total_percent:.2f} %"
                 " (worst case: bit stuffing, event frames at their minimum interval)")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="trunk bus-load",
        description="Worst-case CAN bus load from the DBC: every frame at its shortest period (cyclic: "
                    "GenMsgCycleTime, event: GenMsgDelayTime), worst-case bit stuffing, bitrate from the "
                    "DBC's Baudrate attribute.")
    p.add_argument("--dbc", default=str(dbc_mod.DBC_PATH),
                   help="DBC file (default: %(default)s)")
    p.add_argument("--max-percent", type=float, default=None, metavar="P",
                   help="exit with status 1 if the total load exceeds P percent (e.g. 60)")
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of a table")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.max_percent is not None and not 0 < args.max_percent <= 100:
        print(f"bus-load: error: --max-percent must be in (0, 100], got {args.max_percent}", file=sys.stderr)
        return 2
    try:
        load = compute(dbc_mod.load_db(args.dbc))
    except dbc_mod.DbcError as exc:
        print(f"bus-load: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        out = asdict(load)
        if args.max_percent is not None:
            out["max_percent"] = args.max_percent
            out["within_limit"] = load.total_percent <= args.max_percent
        print(json.dumps(out, indent=2))
    else:
        print(format_table(load))
    if args.max_percent is not None and load.total_percent > args.max_percent:
        print(f"bus-load: total {load.total_percent:.2f} % exceeds the limit of {args.max_percent:g} %",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
