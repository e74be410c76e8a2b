#!/usr/bin/env bash
# uhpc export: bad input -> message, exit 2, no file; a packed scene as LAMMPS data (read by
# Debian's LAMMPS, atom_style hybrid sphere bond), as bpm/sphere columns, and as .vtu read by
# meshio and compared with the HDF5 data. A missing reader skips (77), unless
# UHPC_REQUIRE_VIEWERS=1 (CI), then fails.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-.}"; PY=/usr/bin/python3
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); return 1; fi; }
missing=""
"$PY" -c "import meshio, h5py" 2>/dev/null || missing="$missing python3-meshio/python3-h5py"
command -v lmp >/dev/null || missing="$missing lammps (lmp)"
if [ -n "$missing" ]; then
    echo "cli_export: missing:$missing"
    [ "${UHPC_REQUIRE_VIEWERS:-0}" = 1 ] && exit 1
    echo "cli_export: skipped (set UHPC_REQUIRE_VIEWERS=1 to make this a failure)"; exit 77
fi
mkdir -p "$T/o"
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$SRC/data/grains" \
    --out "$T/s.h5" --quiet --seed 5 --clinker const:0.4 >/dev/null
empty() { [ -z "$(ls -A "$T/o")" ]; }
out=$("$UHPC" export --help); check "help has example" '[[ "$out" == *"example:"* ]]'
"$UHPC" export "$T/s.h5" 2>"$T/err"; rc=$?
check "no --out exit 2" '[ $rc -eq 2 ] && grep -q -- "--out FILE is required" "$T/err" && empty'
"$UHPC" export "$T/s.h5" --out "$T/o/x.txt" 2>"$T/err"; rc=$?
check "unknown extension exit 2" '[ $rc -eq 2 ] && grep -q "x.txt: cannot tell the format" "$T/err" && empty'
"$UHPC" export "$T/s.h5" --out "$T/o/x.data" --format xyz 2>"$T/err"; rc=$?
check "bad --format exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--format \"xyz\": expected lammps, lammps-bpm or vtu" "$T/err" && empty'
"$UHPC" export "$T/missing.h5" --out "$T/o/x.data" 2>"$T/err"; rc=$?
check "missing scene exit 2" '[ $rc -eq 2 ] && grep -q "missing.h5: no such file" "$T/err" && empty'
echo "not hdf5" > "$T/bad.h5"
"$UHPC" export "$T/bad.h5" --out "$T/o/x.vtu" 2>"$T/err"; rc=$?
check "not a scene exit 2" '[ $rc -eq 2 ] && grep -q "bad.h5: not an HDF5 file" "$T/err" && empty'
np=$(h5dump -H -d /particles/radius "$T/s.h5" | grep -o "( [0-9]* )" | head -1 | tr -dc 0-9)
nb=$(h5dump -H -d /bonds/i "$T/s.h5" | grep -o "( [0-9]* )" | head -1 | tr -dc 0-9)
# LAMMPS, read by the real program
"$UHPC" export "$T/s.h5" --out "$T/o/s.data" --quiet; rc=$?
check "lammps written" '[ $rc -eq 0 ] && grep -q "^$np atoms$" "$T/o/s.data" && grep -q "^$nb bonds$" "$T/o/s.data"'
printf 'units si\natom_style hybrid sphere bond\nboundary f f f\nread_data %s\nprint "COUNTS $(atoms) $(bonds) $(count(all))"\ncompute r all property/atom radius\nvariable rs equal c_rs\ncompute rs all reduce sum c_r\nthermo_style custom step c_rs\nrun 0\n' "$T/o/s.data" > "$T/in.lmp"
(cd "$T" && timeout 60 lmp -in "$T/in.lmp" -log none -screen "$T/lmp.out") >/dev/null 2>&1; rc=$?
check "LAMMPS reads it: $np atoms, $nb bonds" '[ $rc -eq 0 ] && grep -q "^COUNTS $np $nb $np$" "$T/lmp.out"' || tail -5 "$T/lmp.out"
rsum=$("$PY" -c "import h5py,sys; print('%.6e' % h5py.File(sys.argv[1])['particles/radius'][()].sum())" "$T/s.h5")
lsum=$(awk '/Step/ {getline; printf "%.6e", $2}' "$T/lmp.out")
check "LAMMPS radii sum $lsum = HDF5 $rsum" '[ -n "$lsum" ] && [ "$lsum" = "$rsum" ]'
# bpm/sphere columns: id molecule type diameter density x y z
"$UHPC" export "$T/s.h5" --out "$T/o/b.data" --format lammps-bpm --quiet
"$PY" - "$T/o/b.data" "$T/s.h5" >"$T/bpm" 2>&1 <<'PYEOF'
import sys, h5py
f = h5py.File(sys.argv[2], "r")
lines = open(sys.argv[1]).read().split("Atoms # bpm/sphere")[1].strip().split("\n")
a = [float(v) for v in lines[0].split()]
want = [1, 1, f["particles/phase"][0] + 1, 2 * f["particles/radius"][0]]
print("ok", len(a) == 8 and a[:4] == want and a[5:] == list(f["particles/position"][0]))
PYEOF
check "bpm/sphere columns: id molecule type diameter density x y z" 'grep -q "^ok True" "$T/bpm"' || cat "$T/bpm"
# VTU, read by meshio
"$UHPC" export "$T/s.h5" --out "$T/o/s.vtu" --quiet; rc=$?
"$PY" - "$T/o/s.vtu" "$T/s.h5" >"$T/vtu" 2>&1 <<'PYEOF'
import sys, meshio, h5py, numpy as np
m = meshio.read(sys.argv[1]); f = h5py.File(sys.argv[2], "r")
c = {b.type: b.data for b in m.cells}
ok = (np.array_equal(m.points, f["particles/position"][()])
      and np.array_equal(c["vertex"].ravel(), np.arange(len(m.points)))
      and np.array_equal(c["line"], np.stack([f["bonds/i"][()], f["bonds/j"][()]], 1))
      and all(np.array_equal(m.point_data[k], f["particles/" + k][()], equal_nan=True)
              for k in ("radius", "phase", "grain", "clinker_ratio"))
      and np.array_equal(np.concatenate(m.cell_data["bond_type"])[len(m.points):], f["bonds/type"][()]))
print("points", len(m.points), "vertex", len(c["vertex"]), "line", len(c["line"]), "match", ok)
PYEOF
check "vtu read by meshio, equal to the HDF5 data" '[ $rc -eq 0 ] && grep -q "^points $np vertex $np line $nb match True" "$T/vtu"' || cat "$T/vtu"
echo "cli_export: $pass passed, $fail failed"
[ $fail -eq 0 ]
