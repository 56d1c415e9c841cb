#!/usr/bin/env bash
# Builds the device-protocol libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined) and
# fuzzes each for $2 / 2 seconds (default 60 in all): fuzz_decoder (the frame decoder) and
# fuzz_link (the host link, versions 1 and 2), from the seeds in tests/device/corpus. Skips (exit
# 0 with a message) without clang or its libFuzzer runtime (Debian: clang libclang-rt-14-dev,
# in scripts/install-deps.sh test).
set -euo pipefail
src=${1:?source dir}
secs=${2:-60}
work=${3:-$(mktemp -d)}
cxx=$(command -v clang++ || command -v clang++-14 || true)
if [ -z "$cxx" ]; then
  echo "SKIP: clang++ not found; install clang and libclang-rt-14-dev (scripts/install-deps.sh test)"
  exit 0
fi
flags=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
       -I"$src/include")
build() {  # name sources...
  local name=$1
  shift
  if ! "$cxx" "${flags[@]}" "$@" -o "$work/$name" 2>"$work/build-$name.log"; then
    if grep -q "libclang_rt.fuzzer\|cannot find.*fuzzer" "$work/build-$name.log"; then
      echo "SKIP: clang's libFuzzer runtime is missing; install libclang-rt-14-dev"
      exit 0
    fi
    cat "$work/build-$name.log"
    exit 1
  fi
}
mkdir -p "$work"
build fuzz_decoder "$src/src/device/protocol.cpp" "$src/tests/device/fuzz_decoder.cpp"
build fuzz_link "$src/src/device/protocol.cpp" "$src/src/device/link.cpp" \
  "$src/tests/device/fuzz_link.cpp"
half=$(( (secs + 1) / 2 ))
cd "$work"
for t in fuzz_decoder fuzz_link; do
  mkdir -p "corpus-$t"
  ./"$t" -max_total_time="$half" -print_final_stats=1 -rss_limit_mb=1024 -timeout=10 \
    "corpus-$t" "$src/tests/device/corpus"
  echo "fuzzed $t for $half s with no finding"
done
