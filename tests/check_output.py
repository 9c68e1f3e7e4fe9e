#!/usr/bin/python3
"""Runs a small scene and checks run.h5, run.xdmf and summary.json against docs/output.md."""
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np

binary, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
cfg = os.path.join(work, "c.toml")
with open(cfg, "w") as f:
    f.write("""[scene]
kind = "lattice"
lattice_nx = 4
lattice_ny = 4
lattice_nz = 3
lattice_speed = 0.01
[box]
lx = 2.4e-6
ly = 2.4e-6
[run]
max_time = 2e-7
progress = false
[output]
frame_interval = 5e-8
series_interval = 1e-8
""")
out = os.path.join(work, "out")
p = subprocess.run([binary, "run", cfg, "--out", out], capture_output=True, text=True)
assert p.returncode == 0, p.stdout + p.stderr

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


for name in ["summary.json", "run.h5", "run.xdmf", "config.toml", "run.log"]:
    check(os.path.exists(os.path.join(out, name)), "missing " + name)
check(not os.path.exists(os.path.join(out, "run.h5.partial")), "run.h5.partial left behind")

# config.toml is the resolved configuration as valid TOML, with typed values.
import tomllib
with open(os.path.join(out, "config.toml"), "rb") as f:
    resolved = tomllib.load(f)
check(resolved["scene"]["kind"] == "lattice", "config.toml scene.kind")
check(resolved["scene"]["lattice_nx"] == 4, "config.toml scene.lattice_nx")
check(resolved["wall"]["enabled"] is True, "config.toml wall.enabled must be a TOML boolean")
check(abs(resolved["box"]["lx"] - 2.4e-6) < 1e-18, "config.toml box.lx")
check("a_xx" not in resolved["filament"], "config.toml: an unset list key must be left out")

s = json.load(open(os.path.join(out, "summary.json")))
for key in ["drydem_version", "backend", "precision", "threads", "status", "particles", "steps",
            "sim_time_s", "wall_time_s", "particle_steps_per_s", "neighbor_rebuilds", "dt_bound_steps",
            "features", "final", "frames", "files"]:
    check(key in s, "summary.json lacks " + key)
check(s["status"] == "completed", "status " + str(s.get("status")))
check(s["particles"] == 48, "particles %s" % s.get("particles"))
check(sum(s["dt_bound_steps"].values()) == s["steps"], "dt bound counts do not add up to the steps")

with h5py.File(os.path.join(out, "run.h5"), "r") as h:
    check(h.attrs.get("complete") == 1.0, "root attribute complete != 1")
    series = h["series"]
    t = series["time"][:]
    check(len(t) >= 10, "series too short: %d" % len(t))
    check(np.all(np.diff(t) > 0), "series time not strictly increasing (duplicate samples?)")
    check(series["v_max"][0] > 0, "the t = 0 sample must measure the initial motion")
    for name in ["dt", "kinetic_energy", "a_max", "v_max", "max_overlap_ratio", "contacts_per_particle",
                 "front_z", "neighbor_rebuilds", "dt_bound"]:
        check(name in series and series[name].shape == t.shape, "series/%s missing or wrong length" % name)
    frames = sorted(h["frames"].keys(), key=int)
    check(len(frames) == s["frames"], "frame count %d vs summary %d" % (len(frames), s["frames"]))
    check(len(frames) >= 4, "expected >= 4 frames, got %d" % len(frames))
    times = [h["frames"][k].attrs["time"] for k in frames]
    check(times[0] == 0.0 and np.all(np.diff(times) > 0), "frame times not increasing from 0")
    check(abs(times[-1] - s["sim_time_s"]) < 1e-15, "last frame is not at the final time")
    for k in frames:
        g = h["frames"][k]
        for fld in ["x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz", "radius", "id", "body"]:
            check(fld in g and g[fld].shape == (48,), "frames/%s/%s missing" % (k, fld))
        check(np.all(np.diff(g["id"][:]) > 0), "frame %s not sorted by id" % k)
        check(np.all(g["body"][:] == -1), "free spheres must have body -1")
        check(np.allclose(g["radius"][:], 0.25e-6), "radius")
    # The spheres start moving: the frames hold the evolving state, not copies of the first.
    check(np.abs(h["frames"][frames[-1]]["x"][:] - h["frames"][frames[0]]["x"][:]).max() > 1e-10, "no motion")

    root = ET.parse(os.path.join(out, "run.xdmf")).getroot()
    grids = root.findall("./Domain/Grid/Grid")
    check(len(grids) == len(frames), "xdmf frames %d vs h5 %d" % (len(grids), len(frames)))
    for item in root.iter("DataItem"):
        fname, path = item.text.strip().split(":")
        check(fname == "run.h5" and path in h, "xdmf refers to missing " + item.text)

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("output contract: all checks passed")
