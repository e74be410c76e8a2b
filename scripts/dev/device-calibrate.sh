#!/usr/bin/env bash
# One device command for the calibration of docs/validation.md 1b: Table 4's bond strengths
# give the paper-scale specimen no strength peak, so calibrate the binder/ITZ strengths
# (sigma_max, tau_max; the yield limit follows sigma_max where it would exceed it) to Table 2's
# UHPC strength and breakage strain on the `small` preset with every run on the GPU, then run the
# paper-scale specimen statically with the calibrated strengths (its strength is the fatigue
# reference of scripts/dev/device-fatigue.sh). Optional first stage: the particle-order benchmark.
# Usage (device run, carry [".dev"]): bash scripts/dev/device-calibrate.sh [STAGES] [SIGMA0 TAU0]
#   STAGES: any of order,calibrate,static (default all)
set -uo pipefail
STAGES=${1:-order,calibrate,static}; S0=${2:-20e6}; T0=${3:-40e6}
has() { [[ ",$STAGES," == *",$1,"* ]]; }
R=$PWD
. "$R/scripts/dev/device-env.sh"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; date -u
mkdir -p /tmp/t
timeout 100 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper.h5 --quiet
if has order; then
  echo "== bench, particle order morton vs cell (same specimen renumbered)"
  timeout 100 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper_m.h5 --order morton --quiet
  for o in cell morton; do f=/tmp/t/paper.h5; [ $o = morton ] && f=/tmp/t/paper_m.h5
    timeout 60 $R/.dev/bin/bench_solver_gpu --scene $f --steps 300 --cpu-steps 0 2>&1 | grep -E "gather|scatter|achieved" | sed "s/^/$o: /"; done
fi
if has calibrate; then
  echo "== calibrate sigma_max, tau_max on the small preset (GPU runs)"
  timeout 60 $U pack --preset small --meshes $R/data/grains --out /tmp/t/small.h5 --quiet
  python3 - "$R/data/calibration/table2_uhpc.json" /tmp/t/targets.json <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))
del t["targets"]["youngs_modulus_pa"]  # the small specimen's modulus is set by its platen contacts (validation.md 1)
json.dump(t, open(sys.argv[2], "w"), indent=1)
PY
  cat > /tmp/t/base.json <<J
{"damping": 0.3, "static": {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8},
 "output": {"peak_snapshots": false},
 "bond": {"binder": {"sigma_max": $S0, "tau_max": $T0, "sigma_yield": $S0},
          "itz": {"sigma_max": $S0, "tau_max": $T0, "sigma_yield": $S0}}}
J
  /usr/bin/time -f "calibrate wall %e s" timeout 330 $U calibrate static --targets /tmp/t/targets.json \
    --scene /tmp/t/small.h5 --free sigma_max,tau_max --params /tmp/t/base.json --no-linearize \
    --max-iter 5 --device gpu --out /tmp/t/cal 2>&1 | tail -25
  cp /tmp/t/cal/calibration.json /tmp/t/cal/calibrated_params.json /tmp/t/cal/evaluations.csv $OUT/ 2>/dev/null
fi
if has static; then
  echo "== paper-scale static with the calibrated strengths (GPU)"
  CAL=$OUT/calibrated_params.json; [ -f $CAL ] || CAL=$R/.dev/calibrated_params.json
  python3 - "$CAL" /tmp/t/pstatic.json <<'PY'
import json, sys
b = json.load(open(sys.argv[1]))["bond"]
p = {"damping": 0.3, "bond": {k: b[k] for k in ("binder", "itz") if k in b},
     "static": {"platen_speed": 1.0, "max_strain": 0.010, "stop_fraction": 0.8, "max_steps": 150000},
     "output": {"output_every": 250, "peak_snapshots": False}}
json.dump(p, open(sys.argv[2], "w"), indent=1); print(json.dumps(p["bond"]))
PY
  /usr/bin/time -f "static wall %e s" timeout 200 $U run /tmp/t/paper.h5 --out /tmp/t/pst.h5 \
    --params /tmp/t/pstatic.json --device gpu --json > $OUT/paper_static_cal.json 2> /tmp/t/pst.err
  echo "rc=$?"; grep -v "^\s*$" /tmp/t/pst.err | tail -4; head -c 1500 $OUT/paper_static_cal.json; echo
  cp /tmp/t/pstatic.json $OUT/
  [ -f /tmp/t/pst.h5 ] && [ $(stat -c %s /tmp/t/pst.h5) -lt 20000000 ] && cp /tmp/t/pst.h5 $OUT/paper_static_cal.h5
fi
ls -la $OUT
