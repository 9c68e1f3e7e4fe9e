#!/usr/bin/python3
"""Runs a small scene and checks run.h5, run.xdmf and summary.json against docs/output.md."""
import json
import os
import re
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
# Where the wall time went: the engine's stages and the rest add up to the run's wall time.
st = s.get("stage_seconds", {})
stages = ["drift", "rebuild", "pairs", "bodies", "kick", "output_and_other"]
check(sorted(k for k in st if k != "fraction") == sorted(stages), "stage_seconds keys %s" % sorted(st))
if sorted(k for k in st if k != "fraction") == sorted(stages):
    check(all(st[k] >= 0 for k in stages), "a negative stage time")
    check(abs(sum(st[k] for k in stages) - s["wall_time_s"]) <= 1e-9 * s["wall_time_s"] + 1e-12,
          "the stages (%g s) do not add up to wall_time_s (%g s)" % (sum(st[k] for k in stages), s["wall_time_s"]))
    check(abs(sum(st["fraction"].values()) - 1) < 1e-9, "the stage fractions do not add up to 1")
    check(st["pairs"] > 0 and st["drift"] > 0 and st["kick"] > 0, "an engine stage took no time: %s" % st)
    # run.log's last line gives the same fractions, in percent (no bodies stage without bodies).
    log = open(os.path.join(out, "run.log")).read()
    m = re.search(r"wall time by stage: (.*); a neighbour rebuild every", log)
    check(m is not None, "run.log has no 'wall time by stage' line")
    if m:
        shown = dict((k.strip().replace(" ", "_"), float(v)) for k, v in re.findall(r"([a-z ]+?) (\d+) %", m.group(1)))
        want = [k for k in stages if k != "bodies" or s["bodies"] > 0]
        check(sorted(shown) == sorted(want), "run.log's stages %s, not %s" % (sorted(shown), sorted(want)))
        for k in want:
            check(abs(shown.get(k, -1) - 100 * st["fraction"][k]) <= 0.5 + 1e-9,
                  "run.log gives %s %s %%, summary.json %.2f %%" % (k, shown.get(k), 100 * st["fraction"][k]))
    check(st["bodies"] == 0, "bodies timed in a scene without bodies")
    check((st["rebuild"] > 0) == (s["neighbor_rebuilds"] > 1), "rebuild time %g with %d rebuilds (one at the start)"
          % (st["rebuild"], s["neighbor_rebuilds"]))
check(abs(s.get("steps_per_rebuild", 0) * s["neighbor_rebuilds"] - s["steps"]) < 1e-6 * s["steps"],
      "steps_per_rebuild is not steps / neighbor_rebuilds")
check(1 <= s.get("neighbor_cell_searches", 0) <= s["neighbor_rebuilds"],
      "neighbor_cell_searches %s not in [1, neighbor_rebuilds]" % s.get("neighbor_cell_searches"))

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
        for vec, comps in [("position", "xyz"), ("velocity", ["vx", "vy", "vz"]),
                           ("angular_velocity", ["wx", "wy", "wz"]), ("force", ["fx", "fy", "fz"])]:
            check(vec in g and g[vec].shape == (48, 3), "frames/%s/%s missing or not (48, 3)" % (k, vec))
            if vec in g:
                check(np.array_equal(g[vec][:], np.stack([g[c][:] for c in comps], 1)),
                      "frames/%s/%s differs from its components" % (k, vec))
        check("p" in g and np.all(g["p"][:] == 0), "frames/%s/p must be zero for free spheres" % k)
    # The file describes itself: root attributes, a unit on every dataset, compressed frames.
    for a in ["drydem_version", "commit", "backend", "precision", "config", "box_lo", "box_hi", "periodic",
              "compression"]:
        check(a in h.attrs, "root attribute %s missing" % a)
    check(h.attrs.get("backend") == s["backend"] and h.attrs.get("precision") == s["precision"],
          "root backend/precision differ from summary.json")
    check(np.allclose(h.attrs.get("box_hi", [0, 0, 0])[:2], [2.4e-6, 2.4e-6]), "box_hi")
    check(list(h.attrs.get("periodic", [])) == [1, 1, 0], "periodic")
    with open(os.path.join(out, "config.toml")) as f:
        check(h.attrs.get("config") == f.read(), "root attribute config differs from config.toml")
    datasets = []
    h.visititems(lambda name, obj: datasets.append((name, obj)) if isinstance(obj, h5py.Dataset) else None)
    check(len(datasets) > 100, "only %d datasets" % len(datasets))
    for name, d in datasets:
        check("units" in d.attrs, "dataset %s has no units attribute" % name)
        if d.is_virtual:
            # The components (x, vx, ...) are views of a column of the vector beside them.
            srcs = d.virtual_sources()
            check(len(srcs) == 1 and srcs[0].file_name == "." and h[srcs[0].dset_name].compression == "gzip",
                  "virtual dataset %s is not a view of a compressed vector in this file" % name)
        else:
            check(d.compression == "gzip" and d.shuffle, "dataset %s is not compressed with shuffle" % name)
    check(h["frames"][frames[0]]["vx"].attrs.get("units") == "m/s", "units of vx")
    check(h["series"]["kinetic_energy"].attrs.get("units") == "J", "units of kinetic_energy")
    # The spheres start moving: the frames hold the evolving state, not copies of the first.
    check(np.abs(h["frames"][frames[-1]]["x"][:] - h["frames"][frames[0]]["x"][:]).max() > 1e-10, "no motion")

    root = ET.parse(os.path.join(out, "run.xdmf")).getroot()
    grids = root.findall("./Domain/Grid[@Name='particles']/Grid")
    check(root.find("./Domain/Grid[@Name='platelets']") is None, "a platelet grid without platelets")
    check(len(grids) == len(frames), "xdmf frames %d vs h5 %d" % (len(grids), len(frames)))
    for item in root.iter("DataItem"):
        fname, path = item.text.strip().split(":")
        check(fname == "run.h5" and path in h, "xdmf refers to missing " + item.text)

# output.compression = 0 writes the same values contiguous and uncompressed; a bad level is refused.
out0 = os.path.join(work, "out0")
p = subprocess.run([binary, "run", cfg, "--out", out0, "--output.compression", "0"], capture_output=True, text=True)
check(p.returncode == 0, "compression 0: exit %d" % p.returncode)
with h5py.File(os.path.join(out, "run.h5"), "r") as h, h5py.File(os.path.join(out0, "run.h5"), "r") as h0:
    g, g0 = h["frames/1"], h0["frames/1"]
    check(g0["position"].compression is None and g0["position"].chunks is None, "compression 0 still compresses")
    check(all(np.array_equal(g[f][:], g0[f][:]) for f in ["x", "vx", "force", "id"]), "compression changes values")
p = subprocess.run([binary, "run", cfg, "--out", os.path.join(work, "bad"), "--output.compression", "12"],
                   capture_output=True, text=True)
check(p.returncode == 2 and "output.compression" in p.stderr, "compression 12 accepted: " + p.stderr)

# Binder bonds (in air, so dried from the start; the lattice's 0.1 um gaps within a 0.12 um
# reach): the frames count each particle's bonds, twice the series' count in all, the XDMF lists
# them, and the summary has the final counts.
outb = os.path.join(work, "outb")
p = subprocess.run([binary, "run", cfg, "--out", outb, "--binder.enabled", "true", "--binder.reach", "1.2e-7",
                    "--fluid.medium", "air", "--run.max_time", "5e-8"], capture_output=True, text=True)
check(p.returncode in (0, 6), "binder run: exit %d: %s" % (p.returncode, p.stderr[-300:]))
if p.returncode in (0, 6):
    with h5py.File(os.path.join(outb, "run.h5"), "r") as h:
        fr = sorted(h["frames"].keys(), key=int)
        per = h["frames"][fr[-1]]["bonds"][:]
        series = h["series"]["bonds"][:]
        check(h["frames"][fr[-1]]["bonds_broken"].shape == per.shape, "binder: no bonds_broken per particle")
        check(series[-1] > 0 and per.sum() == 2 * series[-1],
              "binder: frames count %d bond ends, the series %d bonds" % (per.sum(), series[-1]))
        check("bonds_broken" in h["series"], "binder: no bonds_broken series")
    root = ET.parse(os.path.join(outb, "run.xdmf")).getroot()
    names = {a.get("Name") for a in root.iter("Attribute")}
    check({"bonds", "bonds_broken"} <= names, "binder: run.xdmf does not list bonds: %s" % sorted(names))
    s = json.load(open(os.path.join(outb, "summary.json")))
    check(s["features"]["binder"] is True and s["final"]["bonds"] == series[-1], "binder: summary.json's counts")
with h5py.File(os.path.join(out, "run.h5"), "r") as h:
    check("bonds" not in h["series"] and "bonds" not in h["frames"]["0"], "bonds written without binder")

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("output contract: all checks passed")
