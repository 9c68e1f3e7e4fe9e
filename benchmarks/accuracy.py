#!/usr/bin/python3
"""drydem accuracy benchmark: the error of a run against what it costs.

A fixed small drying scene (the demo's physics on a 5 x 5 x 5 um RVE, platelets of aspect ratio
5) and a head-on impact of two spheres are run with each setting below; every observable is
compared with a reference run at time.safety = 0.002, a step ten times finer than the old
default's (0.02) and 25 times finer than the default's (0.05; the contact bound sets the step
in these scenes, so every step is that much shorter):

  time.safety    0.005 0.01 0.02 0.05 0.1 0.2          (double, default skin)
  neighbor.skin  2.5e-8 1e-7 2e-7 m                    (double, default safety)
  precision      float at safety 0.02 and 0.05          (needs --drydem-float)

Observables: per-platelet Delta theta (RMS over the platelets of the difference to the
reference, degrees), shrinkage S and Delta phi (absolute differences), the restitution e of
the head-on impact (absolute difference). The drying observables hang on discrete events (the
front passing a particle, a bridge rupturing, a contact opening), so they do not converge
smoothly with the step: the `floor` row is the reference with the front 1e-5 faster (its
arrival at each particle moves by about two reference steps), the spread that no choice of
step can remove. Rounding alone (another thread count, list type or skin) changes S by 1e-12.

Writes DIR/accuracy.json (also to stdout), DIR/accuracy.md and DIR/accuracy.png, and the run
folders under DIR/runs/. Uses Debian's numpy, h5py and matplotlib (/usr/bin/python3).

  /usr/bin/python3 benchmarks/accuracy.py --drydem build/drydem --drydem-float build-float/drydem --out out/accuracy
  --quick: a smaller scene and fewer settings (the test tests/check_accuracy.sh)
  --replot: redo the recommendation and rewrite accuracy.md and accuracy.png from DIR/accuracy.json
"""
import argparse
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_SAFETY = 0.05         # time.safety's default (chosen from this study; it was 0.02)
REFERENCE_SAFETY = 0.002      # ten times finer than 0.02, 25 times finer than the default
DEFAULT_SKIN = 5e-8
FLOOR_FRONT_SPEED = 1.00001   # the demo's front is 1 m/s

# What a setting must reach to be called accurate enough: absolute errors in S, Delta phi and
# e, RMS error in Delta theta (degrees); raised to twice the chaos floor where that is larger.
TOLERANCE = {"S": 0.01, "delta_phi": 0.01, "delta_theta_rms_deg": 0.5, "restitution": 0.005}


def drying_args(quick):
    return [os.path.join(ROOT, "configs", "demo.toml"),
            "--filament.lz", "3e-6" if quick else "5e-6", "--platelet.aspect_ratio", "5",
            "--box.lx", "5e-6", "--box.ly", "5e-6", "--run.max_time", "2e-6" if quick else "7e-6",
            "--output.frame_interval", "0", "--output.series_interval", "1e-7",
            # Errors are compared at one time: run to max_time, not to the demo's stop criterion.
            "--run.stop_speed", "0"]


R = 0.25e-6          # sphere radius of the head-on impact, m
V_REL = 1.0          # approach speed, m/s
GAP = 5e-9           # start gap, m


def head_on_args(csv):
    # The demo's material (E = 1e8 Pa, contact viscosity 0.1 Pa s, friction), nothing else:
    # no plate, gravity, fluid, bridges or front; an open box.
    return [os.path.join(ROOT, "configs", "demo.toml"), "--scene.kind", "file", "--scene.file", csv,
            "--box.periodic", "false", "--wall.enabled", "false", "--gravity.enabled", "false",
            "--fluid.drag", "false", "--bridge.enabled", "false", "--drying.enabled", "false",
            "--run.max_time", "6e-8", "--output.frame_interval", "0", "--output.series_interval", "0",
            "--run.stop_speed", "0"]


def write_head_on_csv(path):
    x = R + GAP / 2
    with open(path, "w") as f:
        f.write("id,body,x,y,z,vx,vy,vz,wx,wy,wz,radius\n")
        f.write("0,-1,%.17g,0,0,%.17g,0,0,0,0,0,%.17g\n" % (-x, V_REL / 2, R))
        f.write("1,-1,%.17g,0,0,%.17g,0,0,0,0,0,%.17g\n" % (x, -V_REL / 2, R))


def run(binary, args, out, extra, threads):
    cmd = [binary, "run"] + args + extra + ["--run.threads", str(threads), "--run.progress", "false",
                                            "--run.checkpoint_interval", "0", "--out", out]
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if p.returncode != 0:
        sys.exit("accuracy: a run failed (exit %d): %s\n%s" % (p.returncode, " ".join(cmd), p.stdout[-2000:]))
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def frames(out):
    h = h5py.File(os.path.join(out, "run.h5"), "r")
    keys = sorted(h["frames"].keys(), key=int)
    return h, h["frames"][keys[0]], h["frames"][keys[-1]]


def theta_deg(g):
    b = g["bodies"]
    return np.degrees(np.arccos(np.minimum(1.0, np.abs(b["pz"][:]))))


def drying_observables(out, summary):
    h, f0, f1 = frames(out)
    with h:
        t0, t1 = theta_deg(f0), theta_deg(f1)
    d = summary["diagnostics"]
    return {"S": d["shrinkage"], "delta_phi": d["delta_phi"], "theta_start": t0, "delta_theta": t1 - t0}


def restitution(out):
    h, f0, f1 = frames(out)
    with h:
        ids = f1["id"][:]
        vx = f1["vx"][:]
        v0, v1 = vx[ids == 0][0], vx[ids == 1][0]
        if f1["x"][:][ids == 1][0] - f1["x"][:][ids == 0][0] < 2 * R:
            sys.exit("accuracy: the head-on pair is still in contact at the end of its run")
    return (v1 - v0) / V_REL


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--drydem", default=os.path.join(ROOT, "build", "drydem"), help="double-precision binary")
    ap.add_argument("--drydem-float", default="", help="float-precision binary (DRYDEM_PRECISION=float); rows skipped without it")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "accuracy"))
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--quick", action="store_true", help="a smaller scene; the reference, the floor, safety 0.02 and 0.1 (and float at 0.02)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="runs of each setting but the reference and the floor; the median wall time is kept (results are bitwise the same)")
    ap.add_argument("--replot", action="store_true", help="only rewrite accuracy.md and accuracy.png from OUT/accuracy.json")
    a = ap.parse_args()
    if a.replot:
        with open(os.path.join(a.out, "accuracy.json")) as f:
            res = json.load(f)
        res["recommended"] = recommend(res["rows"])
        with open(os.path.join(a.out, "accuracy.json"), "w") as f:
            json.dump(res, f, indent=2)
        write_markdown(res, os.path.join(a.out, "accuracy.md"))
        plot(res, os.path.join(a.out, "accuracy.png"))
        return
    for b in [a.drydem] + ([a.drydem_float] if a.drydem_float else []):
        if not os.access(b, os.X_OK):
            sys.exit("accuracy: %s is not an executable drydem binary (build it with scripts/build)" % b)
    os.makedirs(os.path.join(a.out, "runs"), exist_ok=True)
    csv = os.path.join(a.out, "runs", "head-on.csv")
    write_head_on_csv(csv)

    # (name, knob, value, precision, extra arguments)
    settings = [("reference", "time.safety", REFERENCE_SAFETY, "double", ["--time.safety", str(REFERENCE_SAFETY)]),
                ("floor", "drying.front_speed", FLOOR_FRONT_SPEED, "double",
                 ["--time.safety", str(REFERENCE_SAFETY), "--drying.front_speed", repr(FLOOR_FRONT_SPEED)])]
    safeties = [0.02, 0.1] if a.quick else [0.005, 0.01, 0.02, 0.05, 0.1, 0.2]
    skins = [] if a.quick else [2.5e-8, 1e-7, 2e-7]
    floats = ([0.02] if a.quick else [0.02, 0.05]) if a.drydem_float else []
    for s in safeties:
        settings.append(("safety-%g" % s, "time.safety", s, "double", ["--time.safety", str(s)]))
    for k in skins:
        settings.append(("skin-%g" % k, "neighbor.skin", k, "double", ["--neighbor.skin", str(k)]))
    for s in floats:
        settings.append(("float-safety-%g" % s, "precision", s, "float", ["--time.safety", str(s)]))

    rows, ref = [], None
    for name, knob, value, prec, extra in settings:
        binary = a.drydem_float if prec == "float" else a.drydem
        print("accuracy: %s" % name, file=sys.stderr, flush=True)
        dry_dir = os.path.join(a.out, "runs", name)
        sm = run(binary, drying_args(a.quick), dry_dir, extra, a.threads)
        walls = [sm["wall_time_s"]]
        for _ in range(0 if name in ("reference", "floor") or a.quick else a.repeats - 1):
            again = run(binary, drying_args(a.quick), dry_dir + "-again", extra, a.threads)
            if again["diagnostics"] != sm["diagnostics"]:
                sys.exit("accuracy: %s gave another result when run again" % name)
            walls.append(again["wall_time_s"])
        if len(walls) > 1:
            sm["wall_time_s"] = float(np.median(walls))
        obs = drying_observables(dry_dir, sm)
        hsm = run(binary, head_on_args(csv), os.path.join(a.out, "runs", name + "-head-on"), extra, a.threads)
        e = restitution(os.path.join(a.out, "runs", name + "-head-on"))
        row = {"name": name, "knob": knob, "value": value, "precision": prec,
               "safety": float(extra[extra.index("--time.safety") + 1]) if "--time.safety" in extra else DEFAULT_SAFETY,
               "skin": float(extra[extra.index("--neighbor.skin") + 1]) if "--neighbor.skin" in extra else DEFAULT_SKIN,
               "wall_s": sm["wall_time_s"], "wall_s_runs": walls, "steps": sm["steps"], "particles": sm["particles"],
               "particle_steps_per_s": sm["particle_steps_per_s"], "dt_bound_steps": sm["dt_bound_steps"],
               "head_on_steps": hsm["steps"],
               "S": obs["S"], "delta_phi": obs["delta_phi"], "restitution": e,
               "delta_theta_mean_deg": float(np.mean(obs["delta_theta"])) if len(obs["delta_theta"]) else None}
        if ref is None:
            ref = dict(row, delta_theta=obs["delta_theta"], theta_start=obs["theta_start"])
        else:
            if len(obs["theta_start"]) != len(ref["theta_start"]) or \
                    np.max(np.abs(obs["theta_start"] - ref["theta_start"]), initial=0) > 1e-3:
                sys.exit("accuracy: %s does not start from the reference's platelets" % name)
        row["error"] = {"S": abs(row["S"] - ref["S"]), "delta_phi": abs(row["delta_phi"] - ref["delta_phi"]),
                        "delta_theta_rms_deg": float(np.sqrt(np.mean((obs["delta_theta"] - ref["delta_theta"]) ** 2)))
                        if len(obs["delta_theta"]) else 0.0,
                        "restitution": abs(e - ref["restitution"])}
        rows.append(row)

    floor = next(r for r in rows if r["name"] == "floor")["error"]
    tol = {k: max(v, 2 * floor[k]) for k, v in TOLERANCE.items()}
    for r in rows:
        r["within_tolerance"] = all(r["error"][k] <= tol[k] for k in tol)

    rec = recommend(rows)

    result = {"benchmark": "accuracy", "scene": "demo physics on a %s RVE (bridge.pairs one_dried, E = 1e8 Pa)"
              % ("5 x 5 x 3 um" if a.quick else "5 x 5 x 5 um"), "drying_args": drying_args(a.quick)[1:],
              "head_on": {"radius_m": R, "approach_speed_m_per_s": V_REL},
              "threads": a.threads, "quick": a.quick, "tolerance": tol, "floor": floor,
              "reference": {"time.safety": REFERENCE_SAFETY, "dt_bound_steps": ref["dt_bound_steps"]},
              "rows": rows, "recommended": rec}
    with open(os.path.join(a.out, "accuracy.json"), "w") as f:
        json.dump(result, f, indent=2)
    write_markdown(result, os.path.join(a.out, "accuracy.md"))
    plot(result, os.path.join(a.out, "accuracy.png"))
    print(json.dumps(result, indent=2))


def recommend(rows):
    """The step: the largest safety that is within tolerance together with every finer one (the
    errors jump about, and a lucky coarse step should not win). The skin: the fastest whose
    observables equal the default skin's (to 1e-9; a skin changes only the rounding), and only
    if it is at least 10 % faster than the default (less is this machine's noise). Float: only
    where it is within tolerance and at least 1.3 times faster than double at the same step
    (the precision is a build option, DRYDEM_PRECISION)."""
    steps = sorted((r for r in rows if r["knob"] == "time.safety" and r["name"] != "reference"),
                   key=lambda r: r["value"])
    rec_safety = None
    for r in steps:
        if not r["within_tolerance"]:
            break
        rec_safety = r["value"]
    base = next((r for r in rows if r["knob"] == "time.safety" and r["value"] == DEFAULT_SAFETY), None)
    rec_skin = DEFAULT_SKIN
    if base:
        def same(r):
            return all(abs(r[k] - base[k]) <= 1e-9 * max(abs(base[k]), 1e-30) for k in ("S", "delta_phi", "restitution"))
        skins = [r for r in rows if r["knob"] == "neighbor.skin" and r["name"] != "floor" and same(r)]
        best = min(skins, key=lambda r: r["wall_s"], default=None)
        if best and best["wall_s"] < 0.9 * base["wall_s"]:
            rec_skin = best["skin"]
    float_cmp = []
    for r in rows:
        if r["precision"] != "float":
            continue
        d = next((x for x in rows if x["knob"] == "time.safety" and x["value"] == r["value"]), None)
        if d:
            float_cmp.append({"time.safety": r["value"], "within_tolerance": r["within_tolerance"],
                              "speedup_over_double": d["wall_s"] / r["wall_s"]})
    return {"time.safety": rec_safety if rec_safety is not None else DEFAULT_SAFETY, "neighbor.skin": rec_skin,
            "precision": "float" if any(f["within_tolerance"] and f["speedup_over_double"] >= 1.3 for f in float_cmp)
            else "double", "float": float_cmp}


def write_markdown(res, path):
    L = ["# drydem accuracy: error against run time", "",
         "Scene: %s, %d threads; errors against the reference (time.safety = %g, every step set by the "
         "contact bound: %s). Floor: the reference with the front 1e-5 faster." %
         (res["scene"], res["threads"], res["reference"]["time.safety"], res["reference"]["dt_bound_steps"]), "",
         "| setting | precision | safety | skin / m | steps | wall / s | particle-steps/s | S | err S | "
         "delta phi | err delta phi | err delta theta (RMS, deg) | e | err e | within tolerance |",
         "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in res["rows"]:
        e = r["error"]
        L.append("| %s | %s | %g | %g | %d | %.2f | %.3g | %.4f | %.2g | %.4f | %.2g | %.2g | %.5f | %.2g | %s |" % (
            r["name"], r["precision"], r["safety"], r["skin"], r["steps"], r["wall_s"], r["particle_steps_per_s"],
            r["S"], e["S"], r["delta_phi"], e["delta_phi"], e["delta_theta_rms_deg"], r["restitution"],
            e["restitution"], "yes" if r["within_tolerance"] else "no"))
    t = res["tolerance"]
    L += ["", "Tolerance (the larger of the target and twice the floor): S %.3g, delta phi %.3g, "
          "delta theta %.3g deg, e %.3g." % (t["S"], t["delta_phi"], t["delta_theta_rms_deg"], t["restitution"]),
          "", "Recommended: time.safety = %g, neighbor.skin = %g m, %s precision." % (
              res["recommended"]["time.safety"], res["recommended"]["neighbor.skin"], res["recommended"]["precision"]), ""]
    with open(path, "w") as f:
        f.write("\n".join(L))


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = [("S", "|S - S_ref|"), ("delta_phi", "|delta phi - ref|"),
             ("delta_theta_rms_deg", "delta theta, RMS error / deg"), ("restitution", "|e - e_ref| (head-on)")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5))
    styles = {"time.safety": ("o-", "C0", "time.safety (double)"), "neighbor.skin": ("s", "C1", "neighbor.skin"),
              "precision": ("^", "C2", "float")}
    for ax, (k, label) in zip(axes.flat, names):
        for knob, (m, c, lab) in styles.items():
            rs = [r for r in res["rows"] if r["knob"] == knob and r["name"] not in ("reference", "floor")]
            if not rs:
                continue
            rs.sort(key=lambda r: r["wall_s"])
            ys = [max(r["error"][k], 1e-16) for r in rs]
            ax.plot([r["wall_s"] for r in rs], ys, m, color=c, label=lab)
            for r, y in zip(rs, ys):
                ax.annotate("%g" % r["value"], (r["wall_s"], y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if res["floor"][k] > 0:
            ax.axhline(res["floor"][k], color="grey", ls=":", label="floor (front 1e-5 faster)")
        ax.axhline(res["tolerance"][k], color="red", ls="--", lw=0.8, label="tolerance")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time of the drying run / s")
        ax.set_ylabel(label)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("drydem work-precision: %s" % res["scene"], fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
