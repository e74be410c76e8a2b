#!/usr/bin/env bash
# uhpc loop on the RWTH high-strength concrete S-N data (test-only data, docs/data.md: ../shared/data/fatigue-rwth-confatmod,
# no licence: read in place, converted to the loop's columns in a temporary file, never copied
# into the repository). C80 constant-amplitude tests: 12 cylinders, S_min = 0.2, S_max 0.85 and
# 0.75. No clinker ratios (column left empty), one material (C80 contains aggregate: "uhpc"), a
# global log-life offset because the runs are reduced-scale (--offset). The simulation-model
# baseline (--model) is in OUT_DIR/model/, the statistical loop beside it in OUT_DIR.
# usage: bench/loop_rwth.sh BUILD_DIR OUT_DIR [extra uhpc loop options]
set -euo pipefail
B="${1:?build dir}"; OUT="${2:?out dir}"; shift 2
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SRC="$ROOT/../shared/data/fatigue-rwth-confatmod/c80_constant_amplitude_sn.csv"
[ -r "$SRC" ] || { echo "SKIP: $SRC not present"; exit 0; }
T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
awk -F, 'NR == 1 { print "specimen,material,clinker_ratio,s_max,s_min,cycles_to_failure"; next }
         { print $1 ",uhpc,," $4 "," $3 "," $5 }' "$SRC" > "$T/c80.csv"
UHPC_SOURCE="$ROOT" "$B/tools/uhpc" loop "$T/c80.csv" --out "$OUT" --model --offset "$@"
