#!/usr/bin/env bash
# The seven-set blind check of uhpc loop with the simulation-model baseline (docs/loop.md, "Blind
# checks"): the seed-2 sets covariate, within_material, interaction, threshold, runouts (one
# hidden effect each), null and null_hard (none), written by test_sn_blind, each run through
# `uhpc loop --model` with the reduced design (delta 1.5, 2.5, 3.5), no interpolation check and
# one run cache shared by the seven (OUT_DIR/cache, emptied first: every distinct run is made
# once). Run from OUT_DIR, not from the source tree. Prints per set the exit status, the wall
# time and the model baseline's line (runs made, their seconds, runs from the cache), then the
# total wall and CPU time of the seven.
# usage: bench/loop_blind7.sh BUILD_DIR OUT_DIR [extra uhpc loop options, e.g. --jobs 1]
set -euo pipefail
B="$(cd "${1:?build dir}" && pwd)"; OUT="${2:?out dir}"; shift 2
rm -rf "$OUT"; mkdir -p "$OUT/sets"; OUT="$(cd "$OUT" && pwd)"
UHPC_TMP="$OUT/sets" "$B/tests/test_sn_blind" > "$OUT/sets.log" 2>&1
cd "$OUT"
uptime
seven() {
  for s in covariate within_material interaction threshold runouts null null_hard; do
    t0=$(date +%s.%N); rc=0
    "$B/tools/uhpc" loop "$OUT/sets/blind_${s}_2.csv" --out "$OUT/$s" --model \
      --delta-levels 1.5,2.5,3.5 --check 0 --run-cache "$OUT/cache" "$@" > "$OUT/$s.log" 2>&1 || rc=$?
    printf '%-16s exit %d, %6.1f s; %s\n' "$s" "$rc" "$(echo "$(date +%s.%N) - $t0" | bc)" \
      "$(grep '^model baseline: rmse' "$OUT/$s.log" || true)"
  done
}
time seven "$@"
uptime
