#!/usr/bin/env bash
# The haptic loop with an emulated device on a pseudo-terminal for a long run (docs/runtime.md
# "Real time"): `angioforce emulate-device --port pty` plays a slow push for <seconds> + 2 s,
# `angioforce run --device serial:<pty>` runs <seconds>; prints run's loop, real-time and link
# report (watchdog trips) and the latency motion -> force from the emulator's log.
#   bench/pty_run.sh [build-dir] [seconds]
# Environment:
#   AF_RUN_ARGS  extra `run` options, e.g. "--cpu 1"
#   AF_EMU_CPUS  run the emulator under `taskset -c <list>` (e.g. 0)
#   AF_EMU_FIFO  SCHED_FIFO priority of the emulator (firmware has its own timer), default 70;
#                0 = normal scheduling
set -euo pipefail
build=${1:-build}
secs=${2:-60}
bin=$build/bin/angioforce
[ -x "$bin" ] || { echo "pty_run: $bin not built" >&2; exit 1; }
run_args=${AF_RUN_ARGS:-}
fifo=${AF_EMU_FIFO:-70}
pre=()
[ -n "${AF_EMU_CPUS:-}" ] && pre+=(taskset -c "$AF_EMU_CPUS")
[ "$fifo" != 0 ] && pre+=(chrt -f "$fifo")
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
echo "pty run of ${secs} s, run ${run_args:-(defaults)}, emulator ${pre[*]:-(normal)}; $(uptime)"
# 2 mm/s: a slow push that stays inside the vessel for the whole run
"${pre[@]}" "$bin" emulate-device --port pty --speed 0.002 --duration "$((secs + 2))" \
  --log "$dir/forces.csv" >"$dir/pty" 2>"$dir/emu.log" &
epid=$!
for _ in $(seq 100); do [ -s "$dir/pty" ] && break; sleep 0.1; done
pty=$(head -1 "$dir/pty")
[ -n "$pty" ] || { echo "pty_run: the emulator printed no pty" >&2; cat "$dir/emu.log" >&2; exit 1; }
# shellcheck disable=SC2086
"$bin" run --device "serial:$pty" --no-ui --scenario aortic-arch --duration "$secs" $run_args \
  >"$dir/run.log" 2>&1 || { cat "$dir/run.log" >&2; exit 1; }
kill -INT "$epid" 2>/dev/null || true
wait "$epid" || true
grep -E "loop:|real time:|link:" "$dir/run.log" | sed 's/^.*\] /  /'
grep -E "emulator:" "$dir/emu.log" | sed 's/^/  /'
python3 - "$dir/forces.csv" <<'PY'
import csv, sys
lat = sorted(float(r['latency']) for r in csv.DictReader(open(sys.argv[1]))
             if int(r['sample_index']) >= 0 and r['latency'] not in ('', 'nan'))
q = lambda p: lat[min(len(lat) - 1, int(p * len(lat)))] * 1e6 if lat else float('nan')
print(f"  latency motion -> force over {len(lat)} samples: p50 {q(0.5):.1f} us, p99 {q(0.99):.1f} us, "
      f"p99.9 {q(0.999):.1f} us, max {q(1.0):.1f} us")
PY
