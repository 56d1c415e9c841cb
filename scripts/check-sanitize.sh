#!/usr/bin/env bash
# `make check-sanitize` (docs/testing.md): the whole suite built with -DAF_SANITIZE=ON
# (AddressSanitizer + UndefinedBehaviorSanitizer) in <build>-asan, then the runtime and web
# test programs built with -DAF_TSAN=ON (ThreadSanitizer) in <build>-tsan. Prints how long
# each part took. Usage: scripts/check-sanitize.sh [BUILD] [JOBS]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
jobs=${2:-$(nproc)}
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
common=(-G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAF_BUILD_BENCH=OFF -DAF_BUILD_PYTHON=OFF "${launcher[@]}")
# shellcheck disable=SC2206
extra=(${CMAKE_ARGS:-})

start=$(date +%s)
cmake -S . -B "$build-asan" "${common[@]}" -DAF_SANITIZE=ON "${extra[@]}"
cmake --build "$build-asan" -j "$jobs"
built=$(date +%s)
# the fuzz tests have their own sanitized build; everything else runs here
# a failing half does not stop the other: both report, and the script fails at the end
failed=()
(cd "$build-asan" &&
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --output-on-failure -j "$jobs" -LE fuzz) || failed+=("ASan+UBSan suite")
asan_done=$(date +%s)

tsan_tests=(runtime_lockfree_test runtime_safety_test runtime_session_test
  runtime_device_session_test web_test)
cmake -S . -B "$build-tsan" "${common[@]}" -DAF_TSAN=ON "${extra[@]}"
cmake --build "$build-tsan" -j "$jobs" --target "${tsan_tests[@]}"
tsan_built=$(date +%s)
for t in "${tsan_tests[@]}"; do
  echo "== TSan: $t"
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 "$build-tsan/bin/$t" || failed+=("TSan $t")
done
end=$(date +%s)
echo "check-sanitize: ASan+UBSan build $((built - start)) s, suite $((asan_done - built)) s;" \
  "TSan build $((tsan_built - asan_done)) s, tests $((end - tsan_built)) s; total $((end - start)) s"
if ((${#failed[@]})); then
  echo "check-sanitize: FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "check-sanitize: passed"
