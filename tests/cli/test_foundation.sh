#!/usr/bin/env bash
# CLI foundation: help lists commands, --version, bad input -> message + exit 2 + no output.
set -u
UHPC="$1"; T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }

out=$("$UHPC" --help); check "help lists scene" '[[ "$out" == *"scene"* ]]'
out=$("$UHPC" --version); check "version has git and CUDA" '[[ "$out" == *"git"* && "$out" == *"CUDA"* ]]'
"$UHPC" nosuch 2>"$T/err"; rc=$?
check "unknown command exit 2" '[ $rc -eq 2 ]'
"$UHPC" scene info "$T/missing.h5" 2>"$T/err"; rc=$?
check "missing input exit 2" '[ $rc -eq 2 ]'
check "missing input message" 'grep -q "uhpc scene: error: .*missing.h5: no such file" "$T/err"'
"$UHPC" scene lattice --out "$T/x.h5" --specimen cylinder:-1,2 2>"$T/err"; rc=$?
check "out-of-range specimen exit 2" '[ $rc -eq 2 ]'
check "no output left" '[ ! -e "$T/x.h5" ] && [ -z "$(ls -A "$T" | grep -v err)" ]'
"$UHPC" scene lattice --out "$T/x.h5" --specimen cylinder:2.4,2.4 --particle-diameter 0.48 --json >"$T/j"; rc=$?
check "lattice ok" '[ $rc -eq 0 ] && [ -f "$T/x.h5" ]'
check "lattice json counts" 'grep -q "\"binder\": [1-9]" "$T/j"'
"$UHPC" scene info "$T/x.h5" --json > "$T/j2"; check "info json" 'grep -q "\"file\"" "$T/j2"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
