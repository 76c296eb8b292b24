"""One HIL session on a machine whose kernel has SocketCAN (natively, or inside the micro-VM of vm.py):
bring up vcan0 and the LCM multicast route, then for each scenario start the recorders (candump,
lcm-logger), trunk-fw, the host script (this process: python-can + LCM) and trunk-twin; start the
transition with a HOST_CMD over CAN when the twin waits at t = 0; apply the scenario's faults (stop a
node mid-transition); tear everything down whatever happens; write each scenario's result.

    python -m trunk_tools.hil_session SPEC.json

SPEC: {"build": DIR, "iface": "vcan0", "setup_bus": true, "scenarios": [SCENARIO, ...]}
SCENARIO: {"name": str, "out": DIR, "mode": "lockstep"|"realtime", "twin_args": [...], "fw_args": [...],
           "start": {"k_low": .., "ts": .., "k_high": ..}, "record": bool,
           "kill": null | {"node": "fw"|"twin", "at_t_s": t, "after_s": s}, "timeout_s": s}
Each scenario writes OUT/result.json (the twin's JSON, the firmware's summary, the host's view, the
measured bus load), OUT/candump.log and OUT/lcm.log when recorded, and the nodes' stderr.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

BITRATE_BPS = 1_000_000
CANDUMP_RCVBUF = 64 * 1024 * 1024  # bytes; a CAN frame's socket buffer takes ~1 KB
LCM_URL = f"udpm://239.255.76.67:7667?ttl=0&recv_buf_size={32 * 1024 * 1024}"  # LCM's default group, deep buffer


class SessionError(RuntimeError):
    """The session could not be set up (no CAN, no binaries, ...)."""


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True)


def kernel_has_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (OSError, AttributeError):
        return False


def interface_exists(iface: str) -> bool:
    return Path("/sys/class/net", iface).exists()


def setup_bus(iface: str) -> list[str]:
    """vcan interface up, loopback up with the multicast route LCM needs. Returns what was done."""
    done = []
    if not interface_exists(iface):
        _run(["modprobe", "vcan"])
        r = _run(["ip", "link", "add", "dev", iface, "type", "vcan"])
        if r.returncode != 0:
            raise SessionError(f"cannot create {iface}: {r.stderr.strip()}")
        done.append(f"created {iface}")
    r = _run(["ip", "link", "set", iface, "up"])
    if r.returncode != 0:
        raise SessionError(f"cannot bring {iface} up: {r.stderr.strip()}")
    # candump must not drop frames when the emulated CPU starves it for a while: a deep socket buffer.
    try:
        Path("/proc/sys/net/core/rmem_max").write_text(str(CANDUMP_RCVBUF))
    except OSError:
        pass
    _run(["ip", "link", "set", "lo", "up"])
    routes = _run(["ip", "route", "show", "table", "all"]).stdout
    if "224.0.0.0/4" not in routes:
        r = _run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"])
        if r.returncode == 0:
            done.append("multicast route on lo")
    return done


def lcm_tool(name: str) -> Path:
    """The lcm wheel's own executable. Its console script (.venv/bin/NAME) runs it as a child and returns
    on SIGINT without passing the signal on: the real lcm-logger would live on, orphaned, never flushing
    the last events of its log and taking the CPU from the next scenario. Signals must reach the binary."""
    import lcm

    exe = Path(lcm.__file__).resolve().parent.parent / "bin" / name
    if not exe.is_file():
        raise SessionError(f"{exe} is missing: the lcm wheel lacks {name} (./trunk setup)")
    return exe


def binaries(build: Path) -> dict[str, Path]:
    out = {"fw": build / "firmware" / "linux" / "trunk-fw", "twin": build / "sim" / "hil" / "trunk-twin"}
    for name, p in out.items():
        if not p.is_file():
            raise SessionError(f"{p} is missing: build the project (./trunk setup)")
    return out


def lcm_python_path(build: Path) -> Path:
    p = build / "sim" / "lcm" / "python"
    if not (p / "trunk_lcm" / "__init__.py").is_file():
        raise SessionError(f"the generated LCM types are missing under {p}: build the project (./trunk setup)")
    return p


def twin_state_t_s(data: bytes) -> float:
    """t_s of an encoded lcmt_twin_state without decoding it all: the fingerprint (8 bytes), utime and cycle
    (int64 each) come first, then t_s (double), big-endian as LCM encodes (checked in the tests)."""
    return struct.unpack(">d", data[24:32])[0]


class Proc:
    """A child process with its stderr in a file; stopped by its own pid only."""

    def __init__(self, name: str, cmd: list[str], out_dir: Path, stdout: Path | None = None):
        self.name = name
        self.cmd = cmd
        self.err_path = out_dir / f"{name}.stderr"
        self._err = self.err_path.open("w")
        self._out = stdout.open("w") if stdout else subprocess.DEVNULL
        self.p = subprocess.Popen(cmd, stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL)
        self.killed = False

    def alive(self) -> bool:
        return self.p.poll() is None

    def send_signal(self, sig: int) -> None:
        if self.alive():
            self.p.send_signal(sig)
            if sig == signal.SIGKILL:
                self.killed = True

    def stop(self, sig: int = signal.SIGTERM, timeout_s: float = 5.0) -> int:
        if self.alive():
            self.p.send_signal(sig)
            try:
                self.p.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.killed = True
                self.p.wait()
        self.close()
        return self.p.returncode

    def close(self) -> None:
        for f in (self._err, self._out):
            if hasattr(f, "close"):
                f.close()

    def stderr_text(self) -> str:
        try:
            return self.err_path.read_text()
        except OSError:
            return ""


_DB = None


def session_db():
    """The DBC, parsed once per session (parsing is slow under the VM's software emulation)."""
    global _DB
    if _DB is None:
        from . import dbc as dbc_mod

        _DB = dbc_mod.load_db()
    return _DB


class HostScript:
    """The user's side: python-can on the bus, LCM for the twin's session state. Sends the START when the
    twin reports waiting_start, then follows the run."""

    def __init__(self, iface: str, build: Path, want_t: bool):
        import can
        import lcm

        sys.path.insert(0, str(lcm_python_path(build)))
        from trunk_lcm import lcmt_hil_status  # noqa: F401  (generated by the build)

        from .host_command import HostCommander

        self.db = session_db()
        ids = [self.db.get_message_by_name(n).frame_id for n in ("FW_STATUS", "HB_FW", "EMCY_FW")]
        self.bus = can.Bus(interface="socketcan", channel=iface,
                           can_filters=[{"can_id": i, "can_mask": 0x7FF} for i in ids])
        self.commander = HostCommander(self.bus, self.db, counter=0)  # a fresh firmware: counter 0 is in sequence
        self.lc = lcm.LCM()
        self.status_cls = lcmt_hil_status
        self.status_seen: list = []  # every TRUNK_HIL_STATUS, in order
        self.twin_t_s = None
        self._subs = {"TRUNK_HIL_STATUS": [self.lc.subscribe("TRUNK_HIL_STATUS", self._on_status)]}
        if want_t:
            self._subs["TRUNK_TWIN_STATE"] = [self.lc.subscribe("TRUNK_TWIN_STATE", self._on_state)]
        self.fw_status_log: list[dict] = []

    @property
    def twin_state(self):
        """The latest TRUNK_HIL_STATUS."""
        return self.status_seen[-1] if self.status_seen else None

    def _on_status(self, channel, data):
        self.status_seen.append(self.status_cls.decode(data))

    def _on_state(self, channel, data):
        self.twin_t_s = twin_state_t_s(data)

    def pump(self, timeout_ms: int = 10) -> None:
        self.lc.handle_timeout(timeout_ms)
        while self.lc.handle_timeout(0) > 0:
            pass

    def read_fw_frames(self) -> None:
        from .host_command import decode_status

        while (m := self.bus.recv(timeout=0)) is not None:
            if m.arbitration_id == self.db.get_message_by_name("FW_STATUS").frame_id and len(m.data) == 8:
                self.fw_status_log.append(decode_status(self.db, m).__dict__)

    def close(self) -> None:
        self.bus.shutdown()
        # The subscriptions hold bound methods of self: without this the LCM socket outlives the scenario,
        # unread, its buffer filling with the next scenario's states.
        for channel in ("TRUNK_HIL_STATUS", "TRUNK_TWIN_STATE"):
            for sub in self._subs.pop(channel, []):
                self.lc.unsubscribe(sub)
        self.lc = None


def run_scenario(sc: dict, build: Path, iface: str) -> dict:
    out = Path(sc["out"])
    out.mkdir(parents=True, exist_ok=True)
    bins = binaries(build)
    mode = sc.get("mode", "lockstep")
    record = sc.get("record", True)
    kill = sc.get("kill")
    timeout_s = float(sc.get("timeout_s", 120.0))
    start = sc["start"]
    procs: list[Proc] = []
    host = None
    t_session = time.monotonic()
    result: dict = {"scenario": sc.get("name", out.name), "mode": mode}
    udp_before = udp_counters()
    notes: list[str] = []
    try:
        if record:
            procs.append(Proc("candump", ["candump", "-L", "-r", str(CANDUMP_RCVBUF), iface], out, stdout=out / "candump.log"))
            procs.append(Proc("lcm-logger", [str(lcm_tool("lcm-logger")), "-f", "-q", str(out / "lcm.log")], out))
        t_host = time.monotonic()
        host = HostScript(iface, build, want_t=kill is not None)
        result["host_init_s"] = time.monotonic() - t_host
        fw = Proc("trunk-fw", [str(bins["fw"]), "--iface", iface, f"--{mode}", "--status-file",
                               str(out / "fw_status.json"), *sc.get("fw_args", [])], out)
        procs.append(fw)
        time.sleep(0.2)  # recorders and the firmware up before the robot
        twin = Proc("trunk-twin", [str(bins["twin"]), "--iface", iface, f"--{mode}", "--result",
                                   str(out / "twin.json"), *sc.get("twin_args", [])], out)
        procs.append(twin)
        started = False
        killed_at = None
        deadline = time.monotonic() + timeout_s
        while twin.alive():
            if time.monotonic() > deadline:
                notes.append(f"trunk-twin still running after {timeout_s:g} s: killed (hang)")
                twin.send_signal(signal.SIGKILL)
                break
            host.pump(10)
            host.read_fw_frames()
            st = host.twin_state
            if not started and st is not None and st.state == "waiting_start":
                answer_t = time.time()
                host.commander.send("start", k_low=start["k_low"], ts=start["ts"], k_high=start["k_high"])
                result["host_start_sent_unix_s"] = answer_t
                started = True
            if kill and killed_at is None and host.twin_t_s is not None and host.twin_t_s >= kill["at_t_s"]:
                victim = fw if kill["node"] == "fw" else twin
                victim.send_signal(signal.SIGKILL)
                killed_at = host.twin_t_s
                result["killed"] = {"node": kill["node"], "at_twin_t_s": killed_at}
                if kill["node"] == "twin":
                    break
            if not fw.alive() and (not kill or kill["node"] != "fw"):
                notes.append("trunk-fw ended by itself")
                break
        twin.p.wait(timeout=10)
        result["twin_exit"] = twin.p.returncode
        if kill and kill["node"] == "twin":
            # The robot is gone: give the firmware's watchdogs their time, watching its frames.
            end = time.monotonic() + float(kill.get("after_s", 3.0))
            while time.monotonic() < end:
                host.read_fw_frames()
                time.sleep(0.02)
        host.read_fw_frames()
        result["fw_exit"] = fw.stop(signal.SIGTERM) if fw.alive() else fw.p.returncode
        if not started:
            notes.append("the twin never reported waiting_start: no START was sent")
    finally:
        if host is not None:
            host.close()
        if record:
            # Both recorders may lag behind under emulation: let their logs stop growing first.
            _wait_drained(out / "candump.log")
            _wait_drained(out / "lcm.log")
        for p in reversed(procs):
            p.stop(signal.SIGINT if p.name in ("candump", "lcm-logger") else signal.SIGTERM)
        # How each process ended: a recorder killed after its grace time may have lost its buffered tail.
        result["processes"] = {p.name: {"exit": p.p.returncode, "killed": p.killed} for p in procs}
        udp_after = udp_counters()
        result["udp_drops"] = {k: udp_after[k] - udp_before.get(k, 0) for k in udp_after if k != "InDatagrams"}
    if sc.get("sil_args") is not None:
        result["sil"] = run_sil(build, sc["sil_args"])
    result["session_wall_s"] = time.monotonic() - t_session
    result["notes"] = notes
    result["twin"] = read_json(out / "twin.json")
    result["fw"] = read_json(out / "fw_status.json")
    result["fw_status_seen_by_host"] = host.fw_status_log[-20:] if host is not None else []
    result["stderr"] = {p.name: p.stderr_text()[-4000:] for p in procs}
    if record and (out / "candump.log").is_file():
        result["bus"] = _bus_figures(out / "candump.log", result["twin"])
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return result


def run_command_scenario(sc: dict, build: Path, iface: str) -> dict:
    """A program that needs the session's kernel bus (the C++ SocketCAN tests, skipped where there is no
    vcan0): run on the bus set up here, its exit status and output kept. "{out}" in sc["cmd"] is the
    scenario's directory."""
    out = Path(sc["out"])
    out.mkdir(parents=True, exist_ok=True)
    cmd = [str(a).replace("{out}", str(out)) for a in sc["cmd"]]
    t0 = time.monotonic()
    result: dict = {"scenario": sc.get("name", out.name), "kind": "command", "cmd": cmd}
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=float(sc.get("timeout_s", 120.0)))
        result.update(exit=r.returncode, stdout=r.stdout[-8000:], stderr=r.stderr[-4000:])
    except (OSError, subprocess.TimeoutExpired) as e:
        result.update(exit=None, error=str(e))
    result["session_wall_s"] = time.monotonic() - t0
    (out / "result.json").write_text(json.dumps(result, indent=1))
    return result


def udp_counters() -> dict[str, int]:
    """The kernel's UDP drop counters (/proc/net/snmp) and the packets dropped at the network backlog
    (/proc/net/softnet_stat, second column, summed over CPUs): where LCM's best-effort datagrams are lost."""
    out: dict[str, int] = {}
    try:
        lines = [l.split() for l in Path("/proc/net/snmp").read_text().splitlines() if l.startswith("Udp:")]
        names, values = lines[0][1:], lines[1][1:]
        for k in ("InDatagrams", "InErrors", "RcvbufErrors", "SndbufErrors", "MemErrors"):
            if k in names:
                out[k] = int(values[names.index(k)])
        out["BacklogDrops"] = sum(int(l.split()[1], 16) for l in Path("/proc/net/softnet_stat").read_text().splitlines())
    except (OSError, IndexError, ValueError):
        pass
    return out


def _wait_drained(log: Path, quiet_s: float = 1.5, limit_s: float = 120.0) -> None:
    """A recorder (candump, lcm-logger) may lag behind (a slow emulated CPU, a deep socket buffer):
    stopping it before its backlog is written would lose frames or messages. Wait until its log stops
    growing."""
    end = time.monotonic() + limit_s
    last, since = -1, time.monotonic()
    while time.monotonic() < end:
        size = log.stat().st_size if log.exists() else 0
        if size != last:
            last, since = size, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.2)


def run_sil(build: Path, args: list[str]) -> dict:
    """The SIL run of the same parameters on this machine (trunk-sim), for the lockstep comparison."""
    exe = build / "sim" / "apps" / "trunk-sim"
    r = subprocess.run([str(exe), "run", *args, "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        return {"error": r.stderr.strip() or f"trunk-sim exit {r.returncode}"}
    return json.loads(r.stdout)


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _bus_figures(candump: Path, twin: dict | None) -> dict:
    from .candump_log import CandumpError, measured_load, read_candump

    try:
        frames = read_candump(candump)
    except CandumpError as e:
        return {"error": str(e)}
    if not frames:
        return {"frames": 0}
    wall = measured_load(frames)
    fig = {"frames": wall.frames, "bits": wall.bits, "log_span_s": wall.duration_s,
           "load_wall_percent": wall.percent(BITRATE_BPS)}
    if twin and twin.get("cycles"):
        sim_s = twin["cycles"] * twin["params"]["control_period_us"] * 1e-6
        fig["load_nominal_percent"] = 100.0 * wall.bits / (sim_s * BITRATE_BPS)
    return fig


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m trunk_tools.hil_session SPEC.json", file=sys.stderr)
        return 2
    spec = json.loads(Path(argv[0]).read_text())
    iface = spec.get("iface", "vcan0")
    build = Path(spec["build"])
    summary = {"kernel": os.uname().release, "scenarios": []}
    # LCM's UDP multicast drops what a slow reader's socket cannot hold: every node of the session (the
    # twin, lcm-logger, the host script) gets a deep receive buffer through LCM's default URL.
    os.environ.setdefault("LCM_DEFAULT_URL", LCM_URL)
    try:
        if not kernel_has_can():
            raise SessionError("this kernel has no SocketCAN (socket(AF_CAN) fails)")
        if spec.get("setup_bus", True):
            summary["bus_setup"] = setup_bus(iface)
        for sc in spec["scenarios"]:
            from .hil_sim_control import run_sim_control_scenario

            run = {"sim_control": run_sim_control_scenario, "command": run_command_scenario}.get(
                sc.get("kind", ""), run_scenario)
            r = run(sc, build, iface)
            summary["scenarios"].append({"name": r["scenario"], "out": sc["out"]})
    except SessionError as e:
        summary["error"] = str(e)
        print(f"hil-session: error: {e}", file=sys.stderr)
    if spec.get("summary"):
        Path(spec["summary"]).write_text(json.dumps(summary, indent=1))
    return 0 if "error" not in summary else 2


if __name__ == "__main__":
    sys.exit(main())
