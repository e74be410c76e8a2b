#!/usr/bin/env bash
# Usage (device run, carry [".dev"]): [UHPC_BUNDLE=DIR] [UHPC_IMG_QUICK=1] bash scripts/dev/device-imaging.sh
# Runs on the GPU machine from the repository root with the bundle of scripts/dev/device-bundle.sh
# carried as .dev/ (docs/gpu.md; another bundle folder: UHPC_BUNDLE=DIR): the imaging parity test, then the imaging benchmark: the CPU
# pipeline and the GPU pipeline on the same 8000 x 8000 synthetic TIFF, wall time of the whole
# command (TIFF read, CUDA init, all steps, every output) and the per-step times of segment.json;
# a short table at the end. Real BSE images: copy ../shared/data/bse-cem3dmg to
# .dev/shared/data/bse-cem3dmg before bundling.
set -uo pipefail
R=$PWD
CF=$(find /usr/local /usr/lib /opt -name "libcufft.so.12*" 2>/dev/null | head -1)
B=$(cd "${UHPC_BUNDLE:-$R/.dev}" && pwd)
export LD_LIBRARY_PATH=$B/lib:$(dirname "${CF:-/x/y}")
export UHPC_SHARED=$B/shared
U=$B/bin/uhpc
out="${OUT:-/tmp/out}"; mkdir -p "$out"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader; nproc; date -u
lscpu | grep -E "Model name" ; ldd $U | grep -E "cufft|not found"
W=/tmp/seg; mkdir -p $W; cd $W
echo "== imaging parity (test_gpu_imaging)"
timeout 150 $B/bin/test_gpu_imaging > $out/parity.txt 2>&1; echo "rc=$?"
grep -E "^(nlm|bandpass|quantize|particles|pipeline)|PASSED|FAILED|ERROR|LINE|SKIP|Failure|differs" $out/parity.txt | head -60
echo "== ${UHPC_BENCH_SIZE:-8000x8000} benchmark"
/usr/bin/time -f "synthetic wall %e s" $U segment --synthetic big.tif --size ${UHPC_BENCH_SIZE:-8000x8000} --seed 3 --quiet
ls -la big.tif
run() { # name, args...
    local n=$1; shift
    sync; /usr/bin/time -f "$n wall %e s, max RSS %M KB" timeout 200 $U segment big.tif --out seg_$n --quiet "$@" 2>&1 | tail -2
    cp seg_$n/segment.json $out/seg_$n.json 2>/dev/null
}
run gpu1 --device gpu
run gpu2 --device gpu
if [ -z "${UHPC_IMG_QUICK:-}" ]; then
run gpu3 --device gpu
run gpu_png6 --device gpu --png-level 6
UHPC_GPU_MEM_BUDGET=2000000000 run gpu_steps --device gpu
fi
run cpu --device cpu
# OpenCV's fastNlMeansDenoising on the machine's CPU, same image (the device image's python3
# has cv2; h = 8, 5 x 5 template, 21 x 21 search, as bench/opencv_nlm.cpp)
python3 - <<'PY' 2>&1 | tail -2 | tee $out/opencv.txt
import time, cv2
im = cv2.imread('big.tif', cv2.IMREAD_UNCHANGED)
t = time.time(); cv2.fastNlMeansDenoising(im, None, h=8, templateWindowSize=5, searchWindowSize=21)
print('opencv %s fastNlMeansDenoising %dx%d, %d threads: %.2f s' % (cv2.__version__, im.shape[1], im.shape[0], cv2.getNumThreads(), time.time() - t))
PY
python3 - "$out" <<'PY'
import json, sys, os
out = sys.argv[1]
rows = []
for n in ["cpu", "gpu1", "gpu2", "gpu3", "gpu_png6", "gpu_steps"]:
    try: j = json.load(open(f"{out}/seg_{n}.json"))
    except Exception as e: print(n, "missing", e); continue
    t, io = j["timings_s"], j["timing"]
    rows.append((n, j["parameters"]["device"], t, io, j))
keys = ["sigma_estimate", "upload", "nlm", "bandpass", "quantize", "kmeans", "particles", "total"]
iok = ["read_s", "gpu_init_s", "gpu_wait_s", "write_labels_tif_s", "write_overlay_png_s", "write_histogram_png_s", "write_particles_csv_s", "write_s"]
print("| run | device | " + " | ".join(keys) + " | " + " | ".join(iok) + " | read+steps+write | clinker ratio | particles agg/clk |")
for n, d, t, io, j in rows:
    s = io["read_s"] + io["gpu_wait_s"] + t["total"] + io["write_s"]
    print(f"| {n} | {d} | " + " | ".join(f"{t.get(k,0):.3f}" for k in keys) + " | " + " | ".join(f"{io[k]:.3f}" for k in iok)
          + f" | {s:.3f} | {j['clinker_ratio']:.6f} | {j['particles']['aggregate']['count']}/{j['particles']['clinker']['count']} |")
if rows:
    p = rows[0][4]["parameters"]
    P, S = p["nlm_patch"], p["nlm_search"]
    n = rows[0][4]["width"] * rows[0][4]["height"]
    bs = P - 1 if p["nlm_mode"] == "fiji" else P
    offs = S * S - 1
    flop = n * offs * (3 * bs * bs + 8)
    print(f"NLM direct-sum arithmetic (what the GPU kernel computes; the CPU uses running box sums): {n} px x {offs} offsets x (3 x {bs}^2 + 8) = {flop:.3e} flop")
    for nm, d, t, io, j in rows:
        if t["nlm"] > 0: print(f"  {nm} ({d}): NLM {t['nlm']:.3f} s -> {flop / t['nlm'] / 1e12:.2f} Tflop/s equivalent")
c = {r[0]: r[4] for r in rows}
if "cpu" in c and "gpu1" in c:
    a, b = c["cpu"], c["gpu1"]
    print("area fractions cpu", a["area_fraction"], "\n              gpu", b["area_fraction"])
PY
for f in seg_gpu1/* ; do ls -la $f; done
