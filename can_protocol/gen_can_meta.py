#!/usr/bin/env python3
"""Generate trunk_can_meta.hpp (and trunk_can_reflect.hpp) from the DBC.

trunk_can_meta.hpp: the bus bit rate (the DBC's Baudrate); per message constexpr frame id, DLC, send type,
cycle time, minimum interval of event frames, E2E data id and max delta counter (0 if unprotected); per
signal its physical range (k<Message><Signal>Range); per signal with a value table (VAL_) a constexpr
<message>_<signal>_name(value) that returns the DBC's name, "?" for a value it does not name.
Firmware-safe (no heap, no RTTI).

trunk_can_reflect.hpp: a table of every message and signal (name, scaling, raw range) with accessors that
go through the cantools-generated codec (trunk_can.h) — so tests and tools can pack/unpack by name without
a second, hand-written codec.

Usage: gen_can_meta.py --dbc trunk.dbc --meta OUT/trunk_can_meta.hpp [--reflect OUT/trunk_can_reflect.hpp]
Exits non-zero with one error line if the DBC is missing, corrupt or breaks the project's conventions
(timing attributes, E2E layout).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cantools.database.can.c_source import camel_to_snake_case  # the C generator's own naming
from trunk_can_protocol import dbc as dbc_mod

DATABASE_NAME = "trunk_can"


def const_name(msg_name: str) -> str:
    """SYNC -> kSync, EMCY_FW -> kEmcyFw, POSTURE_1 -> kPosture1."""
    return "k" + "".join(part[:1].upper() + part[1:].lower() for part in msg_name.split("_") if part)


def c_double(x: float) -> str:
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def raw_range(sig) -> tuple[int, int]:
    """The range of the raw field (length bits, signed or not)."""
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


def physical_range(sig) -> tuple[float, float]:
    """The DBC's [min|max] of a signal; where it gives none, what the raw field can carry."""
    raw_min, raw_max = raw_range(sig)
    lo = sig.minimum if sig.minimum is not None else raw_min * sig.scale + sig.offset
    hi = sig.maximum if sig.maximum is not None else raw_max * sig.scale + sig.offset
    return lo, hi


def generate_ranges(db) -> list[str]:
    out = ["// Each signal's physical range, as the DBC gives it ([min|max]).",
           "struct SignalRange {", "  double minimum;", "  double maximum;", "};", ""]
    names = set()
    for msg in db.messages:
        for sig in msg.signals:
            name = f"{const_name(msg.name)}{sig.name}Range"
            if name in names:
                raise dbc_mod.DbcError(f"{msg.name}.{sig.name}: two signals map to the C++ constant {name}")
            names.add(name)
            lo, hi = physical_range(sig)
            out.append(f"inline constexpr SignalRange {name}{{{c_double(lo)}, {c_double(hi)}}};")
    return out + [""]


def generate_value_names(db) -> list[str]:
    out = []
    for msg in db.messages:
        for sig in msg.signals:
            if not sig.choices:
                continue
            out += [f"// {msg.name}.{sig.name}: the DBC's value names (VAL_); \"?\" for a value it does not name.",
                    f"constexpr const char* {camel_to_snake_case(msg.name)}_{camel_to_snake_case(sig.name)}_name"
                    "(uint32_t value) {",
                    "  switch (value) {"]
            out += [f"    case {int(v)}u: return \"{name}\";" for v, name in sorted(sig.choices.items())]
            out += ["    default: return \"?\";", "  }", "}", ""]
    return out


def generate_meta(db, dbc_name: str) -> str:
    out = [
        f"// Generated from {dbc_name} by can_protocol/gen_can_meta.py. Do not edit: edit the DBC.",
        "#pragma once",
        "",
        "#include <cstddef>",
        "#include <cstdint>",
        "",
        "namespace trunk::can {",
        "",
        "enum class SendType : uint8_t { Cyclic, Event };",
        "",
        "struct MessageMeta {",
        "  const char* name;",
        "  uint32_t frame_id;",
        "  uint8_t dlc;",
        "  SendType send_type;",
        "  uint16_t cycle_time_ms;    // GenMsgCycleTime; 0 for event frames",
        "  uint16_t min_interval_ms;  // GenMsgDelayTime: minimum distance of event frames; 0 for cyclic",
        "  uint16_t e2e_data_id;      // E2EDataId; 0: not E2E protected",
        "  uint8_t e2e_max_delta;     // E2EMaxDeltaCounter; 0: not E2E protected",
        "  constexpr bool e2e_protected() const { return e2e_data_id != 0; }",
        "};",
        "",
        "namespace meta {",
        "",
        f"inline constexpr uint32_t kBitrate_bps = {dbc_mod.bitrate_bps(db)}u;",
        "",
    ]
    names = []
    for msg in db.messages:
        if msg.is_extended_frame or msg.is_fd or msg.is_multiplexed():
            raise dbc_mod.DbcError(f"{msg.name}: only classical CAN 2.0A frames without multiplexing")
        t = dbc_mod.timing(db, msg)
        e2e = dbc_mod.e2e_config(db, msg)
        cname = const_name(msg.name)
        names.append(cname)
        out.append(
            f"inline constexpr MessageMeta {cname}{{\"{msg.name}\", 0x{msg.frame_id:03X}u, {msg.length}u, "
            f"SendType::{t.send_type}, {t.cycle_time_ms}u, {t.min_interval_ms}u, {e2e.data_id}u, {e2e.max_delta}u}};")
    if len(set(names)) != len(names):
        raise dbc_mod.DbcError("two messages map to the same C++ constant name")
    out += [
        "",
        f"inline constexpr std::size_t kMessageCount = {len(names)};",
        "inline constexpr MessageMeta kAll[kMessageCount] = {",
        *[f"    {n}," for n in names],
        "};",
        "",
        "// The message with this frame id, or nullptr (unknown id).",
        "constexpr const MessageMeta* find(uint32_t frame_id) {",
        "  for (const MessageMeta& m : kAll) {",
        "    if (m.frame_id == frame_id) return &m;",
        "  }",
        "  return nullptr;",
        "}",
        "",
        *generate_ranges(db),
        *generate_value_names(db),
        "}  // namespace meta",
        "}  // namespace trunk::can",
        "",
    ]
    return "\n".join(out)


def generate_reflect(db, dbc_name: str) -> str:
    out = [
        f"// Generated from {dbc_name} by can_protocol/gen_can_meta.py. Do not edit: edit the DBC.",
        "// Name-based access to every message and signal, through the cantools-generated codec (trunk_can.h).",
        "#pragma once",
        "",
        "#include <cstddef>",
        "#include <cstdint>",
        "#include <cstring>",
        "",
        '#include "trunk_can.h"',
        '#include "trunk_can_meta.hpp"',
        "",
        "namespace trunk::can::reflect {",
        "",
        "struct SignalInfo {",
        "  const char* name;",
        "  double scale;",
        "  double offset;",
        "  double minimum;  // physical range of the DBC",
        "  double maximum;",
        "  uint8_t start_bit;",
        "  uint8_t length;",
        "  bool is_signed;",
        "  int64_t raw_min;  // range of the raw field (length bits)",
        "  int64_t raw_max;",
        "  void (*set_physical)(void* msg, double value);  // the generated _encode (float codec)",
        "  double (*get_physical)(const void* msg);        // the generated _decode",
        "  void (*set_raw)(void* msg, int64_t raw);",
        "  int64_t (*get_raw)(const void* msg);",
        "};",
        "",
        "union AnyMessage {",
    ]
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        out.append(f"  {DATABASE_NAME}_{m}_t {m};")
    out += ["};", "", "namespace detail {", ""]
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        st = f"{DATABASE_NAME}_{m}_t"
        for sig in msg.signals:
            s = camel_to_snake_case(sig.name)
            fn = f"{DATABASE_NAME}_{m}_{s}"
            out += [
                f"inline void {m}_{s}_set(void* p, double v) {{ static_cast<{st}*>(p)->{s} = {fn}_encode(static_cast<float>(v)); }}",
                f"inline double {m}_{s}_get(const void* p) {{ return static_cast<double>({fn}_decode(static_cast<const {st}*>(p)->{s})); }}",
                f"inline void {m}_{s}_set_raw(void* p, int64_t r) {{ auto* q = static_cast<{st}*>(p); q->{s} = static_cast<decltype(q->{s})>(r); }}",
                f"inline int64_t {m}_{s}_get_raw(const void* p) {{ return static_cast<int64_t>(static_cast<const {st}*>(p)->{s}); }}",
            ]
        out += [
            f"inline int {m}_init(void* p) {{ return {DATABASE_NAME}_{m}_init(static_cast<{st}*>(p)); }}",
            f"inline int {m}_pack(uint8_t* d, const void* p, std::size_t n) {{ return {DATABASE_NAME}_{m}_pack(d, static_cast<const {st}*>(p), n); }}",
            f"inline int {m}_unpack(void* p, const uint8_t* s, std::size_t n) {{ return {DATABASE_NAME}_{m}_unpack(static_cast<{st}*>(p), s, n); }}",
            "",
        ]
    out += ["}  // namespace detail", ""]
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        out.append(f"inline constexpr SignalInfo k{const_name(msg.name)[1:]}Signals[] = {{")
        for sig in msg.signals:
            s = camel_to_snake_case(sig.name)
            if sig.is_float:
                raise dbc_mod.DbcError(f"{msg.name}.{sig.name}: float signals are not supported")
            raw_min, raw_max = raw_range(sig)
            lo, hi = physical_range(sig)
            out.append(
                f"    {{\"{sig.name}\", {c_double(sig.scale)}, {c_double(sig.offset)}, {c_double(lo)}, {c_double(hi)}, "
                f"{sig.start}, {sig.length}, {'true' if sig.is_signed else 'false'}, {raw_min}LL, {raw_max}LL, "
                f"&detail::{m}_{s}_set, &detail::{m}_{s}_get, &detail::{m}_{s}_set_raw, &detail::{m}_{s}_get_raw}},")
        out.append("};")
    out += [
        "",
        "struct MessageInfo {",
        "  const MessageMeta* meta;",
        "  const SignalInfo* signals;",
        "  std::size_t signal_count;",
        "  int (*init)(void* msg);",
        "  int (*pack)(uint8_t* dst, const void* msg, std::size_t size);",
        "  int (*unpack)(void* msg, const uint8_t* src, std::size_t size);",
        "};",
        "",
        "inline constexpr MessageInfo kMessages[] = {",
    ]
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        k = const_name(msg.name)
        out.append(f"    {{&meta::{k}, k{k[1:]}Signals, {len(msg.signals)}u, &detail::{m}_init, "
                   f"&detail::{m}_pack, &detail::{m}_unpack}},")
    out += ["};", "", "// The meta data (from the DBC attributes) agrees with cantools' own macros."]
    for msg in db.messages:
        k = const_name(msg.name)
        up = f"{DATABASE_NAME}_{camel_to_snake_case(msg.name)}".upper()
        out.append(f"static_assert(meta::{k}.frame_id == {up}_FRAME_ID && meta::{k}.dlc == {up}_LENGTH, \"{msg.name}\");")
        if msg.cycle_time:
            out.append(f"static_assert(meta::{k}.cycle_time_ms == {up}_CYCLE_TIME_MS, \"{msg.name} cycle time\");")
    out += [
        "",
        "inline const MessageInfo* find_message(const char* name) {",
        "  for (const MessageInfo& m : kMessages) {",
        "    if (std::strcmp(m.meta->name, name) == 0) return &m;",
        "  }",
        "  return nullptr;",
        "}",
        "",
        "inline const SignalInfo* find_signal(const MessageInfo& msg, const char* name) {",
        "  for (std::size_t i = 0; i < msg.signal_count; ++i) {",
        "    if (std::strcmp(msg.signals[i].name, name) == 0) return &msg.signals[i];",
        "  }",
        "  return nullptr;",
        "}",
        "",
        "}  // namespace trunk::can::reflect",
        "",
    ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dbc", required=True, help="the DBC file")
    p.add_argument("--meta", required=True, help="output path of trunk_can_meta.hpp")
    p.add_argument("--reflect", help="output path of trunk_can_reflect.hpp")
    args = p.parse_args(argv)
    try:
        db = dbc_mod.load_db(args.dbc)
        name = Path(args.dbc).name
        meta = generate_meta(db, name)
        reflect = generate_reflect(db, name) if args.reflect else None
    except dbc_mod.DbcError as exc:
        print(f"gen_can_meta: error: {exc}", file=sys.stderr)
        return 1
    Path(args.meta).parent.mkdir(parents=True, exist_ok=True)
    Path(args.meta).write_text(meta)
    if reflect is not None:
        Path(args.reflect).parent.mkdir(parents=True, exist_ok=True)
        Path(args.reflect).write_text(reflect)
    return 0


if __name__ == "__main__":
    sys.exit(main())
