"""trunk_tools.firmware_size: the forbidden-symbol rules by hand, the tool output parsers on canned text,
the command line without a build, and (where the ARM build exists) the real check and figures."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

HOST_TOOLS = Path(__file__).resolve().parents[1]
ROOT = HOST_TOOLS.parent
sys.path.insert(0, str(HOST_TOOLS))

from trunk_tools import firmware_size as fs  # noqa: E402
from trunk_tools.build_tree import child_env, firmware_arm_manifest  # noqa: E402


@pytest.mark.parametrize("symbol, reason", [
    ("malloc", "heap"), ("free", "heap"), ("calloc", "heap"), ("realloc", "heap"), ("_malloc_r", "heap"),
    ("_sbrk", "heap"),
    ("_Znwj", "operator new"), ("_Znaj", "operator new"), ("_ZnwjRKSt9nothrow_t", "operator new"),
    ("_ZdlPv", "operator delete"), ("_ZdlPvj", "operator delete"), ("_ZdaPv", "operator delete"),
    ("__cxa_throw", "exception machinery"), ("__cxa_allocate_exception", "exception machinery"),
    ("__cxa_begin_catch", "exception machinery"), ("__gxx_personality_v0", "exception machinery"),
    ("_Unwind_Resume", "exception unwinding"),
    ("__aeabi_unwind_cpp_pr0", "exception unwinding (ARM EHABI personality)"),
    ("_ZSt20__throw_length_errorPKc", "libstdc++ throw helper"),
    ("_ZTIi", "RTTI type_info (exceptions or RTTI)"),
])
def test_forbidden_symbols_are_caught(symbol, reason):
    assert fs.forbidden_reason(symbol) == reason


@pytest.mark.parametrize("symbol", [
    "memcpy", "memset", "roundf", "sinf", "llroundf", "__aeabi_uldivmod", "__aeabi_l2f",
    "_ZN5trunk2fw12FirmwareNode4stepEv", "free_list", "my_malloc", "_ZN3foo4freeEv", "__cxa_pure_virtual",
])
def test_ordinary_symbols_pass(symbol):
    assert fs.forbidden_reason(symbol) is None


def test_parse_berkeley_sizes_of_an_archive():
    out = ("   text\t   data\t    bss\t    dec\t    hex\tfilename\n"
           "    844\t      0\t      0\t    844\t    34c\tcalibration_table.cpp.obj (ex lib.a)\n"
           "    244\t      4\t     16\t    264\t    108\thip_pd_controller.cpp.obj (ex lib.a)\n")
    rows = fs.parse_berkeley(out)
    assert [r.text for r in rows] == [844, 244]
    assert rows[1].flash == 248 and rows[1].ram == 20
    assert rows[0].name.startswith("calibration_table.cpp.obj")


def test_parse_sections_keeps_loaded_sections_and_where_they_live():
    out = ("build/trunk_fw_image.elf  :\nsection            size        addr\n"
           ".isr_vector          64           0\n.text             16384          64\n"
           ".init_array           0       16448\n.data                12   536870912\n"
           ".bss              11300   536870912\n.comment             31           0\nTotal  27791\n")
    rows = fs.parse_sections(out)
    assert rows == [{"section": ".isr_vector", "bytes": 64, "in": "flash"},
                    {"section": ".text", "bytes": 16384, "in": "flash"},
                    {"section": ".data", "bytes": 12, "in": "flash+RAM"},
                    {"section": ".bss", "bytes": 11300, "in": "RAM"}]


def test_parse_nm_posix_archive_members_and_elf():
    out = ("lib.a[calibration_table.cpp.obj]: memset U         \n"
           "lib.a[probe.cpp.obj]: _Znaj U\n"
           "image.elf: Reset_Handler T 8000190 68\n"
           "garbage line\n")
    assert fs.parse_nm_posix(out) == [("lib.a[calibration_table.cpp.obj]", "memset", "U"),
                                      ("lib.a[probe.cpp.obj]", "_Znaj", "U"),
                                      ("image.elf", "Reset_Handler", "T")]


def test_stack_usage_lines_keep_cxx_names_whole():
    m = fs.SU_LINE.match("/x/firmware_node.cpp:82:6:bool trunk::fw::FirmwareNode::init()\t168\tstatic")
    assert m and m["function"] == "bool trunk::fw::FirmwareNode::init()" and m["bytes"] == "168"


def run_cli(*args: str) -> subprocess.CompletedProcess:
    env = child_env()
    return subprocess.run([sys.executable, "-m", "trunk_tools.firmware_size", *args], capture_output=True,
                          text=True, env=env, check=False)


def test_cli_without_an_arm_build_says_what_to_do(tmp_path):
    res = run_cli("--build", str(tmp_path))
    assert res.returncode == 2
    assert "no ARM build" in res.stderr and "TRUNK_BUILD_ARM" in res.stderr


def arm_build() -> Path | None:
    for build in (os.environ.get("TRUNK_BUILD_DIR"), ROOT / "build"):
        if build and firmware_arm_manifest(build).is_file():
            manifest = firmware_arm_manifest(build)
            import json
            if Path(json.loads(manifest.read_text())["image"]).is_file():
                return Path(build)
    return None


@pytest.mark.skipif(arm_build() is None, reason="no ARM build (TRUNK_BUILD_ARM=OFF or not built yet)")
def test_real_arm_build_is_clean_reported_and_the_check_bites():
    build = arm_build()
    clean = run_cli("--build", str(build), "--check-symbols")
    assert clean.returncode == 0, clean.stderr
    probe = run_cli("--build", str(build), "--check-probe")
    assert probe.returncode == 0, probe.stderr
    report = fs.measure(fs.load_manifest(build))
    assert 0 < report.image["flash"] < report.flash_bytes
    assert 0 < report.image["ram"] < report.ram_bytes
    assert report.library["text"] > 0
