#!/usr/bin/python3
"""A small filament run: its orientation and height diagnostics equal a direct recomputation
from the frames written to run.h5."""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

binary, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
cfg = os.path.join(work, "c.toml")
with open(cfg, "w") as f:
    f.write("""[scene]
kind = "filament"
[filament]
lz = 15e-6
phi_platelets = 0.1
phi_spheres = 0.1
[drying]
enabled = true
front_speed = 5.0
[run]
max_steps = 300
max_time = 1
progress = false
[output]
series_interval = 1e-9
""")
out = os.path.join(work, "out")
p = subprocess.run([binary, "run", cfg, "--out", out], capture_output=True, text=True)
assert p.returncode == 0, p.stdout + p.stderr
s = json.load(open(os.path.join(out, "summary.json")))
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


# Tolerances of the build's precision: a float build stores quaternions to ~1e-7.
single = s["precision"] == "float"
tol_a, tol_th, tol_h, tol_d = (1e-5, 1e-3, 1e-12, 1e-3) if single else (1e-9, 1e-7, 1e-15, 1e-9)


def pvec(g):
    w, x, y, z = (g["bodies"][k][:] for k in ("qw", "qx", "qy", "qz"))
    n = np.sqrt(w * w + x * x + y * y + z * z)   # as the code does
    w, x, y, z = w / n, x / n, y / n, z / n
    # p = R(q) e_x
    return np.stack([w * w + x * x - y * y - z * z, 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=1)


def theta(p):
    return np.degrees(np.arccos(np.minimum(1.0, np.abs(p[:, 2]))))


def thickness(g):
    z, r = g["z"][:], g["radius"][:]
    return np.percentile(z + r, 99) - np.percentile(z - r, 1), np.percentile(z - r, 1)


with h5py.File(os.path.join(out, "run.h5"), "r") as h:
    frames = sorted(h["frames"].keys(), key=int)
    f0, f1 = h["frames"][frames[0]], h["frames"][frames[-1]]
    (H0, B0), (H1, B1) = thickness(f0), thickness(f1)
    bins = 7
    b = np.clip(((f0["bodies"]["z"][:] - B0) / (H0 / bins)).astype(int), 0, bins - 1)
    p1 = pvec(f1)
    ser = h["series"]
    check(abs(ser["time"][-1] - f1.attrs["time"]) < 1e-18, "last series sample is not at the last frame")
    for k in range(bins):
        sel = b == k
        if not sel.any():
            continue
        axx = np.mean(p1[sel, 0] ** 2)
        th = np.mean(theta(p1[sel]))
        check(abs(ser["A_xx_bin%d" % (k + 1)][-1] - axx) < tol_a, "A_xx of bin %d" % (k + 1))
        check(abs(ser["theta_bin%d" % (k + 1)][-1] - th) < tol_th, "theta of bin %d" % (k + 1))
    check(abs(ser["height"][-1] - H1) < tol_h, "height")
    check(abs(ser["bottom"][-1] - B1) < tol_h, "bottom")
    check(abs(s["diagnostics"]["bottom_end_m"] - B1) < tol_h, "end bottom")
    check(abs(s["diagnostics"]["height_start_m"] - H0) < tol_h, "start height")
    check(abs(s["diagnostics"]["shrinkage"] - (H0 - H1) / H0) < 1e-12, "shrinkage")
    d = theta(p1) - theta(pvec(f0))
    check(abs(s["diagnostics"]["delta_theta_deg"]["all"]["mean"] - d.mean()) < tol_d, "mean delta theta")
    check(abs(s["diagnostics"]["delta_theta_deg"]["all"]["median"] - np.median(d)) < tol_d, "median delta theta")
    outer = d[(b == 0) | (b == bins - 1)]
    check(s["diagnostics"]["delta_theta_deg"]["outer"]["n"] == len(outer), "outer count")
    check(abs(s["diagnostics"]["delta_theta_deg"]["outer"]["q1"] - np.percentile(outer, 25)) < tol_d, "outer q1")

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("diagnostics: all checks passed")
