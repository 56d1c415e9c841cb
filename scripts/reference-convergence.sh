#!/usr/bin/env bash
# Convergence of the MuJoCo reference on the paper's bend experiment (docs/reference-engine.md
# "Convergence"): the training trajectory at several chain resolutions and time steps, compared
# on the finest run's time base (`angioforce reference-compare`), with one SVG per force.
#
#   scripts/reference-convergence.sh [SEGMENTS...]   (default: 30 60 120)
#
# Environment: BIN (default build/bin/angioforce), OUT (default out/convergence), JOBS (parallel
# runs, default 2), DT_FINE (the finer time step, default 0.0005 s, run at the first SEGMENTS).
# Writes $OUT/ref-N<segments>-dt<dt>.csv, $OUT/compare.md and $OUT/compare-*.svg.
set -euo pipefail

cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin/angioforce}
OUT=${OUT:-out/convergence}
JOBS=${JOBS:-2}
DT_FINE=${DT_FINE:-0.0005}
TRAJ=scenarios/trajectories/bend-constant-5mm_s.csv
SEGMENTS=("$@")
[[ ${#SEGMENTS[@]} -gt 0 ]] || SEGMENTS=(30 60 120)
mkdir -p "$OUT"

runs=()
for n in "${SEGMENTS[@]}"; do runs+=("$n 0.001"); done
runs+=("${SEGMENTS[0]} $DT_FINE")

run_one() {
  local n=$1 dt=$2 f="$OUT/ref-N$1-dt$2.csv"
  if [[ -s "$f" ]]; then echo "== have $f"; return; fi
  echo "== reference N=$n dt=$dt"
  "$BIN" reference --scenario bend --trajectory "$TRAJ" --segments "$n" --set "sim.dt_s=$dt" \
    --out "$f" 2>&1 | tail -1
}
export -f run_one
export BIN OUT TRAJ
printf '%s\n' "${runs[@]}" | xargs -P "$JOBS" -L 1 bash -c 'run_one $0 $1'

# compare the chains at dt = 1 ms on the finest chain's time base, then the two time steps at
# the first chain on the finer one's
traces=() labels=()
for n in "${SEGMENTS[@]}"; do traces+=("$OUT/ref-N$n-dt0.001.csv"); labels+=("N=$n"); done
IFS=,
echo "## segments (dt = 1 ms; base: the last)" | tee "$OUT/compare.md"
"$BIN" reference-compare --traces "${traces[*]}" --labels "${labels[*]}" --svg-dir "$OUT/segments" \
  | tee -a "$OUT/compare.md"
echo "## time step (N = ${SEGMENTS[0]}; base: dt = $DT_FINE s)" | tee -a "$OUT/compare.md"
"$BIN" reference-compare --traces "$OUT/ref-N${SEGMENTS[0]}-dt0.001.csv,$OUT/ref-N${SEGMENTS[0]}-dt$DT_FINE.csv" \
  --labels "dt=1 ms,dt=$DT_FINE s" --svg-dir "$OUT/timestep" | tee -a "$OUT/compare.md"
