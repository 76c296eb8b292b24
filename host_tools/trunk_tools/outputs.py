"""The one writer of every file a command produces, and the one check of its path before any work.

check(outputs, inputs) is called by a command before it reads, boots or runs anything: each output path
(option, path, kind) must not be a folder or another non-regular file, its folder must exist and be
writable (an output folder's or a database's missing folders are made: the nearest existing one must be
writable), its suffix must be one its format has (KINDS), it must not be one of the command's inputs (the
same file by resolved path or by inode) nor the same file as another output of the command. A refusal is
an OutputError (a usage error: one line, exit 2).

writing(path) is the only way a file is written: into a temporary file beside the destination (same
folder, so the rename is atomic; same suffixes, so a library that picks the format by the suffix picks
the same one), flushed and fsynced, given the mode a user expects (the mode of the file it replaces, else
what the umask gives a new file: 0644 under 022; never mkstemp's 0600) and renamed over the destination
only when the block ends without an exception; on any exception (a refused or failed run, Ctrl-C, SIGTERM
turned into an exception) it is removed and the destination is left as it was.
"""
from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Callable

# The suffixes each kind of output may have (lower case; "" for any). can_log: python-can's writers, and
# their .gz compressed forms as python-can's own Logger offers them.
CAN_LOG_SUFFIXES = (".asc", ".blf", ".log", ".csv")
KINDS: dict[str, tuple[str, ...]] = {
    "plot": (".png", ".pdf", ".svg"),
    "animation": (".gif",),
    "csv": (".csv",),
    "json": (".json",),
    "html": (".html",),
    "mcap": (".mcap",),
    "markdown": (".md",),
    "lcm_log": ("",),
    "sqlite": ("",),
    "candump": (".log",),  # candump -L text, as trunk-sim run --can-log writes it
    "can_log": CAN_LOG_SUFFIXES + tuple(s + ".gz" for s in (".asc", ".log", ".csv")),
    "key": ("",),
}


class OutputError(ValueError):
    """An output path refused before any work: the message names the option, the path and why."""


def format_suffix(path: str | Path, kind: str) -> str:
    """The path's format suffix for `kind` (".log.gz" counts as one where the kind has it), or OutputError."""
    allowed = KINDS[kind]
    name = Path(path).name.lower()
    if "" in allowed:
        return Path(path).suffix.lower()
    for s in sorted(allowed, key=len, reverse=True):
        if name.endswith(s) and len(name) > len(s):
            return s
    got = "".join(Path(path).suffixes[-2:]) or "no suffix"
    raise OutputError(f"{path}: a {kind.replace('_', ' ')} is {', '.join(allowed)}, not {got!r}")


def same_file(a: str | Path, b: str | Path) -> bool:
    """The same file: by resolved path, or (both existing) by device and inode (hard links, bind mounts)."""
    try:
        if Path(a).resolve() == Path(b).resolve():
            return True
        return Path(a).exists() and Path(b).exists() and os.path.samefile(a, b)
    except (OSError, RuntimeError):
        return False


def _a_file(option: str, path: str | Path) -> tuple[Path, str]:
    """The path as a Path and how an error names it, refused if it is no file name, a folder or another
    non-regular file."""
    p = Path(path)
    where = f"{option} {p}" if option else str(p)
    if str(path) == "" or p.name in ("", ".", ".."):
        raise OutputError(f"{where}: not a file name")
    if p.is_dir():
        raise OutputError(f"{where}: is a folder")
    if p.exists() and not p.is_file():
        raise OutputError(f"{where}: exists and is not a regular file")
    return p, where


def check_file(option: str, path: str | Path, kind: str) -> Path:
    """One output file's path (see the module's docstring); returns it as a Path."""
    p, where = _a_file(option, path)
    try:
        format_suffix(p, kind)
    except OutputError as e:
        raise OutputError(f"{option} {e}" if option else str(e)) from None
    parent = p.parent
    if parent.exists() and not parent.is_dir():
        raise OutputError(f"{where}: {parent} is not a folder")
    if not parent.is_dir():
        raise OutputError(f"{where}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{where}: folder {parent} is not writable")
    return p


def _creatable(where: str, p: Path) -> None:
    """The folders of p that are missing can be made: its nearest existing ancestor a writable folder."""
    q = p
    while not q.exists() and q != q.parent:
        q = q.parent
    if not q.is_dir():
        raise OutputError(f"{where}: {q} is not a folder")
    if not os.access(q, os.W_OK | os.X_OK):
        raise OutputError(f"{where}: folder {q} is not writable")


def check_folder(option: str, path: str | Path) -> Path:
    """An output folder (created by the command): not a file, and its nearest existing folder writable."""
    p = Path(path)
    where = f"{option} {p}" if option else str(p)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{where}: exists and is not a folder")
    _creatable(where, p)
    return p


def check_database(option: str, path: str | Path) -> Path:
    """A database the command creates or resumes in place (SQLite: its transactions, not a rename, keep it
    whole): not a folder nor another non-regular file; its missing folders are created (out/), so the
    nearest existing one must be a writable folder. What is in an existing file is the database's own
    check (sweep.db.check_sweep_db)."""
    p, where = _a_file(option, path)
    _creatable(where, p.parent)
    return p


def check(outputs: Iterable[tuple[str, str | Path | None, str]], inputs: Iterable[str | Path | None] = ()) -> None:
    """Every output of a command, before any work: each (option, path, kind) as check_file (kind "folder":
    check_folder, "sqlite": check_database), none of them one of the inputs, no two the same file. None
    paths are left out."""
    outs = [(o, Path(p), k) for o, p, k in outputs if p is not None]
    ins = [Path(p) for p in inputs if p is not None]
    for option, p, kind in outs:
        if kind == "folder":
            check_folder(option, p)
        elif kind == "sqlite":
            check_database(option, p)
        else:
            check_file(option, p, kind)
        for i in ins:
            if same_file(p, i):
                raise OutputError(f"{option} {p}: is one of the command's inputs ({i}); write to another file")
    for n, (o1, p1, _) in enumerate(outs):
        for o2, p2, _ in outs[n + 1:]:
            if same_file(p1, p2):
                raise OutputError(f"{o1} and {o2} are the same file ({p1}); give each its own")


def umask() -> int:
    """The process's umask, read without changing it (Linux /proc), else by setting and restoring it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    m = os.umask(0o022)
    os.umask(m)
    return m


def mode_for(dst: Path) -> int:
    """The mode of the file `dst` replaces, else what the umask gives a new file."""
    try:
        st = dst.stat()
        if stat.S_ISREG(st.st_mode):
            return stat.S_IMODE(st.st_mode)
    except OSError:
        pass
    return 0o666 & ~umask()


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(d, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def writing(path: str | Path, mode: int | None = None, replace: bool = True) -> Iterator[Path]:
    """A temporary path beside `path` for the block to write (any way: a library given the path, an open);
    on success it is fsynced, given mode_for(path) (or `mode`: a key file's 0600, which the temporary file
    has from its creation on) and renamed over `path`; on any exception, removed. replace=False: the new
    file is linked in under its name only if there is none (OutputError if one appeared meanwhile)."""
    dst = Path(path)
    if dst.is_dir():
        raise OutputError(f"{dst}: is a folder")
    parent = dst.parent
    # Only the format's suffix (.png, .log.gz) ends the temporary name: python-can picks its writer from the
    # suffixes and wants exactly two for a compressed log.
    suffix = "".join(dst.suffixes[-2:]) if dst.suffix.lower() == ".gz" else dst.suffix
    fd, tmp_name = tempfile.mkstemp(dir=parent, prefix=f".{dst.name.replace('.', '_')}~tmp-", suffix=suffix)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, mode_for(dst) if mode is None else mode)
        if replace:
            os.replace(tmp, dst)
        else:
            try:
                os.link(tmp, dst)  # atomic, and never over an existing file
            except FileExistsError:
                raise OutputError(f"{dst}: exists (it appeared while the new file was written)") from None
            tmp.unlink()
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_dir(parent)


@contextlib.contextmanager
def open_writing(path: str | Path, mode: str = "w", **kw) -> Iterator[IO]:
    """writing(path) as an open file (mode "w" or "wb", open()'s keywords)."""
    with writing(path) as tmp, open(tmp, mode, **kw) as f:
        yield f


def write_with(path: str | Path, write: Callable[[Path], object]) -> Path:
    """write(tmp) inside writing(path); returns the path."""
    with writing(path) as tmp:
        write(tmp)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    with open_writing(path, "w", encoding="utf-8") as f:
        f.write(text)
    return Path(path)
