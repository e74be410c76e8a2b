# pvbatch script: open an XDMF view with ParaView's default reader for .xmf, print what it
# found (reader, points, cells, arrays, time steps), render the last time step coloured by a
# point array to a PNG.  usage: pvbatch pv_render.py FILE.xmf ARRAY OUT.png
import sys
from paraview.simple import (OpenDataFile, Show, Render, SaveScreenshot, GetActiveViewOrCreate,
                             ColorBy, UpdatePipeline, ResetCamera)

xmf, array, png = sys.argv[1], sys.argv[2], sys.argv[3]
r = OpenDataFile(xmf)
tv = r.TimestepValues
times = [tv] if isinstance(tv, float) else list(tv or [])
t = times[-1] if times else 0.0
UpdatePipeline(time=t, proxy=r)
info = r.GetDataInformation()
print("reader", r.GetXMLName())
print("points", info.GetNumberOfPoints())
print("cells", info.GetNumberOfCells())
print("point_arrays", " ".join(sorted(r.PointData.keys())))
print("cell_arrays", " ".join(sorted(r.CellData.keys())))
print("times", " ".join("%.17g" % v for v in times))
rng = r.PointData[array].GetRange() if array in r.PointData.keys() else (0, 0)
print("range", "%.17g %.17g" % rng)
v = GetActiveViewOrCreate("RenderView")
v.ViewSize = [400, 400]
v.ViewTime = t
v.OrientationAxesVisibility = 0
if hasattr(v, "UseColorPaletteForBackground"):
    v.UseColorPaletteForBackground = 0
v.Background = [1, 1, 1]
d = Show(r, v)
# particles as spheres of their radius (the bond cells' points are the particle centres)
d.SetRepresentationType("Point Gaussian")
d.ShaderPreset = "Sphere"
d.ScaleByArray = 1
d.SetScaleArray = ["POINTS", "radius"]
d.GaussianRadius = 1.0
d.UseScaleFunction = 0
ColorBy(d, ("POINTS", array))
d.RescaleTransferFunctionToDataRange(True, False)
# side view: the specimen's axis (z) up the image
v.CameraPosition = [0, -10, 0]
v.CameraFocalPoint = [0, 0, 0]
v.CameraViewUp = [0, 0, 1]
ResetCamera(v)
Render(v)
SaveScreenshot(png, v, ImageResolution=[400, 400])

# the picture: grey-level variance and the bounding box of non-background pixels
from vtkmodules.vtkIOImage import vtkPNGReader
from vtkmodules.util.numpy_support import vtk_to_numpy
pr = vtkPNGReader()
pr.SetFileName(png)
pr.Update()
img = pr.GetOutput()
nx, ny, _ = img.GetDimensions()
a = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(ny, nx, -1)[:, :, :3].astype(float)
print("variance", "%.6g" % a.mean(axis=2).var())
fg = (a < 250).any(axis=2)
rows, cols = fg.any(axis=1).nonzero()[0], fg.any(axis=0).nonzero()[0]
if len(rows):
    print("silhouette", rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1)
else:
    print("silhouette 0 0")
