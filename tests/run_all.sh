#!/usr/bin/env bash
# Runs every test: the C++ tests through CTest (Release build, then the firmware and protocol tests
# again under AddressSanitizer + UBSan) and the Python tests through pytest.
set -euo pipefail
case " $* " in
  *" -h "*|*" --help "*)
    cat <<'USAGE'
usage: ./trunk test [PYTEST-ARGS...]

Runs every test, in this order, and exits 1 if any failed (each step runs even when an earlier one failed):
  1. CTest on build/: every C++ test (labels unit, sim, sil, arm);
  2. the firmware and protocol tests (label unit) again under AddressSanitizer + UBSan, in build-asan/
     (configured on first use);
  3. pytest on host_tools/tests/ (the HIL suite included: one micro-VM boot where the kernel has no CAN).
PYTEST-ARGS go to pytest, e.g. `./trunk test -k can_tools -x`. `./trunk test` sets up first if needed.
USAGE
    exit 0 ;;
esac
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
JOBS="$(nproc)"
PY="$ROOT/.venv/bin/python"
status=0

echo "== C++ tests (build/) =="
ctest --test-dir "$ROOT/build" --output-on-failure -j "$JOBS" || status=1

echo "== C++ firmware and protocol tests under ASan+UBSan (build-asan/) =="
if [ ! -f "$ROOT/build-asan/build.ninja" ]; then
  cmake -S "$ROOT" -B "$ROOT/build-asan" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DTRUNK_SANITIZE=ON \
    -DTRUNK_BUILD_SIM=OFF -DTRUNK_BUILD_ARM=OFF -DTRUNK_BUILD_BENCH=OFF -DTRUNK_VENV="$ROOT/.venv" >/dev/null
fi
cmake --build "$ROOT/build-asan" -j "$JOBS"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$ROOT/build-asan" --output-on-failure -j "$JOBS" -L unit || status=1

echo "== Fuzzing, a short fixed-time slice (build-fuzz/, clang; ./trunk fuzz --minutes N for a long one) =="
"$ROOT/trunk" fuzz --seconds "${TRUNK_FUZZ_SECONDS:-10}" || status=1

echo "== Python tests =="
(cd "$ROOT/host_tools" && "$PY" -m pytest -q "$@") || status=1

exit $status
