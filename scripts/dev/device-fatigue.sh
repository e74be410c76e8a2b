#!/usr/bin/env bash
# The paper-scale fatigue check: a complete paper-scale UHPC fatigue run (delta_n = delta_s = 3 on
# binder and ITZ bonds, S_u / S_l = 0.80 / 0.05 of the specimen's static strength, paper
# Section 6) in one device command, with the strengths calibrated by scripts/dev/device-calibrate.sh
# (bundled as data/model/uhpc_calibrated_strengths.json; UHPC_CAL_PARAMS=FILE for another) and
# the static strength that script measured (REF_PA).
# Usage (device run, carry [".dev"]): bash scripts/dev/device-fatigue.sh REF_PA [PERIOD_S] [TOTAL_S] [DT_S] [MAX_CYCLES]
#   A run cut by the time limit writes no results, so MAX_CYCLES should end it in time (about
#   20.5 s per 2e-4 s cycle at dt 1e-8 s on an H100: 975 steps/s). UHPC_NO_PARITY=1 skips the
#   parity test. UHPC_FAT_LAW=rheological_compression with UHPC_CFAT_RATIO (sigma_c,fat /
#   sigma_max) and UHPC_DELTA_C runs binder and ITZ bonds on the compression-fatigue law of
#   uhpc loop's catalogue (docs/model.md, not in the paper); default: the paper's law.
#   UHPC_GPU_OUTPUTS=float: the run's gpu_outputs (docs/gpu.md "Float outputs"; default double);
#   UHPC_GPU_FORCES=atomic: its gpu_forces (default gather).
set -uo pipefail
T0=$(date +%s); REF=${1:?reference strength [Pa]}; PER=${2:-1e-4}; TOTAL=${3:-575}; DT=${4:-4e-9}
MAXC=${5:-200}
R=$PWD
. "$R/scripts/dev/device-env.sh"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader; date -u
mkdir -p /tmp/t
[ -z "${UHPC_NO_PARITY:-}" ] && echo "== parity" && gpu_parity
[ -f /tmp/t/paper.h5 ] || timeout 100 $U pack --preset paper --meshes $R/data/grains --out /tmp/t/paper.h5 --quiet
LEFT=$(( TOTAL - ($(date +%s) - T0) - 10 ))
python3 - "${UHPC_CAL_PARAMS:-$R/data/model/uhpc_calibrated_strengths.json}" /tmp/t/fat.json "$REF" "$PER" "$DT" "$MAXC" <<'PY'
import json, os, sys
b = json.load(open(sys.argv[1]))["bond"]
bond = {k: dict(b[k], delta_n=3.0, delta_s=3.0) for k in ("binder", "itz")}  # Table 4 / Table 5
law = os.environ.get("UHPC_FAT_LAW", "rheological")
if law != "rheological":
    for k in bond:
        bond[k].update(law=law, ratio_sigma_cfat=float(os.environ["UHPC_CFAT_RATIO"]),
                       delta_c=float(os.environ["UHPC_DELTA_C"]))
p = {"damping": 0.3, "dt": float(sys.argv[5]), "bond": bond,
     "gpu_outputs": os.environ.get("UHPC_GPU_OUTPUTS", "double"),
     "gpu_forces": os.environ.get("UHPC_GPU_FORCES", "gather"),
     "fatigue": {"s_upper": 0.80, "s_lower": 0.05, "reference_strength_pa": float(sys.argv[3]),
                 "cycle_period_s": float(sys.argv[4]), "max_cycles": int(sys.argv[6])},
     "output": {"snapshot_fractions": False, "checkpoint_every": 0, "checkpoint_minutes": 0}}
json.dump(p, open(sys.argv[2], "w"), indent=1); print(json.dumps(p))
PY
echo "== fatigue (GPU), ${LEFT} s left"
/usr/bin/time -f "fatigue wall %e s" timeout $LEFT $U run /tmp/t/paper.h5 --out /tmp/t/fat.h5 \
  --protocol fatigue --params /tmp/t/fat.json --device gpu --json > $OUT/fat_paper.json 2> $OUT/fat_paper.err
echo "rc=$?"; grep -v "^\s*$" $OUT/fat_paper.err | grep -v "ETA" | tail -30; cat $OUT/fat_paper.json | tr -d '\n' | head -c 2500; echo
cp /tmp/t/fat.json $OUT/
[ -f /tmp/t/fat.h5 ] && [ $(stat -c %s /tmp/t/fat.h5) -lt 20000000 ] && cp /tmp/t/fat.h5 $OUT/fat_paper.h5
ls -la $OUT
