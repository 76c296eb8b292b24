"""`./trunk export --mcap FILE [--trace CSV] [--hil DIR]`: a run as MCAP for Foxglove / PlotJuggler."""
from __future__ import annotations

import argparse
import json
import sys

from .mcap_export import ExportError, export_mcap


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="trunk export", description="A run as MCAP (JSON messages with JSON schemas) for Foxglove and "
        "PlotJuggler: the twin's states, the decoded CAN signals and the firmware status, one topic per CAN "
        "message and per LCM channel, log_time from the recording.")
    p.add_argument("--build", help="build folder (for the generated LCM types; default: the checkout's build/)")
    p.add_argument("--mcap", required=True, help="the MCAP file to write (replaced only once complete)")
    p.add_argument("--trace", help="a `sim run --trace` CSV (topic /sim/trace)")
    p.add_argument("--hil", help="a HIL recording folder (`hil --record DIR`): candump.log and/or lcm.log")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    a = p.parse_args(argv)
    from .. import build_tree

    try:
        summary = export_mcap(a.mcap, trace=a.trace, recording=a.hil,
                              lcm_types_dir=build_tree.lcm_python_dir(a.build))
    except ExportError as e:
        print(f"trunk export: error: {e}", file=sys.stderr)
        return 2
    if a.json:
        print(json.dumps(summary))
    else:
        print(f"{summary['mcap']}: {summary['messages']} messages on {len(summary['topics'])} topics")
        for topic, n in summary["topics"].items():
            print(f"  {topic:<24} {n}")
        for channel, n in summary["skipped_lcm"].items():
            print(f"  (skipped {n} messages of unknown type on LCM channel {channel})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
