#!/usr/bin/env bash
# Time `uhpc report run` on a paper-scale synthetic results.h5 (report_fixture lattice
# NX x NY x NZ particles, 3 bonds per particle, 5 snapshots) and `uhpc report correlation`.
# usage: bench/report_bench.sh BUILD_DIR [NX,NY,NZ] [CYCLES]
set -euo pipefail
B="${1:-build}"; L="${2:-60,60,90}"; C="${3:-200}"
T="$(mktemp -d)"; trap 'rm -rf "$T"' EXIT
"$B/tests/report_fixture" "$T/r.h5" --lattice "$L" --cycles "$C"
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores; $(date -u +%F)"
echo "input: lattice $L, $C cycles, $(du -h "$T/r.h5" | cut -f1) results.h5"
for i in 1 2 3; do
  /usr/bin/time -f "report run: %e s wall, %U s user, %M KB max RSS" \
    "$B/tools/uhpc" report run "$T/r.h5" --out "$T/out" --quiet
done
du -sh "$T/out" | sed 's/^/output: /'
