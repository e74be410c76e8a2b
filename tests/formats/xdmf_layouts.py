# Candidate XDMF layouts for particles (Polyvertex) and bonds (Polyline), written for 8 points
# and 5 bonds, and what each reader makes of them (docs/formats.md, "XDMF views", says why the
# views keep two-node Polyline particle cells).
#   python3 xdmf_layouts.py DIR    writes DIR/*.xmf + DIR/d.h5, reads them with meshio
#   xvfb-run -a pvbatch xdmf_layouts.py DIR paraview [LAYOUT READER]    the same with ParaView's
#       three XDMF readers (or one layout with one reader: the Xdmf3 readers abort on mixed_1_i)
import os
import sys

import h5py
import numpy as np

d = sys.argv[1]
os.makedirs(d, exist_ok=True)
NP, NB = 8, 5
BONDS = [[0, 1], [1, 2], [2, 3], [4, 5], [6, 7]]
mixed_spec, mixed_meshio = [], []  # Mixed Polyvertex: "1 1 i" (XDMF model) and "1 i" (meshio)
for i in range(NP):
    mixed_spec += [1, 1, i]
    mixed_meshio += [1, i]
for a, b in BONDS:
    mixed_spec += [2, 2, a, b]
    mixed_meshio += [2, 2, a, b]
with h5py.File(os.path.join(d, "d.h5"), "w") as f:
    f["pos"] = np.arange(3 * NP, dtype=float).reshape(NP, 3)
    f["pos1"] = f["pos"][()] + 1
    f["rad"] = np.arange(NP, dtype=float) + 0.5
    f["pv"] = np.arange(NP, dtype=np.int32)
    f["bonds"] = np.array(BONDS, dtype=np.int32)
    f["bd"] = np.arange(NB, dtype=float)
    f["mixed_spec"] = np.array(mixed_spec, dtype=np.int32)
    f["mixed_meshio"] = np.array(mixed_meshio, dtype=np.int32)


def item(dims, ds, t="Float", p=8):
    return ('<DataItem Dimensions="%s" NumberType="%s" Precision="%d" Format="HDF">d.h5:/%s'
            "</DataItem>" % (dims, t, p, ds))


def attr(n, c, dims, ds):
    return '<Attribute Name="%s" AttributeType="Scalar" Center="%s">%s</Attribute>' % (
        n, c, item(dims, ds))


def geo(ds="pos"):
    return '<Geometry GeometryType="XYZ">%s</Geometry>' % item("%d 3" % NP, ds)


PV_TOPO = ('<Topology TopologyType="Polyvertex" NumberOfElements="%d" NodesPerElement="1">%s'
           "</Topology>" % (NP, item(NP, "pv", "Int", 4)))
PL_TOPO = ('<Topology TopologyType="Polyline" NumberOfElements="%d" NodesPerElement="2">%s'
           "</Topology>" % (NB, item("%d 2" % NB, "bonds", "Int", 4)))


def particles(ds="pos", t=""):
    return ('<Grid Name="particles" GridType="Uniform">' + t + PV_TOPO + geo(ds) +
            attr("radius", "Node", NP, "rad") + "</Grid>")


def bonds(ds="pos", t=""):
    return ('<Grid Name="bonds" GridType="Uniform">' + t + PL_TOPO + geo(ds) +
            attr("bond_diameter", "Cell", NB, "bd") + "</Grid>")


def mixed(ds, n):
    return ('<Grid Name="scene" GridType="Uniform"><Topology TopologyType="Mixed" '
            'NumberOfElements="%d">%s</Topology>' % (NP + NB, item(n, ds, "Int", 4)) + geo() +
            attr("radius", "Node", NP, "rad") + "</Grid>")


steps = "".join('<Grid Name="s%d" GridType="Collection" CollectionType="Spatial">' % k +
                particles(p, '<Time Value="%g"/>' % k) + bonds(p, '<Time Value="%g"/>' % k) +
                "</Grid>" for k, p in enumerate(["pos", "pos1"]))
layouts = {
    "spatial": '<Grid Name="scene" GridType="Collection" CollectionType="Spatial">' +
               particles() + bonds() + "</Grid>",
    "temporal_of_spatial": '<Grid Name="results" GridType="Collection" '
                           'CollectionType="Temporal">' + steps + "</Grid>",
    "two_grids": particles() + bonds(),
    "two_topologies": '<Grid Name="scene" GridType="Uniform">' + PV_TOPO + PL_TOPO + geo() +
                      attr("radius", "Node", NP, "rad") + "</Grid>",
    "mixed_1_1_i": mixed("mixed_spec", len(mixed_spec)),
    "mixed_1_i": mixed("mixed_meshio", len(mixed_meshio)),
}
for name, body in layouts.items():
    with open(os.path.join(d, name + ".xmf"), "w") as f:
        f.write('<?xml version="1.0" ?>\n<Xdmf Version="3.0"><Domain>' + body +
                "</Domain></Xdmf>\n")
print("expected: %d points, %d vertex cells, %d line cells" % (NP, NP, NB))

if sys.argv[2:3] != ["paraview"]:
    import meshio
    for name in layouts:
        fn = os.path.join(d, name + ".xmf")
        try:
            m = meshio.xdmf.read(fn)  # what meshio.read calls, without its sys.exit
            got = " ".join("%s %d" % (c.type, len(c.data)) for c in m.cells)
            print("%-20s meshio.read       points %d cells %s" % (name, len(m.points), got))
        except Exception as e:
            print("%-20s meshio.read       fails (%s: %s)" % (name, type(e).__name__, e))
        try:
            with meshio.xdmf.TimeSeriesReader(fn) as r:
                p, c = r.read_points_cells()
                got = " ".join("%s %d" % (x.type, len(x.data)) for x in c)
                print("%-20s TimeSeriesReader  points %d cells %s steps %d" % (
                    name, len(p), got, r.num_steps))
        except Exception as e:
            print("%-20s TimeSeriesReader  fails (%s: %s)" % (name, type(e).__name__, e))
    sys.exit(0)

from paraview import servermanager, simple
from vtkmodules.vtkCommonDataModel import vtkDataSet

only = sys.argv[3:5]

KIND = {1: "vertex", 2: "polyvertex", 3: "line", 4: "polyline"}
for name in layouts:
    fn = os.path.join(d, name + ".xmf")
    for rd in ("XDMFReader", "Xdmf3ReaderS", "Xdmf3ReaderT"):
        if only and [name, rd] != only:
            continue
        if name == "mixed_1_i" and rd != "XDMFReader" and not only:
            print("%-20s %-17s aborts pvbatch (Assertion `px != 0' failed)" % (name, rd))
            continue
        r = (simple.XDMFReader(FileNames=[fn]) if rd == "XDMFReader"
             else getattr(simple, rd)(FileName=[fn]))
        r.UpdatePipeline()
        out = servermanager.Fetch(r)
        blocks = []
        if out is None:
            blocks = None
        elif isinstance(out, vtkDataSet):
            blocks = [out]
        else:
            it = out.NewIterator()
            it.InitTraversal()
            while not it.IsDoneWithTraversal():
                blocks.append(it.GetCurrentDataObject())
                it.GoToNextItem()
        if blocks is None:
            print("%-20s %-17s fails" % (name, rd))
        else:
            desc = []
            for b in blocks:
                n = {}
                for c in range(b.GetNumberOfCells()):
                    k = KIND.get(b.GetCellType(c), str(b.GetCellType(c)))
                    n[k] = n.get(k, 0) + 1
                desc.append("points %d cells %s" % (b.GetNumberOfPoints(), " ".join(
                    "%s %d" % kv for kv in sorted(n.items())) or "0"))
            print("%-20s %-17s %d block(s): %s" % (name, rd, len(blocks), "; ".join(desc)))
        simple.Delete(r)
