"""Issue 21, class 1: every file a command produces goes through the one writer (trunk_tools/outputs.py).
Walked over every command of `./trunk`'s own list (cli_walk): each output option refused up front (a folder,
a missing folder, a folder that is a file, an unwritable folder, a suffix its format does not have) with
one line naming it and exit 2, nothing written; never one of the command's inputs (by path or inode) nor
two outputs the same file; a refused run leaves an existing file as it was; new files get the umask's
mode (022 and 077), replaced ones keep theirs. The walk's tables are checked against the CLI's list, so a
new command fails here until its outputs are declared."""
from __future__ import annotations

import hashlib
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import cli_walk
from trunk_tools import outputs
from trunk_tools.faults.matrix import REACTIONS

SIM = ["run", "--model", "A", "--kp", "200", "--ts", "0.15", "--settle", "0.2", "--hold", "0.1"]
HIL = ["--model", "A", "--kp", "200", "--ts", "0.15", "--transport", "vm"]
SWEEP = ["--model", "A", "--kp", "200", "--ts", "0.15", "--settle", "0.2", "--hold", "0.1"]
FAULTS = ["--only", "SYNC", "--onset", "swing", "--no-compare"]
TUNE = ["--model", "A", "--spread", "kd=10%", "--kp", "200", "--ts", "0.15", "--robots", "20", "--min-success", "0.8",
        "--trials", "1", "--polish", "0", "--verify-robots", "5", "--map-robots", "5", "--map-cells", "2"]
IDENTIFY = ["{SILLOG}", "--fit", "kd", "--starts", "1", "--max-evaluations", "2"]

# Each command's output options: (label, kind, argv with {OUT} for the output and {NAME} for fixtures).
OUTPUTS: dict[str, list[tuple[str, str, list[str]]]] = {
    "sim": [("--plot", "plot", SIM + ["--plot", "{OUT}"]), ("--animate", "animation", SIM + ["--animate", "{OUT}"]),
            ("--trace", "csv", SIM + ["--trace", "{OUT}"])],
    "hil": [("--plot", "plot", HIL + ["--plot", "{OUT}"]), ("--animate", "animation", HIL + ["--animate", "{OUT}"]),
            ("--trace", "csv", HIL + ["--trace", "{OUT}"]), ("--record", "folder", HIL + ["--record", "{OUT}"])],
    "hil-trace": [(o, k, ["{LCMLOG}", "--lcm-types", "{TYPES}", "--ts", "0.15", o, "{OUT}"])
                  for o, k in (("--csv", "csv"), ("--plot", "plot"), ("--animate", "animation"))],
    "export": [("--mcap", "mcap", ["--mcap", "{OUT}", "--trace", "{CSV}"])],
    "can-log": [("record", "can_log", ["record", "{OUT}", "-i", "virtual", "-c", "walk", "--duration", "0.2"]),
                ("convert", "can_log", ["convert", "{CANLOG}", "{OUT}"])],
    "report": [("--out", "folder", ["--db", "{DB}", "--out", "{OUT}", "--no-traces"])],
    "demo": [("--out", "folder", ["--out", "{OUT}", "--sil-only"])],
    "sweep": [("--db", "sqlite", SWEEP + ["--db", "{OUT}", "--dry-run"])],
    "paper": [("--db", "sqlite", ["--db", "{OUT}", "--dry-run"]), ("--out", "folder", ["--out", "{OUT}", "--dry-run"])],
    "faults": [("--out", "folder", FAULTS + ["--out", "{OUT}"])],
    "keygen": [("--out", "key", ["--out", "{OUT}"])],
    "tune": [("--study", "sqlite", TUNE + ["--study", "{OUT}"]), ("--report", "folder", TUNE + ["--report", "{OUT}"])],
    "identify": [("--out", "json", IDENTIFY + ["--out", "{OUT}"]),
                 ("--report", "folder", IDENTIFY + ["--report", "{OUT}"])],
}
# Commands that write no file of the user's (stdout only; the build's own files; mutate its mutants into the
# checkout's sources, restored after each).
NO_FILES = {"setup", "test", "fuzz", "bus-load", "firmware-size", "pil", "bench", "can-link", "can-monitor",
            "can-command", "sim-control", "lcm-spy", "mutate"}
SUFFIX = {"plot": ".png", "animation": ".gif", "csv": ".csv", "mcap": ".mcap", "can_log": ".asc", "sqlite": ".sqlite",
          "folder": "", "key": ".key", "json": ".json"}
MAKES_ITS_FOLDERS = {"folder", "sqlite"}  # an output folder, a database: missing folders are made (out/)
FIXTURES = ("{LCMLOG}", "{TYPES}", "{CSV}", "{CANLOG}", "{DB}", "{FAULTS}", "{SILLOG}")


def test_every_command_of_the_cli_is_walked():
    names = cli_walk.all_names()
    assert len(names) > 20
    assert names == set(OUTPUTS) | NO_FILES, "declare the new command's outputs in OUTPUTS (or NO_FILES)"
    assert set(OUTPUTS) <= set(cli_walk.commands())


@pytest.fixture(scope="module")
def fx(tmp_path_factory, build_dir):
    """The inputs the commands read: an LCM log, a trace CSV, a candump log, a sweep database."""
    from test_hil_trace import LCM_DIR, state, write_log
    d = tmp_path_factory.mktemp("inputs")
    types = d / "types"
    subprocess.run([str(Path(sys.executable).parent / "lcm-gen"), "--python", "--ppath", str(types),
                    *map(str, sorted(LCM_DIR.glob("*.lcm")))], check=True, capture_output=True)
    sys.path.insert(0, str(types))
    import trunk_lcm
    write_log(d / "run.lcmlog", [("TRUNK_TWIN_STATE", state(trunk_lcm, k, -0.002 + 0.001 * k)) for k in range(5)])
    sys.path.remove(str(types))
    (d / "candump.log").write_text("(1.000000) vcan0 080#01\n(1.001000) vcan0 181#0000000000000000\n")
    r = cli_walk.run(cli_walk.commands()["sim"], SIM + ["--trace", str(d / "trace.csv")], build_dir)
    assert r.returncode == 0, r.stderr
    r = cli_walk.run(cli_walk.commands()["sweep"], SWEEP + ["--db", str(d / "db.sqlite"), "--no-progress"], build_dir)
    assert r.returncode == 0, r.stderr
    (d / "faults.json").write_text('{"faults": []}')
    # A SIL run's CAN log, as identify reads a bench's (the robot at rest before the Start: the default settle)
    r = cli_walk.run(cli_walk.commands()["sim"], ["run", "--model", "A", "--kp", "200", "--ts", "0.15", "--hold", "0.1",
                                                  "--can-log", str(d / "sil.log")], build_dir)
    assert r.returncode == 0, r.stderr
    return {"LCMLOG": d / "run.lcmlog", "TYPES": types, "CSV": d / "trace.csv", "CANLOG": d / "candump.log",
            "DB": d / "db.sqlite", "FAULTS": d / "faults.json", "SILLOG": d / "sil.log"}


def argv_of(template: list[str], out: Path | str, fx: dict) -> list[str]:
    return [str(out) if a == "{OUT}" else str(fx[a[1:-1]]) if a.startswith("{") else a for a in template]


def state_of(d: Path) -> dict:
    return {str(p.relative_to(d)): (hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir",
                                    stat.S_IMODE(p.stat().st_mode)) for p in sorted(d.rglob("*"))}


def refused(r, *words: str) -> None:
    """Exit 2, no traceback, the last line an error that says each of `words` (the path, the reason)."""
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr[-1500:])
    assert "Traceback" not in r.stderr, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "error" in last, r.stderr
    for w in words:
        assert w in last, (w, r.stderr[-1500:])


# Each bad path (built in a folder `w`) and the words the refusal must say beside the path.
BAD = {
    "a file where its folder should be": (lambda w, s: w / "afile" / f"x{s}", "is not a folder"),
    "a folder that cannot be written": (lambda w, s: w / "ro" / f"x{s}", "not writable"),
    "a folder": (lambda w, s: w / "adir", "is a folder"),
    "a missing folder": (lambda w, s: w / "no" / "such" / f"x{s}", "does not exist"),
    "a suffix of another format": (lambda w, s: w / "x.txt", "'.txt'"),
}


def applies(kind: str, what: str) -> bool:
    if kind == "folder":  # an existing folder is what it wants; a missing one it makes
        return what in ("a file where its folder should be", "a folder that cannot be written")
    if what == "a missing folder":
        return kind not in MAKES_ITS_FOLDERS
    if what == "a suffix of another format":
        return outputs.KINDS[kind] != ("",)
    return True


CASES = [(c, label, kind, tpl, what) for c, outs in OUTPUTS.items() for label, kind, tpl in outs for what in BAD
         if applies(kind, what)]


@pytest.mark.parametrize("command, label, kind, tpl, what", CASES,
                         ids=[f"{c}-{l}-{w.replace(' ', '_')}" for c, l, _, _, w in CASES])
def test_a_bad_output_path_is_refused_before_any_work(command, label, kind, tpl, what, tmp_path, fx, build_dir):
    work = tmp_path / "w"
    work.mkdir()
    (work / "afile").write_text("x")
    (work / "adir").mkdir()
    (work / "ro").mkdir()
    (work / "ro").chmod(0o555)  # root too obeys it: modes_bind_root
    make, reason = BAD[what]
    path = make(work, SUFFIX[kind])
    before = state_of(work)
    r = cli_walk.run(cli_walk.commands()[command], argv_of(tpl, path, fx), build_dir, timeout=120,
                     modes_bind_root=True)
    refused(r, reason)
    assert str(path) in r.stderr or str(path.parent) in r.stderr, r.stderr
    assert state_of(work) == before  # nothing written, nothing made


def hardlink(src: Path, dst: Path) -> Path:
    os.link(src, dst)
    return dst


def copy(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes())
    return dst


# An output onto an input (the same file by inode, under another name with the output's suffix), and two
# outputs of one command the same file.
ONTO_INPUTS = {
    "sim": lambda fx, t: SIM + ["--fault-file", str(fx["FAULTS"]), "--trace", str(hardlink(fx["FAULTS"], t / "f.csv"))],
    "hil": lambda fx, t: HIL + ["--fault-file", str(fx["FAULTS"]), "--trace", str(hardlink(fx["FAULTS"], t / "f.csv"))],
    "hil-trace": lambda fx, t: [str(fx["LCMLOG"]), "--lcm-types", str(fx["TYPES"]), "--csv",
                                str(hardlink(fx["LCMLOG"], t / "log.csv"))],
    "hil-trace-by-name": lambda fx, t: [str(copy(fx["LCMLOG"], t / "log.csv")), "--lcm-types", str(fx["TYPES"]),
                                        "--csv", str(t / "log.csv")],
    "export": lambda fx, t: ["--trace", str(fx["CSV"]), "--mcap", str(hardlink(fx["CSV"], t / "t.mcap"))],
    "can-log": lambda fx, t: ["convert", str(fx["CANLOG"]), str(hardlink(fx["CANLOG"], t / "c.asc"))],
    "report": lambda fx, t: ["--db", str(fx["DB"]), "--out", str(fx["DB"]), "--no-traces"],
    "report-db-named-index-html": lambda fx, t: ["--db", str(hardlink(fx["DB"], t / "index.html")), "--out", str(t),
                                                 "--no-traces"],
    "faults": lambda fx, t: FAULTS + ["--reactions", str(copy(REACTIONS, t / "fault_matrix.json")), "--out", str(t)],
    "sim-two-outputs": lambda fx, t: SIM + ["--trace", str(t / "a.csv"), "--plot", str(t / "a.png"),
                                            "--animate", str(hardlink(t / "a.png", t / "a.gif"))],
    "identify": lambda fx, t: [*argv_of(IDENTIFY, "", fx), "--robot-file", str(copy(fx["FAULTS"], t / "r.json")),
                               "--out", str(t / "r.json")],
    "hil-trace-two-outputs": lambda fx, t: [str(fx["LCMLOG"]), "--lcm-types", str(fx["TYPES"]), "--plot",
                                            str(t / "p.png"), "--animate", str(hardlink(t / "p.png", t / "p.gif"))],
}


def base_command(case: str) -> str:
    return next(c for c in sorted(cli_walk.commands(), key=len, reverse=True) if case == c or case.startswith(c + "-"))


def test_every_command_that_reads_a_file_is_walked_onto_its_inputs():
    readers = {c for c, outs in OUTPUTS.items() for _, _, tpl in outs if set(tpl) & set(FIXTURES)}
    assert readers <= {base_command(c) for c in ONTO_INPUTS}


@pytest.mark.parametrize("case", sorted(ONTO_INPUTS))
def test_an_output_is_never_an_input_nor_another_output(case, tmp_path, fx, build_dir):
    (tmp_path / "a.png").write_bytes(b"png")
    (tmp_path / "p.png").write_bytes(b"png")
    argv = ONTO_INPUTS[case](fx, tmp_path)
    inputs_before = {k: hashlib.sha256(Path(v).read_bytes()).hexdigest() for k, v in fx.items() if Path(v).is_file()}
    before = state_of(tmp_path)
    r = cli_walk.run(cli_walk.commands()[base_command(case)], argv, build_dir)
    refused(r)
    said = r.stderr.strip().splitlines()[-1]
    assert any(w in said for w in ("one of the command's inputs", "are the same file", "is not a folder")), said
    assert state_of(tmp_path) == before
    assert {k: hashlib.sha256(Path(v).read_bytes()).hexdigest() for k, v in fx.items() if Path(v).is_file()} == inputs_before


# Runs refused (bad values, bad inputs) onto existing files: every existing file stays as it was.
REFUSED_RUNS = {
    "sweep-ts-0": ("sweep", lambda fx, t: ["--model", "A", "--kp", "200", "--ts", "0", "--db",
                                           str(copy(fx["DB"], t / "e.sqlite"))]),
    "paper-workers-0": ("paper", lambda fx, t: ["--workers", "0", "--db", str(copy(fx["DB"], t / "e.sqlite")),
                                                "--out", str(t)]),
    "report-not-a-database": ("report", lambda fx, t: ["--db", str(t / "bad.csv"), "--out", str(t), "--no-traces"]),
    "faults-workers-0": ("faults", lambda fx, t: FAULTS + ["--workers", "0", "--out", str(t)]),
    "demo-without-a-build": ("demo", lambda fx, t: ["--out", str(t), "--sil-only", "--build", str(t / "no-build")]),
    "sim-ts-0": ("sim", lambda fx, t: ["run", "--model", "A", "--kp", "200", "--ts", "0", "--trace", str(t / "e.csv"),
                                       "--plot", str(t / "e.png"), "--animate", str(t / "e.gif")]),
    "hil-settle-1e9": ("hil", lambda fx, t: HIL + ["--settle", "1e9", "--trace", str(t / "e.csv"),
                                                   "--plot", str(t / "e.png")]),
    "hil-trace-garbage": ("hil-trace", lambda fx, t: [str(t / "bad.lcmlog"), "--lcm-types", str(fx["TYPES"]),
                                                      "--ts", "0.15", "--csv", str(t / "e.csv")]),
    "export-bad-trace": ("export", lambda fx, t: ["--trace", str(t / "bad.csv"), "--mcap", str(t / "e.mcap")]),
    "can-log-bad-log": ("can-log", lambda fx, t: ["convert", str(t / "bad.log"), str(t / "e.asc")]),
    "keygen-onto-an-existing-file": ("keygen", lambda fx, t: ["--out", str(t / "e.csv")]),  # no --force
    "identify-workers-0": ("identify", lambda fx, t: [*argv_of(IDENTIFY, "", fx), "--workers", "0",
                                                      "--out", str(t / "e.json"), "--report", str(t)]),
    "tune-robots-0": ("tune", lambda fx, t: TUNE + ["--robots", "0", "--study", str(copy(fx["DB"], t / "e.sqlite")),
                                                    "--report", str(t)]),
}


def test_every_command_is_walked_through_a_refused_run():
    assert set(OUTPUTS) <= {command for command, _ in REFUSED_RUNS.values()}


@pytest.mark.parametrize("case", sorted(REFUSED_RUNS))
def test_a_refused_run_leaves_existing_files_as_they_were(case, tmp_path, fx, build_dir):
    for name in ("e.csv", "e.png", "e.gif", "e.mcap", "e.asc", "e.json", "index.html", "sil_plot.png", "fault_matrix.png"):
        (tmp_path / name).write_bytes(b"an earlier recording " + name.encode())
    (tmp_path / "bad.lcmlog").write_bytes(os.urandom(3000))
    (tmp_path / "bad.csv").write_text("not,a\ntrace\n")
    (tmp_path / "bad.log").write_text("(1.000000) vcan0 123#0102\nthis is cut")
    command, argv = REFUSED_RUNS[case]
    argv = argv(fx, tmp_path)
    before = state_of(tmp_path)
    r = cli_walk.run(cli_walk.commands()[command], argv, build_dir)
    refused(r)
    assert state_of(tmp_path) == before


# Modes: what the umask gives a new file, the replaced file's own mode otherwise. Two runs a command: under
# umask 022 every file is new (0644: not the temporary file's 0600); then, under 077, the first file is new
# again (0600: not a fixed 0644) and the others, set to 0640, are replaced and keep it.
MODE_RUNS = {
    "sim": lambda fx, t: (SIM + ["--trace", str(t / "o.csv"), "--plot", str(t / "o.png")], ["o.csv", "o.png"]),
    "hil-trace": lambda fx, t: ([str(fx["LCMLOG"]), "--lcm-types", str(fx["TYPES"]), "--ts", "0.15", "--csv",
                                 str(t / "o.csv"), "--plot", str(t / "o.png")], ["o.csv", "o.png"]),
    "export": lambda fx, t: (["--trace", str(fx["CSV"]), "--mcap", str(t / "o.mcap")], ["o.mcap"]),
    "can-log": lambda fx, t: (["convert", str(fx["CANLOG"]), str(t / "o.log.gz")], ["o.log.gz"]),
    "demo": lambda fx, t: (["--out", str(t), "--sil-only"], ["sil_plot.png", "sil_result.json", "sil_trace.csv",
                                                             "sil_animation.gif"]),
    "report": lambda fx, t: (["--db", str(fx["DB"]), "--out", str(t), "--no-traces"], ["index.html", "map_A_kd10.png"]),
    "sweep": lambda fx, t: (SWEEP + ["--db", str(t / "o.sqlite"), "--no-progress"], ["o.sqlite"]),  # SQLite's own
    "faults": lambda fx, t: (FAULTS + ["--out", str(t)], ["fault_matrix.png", "fault_matrix.json"]),
    "tune": lambda fx, t: (TUNE + ["--study", str(t / "o.db"), "--report", str(t)],
                           ["tune.json", "index.html", "tune_map.png", "tune_history.png"]),
    "identify": lambda fx, t: ([*argv_of(IDENTIFY, "", fx), "--out", str(t / "o.json"), "--report", str(t)],
                               ["o.json", "o.fit.json", "index.html", "overlay_1.png"]),
}
# Commands whose files are another walked command's, or cost a micro-VM boot a run: not run here.
MODES_ELSEWHERE = {
    "hil": "its --plot/--animate/--trace are written by hil-trace's code, its --record folder's files by the session "
           "through outputs.writing; a run boots the micro-VM",
    "paper": "its database is sweep's, its report report's (it runs them)",
    "keygen": "a key file is 0600 whatever the umask, new or replaced (test_keys.py)",
}


def test_every_command_is_walked_through_the_modes():
    assert set(OUTPUTS) == set(MODE_RUNS) | set(MODES_ELSEWHERE)


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.parametrize("command", sorted(MODE_RUNS))
def test_outputs_have_the_mode_a_user_expects_under_umask_022_and_077(command, tmp_path, fx, build_dir):
    argv, names = MODE_RUNS[command](fx, tmp_path)
    r = cli_walk.run(cli_walk.commands()[command], argv, build_dir, umask=0o022)
    assert r.returncode == 0, r.stderr
    assert {n: oct(mode(tmp_path / n)) for n in names} == {n: "0o644" for n in names}, "new files under umask 022"
    (tmp_path / names[0]).unlink()
    for n in names[1:]:
        (tmp_path / n).chmod(0o640)
    r = cli_walk.run(cli_walk.commands()[command], argv, build_dir, umask=0o077)
    assert r.returncode == 0, r.stderr
    assert oct(mode(tmp_path / names[0])) == "0o600", f"{names[0]}: new under umask 077"
    assert {n: oct(mode(tmp_path / n)) for n in names[1:]} == {n: "0o640" for n in names[1:]}, "replaced files"
    assert not [p.name for p in tmp_path.iterdir() if "~tmp-" in p.name]  # no temporary file left


def test_can_log_writes_gzip_as_python_can_offers(tmp_path, fx, build_dir):
    import gzip
    r = cli_walk.run(cli_walk.commands()["can-log"], ["convert", str(fx["CANLOG"]), str(tmp_path / "c.asc.gz")], build_dir)
    assert r.returncode == 0, r.stderr
    assert "Begin Triggerblock" in gzip.decompress((tmp_path / "c.asc.gz").read_bytes()).decode()
    r = cli_walk.run(cli_walk.commands()["can-monitor"], ["--log", str(tmp_path / "c.asc.gz"), "--json"], build_dir)
    assert r.returncode == 0, r.stderr
    assert [f["name"] for f in json.loads(r.stdout)["frames"]] == ["SYNC", "FW_STATUS"]


def test_the_writer_removes_its_temporary_file_and_keeps_the_old_one_on_failure(tmp_path):
    dst = tmp_path / "x.csv"
    dst.write_text("old")
    with pytest.raises(RuntimeError):
        with outputs.open_writing(dst) as f:
            f.write("half")
            raise RuntimeError("the run failed")
    assert dst.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["x.csv"]
