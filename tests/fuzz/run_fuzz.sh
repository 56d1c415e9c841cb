#!/usr/bin/env bash
# The libFuzzer targets of tests/fuzz (docs/testing.md).
#   run_fuzz.sh SOURCE_DIR FUZZ_BUILD_DIR build
#       configures FUZZ_BUILD_DIR with clang and -DAF_FUZZ=ON (ccache when present) and builds
#       every fuzz_* target;
#   run_fuzz.sh SOURCE_DIR FUZZ_BUILD_DIR run SECONDS TARGET... (or "all")
#       fuzzes each target for SECONDS, starting from the committed seeds in
#       tests/fuzz/corpus/TARGET; new inputs go to FUZZ_BUILD_DIR/corpus/TARGET, a crashing
#       input to FUZZ_BUILD_DIR/artifacts/ (its path is printed).
# Without clang++ or its libFuzzer runtime (Debian: clang libclang-rt-14-dev) it prints
# "SKIP: ..." and exits 0.
set -euo pipefail
src=$(cd "${1:?source dir}" && pwd)
dir=${2:?fuzz build dir}
mode=${3:?build or run}
targets_all=(stl obj vtp scenario trajectory trace weights recording web_message)
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)

skip() {
  echo "SKIP: $1"
  echo "$1" >"$dir/SKIPPED"
  exit 0
}

if [ "$mode" = build ]; then
  rm -f "$dir/SKIPPED"
  cxx=$(command -v clang++ || command -v clang++-14 || true)
  cc=$(command -v clang || command -v clang-14 || true)
  [ -n "$cxx" ] && [ -n "$cc" ] || skip "clang not found; install clang and libclang-rt-14-dev (scripts/install-deps.sh test)"
  # the libFuzzer runtime is a separate Debian package
  probe=$(mktemp -d)
  printf 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }\n' >"$probe/p.cpp"
  if ! "$cxx" -fsanitize=fuzzer,address,undefined "$probe/p.cpp" -o "$probe/p" 2>"$probe/log"; then
    cat "$probe/log"
    rm -rf "$probe"
    skip "clang cannot link libFuzzer; install libclang-rt-14-dev"
  fi
  rm -rf "$probe"
  launcher=()
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  fi
  if [ ! -f "$dir/build.ninja" ]; then
    cmake -S "$src" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" "${launcher[@]}" \
      -DAF_FUZZ=ON -DAF_BUILD_TESTS=OFF -DAF_BUILD_BENCH=OFF -DAF_BUILD_WEB=OFF -DAF_BUILD_PYTHON=OFF >"$dir/configure.log" 2>&1 ||
      { cat "$dir/configure.log"; exit 1; }
  fi
  cmake --build "$dir" --target fuzz_all -j "${AF_FUZZ_JOBS:-$(nproc)}"
  echo "built ${#targets_all[@]} fuzz targets in $dir"
  exit 0
fi

[ "$mode" = run ] || { echo "unknown mode $mode (build or run)" >&2; exit 2; }
secs=${4:?seconds}
shift 4
targets=("$@")
[ "${targets[0]:-all}" = all ] && targets=("${targets_all[@]}")
if [ -f "$dir/SKIPPED" ]; then
  echo "SKIP: $(cat "$dir/SKIPPED")"
  exit 0
fi
status=0
for t in "${targets[@]}"; do
  bin="$dir/bin/fuzz_$t"
  [ -x "$bin" ] || { echo "$bin is missing: run '$0 $src $dir build' first" >&2; exit 1; }
  mkdir -p "$dir/corpus/$t" "$dir/artifacts"
  echo "== fuzz_$t for $secs s"
  # every input gets at most 60 s (wall clock: a scenario legitimately builds its vessel, 4.5 s
  # of CPU for a 5 m tube under ASan, and a loaded machine stretches that) and 2 GiB
  if ! "$bin" -max_total_time="$secs" -timeout=60 -rss_limit_mb=2048 \
      -max_len=65536 -print_final_stats=1 -artifact_prefix="$dir/artifacts/$t-" \
      "$dir/corpus/$t" "$src/tests/fuzz/corpus/$t"; then
    echo "fuzz_$t FAILED: the input that failed is in $dir/artifacts/ (name starts with $t-)"
    status=1
  fi
done
exit $status
