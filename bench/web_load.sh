#!/usr/bin/env bash
# Haptic loop tick statistics with and without a browser on the training view (issue 6).
#   bench/web_load.sh [build-dir] [seconds]
# Runs `angioforce run --device virtual --scenario aortic-arch` twice: once with no client, once
# with headless chromium showing the page. For a window of <seconds> (after the page is
# connected) it prints ticks and overruns from /api/state, and then run's own end-of-session loop
# report (period and compute percentiles over the whole run, including chromium's start-up).
set -euo pipefail
build=${1:-build}
secs=${2:-10}
bin=$build/bin/angioforce
nm=$(cd "$build" && pwd)/web-src/node_modules
here=$(cd "$(dirname "$0")/.." && pwd)
[ -x "$bin" ] || { echo "web_load: $bin not built" >&2; exit 1; }
"$bin" run --help >/dev/null 2>&1 || { echo "web_load: $bin has no run command yet" >&2; exit 1; }

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

one_run() {  # $1 = label, $2 = with browser (0/1)
  local port; port=$(free_port)
  local log; log=$(mktemp)
  "$bin" run --device virtual --scenario aortic-arch \
    --listen "127.0.0.1:$port" --web-dir "$build/web-dist" >"$log" 2>&1 &
  local pid=$!
  for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/api/stats" >/dev/null 2>&1 && break; sleep 0.1; done
  local bpid=""
  if [ "$2" = 1 ]; then
    AF_WEB_NODE_MODULES=$nm node "$here/tests/web/browser_client.mjs" "http://127.0.0.1:$port/" \
      "$((secs + 60))" >/dev/null 2>&1 &
    bpid=$!
    # the window starts once the page is connected and streaming
    for _ in $(seq 600); do
      curl -sf "http://127.0.0.1:$port/api/stats" | grep -q '"clients":1' && break; sleep 0.1
    done
    sleep 2
  else
    sleep 3
  fi
  local s1 s2 st
  s1=$(curl -sf "http://127.0.0.1:$port/api/state" || echo '{}')
  sleep "$secs"
  s2=$(curl -sf "http://127.0.0.1:$port/api/state" || echo '{}')
  st=$(curl -sf "http://127.0.0.1:$port/api/stats" || echo '{}')
  kill -INT "$pid"; wait "$pid" || true
  [ -n "$bpid" ] && { kill "$bpid" 2>/dev/null || true; wait "$bpid" 2>/dev/null || true; }
  python3 - "$1" "$s1" "$s2" "$st" <<'PY'
import json, sys
label = sys.argv[1]
a, b, st = (json.loads(x or '{}') for x in sys.argv[2:5])
ta, tb = a.get('telemetry', {}), b.get('telemetry', {})
dt = (b.get('t') or 0) - (a.get('t') or 0)
ticks = tb.get('ticks', 0) - ta.get('ticks', 0)
over = tb.get('overruns', 0) - ta.get('overruns', 0)
print(f"{label:<18} window {dt:5.2f} s: {ticks} ticks, {over} overruns | clients {st.get('clients')}, "
      f"state frames sent {st.get('state_frames_sent')}, skipped {st.get('state_frames_skipped')}")
PY
  echo "  whole run (angioforce run's own report, from start to SIGINT):"
  grep -E "loop:|interrupted" "$log" | sed 's/^.*\] /    /'
  rm -f "$log"
}

echo "haptic loop at 1 kHz, aortic-arch, virtual device; window of ${secs} s"
one_run "no client" 0
one_run "browser connected" 1
