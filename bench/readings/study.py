#!/usr/bin/env python3
"""Readings study of the paper's bond law (docs/validation.md, "Readings study").

usage: bench/readings/study.py --uhpc build/tools/uhpc --meshes data/grains --out DIR
           [--device gpu|cpu] [--jobs N] [--stage calibrate|fatigue|all]
           [--readings cap.keep_stress.current,persistent.keep_force.current,...]
           [--materials uhpc,binder] [--deltas 3,6,8] [--seeds 1,2,3] [--max-cycles N]
           [--specimen cylinder:8,12] [--grading sieve:1,2.5] [--fraction 0.3658]
           [--preset small|table4] [--damping 0.3] [--cycle-period 5e-5] [--dt 1e-8]
           [--deadline-s S] [--scale uhpc=0.01,binder=0.01] [--set KEY=VALUE ...]

--scale skips the calibration and uses the given model.stress_scale per material; each --set
puts a dotted parameter key (e.g. fatigue.protocol=reversal, damping=0) into every run's
parameters (numbers as numbers). fatigue.csv is appended as runs finish.

For each softening reading and material the common factor on Table 4's three stresses
(model.stress_scale) is fitted first by static runs on seed 1 so that the static strength is
Table 2's within 3 %; then every (reading, material, delta, seed) is cycled at S_u / S_l =
0.80 / 0.05 of the static strength of its own specimen (Section 6). Each run is a `uhpc run`;
the results are read back with h5dump (hdf5-tools). Writes DIR/calibration.csv and
DIR/fatigue.csv, one row per run, and never repeats a run whose results file exists.
"""
import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import subprocess
import sys
import time

TABLE2 = {"uhpc": 193.34e6, "binder": 172.00e6}


def h5_attr(path, obj, name):
    out = subprocess.run(["h5dump", "-a", f"{obj}/{name}" if obj else name, path],
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("(0)"):
            v = line.split(":", 1)[1].strip().strip('"')
            return v
    return None


def h5_column(path, name):
    out = subprocess.run(["h5dump", "-d", name, "-y", "-w", "0", path], capture_output=True,
                         text=True).stdout
    data = out.split("DATA {", 1)
    if len(data) < 2:
        return []
    body = data[1].split("}", 1)[0]
    return [float(x) for x in body.replace("\n", " ").split(",") if x.strip()]


def run(args, scene, out, params, protocol):
    if os.path.exists(out):
        return 0.0
    pf = out + ".params.json"
    with open(pf, "w") as f:
        json.dump(params, f)
    t0 = time.time()
    cmd = [args.uhpc, "run", scene, "--out", out, "--params", pf, "--protocol", protocol,
           "--device", args.device, "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.stderr.write(f"FAILED {' '.join(cmd)}\n{r.stderr[-2000:]}\n")
    return time.time() - t0


def put(p, key, value):
    *head, last = key.split(".")
    for k in head:
        p = p.setdefault(k, {})
    p[last] = value


def parse_value(v):
    try:
        return json.loads(v)
    except ValueError:
        return v


def base_params(args, reading, material, scale):
    soft, shrink, base = reading.split(".")
    p = {"damping": args.damping, "dt": args.dt,
         "model": {"softening": soft, "shrink": shrink, "damage_base": base,
                   "stress_scale": scale},
         "output": {"peak_snapshots": False, "snapshot_fractions": False,
                    "checkpoint_every": 0}}
    for kv in args.set:
        k, v = kv.split("=", 1)
        if not k.startswith("fatigue."):
            put(p, k, parse_value(v))
    return p


def static_params(args, reading, material, scale):
    p = base_params(args, reading, material, scale)
    p["static"] = {"platen_speed": 1.0, "max_strain": 0.012, "stop_fraction": 0.8}
    return p


def scenes(args):
    os.makedirs(args.scenes, exist_ok=True)
    todo = []
    for m in args.materials:
        for s in sorted(set(args.seeds) | {1}):  # seed 1 carries the stress-scale calibration
            path = f"{args.scenes}/{m}_s{s}.h5"
            if os.path.exists(path):
                continue
            frac = args.fraction if m == "uhpc" else "0"
            extra = ["--packing-density", args.density] if args.density else []
            if args.preset:
                cmd = [args.uhpc, "pack", "--preset", args.preset, "--seed", str(s), "--out",
                       path, "--quiet"] + ([] if m == "uhpc" else ["--aggregate-fraction", "0"])
            else:
                cmd = [args.uhpc, "pack", "--specimen", args.specimen, "--grading",
                       args.grading, "--aggregate-fraction", str(frac), "--seed", str(s),
                       "--out", path, "--quiet"] + extra
            if m == "uhpc":
                cmd += ["--meshes", args.meshes]
            todo.append(cmd)
    with cf.ThreadPoolExecutor(args.jobs) as ex:
        for r in ex.map(lambda c: subprocess.run(c, capture_output=True, text=True), todo):
            if r.returncode:
                sys.exit("pack failed: " + r.stderr)


def calibrate(args, softening, material):
    """Secant iteration on model.stress_scale for the static strength of seed 1."""
    scene = f"{args.scenes}/{material}_s1.h5"
    target = TABLE2[material]
    reading = f"{softening}.keep_stress.current"
    rows, s = [], 0.01
    pts = []
    for it in range(5):
        out = f"{args.out}/cal/{material}_{softening}_{s:.6g}.h5"
        w = run(args, scene, out, static_params(args, reading, material, s), "static")
        st = float(h5_attr(out, "/summary", "strength_pa") or "nan")
        E = float(h5_attr(out, "/summary", "youngs_modulus_pa") or "nan")
        eps = float(h5_attr(out, "/summary", "breakage_strain") or "nan")
        rows.append([material, softening, s, st, E, eps, w])
        pts.append((s, st))
        if abs(st / target - 1) < 0.03:
            break
        if len(pts) == 1:
            s = s * target / st
        else:
            (s0, y0), (s1, y1) = pts[-2], pts[-1]
            s = s1 + (target - y1) * (s1 - s0) / (y1 - y0) if y1 != y0 else s1 * target / y1
    return s, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--uhpc", required=True)
    ap.add_argument("--meshes", default="data/grains")
    ap.add_argument("--out", required=True)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--stage", default="all")
    ap.add_argument("--readings", default="cap.keep_stress.current")
    ap.add_argument("--materials", default="uhpc,binder")
    ap.add_argument("--deltas", default="3,6,8")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--max-cycles", type=int, default=40)
    ap.add_argument("--specimen", default="cylinder:8,12")
    ap.add_argument("--grading", default="sieve:1,2.5")
    ap.add_argument("--fraction", default="0.3658")
    ap.add_argument("--damping", type=float, default=0.3)
    ap.add_argument("--density", default="")
    ap.add_argument("--preset", default="", help="uhpc pack preset (overrides the geometry)")
    ap.add_argument("--cycle-period", type=float, default=5e-5)
    ap.add_argument("--dt", type=float, default=1e-8)
    ap.add_argument("--deadline-s", type=float, default=1e9)
    ap.add_argument("--scale", default="", help="material=stress_scale,... (skips calibration)")
    ap.add_argument("--scenes", default="", help="scene folder (default OUT/scenes), shared")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE parameter override")
    args = ap.parse_args()
    args.scenes = args.scenes or f"{args.out}/scenes"
    args.materials = args.materials.split(",")
    args.seeds = [int(s) for s in args.seeds.split(",")]
    readings = args.readings.split(",")
    t_end = time.time() + args.deadline_s
    os.makedirs(f"{args.out}/cal", exist_ok=True)
    os.makedirs(f"{args.out}/fat", exist_ok=True)
    scenes(args)
    softs = sorted({r.split(".")[0] for r in readings})
    scale = {}
    calrows = []
    if args.scale:
        given = dict(kv.split("=") for kv in args.scale.split(","))
        scale = {(sf, m): float(given[m]) for sf in softs for m in args.materials}
    else:
        with cf.ThreadPoolExecutor(args.jobs) as ex:
            futs = {ex.submit(calibrate, args, sf, m): (sf, m)
                    for sf in softs for m in args.materials}
            for f in cf.as_completed(futs):
                s, rows = f.result()
                scale[futs[f]] = s
                calrows += rows
    with open(f"{args.out}/calibration.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["material", "softening", "stress_scale", "strength_pa", "youngs_modulus_pa",
                    "breakage_strain", "wall_s"])
        w.writerows(sorted(calrows))
    if args.stage == "calibrate":
        return

    jobs = []
    for rd in readings:
        for m in args.materials:
            for d in [float(x) for x in args.deltas.split(",")]:
                for sd in args.seeds:
                    jobs.append((rd, m, d, sd))

    def one(job):
        rd, m, d, sd = job
        if time.time() > t_end:
            return None
        sc = scale[(rd.split(".")[0], m)]
        scene = f"{args.scenes}/{m}_s{sd}.h5"
        tag = f"{rd}_{m}_d{d:g}_s{sd}"
        st_out = f"{args.out}/fat/static_{rd}_{m}_s{sd}.h5"
        p = base_params(args, rd, m, sc)
        for bt in ("binder", "itz"):
            p.setdefault("bond", {})[bt] = {"delta_n": d, "delta_s": d}
        p["fatigue"] = {"reference_results": os.path.abspath(st_out), "s_upper": 0.8,
                        "s_lower": 0.05, "cycle_period_s": args.cycle_period,
                        "max_cycles": args.max_cycles}
        for kv in args.set:
            k, v = kv.split("=", 1)
            if k.startswith("fatigue."):
                put(p, k, parse_value(v))
        out = f"{args.out}/fat/{tag}.h5"
        w = run(args, scene, out, p, "fatigue")
        if not os.path.exists(out):
            return [rd, m, d, sd, sc, "", "", "", "", "", "", "", w]
        nf = int(float(h5_attr(out, "/summary", "cycles_to_failure") or "-1"))
        ev = h5_column(out, "/cycles/fatigue_events")
        done = len(ev)
        br = [sum(x) for x in zip(h5_column(out, "/cycles/broken_binder"),
                                  h5_column(out, "/cycles/broken_itz"))]
        nb = sum(int(float(h5_attr(out, "/summary", f"n_bonds_{t}") or "0"))
                 for t in ("binder", "itz"))
        strength = float(h5_attr(st_out, "/summary", "strength_pa") or "nan")
        epb = [e / nb for e in ev] if nb else []
        return [rd, m, d, sd, sc, strength, nf, done,
                f"{epb[0]:.4g}" if epb else "", f"{epb[-1]:.4g}" if epb else "",
                f"{br[0]:.0f}" if br else "", f"{br[-1]:.0f}" if br else "", f"{w:.1f}"]

    # the static tests first, once per (reading, material, seed): runs of several deltas share
    # one, and two runs must not write the same results file at once
    statics = sorted({(rd, m, sd) for rd, m, _, sd in jobs})

    def static_one(key):
        rd, m, sd = key
        sc = scale[(rd.split(".")[0], m)]
        run(args, f"{args.scenes}/{m}_s{sd}.h5", f"{args.out}/fat/static_{rd}_{m}_s{sd}.h5",
            static_params(args, rd, m, sc), "static")

    with cf.ThreadPoolExecutor(args.jobs) as ex:
        list(ex.map(static_one, statics))
    path = f"{args.out}/fatigue.csv"
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f, cf.ThreadPoolExecutor(args.jobs) as ex:
        w = csv.writer(f)
        if new:
            w.writerow(["reading", "material", "delta", "seed", "stress_scale",
                        "static_strength_pa", "cycles_to_failure", "cycles_done",
                        "events_per_bond_first_cycle", "events_per_bond_last_cycle",
                        "broken_first_cycle", "broken_last_cycle", "wall_s", "settings"])
        for r in ex.map(one, jobs):
            if r:
                r.append(";".join(args.set + [f"period={args.cycle_period:g}",
                                              f"dt={args.dt:g}", f"damping={args.damping:g}"]))
                w.writerow(r)
                f.flush()
                print(",".join(str(x) for x in r), flush=True)


if __name__ == "__main__":
    main()
