# pvbatch script: open each XDMF view with every XDMF reader of ParaView (XDMFReader, the legacy
# one; Xdmf3ReaderS, the default for .xmf; Xdmf3ReaderT) and compare what each reads, at every
# time step, with the HDF5 datasets read by h5py: point and cell counts, the cell types and
# connectivity, every point and cell array.
# usage: pvbatch pv_readers.py scene|results XMF H5 [scene|results XMF H5 ...]
import sys

import h5py
import numpy as np
from paraview import servermanager, simple
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import vtkDataSet

VTK_POLY_LINE = 4
bad = []


def same(what, got, want):
    got, want = np.asarray(got, dtype=float).ravel(), np.asarray(want, dtype=float).ravel()
    if got.shape != want.shape or not np.array_equal(got, want, equal_nan=True):
        bad.append("%s: %s values differ from the HDF5 data %s" % (what, got.shape, want.shape))


def pad(v, n, fill):
    # bond fields are cell fields: the particle cells (first n) hold `fill`
    return np.concatenate([np.full(n, fill, dtype=float), np.asarray(v, dtype=float)])


def one_block(d, what):
    if isinstance(d, vtkDataSet):
        return d
    bad.append("%s: a %s, not one grid" % (what, d.GetClassName()))
    return None


def expected(kind, f, snap):
    """points, connectivity (N+M) x 2, point arrays, cell arrays of one grid, from the HDF5 file"""
    n = f["particles/radius"].shape[0]
    conn = np.concatenate([np.repeat(np.arange(n), 2).reshape(n, 2),
                           np.stack([f["bonds/i"][()], f["bonds/j"][()]], axis=1)])
    pd = {k: f["particles/" + k][()] for k in ("radius", "grain", "clinker_ratio")}
    if kind == "scene":
        pd["phase"] = f["particles/phase"][()]
        cd = {"bond_type": pad(f["bonds/type"][()], n, -1),
              "bond_d_init": pad(f["bonds/d_init"][()], n, np.nan)}
        return f["particles/position"][()], conn, pd, cd
    g = f["snapshots"][snap]
    pd.update(phase=g["phase"][()], stress_zz=g["stress_tensor"][()][:, 8],
              stress_tensor=g["stress_tensor"][()])
    cd = {"bond_type": pad(g["bond_type"][()], n, -1),
          "bond_diameter": pad(g["bond_diameter"][()], n, np.nan),
          "bond_broken": pad(g["bond_broken"][()], n, -1),
          "bond_fatigue_events": pad(g["bond_fatigue_events"][()], n, -1)}
    return g["position"][()], conn, pd, cd


args = sys.argv[1:]
for a in range(0, len(args), 3):
    kind, xmf, h5 = args[a:a + 3]
    f = h5py.File(h5, "r")
    if kind == "scene":
        steps = [(None, None)]
    else:
        snaps = f["snapshots"]
        steps = sorted(((snaps[s].attrs["time_s"], s) for s in snaps), key=lambda x: x[0])
    for rd in ("XDMFReader", "Xdmf3ReaderS", "Xdmf3ReaderT"):
        r = (simple.XDMFReader(FileNames=[xmf]) if rd == "XDMFReader"
             else getattr(simple, rd)(FileName=[xmf]))
        tv = r.TimestepValues
        times = [tv] if isinstance(tv, float) else list(tv or [])
        if kind == "results":
            same("%s %s time values" % (xmf, rd), times, [t for t, _ in steps])
        for t, snap in steps:
            what = "%s %s %s" % (xmf, rd, snap or "")
            r.UpdatePipeline(time=t if t is not None else 0.0)
            d = one_block(servermanager.Fetch(r), what)
            if d is None:
                continue
            pts, conn, pd, cd = expected(kind, f, snap)
            ncell = d.GetNumberOfCells()
            print(rd, kind, snap or "-", "points", d.GetNumberOfPoints(), "cells", ncell)
            same(what + " points", vtk_to_numpy(d.GetPoints().GetData()), pts)
            types = [d.GetCellType(c) for c in range(ncell)]
            if types != [VTK_POLY_LINE] * len(conn):
                bad.append("%s: %d cells, not %d two-node polylines" % (what, ncell, len(conn)))
            else:
                got = [[d.GetCell(c).GetPointId(k) for k in range(d.GetCell(c).GetNumberOfPoints())]
                       for c in range(ncell)]
                same(what + " connectivity", [x for c in got for x in c] if all(
                    len(c) == 2 for c in got) else [], conn)
            for data, want, center in ((d.GetPointData(), pd, "point"), (d.GetCellData(), cd, "cell")):
                names = sorted(data.GetArrayName(i) for i in range(data.GetNumberOfArrays())
                               if not data.GetArrayName(i).startswith("vtk"))
                if names != sorted(want):
                    bad.append("%s: %s arrays %s, expected %s" % (what, center, names, sorted(want)))
                for k in want:
                    if data.GetArray(k) is not None:
                        same("%s %s" % (what, k), vtk_to_numpy(data.GetArray(k)), want[k])
        simple.Delete(r)
for b in bad:
    print("MISMATCH:", b)
print("pv_readers:", "ok" if not bad else "%d mismatches" % len(bad))
sys.exit(1 if bad else 0)
