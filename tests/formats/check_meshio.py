# Read a scene .xmf (meshio.read) or a results .xmf (meshio's TimeSeriesReader) and compare every
# field with the HDF5 datasets read by h5py. usage: python3 check_meshio.py scene|results XMF H5
import sys

import h5py
import meshio
import numpy as np

kind, xmf, h5 = sys.argv[1:4]
f = h5py.File(h5, "r")
bad = []


def same(what, got, want):
    got, want = np.asarray(got).ravel(), np.asarray(want).ravel()
    if got.shape != want.shape or not np.array_equal(got, want, equal_nan=True):
        bad.append("%s: %s values differ from the HDF5 data %s" % (what, got.shape, want.shape))


def cells_pad(name, v, np_, fill):
    # bond fields are cell fields: the particle cells (first np) hold `fill`
    return np.concatenate([np.full(np_, fill, dtype=float), np.asarray(v, dtype=float)])


if kind == "scene":
    m = meshio.read(xmf)
    npart = f["particles/position"].shape[0]
    nb = f["bonds/i"].shape[0]
    print("points", len(m.points), "cells", sum(len(c.data) for c in m.cells))
    same("points", m.points, f["particles/position"][()])
    conn = np.concatenate([c.data for c in m.cells])
    same("particle cells", conn[:npart], np.repeat(np.arange(npart), 2))
    same("bond cells", conn[npart:], np.stack([f["bonds/i"][()], f["bonds/j"][()]], axis=1))
    for k in ("radius", "phase", "grain", "clinker_ratio"):
        same(k, m.point_data[k], f["particles/" + k][()])
    cd = {k: np.concatenate(v) for k, v in m.cell_data.items()}
    same("bond_type", cd["bond_type"], cells_pad("", f["bonds/type"][()], npart, -1))
    same("bond_d_init", cd["bond_d_init"], cells_pad("", f["bonds/d_init"][()], npart, np.nan))
    print("point_data", " ".join(sorted(m.point_data)), "cell_data", " ".join(sorted(cd)))
else:
    # every dataset of a results file carries its unit
    nounit = []
    f.visititems(lambda n, o: nounit.append(n)
                 if isinstance(o, h5py.Dataset) and "units" not in o.attrs else None)
    if nounit:
        bad.append("datasets without a units attribute: " + " ".join(nounit))
    snaps = f["snapshots"]
    names = sorted(snaps, key=lambda n: snaps[n].attrs["time_s"])
    with meshio.xdmf.TimeSeriesReader(xmf) as r:
        pts, cells = r.read_points_cells()
        npart = len(pts)
        print("points", npart, "cells", sum(len(c.data) for c in cells), "steps", r.num_steps)
        if r.num_steps != len(names):
            bad.append("%d time steps, HDF5 has %d snapshots" % (r.num_steps, len(names)))
        same("radius in results", f["particles/radius"][()].shape, (npart,))
        for k, n in enumerate(names[: r.num_steps]):
            t, pd, cdl = r.read_data(k)
            g = snaps[n]
            if t != g.attrs["time_s"]:
                bad.append("%s: Time %r, HDF5 time_s %r" % (n, t, g.attrs["time_s"]))
            same(n + " stress_zz", pd["stress_zz"], g["stress_tensor"][()][:, 8])
            same(n + " stress_tensor", pd["stress_tensor"], g["stress_tensor"][()])
            same(n + " phase", pd["phase"], g["phase"][()])
            same(n + " radius", pd["radius"], f["particles/radius"][()])
            cd = {kk: np.concatenate(v) for kk, v in cdl.items()}
            same(n + " bond_diameter", cd["bond_diameter"],
                 cells_pad("", g["bond_diameter"][()], npart, np.nan))
            same(n + " bond_broken", cd["bond_broken"],
                 cells_pad("", g["bond_broken"][()], npart, -1))
            same(n + " bond_type", cd["bond_type"], cells_pad("", g["bond_type"][()], npart, -1))
            same(n + " bond_fatigue_events", cd["bond_fatigue_events"],
                 cells_pad("", g["bond_fatigue_events"][()], npart, -1))
            print("step", k, n, "time", repr(t), "point_data", " ".join(sorted(pd)),
                  "cell_data", " ".join(sorted(cd)))
for b in bad:
    print("MISMATCH:", b)
sys.exit(1 if bad else 0)
