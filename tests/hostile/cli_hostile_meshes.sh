#!/usr/bin/env bash
# Mesh files with faces of fewer than three corners: exit 2 naming the file and the face, no
# output. Found by tests/fuzz (fuzz_mesh): a PLY whose y property is misspelt ("propgrty") reads
# as faces of 0 corners, and the shell split read the first corner of an empty face (SIGSEGV,
# exit 139, in `uhpc pack --meshes`); OFF faces of 0 or 2 corners take the same path. A PLY header
# whose first "element" line is misspelt made CGAL's reader attach the next property to an element
# that does not exist (a write through an empty vector's back()); one with integer vertex
# coordinates crashed its vertex reader.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
refused() { # name, expected text, file
    local name="$1" want="$2" file="$3"
    mkdir -p "$T/o"
    timeout 60 "$UHPC" pack --meshes "$file" --out "$T/o/x.h5" --quiet >"$T/out" 2>"$T/err"; local rc=$?
    check "$name: exit 2 (got $rc)" '[ $rc -eq 2 ]'
    check "$name: message names the file" 'grep -qF -- "$file" "$T/err"'
    check "$name: message" 'grep -qF -- "$want" "$T/err" || { cat "$T/err"; false; }'
    check "$name: no output" '[ -z "$(ls -A "$T/o")" ]'
}
V='0 0 0\n1 0 0\n0 1 0\n0 0 1\n'
printf "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\npropgrty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n$V""3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/misspelt.ply"
printf "OFF\n4 4 0\n$V""0\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/empty_face.off"
printf "OFF\n4 4 0\n$V""2 0 2\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/two_corners.off"
refused "PLY with a misspelt property" "PLY header line 7: the vertex element lacks a float x, y or z" "$T/misspelt.ply"
printf "ply\nformat ascii 1.0\nelemeelementnt vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n$V""3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/property_first.ply"
refused "PLY property before any element" "PLY header line 4 declares a property before any element line" "$T/property_first.ply"
# CGAL's PLY vertex reader crashed on integer coordinates (found by fuzz_mesh)
printf "ply\nformat ascii 1.0\nelement vertex 4\nproperty int x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/int_coords.ply"
refused "PLY with integer coordinates" "PLY header line 4: vertex coordinate x is of type int, expected float or double" "$T/int_coords.ply"
# CGAL's OFF reader allocates the corners a face line declares before reading them, and casts
# indices read as doubles (found by fuzz_mesh: an exabyte request; undefined behaviour)
printf "OFF\n4 4 0\n$V""1000000000000000000 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/huge_face.off"
refused "OFF face of 1e18 corners" "line 7: face 0 declares \"1000000000000000000\" corners with 3 values on its line" "$T/huge_face.off"
printf "OFF\n4 4 0\n$V""3 0 2 1e30\n3 0 1 3\n3 0 3 2\n3 1 2 3\n" > "$T/float_index.off"
refused "OFF corner index 1e30" "line 7: face 0 corner \"1e30\" is not a vertex index 0..3" "$T/float_index.off"
printf "OFF\n40000000 4 0\n$V" > "$T/huge_count.off"
refused "OFF vertex count beyond the file" "declares 40000000 vertices and 4 faces, more than its" "$T/huge_count.off"
# CGAL's PLY reader reads as many records as the header declares (found by fuzz_mesh: 3 GB)
printf "ply\nformat ascii 1.0\nelement vertex 900000000\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n$V""3 0 2 1\n" > "$T/huge_count.ply"
refused "PLY vertex count beyond the file" "PLY header line 3: element vertex count \"900000000\", expected an integer 0.." "$T/huge_count.ply"
# a coordinate declared as a list (found by fuzz_mesh: CGAL called through a null pointer)
printf "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float w\nproperty list uchar int y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n$V""3 0 2 1\n" > "$T/list_coord.ply"
refused "PLY coordinate declared as a list" "PLY header line 6: vertex coordinate y is of type list" "$T/list_coord.ply"
printf "OFF\n4 4 0\n0 0\n0 1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n" > "$T/short_vertex.off"
refused "OFF vertex of two coordinates" "line 3: vertex 0 needs three finite coordinates" "$T/short_vertex.off"
refused "OFF face of 0 corners" "face 0 has 0 vertices, expected >= 3" "$T/empty_face.off"
refused "OFF face of 2 corners" "face 0 has 2 vertices, expected >= 3" "$T/two_corners.off"
echo "cli_hostile_meshes: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
