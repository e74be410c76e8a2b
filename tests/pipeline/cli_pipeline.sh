#!/usr/bin/env bash
# The example chain at reduced size: report exists with its sections; a second run does nothing
# and says so; changing one parameter re-runs only the affected stages; a broken input in stage 3
# (pack) stops the chain and leaves stages 1-2 reusable; on a terminal a status line moves while a
# stage runs.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
mkdir -p "$T/cfg/img"
i=0
for spec in "U1 uhpc 0.02,0.30,0.06 300" "U2 uhpc 0.02,0.30,0.10 700" "U3 uhpc 0.02,0.30,0.14 1500" \
            "B1 binder 0.02,0.02,0.07 900" "B2 binder 0.02,0.02,0.10 1500" "B3 binder 0.02,0.02,0.13 2600"; do
    set -- $spec
    i=$((i+1))
    "$UHPC" segment --synthetic "$T/cfg/img/$1.tif" --size 192x192 --fractions "$3" --seed $i --quiet
    echo "$1,$2,img/$1.tif,$4,0" >> "$T/cfg/rows.csv"
done
# U3 is a tile set (3x3 serpentine, 20 % overlap): the pipeline stitches it first
mkdir -p "$T/cfg/tiles/U3"
"$(dirname "$UHPC")/../tests/stitch_mktiles" "$T/cfg/tiles/U3" 3 3 160 0.2 snake-row 6 4 9 > /dev/null 2>&1
sed -i 's#img/U3.tif#tiles/U3#' "$T/cfg/rows.csv"
{ echo "specimen,material,image,cycles_to_failure,runout"; cat "$T/cfg/rows.csv"; } > "$T/cfg/specimens.csv"
cp "$SRC/data/example/mapping.json" "$T/cfg/mapping.json"
params() { cat > "$T/cfg/params.json" <<J
{"damping": 0.3, "dt_safety": 0.4,
 "bond": {"binder": {"sigma_yield": 6e6, "sigma_max": 60e6, "ratio_sigma_fat": 0.7},
          "itz": {"sigma_yield": 6e6, "sigma_max": 60e6, "ratio_sigma_fat": 0.7}},
 "fatigue": {"reference_strength_pa": 300e6, "cycle_period_s": 1.0e-5, "max_cycles": $1},
 "output": {"output_every": 100, "checkpoint_every": 0}}
J
}
params 2
write_cfg() { cat > "$T/cfg/pipeline.json" <<J
{"format": "uhpc-pipeline", "format_version": 1, "name": "t", "specimens": "specimens.csv",
 "stitch": {"grid": "3x3", "order": "snake-row", "overlap": 0.2},
 "segment": {"sigma": 20, "bandpass": "3:500", "device": "cpu"},
 "damage_map": {"mapping": "mapping.json"},
 "pack": {"meshes": "$1", "specimen": "cylinder:4,5", "particle_diameter": 0.6,
          "grading": "sieve:0.9,1.4", "aggregate_fraction": 0.15, "packing_density": 0.55, "seed": 3},
 "run": {"protocol": "fatigue", "params": "params.json", "device": "cpu"}}
J
}
write_cfg "$SRC/data/grains"
OUT="$T/out"
"$UHPC" pipeline "$T/cfg/pipeline.json" --out "$T/bad" --threads 0 > /dev/null 2> "$T/e0"; rc=$?
check "--threads 0: exit 2, nothing written" '[ $rc -eq 2 ] && grep -q "threads" "$T/e0" && [ ! -e "$T/bad" ]'
"$UHPC" pipeline "$T/cfg/pipeline.json" --out "$OUT" --threads 1 > "$T/o1" 2> "$T/e1"; rc=$?
check "first run ok" '[ $rc -eq 0 ]' || cat "$T/e1"
# --threads reaches the stages (segment.json records the threads it ran with)
check "--threads 1 reaches the segment stage" 'grep -q "\"threads\": 1\b" $(find "$OUT/segment" -name segment.json | head -1)'
check "report written" '[ -s "$OUT/report/run.html" ] && [ -s "$OUT/correlation/correlation.html" ]'
check "report sections" 'grep -qi "hysteresis" "$OUT/report/run.html" && grep -qi "clinker" "$OUT/correlation/correlation.html"'
check "prints where the report is" 'grep -q "report: .*run.html" "$T/o1"'
check "clinker ratios joined" '[ $(grep -c "^[UB][0-9],.*,0\.[0-9]" "$OUT/correlation/specimens.csv") -eq 6 ]'
check "tile set stitched" '[ -s "$OUT/stitch/U3/mosaic.tif" ] && [ -s "$OUT/stitch/U3.tif" ] && grep -q "stitch.*tiles/U3" "$OUT/stitch/log.txt"'
check "stage logs" '[ -s "$OUT/pack/log.txt" ] && grep -q "uhpc pack\|pack --meshes" "$OUT/pack/log.txt"'
check "stage logs hold the stage output" 'grep -q "uhpc run: .* particles, .* bonds" "$OUT/run/log.txt"'
check "per-stage line: time and key result" 'grep -q "^uhpc pipeline: segment *[0-9.]* s  clinker ratio x: U1 0\.[0-9]* U2 0\." "$T/e1" && grep -q "^uhpc pipeline: pack *[0-9.]* s  [0-9]* particles, [0-9]* bonds" "$T/e1" && grep -q "^uhpc pipeline: damage_map .*delta_n binder [0-9.]*" "$T/e1" && grep -q "^uhpc pipeline: run *[0-9.]* s  \(failed: N_f = [0-9]*\|runout after 2 cycles\)" "$T/e1" && grep -q "^uhpc pipeline: correlation .*uhpc: n = 3, slope" "$T/e1"'
check "stage warnings forwarded" 'grep -q "^uhpc pipeline: run .*warning: fatigue: the cycle period" "$T/e1"'
check "summary table on stdout" 'grep -q "^stage *status *seconds *result" "$T/o1" && [ $(grep -c "^[a-z_]* *ran *[0-9.]*" "$T/o1") -eq 7 ]'
check "no stage output on the terminal without --verbose" '! grep -q "^uhpc run: " "$T/e1"'
"$UHPC" pipeline "$T/cfg/pipeline.json" --out "$OUT" --force report --verbose > "$T/o1v" 2> "$T/e1v"; rc=$?
check "--verbose shows the stage's own output" '[ $rc -eq 0 ] && grep -q "^uhpc pipeline: stage report running" "$T/e1v" && grep -q "^uhpc pipeline: report *[0-9.]* s" "$T/e1v" && grep -q "warning: runout\|warning:" "$T/e1v"'
"$UHPC" pipeline "$T/cfg/pipeline.json" --out "$OUT" --json > "$T/j2" 2> "$T/e2"; rc=$?
check "second run ok" '[ $rc -eq 0 ]'
check "second run does nothing" '[ $(grep -c "^uhpc pipeline: [a-z_]* *cached " "$T/e2") -eq 7 ] && ! grep -q "\"ran\"" "$T/j2"'
# on a terminal (script(1) gives one) a status line per running stage, drawn at its start and
# redrawn every second, erased before the stage's own line
if command -v script > /dev/null; then
    script -qec "'$UHPC' pipeline '$T/cfg/pipeline.json' --out '$OUT' --force run" "$T/tty" \
        > /dev/null 2>&1; rc=$?
    check "terminal: a status line while the run stage runs, erased by the stage's line" \
        '[ $rc -eq 0 ] && cat -v "$T/tty" | grep -q "\^M\^\[\[Kuhpc pipeline: run  *[0-9]* s  .*\^M\^\[\[Kuhpc pipeline: run  *[0-9.]* s  "'
else
    echo "note: no script(1) here; the terminal status line is not checked"
fi
params 3
"$UHPC" pipeline "$T/cfg/pipeline.json" --out "$OUT" --json > "$T/j3" 2> "$T/e3"; rc=$?
check "param change ok" '[ $rc -eq 0 ]'
check "only run and report re-ran" 'grep -q "pipeline: segment *cached" "$T/e3" && grep -q "pipeline: pack *cached" "$T/e3" && grep -q "pipeline: damage_map *cached" "$T/e3" && grep -q "pipeline: run *[0-9.]* s " "$T/e3" && grep -q "pipeline: report *[0-9.]* s " "$T/e3"'
write_cfg "$T/no-such-meshes"
"$UHPC" pipeline "$T/cfg/pipeline.json" --out "$OUT" > "$T/o4" 2> "$T/e4"; rc=$?
check "broken pack input exit 2" '[ $rc -eq 2 ] && grep -q "stage pack failed" "$T/e4"'
check "stages 1-2 reused" 'grep -q "pipeline: segment *cached" "$T/e4" && grep -q "pipeline: correlation *cached" "$T/e4"'
check "table of the stages reached on a failure" 'grep -q "^correlation *cached" "$T/o4" && grep -q "^pack *failed" "$T/o4"'
check "failed stage not marked done" '[ ! -e "$OUT/pack/.uhpc-stage.json" ]'
echo '{"specimens": "specimens.csv", "bogus": 1}' > "$T/cfg/bad.json"
"$UHPC" pipeline "$T/cfg/bad.json" --out "$T/out2" 2> "$T/e5"; rc=$?
check "unknown field exit 2" '[ $rc -eq 2 ] && grep -q "unknown key \"bogus\"" "$T/e5"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
