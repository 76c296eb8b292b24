"""The sweep database (SQLite, WAL): one row per SIL run, keyed by every parameter.

Table `runs`: the key parameters (grid.KEY_COLUMNS, UNIQUE together, so a point can never be
stored twice), the outcome and every metric of `trunk-sim run --json` under the same names (the trunk
joints' peak torques as a JSON list), an `error` text for a run that could not complete, and the code
version (git describe, commit, SHA-256 of the binary, whether it started from a settled snapshot).
Table `sweeps`: one row per sweep invocation (its grid, mode and counts), for the report and for
resuming adaptive refinement. Table `meta`: schema version.

Only one process writes (the sweep's main process); each batch of results is one transaction, so a
sweep killed at any moment leaves only whole rows. Rows go in with INSERT OR IGNORE and a generous
busy_timeout, so two sweeps into the same database neither corrupt it nor duplicate a point.
"""
from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from pathlib import Path

from .grid import KEY_COLUMNS, KEY_NAMES

SCHEMA_VERSION = 2  # 2: the key column decide_success
BUSY_TIMEOUT_MS = 60_000

# Result fields of `trunk-sim run --json` (besides `params`), with their SQL types.
RESULT_COLUMNS = (
    ("outcome", "TEXT NOT NULL"), ("success", "INTEGER NOT NULL"), ("failure_detail", "TEXT"),
    ("t_failure_s", "REAL"), ("peak_hip_torque_Nm", "REAL"), ("peak_hip_torque_t_s", "REAL"),
    ("peak_trunk_torque_Nm", "TEXT"), ("static", "INTEGER"), ("t_upright_s", "REAL"), ("t_end_s", "REAL"),
    ("steps", "INTEGER"), ("cycles", "INTEGER"), ("wall_s", "REAL"), ("total_mass_kg", "REAL"),
    ("settled_vertical_force_N", "REAL"), ("trajectory_sha256", "TEXT"), ("firmware_state", "TEXT"),
    ("firmware_faults", "INTEGER"), ("firmware_rx_rejected", "INTEGER"),
)
RESULT_NAMES = tuple(n for n, _ in RESULT_COLUMNS)
BOOL_RESULTS = ("success", "static")
META_COLUMNS = (
    ("error", "TEXT"), ("code_version", "TEXT NOT NULL"), ("git_commit", "TEXT"), ("binary_sha256", "TEXT"),
    ("settle_snapshot", "INTEGER"), ("sweep_id", "INTEGER"), ("worker", "TEXT"), ("created_at", "REAL"),
)
ROW_NAMES = KEY_NAMES + RESULT_NAMES + tuple(n for n, _ in META_COLUMNS)


def _q(name: str) -> str:
    return f'"{name}"'


class SweepDbError(RuntimeError):
    """A --db that is not a usable sweep database (directory, not SQLite, corrupt, another program's):
    one line for the user; the file is left untouched."""


SQLITE_MAGIC = b"SQLite format 3\x00"
SWEEP_TABLES = {"runs", "sweeps", "meta"}


def check_sweep_db(path: Path | str, must_exist: bool) -> bool:
    """Looks at `path` without writing to it. True: a sweep database (schema checked); False: no file
    yet, or an empty one (a new database may be made there). SweepDbError for anything else."""
    path = Path(path)
    if path.is_dir():
        raise SweepDbError(f"{path}: is a directory, not a sweep database")
    if not path.exists():
        if must_exist:
            raise SweepDbError(f"no sweep database at {path}")
        return False
    if not path.is_file():
        raise SweepDbError(f"{path}: not a regular file")
    try:
        with path.open("rb") as f:
            head = f.read(len(SQLITE_MAGIC))
    except OSError as e:
        raise SweepDbError(f"{path}: cannot be read ({e.strerror})") from None
    if not head:
        if must_exist:
            raise SweepDbError(f"{path}: empty file, not a sweep database")
        return False
    if head != SQLITE_MAGIC:
        raise SweepDbError(f"{path}: not an SQLite database")
    # Without a -wal file beside it the main file is the whole database: read it as immutable, which
    # makes no -shm/-wal files (a foreign or broken file stays exactly as it was).
    wal = path.with_name(path.name + "-wal")
    mode = "mode=ro" if wal.exists() else "mode=ro&immutable=1"
    try:
        con = sqlite3.connect(f"file:{path}?{mode}", uri=True, timeout=BUSY_TIMEOUT_MS / 1000)
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not tables and not must_exist:
                return False
            if not SWEEP_TABLES <= tables:
                raise SweepDbError(f"{path}: not a sweep database (its tables: {', '.join(sorted(tables)) or 'none'});"
                                   " it is left untouched, give another --db")
            check = con.execute("PRAGMA quick_check").fetchone()[0]
            if check != "ok":
                raise SweepDbError(f"{path}: corrupt sweep database ({check})")
            v = con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if v is None or v[0] != str(SCHEMA_VERSION):
                raise SweepDbError(f"{path}: sweep database schema version {v[0] if v else 'missing'}, this tool "
                                   f"reads and writes {SCHEMA_VERSION}")
            for table in ("runs", "sweeps"):
                _check_types(con, path, table)
        finally:
            con.close()
    except sqlite3.DatabaseError as e:
        raise SweepDbError(f"{path}: corrupt or truncated database ({e})") from None
    return True


# Each declared column type: the SQLite storage classes and the Python types that are of it (SQLite keeps
# any value in any column; an INTEGER in a REAL column is a number all the same).
_COLUMN_TYPES = {"REAL": ("'real', 'integer'", (float, int)), "INTEGER": ("'integer'", (int,)),
                 "TEXT": ("'text'", (str,))}


def _check_types(con: sqlite3.Connection, path: Path, table: str) -> None:
    """SweepDbError naming the first row and column of `table` whose value is not of its column's type."""
    info = con.execute(f"PRAGMA table_info({table})").fetchall()
    cols = [(name, decl.upper(), bool(notnull)) for _, name, decl, notnull, _, _ in info if decl.upper() in _COLUMN_TYPES]
    wrong = " OR ".join(f"typeof({_q(n)}) NOT IN ({_COLUMN_TYPES[d][0]}{'' if nn else ', ' + repr('null')})"
                        for n, d, nn in cols)
    names = ", ".join(_q(n) for n, _, _ in cols)
    row = con.execute(f"SELECT rowid, {names} FROM {table} WHERE {wrong} LIMIT 1").fetchone()
    if row is None:
        return
    for (name, decl, _), v in zip(cols, row[1:]):
        if not (v is None or isinstance(v, _COLUMN_TYPES[decl][1])):
            shown = f"{v[:40]!r}" if isinstance(v, (str, bytes)) else repr(v)
            raise SweepDbError(f"{path}: table {table}, row {row[0]}: column {name} holds {type(v).__name__} {shown}, "
                               f"not {decl}; it is left untouched")
    raise SweepDbError(f"{path}: table {table}, row {row[0]}: a value of another type than its column's")


def connect(path: Path | str, readonly: bool = False) -> sqlite3.Connection:
    """Opens a sweep database (readonly: an existing one), after check_sweep_db(): a file that is not
    one is refused with SweepDbError and never written to."""
    path = Path(path)
    check_sweep_db(path, must_exist=readonly)
    if readonly:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=BUSY_TIMEOUT_MS / 1000)
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        con = sqlite3.connect(path, timeout=BUSY_TIMEOUT_MS / 1000, isolation_level=None)
        con.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
        # Two sweeps opening a new database at once: SQLite does not call the busy handler for the
        # switch to WAL (it would risk a deadlock), so the loser gets "database is locked" at once.
        mode = _retry_locked(lambda: con.execute("PRAGMA journal_mode = WAL").fetchone()[0])
        if mode.lower() != "wal":
            raise RuntimeError(f"{path}: cannot switch to WAL mode (got {mode})")
        con.execute("PRAGMA synchronous = FULL")
        _retry_locked(lambda: _create(con))
    con.row_factory = sqlite3.Row
    return con


def _retry_locked(op, seconds: float = BUSY_TIMEOUT_MS / 1000):
    """Runs op(), again while SQLite answers 'database is locked', for up to `seconds`."""
    deadline = time.monotonic() + seconds
    delay = 0.01
    while True:
        try:
            return op()
        except sqlite3.OperationalError as e:
            if "locked" not in str(e) or time.monotonic() > deadline:
                raise
            time.sleep(delay)
            delay = min(delay * 2, 0.5)


def _create(con: sqlite3.Connection) -> None:
    cols = [f"{_q(n)} {t} NOT NULL" for n, t in KEY_COLUMNS]
    cols += [f"{_q(n)} {t}" for n, t in RESULT_COLUMNS]
    cols += [f"{_q(n)} {t}" for n, t in META_COLUMNS]
    con.execute("BEGIN IMMEDIATE")
    try:
        con.execute(f"CREATE TABLE IF NOT EXISTS runs (id INTEGER PRIMARY KEY, {', '.join(cols)}, "
                    f"UNIQUE ({', '.join(_q(n) for n in KEY_NAMES)}))")
        con.execute("CREATE TABLE IF NOT EXISTS sweeps (id INTEGER PRIMARY KEY, started_at REAL, finished_at REAL, "
                    "command TEXT, spec TEXT, adaptive INTEGER, options TEXT, code_version TEXT, "
                    "grid_points INTEGER, ran INTEGER, status TEXT)")
        con.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        con.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise
    v = con.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0]
    if int(v) != SCHEMA_VERSION:
        raise RuntimeError(f"the sweep database has schema version {v}, this tool writes {SCHEMA_VERSION}")


def check_robot(con: sqlite3.Connection, robot: str, path: Path | str) -> None:
    """One robot per database: its rows are keyed without the robot file's parameters, so runs of another
    robot must not mix in. `robot` is the points' robot text ("" = the model's robot), recorded (meta key
    'robot') while the database has no runs; SweepDbError for another robot's runs."""
    row = con.execute("SELECT value FROM meta WHERE key = 'robot'").fetchone()
    held = row[0] if row else ""
    if held == robot:
        return
    if con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 0:
        try:
            with con:
                con.execute("DELETE FROM meta WHERE key = 'robot'")
                if robot:
                    con.execute("INSERT INTO meta VALUES ('robot', ?)", (robot,))
        except sqlite3.OperationalError:  # a dry run's read-only database: nothing is written
            pass
        return
    what = f"the robot {held}" if held else "the model's robot"
    raise SweepDbError(f"{path}: holds runs of {what}, not this one; give another --db for this robot")


def result_row(point: dict, result: dict, version, sweep_id: int | None, worker: str) -> tuple:
    """One `runs` row from a point and the binding's result for it (trunk-sim's JSON fields)."""
    row = [point[n] for n in KEY_NAMES]
    if "error" in result:
        row += ["error", 0] + [None] * (len(RESULT_NAMES) - 2)
        err = result["error"]
    else:
        for n in RESULT_NAMES:
            v = result[n]
            if n == "peak_trunk_torque_Nm":
                v = json.dumps(v)
            elif n in BOOL_RESULTS:
                v = int(bool(v))
            row.append(v)
        err = None
    row += [err, version.label, version.commit, version.binary_sha256, int(version.settle_snapshot),
            sweep_id, worker, time.time()]
    return tuple(row)


def insert_rows(con: sqlite3.Connection, rows: list[tuple], replace: bool = False, sweep_id: int | None = None) -> int:
    """One transaction (with the sweep's run count); returns how many rows were stored. Existing
    points are kept (or replaced)."""
    if not rows:
        return 0
    verb = "INSERT OR REPLACE" if replace else "INSERT OR IGNORE"
    sql = f"{verb} INTO runs ({', '.join(_q(n) for n in ROW_NAMES)}) VALUES ({', '.join('?' * len(ROW_NAMES))})"
    con.execute("BEGIN IMMEDIATE")
    try:
        before = con.total_changes
        con.executemany(sql, rows)
        n = con.total_changes - before
        if sweep_id is not None:
            con.execute("UPDATE sweeps SET ran = ran + ? WHERE id = ?", (len(rows), sweep_id))
        con.execute("COMMIT")
    except BaseException:
        con.execute("ROLLBACK")
        raise
    return n


def existing(con: sqlite3.Connection, groups: list[dict] | None = None) -> dict[tuple, sqlite3.Row]:
    """Rows by point key (all, or those of the given settling groups' fixed values)."""
    cols = ", ".join(_q(n) for n in ROW_NAMES)
    out: dict[tuple, sqlite3.Row] = {}
    if groups is None:
        for r in con.execute(f"SELECT {cols} FROM runs"):
            out[tuple(r[n] for n in KEY_NAMES)] = r
        return out
    for g in groups:
        names = [n for n in KEY_NAMES if n not in ("k_low", "ts")]
        where = " AND ".join(f"{_q(n)} = ?" for n in names)
        for r in con.execute(f"SELECT {cols} FROM runs WHERE {where}", [g[n] for n in names]):
            out[tuple(r[n] for n in KEY_NAMES)] = r
    return out


def row_result(row) -> dict:
    """A stored row back as `trunk-sim run --json`'s object (params included)."""
    d = {}
    for n in RESULT_NAMES:
        v = row[n]
        if n == "peak_trunk_torque_Nm":
            v = json.loads(v) if v is not None else None
        elif n in BOOL_RESULTS:
            v = bool(v) if v is not None else None
        d[n] = v
    d["params"] = {"model": row["model"], "k_low": row["k_low"], "ts": row["ts"], "k_high": row["k_high"],
                   "kd": row["kd"], "tension_tau": row["tension_tau"], "support": row["support"], "dt": row["dt"],
                   "dt_support": row["dt_support"], "control_period_us": row["control_period_us"]}
    return d



def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def mark_dead_sweeps(con) -> int:
    """Sweeps still `running` whose process (pid and host in their options) is gone were killed (SIGKILL,
    power loss): they are marked `killed`. Returns how many."""
    host = socket.gethostname()
    dead = []
    for r in con.execute("SELECT id, options FROM sweeps WHERE status = 'running'"):
        try:
            o = json.loads(r["options"] or "{}")
        except ValueError:
            continue
        if o.get("host") == host and isinstance(o.get("pid"), int) and not _process_alive(o["pid"]):
            dead.append(r["id"])
    if dead:
        con.execute("BEGIN IMMEDIATE")
        con.executemany("UPDATE sweeps SET status = 'killed' WHERE id = ? AND status = 'running'", [(i,) for i in dead])
        con.execute("COMMIT")
    return len(dead)


def start_sweep(con, command: str, spec: dict, adaptive: bool, options: dict, version_label: str,
                grid_points: int) -> int:
    """A `running` row for this sweep; its options carry this process's pid and host, so that a later sweep
    can tell a killed one (mark_dead_sweeps)."""
    mark_dead_sweeps(con)
    options = dict(options, pid=os.getpid(), host=socket.gethostname())
    con.execute("BEGIN IMMEDIATE")
    cur = con.execute("INSERT INTO sweeps (started_at, command, spec, adaptive, options, code_version, grid_points, "
                      "ran, status) VALUES (?, ?, ?, ?, ?, ?, ?, 0, 'running')",
                      (time.time(), command, json.dumps(spec), int(adaptive), json.dumps(options), version_label,
                       grid_points))
    con.execute("COMMIT")
    return int(cur.lastrowid)


def finish_sweep(con, sweep_id: int, ran: int, status: str) -> None:
    con.execute("BEGIN IMMEDIATE")
    con.execute("UPDATE sweeps SET finished_at = ?, ran = ?, status = ? WHERE id = ?", (time.time(), ran, status, sweep_id))
    con.execute("COMMIT")


def sweeps(con) -> list[dict]:
    out = []
    for r in con.execute("SELECT * FROM sweeps ORDER BY id"):
        d = dict(r)
        d["spec"] = json.loads(d["spec"]) if d["spec"] else None
        d["options"] = json.loads(d["options"]) if d["options"] else {}
        out.append(d)
    return out
