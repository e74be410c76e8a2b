#!/usr/bin/env bash
# events_seeds.sh UHPC_BINARY OUT JOBS LIMIT_S [SEEDS]: model.events every_crossing and
# once_per_cycle on the seeds SEEDS (default "1 2 3 4") of the 3 x 6 mm specimen of
# tests/solver/cli_readings.sh, two cycle periods and two time steps (docs/validation.md,
# section 1), JOBS runs at a time on the CPU, each cut at LIMIT_S s. Run from the repository
# root; OUT/results.txt gets one line per run.
[ $# -eq 4 ] || [ $# -eq 5 ] || { sed -n 2,6p "$0" >&2; exit 2; }
U=$1; T=$2; J=$3; L=$4; SEEDS=${5:-1 2 3 4}; D=$(dirname "$0")
mkdir -p $T
for s in $SEEDS; do $U pack --specimen cylinder:3,6 --grading sieve:0.8,1.2 --aggregate-fraction 0.2 --packing-density 0.55 --meshes data/grains --seed $s --out $T/u$s.h5 --quiet --threads 1 & done; wait
{
for s in $SEEDS; do
  echo "once_per_cycle 2.5e-5 5e-9 $s 3 150 $L"; echo "once_per_cycle 2.5e-5 1e-8 $s 3 150 $L"
  echo "once_per_cycle 5e-5 1e-8 $s 3 150 $L"
  echo "every_crossing 2.5e-5 1e-8 $s 3 150 $L"; echo "every_crossing 2.5e-5 5e-9 $s 3 150 $L"; echo "every_crossing 5e-5 1e-8 $s 3 150 $L"
done
} | xargs -P $J -L 1 bash $D/events_seed_one.sh $U $T 2>/dev/null
