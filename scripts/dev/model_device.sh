#!/usr/bin/env bash
# Usage (device run, carry [".dev"]): bash scripts/dev/model_device.sh
# Runs the model module's long validations in parallel on a many-core machine (each job is
# single-threaded): Table 2 calibrations at reduced scale (binder, UHPC), uhpc loop on the RWTH
# C80 data, and the three long tests. Needs .dev/ from scripts/dev/model_bundle.sh (uhpc, loop_gen,
# shared libraries). Logs and outputs go to $OUT.
set -uo pipefail
export LD_LIBRARY_PATH="$PWD/.dev/lib:${LD_LIBRARY_PATH:-}"
export UHPC_SOURCE="$PWD"
out="${OUT:-/tmp/out}"; mkdir -p "$out"
U="$PWD/.dev/bin/uhpc"; G="$PWD/.dev/bin/loop_gen"
nproc; uname -a
mkdir -p "$out/t2"
echo '{"dims_mm": [2.4, 2.4, 4.8], "seeds": [1, 2, 3]}' > "$out/t2/pack_binder.json"
echo '{"dims_mm": [2.4, 2.4, 4.8], "aggregate_fraction": 0.35, "seeds": [1, 2, 3]}' > "$out/t2/pack_uhpc.json"
job() { local name="$1"; shift; ( s=$(date +%s); "$@" > "$out/$name.log" 2>&1; rc=$?; echo "rc=$rc wall_s=$(( $(date +%s) - s ))" >> "$out/$name.log" ) & }
job t2_binder "$U" calibrate static --targets data/calibration/table2_binder.json --pack "$out/t2/pack_binder.json" \
    --free E_b,sigma_max,tau_max --max-iter 10 --out "$out/t2/binder"
job t2_uhpc "$U" calibrate static --targets data/calibration/table2_uhpc.json --pack "$out/t2/pack_uhpc.json" \
    --free E_b,sigma_max,tau_max --max-iter 10 --out "$out/t2/uhpc"
job t2_binder_small "$U" calibrate static --targets data/calibration/table2_binder.json --pack "$out/t2/pack_binder.json" \
    --params data/model/small_specimen_params.json --free E_b,tau_max --max-iter 10 --out "$out/t2/binder_small"
job rwth bash bench/loop_rwth.sh "$PWD/.dev" "$out/rwth"
job long_loop bash tests/model/cli_loop_long.sh "$U" "$G"
job long_calibrate bash tests/model/cli_calibrate_long.sh "$U"
wait
for f in "$out"/*.log; do echo "== $f"; tail -25 "$f"; done
