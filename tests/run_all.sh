#!/usr/bin/env bash
# Runs every test: the C++ tests through CTest (Release build, then the firmware and protocol tests
# again under AddressSanitizer + UBSan) and the Python tests through pytest.
set -euo pipefail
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
