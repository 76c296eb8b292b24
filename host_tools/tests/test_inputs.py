"""Issue 21, class 2: inputs parsed as strictly as their reference tool, values checked by one validator.

candump lines: hypothesis-generated lines against can-utils' own reading of the same file, log2asc (file
based: CI's kernel has no CAN for canplayer, which reads a line with the same sscanf and parse_canframe):
whatever log2asc refuses (exit 1: Debian's can-utils 2020.11 stops at a frame parse_canframe refuses) we
refuse, and what both read is the same frame (kind, id, extended, bytes or length, FD flags, direction).
Beyond can-utils we refuse ids over 11 bits in 3 digits, more than 8 bytes on classical CAN (can-utils
drops the rest), lines over MAX_LINE_CHARS, timestamps of other than 6 or 9 decimal places (as can-utils
since 2025). With --strict a bad line is an error, without it it is skipped and counted. Hypothesis runs a
fixed number of examples, derandomized: the same lines every run."""
from __future__ import annotations

import json
import re
import shutil
import sqlite3
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cli_walk
from trunk_tools.faults import spec as fault_spec
from trunk_tools.protocol.candump_log import MAX_LINE_CHARS, CandumpError, LoggedFrame, parse_line

LOG2ASC = shutil.which("log2asc")
HEX = "0123456789abcdefABCDEF"
IFACES = ["vcan0", "can1", "x"]
BOUNDED = settings(max_examples=400, derandomize=True, database=None, deadline=None,
                   suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

hexs = st.text(alphabet=HEX, max_size=20)
pairs = st.lists(st.text(alphabet=HEX, min_size=2, max_size=2), max_size=10)
ids = st.one_of(st.text(alphabet=HEX, min_size=3, max_size=3), st.text(alphabet=HEX, min_size=8, max_size=8),
                st.text(alphabet=HEX, min_size=1, max_size=9),
                st.sampled_from(["7FF", "800", "FFF", "1FFFFFFF", "20000000", "3FFFFFFF", "40000000", "A0000123"]))
bodies = st.one_of(pairs.map("".join), pairs.map(".".join), hexs, st.builds(lambda a, b: f"{a}.{b}", hexs, hexs),
                   st.sampled_from(["R", "r", ""]), st.builds(lambda d: f"R{d}", st.integers(0, 12)),
                   st.builds(lambda f, d: f"#{f}{''.join(d)}", st.sampled_from(HEX + "x"), pairs),
                   st.builds(lambda f, d: f"#{f}{d}", st.sampled_from(HEX + "x"), hexs),
                   st.text(alphabet=HEX + "#.Rxg -", max_size=12))
fractions = st.one_of(st.integers(0, 999999).map(lambda n: f"{n:06d}"), st.integers(0, 10 ** 9 - 1).map(lambda n: f"{n:09d}"),
                      st.text(alphabet="0123456789", min_size=1, max_size=10))
lines = st.builds(lambda sec, frac, sp, iface, i, body, tail: f"({sec}.{frac}){sp}{iface} {i}#{body}{tail}",
                  st.integers(0, 2 ** 33).map(str), fractions, st.sampled_from([" ", "  ", "\t"]),
                  st.sampled_from(IFACES), ids, bodies, st.sampled_from(["", " R", " T", " X", " T x", "  "]))
# Lines of candump's own shapes (each kind of frame), for a good share of lines both sides read.
sff = st.integers(0, 0x7FF).map(lambda i: f"{i:03X}")
eff = st.integers(0, 0x1FFFFFFF).map(lambda i: f"{i:08x}")
err = st.integers(0, 0x1FFFFFFF).map(lambda i: f"{i | 0x20000000:08X}")
data = st.binary(max_size=8).map(bytes.hex)
fd_data = st.sampled_from([0, 1, 8, 12, 16, 20, 24, 32, 48, 64]).flatmap(lambda n: st.binary(min_size=n, max_size=n))
well_formed = st.builds(
    lambda sec, frac, iface, frame, tail: f"({sec}.{frac}) {iface} {frame}{tail}",
    st.integers(0, 2 ** 33), st.sampled_from(["000000", "123456", "999999", "000000001"]), st.sampled_from(IFACES),
    st.one_of(st.builds("{}#{}".format, st.one_of(sff, eff), data),
              st.builds("{}#{}".format, st.one_of(sff, eff), data.map(lambda h: ".".join(h[i:i + 2] for i in range(0, len(h), 2)))),
              st.builds("{}#R{}".format, st.one_of(sff, eff), st.sampled_from(["", "0", "5", "8"])),
              st.builds("{}#{}".format, err, data),
              st.builds("{}##{}{}".format, st.one_of(sff, eff), st.sampled_from("0123"), fd_data.map(bytes.hex))),
    st.sampled_from(["", " R", " T"]))
junk = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=40)

# log2asc's lines (can_asc, canfd_asc of can-utils 2020.11) after the banner: a time, then a frame.
_TIME = r"^\s*\d+\.\d+ "
_CC = re.compile(_TIME + r"(\d+)\s+(?:(ErrorFrame)|([0-9A-F]+)(x?)\s+([RT]x)\s+"
                         r"(?:d ([0-9A-F]+)((?: [0-9A-F]{2})*)|r ([0-9A-F]+)))\s*$")
_FD = re.compile(_TIME + r"CANFD\s+(\d+)\s+([RT]x)\s+([0-9A-F]+)(x?)\s+([01]) ([01]) [0-9a-f]+\s+(\d+)((?: [0-9A-F]{2})*)"
                         r"\s+130000\s+130\s+[0-9A-F]+ 0 0 0 0 0\s*$")


def can_utils_reads(line: str, tmp) -> tuple | None | str:
    """log2asc's reading of a file of this one line (its interface selected): None when it
    refuses the line (exit status 1), "nothing" when it reads no frame in it (a comment; an error frame on
    CAN FD, which it skips and we refuse), else the frame as frame_of() gives ours."""
    f = tmp / "one.log"
    f.write_text(line + "\n")
    devs = list(IFACES)
    if (m := re.match(r"\([^)]*\)\s*(\S+)", line)) and m.group(1) not in devs:
        devs.append(m.group(1))  # a junk line's own interface
    r = subprocess.run([LOG2ASC, "-I", str(f), "--", *devs], capture_output=True, text=True, timeout=10)
    if r.returncode != 0:
        return None
    body = [x for x in r.stdout.splitlines() if re.match(_TIME, x)]
    if not body:
        return "nothing"
    assert len(body) == 1, r.stdout
    if m := _CC.match(body[0]):
        dev, err, cid, x, d, dlc, data, rdlc = m.groups()
        direction = "T" if d == "Tx" else None
        if err:
            return ("error", devs[int(dev) - 1])
        if rdlc is not None:
            return ("remote", devs[int(dev) - 1], int(cid, 16), x == "x", int(rdlc, 16), direction)
        data = bytes.fromhex("".join(data.split()))
        assert int(dlc, 16) == len(data)
        return ("data", devs[int(dev) - 1], int(cid, 16), x == "x", data, direction)
    m = _FD.match(body[0])
    assert m, f"log2asc wrote a line this oracle does not know: {body[0]!r}"
    dev, d, cid, x, brs, esi, n, data = m.groups()
    data = bytes.fromhex("".join(data.split()))
    assert int(n) == len(data)
    return ("fd", devs[int(dev) - 1], int(cid, 16), x == "x", data, int(brs) | int(esi) << 1,
            "T" if d == "Tx" else None)


def frame_of(f: LoggedFrame) -> tuple:
    """Ours, in can_utils_reads()' terms (log2asc writes Rx for anything but T)."""
    direction = "T" if f.direction == "T" else None
    if f.error:
        return ("error", f.channel)
    if f.remote:
        return ("remote", f.channel, f.can_id, f.extended, f.dlc, direction)
    if f.fd:
        return ("fd", f.channel, f.can_id, f.extended, f.data, f.fd_flags & 0b11, direction)
    return ("data", f.channel, f.can_id, f.extended, f.data, direction)


@pytest.fixture(scope="module")
def log2asc():
    if LOG2ASC is None:
        pytest.fail("can-utils' log2asc is missing: ./trunk setup installs can-utils")


def test_the_oracle_refuses_and_reads_as_can_utils_does(log2asc, tmp_path):
    """The oracle itself: log2asc refuses a frame parse_canframe refuses (not so in can-utils after 2023: the
    oracle must then change), and reads each kind of frame."""
    assert can_utils_reads("(1.000000) vcan0 123#0", tmp_path) is None
    assert can_utils_reads("(1.000000) vcan0 12#00", tmp_path) is None
    assert can_utils_reads("# a comment", tmp_path) == "nothing"
    assert can_utils_reads("(1.000000) vcan0 20000004##0", tmp_path) == "nothing"
    good = {"(1.000000) vcan0 123#0102": ("data", "vcan0", 0x123, False, b"\x01\x02", None),
            "(1.000000) can1 1abcdef0#01.02 T": ("data", "can1", 0x1ABCDEF0, True, b"\x01\x02", "T"),
            "(1.000000123) x 7FF#R3": ("remote", "x", 0x7FF, False, 3, None),
            "(1.000000) vcan0 20000004#0000000000000000": ("error", "vcan0"),
            "(1.000000) vcan0 123##3" + "ab" * 12: ("fd", "vcan0", 0x123, False, b"\xab" * 12, 3, None)}
    for line, frame in good.items():
        assert can_utils_reads(line, tmp_path) == frame == frame_of(parse_line(line)), line


@BOUNDED
@given(line=st.one_of(well_formed, lines, lines, junk))
def test_a_candump_line_is_read_as_can_utils_reads_it(log2asc, line, tmp_path):
    theirs = can_utils_reads(line, tmp_path)
    try:
        ours = parse_line(line)
    except CandumpError:
        return  # refusing more than can-utils is allowed (bounded ids, lengths, timestamps); never the reverse
    assert theirs is not None, f"can-utils refuses {line!r}, we read {ours}"
    assert frame_of(ours) == theirs, f"{line!r}: not the frame can-utils reads"


@pytest.mark.parametrize("line, why", [
    ("(1.000000) vcan0 123#010", "odd number"),
    ("(1.000000) vcan0 800#01", "11 bits"),
    ("(1.000000) vcan0 123#010203040506070809", "at most 8"),
    ("(1.000000) vcan0 1234#01", "hex digits"),
    ("(1.000000) vcan0 123#R9", "remote"),
    ("(1.000000) vcan0 20000004##000", "error frame on CAN FD"),
    ("(1.5) vcan0 123#01", "decimal places"),
    ("(1.000000) vcan0 123#01" + " " * MAX_LINE_CHARS, "characters"),
])
def test_bounds_beyond_can_utils(line, why):
    with pytest.raises(CandumpError, match=why):
        parse_line(line)


def test_strict_refuses_a_bad_line_and_lenient_skips_and_counts_it(tmp_path, build_dir):
    log = tmp_path / "mixed.log"
    log.write_text("(1.000000) vcan0 080#01\n(1.000500) vcan0 181#000\n(1.001000) vcan0 181#0000000000000000\n")
    mon = cli_walk.commands()["can-monitor"]
    r = cli_walk.run(mon, ["--log", str(log), "--json"], build_dir)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [f["name"] for f in doc["frames"]] == ["SYNC", "FW_STATUS"] and doc["skipped_lines"] == 1
    assert "1 bad lines skipped" in r.stderr and "line 2" in r.stderr
    r = cli_walk.run(mon, ["--log", str(log), "--strict"], build_dir)
    assert r.returncode == 2 and r.stdout == "" and "mixed.log:2" in r.stderr and "Traceback" not in r.stderr
    r = cli_walk.run(cli_walk.commands()["can-log"], ["convert", "--strict", str(log), str(tmp_path / "o.asc")], build_dir)
    assert r.returncode == 2 and not (tmp_path / "o.asc").exists()


def sweep_db_with(tmp, build_dir, column: str, value) -> str:
    """A sweep database of one run whose `column` holds `value` (SQLite stores any type in any column)."""
    db = tmp / "typed.sqlite"
    r = cli_walk.run(cli_walk.commands()["sweep"], ["--model", "A", "--kp", "200", "--ts", "0.15", "--settle", "0.2",
                                                     "--hold", "0.1", "--db", str(db), "--no-progress"], build_dir)
    assert r.returncode == 0, r.stderr
    with sqlite3.connect(db) as con:
        con.execute(f'UPDATE runs SET "{column}" = ?', (value,))
    con.close()
    return str(db)


# Files of the wrong shape or type, each given to the commands that read it: (command, argv, the file's
# name and the words the one error line says).
BAD_INPUTS = {
    "report-db-text-in-a-real-column": lambda t, b: (
        "report", ["--db", sweep_db_with(t, b, "k_low", "abc"), "--out", str(t / "rep"), "--no-traces"],
        "typed.sqlite", "k_low"),
    "sweep-db-text-in-a-real-column": lambda t, b: (
        "sweep", ["--model", "A", "--kp", "200,300", "--ts", "0.15", "--db", sweep_db_with(t, b, "wall_s", "slow"),
                  "--dry-run"],
        "typed.sqlite", "wall_s"),
    "report-db-blob-in-a-text-column": lambda t, b: (
        "report", ["--db", sweep_db_with(t, b, "outcome", b"\x00"), "--out", str(t / "rep")], "typed.sqlite", "outcome"),
    "mutate-list-not-an-object": lambda t, b: (
        "mutate", ["--list", "--mutants", write(t / "m.json", "[1]")], "m.json", "not a mutant list"),
    "mutate-field-of-another-type": lambda t, b: (
        "mutate", ["--list", "--mutants", write(t / "m.json", '{"mutants": [{"id": 3}]}')], "m.json",
        "id must be string"),
    "sim-fault-file-of-another-shape": lambda t, b: (
        "sim", ["run", "--model", "A", "--kp", "200", "--ts", "0.15", "--fault-file",
                write(t / "f.json", '{"faults": 3}')],
        "f.json", "faults"),
    "hil-fault-file-cut": lambda t, b: (
        "hil", ["--model", "A", "--kp", "200", "--ts", "0.15", "--fault-file",
                write(t / "f.json", '{"faults": ["drop:SYNC:burst=1@0.1"')],
        "f.json", "JSON"),
    "export-trace-without-its-header": lambda t, b: (
        "export", ["--trace", write(t / "t.csv", "a,b\n1,2\n"), "--mcap", str(t / "o.mcap")], "t.csv", "t_s"),
}


def write(path, text: str) -> str:
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_an_input_of_the_wrong_shape_is_one_line_naming_it(case, tmp_path, build_dir):
    command, argv, name, words = BAD_INPUTS[case](tmp_path, build_dir)
    r = cli_walk.run(cli_walk.commands()[command], argv, build_dir)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert "error" in last and name in last and words in last, r.stderr
    assert not (tmp_path / "rep").exists() and not (tmp_path / "o.mcap").exists()  # nothing written


def test_a_fault_spec_takes_each_parameter_once_and_a_run_a_bounded_number(tmp_path):
    with pytest.raises(fault_spec.FaultSpecError, match="given twice"):
        fault_spec.parse("drop:HIP_FB:burst=3,burst=4@0.1")
    f = tmp_path / "many.json"
    f.write_text(json.dumps({"faults": ["drop:SYNC:burst=1@0.1"] * (fault_spec.MAX_FAULTS_PER_RUN + 1)}))
    with pytest.raises(fault_spec.FaultSpecError, match="at most"):
        fault_spec.read_file(f)


@pytest.mark.parametrize("args, words", [
    (["--settle", "1e9"], "would simulate"),
    (["--ts", "0"], "Ts"),
    (["--fault", "drop:HIP_FB:burst=3,burst=4@0.1"], "twice"),
    (["--kd", "nan"], "kd"),
])
def test_hil_checks_exactly_what_sim_run_checks_before_it_boots(args, words, build_dir):
    base = ["--model", "A", "--kp", "200", "--ts", "0.15"]
    run_args = base + args if "--ts" not in args else ["--model", "A", "--kp", "200"] + args
    sim = cli_walk.run(cli_walk.commands()["sim"], ["run", *run_args], build_dir)
    hil = cli_walk.run(cli_walk.commands()["hil"], [*run_args, "--transport", "vm"], build_dir)
    assert sim.returncode == 2 and hil.returncode == 2, (sim.stderr, hil.stderr)
    assert not re.search(r"^trunk hil: \w+ on .* via ", hil.stderr, re.M), hil.stderr  # the session never began
    said = sim.stderr.strip().splitlines()[-1].split("error: ", 1)[1]
    assert said in hil.stderr and words.lower() in said.lower(), (sim.stderr, hil.stderr)


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.builds(lambda m, e: f"{m}e{e}", st.integers(-10**6, 10**6), st.integers(-10**15, 10**15)),
                    st.text(alphabet="0123456789.e-+naif", max_size=12))


@BOUNDED
@given(parts=st.lists(numbers, min_size=1, max_size=3), sep=st.sampled_from([":", ","]))
def test_grid_arithmetic_never_raises_but_refuses(parts, sep):
    from trunk_tools.sweep.grid import SweepError, parse_range
    try:
        values = parse_range("--kp", sep.join(parts), max_points=1000)
    except SweepError:
        return
    assert len(values) <= 1000 and all(abs(float(v)) < float("inf") for v in values)
