"""Every Python command's --help is complete: each option (of each sub-command) says what it does, and the
description is not cut mid-sentence."""
from __future__ import annotations

import argparse
import importlib
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "mutation"))

COMMANDS = ["trunk_tools.hil.cli", "trunk_tools.hil.trace", "trunk_tools.hil.sim_control", "trunk_tools.sweep.cli",
            "trunk_tools.sweep.bench", "trunk_tools.report.cli", "trunk_tools.paper", "trunk_tools.bench",
            "trunk_tools.demo", "trunk_tools.firmware_size", "trunk_tools.protocol.bus_load",
            "trunk_tools.bus.monitor", "trunk_tools.bus.command", "trunk_tools.bus.log", "mutate",
            "trunk_tools.export.__main__", "trunk_tools.fault_campaign", "trunk_tools.hil.lcm_spy",
            "trunk_tools.hil.link", "trunk_tools.bench_table", "trunk_tools.report.adaptive_check",
            "trunk_tools.report.db_diff", "trunk_tools.keys", "trunk_tools.tune.cli", "trunk_tools.identify.cli"]


class Captured(Exception):
    def __init__(self, parser: argparse.ArgumentParser):
        self.parser = parser


def parser_of(module: str, monkeypatch) -> argparse.ArgumentParser:
    """The parser the command's main() builds (caught at its parse_args)."""
    def capture(self, *a, **k):
        raise Captured(self)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", capture)
    mod = importlib.import_module(module)
    with pytest.raises(Captured) as e:
        mod.main([])
    return e.value.parser


def parsers(p: argparse.ArgumentParser):
    yield p
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sub in a.choices.values():
                yield from parsers(sub)


@pytest.mark.parametrize("module", COMMANDS)
def test_every_option_has_a_help_text(module, monkeypatch):
    for p in parsers(parser_of(module, monkeypatch)):
        for a in p._actions:
            if a.help == argparse.SUPPRESS or isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            assert a.help and a.help.strip(), f"{p.prog}: {'/'.join(a.option_strings) or a.dest} has no help"
        last = (p.description or "").rstrip().splitlines()[-1:] or [""]
        desc = last[0]
        # A prose line (not an indented example) must end its sentence.
        assert desc.startswith(" ") or not re.search(r"[A-Za-z,]$", desc), f"{p.prog}: the description stops mid-sentence: ...{desc[-60:]!r}"
