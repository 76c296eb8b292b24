"""Where the checkout and its CMake build keep what the host tools use: every path into the build tree is
spelled here, once. The build folder is build/ of the checkout unless TRUNK_BUILD_DIR says otherwise."""
from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
HOST_TOOLS_DIR = REPO_ROOT / "host_tools"
PROTOCOL_PYTHON_DIR = REPO_ROOT / "can_protocol" / "python"  # the trunk_can_protocol package
VENV_DIR = REPO_ROOT / ".venv"
OUT_DIR = REPO_ROOT / "out"


class BuildMissing(RuntimeError):
    """Something the build makes is not there."""


def build_dir(build: Path | str | None = None) -> Path:
    """The build folder given, or the default one."""
    if build is not None:
        return Path(build).resolve()
    return Path(os.environ.get("TRUNK_BUILD_DIR", REPO_ROOT / "build")).resolve()


def trunk_sim(build: Path | str | None = None) -> Path:
    return build_dir(build) / "sim" / "apps" / "trunk-sim"


def trunk_fw(build: Path | str | None = None) -> Path:
    return build_dir(build) / "firmware" / "linux" / "trunk-fw"


def trunk_twin(build: Path | str | None = None) -> Path:
    return build_dir(build) / "sim" / "hil" / "trunk-twin"


def lcm_record(build: Path | str | None = None) -> Path:
    return build_dir(build) / "sim" / "hil" / "trunk-lcm-record"


def fault_gateway(build: Path | str | None = None) -> Path:
    return build_dir(build) / "sim" / "faults" / "trunk-fault-gateway"


def lcm_python_dir(build: Path | str | None = None) -> Path:
    """The folder of the lcm-gen'd Python package trunk_lcm."""
    return build_dir(build) / "sim" / "lcm" / "python"


def lcm_java_jar(build: Path | str | None = None) -> Path:
    """The lcm-gen'd Java types (trunk_lcm.jar), for lcm-spy's class path; built where a JDK is."""
    return build_dir(build) / "sim" / "lcm" / "trunk_lcm.jar"


def lcm_java_check_dir(build: Path | str | None = None) -> Path:
    """The compiled SpyTypesCheck (sim/lcm/java): lcm-spy's type discovery, run headless by the tests."""
    return build_dir(build) / "sim" / "lcm" / "java_check"


LCM_PTH_NAME = "trunk_lcm_types.pth"


def write_lcm_pth(site_dir: Path | str | None = None, build: Path | str | None = None) -> Path:
    """A .pth in site_dir (default: this Python's site-packages) that puts the build's generated Python LCM
    types on the path, so `import trunk_lcm` works in any script of the venv. Written whole, then renamed."""
    import sysconfig

    site = Path(site_dir) if site_dir is not None else Path(sysconfig.get_paths()["purelib"])
    pth = site / LCM_PTH_NAME
    text = f"{lcm_python_dir(build)}\n"
    if not pth.is_file() or pth.read_text() != text:
        tmp = pth.with_name(pth.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(pth)
    return pth


def native_module_dir(build: Path | str | None = None) -> Path:
    """The folder of the SIL binding trunk_sil_native."""
    return build_dir(build) / "sim" / "batch"


def firmware_arm_manifest(build: Path | str | None = None) -> Path:
    return build_dir(build) / "firmware" / "arm" / "firmware_arm_manifest.json"


# (program, what it measures): the Google Benchmark programs
BENCHMARKS = [
    (Path("sim") / "trunk_sim_bench", "Bullet twin: physics step and whole runs"),
    (Path("sim") / "sil" / "trunk_sil_bench", "SIL: firmware + codecs + twin, whole runs"),
    (Path("sim") / "compare" / "trunk_compare_bench", "The same robot: the twin, Bullet's stock world, MuJoCo (C)"),
    (Path("firmware") / "app" / "trunk_fw_step_bench", "Firmware: TransitionCore::step on the host"),
]


def require(path: Path) -> Path:
    """path, or BuildMissing naming it."""
    if not path.exists():
        raise BuildMissing(f"{path} is missing: build the project (./trunk setup)")
    return path


def python_path() -> str:
    """PYTHONPATH for a child Python (a session, a VM, a sweep worker) that imports these tools."""
    parts = [str(HOST_TOOLS_DIR), str(PROTOCOL_PYTHON_DIR)]
    if os.environ.get("PYTHONPATH"):
        parts.append(os.environ["PYTHONPATH"])
    return os.pathsep.join(parts)


def child_env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=python_path())
