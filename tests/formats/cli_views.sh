#!/usr/bin/env bash
# The XDMF views opened by the real readers: meshio (Debian python3-meshio, python3-h5py) reads
# the scene and results views, every field compared with the HDF5 data; ParaView (pvbatch under
# xvfb-run) opens the results view with its default reader and renders the last time step
# coloured by stress_zz, checked not blank and showing the specimen's silhouette; all three of
# ParaView's XDMF readers read back every count, cell and array of every time step.
# A missing reader skips (77), unless UHPC_REQUIRE_VIEWERS=1 (CI), then fails.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-.}"; HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PY=/usr/bin/python3 # Debian's python3-meshio is installed for the system interpreter
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); return 1; fi; }
missing=""
"$PY" -c "import meshio, h5py" 2>/dev/null || missing="$missing python3-meshio/python3-h5py"
command -v pvbatch >/dev/null || missing="$missing paraview/python3-paraview (pvbatch)"
command -v xvfb-run >/dev/null || missing="$missing xvfb (xvfb-run)"
if [ -n "$missing" ]; then
    echo "cli_views: missing:$missing"
    [ "${UHPC_REQUIRE_VIEWERS:-0}" = 1 ] && exit 1
    echo "cli_views: skipped (set UHPC_REQUIRE_VIEWERS=1 to make this a failure)"; exit 77
fi
mkdir -p "$T/sub"
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$SRC/data/grains" \
    --out "$T/sub/s.h5" --quiet --seed 5 --clinker const:0.4 >/dev/null
"$UHPC" scene lattice --out "$T/l.h5" --specimen prism:2.4,2.4,4.8 --particle-diameter 0.48 --quiet
echo '{"damping": 0.2, "static": {"platen_speed": 0.5, "max_strain": 0.002}, "output": {"output_every": 50}}' > "$T/p.json"
"$UHPC" run "$T/l.h5" --out "$T/sub/r.h5" --params "$T/p.json" --quiet; rc=$?
check "run ok, one results view" '[ $rc -eq 0 ] && [ -f "$T/sub/r.xmf" ] && [ -z "$(ls "$T/sub" | grep "r_.*xmf")" ]'
# meshio, from another working directory than the files' (the HDF5 names are relative)
(cd / && "$PY" "$HERE/check_meshio.py" scene "$T/sub/s.xmf" "$T/sub/s.h5") >"$T/ms" 2>&1; rc=$?
check "meshio scene matches HDF5" '[ $rc -eq 0 ]' || cat "$T/ms"
np=$(h5dump -d /particles/radius -H "$T/sub/s.h5" | grep -o "( [0-9]* )" | head -1 | tr -dc 0-9)
check "meshio scene: $np points, fields" 'grep -q "^points $np " "$T/ms" && grep -q "point_data clinker_ratio grain phase radius cell_data bond_d_init bond_type" "$T/ms"'
(cd / && "$PY" "$HERE/check_meshio.py" results "$T/sub/r.xmf" "$T/sub/r.h5") >"$T/mr" 2>&1; rc=$?
check "meshio results match HDF5" '[ $rc -eq 0 ]' || cat "$T/mr"
check "meshio results: 250 points, 1 step" 'grep -q "^points 250 cells 875 steps 1" "$T/mr"'
check "meshio results: fields" 'grep -q "point_data clinker_ratio grain phase radius stress_tensor stress_zz cell_data bond_broken bond_diameter bond_fatigue_events bond_type" "$T/mr"'
# ParaView's default reader for .xmf; opened as sub/r.xmf from $T (a path relative to the cwd)
# xvfb-run -a can lose the race for a display number to another X server starting: one retry
for try in 1 2; do
    (cd "$T" && timeout 240 xvfb-run -a -s "-screen 0 640x480x24" pvbatch "$HERE/pv_render.py" \
        sub/r.xmf stress_zz "$T/r.png") >"$T/pv" 2>&1; rc=$?
    [ $rc -eq 0 ] && break
    echo "cli_views: pvbatch attempt $try exit $rc:"; grep -v "^ *[0-9]* *0x" "$T/pv" | tail -8
done
check "pvbatch ok" '[ $rc -eq 0 ] && [ -s "$T/r.png" ]' 
check "default reader Xdmf3ReaderS" 'grep -q "^reader Xdmf3ReaderS" "$T/pv"'
check "paraview: 250 points, 875 cells" 'grep -q "^points 250" "$T/pv" && grep -q "^cells 875" "$T/pv"'
check "paraview: point fields" 'grep -q "^point_arrays clinker_ratio grain phase radius stress_tensor stress_zz" "$T/pv"'
check "paraview: cell fields" 'grep -q "^cell_arrays bond_broken bond_diameter bond_fatigue_events bond_type" "$T/pv"'
t=$("$PY" -c "import h5py,sys; print('%.17g' % h5py.File(sys.argv[1])['snapshots/static_peak'].attrs['time_s'])" "$T/sub/r.h5")
check "paraview: time value = time_s ($t)" 'grep -q "^times $t\$" "$T/pv"'
check "paraview: stress_zz range negative (compression)" 'awk "/^range/ { exit !(\$2 < 0 && \$3 < 0 && \$2 < \$3) }" "$T/pv"'
# not blank: grey-level variance; the side view of a 2.4 x 4.8 prism is twice as tall as wide
check "render not blank" 'awk "/^variance/ { exit !(\$2 > 1000) }" "$T/pv"'
check "render shows the silhouette (h/w 1.7..2.3)" 'awk "/^silhouette/ { exit !(\$3 > 0 && \$2 / \$3 > 1.7 && \$2 / \$3 < 2.3) }" "$T/pv"'
# a fatigue run: one time step per snapshot, in both readers
"$UHPC" scene lattice --out "$T/f.h5" --specimen prism:0.96,0.96,1.92 --particle-diameter 0.48 --quiet
"$UHPC" run "$T/f.h5" --out "$T/sub/f.h5" --protocol fatigue --set fatigue.reference_strength_pa=3e7 \
    --set fatigue.max_cycles=5 --set damping=0.2 --quiet; rc=$?
check "fatigue run ok" '[ $rc -eq 0 ] && [ -f "$T/sub/f.xmf" ]'
ns=$(h5ls "$T/sub/f.h5/snapshots" | wc -l)
(cd / && "$PY" "$HERE/check_meshio.py" results "$T/sub/f.xmf" "$T/sub/f.h5") >"$T/mf" 2>&1; rc=$?
check "meshio fatigue: $ns steps, match HDF5" '[ $rc -eq 0 ] && [ $ns -ge 3 ] && grep -q "steps $ns$" "$T/mf"' || cat "$T/mf"
(cd "$T" && timeout 240 xvfb-run -a -s "-screen 0 640x480x24" pvbatch "$HERE/pv_render.py" \
    sub/f.xmf stress_zz "$T/f.png") >"$T/pvf" 2>&1
check "paraview fatigue: $ns time values" '[ "$(grep "^times" "$T/pvf" | wc -w)" = $((ns + 1)) ]' || grep -v "^ *[0-9]* *0x" "$T/pvf" | tail -5
# every ParaView XDMF reader (XDMFReader, Xdmf3ReaderS, Xdmf3ReaderT), every time step: counts,
# cell types and connectivity, every array equal to the HDF5 data
(cd / && timeout 240 xvfb-run -a -s "-screen 0 640x480x24" pvbatch "$HERE/pv_readers.py" \
    scene "$T/sub/s.xmf" "$T/sub/s.h5" results "$T/sub/r.xmf" "$T/sub/r.h5" \
    results "$T/sub/f.xmf" "$T/sub/f.h5") >"$T/pvr" 2>&1; rc=$?
check "paraview readers match HDF5" '[ $rc -eq 0 ] && grep -q "^pv_readers: ok" "$T/pvr"' || grep "MISMATCH\|Error\|error" "$T/pvr" | head
nb=$(h5dump -d /bonds/i -H "$T/sub/s.h5" | grep -o "( [0-9]* )" | head -1 | tr -dc 0-9)
for rd in XDMFReader Xdmf3ReaderS Xdmf3ReaderT; do
    check "$rd scene: $np points, $np + $nb cells" 'grep -q "^$rd scene - points $np cells $((np + nb))$" "$T/pvr"'
    check "$rd results: 250 points, 875 cells" 'grep -q "^$rd results static_peak points 250 cells 875$" "$T/pvr"'
    check "$rd fatigue: $ns steps of 16 points, 44 cells" '[ "$(grep -c "^$rd results cycle_[0-9]* points 16 cells 44$" "$T/pvr")" = $ns ]'
done
echo "cli_views: $pass passed, $fail failed"
[ $fail -eq 0 ]
