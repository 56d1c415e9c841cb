#!/usr/bin/env bash
# Builds the frame decoder with its libFuzzer target (clang, -fsanitize=fuzzer,address,undefined)
# and fuzzes it for $2 seconds (default 60). Skips (exit 0 with a message) without clang or
# its libFuzzer runtime (Debian: clang libclang-rt-14-dev, in scripts/install-deps.sh test).
set -euo pipefail
src=${1:?source dir}
secs=${2:-60}
work=${3:-$(mktemp -d)}
cxx=$(command -v clang++ || command -v clang++-14 || true)
if [ -z "$cxx" ]; then
  echo "SKIP: clang++ not found; install clang and libclang-rt-14-dev (scripts/install-deps.sh test)"
  exit 0
fi
mkdir -p "$work/corpus"
if ! "$cxx" -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
    -I"$src/include" "$src/src/device/protocol.cpp" "$src/tests/device/fuzz_decoder.cpp" \
    -o "$work/fuzz_decoder" 2>"$work/build.log"; then
  if grep -q "libclang_rt.fuzzer\|cannot find.*fuzzer" "$work/build.log"; then
    echo "SKIP: clang's libFuzzer runtime is missing; install libclang-rt-14-dev"
    exit 0
  fi
  cat "$work/build.log"
  exit 1
fi
# seed corpus: a few valid frames
printf '\xa5\x5a\x01\x30\x00\x00\x02\x01\x00\x00' >"$work/corpus/heartbeat"
cd "$work"
./fuzz_decoder -max_total_time="$secs" -print_final_stats=1 -rss_limit_mb=1024 corpus
echo "fuzzed the frame decoder for $secs s with no finding"
