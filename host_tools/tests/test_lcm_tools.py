"""The twin's LCM types for the ecosystem's tools: the Java jar for lcm-spy (built where a JDK is: ./trunk
setup installs one) holds every lcmt_* type and lcm-spy's own type discovery finds them and decodes messages
that Python encoded; `trunk lcm-spy` on a headless machine says so; the Python types importable through the
venv's .pth without touching sys.path."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from trunk_tools import build_tree
from trunk_tools.hil.lcm_link import import_types

LCM_TYPES = sorted(p.stem for p in (build_tree.REPO_ROOT / "sim" / "lcm").glob("*.lcm"))


@pytest.fixture(scope="module")
def jar(build_dir):
    if shutil.which("java") is None:
        pytest.fail("no JDK: ./trunk setup installs openjdk-17-jdk-headless, then the build makes trunk_lcm.jar")
    path = build_tree.lcm_java_jar(build_dir)
    if not path.is_file():
        pytest.fail(f"{path} is missing: the build makes it where a JDK is (reconfigure: ./trunk setup)")
    return path


def spy_classpath():
    import lcm

    share = os.path.join(os.path.dirname(lcm.__file__), "..", "share", "java")
    return [os.path.join(share, j) for j in ("lcm.jar", "jchart2d-3.2.2.jar", "xmlgraphics-commons-1.3.1.jar",
                                             "jide-oss-2.9.7.jar")]


def test_the_jar_holds_every_lcm_type(jar):
    with zipfile.ZipFile(jar) as z:
        classes = sorted(n[len("trunk_lcm/"):-len(".class")] for n in z.namelist()
                         if n.startswith("trunk_lcm/") and n.endswith(".class"))
    assert classes == LCM_TYPES and "lcmt_run_params" in classes


def test_lcm_spy_discovers_and_decodes_what_python_encoded(jar, build_dir, tmp_path):
    types = import_types(build_tree.lcm_python_dir(build_dir))
    p = types.lcmt_run_params()
    p.utime, p.mode, p.model, p.n_links, p.link_length_m, p.link_mass_kg = 1234567, "lockstep", "B", 1, [1.0], [40.0]
    s = types.lcmt_hil_status()
    s.utime, s.state, s.mode, s.message = 42, "running", "realtime", "x"
    (tmp_path / "params.bin").write_bytes(p.encode())
    (tmp_path / "status.bin").write_bytes(s.encode())
    cp = os.pathsep.join(spy_classpath() + [str(jar), str(build_tree.lcm_java_check_dir(build_dir))])
    env = {k: v for k, v in os.environ.items() if k not in ("CLASSPATH", "DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run(["java", "-Djava.awt.headless=true", "-cp", cp, "SpyTypesCheck",
                        *[f"trunk_lcm.{t}" for t in LCM_TYPES], "--decode", str(tmp_path / "params.bin"),
                        str(tmp_path / "status.bin")], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"Found {len(LCM_TYPES)} LCM types" in r.stdout
    for t in LCM_TYPES:
        fp = getattr(types, t)._get_packed_fingerprint().hex()
        assert f"found trunk_lcm.{t} {fp}" in r.stdout  # Java's fingerprint = Python's = the twin's
    assert "trunk_lcm.lcmt_run_params utime=1234567" in r.stdout
    assert "trunk_lcm.lcmt_hil_status utime=42" in r.stdout


def test_lcm_spy_without_a_display_says_so(jar, build_dir):
    env = {k: v for k, v in build_tree.child_env().items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "trunk_tools.hil.lcm_spy", "--build", str(build_dir)],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("lcm-spy: error: lcm-spy is a desktop program and there is no display")
    assert r.stderr.count("\n") == 1
    r = subprocess.run([sys.executable, "-m", "trunk_tools.hil.lcm_spy", "--build", str(build_dir), "--classpath"],
                       capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0
    assert r.stdout.strip().split(os.pathsep)[0] == str(build_tree.lcm_java_jar(build_dir))


def test_the_venv_pth_makes_trunk_lcm_importable(build_dir, tmp_path):
    pth = build_tree.write_lcm_pth(tmp_path, build_dir)
    assert pth.read_text() == f"{build_tree.lcm_python_dir(build_dir)}\n"
    assert build_tree.write_lcm_pth(tmp_path, build_dir) == pth  # idempotent
    # A Python with no site and no PYTHONPATH: only the .pth can bring trunk_lcm in.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    code = ("import sys, site; site.addsitedir(sys.argv[1]); import trunk_lcm; "
            "print(trunk_lcm.__file__); print(trunk_lcm.lcmt_run_params.__name__)")
    r = subprocess.run([sys.executable, "-S", "-c", code, str(tmp_path)], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [str(build_tree.lcm_python_dir(build_dir) / "trunk_lcm" / "__init__.py"),
                                     "lcmt_run_params"]
    r = subprocess.run([sys.executable, "-S", "-c", "import trunk_lcm"], capture_output=True, text=True, env=env,
                       cwd=tmp_path)
    assert r.returncode != 0  # without the .pth it is not importable: the check above means something
