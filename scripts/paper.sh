#!/usr/bin/env bash
# The paper's experiment (issue 4 part 5; docs/calibration.md "The paper's experiment"):
# MuJoCo reference traces of the `bend` scenario for three trajectories, calibration of the
# fusion weights on the constant-speed push (the paper's run, wall contact ~6-18 s), validation
# on a different speed and on a push-pull, and the report.
#
#   scripts/paper.sh [--set key.path=value ...]   (passed to both reference and calibrate)
#
# Environment: BIN (default build/bin/angioforce), OUT (default out/paper), SEGMENTS (capsules
# of the MuJoCo chain, default 120: the converged setting that fits 15 minutes on two cores,
# docs/reference-engine.md "Convergence"), JOBS (reference runs at once, default 3), REF_ARGS (extra options for
# `reference` only). Writes $OUT/ref-*.csv, $OUT/weights.json, $OUT/report/index.html, and our
# engine's trace of each trajectory with its comparison to the reference: $OUT/ours-*.csv,
# $OUT/compare-*.md (mean |difference| of f_collision, f_friction, f_proximal) and
# $OUT/compare-*/compare-*.svg. Every number docs/calibration.md reports comes from these files.
set -euo pipefail

cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin/angioforce}
OUT=${OUT:-out/paper}
TRAJ=scenarios/trajectories
SCENARIO=bend
TRAIN=bend-constant-5mm_s
TESTS=(bend-constant-6mm_s bend-push-pull)

if [[ ! -x "$BIN" ]]; then
  echo "paper.sh: error: $BIN not found; build first (make build)" >&2
  exit 1
fi
if ! "$BIN" reference --help >/dev/null 2>&1; then
  echo "paper.sh: error: '$BIN reference' is not available in this build (MuJoCo reference" \
       "engine, docs/reference-engine.md)" >&2
  exit 1
fi
mkdir -p "$OUT"

# reference traces from the independent engine (MuJoCo), one per trajectory; each run is
# single-threaded, so they run side by side (JOBS at once)
SEGMENTS=${SEGMENTS:-120}
JOBS=${JOBS:-3}
start=$SECONDS
pids=()
for name in "$TRAIN" "${TESTS[@]}"; do
  while [[ $(jobs -rp | wc -l) -ge $JOBS ]]; do sleep 1; done
  echo "== reference: $SCENARIO, $TRAJ/$name.csv, $SEGMENTS segments"
  "$BIN" reference --scenario "$SCENARIO" --trajectory "$TRAJ/$name.csv" --segments "$SEGMENTS" \
    --out "$OUT/ref-$name.csv" ${REF_ARGS:-} "$@" &
  pids+=($!)
done
for p in "${pids[@]}"; do wait "$p"; done
echo "== references done in $((SECONDS - start)) s wall"

# calibrate on the constant-speed push, validate on the other two
test_list=""
for name in "${TESTS[@]}"; do test_list+="${test_list:+,}$OUT/ref-$name.csv"; done
echo "== calibrate: train $OUT/ref-$TRAIN.csv, test $test_list"
"$BIN" calibrate --scenario "$SCENARIO" --train "$OUT/ref-$TRAIN.csv" --test "$test_list" \
  --out "$OUT/weights.json" --report "$OUT/report" "$@"

# our engine against the reference, force by force, on each trajectory (reference-compare on the
# reference's time base: the "mean |difference|" rows of docs/calibration.md)
for name in "$TRAIN" "${TESTS[@]}"; do
  echo "== compare: ours vs reference, $TRAJ/$name.csv"
  "$BIN" simulate --scenario "$SCENARIO" --trajectory "$TRAJ/$name.csv" \
    --out "$OUT/ours-$name.csv" "$@" >/dev/null
  "$BIN" reference-compare --traces "$OUT/ours-$name.csv,$OUT/ref-$name.csv" \
    --labels "ours,reference N=$SEGMENTS" --svg-dir "$OUT/compare-$name" >"$OUT/compare-$name.md"
  cat "$OUT/compare-$name.md"
done
echo "== report: $OUT/report/index.html ($((SECONDS - start)) s wall in all)"
