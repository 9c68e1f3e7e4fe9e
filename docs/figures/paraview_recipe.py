#!/usr/bin/python3
"""The README's ParaView recipe, step by step, saved as a PNG.

    xvfb-run -a /usr/bin/python3 docs/figures/paraview_recipe.py RUN.xdmf OUT.png [--time T]

1. open the XDMF with the reader ParaView picks, 2. Glyph: spheres scaled by radius (factor 2,
a unit glyph's diameter is 1), 3. colour by body. The last frame unless --time is given.
"""
import argparse

import paraview.simple as pv

ap = argparse.ArgumentParser()
ap.add_argument("xdmf")
ap.add_argument("png")
ap.add_argument("--time", type=float)
a = ap.parse_args()

reader = pv.OpenDataFile(a.xdmf)                       # 1. open (default reader)
t = a.time if a.time is not None else reader.TimestepValues[-1]
glyph = pv.Glyph(Input=reader, GlyphType="Sphere")     # 2. Glyph by radius
glyph.OrientationArray = ["POINTS", "No orientation array"]
glyph.ScaleArray = ["POINTS", "radius"]
glyph.ScaleFactor = 2.0
glyph.GlyphMode = "All Points"
glyph.GlyphType.ThetaResolution = 12
glyph.GlyphType.PhiResolution = 12

view = pv.GetActiveViewOrCreate("RenderView")
view.ViewSize = [1000, 800]
view.ViewTime = t
view.Background = [1, 1, 1]
try:
    view.UseColorPaletteForBackground = 0
except AttributeError:
    pass
view.OrientationAxesVisibility = 1
shown = pv.Show(glyph, view)
pv.ColorBy(shown, ("POINTS", "body"))                  # 3. colour by body
lut = pv.GetColorTransferFunction("body")
lut.ApplyPreset("Rainbow Uniform", True)
shown.SetScalarBarVisibility(view, True)
bar = pv.GetScalarBar(lut, view)
bar.Title = "body (-1: free sphere)"
bar.ComponentTitle = ""
bar.TitleColor = [0, 0, 0]
bar.LabelColor = [0, 0, 0]
view.CameraPosition = [1, -1.6, 0.9]
view.CameraViewUp = [0, 0, 1]
view.ResetCamera()
pv.Render(view)
view.ResetCamera()
pv.SaveScreenshot(a.png, view, ImageResolution=[1000, 800])
print("paraview_recipe: wrote %s (t = %.4g s)" % (a.png, t))
