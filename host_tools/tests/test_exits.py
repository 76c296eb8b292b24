"""Issue 21, class 3: exits. Every Python command of ./trunk starts through trunk_tools.entry, which ./trunk
execs: a signal to `./trunk`'s own pid (what a user, `timeout -s INT` or a service manager knows), SIGINT even
where it was started ignored, ends it and everything beneath it (an orphan in its own session too), quietly,
130 / 143; with --json a failure prints one JSON document with an `error` field; a usage error is exit 2
for every command of the CLI's own list."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

import cli_walk
from trunk_tools.build_tree import REPO_ROOT, child_env
from trunk_tools.entry import children, json_failure

LONG_RUN = ["run", "--model", "A", "--kp", "200", "--ts", "0.15", "--no-stop-at-failure", "--hold", "2000"]


def alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def cmdline(pid: int) -> str:
    try:
        return open(f"/proc/{pid}/cmdline", "rb").read().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def wait_until(what: str, found, p: subprocess.Popen, timeout: float = 120):
    """Polls found() until it gives something (the command got there) or the command ended."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and p.poll() is None:
        got = found()
        if got:
            return got
        time.sleep(0.05)
    p.kill()
    try:
        err = p.communicate(timeout=10)[1]
    except subprocess.TimeoutExpired:  # a grandchild holds the pipes
        err = ""
    pytest.fail(f"{what}: never came (exit {p.returncode}): {err[-1500:]}")


def wait_gone(pids: list[int], timeout: float = 30) -> list[int]:
    deadline = time.monotonic() + timeout
    while any(alive(k) for k in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [k for k in pids if alive(k)]


def start_detached(argv: list[str], env: dict, ignore_sigint: bool) -> subprocess.Popen:
    def pre():
        os.setsid()  # not a terminal's process group: the signal goes to this pid only
        if ignore_sigint:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a script's background job starts

    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, preexec_fn=pre)


@pytest.fixture(scope="module")
def front_door():
    if not (REPO_ROOT / "build" / "build.ninja").is_file() or not (REPO_ROOT / ".venv" / "bin" / "python").exists():
        pytest.skip("./trunk needs the checkout's build/ and .venv")
    env = dict(os.environ)
    env.pop("TRUNK_BUILD_DIR", None)  # ./trunk builds and uses build/
    return env


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["INT", "TERM"])
def test_a_signal_to_the_trunk_scripts_pid_ends_the_command_and_its_children_quietly(sig, code, front_door):
    p = start_detached([str(cli_walk.TRUNK), "sim", *LONG_RUN, "--json"], front_door, ignore_sigint=True)
    # ./trunk checks the set-up (perhaps builds), then execs: the same pid runs the command, whose child is trunk-sim
    sims = wait_until("trunk-sim under ./trunk's pid",
                      lambda: "trunk_tools.entry" in cmdline(p.pid)
                      and [k for k in children(p.pid) if "trunk-sim" in cmdline(k)], p)
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, err[-1500:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    doc = json.loads(out)  # the whole of stdout: one document
    assert doc["error"] and doc["exit"] == code
    assert not wait_gone(sims), "trunk-sim outlived the command"


def test_an_orphan_in_its_own_session_is_ended_with_the_command(tmp_path):
    """The subreaper: what a command's child left behind in another session (a micro-VM, a daemon) comes to
    the command's process, not to init, and is ended with it."""
    cmd = tmp_path / "leaves_an_orphan.py"
    cmd.write_text("import subprocess, time\n"
                   "def main(argv):\n"
                   "    subprocess.run(['setsid', '-f', 'sleep', '600'], check=True,  # its parent exits at once\n"
                   "                   stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)\n"
                   "    time.sleep(600)\n")
    p = start_detached([sys.executable, "-m", "trunk_tools.entry", str(cmd)], child_env(), ignore_sigint=False)
    orphans = wait_until("the orphan reparented to the command", lambda: [k for k in children(p.pid)
                                                                           if cmdline(k).startswith("sleep 600")], p)
    assert os.getsid(orphans[0]) != os.getsid(p.pid)  # in a session of its own: a process-group kill misses it
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 143 and "Traceback" not in err, err
    left = wait_gone(orphans)
    for k in left:
        os.kill(k, signal.SIGKILL)
    assert not left, "the orphan outlived the command"


def test_the_trunk_script_execs_so_its_pid_is_the_commands():
    text = cli_walk.TRUNK.read_text()
    for name in cli_walk.commands():
        line = next(x for x in text.splitlines() if x.strip().startswith(f"{name})"))
        assert 'exec "$PY" -m trunk_tools.entry' in line, name


# The shell's own commands, as ./trunk runs them; `test` hands its arguments to pytest (whose usage errors
# are pytest's, after the C++ tests).
SHELL_COMMANDS = {"setup", "fuzz"}
NOT_WALKED = {"test": "its arguments go to pytest after the C++ tests"}


def test_every_command_of_the_cli_is_walked_for_usage_errors():
    assert cli_walk.all_names() == set(cli_walk.commands()) | SHELL_COMMANDS | set(NOT_WALKED)


@pytest.mark.parametrize("name", sorted(cli_walk.all_names() - set(NOT_WALKED)))
def test_a_usage_error_is_exit_2_in_one_line(name, build_dir, front_door):
    if name in SHELL_COMMANDS:
        r = subprocess.run([str(cli_walk.TRUNK), name, "--no-such-option-21"], capture_output=True, text=True,
                           env=front_door, timeout=120)
    else:
        r = cli_walk.run(cli_walk.commands()[name], ["--no-such-option-21"], build_dir, timeout=120)
    assert r.returncode == 2, (name, r.returncode, r.stderr[-800:])
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert "error" in r.stderr.strip().splitlines()[-1], r.stderr


def test_an_unknown_command_is_exit_2(front_door):
    r = subprocess.run([str(cli_walk.TRUNK), "no-such-command-21"], capture_output=True, text=True, env=front_door,
                       timeout=60)
    assert r.returncode == 2 and "unknown command 'no-such-command-21'" in r.stderr


def test_an_unreported_failure_is_one_line_and_json_under_json(tmp_path):
    bad = tmp_path / "boom.py"
    bad.write_text("def main(argv):\n    print('{\"half\": ')\n    raise RuntimeError('the disk went away')\n")
    env = child_env()
    env.pop("TRUNK_PROG", None)  # ./trunk test's own: the command is then named by its file
    r = subprocess.run([sys.executable, "-m", "trunk_tools.entry", str(bad), "--json"], capture_output=True, text=True,
                       env=env, timeout=60)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == ["trunk boom: error: RuntimeError: the disk went away"]
    assert json.loads(r.stdout) == {"error": "trunk boom: error: RuntimeError: the disk went away", "exit": 1}


def test_a_failed_commands_own_document_gets_the_error_field(build_dir):
    r = cli_walk.run(cli_walk.commands()["bus-load"], ["--json", "--max-percent", "0.01"], build_dir)
    assert r.returncode == 1, r.stderr
    doc = json.loads(r.stdout)
    assert doc["within_limit"] is False and "exceeds the limit" in doc["error"] and doc["exit"] == 1
    ok = cli_walk.run(cli_walk.commands()["bus-load"], ["--json"], build_dir)
    assert ok.returncode == 0 and "error" not in json.loads(ok.stdout)  # a success is the document as it was


def test_a_commands_own_error_field_is_kept(build_dir):
    r = cli_walk.run(cli_walk.commands()["can-command"], ["-i", "virtual", "-c", "exits21", "--timeout", "0.2",
                                                          "--json", "status"], build_dir)
    assert r.returncode == 3, r.stderr
    assert json.loads(r.stdout) == {"error": "can-command: no FW_STATUS from the firmware within 0.2 s", "exit": 3}


@pytest.mark.parametrize("text", ["", '{"frames": [1, 2', "[1, 2]", "not json\n"])
def test_a_failure_without_a_whole_object_is_one_error_document(text):
    assert json.loads(json_failure(text, 143, "terminated (SIGTERM)")) == {"error": "terminated (SIGTERM)", "exit": 143}
