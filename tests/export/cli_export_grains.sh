#!/usr/bin/env bash
# uhpc export grains: a packed scene's grains as binary STL and .vtu, read back by meshio; each
# grain's enclosed volume (divergence theorem over its triangles, computed here) equals the
# scene's /grains/volume within 1e-6 relative. Bad input -> message naming the file, exit 2,
# nothing written. meshio/h5py missing: skip (77), unless UHPC_REQUIRE_VIEWERS=1 (CI), then fail.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-.}"; PY=/usr/bin/python3
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); return 1; fi; }
if ! "$PY" -c "import meshio, h5py" 2>/dev/null; then
    echo "cli_export_grains: missing: python3-meshio/python3-h5py"
    [ "${UHPC_REQUIRE_VIEWERS:-0}" = 1 ] && exit 1
    echo "cli_export_grains: skipped (set UHPC_REQUIRE_VIEWERS=1 to make this a failure)"; exit 77
fi
mkdir -p "$T/o" "$T/lib"
cp "$SRC"/data/grains/*.stl "$T/lib/"
# cut surface: grains cross the specimen surface and are exported whole
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.3 --meshes "$T/lib" \
    --surface cut --out "$T/s.h5" --quiet --seed 5 >/dev/null
empty() { [ -z "$(ls -A "$T/o")" ]; }
out=$("$UHPC" export grains --help); check "help has example" '[[ "$out" == *"example:"* ]]'
# the meshes recorded in the scene (no --meshes), then the library named
out=$("$UHPC" export grains "$T/s.h5" --out "$T/o/g.stl"); rc=$?
check "stl written: $out" '[ $rc -eq 0 ] && [[ "$out" == *"g.stl: "*" grains, "*" triangles"* ]]'
"$UHPC" export grains "$T/s.h5" --meshes "$T/lib" --out "$T/o/g.vtu" --quiet; rc=$?
check "vtu written" '[ $rc -eq 0 ] && [ -s "$T/o/g.vtu" ]'
cat > "$T/check.py" <<'PYEOF'
import sys, meshio, h5py, numpy as np
f = h5py.File(sys.argv[3], "r")["grains"]
want = f["volume"][()]
n = len(want)
def vol(p, tri):  # enclosed volume: sum of signed tetrahedra (origin, triangle)
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
v = meshio.read(sys.argv[2])
tri = np.concatenate([b.data for b in v.cells if b.type == "triangle"])
gid = np.concatenate(v.cell_data["grain"])
mid = np.concatenate(v.cell_data["mesh"])
contiguous = bool(np.all(np.diff(gid) >= 0)) and np.array_equal(np.unique(gid), np.arange(n))
rel_vtu = max(abs(vol(v.points, tri[gid == g]) / want[g] - 1) for g in range(n))
mesh_ok = all(np.all(mid[gid == g] == f["mesh"][g]) for g in range(n))
# the STL in grain order: split its triangles by each grain's triangle count from the .vtu
s = meshio.read(sys.argv[1])
stri = np.concatenate([b.data for b in s.cells if b.type == "triangle"])
counts = np.bincount(gid, minlength=n)
pts = s.points.astype(np.float64)
start, rel_stl = 0, 0.0
for g in range(n):
    rel_stl = max(rel_stl, abs(vol(pts, stri[start:start + counts[g]]) / want[g] - 1))
    start += counts[g]
print("grains", n, "triangles", len(tri), len(stri), "contiguous", contiguous, "mesh", mesh_ok)
print("rel_vtu %.3g rel_stl %.3g" % (rel_vtu, rel_stl))
print("ok", contiguous and mesh_ok and len(tri) == len(stri) and rel_vtu <= 1e-6 and rel_stl <= 1e-6)
PYEOF
"$PY" "$T/check.py" "$T/o/g.stl" "$T/o/g.vtu" "$T/s.h5" >"$T/py" 2>&1
check "meshio: every grain's volume = /grains/volume (1e-6)" 'grep -q "^ok True" "$T/py"' || cat "$T/py"
grep -q "^rel_vtu" "$T/py" && sed -n 1,2p "$T/py"
# a library packed with --split-shells: each shell of the file found again by its index
printf 'OFF\n8 8 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n5 0 0\n6 0 0\n5 1 0\n5 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n3 4 6 5\n3 4 5 7\n3 4 7 6\n3 5 6 7\n' > "$T/two.off"
"$UHPC" pack --preset small --specimen cylinder:6,8 --aggregate-fraction 0.2 --meshes "$T/two.off" --split-shells \
    --out "$T/t.h5" --quiet >/dev/null
"$UHPC" export grains "$T/t.h5" --out "$T/o/t.stl" --quiet && "$UHPC" export grains "$T/t.h5" --out "$T/o/t.vtu" --quiet
"$PY" "$T/check.py" "$T/o/t.stl" "$T/o/t.vtu" "$T/t.h5" >"$T/py" 2>&1
check "--split-shells library: volumes = /grains/volume" 'grep -q "^ok True" "$T/py"' || cat "$T/py"
rm -f "$T/o"/*
# bad input: message naming the file, exit 2, nothing written
"$UHPC" export grains "$T/s.h5" 2>"$T/err"; rc=$?
check "no --out exit 2" '[ $rc -eq 2 ] && grep -q -- "--out FILE is required" "$T/err" && empty'
"$UHPC" export grains "$T/s.h5" --out "$T/o/g.obj" 2>"$T/err"; rc=$?
check "unknown extension exit 2" '[ $rc -eq 2 ] && grep -q "g.obj: cannot tell the format" "$T/err" && empty'
"$UHPC" export grains "$T/s.h5" --out "$T/o/g.stl" --format ply 2>"$T/err"; rc=$?
check "bad --format exit 2" '[ $rc -eq 2 ] && grep -q -F -- "--format \"ply\": expected stl or vtu" "$T/err" && empty'
"$UHPC" export grains "$T/missing.h5" --out "$T/o/g.stl" 2>"$T/err"; rc=$?
check "missing scene exit 2" '[ $rc -eq 2 ] && grep -q "missing.h5: no such file" "$T/err" && empty'
"$UHPC" scene lattice --out "$T/lat.h5" --quiet
"$UHPC" export grains "$T/lat.h5" --out "$T/o/g.stl" 2>"$T/err"; rc=$?
check "scene without /grains exit 2" '[ $rc -eq 2 ] && grep -q "lat.h5: no /grains in this scene" "$T/err" && empty' || cat "$T/err"
echo "not hdf5" > "$T/bad.h5"
"$UHPC" export grains "$T/bad.h5" --out "$T/o/g.stl" 2>"$T/err"; rc=$?
check "not HDF5 exit 2" '[ $rc -eq 2 ] && grep -q "bad.h5: not an HDF5 file" "$T/err" && empty'
# a damaged /grains: mesh index out of range, a singular transform, a dataset missing
for case in mesh transform volume; do
    cp "$T/s.h5" "$T/d.h5"
    "$PY" - "$T/d.h5" "$case" <<'PYEOF'
import sys, h5py
f = h5py.File(sys.argv[1], "r+")
g = f["grains"]
if sys.argv[2] == "mesh":
    m = g["mesh"][()]; m[3] = 99; g["mesh"][...] = m
elif sys.argv[2] == "transform":
    t = g["transform"][()]; t[2, :9] = 0; g["transform"][...] = t
else:
    del g["volume"]
PYEOF
    "$UHPC" export grains "$T/d.h5" --out "$T/o/g.vtu" 2>"$T/err"; rc=$?
    case $case in
    mesh) want='d.h5: /grains/mesh\[3\] = 99, expected 0 .. 2' ;;
    transform) want='d.h5: /grains/transform\[2\]: expected finite values with a positive determinant' ;;
    volume) want='d.h5.*grains/volume' ;;
    esac
    check "damaged /grains ($case) exit 2" '[ $rc -eq 2 ] && grep -q "$want" "$T/err" && empty' || cat "$T/err"
done
mkdir -p "$T/few"; cp "$T/lib/MA118C-5-fine-anm-00019.stl" "$T/few/"
"$UHPC" export grains "$T/s.h5" --meshes "$T/few" --out "$T/o/g.vtu" 2>"$T/err"; rc=$?
check "library without the recorded meshes exit 2" '[ $rc -eq 2 ] && grep -q "s.h5: grain mesh [0-9] (.*MA118C-5-fine-anm-00[0-9]*.stl, SHA-256 [0-9a-f]*...) is not among the meshes given" "$T/err" && empty' || cat "$T/err"
"$UHPC" export grains "$T/s.h5" --meshes "$T/lib" --mesh-units um --out "$T/o/g.vtu" 2>"$T/err"; rc=$?
check "other --mesh-units exit 2" '[ $rc -eq 2 ] && grep -q "recorded in .*s.h5 (other --mesh-units" "$T/err" && empty' || cat "$T/err"
rm "$T/lib/MA118C-5-fine-anm-00052.stl"
"$UHPC" export grains "$T/s.h5" --out "$T/o/g.stl" 2>"$T/err"; rc=$?
check "recorded mesh file missing exit 2" '[ $rc -eq 2 ] && grep -q "s.h5: grain mesh file .*lib/MA118C-5-fine-anm-00052.stl recorded in the scene is missing" "$T/err" && empty' || cat "$T/err"
ls -A "$T/o" | grep -q . && ls -la "$T/o"
echo "cli_export_grains: $pass passed, $fail failed"
[ $fail -eq 0 ]
