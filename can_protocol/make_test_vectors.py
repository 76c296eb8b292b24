#!/usr/bin/env python3
"""Produce can_protocol/test_vectors.json ONCE: signal values <-> frame bytes for every message of the DBC.

The bytes come from cantools' encoder (double precision, the DBC's scaling), the E2E CRC/counter of the
command frames from trunk_can_protocol.e2e. The committed JSON is the reference: the C++ test
(codec_vectors_test.cpp, the generated float codec) and pytest (cantools) both check it byte for byte, so
a codec or DBC change that alters bytes fails them. Regenerating it is a deliberate act (--force) to be
reviewed in the diff.

Physical values are chosen away from half-way points between two raw steps (cantools rounds half to
even, C's roundf half away from zero, and a float codec cannot resolve a tie): the script refuses values
within 10 % of a step from a tie.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from trunk_can_protocol import dbc as dbc_mod
from trunk_can_protocol import e2e

HERE = Path(__file__).resolve().parent

# Hand-picked cases per message: (case name, signal values). Signals not given are 0; Crc and
# AliveCounter of E2E frames are filled in by protect(); "_counter" is the alive counter to use.
CASES: dict[str, list[tuple[str, dict]]] = {
    "SYNC": [("counter 17", {"SyncCounter": 17})],
    "EMCY_FW": [("host abort", {"ErrorCode": 0x1000, "ErrorRegister": 0x01, "FaultFlags": 0x0080, "Detail": 0x123456})],
    "EMCY_HIP": [("drive fault", {"ErrorCode": 0x2310, "ErrorRegister": 0x03, "FaultFlags": 0x0010, "Detail": 0xABCDEF})],
    "EMCY_WINCH": [("winch fault", {"ErrorCode": 0x5000, "ErrorRegister": 0x81, "FaultFlags": 0x0020, "Detail": 1})],
    "EMCY_POSTURE": [("sensor fault", {"ErrorCode": 0xFF00, "ErrorRegister": 0x80, "FaultFlags": 0x0008, "Detail": 0})],
    "HOST_CMD": [
        ("start article", {"Command": 1, "KLow": 100.0, "Ts": 1.5, "KHigh": 5000.0, "_counter": 3}),
        ("start Ts min", {"Command": 1, "KLow": 250.7, "Ts": 0.01, "KHigh": 4321.9, "_counter": 4}),
        ("start Ts max", {"Command": 1, "KLow": 1000.0, "Ts": 60.0, "KHigh": 2000.0, "_counter": 9}),
        ("abort", {"Command": 2, "_counter": 14}),
        ("reset faults", {"Command": 3, "_counter": 15}),
        ("arm", {"Command": 4, "_counter": 2}),
    ],
    "HOST_AUTH": [
        ("first of a boot", {"Freshness": 1, "Mac": 0x1122334455}),
        ("counter max", {"Freshness": 0xFFFFFF, "Mac": 0xFFFFFFFFFF}),
    ],
    "FW_AUTH": [
        ("armed", {"BootNonce": 0xDEADBEEF, "Freshness": 7, "Armed": 1, "LockedOut": 0, "TestKey": 1,
                   "AuthRejected": 0}),
        ("locked out", {"BootNonce": 1, "Freshness": 0xFFFFFF, "Armed": 0, "LockedOut": 1, "TestKey": 0,
                        "AuthRejected": 31}),
    ],
    "FW_STATUS": [("running", {"State": 2, "CmdResult": 0, "FaultFlags": 0, "RxRejected": 3, "RxUnknown": 1024,
                               "StatusCounter": 200}),
                  ("fault", {"State": 5, "CmdResult": 1, "FaultFlags": 0x0083, "RxRejected": 65535,
                             "RxUnknown": 7, "StatusCounter": 255}),
                  ("auth failed", {"State": 1, "CmdResult": 9, "FaultFlags": 0, "RxRejected": 0,
                                   "RxUnknown": 0, "StatusCounter": 12})],
    "HIP_FB": [
        ("+2pi +50 +3000", {"Angle": 6.28319, "Velocity": 50.0, "Torque": 3000.0, "DriveState": 1, "AliveCounter": 7}),
        ("-2pi -50 -3000", {"Angle": -6.28319, "Velocity": -50.0, "Torque": -3000.0, "DriveState": 1, "AliveCounter": 8}),
        ("pi/4 off-grid", {"Angle": math.pi / 4, "Velocity": -1.2345678, "Torque": 12.34, "DriveState": 2,
                           "AliveCounter": 15}),
        ("pi/2 small", {"Angle": math.pi / 2, "Velocity": 0.002, "Torque": -0.1, "DriveState": 3, "AliveCounter": 0}),
    ],
    "WINCH_FB": [
        ("5000 N", {"Tension": 5000.0, "WinchState": 1, "_counter": 5}),
        ("1234.5 N", {"Tension": 1234.5, "WinchState": 2, "_counter": 12}),
        ("0.1 N", {"Tension": 0.1, "WinchState": 3, "_counter": 15}),
    ],
    "POSTURE_1": [
        ("+-pi", {"Link1Pitch": 3.1416, "Link2Pitch": -3.1416, "Link3Pitch": math.pi / 2, "Link4Pitch": -0.0001}),
        ("mixed", {"Link1Pitch": 1.0, "Link2Pitch": 0.5, "Link3Pitch": -0.25, "Link4Pitch": -2.9}),
    ],
    "POSTURE_2": [
        ("+-pi", {"Link5Pitch": -3.1416, "Link6Pitch": 3.1416, "Link7Pitch": -math.pi / 3, "Link8Pitch": 0.0001}),
    ],
    "HIP_CMD": [
        ("enable -1 Nm", {"Enable": 1, "TorqueCmd": -1.0, "_counter": 1}),
        ("enable +3000 Nm", {"Enable": 1, "TorqueCmd": 3000.0, "_counter": 15}),
        ("enable -3000 Nm", {"Enable": 1, "TorqueCmd": -3000.0, "_counter": 0}),
        ("disabled", {"Enable": 0, "TorqueCmd": 0.0, "_counter": 6}),
        ("quick stop", {"Enable": 0, "QuickStop": 1, "TorqueCmd": 0.0, "_counter": 9}),
    ],
    "WINCH_CMD": [
        ("enable 500 N", {"Enable": 1, "TensionCmd": 500.0, "_counter": 5}),
        ("enable 5000 N", {"Enable": 1, "TensionCmd": 5000.0, "_counter": 10}),
        ("enable 123.4 N", {"Enable": 1, "TensionCmd": 123.4, "_counter": 11}),
    ],
    "HB_FW": [("operational", {"NmtState": 5, "Fault": 0}), ("pre-op fault", {"NmtState": 127, "Fault": 1})],
    "HB_HIP": [("operational", {"NmtState": 5, "Fault": 0})],
    "HB_WINCH": [("stopped fault", {"NmtState": 4, "Fault": 1})],
    "HB_POSTURE": [("boot-up", {"NmtState": 0, "Fault": 0})],
}


def physical(sig, raw: int):
    v = raw * sig.scale + sig.offset
    return int(v) if sig.scale == 1 and sig.offset == 0 else v


def check_away_from_tie(msg, sig, value) -> None:
    raw = (value - sig.offset) / sig.scale
    if abs(raw - round(raw)) > 1e-6 and abs((raw - math.floor(raw)) - 0.5) < 0.1:
        raise SystemExit(f"make_test_vectors: {msg.name}.{sig.name} = {value} is too close to a rounding tie")


def encode_case(db, msg, case: str, values: dict) -> dict:
    values = dict(values)
    counter = values.pop("_counter", None)
    cfg = dbc_mod.e2e_config(db, msg)
    signals = {}
    for sig in msg.signals:
        if cfg.protected and sig.name in (dbc_mod.E2E_CRC_SIGNAL, dbc_mod.E2E_COUNTER_SIGNAL):
            continue
        v = values.pop(sig.name, 0)
        lo, hi = sig.minimum, sig.maximum
        if not (lo - 1e-9 <= v <= hi + 1e-9):
            raise SystemExit(f"make_test_vectors: {msg.name}.{sig.name} = {v} outside the DBC range [{lo}, {hi}]")
        check_away_from_tie(msg, sig, v)
        signals[sig.name] = v
    if values:
        raise SystemExit(f"make_test_vectors: {msg.name}: unknown signals {sorted(values)}")
    vector = {"case": case, "message": msg.name, "frame_id": msg.frame_id, "dlc": msg.length}
    if cfg.protected:
        if counter is None:
            raise SystemExit(f"make_test_vectors: {msg.name} {case}: E2E frame needs _counter")
        unprotected = msg.encode({**signals, dbc_mod.E2E_CRC_SIGNAL: 0, dbc_mod.E2E_COUNTER_SIGNAL: 0})
        data = e2e.protect(cfg.data_id, unprotected, counter)
        signals[dbc_mod.E2E_CRC_SIGNAL] = data[0]
        signals[dbc_mod.E2E_COUNTER_SIGNAL] = e2e.counter_of(data)
        vector["e2e_data_id"] = cfg.data_id
        if msg.encode(signals) != data:
            raise SystemExit(f"make_test_vectors: {msg.name} {case}: the E2E fields do not encode back")
    else:
        data = msg.encode(signals)
    # Keep the DBC's signal order in the file.
    vector["signals"] = {s.name: signals[s.name] for s in msg.signals}
    vector["data"] = data.hex().upper()
    return vector


def range_case(db, msg, which: str) -> tuple[str, dict]:
    """All signals at the DBC's physical minimum or maximum (E2E fields: counter 0 or 15)."""
    cfg = dbc_mod.e2e_config(db, msg)
    values = {}
    for sig in msg.signals:
        if cfg.protected and sig.name in (dbc_mod.E2E_CRC_SIGNAL, dbc_mod.E2E_COUNTER_SIGNAL):
            continue
        v = sig.minimum if which == "min" else sig.maximum
        values[sig.name] = int(v) if sig.scale == 1 and sig.offset == 0 else v
    if cfg.protected:
        values["_counter"] = 0 if which == "min" else 15
    return f"all at DBC {which}", values


def build(db) -> dict:
    missing = sorted(set(m.name for m in db.messages) - set(CASES))
    if missing:
        raise SystemExit(f"make_test_vectors: no hand cases for {missing}")
    vectors = []
    for msg in db.messages:
        cases = [range_case(db, msg, "min"), range_case(db, msg, "max"), *CASES[msg.name]]
        vectors += [encode_case(db, msg, name, values) for name, values in cases]
    return {
        "description": "CAN test vectors: physical signal values <-> frame bytes (hex, byte 0 first), "
                       "produced once from trunk.dbc with cantools and trunk_tools.e2e. Checked by "
                       "can_protocol/codec_vectors_test.cpp and host_tools/tests/test_protocol.py.",
        "generator": "can_protocol/make_test_vectors.py",
        "dbc": "trunk.dbc",
        "vectors": vectors,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Write can_protocol/test_vectors.json (once).")
    p.add_argument("--dbc", default=str(HERE / "trunk.dbc"))
    p.add_argument("--out", default=str(HERE / "test_vectors.json"))
    p.add_argument("--force", action="store_true", help="overwrite an existing file (review the diff!)")
    args = p.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not args.force:
        print(f"make_test_vectors: {out} exists; the committed vectors are the reference. Use --force to "
              "regenerate deliberately.", file=sys.stderr)
        return 1
    try:
        db = dbc_mod.load_db(args.dbc)
    except dbc_mod.DbcError as exc:
        print(f"make_test_vectors: error: {exc}", file=sys.stderr)
        return 1
    doc = build(db)
    # One vector per line keeps diffs readable.
    lines = ["{"]
    for key in ("description", "generator", "dbc"):
        lines.append(f"  {json.dumps(key)}: {json.dumps(doc[key])},")
    lines.append('  "vectors": [')
    lines.append(",\n".join("    " + json.dumps(v) for v in doc["vectors"]))
    lines.append("  ]")
    lines.append("}")
    out.write_text("\n".join(lines) + "\n")
    print(f"make_test_vectors: wrote {len(doc['vectors'])} vectors to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
