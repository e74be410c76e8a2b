#!/usr/bin/env bash
# scripts/skipped-tests.sh names the passing tests whose output holds a skip notice, and only them
# (fixture: a LastTest.log with one cmocka skip, one NOTICE line and one clean test).
set -u
T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
SRC="${UHPC_SOURCE:-$(cd "$(dirname "$0")/../.." && pwd)}"
fail=0; pass=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$SRC/scripts/skipped-tests.sh" --log "$SRC/tests/cli/skipped_fixture.log" > "$T/o" 2>&1; rc=$?
check "exit 0" '[ $rc -eq 0 ]'
check "names the skipping tests" 'grep -q "^  test_segment .*bse-cem3dmg absent" "$T/o" && grep -q "^  test_sn_regression .*RWTH C80 data absent" "$T/o"'
check "not the clean one" '! grep -q "test_core" "$T/o"'
check "count line" 'grep -q "^2 test(s) passed with checks skipped" "$T/o"'
printf '1/1 Testing: a\nOutput:\n---\nall good\n<end of output>\nTest Passed.\n' > "$T/clean.log"
"$SRC/scripts/skipped-tests.sh" --log "$T/clean.log" > "$T/o2" 2>&1; rc=$?
check "nothing printed when nothing skipped" '[ $rc -eq 0 ] && [ ! -s "$T/o2" ]'
"$SRC/scripts/skipped-tests.sh" --log "$T/missing.log" > "$T/o3" 2>&1; rc=$?
check "missing log exit 2" '[ $rc -eq 2 ] && grep -q "missing.log: no such file" "$T/o3"'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
