#!/usr/bin/env bash
# NaN, infinities and absurd numbers on the command line and in run parameters: exit 2 with the
# option (or key), the value and the range, and no output. Before these checks, `scene lattice
# --specimen prism:inf,1,1` wrote 0 particles with exit 0, `--sigma 1e308`, `--bandpass 3:1e308`
# and `--memory-budget 1e308` reached undefined float-to-integer casts, `--synthetic --noise nan`
# wrote an all-zero image, dt = 1e-320 or platen_speed = 1e-300 never ended, and threads = 1024
# on 2 cores was accepted.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
refused() { # name, expected text, command...
    local name="$1" want="$2"; shift 2
    timeout 60 "$@" >"$T/out" 2>"$T/err"; local rc=$?  # a hang (the old dt 1e-320) fails
    check "$name: exit 2 (got $rc)" '[ $rc -eq 2 ]'
    check "$name: message" 'grep -qF -- "$want" "$T/err"'
    check "$name: no output" '[ -z "$(ls -A "$T/o" 2>/dev/null)" ]'
}
mkdir -p "$T/o"
"$UHPC" scene lattice --out "$T/s.h5" --specimen prism:0.96,0.96,1.92 --particle-diameter 0.48 --quiet
"$UHPC" segment --synthetic "$T/img.tif" --size 64x64 --quiet >/dev/null
refused "prism:inf" 'all edges must be > 0 .. 1e6 mm' "$UHPC" scene lattice --out "$T/o/x.h5" --specimen prism:inf,1,1
refused "cylinder:nan" 'diameter and height must be > 0' "$UHPC" scene lattice --out "$T/o/x.h5" --specimen cylinder:nan,1
refused "--particle-diameter nan" '--particle-diameter: "nan" is not a finite number' "$UHPC" scene lattice --out "$T/o/x.h5" --specimen prism:1,1,1 --particle-diameter nan
refused "--bond-ratio 2" '--bond-ratio: 2 is out of range: expected > 0 .. 1' "$UHPC" scene lattice --out "$T/o/x.h5" --specimen prism:1,1,1 --bond-ratio 2
refused "--sigma 1e308" '--sigma: 1e308 is out of range: expected > 0 .. 65535 grey levels' "$UHPC" segment "$T/img.tif" --out "$T/o/seg" --sigma 1e308
refused "--sigma inf" '--sigma: "inf" is not a finite number' "$UHPC" segment "$T/img.tif" --out "$T/o/seg" --sigma inf
refused "--bandpass 3:1e308" 'LARGE <= 1e6 px' "$UHPC" segment "$T/img.tif" --out "$T/o/seg" --bandpass 3:1e308
refused "--bandpass nan:9" 'expected SMALL:LARGE' "$UHPC" segment "$T/img.tif" --out "$T/o/seg" --bandpass nan:9
refused "--memory-budget 1e308" 'at most 1 EiB' "$UHPC" segment "$T/img.tif" --out "$T/o/seg" --memory-budget 1e308
refused "--noise nan" '--noise: "nan" is not a finite number' "$UHPC" segment --synthetic "$T/o/syn.tif" --noise nan
refused "--noise 1e9" '--noise: 1e9 is out of range' "$UHPC" segment --synthetic "$T/o/syn.tif" --noise 1e9
refused "--size huge" 'expected 16 .. 65536 pixels a side' "$UHPC" segment --synthetic "$T/o/syn.tif" --size 1000000x1000000
refused "--seed overflow" '--seed: "99999999999999999999999" is too large' "$UHPC" segment --synthetic "$T/o/syn.tif" --seed 99999999999999999999999
many=$(( $(nproc) * 4 ))
refused "--threads beyond cores" "threads on a machine with" "$UHPC" segment "$T/img.tif" --out "$T/o/seg" --threads $many
UHPC_FORCE_THREADS=1 "$UHPC" segment "$T/img.tif" --out "$T/seg_forced" --threads $many --quiet; rc=$?
check "--threads beyond cores with UHPC_FORCE_THREADS=1 runs" '[ $rc -eq 0 ]'
run_refused() { # name, json, expected text
    echo "$2" > "$T/p.json"
    refused "$1" "$3" "$UHPC" run "$T/s.h5" --out "$T/o/r.h5" --params "$T/p.json"
}
run_refused "dt 1e-320" '{"dt": 1e-320}' 'key "dt" = 9.99989e-321 is out of range: expected 0 (estimate) or 1e-15 .. 1 s'
run_refused "platen_speed 1e-300" '{"static": {"platen_speed": 1e-300}}' 'key "static.platen_speed" = 1e-300 is out of range: expected 1e-06 .. 1000 m/s'
run_refused "max_steps 1e15" '{"static": {"max_steps": 1e15}}' 'key "static.max_steps" = 1e+15 is out of range'
run_refused "threads 1024" '{"threads": 1024}' 'key "threads" = 1024 is more than the machine'
run_refused "output_every 2^40" '{"output": {"output_every": 1099511627776}}' 'key "output.output_every" = 1.09951e+12 is out of range'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
