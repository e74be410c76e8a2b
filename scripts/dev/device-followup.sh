#!/usr/bin/env bash
# Usage (device run, carry [".dev"]): bash scripts/dev/device-followup.sh
# Second device command (after scripts/dev/device-paper.sh): the imaging parity test and
# 8000 x 8000 benchmark (scripts/dev/device-imaging.sh), then the solver benchmark of this build
# against the previous layout's binary (.dev/bin/bench_solver_gpu.old, when carried) and Nsight
# Compute counters of the step kernels (scripts/dev/device-solver.sh without its static run).
set -uo pipefail
R=$PWD
bash $R/scripts/dev/device-imaging.sh
bash $R/scripts/dev/device-solver.sh 0
