"""Flash and RAM of the firmware core cross-compiled for the Cortex-M4F, and the heap/exception check.

The ARM build (firmware/arm, driven by the main CMake build when TRUNK_BUILD_ARM is ON) writes
<build>/firmware/arm/firmware_arm_manifest.json listing its artefacts:

  - the linked image trunk_fw_image.elf (vector table, start-up, a FirmwareNode with its CAN port over
    the UART speaking SLCAN, --gc-sections): what a board would flash, and what PIL runs under QEMU. Flash = text + data, static RAM = data + bss
    (arm-none-eabi-size, Berkeley format). The stack is not part of static RAM; the largest stack frames
    (-fstack-usage) are listed instead.
  - the static library libtrunk_fw_core_arm.a (controllers + app + generated codec + E2E): the sum over
    its objects, before the linker drops unused sections, an upper bound.

--check-symbols fails (exit 1) if an object of the core library or of the image has an undefined
reference to the heap (malloc, free, calloc, realloc, ...), operator new/delete, exception machinery
(__cxa_throw, __cxa_allocate_exception, __gxx_personality_v0, _Unwind_*, ...), the libstdc++ throw
helpers or RTTI type_info, or if any of them ended up linked into the image (arm-none-eabi-nm).
--check-probe runs the same check on a deliberately bad object (heap + throw) and fails unless the
check finds what it must: the proof that the check can fail.

Usage: python -m trunk_tools.firmware_size --build BUILD [--json] [--check-symbols | --check-probe]
"""
from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .build_tree import firmware_arm_manifest


HEAP_SYMBOLS = frozenset({
    "malloc", "free", "calloc", "realloc", "reallocf", "memalign", "aligned_alloc", "posix_memalign",
    "valloc", "pvalloc", "_malloc_r", "_free_r", "_calloc_r", "_realloc_r", "_memalign_r",
    "sbrk", "_sbrk", "_sbrk_r",
})
EXCEPTION_SYMBOLS = frozenset({
    "__cxa_throw", "__cxa_rethrow", "__cxa_allocate_exception", "__cxa_free_exception",
    "__cxa_begin_catch", "__cxa_end_catch", "__cxa_call_unexpected", "__cxa_get_exception_ptr",
    "__cxa_current_exception_type", "__cxa_throw_bad_array_new_length", "__cxa_bad_cast",
    "__cxa_bad_typeid", "__gxx_personality_v0", "__gxx_personality_sj0",
})
# (regex, reason); matched against the whole symbol name.
FORBIDDEN_PATTERNS = (
    (re.compile(r"_Zn[wa].*"), "operator new"),
    (re.compile(r"_Zd[la].*"), "operator delete"),
    (re.compile(r"_Unwind_.*"), "exception unwinding"),
    (re.compile(r"__aeabi_unwind_cpp_pr\d+"), "exception unwinding (ARM EHABI personality)"),
    (re.compile(r"_ZSt\d+__throw_\w+"), "libstdc++ throw helper"),
    (re.compile(r"_ZTI.*"), "RTTI type_info (exceptions or RTTI)"),
)

# A line of a -fstack-usage .su file: "<file>:<line>:<col>:<function>\t<bytes>\t<static|dynamic|bounded>".
SU_LINE = re.compile(r"^.*?:\d+:\d+:(?P<function>.*)\t(?P<bytes>\d+)\t(?P<kind>[\w,]+)$")

# What the deliberately bad probe object must be caught referencing.
PROBE_MUST_FIND = ("malloc", "free", "_Znaj", "__cxa_allocate_exception", "__cxa_throw")


class FirmwareSizeError(Exception):
    """A missing build or a tool failure, reported as one line."""


def forbidden_reason(symbol: str) -> str | None:
    """Why `symbol` must not appear in the firmware core, or None if it may."""
    if symbol in HEAP_SYMBOLS:
        return "heap"
    if symbol in EXCEPTION_SYMBOLS:
        return "exception machinery"
    for pattern, reason in FORBIDDEN_PATTERNS:
        if pattern.fullmatch(symbol):
            return reason
    return None


@dataclass(frozen=True)
class SizeRow:
    name: str
    text: int
    data: int
    bss: int

    @property
    def flash(self) -> int:
        return self.text + self.data

    @property
    def ram(self) -> int:
        return self.data + self.bss


def parse_berkeley(output: str) -> list[SizeRow]:
    """Rows of `size -B` output (header line skipped); an archive's member names keep their suffix."""
    rows = []
    for line in output.splitlines():
        parts = line.split(None, 5)
        if len(parts) < 6 or not parts[0].isdigit():
            continue
        text, data, bss = (int(p) for p in parts[:3])
        rows.append(SizeRow(parts[5].strip(), text, data, bss))
    return rows


def parse_nm_posix(output: str) -> list[tuple[str, str, str]]:
    """(where, symbol, type) from `nm -A -P` output. `where` is 'file' or 'archive[member]'."""
    out = []
    for line in output.splitlines():
        # "<where>: <symbol> <type> [value size]" (symbols are not demangled: they hold no ": ")
        if ": " not in line:
            continue
        where, rest = line.rsplit(": ", 1)
        fields = rest.split()
        if len(fields) >= 2:
            out.append((where, fields[0], fields[1]))
    return out


@dataclass
class Violation:
    where: str
    symbol: str
    reason: str
    kind: str  # "undefined reference" | "linked in"


@dataclass
class Report:
    compiler: str
    compiler_version: str
    cxx_flags: str
    image: dict
    library: dict
    library_objects: int
    flash_bytes: int
    ram_bytes: int
    largest_stack_frames: list = field(default_factory=list)
    sections: list = field(default_factory=list)        # the image's loaded sections, where they live
    largest_ram_objects: list = field(default_factory=list)


# Sections of the image that occupy memory: flash (code, constants, the copy of .data), RAM (.data, .bss).
FLASH_SECTIONS = (".isr_vector", ".text", ".rodata", ".ARM.extab", ".ARM.exidx", ".init_array")
RAM_SECTIONS = (".data", ".bss")


def parse_sections(output: str) -> list[dict]:
    """The non-empty loaded sections of `size -A` output: name, bytes, and in "flash", "RAM" or both."""
    rows = []
    for line in output.splitlines():
        parts = line.split()
        if len(parts) != 3 or not parts[1].isdigit() or int(parts[1]) == 0:
            continue
        name, size = parts[0], int(parts[1])
        if name in FLASH_SECTIONS:
            rows.append({"section": name, "bytes": size, "in": "flash"})
        elif name == ".data":
            rows.append({"section": name, "bytes": size, "in": "flash+RAM"})
        elif name in RAM_SECTIONS:
            rows.append({"section": name, "bytes": size, "in": "RAM"})
    return rows


def largest_ram_objects(nm: str, elf: str, top: int = 5) -> list[dict]:
    """The largest objects in .data/.bss (nm -S): what the static RAM is made of."""
    objs = []
    for line in run([nm, "-S", "-C", "--size-sort", elf]).splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in "bBdD" and len(parts[2]) == 1:
            objs.append({"symbol": parts[3], "bytes": int(parts[1], 16)})
    return sorted(objs, key=lambda o: -o["bytes"])[:top]


def run(cmd: list[str]) -> str:
    try:
        res = subprocess.run(cmd, check=False, capture_output=True, text=True)
    except OSError as exc:
        raise FirmwareSizeError(f"cannot run {cmd[0]}: {exc}") from exc
    if res.returncode != 0:
        raise FirmwareSizeError(f"{' '.join(cmd)} failed: {res.stderr.strip()}")
    return res.stdout


def load_manifest(build: Path) -> dict:
    path = firmware_arm_manifest(build)
    if not path.is_file():
        raise FirmwareSizeError(
            f"no ARM build in {build} ({path} is missing): configure with -DTRUNK_BUILD_ARM=ON (the default) "
            f"and build (./trunk setup does both)")
    manifest = json.loads(path.read_text())
    for key in ("image", "library"):
        if not Path(manifest[key]).is_file():
            raise FirmwareSizeError(f"{manifest[key]} is missing: build first (cmake --build {build})")
    return manifest


def stack_frames(build_dir: Path, top: int = 5) -> list[dict]:
    """The largest per-function stack frames from the -fstack-usage .su files."""
    frames = []
    for su in build_dir.rglob("*.su"):
        for line in su.read_text().splitlines():
            m = SU_LINE.match(line)
            if m:
                frames.append({"function": m["function"], "bytes": int(m["bytes"]), "kind": m["kind"]})
    frames.sort(key=lambda f: (-f["bytes"], f["function"]))
    return frames[:top]


def measure(manifest: dict) -> Report:
    size = manifest["size"]
    image_rows = parse_berkeley(run([size, "-B", manifest["image"]]))
    lib_rows = parse_berkeley(run([size, "-B", manifest["library"]]))
    if len(image_rows) != 1 or not lib_rows:
        raise FirmwareSizeError("unexpected arm-none-eabi-size output")
    img = image_rows[0]
    lib = SizeRow("library", sum(r.text for r in lib_rows), sum(r.data for r in lib_rows),
                  sum(r.bss for r in lib_rows))

    def as_dict(r: SizeRow) -> dict:
        return {"text": r.text, "data": r.data, "bss": r.bss, "flash": r.flash, "ram": r.ram}

    return Report(manifest.get("compiler", "arm-none-eabi-g++"), manifest.get("compiler_version", "?"),
                  manifest.get("cxx_flags", "").strip(), as_dict(img), as_dict(lib), len(lib_rows),
                  int(manifest.get("flash_bytes", 0)), int(manifest.get("ram_bytes", 0)),
                  stack_frames(Path(manifest.get("build_dir", Path(manifest["image"]).parent))),
                  parse_sections(run([size, "-A", manifest["image"]])),
                  largest_ram_objects(manifest["nm"], manifest["image"]))


def check_objects(nm: str, paths: list[str]) -> list[Violation]:
    """Forbidden undefined references in object files or archives."""
    violations = []
    for where, sym, typ in parse_nm_posix(run([nm, "-A", "-P", "-u", *paths])):
        reason = forbidden_reason(sym)
        if reason and typ in ("U", "w", "v"):
            violations.append(Violation(where, sym, reason, "undefined reference"))
    return violations


def check_image(nm: str, elf: str) -> list[Violation]:
    """Forbidden symbols present in the linked image (whatever pulled them in)."""
    violations = []
    for where, sym, _typ in parse_nm_posix(run([nm, "-A", "-P", elf])):
        reason = forbidden_reason(sym)
        if reason:
            violations.append(Violation(where, sym, reason, "linked in"))
    return violations


def check_symbols(manifest: dict) -> list[Violation]:
    nm = manifest["nm"]
    return (check_objects(nm, [manifest["library"]]) + check_objects(nm, manifest["image_objects"])
            + check_image(nm, manifest["image"]))


def pct(part: int, whole: int) -> str:
    return f" ({100.0 * part / whole:.1f} % of {whole // 1024} KiB)" if whole else ""


def format_report(r: Report) -> str:
    lines = [
        f"Firmware core for Cortex-M4F: {Path(r.compiler).name} {r.compiler_version}",
        f"  flags: {r.cxx_flags}",
        "",
        f"{'':44}{'text':>8}{'data':>8}{'bss':>8}   flash = text+data   RAM = data+bss",
        f"{'linked image (trunk_fw_image.elf)':44}{r.image['text']:>8}{r.image['data']:>8}{r.image['bss']:>8}"
        f"   {r.image['flash']:>8} B{pct(r.image['flash'], r.flash_bytes)}"
        f"   {r.image['ram']:>6} B{pct(r.image['ram'], r.ram_bytes)}",
        f"{'core library (' + str(r.library_objects) + ' objects, before gc)':44}{r.library['text']:>8}"
        f"{r.library['data']:>8}{r.library['bss']:>8}   {r.library['flash']:>8} B"
        f"{'':30}{r.library['ram']:>6} B",
        "",
        "The image is the library's code that a FirmwareNode reaches after --gc-sections, plus start-up,",
        "vector table, libc/libm helpers and the node object itself (in .bss). Static RAM excludes the stack.",
    ]
    if r.sections:
        lines.append("Image by section: " + ", ".join(f"{x['section']} {x['bytes']} B ({x['in']})" for x in r.sections))
    if r.largest_ram_objects:
        lines.append("Largest static RAM objects: " + ", ".join(
            f"{o['symbol']} {o['bytes']} B" for o in r.largest_ram_objects))
    if r.largest_stack_frames:
        lines.append("Largest stack frames (-fstack-usage): " + ", ".join(
            f"{f['function']} {f['bytes']} B" for f in r.largest_stack_frames))
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trunk firmware-size", description=__doc__.split("\n\n")[0])
    p.add_argument("--build", type=Path, required=True, help="the CMake build directory")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--check-symbols", action="store_true",
                      help="fail if the core or the image references the heap or exception machinery")
    mode.add_argument("--check-probe", action="store_true",
                      help="prove the check: it must catch the deliberately bad probe object")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        manifest = load_manifest(args.build)
        if args.check_symbols:
            violations = check_symbols(manifest)
            for v in violations:
                print(f"firmware-size: {v.kind} to {v.symbol} ({v.reason}) in {v.where}", file=sys.stderr)
            if violations:
                print(f"firmware-size: {len(violations)} forbidden symbol(s): the core must not use the heap "
                      f"or exceptions", file=sys.stderr)
                return 1
            print("firmware-size: core library and image: no heap, no operator new/delete, no exception "
                  "machinery, no RTTI")
            return 0
        if args.check_probe:
            found = {v.symbol for v in check_objects(manifest["nm"], manifest["probe_objects"])}
            missed = [s for s in PROBE_MUST_FIND if s not in found]
            if missed:
                print(f"firmware-size: the symbol check missed {', '.join(missed)} in the bad probe object",
                      file=sys.stderr)
                return 1
            print(f"firmware-size: the symbol check catches the bad probe object ({', '.join(sorted(found))})")
            return 0
        report = measure(manifest)
    except FirmwareSizeError as exc:
        print(f"firmware-size: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(asdict(report), indent=2) if args.json else format_report(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
