#!/usr/bin/env bash
# Second device command of a session (after scripts/device-paper.sh): the imaging parity test and
# 8000 x 8000 benchmark (scripts/device-imaging.sh), then the solver benchmark of this build
# against the previous layout's binary (.dev/bin/bench_solver_gpu.old, when carried) and Nsight
# Compute counters of the step kernels (scripts/device-solver.sh without its static run).
set -uo pipefail
R=$PWD
bash $R/scripts/device-imaging.sh
bash $R/scripts/device-solver.sh 0
