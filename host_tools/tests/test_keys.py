"""Issue 20's keys on the host (trunk_tools/keys.py): `./trunk keygen` (random, one line of 32 hex digits,
mode 0600 whatever the umask, never over an existing file without --force, complete before it appears)
and the loader every host command uses (a file others may read refused with the fix, malformed content
refused, the default location, the test key said on stderr, a key never printed)."""
from __future__ import annotations

import argparse
import os
import stat
from pathlib import Path

import pytest

import cli_walk
from trunk_can_protocol import secoc
from trunk_tools import keys, outputs


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def keygen(build_dir, *args: str, umask: int = 0o022, env: dict | None = None):
    return cli_walk.run(cli_walk.commands()["keygen"], list(args), build_dir, umask=umask, env_extra=env)


@pytest.mark.parametrize("umask", [0o022, 0o000, 0o077])
def test_keygen_writes_one_line_of_32_hex_digits_mode_0600_and_never_prints_it(build_dir, tmp_path, umask):
    out = tmp_path / "robot.key"
    r = keygen(build_dir, "--out", str(out), umask=umask)
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert len(text) == 33 and text.endswith("\n") and int(text, 16) >= 0
    assert mode(out) == 0o600
    assert text.strip() not in r.stdout + r.stderr and text.strip().upper() not in r.stdout + r.stderr
    assert keys.load_key_file(out).key == bytes.fromhex(text.strip())
    assert [p.name for p in tmp_path.iterdir()] == ["robot.key"]  # no temporary file left


def test_keygen_never_replaces_a_key_without_force_and_each_key_is_new(build_dir, tmp_path):
    out = tmp_path / "robot.key"
    assert keygen(build_dir, "--out", str(out)).returncode == 0
    first = out.read_bytes()
    r = keygen(build_dir, "--out", str(out))
    assert r.returncode == 2 and out.read_bytes() == first
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "exists" in lines[0] and "--force" in lines[0], r.stderr
    out.chmod(0o640)  # a replaced key is 0600 too, not the mode of the file it replaces
    r = keygen(build_dir, "--out", str(out), "--force")
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() != first and mode(out) == 0o600


def test_keygen_default_location_is_trunk_key_file_else_the_config_folder_made_0700(build_dir, tmp_path):
    env = {"HOME": str(tmp_path / "home"), "XDG_CONFIG_HOME": "", keys.KEY_ENV: ""}
    (tmp_path / "home").mkdir()
    r = keygen(build_dir, env=env)
    assert r.returncode == 0, r.stderr
    made = tmp_path / "home" / ".config" / "trunk" / "robot.key"
    assert mode(made) == 0o600 and mode(made.parent) == 0o700
    env[keys.KEY_ENV] = str(tmp_path / "elsewhere.key")
    assert keygen(build_dir, env=env).returncode == 0
    assert mode(tmp_path / "elsewhere.key") == 0o600


def test_the_writer_links_a_new_file_in_only_if_none_is_there(tmp_path):
    """keygen without --force: a file that appears while the key is written is not replaced."""
    dst = tmp_path / "k"
    with pytest.raises(outputs.OutputError, match="exists"):
        with outputs.writing(dst, mode=0o600, replace=False) as tmp:
            tmp.write_text("new")
            dst.write_text("someone else's")
    assert dst.read_text() == "someone else's" and [p.name for p in tmp_path.iterdir()] == ["k"]


def write(p: Path, text: str, m: int = 0o600) -> Path:
    p.write_text(text)
    p.chmod(m)
    return p


@pytest.mark.parametrize("m", [0o644, 0o640, 0o604, 0o620, 0o602, 0o660])
def test_a_key_file_others_may_read_or_write_is_refused_with_the_fix(tmp_path, m):
    p = write(tmp_path / "robot.key", secoc.TEST_KEY.hex() + "\n", m)
    with pytest.raises(keys.KeyFileError) as e:
        keys.load_key_file(p)
    assert f"chmod 600 {p}" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("text", ["", "\n", "abc\n", "00" * 15 + "\n", "00" * 17 + "\n", "zz" * 16 + "\n",
                                  "00" * 16 + "\n\n", " " + "00" * 16 + "\n", "00" * 16 + "\nsecond line\n"])
def test_malformed_key_content_is_refused_without_quoting_it(tmp_path, text):
    p = write(tmp_path / "robot.key", text)
    with pytest.raises(keys.KeyFileError) as e:
        keys.load_key_file(p)
    assert "32 hex digits" in str(e.value) and "\n" not in str(e.value)
    if text.strip():
        assert text.strip() not in str(e.value)


def test_a_missing_key_file_says_how_to_make_one(tmp_path):
    with pytest.raises(keys.KeyFileError, match=r"\./trunk keygen"):
        keys.load_key_file(tmp_path / "none.key")
    (tmp_path / "adir").mkdir(mode=0o700)
    with pytest.raises(keys.KeyFileError, match="not a regular file"):
        keys.load_key_file(tmp_path / "adir")


def test_key_options_default_location_and_the_test_key_note(tmp_path, monkeypatch, capsys):
    p = argparse.ArgumentParser()
    keys.add_key_arguments(p)
    k = write(tmp_path / "env.key", "ab" * 16 + "\n")
    monkeypatch.setenv(keys.KEY_ENV, str(k))
    got = keys.key_from_args(p.parse_args([]), "t")
    assert got.key == bytes.fromhex("ab" * 16) and not got.is_test
    assert "ab" * 16 not in repr(got) and str(k) in repr(got)  # a key is never in a message or a log line
    monkeypatch.delenv(keys.KEY_ENV)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("XDG_CONFIG_HOME", raising=False)
    assert keys.default_key_path() == tmp_path / "home" / ".config" / "trunk" / "robot.key"
    got = keys.key_from_args(p.parse_args(["--test-key"]), "t")
    assert got.key == secoc.TEST_KEY and got.is_test
    assert "test key" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        p.parse_args(["--test-key", "--key-file", str(k)])
