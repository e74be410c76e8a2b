#!/usr/bin/env bash
# uhpc pack: a small specimen with the bundled grains; bad input -> message, exit 2, no output.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-.}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
empty() { [ -z "$(ls -A "$T/out")" ]; }
mkdir -p "$T/out"

out=$("$UHPC" pack --help); check "help has example" '[[ "$out" == *"example:"* ]]'
out=$("$UHPC" --help); check "pack listed" '[[ "$out" == *"pack"* ]]'

# small specimen (a reduced "small" preset keeps the test quick)
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$SRC/data/grains" \
    --out "$T/out/s.h5" --quiet --seed 5 --clinker const:0.4 --json > "$T/j"; rc=$?
check "small ok" '[ $rc -eq 0 ]'
check "scene written" '[ -s "$T/out/s.h5" ]'
check "xdmf written" 'grep -q "s.h5:/particles/phase" "$T/out/s.xmf"'
check "report written" 'grep -q "\"fraction_reached\"" "$T/out/s.pack.json"'
check "json on stdout" 'grep -q "\"itz\"" "$T/j"'
check "no temp files" '[ -z "$(ls -A "$T/out" | grep tmp)" ]'
"$UHPC" scene info "$T/out/s.h5" --json > "$T/info"; check "scene readable" 'grep -q "\"aggregate\": [1-9]" "$T/info"'
rm -f "$T/out"/*
# --threads: the same scene with one thread; a bad count refused
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$SRC/data/grains" \
    --out "$T/out/s1.h5" --quiet --seed 5 --clinker const:0.4 --threads 1 --json > "$T/j1"; rc=$?
check "--threads 1 ok, same counts" '[ $rc -eq 0 ] && [ "$(grep -o "\"total\": [0-9]*" "$T/j")" = "$(grep -o "\"total\": [0-9]*" "$T/j1")" ]'
"$UHPC" pack --preset small --meshes "$SRC/data/grains" --out "$T/out/s2.h5" --threads 0 2>"$T/err"; rc=$?
check "--threads 0 exit 2" '[ $rc -eq 2 ] && grep -q -- "--threads" "$T/err" && [ ! -e "$T/out/s2.h5" ]'
rm -f "$T/out"/*

# bad meshes: open, NaN; missing directory; impossible fraction; bad option values
printf 'OFF\n4 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n' > "$T/open.off"
"$UHPC" pack --meshes "$T/open.off" --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "open mesh exit 2" '[ $rc -eq 2 ]'
check "open mesh message" 'grep -q "uhpc pack: error: .*open.off: mesh is open" "$T/err"'
check "open mesh no output" 'empty'
# binary STL of a tetrahedron with a NaN in facet 2 (little-endian float32: 1.0 = 00 00 80 3f)
z='\x00\x00\x00\x00'; o='\x00\x00\x80\x3f'; nan='\x00\x00\xc0\x7f'
{ printf '%080d' 0 | tr 0 '\000'; printf '\x04\x00\x00\x00'
  facet() { printf "$z$z$z"; printf "$1$2$3$4$5$6$7$8$9"; printf '\x00\x00'; }
  facet $z $z $z $o $z $z $z $o $z
  facet $z $z $z $z $z $o $o $z $z
  facet $z $z $z $z $nan $z $z $z $o
  facet $o $z $z $z $z $o $z $o $z; } > "$T/nan.stl"
"$UHPC" pack --meshes "$T/nan.stl" --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "NaN mesh exit 2" '[ $rc -eq 2 ]'
check "NaN mesh message" 'grep -q "nan.stl: facet 2 has a non-finite coordinate" "$T/err"'
check "NaN mesh no output" 'empty'
# two disjoint tetrahedra in one file: two shells, refused naming the count
printf 'OFF\n8 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 4 6 5\n3 4 5 7\n3 4 7 6\n3 5 6 7\n' > "$T/two.off"
"$UHPC" pack --meshes "$T/two.off" --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "two shells exit 2" '[ $rc -eq 2 ]'
check "two shells message" 'grep -q "two.off: mesh has 2 shells .*--split-shells" "$T/err"'
check "two shells no output" 'empty'
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.2 --meshes "$T/two.off" --split-shells \
    --out "$T/out/t.h5" --quiet 2>"$T/err"; rc=$?
check "--split-shells: each shell a grain" '[ $rc -eq 0 ] && tr -d " \n" < "$T/out/t.pack.json" | grep -q "\"shell\":\[2,2\]"'
rm -f "$T/out"/*
# a binary STL cut short: its size disagrees with the triangle count in its header
head -c $((84 + 50 * 3 + 20)) "$T/nan.stl" > "$T/short.stl"
"$UHPC" pack --meshes "$T/short.stl" --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "short STL exit 2" '[ $rc -eq 2 ]'
check "short STL message" 'grep -q "short.stl: binary STL declares 4 triangles (284 bytes) but the file has 254 bytes (truncated)" "$T/err"'
check "short STL no output" 'empty'
"$UHPC" pack --meshes "$T/nosuch" --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "missing meshes exit 2" '[ $rc -eq 2 ] && grep -q "nosuch: no such file" "$T/err" && empty'
"$UHPC" pack --meshes "$SRC/data/grains" --specimen cylinder:6,8 --aggregate-fraction 0.65 --restarts 1 \
    --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "impossible fraction exit 2" '[ $rc -eq 2 ]'
check "impossible fraction message" 'grep -q "reached a volume fraction of only .* in each of 2 attempts" "$T/err"'
check "impossible fraction no output" 'empty'
# grading drift: table4's grains from one mesh, seed 2, no restart: failed grains made up by the
# finest move the grading beyond the tolerance; refused, then accepted with a warning
one="$SRC/data/grains/MA118C-5-fine-anm-00019.stl"
"$UHPC" pack --preset table4 --meshes "$one" --aggregate-fraction 0.31 --seed 2 --restarts 0 \
    --out "$T/out/d.h5" --quiet 2>"$T/err"; rc=$?
check "grading drift exit 2" '[ $rc -eq 2 ] && grep -q "deviate from the requested grading by KS .*--allow-grading-drift" "$T/err" && empty'
"$UHPC" pack --preset table4 --meshes "$one" --aggregate-fraction 0.31 --seed 2 --restarts 0 \
    --allow-grading-drift --out "$T/out/d.h5" --quiet 2>"$T/err"; rc=$?
check "--allow-grading-drift: written, warned" '[ $rc -eq 0 ] && grep -q "warning: the placed grains deviate from the requested grading" "$T/err" && grep -q "\"grading_drift_allowed\": true" "$T/out/d.pack.json"'
rm -f "$T/out"/*
"$UHPC" pack --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "no meshes exit 2" '[ $rc -eq 2 ] && grep -q "needs grain meshes" "$T/err" && empty'
"$UHPC" pack --aggregate-fraction 0 --specimen cylinder:4,4 --packing-density 0.7 --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "bad density exit 2" '[ $rc -eq 2 ] && grep -q "packing density" "$T/err" && empty'
"$UHPC" pack --aggregate-fraction 0 --out "$T/nodir/x.h5" --quiet 2>"$T/err"; rc=$?
check "missing out dir exit 2" '[ $rc -eq 2 ] && grep -q "does not exist" "$T/err" && [ ! -e "$T/nodir" ]'
"$UHPC" pack --meshes "$SRC/data/grains" --clinker image:"$T/none.tif" --specimen cylinder:6,8 \
    --aggregate-fraction 0.2 --out "$T/out/x.h5" --quiet 2>"$T/err"; rc=$?
check "missing label image exit 2" '[ $rc -eq 2 ] && grep -q "none.tif: no such file" "$T/err" && empty'
"$UHPC" pack --mesh-units km --out "$T/out/x.h5" 2>"$T/err"; rc=$?
check "bad units exit 2" '[ $rc -eq 2 ] && grep -q "expected m, mm or um" "$T/err"'
"$UHPC" pack --preset small --meshes "$SRC/data/grains" --order hilbert --out "$T/out/o.h5" --quiet 2>"$T/err"; rc=$?
check "bad --order exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--order hilbert: expected morton or cell" "$T/err" && [ ! -e "$T/out/o.h5" ]'
# --surface: cut written to the report with the aggregate profile; a bad value refused
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$SRC/data/grains" \
    --surface cut --out "$T/out/c.h5" --quiet 2>"$T/err"; rc=$?
check "--surface cut ok" '[ $rc -eq 0 ] && grep -q "\"surface\": \"cut\"" "$T/out/c.pack.json" && grep -q "\"outer_aggregate_share\"" "$T/out/c.pack.json"'
rm -f "$T/out"/*
"$UHPC" pack --preset small --meshes "$SRC/data/grains" --surface sawn --out "$T/out/c.h5" --quiet 2>"$T/err"; rc=$?
check "bad --surface exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--surface sawn: expected cast or cut" "$T/err" && empty'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
