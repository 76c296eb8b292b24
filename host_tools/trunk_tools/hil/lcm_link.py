"""The twin's LCM side as the host tools see it: the channel names, the lcm-gen'd Python types (trunk_lcm,
built into the build tree), the session's LCM URL and the lcm wheel's own programs."""
from __future__ import annotations

import struct
import sys
from pathlib import Path

STATE_CHANNEL = "TRUNK_TWIN_STATE"      # lcmt_twin_state, every cycle
STATUS_CHANNEL = "TRUNK_HIL_STATUS"     # lcmt_hil_status, the twin's session state
CONTROL_CHANNEL = "TRUNK_SIM_CONTROL"   # lcmt_sim_control, from the host
RESULT_CHANNEL = "TRUNK_RUN_RESULT"     # lcmt_run_result, once at the end of a run
PARAMS_CHANNEL = "TRUNK_RUN_PARAMS"     # lcmt_run_params, when a run begins and again with its result
# LCM's default group, with a deep receive buffer: UDP multicast drops what a slow reader cannot hold.
SESSION_URL = f"udpm://239.255.76.67:7667?ttl=0&recv_buf_size={32 * 1024 * 1024}"


class LcmMissing(RuntimeError):
    """The generated types or an lcm program are not there."""


def import_types(python_dir: str | Path | None = None):
    """The generated trunk_lcm package, from python_dir (the build's, see build_tree.lcm_python_dir) or
    wherever it is already importable."""
    if python_dir is not None and str(python_dir) not in sys.path:
        sys.path.insert(0, str(python_dir))
    try:
        import trunk_lcm
    except ImportError:
        where = f" from {python_dir}" if python_dir is not None else ""
        raise LcmMissing(f"the generated LCM types (trunk_lcm) are not importable{where}: build the project "
                         "(./trunk setup)") from None
    return trunk_lcm


def twin_state_t_s(data: bytes) -> float:
    """t_s of an encoded lcmt_twin_state without decoding it all: the fingerprint (8 bytes), utime and cycle
    (int64 each) come first, then t_s (double), big-endian as LCM encodes (checked in the tests)."""
    return struct.unpack(">d", data[24:32])[0]


def lcm_tool(name: str) -> Path:
    """The lcm wheel's own executable. Its console script (.venv/bin/NAME) runs it as a child and returns
    on SIGINT without passing the signal on: the real lcm-logger would live on, orphaned, never flushing
    the last events of its log and taking the CPU from the next scenario. Signals must reach the binary."""
    import lcm

    exe = Path(lcm.__file__).resolve().parent.parent / "bin" / name
    if not exe.is_file():
        raise LcmMissing(f"{exe} is missing: the lcm wheel lacks {name} (./trunk setup)")
    return exe
