"""`./trunk hil`: one transition with the firmware (trunk-fw) and the twin (trunk-twin) as two nodes on a
SocketCAN bus, started by a host command over CAN, with the recorders running.

    ./trunk hil --model A --kp 200 --ts 0.15 [--lockstep | --realtime] [--json] [--record DIR]
                [--plot FILE.png] [--animate FILE.gif] [--trace FILE.csv] [physical options as `sim run`]

The bus: where the kernel has SocketCAN, a vcan0 of the session's own in a private network namespace (as
root, or as a user where the vcan module is loaded and user namespaces work), else the existing vcan0 as it
is; `--iface NAME` (`-c`, python-can's name) any existing interface as it is, a real adapter included (bit
rate and state checked first; LCM not isolated then); where the kernel has no CAN, the micro-VM of
hil/vm.py, booted once for the whole session. `transport` and `bus_namespace` say which. The twin gets
the physical parameters as its options; the firmware gets only its board configuration and, over CAN,
the host's START (K_low, Ts, K_high). --json prints the `sim run` object plus transport, cycles,
late/missing frames, cycle jitter, the measured bus load and, in lockstep, the SIL run's hash on the same
machine (`equals_sil`). Exit status 0 when the session went as planned, 1 when it failed (reported),
2 for bad options or no way to get a bus.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import signal
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .. import build_tree, outputs
from . import vm as vm_mod
from .progress import ConsoleFollower
from .processes import read_json
from .link import LinkError, dbc_bitrate_bps, describe, read_link, refusal
from .vcan import kernel_has_can, vcan_available

# Options forwarded to the twin (and to the SIL comparison run), as `trunk-sim run` names them.
TWIN_VALUE_OPTIONS = ["--robot-file", "--model", "--links", "--masses", "--head-mass", "--kd", "--tension-tau", "--support",
                      "--friction", "--settle", "--hold", "--pitch-limit-deg", "--upright-fraction", "--dt",
                      "--dt-support"]
TWIN_FLAG_OPTIONS = ["--point-mass-links", "--keep-support", "--no-stop-at-failure"]
# What each forwarded option means (the twin's `trunk-twin --help` / `./trunk sim run --help` give the details).
TWIN_OPTION_HELP = {
    "--robot-file": "a robot that is not the model's, the twin's side only (a stand-in physical trunk; the "
                    "firmware keeps its own configuration): JSON of `sim run` options without dashes, the "
                    "command line wins",
    "--model": "trunk model A, B, C or rigid (default A)",
    "--links": "a user trunk: comma list of link lengths [m]",
    "--masses": "the user trunk's link masses [kg] (default 40 kg/m of length)",
    "--head-mass": "head mass at the trunk's tip [kg] (default 5)",
    "--kd": "trunk joint damping Kd [N·m·s/rad] (default 10)",
    "--tension-tau": "winch lag tau_T [s] (default 0: ideal)",
    "--support": "what supports the robot until t = Ts: arm+ground, arm, ground, trunk, both or none (default arm+ground)",
    "--friction": "friction law: two-branch or regularised (default two-branch)",
    "--settle": "settling time before t = 0 [s] (default 1)",
    "--hold": "simulated time after 8·Ts [s] (default 2)",
    "--pitch-limit-deg": "lower-body pitch beyond which the run is a fall [deg] (default: off)",
    "--upright-fraction": "head at least F·trunk length above the hip counts as upright (default 0.8)",
    "--dt": "physics step after the support is removed [s] (default 0.001)",
    "--dt-support": "physics step while the support is present [s] (default 0.001)",
    "--point-mass-links": "trunk links without rotational inertia (point masses at their centres)",
    "--keep-support": "never remove the support (default: removed at t = Ts)",
    "--no-stop-at-failure": "keep simulating after a failure (the outcome stays the first failure's)",
}
# Software emulation runs the nodes ~70x slower than the host and stalls the whole VM now and then: measured
# up to 230 ms (p99 of the cycle 45-80 ms at 20 ms cycles). At 60, the drive's 5-cycle command timeout is
# 300 ms of wall time, the firmware's 10-cycle watchdogs 600 ms: a stall is late frames, not a lost node.
VM_TIME_SCALE = 60.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trunk hil", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", type=Path, default=build_tree.build_dir(), help=argparse.SUPPRESS)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="mode", action="store_const", const="lockstep",
                      help="the twin waits for the firmware each cycle: deterministic, = SIL bit for bit (default)")
    mode.add_argument("--realtime", dest="mode", action="store_const", const="realtime",
                      help="both nodes paced by the wall clock; zero-order hold; late/missing frames counted")
    p.set_defaults(mode="lockstep")
    t = p.add_argument_group("transition (the host's START over CAN)")
    t.add_argument("--kp", type=float, help="K_low [N·m/rad] (required unless --model rigid)")
    t.add_argument("--ts", type=float, required=True, help="transition time Ts [s]")
    t.add_argument("--k-high", type=float, default=5000.0, help="K_high [N·m/rad] (default 5000)")
    ph = p.add_argument_group("robot and run protocol (to the twin, as `sim run`)")
    for o in TWIN_VALUE_OPTIONS:
        ph.add_argument(o, metavar="VALUE", help=TWIN_OPTION_HELP[o])
    for o in TWIN_FLAG_OPTIONS:
        ph.add_argument(o, action="store_true", help=TWIN_OPTION_HELP[o])
    fw = p.add_argument_group("board (to the firmware)")
    fw.add_argument("--control-hz", help="control rate (firmware and twin; default 1000)")
    fw.add_argument("--hip-torque-limit", help="firmware hip torque saturation [N·m] (default none)")
    f = p.add_argument_group("faults (the vocabulary of `sim run --fault`; sim/faults/fault_spec.hpp)")
    f.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="inject a fault KIND:TARGET[:PARAMS]@START[+DURATION] (repeatable): bus faults by the fault "
                        "gateway between the firmware's bus (vcan0) and the twin's (vcan1), plant faults by the "
                        "twin's nodes; the JSON then has faults_injected and firmware_fault_events")
    f.add_argument("--fault-file", type=Path, metavar="FILE.json", help='a scenario {"faults": [SPEC, ...]}')
    s = p.add_argument_group("session")
    s.add_argument("--transport", choices=["auto", "native", "vm"], default="auto",
                   help="native: this kernel's SocketCAN; vm: the micro-VM; auto (default): native where the kernel "
                        "has CAN")
    s.add_argument("--iface", "-c", "--channel", dest="iface", metavar="NAME",
                   help="use this existing SocketCAN interface as it is (vcan1, can0, ...), in this network "
                        "namespace: nothing is created or changed, LCM traffic is not isolated; a real controller "
                        "must run at the DBC's bit rate and not be bus-off. Default: a vcan0 of the session's own "
                        "(a private network namespace) where it can have one, else the existing vcan0")
    s.add_argument("--time-scale", type=float,
                   help=f"real time: pace the nodes X times slower than the wall clock (default 1; {VM_TIME_SCALE:g} "
                        "in the VM, whose emulated CPU cannot keep 1 kHz)")
    s.add_argument("--no-compare-sil", action="store_true", help="lockstep: skip the SIL run on the same machine")
    s.add_argument("--timeout", type=float, default=600.0, help="give up on the session after S (default 600)")
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print one JSON object on stdout (progress stays on stderr)")
    o.add_argument("--record", type=Path, help="keep candump.log, lcm.log, result.json (and the nodes' logs) in DIR")
    o.add_argument("--plot", type=Path, help="hip and trunk torques and angles (PNG), from the LCM log")
    o.add_argument("--animate", type=Path, help="stick figure (GIF), from the LCM log")
    o.add_argument("--trace", type=Path, help="the LCM log as a trunk-sim-style CSV trace")
    return p


def scenario_from_args(a: argparse.Namespace, out: Path) -> dict:
    physical: list[str] = []
    for opt in TWIN_VALUE_OPTIONS:
        v = getattr(a, opt[2:].replace("-", "_"))
        if v is not None:
            physical += [opt, str(Path(v).resolve()) if opt == "--robot-file" else str(v)]
    for opt in TWIN_FLAG_OPTIONS:
        if getattr(a, opt[2:].replace("-", "_")):
            physical.append(opt)
    rigid = (a.model or "").lower() == "rigid"
    if a.kp is None and not rigid:
        raise SystemExit("trunk hil: error: --kp is required for a trunk with joints (K_low in N.m/rad)")
    k_low = a.kp if a.kp is not None else a.k_high
    twin_args = physical + ["--ts", str(a.ts)]
    fw_args = ["--silence-ms", "3000"]
    sil_args = physical + ["--ts", str(a.ts), "--kp", str(k_low), "--k-high", str(a.k_high)]
    if a.control_hz:
        twin_args += ["--control-hz", a.control_hz]
        fw_args += ["--control-hz", a.control_hz]
        sil_args += ["--control-hz", a.control_hz]
    if a.hip_torque_limit:
        fw_args += ["--hip-torque-limit", a.hip_torque_limit]
        sil_args += ["--hip-torque-limit", a.hip_torque_limit]
    if a.mode == "realtime" and a.time_scale and a.time_scale != 1.0:
        twin_args += ["--time-scale", str(a.time_scale)]
        fw_args += ["--time-scale", str(a.time_scale)]
    faults = list(getattr(a, "faults", []) or [])
    sil_args += [x for f in faults for x in ("--fault", f)]
    return {"name": "hil", "out": str(out), "mode": a.mode, "twin_args": twin_args, "fw_args": fw_args,
            "start": {"k_low": k_low, "ts": a.ts, "k_high": a.k_high}, "record": True,
            "sil_args": None if a.mode == "realtime" or a.no_compare_sil else sil_args, "run_args": sil_args,
            "timeout_s": max(60.0, a.timeout - 60.0), "faults": faults}


def fault_texts(fault: list[str], fault_file: Path | None) -> list[str]:
    """The --fault and --fault-file specs, each checked by the vocabulary (FaultSpecError: one line)."""
    from ..faults import spec as fault_spec

    fault_spec.check_count(fault)
    specs = [fault_spec.parse(s) for s in fault]
    if fault_file is not None:
        specs += fault_spec.read_file(fault_file)
    return [s.text for s in fault_spec.check_count(specs)]


@dataclass(frozen=True)
class BusPlan:
    """Where the session's bus is: the micro-VM, a private network namespace of the session's own (its own
    vcan, LCM isolated), or the user's interface as it is, in the user's namespace (LCM not isolated)."""
    transport: str     # native | vm
    why: str
    iface: str
    namespace: str     # vm | private | host
    unshare: tuple[str, ...] = ()  # the command that enters the private namespace

    @property
    def own_bus(self) -> bool:
        return self.namespace != "host"

    @property
    def lcm_isolated(self) -> bool:
        return self.namespace != "host"


def _userns_works() -> bool:
    """Unprivileged user namespaces are enabled (some distributions turn them off)."""
    try:
        return subprocess.run(["unshare", "-rn", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


class NoBus(RuntimeError):
    """No bus for the session: the message says what is missing (a permission, a module, an interface)."""


def plan_user_iface(iface: str) -> BusPlan:
    """--iface: the user's interface as it is, checked in this (the session's) namespace."""
    try:
        link = read_link(iface)
    except LinkError as e:
        raise NoBus(str(e)) from None
    if link is None:
        raise NoBus(f"no interface {iface} here (ip link show {iface}); a vcan: sudo modprobe vcan && "
                         f"sudo ip link add dev {iface} type vcan && sudo ip link set {iface} up")
    why = refusal(link, dbc_bitrate_bps())
    if why:
        raise NoBus(why)
    return BusPlan("native", f"--iface: {describe(link)}", iface, "host")


def plan_native_vcan0() -> BusPlan:
    """The kernel has SocketCAN; the default bus vcan0, for every starting point: as root, or as a user where
    the vcan module is loaded and user namespaces work, a private namespace that makes its own vcan0 (the
    host's, present or not, up or down, is left alone); else the host's vcan0 as it is, if it is up."""
    if shutil.which("unshare"):
        if os.geteuid() == 0:
            return BusPlan("native", "the kernel has SocketCAN; a private network namespace with its own vcan0",
                           "vcan0", "private", ("unshare", "-n"))
        if vcan_available() and _userns_works():
            return BusPlan("native", "the kernel has SocketCAN; a private (user) network namespace with its own "
                           "vcan0", "vcan0", "private", ("unshare", "-rn"))
    link = read_link("vcan0")
    if link is not None and link.up:
        return BusPlan("native", "the kernel has SocketCAN; the existing vcan0 (not root: no private namespace)",
                       "vcan0", "host")
    if link is not None:
        raise NoBus("vcan0 is down, and bringing it up needs CAP_NET_ADMIN (root): sudo ip link set vcan0 up")
    if not vcan_available():
        raise NoBus("no vcan0 here, and the vcan module is not loaded (loading it needs root): sudo modprobe "
                         "vcan, or make vcan0: sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && "
                         "sudo ip link set vcan0 up")
    raise NoBus("no vcan0 here, and creating it needs CAP_NET_ADMIN (root; user namespaces are disabled "
                     "here): sudo ip link add dev vcan0 type vcan && sudo ip link set vcan0 up")


def plan_bus(requested: str, iface: str | None = None) -> BusPlan:
    """The session's bus. NoBus (one line; the CLI exits 2) when there is none."""
    if iface is not None:
        if requested == "vm":
            raise NoBus("--iface is an interface of this machine: not with --transport vm")
        if not kernel_has_can():
            raise NoBus("this kernel has no SocketCAN (socket(AF_CAN) fails: the can and can-raw modules are "
                             f"missing), so it has no {iface}")
        return plan_user_iface(iface)
    if requested != "vm" and kernel_has_can():
        return plan_native_vcan0()
    if requested == "native":
        raise NoBus("this kernel has no SocketCAN (socket(AF_CAN) fails: the can and can-raw modules are "
                         "missing); --transport vm boots a micro-VM that has it")
    s = vm_mod.support()
    if not s.ok:
        raise NoBus(f"the kernel has no SocketCAN and the micro-VM is not ready: {s.reason}")
    return BusPlan("vm", "the kernel has no SocketCAN: micro-VM with Debian's kernel", "vcan0", "vm")


def choose_transport(requested: str) -> tuple[str, str]:
    """('native' | 'vm', why) for the default bus. NoBus when neither is possible."""
    plan = plan_bus(requested)
    return plan.transport, plan.why


def run_session(spec: dict, spec_path: Path, transport: str | BusPlan, timeout_s: float, console: Path,
                reaper: vm_mod.Reaper | None = None) -> dict:
    """Runs hil/session.py with the spec natively (in the plan's namespace) or in one VM boot. Returns facts
    about the run itself. A transport name alone: the default bus of plan_bus for it."""
    plan = transport if isinstance(transport, BusPlan) else plan_bus(transport)
    spec["iface"] = plan.iface
    spec["own_bus"] = plan.own_bus
    spec_path.write_text(json.dumps(spec, indent=1))
    py = sys.executable
    cmd = [py, "-m", "trunk_tools.hil.session", str(spec_path)]
    t0 = time.monotonic()
    if plan.transport == "native":
        with console.open("w") as f, ConsoleFollower(console):
            code = vm_mod.run_supervised([*plan.unshare, *cmd], timeout_s, stdout=f, stderr=subprocess.STDOUT,
                                         env=build_tree.child_env(), reaper=reaper)
        return {"exit": code, "wall_s": time.monotonic() - t0}
    rwdirs = sorted({spec_path.parent, *(Path(sc["out"]).parent for sc in spec["scenarios"])})
    exec_cmd = (f"{vm_mod.EMULATED_ENV}=1 PYTHONPATH={shlex.quote(build_tree.python_path())} {py} -m "
                f"trunk_tools.hil.session {spec_path}")
    print("trunk hil: booting the micro-VM (under software emulation this takes 20-40 s)", file=sys.stderr,
          flush=True)
    console.touch()
    with ConsoleFollower(console):
        r = vm_mod.run(exec_cmd, list(rwdirs), console, timeout_s, reaper=reaper)
    return {"exit": r.exit_code, "wall_s": r.wall_s, "kvm": r.kvm}


def compose(result: dict, transport: str, why: str, session: dict, plan: BusPlan | None = None) -> dict:
    """The `sim run` object of the twin, with the firmware's own view and the HIL figures."""
    twin = result.get("twin")
    if twin is None:
        out = {"outcome": "running", "success": False, "hil_ok": False,
               "hil_failure": "trunk-twin wrote no result (see its stderr in the record)"}
    else:
        out = dict(twin)
    fw = result.get("fw")
    if fw:
        out["firmware_state"] = fw["state"]
        out["firmware_faults"] = fw["fault_flags"]
        if "fault_reaction" in fw:
            out["fault_reaction"] = fw["fault_reaction"]
        out["firmware_rx_rejected"] = fw["rx"]["rejected"]
        out["firmware_loop"] = fw["loop"]
    gateway = result.get("gateway")
    if gateway is not None:
        # As `sim run --fault` says them: bus faults from the gateway, plant faults from the twin's nodes, the
        # firmware's fault events as it sent them (t in transition time).
        out["faults_injected"] = gateway["faults_injected"] + out.pop("plant_faults_injected", [])
        out["firmware_fault_events"] = gateway["firmware_fault_events"]
        out["fault_gateway"] = gateway["gateway"]
        if fw:
            out["firmware_rx_rejected_e2e"] = fw["rx"]["rejected_e2e"]
            out["firmware_rx_rejected_dlc"] = fw["rx"]["rejected_dlc"]
            out["firmware_rx_host_cmd_too_fast"] = fw["rx"].get("host_cmd_too_fast", 0)
            out["firmware_hip_held_cycles"] = fw.get("hip_held_cycles", 0)
            out["firmware_monitor"] = fw.get("monitor", {})
    bus = result.get("bus") or {}
    out["bus_load_percent"] = bus.get("load_nominal_percent")
    out["bus_load_wall_percent"] = bus.get("load_wall_percent")
    out["bus_frames"] = bus.get("frames")
    out["transport"] = transport
    out["transport_reason"] = why
    if plan is not None:
        out["iface"] = plan.iface
        out["bus_namespace"] = plan.namespace
        out["lcm_isolated"] = plan.lcm_isolated
    out["session_wall_s"] = session["wall_s"]
    if transport == "vm":
        out["vm_kvm"] = session.get("kvm", False)
    sil = result.get("sil")
    if sil is not None:
        out["sil_trajectory_sha256"] = sil.get("trajectory_sha256")
        out["equals_sil"] = sil.get("trajectory_sha256") == out.get("trajectory_sha256")
        if not out["equals_sil"] and out.get("hil_ok"):
            out["hil_ok"] = False
            out["hil_failure"] = "lockstep HIL and SIL trajectories differ on the same machine"
    notes = list(result.get("notes", []))
    if notes:
        out["session_notes"] = notes
        if out.get("hil_ok"):
            out["hil_ok"] = False
            out["hil_failure"] = notes[0]
    if not out.get("hil_ok"):  # a failed session (exit 1): the --json document says why in `error`
        out["error"] = out.get("hil_failure") or "the HIL session did not go as planned"
    return out


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    if a.time_scale is not None and not 1.0 <= a.time_scale <= 1000.0:
        p.error("--time-scale must be in 1..1000")
    if not 60.0 <= a.timeout <= 86400.0:
        p.error(f"--timeout must be 60..86400 s, got {a.timeout:g}")
    try:
        outputs.check([("--plot", a.plot, "plot"), ("--animate", a.animate, "animation"), ("--trace", a.trace, "csv"),
                       ("--record", a.record, "folder")], inputs=[a.fault_file, a.robot_file])
    except outputs.OutputError as e:
        p.error(str(e))
    if a.kp is None and (a.model or "").lower() != "rigid":
        p.error("--kp is required for a trunk with joints (K_low in N.m/rad)")
    from ..faults.spec import FaultSpecError
    try:
        a.faults = fault_texts(a.fault, a.fault_file)
    except FaultSpecError as e:
        p.error(str(e))
    # Every value as `sim run` checks it (trunk-sim's own validation), before anything is booted.
    from ..sim import trunk_sim
    try:
        trunk_sim.check(a.build, scenario_from_args(a, Path("unused"))["run_args"])
    except ValueError as e:
        p.error(str(e))
    except trunk_sim.TrunkSimError as e:
        print(f"trunk hil: error: {e}", file=sys.stderr)
        return 2
    if a.faults and a.iface:
        p.error("--fault needs the session's own two buses (the gateway joins vcan0 and vcan1): not with --iface")
    try:
        plan = plan_bus(a.transport, a.iface)
    except NoBus as e:
        print(f"trunk hil: error: {e}", file=sys.stderr)
        return 2
    transport, why = plan.transport, plan.why
    if a.mode == "realtime" and a.time_scale is None:
        a.time_scale = VM_TIME_SCALE if transport == "vm" else 1.0
    build = a.build.resolve()
    for exe in (build_tree.trunk_fw(build), build_tree.trunk_twin(build)):
        if not exe.is_file():
            print(f"trunk hil: error: {exe} is missing: run ./trunk setup", file=sys.stderr)
            return 2
    # Everything this command starts ends with it: SIGTERM/SIGHUP become an exception, so the session's
    # process group is killed and the temporary folders removed on the way out (as for Ctrl-C); the
    # reaper does both if this process is killed outright (SIGKILL).
    def on_signal(signum, frame):
        raise SystemExit(128 + signum)
    old_handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGHUP)}
    reaper = vm_mod.Reaper()
    tmp = None
    if a.record:
        out = a.record.resolve()
        out.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.mkdtemp(prefix="trunk-hil-")
        reaper.add_dir(tmp)
        out = Path(tmp) / "run"
    session_dir = Path(tempfile.mkdtemp(prefix="trunk-hil-session-"))
    reaper.add_dir(session_dir)
    try:
        if a.faults and not build_tree.fault_gateway(build).is_file():
            print(f"trunk hil: error: {build_tree.fault_gateway(build)} is missing: run ./trunk setup", file=sys.stderr)
            return 2
        spec = {"build": str(build), "summary": str(session_dir / "summary.json"),
                "scenarios": [scenario_from_args(a, out)]}
        print(f"trunk hil: {a.mode} on {plan.iface} via {transport} ({why})", file=sys.stderr)
        if not plan.lcm_isolated:
            print(f"trunk hil: note: LCM traffic is not isolated: the run's LCM messages go to every LCM program "
                  "on this machine, and theirs to the run", file=sys.stderr)
        session = run_session(spec, session_dir / "spec.json", plan, a.timeout, session_dir / "console.log",
                              reaper)
        try:
            result = json.loads((out / "result.json").read_text())
        except (OSError, ValueError):
            summary = read_json(session_dir / "summary.json") or {}
            if summary.get("error"):  # the bus could not be set up: one line, as for bad options
                print(f"trunk hil: error: {summary['error']}", file=sys.stderr)
                return 2
            tail = (session_dir / "console.log").read_text()[-3000:] if (session_dir / "console.log").exists() else ""
            print(f"trunk hil: error: the session produced no result (exit {session['exit']}).\n{tail}",
                  file=sys.stderr)
            return 1
        res = compose(result, transport, why, session, plan)
        if a.record:
            outputs.write_text(out / "hil.json", json.dumps(res, indent=1))
        if a.plot or a.animate or a.trace:
            from ..sim.run_plots import save_run_animation, save_run_plot
            from .trace import trace_from_lcm_log, write_csv

            types = build_tree.lcm_python_dir(build)
            title = (f"HIL {a.mode}: model {res.get('params', {}).get('model', '?')}, K_low {res['params']['k_low']:g}, "
                     f"Ts {a.ts:g} s: {res['outcome']}") if res.get("params") else "HIL run"
            if a.trace:
                write_csv(out / "lcm.log", a.ts, a.trace, types)
                print(f"trace: {a.trace}", file=sys.stderr)
            if a.plot or a.animate:
                tr = trace_from_lcm_log(out / "lcm.log", a.ts, types)
                if a.plot:
                    save_run_plot(tr, a.plot, a.ts, title, res)
                    print(f"plot: {a.plot}", file=sys.stderr)
                if a.animate:
                    save_run_animation(tr, a.animate, title)
                    print(f"animation: {a.animate}", file=sys.stderr)
        if a.json:
            print(json.dumps(res))
        else:
            print(f"transport {transport}; {a.mode}; outcome {res.get('outcome')}; "
                  f"peak hip torque {res.get('peak_hip_torque_Nm', float('nan')):.1f} N.m; "
                  f"cycles {res.get('cycles')}; late {res.get('late_frames')}, missing {res.get('missing_frames')}; "
                  f"bus load {res.get('bus_load_percent') or 0:.1f} %")
            if "equals_sil" in res:
                print(f"trajectory_sha256 {res.get('trajectory_sha256')} ({'=' if res['equals_sil'] else '!='} SIL)")
            if not res.get("hil_ok"):
                print(f"HIL session failed: {res.get('hil_failure')}")
        if a.record:
            print(f"record: {out}", file=sys.stderr)
        return 0 if res.get("hil_ok") else 1
    except KeyboardInterrupt:
        print("trunk hil: interrupted: the session was stopped", file=sys.stderr)
        return 130
    finally:
        shutil.rmtree(session_dir, ignore_errors=True)
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
        reaper.close()
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())
