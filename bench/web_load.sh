#!/usr/bin/env bash
# Haptic loop tick statistics with and without a browser on the training view (issue 6).
#   bench/web_load.sh [build-dir] [seconds]
# Runs `angioforce run --device virtual --scenario aortic-arch --duration <s>` twice: once with no
# client, once with headless chromium showing the page the whole time, and prints the loop
# telemetry the engine reports on /api/state shortly before the end of each run (period and
# compute percentiles in microseconds, overruns), plus run's own end-of-session output.
set -euo pipefail
build=${1:-build}
secs=${2:-10}
bin=$build/bin/angioforce
nm=$build/web-src/node_modules
here=$(cd "$(dirname "$0")/.." && pwd)
[ -x "$bin" ] || { echo "web_load: $bin not built" >&2; exit 1; }
"$bin" run --help >/dev/null 2>&1 || { echo "web_load: $bin has no run command yet" >&2; exit 1; }

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }

one_run() {  # $1 = label, $2 = with browser (0/1)
  local port; port=$(free_port)
  local log; log=$(mktemp)
  "$bin" run --device virtual --scenario aortic-arch --duration "$secs" \
    --listen "127.0.0.1:$port" --web-dir "$build/web-dist" >"$log" 2>&1 &
  local pid=$!
  for _ in $(seq 100); do curl -sf "http://127.0.0.1:$port/api/stats" >/dev/null 2>&1 && break; sleep 0.1; done
  if [ "$2" = 1 ]; then
    AF_WEB_NODE_MODULES=$nm node "$here/tests/web/browser_client.mjs" "http://127.0.0.1:$port/" \
      "$((secs - 2))" >/dev/null 2>&1 &
  fi
  sleep "$(echo "$secs - 1" | bc)"
  local state stats
  state=$(curl -sf "http://127.0.0.1:$port/api/state" || echo '{}')
  stats=$(curl -sf "http://127.0.0.1:$port/api/stats" || echo '{}')
  wait "$pid" || true
  wait || true
  python3 - "$1" "$state" "$stats" <<'PY'
import json, sys
label, state, stats = sys.argv[1], json.loads(sys.argv[2] or '{}'), json.loads(sys.argv[3] or '{}')
t = state.get('telemetry', {})
us = lambda k: f"{1e6 * t[k]:8.1f}" if isinstance(t.get(k), (int, float)) else '       -'
print(f"{label:<18} ticks {t.get('ticks', '-'):>7}  period p50 {us('period_p50')} p99 {us('period_p99')} "
      f"p99.9 {us('period_p999')} max {us('period_max')} us | compute p50 {us('compute_p50')} "
      f"p99 {us('compute_p99')} p99.9 {us('compute_p999')} max {us('compute_max')} us | "
      f"overruns {t.get('overruns', '-')} | ws clients {stats.get('clients', '-')}, "
      f"state frames sent {stats.get('state_frames_sent', '-')}")
PY
  echo "  angioforce run output:"; sed 's/^/    /' "$log" | tail -n 12
  rm -f "$log"
}

one_run "no client" 0
one_run "browser connected" 1
