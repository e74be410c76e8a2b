#!/usr/bin/env bash
# Disk full while a run writes its snapshots, results and XDMF files: on a small tmpfs (mounted
# here when running as root; skipped otherwise) every size must end in either a complete result
# (exit 0) or a message naming the file and the reason with exit 1 and nothing left behind (no
# results, no temporaries, no <out>.run/). Before every HDF5 write and close was checked, a full
# disk during the results write crashed inside H5Ocopy (SIGSEGV) and left .r.h5.tmp.* and r.h5.run/.
set -u
UHPC="$1"; T="$(mktemp -d)"; M="$T/small"
cleanup() { mountpoint -q "$M" 2>/dev/null && umount "$M"; rm -rf "$T"; }
trap cleanup EXIT
if [ "$(id -u)" != 0 ]; then echo "SKIP: not root, cannot mount a small tmpfs"; exit 0; fi
mkdir -p "$M"
if ! mount -t tmpfs -o size=64k tmpfs "$M" 2>/dev/null; then
    echo "SKIP: mount -t tmpfs not permitted here"; exit 0
fi
umount "$M"
fail=0; pass=0; in_results=0; ok_runs=0
check() { if eval "$2"; then pass=$((pass+1)); else echo "FAIL: $1"; fail=$((fail+1)); fi; }
"$UHPC" scene lattice --out "$T/s.h5" --specimen prism:1.92,1.92,3.84 --particle-diameter 0.48 --quiet
echo '{"damping": 0.2, "static": {"platen_speed": 0.5, "max_strain": 0.002}, "output": {"output_every": 50, "checkpoint_every": 0, "checkpoint_minutes": 0}}' > "$T/p.json"
for kb in $(seq 8 8 400); do
    mount -t tmpfs -o size=${kb}k tmpfs "$M"
    "$UHPC" run "$T/s.h5" --out "$M/r.h5" --params "$T/p.json" --quiet 2>"$T/err"; rc=$?
    left=$(ls -A "$M" | tr '\n' ' ')
    if [ $rc -eq 0 ]; then
        ok_runs=$((ok_runs+1))
        check "${kb}k: success leaves results and xdmf only" '[ "$left" = "r.h5 r.xmf " ]'
    else
        check "${kb}k: exit 1 (got $rc)" '[ $rc -eq 1 ]'
        check "${kb}k: message names a file and the reason" 'grep -qE "$M/[^:]+: .*(No space left on device|write failed)" "$T/err"'
        check "${kb}k: nothing left behind (found: $left)" '[ -z "$left" ]'
        grep -qE "$M/r\.h5: " "$T/err" && in_results=$((in_results+1))
    fi
    umount "$M"
done
check "some sizes fill the disk during the results write" '[ $in_results -gt 0 ]'
check "the larger sizes succeed" '[ $ok_runs -gt 0 ]'
echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
