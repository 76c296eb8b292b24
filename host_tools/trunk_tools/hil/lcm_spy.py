"""lcm-spy (the lcm wheel's) with the twin's Java LCM types on its class path, so it decodes every
TRUNK_* channel. lcm-spy is a desktop (Swing) program: without a display it says so and exits 2.

    python -m trunk_tools.hil.lcm_spy [--classpath] [lcm-spy's own options, e.g. --lcm-url URL]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys

from .. import build_tree
from .lcm_link import LcmMissing, lcm_tool


def spy_classpath(build=None) -> str:
    """CLASSPATH for lcm-spy: the build's trunk_lcm.jar, then the caller's CLASSPATH."""
    jar = build_tree.lcm_java_jar(build)
    if not jar.is_file():
        raise LcmMissing(f"{jar} is missing: the Java LCM types are built where a JDK is (./trunk setup installs "
                         "one, then builds)")
    return os.pathsep.join([str(jar)] + ([os.environ["CLASSPATH"]] if os.environ.get("CLASSPATH") else []))


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="lcm-spy", description=__doc__.split("\n\n")[0],
                                epilog="Other options go to lcm-spy itself (lcm-spy --help).")
    p.add_argument("--build", help="build folder (default: the checkout's build/)")
    p.add_argument("--classpath", action="store_true",
                   help="print the CLASSPATH that decodes the twin's types (for other Java LCM tools) and exit")
    a, rest = p.parse_known_args(argv)
    try:
        cp = spy_classpath(a.build)
        if a.classpath:
            print(cp)
            return 0
        if shutil.which("java") is None:
            raise LcmMissing("java is not installed: lcm-spy needs a Java runtime (./trunk setup installs one)")
        if not has_display():
            raise LcmMissing("lcm-spy is a desktop program and there is no display (DISPLAY is unset): run it on a "
                             "desktop, over ssh -X, or under xvfb-run")
        spy = lcm_tool("lcm-spy")
    except LcmMissing as e:
        print(f"lcm-spy: error: {e}", file=sys.stderr)
        return 2
    # exec: signals reach lcm-spy (its JVM) directly, nothing is left behind.
    os.execve(str(spy), [str(spy), *rest], dict(os.environ, CLASSPATH=cp))
    return 0  # not reached


if __name__ == "__main__":
    sys.exit(main())
