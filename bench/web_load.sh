#!/usr/bin/env bash
# The haptic loop's timing with and without a browser on the training view (docs/runtime.md
# "Real time", docs/training-view.md "Load").
#   bench/web_load.sh [build-dir] [seconds]
# Runs `angioforce run --device virtual --scenario aortic-arch` once with no client and once per
# page setting in AF_VIEW_QUERIES with headless chromium showing the page. The loop statistics
# leave out the first AF_WARMUP seconds (`run --warmup`: chromium's start and the page loading);
# the measured window is the <seconds> after that. It prints, per run: ticks and overruns in the
# window (from /api/state), run's own loop and real-time report, the page's renders per second,
# and the CPU chromium used in the window.
# Environment:
#   AF_RUN_ARGS      extra `run` options, e.g. "--cpu 1 --wait adaptive"
#   AF_VIEW_QUERIES  page addresses' queries to try (space-separated), default "fps=30"
#   AF_BROWSER_CPUS  run chromium under `taskset -c <list>` (e.g. 0, off the haptic CPU)
#   AF_WARMUP        [s] default 25
#   AF_BROWSER_XRAY  1: the page holds the fluoroscopy pedal and injects contrast every 5 s
set -euo pipefail
build=${1:-build}
secs=${2:-10}
bin=$build/bin/angioforce
nm=$(cd "$build" && pwd)/web-src/node_modules
here=$(cd "$(dirname "$0")/.." && pwd)
run_args=${AF_RUN_ARGS:-}
queries=${AF_VIEW_QUERIES:-"fps=30"}
warmup=${AF_WARMUP:-25}
[ -x "$bin" ] || { echo "web_load: $bin not built" >&2; exit 1; }
"$bin" run --help >/dev/null 2>&1 || { echo "web_load: $bin has no run command yet" >&2; exit 1; }
taskset_cmd=()
[ -n "${AF_BROWSER_CPUS:-}" ] && taskset_cmd=(taskset -c "$AF_BROWSER_CPUS")

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

# CPU seconds used so far by the processes whose command line holds $1
cpu_seconds() {
  python3 - "$1" <<'PY'
import os, sys
tag, tck, tot = sys.argv[1], os.sysconf('SC_CLK_TCK'), 0
for pid in filter(str.isdigit, os.listdir('/proc')):
    try:
        if tag.encode() not in open(f'/proc/{pid}/cmdline', 'rb').read():
            continue
        f = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
        tot += int(f[11]) + int(f[12])
    except OSError:
        pass
print(tot / tck)
PY
}

one_run() {  # $1 = label, $2 = page query ("" = no browser)
  local port; port=$(free_port)
  local log; log=$(mktemp)
  local blog; blog=$(mktemp)
  # shellcheck disable=SC2086
  "$bin" run --device virtual --scenario aortic-arch --warmup "$warmup" $run_args \
    --listen "127.0.0.1:$port" --web-dir "$build/web-dist" >"$log" 2>&1 &
  local pid=$!
  for _ in $(seq 600); do curl -sf "http://127.0.0.1:$port/api/stats" >/dev/null 2>&1 && break; sleep 0.1; done
  # the loop runs from just before the server answers: the window [Unix s] follows the warm-up
  local t0 w0 w1
  t0=$(date +%s.%N)
  w0=$(python3 -c "print($t0 + $warmup + 0.5)")
  w1=$(python3 -c "print($t0 + $warmup + 0.5 + $secs)")
  local bpid=""
  if [ -n "$2" ]; then
    AF_WEB_NODE_MODULES=$nm "${taskset_cmd[@]}" node "$here/tests/web/browser_client.mjs" \
      "http://127.0.0.1:$port/?$2" "$secs" "$w0" "$w1" >"$blog" 2>&1 &
    bpid=$!
    for _ in $(seq 600); do
      curl -sf "http://127.0.0.1:$port/api/stats" | grep -q '"clients":1' && break; sleep 0.1
    done
  fi
  # the window starts when the warm-up is over
  local left; left=$(python3 -c "import time; print(max(0.0, $w0 - time.time()))")
  [ "$left" = "0.0" ] && echo "web_load: the page connected after the warm-up; raise AF_WARMUP" >&2
  sleep "$left"
  local s1 s2 st c1 c2
  c1=$(cpu_seconds af-bench-chromium)
  s1=$(curl -sf "http://127.0.0.1:$port/api/state" || echo '{}')
  sleep "$secs"
  s2=$(curl -sf "http://127.0.0.1:$port/api/state" || echo '{}')
  c2=$(cpu_seconds af-bench-chromium)
  st=$(curl -sf "http://127.0.0.1:$port/api/stats" || echo '{}')
  kill -INT "$pid"; wait "$pid" || true
  [ -n "$bpid" ] && { wait "$bpid" 2>/dev/null || true; }
  python3 - "$1" "$s1" "$s2" "$st" "$c1" "$c2" "$secs" <<'PY'
import json, sys
label = sys.argv[1]
a, b, st = (json.loads(x or '{}') for x in sys.argv[2:5])
c1, c2, secs = float(sys.argv[5]), float(sys.argv[6]), float(sys.argv[7])
ta, tb = a.get('telemetry', {}), b.get('telemetry', {})
dt = (b.get('t') or 0) - (a.get('t') or 0)
ticks = tb.get('ticks', 0) - ta.get('ticks', 0)
over = tb.get('overruns', 0) - ta.get('overruns', 0)
print(f"{label:<24} window {dt:5.2f} s: {ticks} ticks, {over} overruns | clients {st.get('clients')}, "
      f"state frames sent {st.get('state_frames_sent')}, skipped {st.get('state_frames_skipped')} | "
      f"chromium CPU {100 * (c2 - c1) / secs:.0f} % of one core")
PY
  echo "  run's loop report (after the ${warmup} s warm-up, to SIGINT):"
  grep -E "loop:|real time:|interrupted" "$log" | sed 's/^.*\] /    /'
  [ -n "$2" ] && grep -E "browser_client" "$blog" | sed 's/^/    /'
  rm -f "$log" "$blog"
}

echo "haptic loop at 1 kHz, aortic-arch, virtual device; ${warmup} s warm-up, window of ${secs} s;" \
  "run ${run_args:-(defaults)}; chromium ${AF_BROWSER_CPUS:+on CPUs $AF_BROWSER_CPUS}; $(uptime)"
one_run "no client" ""
for q in $queries; do one_run "browser ?$q" "$q"; done
