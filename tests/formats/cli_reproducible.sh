#!/usr/bin/env bash
# Identical inputs give byte-identical files: a packed scene and a static lattice run, each made
# twice with the same command line (same paths: the first outputs are moved away), more than a
# second apart (HDF5 object timestamps have one-second resolution), compared by SHA-256.
# The results' only clock reading, /summary wall_seconds, is off (output.record_wall_time).
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-.}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); return 1; fi; }
echo '{"damping": 0.2, "static": {"platen_speed": 0.5, "max_strain": 0.002}, "output": {"output_every": 50, "record_wall_time": false}}' > "$T/p.json"
mkdir -p "$T/d"
for k in 1 2; do
    "$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$SRC/data/grains" \
        --out "$T/d/s.h5" --quiet --seed 5 --clinker const:0.4 >/dev/null || echo "FAIL: pack $k"
    "$UHPC" scene lattice --out "$T/d/l.h5" --specimen prism:0.96,0.96,1.92 --particle-diameter 0.48 --quiet
    "$UHPC" run "$T/d/l.h5" --out "$T/d/r.h5" --params "$T/p.json" --quiet || echo "FAIL: run $k"
    (cd "$T/d" && sha256sum s.h5 s.xmf l.h5 r.h5 r.xmf) > "$T/sha$k"
    mkdir "$T/run$k" && mv "$T/d"/* "$T/run$k/"
    [ $k = 1 ] && sleep 1.2
done
check "five files hashed" '[ "$(wc -l < "$T/sha1")" = 5 ]'
check "identical SHA-256" 'cmp -s "$T/sha1" "$T/sha2"' || diff "$T/sha1" "$T/sha2"
check "wall_seconds NaN" 'h5dump -a /summary/wall_seconds "$T/run1/r.h5" | grep -qi nan'
# with the clock reading on, the results differ only there
echo '{"damping": 0.2, "static": {"platen_speed": 0.5, "max_strain": 0.002}, "output": {"output_every": 50}}' > "$T/p.json"
"$UHPC" run "$T/run1/l.h5" --out "$T/w.h5" --params "$T/p.json" --quiet
w=$(h5dump -a /summary/wall_seconds "$T/w.h5" | grep -A1 "DATA {" | tail -1 | sed 's/.*: //')
check "wall_seconds measured by default ($w)" 'awk -v w="$w" "BEGIN { exit !(w > 0 && w < 60) }"'
echo "cli_reproducible: $pass passed, $fail failed"
[ $fail -eq 0 ]
