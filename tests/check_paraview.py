#!/usr/bin/python3
"""ParaView's own readers open drydem's XDMF: run under xvfb-run with Debian's python3-paraview.

    xvfb-run -a /usr/bin/python3 check_paraview.py DRYDEM WORK

Runs a small scene with spheres and two platelets (6 frames), the same without platelets, and
builds a small filament (build-scene), then opens run.xdmf, run_platelets.xdmf, scene.xdmf and
scene_platelets.xdmf with the reader OpenDataFile picks (Xdmf3ReaderS
in ParaView 5.11), the Xdmf2 reader (XDMFReader) and Xdmf3ReaderT. For every reader and every
time step it checks the point counts of the particle or the platelet grid, the time, and
that every array equals its dataset in the HDF5 file bitwise.
"""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

binary, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def run(args):
    p = subprocess.run([binary] + args, capture_output=True, text=True)
    assert p.returncode == 0, " ".join(args) + "\n" + p.stdout + p.stderr


# A run with free spheres and two platelets, six frames.
spheres = os.path.join(work, "s.csv")
with open(spheres, "w") as f:
    f.write("id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n")
    k = 0
    for i in range(3):
        for j in range(3):
            f.write("%d,-1,%g,%g,2.5e-7,0.01,0,0,0,0,0,2.5e-7\n" % (k, 2e-6 + i * 6e-7, 2e-6 + j * 6e-7))
            k += 1
bodies = os.path.join(work, "b.csv")
with open(bodies, "w") as f:
    f.write("x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz\n"
            "9e-6,9e-6,5e-6,1,0,0,0,0,0,0,0,0,0\n"
            "9e-6,9e-6,8e-6,0.9238795,0,0.3826834,0,0,0,-0.01,0,0,1e3\n")
cfg = os.path.join(work, "c.toml")
with open(cfg, "w") as f:
    f.write('[scene]\nfile = "%s"\nbodies_file = "%s"\n[box]\nlx = 18e-6\nly = 18e-6\n'
            '[time]\ndt = 1e-10\n[run]\nmax_steps = 50\nmax_time = 1\nprogress = false\n'
            '[output]\nframe_interval = 1e-9\n' % (spheres, bodies))
run(["run", cfg, "--out", os.path.join(work, "run"), "--quiet"])
run(["build-scene", cfg, "--out", os.path.join(work, "scene"), "--scene.kind", "filament",
     "--filament.lz", "6e-6", "--box.lx", "8e-6", "--box.ly", "8e-6"])

from paraview import servermanager as sm  # noqa: E402
import paraview.simple as pv  # noqa: E402
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402

PARTICLE_ARRAYS = {"radius": ("radius",), "id": ("id",), "body": ("body",), "velocity": ("vx", "vy", "vz"),
                   "angular_velocity": ("wx", "wy", "wz"), "force": ("fx", "fy", "fz")}
BODY_ARRAYS = {"quaternion": ("qw", "qx", "qy", "qz"), "p": ("px", "py", "pz"), "velocity": ("vx", "vy", "vz"),
               "angular_velocity": ("wx", "wy", "wz")}


def blocks(data):
    """The leaves of a reader's output: (particles, platelets) told apart by their arrays."""
    leaves = []
    if data.IsA("vtkCompositeDataSet"):
        it = data.NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            leaves.append(it.GetCurrentDataObject())
            it.GoToNextItem()
    else:
        leaves.append(data)
    part = [b for b in leaves if b.GetPointData().GetArray("radius") is not None]
    body = [b for b in leaves if b.GetPointData().GetArray("quaternion") is not None]
    return part, body


def columns(group, names):
    cols = [group[n][:] for n in names]
    return cols[0] if len(cols) == 1 else np.stack(cols, axis=1)


def check_block(label, block, group, arrays, expected_n):
    n = block.GetNumberOfPoints()
    check(n == expected_n, "%s: %d points, expected %d" % (label, n, expected_n))
    if n != expected_n:
        return
    pts = vtk_to_numpy(block.GetPoints().GetData())
    check(np.array_equal(pts, columns(group, ("x", "y", "z"))), label + ": points differ from x, y, z")
    for name, fields in arrays.items():
        a = block.GetPointData().GetArray(name)
        check(a is not None, "%s: no array %s" % (label, name))
        if a is None:
            continue
        got = vtk_to_numpy(a)
        want = columns(group, fields)
        check(got.shape == want.shape and np.array_equal(got, want),
              "%s: array %s differs from %s" % (label, name, "/".join(fields)))
    # The orientation vector of each constituent is its body's p (zero for a free sphere).
    if "body" in arrays and "bodies" in group:
        p = vtk_to_numpy(block.GetPointData().GetArray("p"))
        b = group["body"][:]
        bp = columns(group["bodies"], ("px", "py", "pz"))
        want = np.zeros((len(b), 3))
        want[b >= 0] = bp[b[b >= 0]]
        check(np.array_equal(p, want), label + ": p per constituent is not its body's p")


def open_readers(xdmf):
    return [("OpenDataFile", lambda: pv.OpenDataFile(xdmf)),
            ("XDMFReader", lambda: pv.XDMFReader(FileNames=[xdmf])),
            ("Xdmf3ReaderT", lambda: pv.Xdmf3ReaderT(FileName=[xdmf]))]


def check_file(xdmf, h5, platelets):
    """xdmf holds the particles only; with platelets, NAME_platelets.xdmf the bodies only."""
    f = h5py.File(h5, "r")
    keys = sorted(f["frames"], key=int)
    times = [float(f["frames"][k].attrs["time"]) for k in keys]
    bodies_xdmf = xdmf[:-len(".xdmf")] + "_platelets.xdmf"
    check(os.path.exists(bodies_xdmf) == platelets, "%s: exists %s, expected %s"
          % (bodies_xdmf, os.path.exists(bodies_xdmf), platelets))
    files = [(xdmf, False)] + ([(bodies_xdmf, True)] if platelets else [])
    for fname, of_bodies in files:
        for rname, make in open_readers(fname):
            r = make()
            label0 = "%s %s (%s)" % (os.path.basename(fname), rname, r.GetXMLName())
            print("check_paraview:", label0)
            tv = list(r.TimestepValues) if len(keys) > 1 else times
            check(len(tv) == len(times) and np.allclose(tv, times, rtol=1e-15, atol=0),
                  "%s: times %s, expected %s" % (label0, tv, times))
            for k, t in zip(keys, times):
                r.UpdatePipeline(t)
                part, body = blocks(sm.Fetch(r))
                label = "%s frame %s" % (label0, k)
                g = f["frames"][k]
                if of_bodies:
                    check(len(part) == 0 and len(body) == 1, "%s: %d particle and %d platelet grids, expected 0 and 1"
                          % (label, len(part), len(body)))
                    if body:
                        check_block(label + " platelets", body[0], g["bodies"], BODY_ARRAYS, len(g["bodies"]["x"]))
                else:
                    check(len(part) == 1 and len(body) == 0, "%s: %d particle and %d platelet grids, expected 1 and 0"
                          % (label, len(part), len(body)))
                    if part:
                        check_block(label + " particles", part[0], g, PARTICLE_ARRAYS, len(g["x"]))
            pv.Delete(r)
    f.close()


check_file(os.path.join(work, "run", "run.xdmf"), os.path.join(work, "run", "run.h5"), True)
check_file(os.path.join(work, "scene", "scene.xdmf"), os.path.join(work, "scene", "scene.h5"), True)
# Without platelets there is no platelets file.
run(["run", cfg, "--out", os.path.join(work, "spheres"), "--quiet", "--scene.bodies_file", ""])
check_file(os.path.join(work, "spheres", "run.xdmf"), os.path.join(work, "spheres", "run.h5"), False)
with h5py.File(os.path.join(work, "run", "run.h5"), "r") as f:
    check(len(f["frames"]) >= 5, "the run wrote %d frames, expected at least 5" % len(f["frames"]))

if failures:
    print("check_paraview: FAILED")
    for m in failures[:40]:
        print("  " + m)
    sys.exit(1)
print("check_paraview: every reader, every frame: counts, times and arrays equal the HDF5 file")
