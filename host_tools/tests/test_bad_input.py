"""Every host tool survives bad input and loses nothing (issue 9, section 5): each class of bad input gets
one error line (`<tool>: error: ...`, no traceback), exit status 2, and no file changed."""
from __future__ import annotations

import hashlib
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from trunk_tools.build_tree import REPO_ROOT, child_env
from trunk_tools.sweep import db as sweep_db
from trunk_tools.sweep.grid import SweepError, SweepSpec

HOST_TOOLS = REPO_ROOT / "host_tools"


def tool(module: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True, timeout=timeout,
                          env=child_env(), cwd=HOST_TOOLS)


def digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def folder_state(d: Path) -> dict[str, str | None]:
    return {p.name: digest(p) for p in sorted(d.iterdir())}


def assert_one_error_line(p: subprocess.CompletedProcess, prog: str, *words: str) -> None:
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith(f"{prog}: error:"), p.stderr
    for w in words:
        assert w.lower() in last.lower(), p.stderr


def write_log(path: Path, n: int = 50, **kw) -> Path:
    with can.Logger(str(path)) as w:
        for i in range(n):
            w(can.Message(timestamp=1.0 + i * 1e-3, arbitration_id=0x181, is_extended_id=False, data=bytes(8),
                          channel="vcan0", **kw))
    return path


BAD_CONTENT = {
    "garbage": lambda good: os.urandom(700),
    "text": lambda good: b"hello, this is not a CAN log\n",
    "truncated": lambda good: good[: len(good) // 2 + 7],
    "empty": lambda good: b"",
}


# ---- data loss -----------------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_convert_onto_its_own_source_is_refused_and_the_recording_kept(tmp_path, suffix):
    src = write_log(tmp_path / f"a{suffix}")
    before = folder_state(tmp_path)
    p = tool("trunk_tools.bus.log", "convert", str(src), str(src))
    assert_one_error_line(p, "can-log", "one of the command's inputs")
    assert folder_state(tmp_path) == before


@pytest.mark.parametrize("kind", sorted(BAD_CONTENT))
@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_a_failed_conversion_leaves_the_destination_as_it_was(tmp_path, suffix, kind):
    good = write_log(tmp_path / f"good{suffix}").read_bytes()
    bad = tmp_path / f"bad{suffix}"
    bad.write_bytes(BAD_CONTENT[kind](good))
    dst = write_log(tmp_path / "existing.blf", n=7)
    before = folder_state(tmp_path)
    p = tool("trunk_tools.bus.log", "convert", str(bad), str(dst))
    assert_one_error_line(p, "can-log", bad.name)
    assert folder_state(tmp_path) == before  # no temporary file left either


def test_a_conversion_replaces_the_destination_only_when_complete(tmp_path):
    src = write_log(tmp_path / "a.log", n=40)
    dst = write_log(tmp_path / "b.asc", n=3)
    p = tool("trunk_tools.bus.log", "convert", str(src), str(dst))
    assert p.returncode == 0, p.stderr
    assert len(list(can.LogReader(str(dst)))) == 40
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.log", "b.asc"]


# ---- corrupt logs: can-monitor ------------------------------------------------------------------

@pytest.mark.parametrize("kind", sorted(BAD_CONTENT) + ["directory"])
@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf"])
def test_monitor_refuses_a_bad_log_with_one_line(tmp_path, suffix, kind):
    bad = tmp_path / f"bad{suffix}"
    if kind == "directory":
        bad.mkdir()
    else:
        bad.write_bytes(BAD_CONTENT[kind](write_log(tmp_path / f"good{suffix}").read_bytes()))
    before = folder_state(tmp_path)
    p = tool("trunk_tools.bus.monitor", "--log", str(bad))
    assert_one_error_line(p, "can-monitor", bad.name)
    assert p.stdout == ""  # nothing decoded from a file that is not read whole
    assert folder_state(tmp_path) == before


def test_monitor_tells_extended_and_remote_frames_from_the_dbc_frames(tmp_path):
    log = tmp_path / "mixed.log"
    with can.Logger(str(log)) as w:
        w(can.Message(timestamp=1.0, arbitration_id=0x182, is_extended_id=True, data=bytes(8), channel="vcan0"))
        w(can.Message(timestamp=1.001, arbitration_id=0x181, is_extended_id=False, is_remote_frame=True, dlc=8,
                      channel="vcan0"))
        w(can.Message(timestamp=1.002, arbitration_id=0x182, is_extended_id=False, data=bytes(8), channel="vcan0"))
    p = tool("trunk_tools.bus.monitor", "--log", str(log))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 3
    assert "HIP_FB" not in lines[0] and "00000182" in lines[0] and "extended" in lines[0]
    assert "REMOTE FRAME" in lines[1] and "ERROR" not in lines[1]
    assert "HIP_FB" in lines[2]


# ---- can-command --------------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["--counter", "-1", "status"], "0..15"),
    (["--counter", "16", "status"], "0..15"),
    (["start", "--kp", "200", "--ts", "0.1505"], "resolution"),
    (["start", "--kp", "1e400", "--ts", "0.15"], "finite"),
    (["start", "--kp", "200.05", "--ts", "0.15"], "resolution"),
    (["--timeout", "nan", "status"], "timeout"),
])
def test_can_command_refuses_what_the_firmware_would_not_get(args, words):
    p = tool("trunk_tools.bus.command", "-i", "virtual", "-c", "test-bad-input", *args)
    assert_one_error_line(p, "can-command", words)


@pytest.mark.parametrize("args", [["--duration", "nan"], ["--duration", "-1"], ["--count", "0"]])
def test_monitor_and_log_refuse_endless_or_empty_limits(tmp_path, args):
    p = tool("trunk_tools.bus.monitor", "-i", "virtual", "-c", "test-bad-input", *args, timeout=20)
    assert_one_error_line(p, "can-monitor")
    p = tool("trunk_tools.bus.log", "record", str(tmp_path / "r.log"), "-i", "virtual", "-c", "x", *args, timeout=20)
    assert_one_error_line(p, "can-log")
    assert list(tmp_path.iterdir()) == []


# ---- sweep: grid size, --db ---------------------------------------------------------------------

def test_a_grid_is_counted_before_it_is_made():
    spec = SweepSpec(["A", "B"], [float(k) for k in range(49001)], [0.05] * 59951, [10.0], [0.0], [0.0])
    assert spec.size() == 2 * 49001 * 59951
    t0 = time.monotonic()
    with pytest.raises(SweepError, match=f"{2 * 49001 * 59951} points"):
        spec.check_size()
    assert time.monotonic() - t0 < 1.0  # counted, not materialised (that took minutes and 9 GB)


def make_foreign_db(path: Path) -> Path:
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE contacts (name TEXT, phone TEXT)")
    con.execute("INSERT INTO contacts VALUES ('a', '1')")
    con.commit()
    con.close()
    return path


def make_sweep_db(path: Path) -> Path:
    sweep_db.connect(path).close()
    return path


BAD_DBS = {
    "foreign": make_foreign_db,
    "garbage": lambda p: (p.write_bytes(os.urandom(5000)), p)[1],
    "truncated": lambda p: (p.write_bytes(make_sweep_db(p).read_bytes()[:1500]), p)[1],
    "directory": lambda p: (p.mkdir(), p)[1],
    "text": lambda p: (p.write_text("runs,sweeps\n"), p)[1],
}


@pytest.mark.parametrize("kind", sorted(BAD_DBS))
def test_a_bad_database_is_refused_and_left_untouched(tmp_path, kind):
    db = BAD_DBS[kind](tmp_path / "x.sqlite")
    for f in tmp_path.glob("x.sqlite-*"):
        f.unlink()
    before = folder_state(tmp_path)
    for readonly in (False, True):
        with pytest.raises(sweep_db.SweepDbError, match="x.sqlite"):
            sweep_db.connect(db, readonly=readonly)
    assert folder_state(tmp_path) == before


def test_report_refuses_a_bad_or_empty_database_with_one_line(tmp_path):
    for kind in ("foreign", "garbage", "directory"):
        db = BAD_DBS[kind](tmp_path / f"{kind}.sqlite")
        before = folder_state(tmp_path)
        p = tool("trunk_tools.report", "--db", str(db), "--out", str(tmp_path / "out"), "--no-traces")
        assert_one_error_line(p, "trunk report", kind)
        assert folder_state(tmp_path) == before
    (tmp_path / "empty.sqlite").write_bytes(b"")
    p = tool("trunk_tools.report", "--db", str(tmp_path / "empty.sqlite"), "--out", str(tmp_path / "o2"))
    assert_one_error_line(p, "trunk report", "empty")


def test_a_killed_sweep_is_marked_killed_by_the_next(tmp_path):
    db = make_sweep_db(tmp_path / "s.sqlite")
    con = sweep_db.connect(db)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    sid = sweep_db.start_sweep(con, "x", {}, False, {}, "v", 1)
    con.execute("UPDATE sweeps SET options = json_set(options, '$.pid', ?) WHERE id = ?", (dead.pid, sid))
    live = sweep_db.start_sweep(con, "y", {}, False, {}, "v", 1)  # marks the dead one; this process is alive
    assert sweep_db.mark_dead_sweeps(con) == 0
    status = dict(con.execute("SELECT id, status FROM sweeps").fetchall())
    assert status == {sid: "killed", live: "running"}


# ---- hil-trace ----------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["garbage", "text", "directory", "truncated"])
def test_hil_trace_refuses_a_bad_lcm_log(tmp_path, kind):
    import lcm
    log = tmp_path / "run.lcmlog"
    if kind == "directory":
        log.mkdir()
    elif kind == "truncated":
        ev = lcm.EventLog(str(log), "w", overwrite=True)
        for i in range(20):
            ev.write_event(1000 * i, "TRUNK_TWIN_STATE", bytes(300))
        ev.close()
        log.write_bytes(log.read_bytes()[:3333])
    else:
        log.write_bytes(os.urandom(3000) if kind == "garbage" else b"not an lcm log\n")
    before = folder_state(tmp_path)
    p = tool("trunk_tools.hil.trace", str(log), "--ts", "0.15", "--csv", str(tmp_path / "t.csv"))
    assert_one_error_line(p, "hil-trace", "run.lcmlog")
    assert folder_state(tmp_path) == before


def test_hil_trace_checks_its_output_paths_first(tmp_path):
    p = tool("trunk_tools.hil.trace", str(tmp_path / "missing.lcmlog"), "--ts", "0.15",
             "--plot", str(tmp_path / "no" / "such" / "f.png"))
    assert_one_error_line(p, "hil-trace", "does not exist")


# ---- left running: the VM's process group and temporary folders end with the command ------------

CHILD = """
import sys, tempfile, time
from pathlib import Path
from trunk_tools.hil import vm
d = Path(tempfile.mkdtemp(prefix="trunk-hil-test-"))
r = vm.Reaper([d])
print(d, flush=True)
vm.run_supervised(["sh", "-c", "sleep 300 & echo $! ; wait"], 600, stdout=sys.stdout, reaper=r)
"""


def running(pid: int) -> bool:
    """Alive and not a zombie (a killed orphan waits for init to reap it)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
def test_a_killed_command_takes_its_process_group_and_temp_folders_with_it(sig):
    p = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True, env=child_env(),
                         cwd=HOST_TOOLS)
    tmp = Path(p.stdout.readline().strip())
    grandchild = int(p.stdout.readline().strip())
    assert tmp.is_dir()
    assert running(grandchild)  # in the VM's own session
    p.send_signal(sig)
    p.wait(timeout=20)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if not running(grandchild):
            break
        time.sleep(0.05)
    else:
        os.kill(grandchild, signal.SIGKILL)
        pytest.fail(f"the supervised group outlived its command (signal {sig.name})")
    # The command ended without closing its reaper (killed, or unwound by Ctrl-C): the folder goes too.
    while tmp.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not tmp.exists()
    assert p.returncode != 0


# ---- the twin: run length bounded, no silent overflow -------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["--dt-support", "1e-15"], "physics steps per control period"),
    (["--dt", "1e-12"], "physics steps per control period"),
    (["--settle", "1e9"], "would simulate"),
    (["--hold", "1e12"], "would simulate"),
    (["--dt", "0.000001", "--dt-support", "0.000001", "--hold", "3000"], "physics steps"),
])
def test_the_twin_refuses_runs_without_bound_at_once(trunk_sim, args, words):
    t0 = time.monotonic()
    p = subprocess.run([str(trunk_sim), "run", "--model", "A", "--kp", "200", "--ts", "0.15", *args, "--json"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and words in p.stderr
    assert time.monotonic() - t0 < 30


def test_explicit_contacts_above_their_stable_step_are_said_on_stderr(trunk_sim):
    base = [str(trunk_sim), "run", "--model", "A", "--kp", "200", "--ts", "0.15", "--hold", "0.05", "--settle", "0.2",
            "--contact-integration", "explicit", "--json"]
    p = subprocess.run(base + ["--dt-support", "0.000125", "--dt", "0.000125"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and "stable" in p.stderr
    p = subprocess.run(base + ["--dt-support", "0.0000625", "--dt", "0.000125"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0 and "warning" not in p.stderr
