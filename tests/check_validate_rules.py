#!/usr/bin/python3
"""The verdict rules of scripts/validate on made-up numbers whose verdict is known, and its
helpers against a brute-force count: a rule that could not say 'reproduced', 'not reproduced'
or 'inconclusive' where it should is a defect of the study, not of drydem."""
import importlib.machinery
import importlib.util
import math
import os
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
loader = importlib.machinery.SourceFileLoader("validate", os.path.join(here, "..", "scripts", "validate"))
spec = importlib.util.spec_from_loader("validate", loader)
v = importlib.util.module_from_spec(spec)
loader.exec_module(v)

bad = []


def check(what, got, want):
    if got != want:
        bad.append(f"{what}: {got!r}, want {want!r}")


def st(value, spread, n=3):
    return {"value": value, "spread": spread, "n": n}


# F1: flat at 0.18 is reproduced; a step of 0.1 between heights is not; 2 seeds is inconclusive;
# flat but at 0.3 is not.
check("F1 flat", v.verdict_f1({8e-6: st(0.18, 0.01), 16e-6: st(0.19, 0.01)})[0], "reproduced")
check("F1 step", v.verdict_f1({8e-6: st(0.18, 0.01), 16e-6: st(0.28, 0.01)})[0], "not reproduced")
check("F1 seeds", v.verdict_f1({8e-6: st(0.18, 0.01, 2), 16e-6: st(0.18, 0.01)})[0], "inconclusive")
check("F1 value", v.verdict_f1({8e-6: st(0.30, 0.01), 16e-6: st(0.30, 0.01)})[0], "not reproduced")
# A difference within twice the combined standard error is no dependence, even above 0.03.
check("F1 noise", v.verdict_f1({8e-6: st(0.15, 0.05), 16e-6: st(0.20, 0.05)})[0], "reproduced")

# F2: the paper's pattern, its maximum elsewhere, and the aspect ratios the wrong way round.
def grid(peak, dense, scale):
    g = {}
    for pl in (0.1, 0.2, 0.3):
        for sp in (0.1, 0.3):
            g[(pl, sp)] = st(scale * (0.1 if pl < 0.25 else dense), 0.005)
    g[peak] = st(scale * 0.2, 0.005)
    return g
paper = {5.0: grid((0.1, 0.3), 0.02, 1.5), 12.0: grid((0.1, 0.3), 0.02, 1.0)}
check("F2 paper", v.verdict_f2(paper)[0], "reproduced")
check("F2 peak", v.verdict_f2({5.0: grid((0.2, 0.1), 0.02, 1.5), 12.0: grid((0.1, 0.3), 0.02, 1.0)})[0],
      "not reproduced")
check("F2 ratio", v.verdict_f2({5.0: grid((0.1, 0.3), 0.02, 1.0), 12.0: grid((0.1, 0.3), 0.02, 1.5)})[0],
      "not reproduced")
check("F2 dense", v.verdict_f2({5.0: grid((0.1, 0.3), 0.15, 1.5), 12.0: grid((0.1, 0.3), 0.15, 1.0)})[0],
      "not reproduced")

# The maximum one grid point away but within twice the combined standard error: still the paper's.
near = {k: dict(g) for k, g in paper.items()}
for k in near:
    near[k][(0.2, 0.3)] = st(near[k][(0.1, 0.3)]["value"] * 1.05, 0.02)
    near[k][(0.1, 0.3)] = st(near[k][(0.1, 0.3)]["value"], 0.02)
check("F2 within noise", v.verdict_f2(near)[0], "reproduced")
part = {k: {c: x for c, x in g.items() if c[0] < 0.25} for k, g in paper.items()}
check("F2 partial grid", v.verdict_f2(part)[0], "inconclusive")

# F3: +-5 deg with r_e = 5 the other way is reproduced; 0.5 deg is not; signs in the noise are
# inconclusive; the same sign, significant, is not.
def ratios(m5, m12, half, spread=0.1):
    return {5.0: {"median": st(m5, spread), "outer": st(m5, spread), "inner": st(m5, spread), "half": st(half, 0.5)},
            12.0: {"median": st(m12, spread), "outer": st(m12, spread), "inner": st(m12, spread),
                   "half": st(half, 0.5)}}
check("F3 paper", v.verdict_f3(ratios(-1.0, 1.0, 5.0), 0.1)[0], "reproduced")
check("F3 small", v.verdict_f3(ratios(-1.0, 1.0, 0.5), 0.1)[0], "not reproduced")
check("F3 noise", v.verdict_f3(ratios(-0.05, 0.05, 5.0, spread=1.0), 0.1)[0], "inconclusive")
check("F3 same", v.verdict_f3(ratios(1.0, 1.0, 5.0), 0.1)[0], "not reproduced")

# F4: within 1 deg is reproduced; a 3 deg step beyond the noise is not.
check("F4 flat", v.verdict_f4({8e-6: st(0.1, 0.2), 16e-6: st(0.3, 0.2)})[0], "reproduced")
check("F4 step", v.verdict_f4({8e-6: st(0.1, 0.2), 16e-6: st(3.1, 0.2)})[0], "not reproduced")

# Paired differences: by seed, not by position.
base = [{"params": {v.SEED: s}, "S": 0.1 * s} for s in (1, 2, 3)]
other = [{"params": {v.SEED: s}, "S": 0.1 * s + 0.01} for s in (3, 1, 2)]
p = v.paired(base, other, "S")
if not (abs(p["value"] - 0.01) < 1e-12 and p["spread"] < 1e-12 and p["n"] == 3):
    bad.append(f"paired: {p}")

# The balance overlap: (2/3) E/(1-nu^2) sqrt(R/2) h^1.5 = 2 pi gamma R, solved by hand for 1e7.
h = v.balance_overlap(1e7) * 0.25e-6
f_hertz = (2 / 3) * 1e7 / (1 - 0.0625) * math.sqrt(0.125e-6) * h ** 1.5
if abs(f_hertz / (2 * math.pi * 0.072 * 0.25e-6) - 1) > 1e-12:
    bad.append(f"balance_overlap: Hertz {f_hertz} against the bridge")

# The affine reference on a made-up frame: p at 60 deg from z, S = 0.18, gives
# atan(tan 60 deg / 0.82) - 60 deg = 4.67 deg.
try:
    import h5py
    import tempfile
    with tempfile.TemporaryDirectory() as d:
        with h5py.File(os.path.join(d, "run.h5"), "w") as h:
            h.create_dataset("frames/0/bodies/pz", data=np.array([0.5, -0.5, 0.5]))
        got = v.affine_dtheta(d, 0.18)
        want = math.degrees(math.atan(math.tan(math.radians(60)) / 0.82)) - 60
        if abs(got - want) > 1e-9 or abs(want - 4.67) > 0.01:
            bad.append(f"affine_dtheta: {got}, want {want}")

    # The local coupling on made-up frames: spheres on a lattice compacted by F = diag(1, 1, 0.8)
    # about the origin, three platelets (5 constituents along p, at 30, 50 and 70 deg from z in
    # the x-z plane). Carried along by F, each p turns to atan(tan theta / 0.8) (the local
    # reference, exact since the displacement is exactly affine) and the coupling is 1; held
    # still it is 0.
    def frames(d, follow):
        F = np.diag([1.0, 1.0, 0.8])
        g = np.arange(0.25e-6, 12e-6, 0.5e-6)
        sph = np.array([[x, y, z] for x in g for y in g for z in g])
        thetas = np.radians([30.0, 50.0, 70.0])
        centres = np.array([[3e-6, 3e-6, 3e-6], [6e-6, 8e-6, 6e-6], [9e-6, 4e-6, 8e-6]])
        ps = np.c_[np.sin(thetas), np.zeros(3), np.cos(thetas)]
        with h5py.File(os.path.join(d, "run.h5"), "w") as h:
            h.attrs["box_lo"], h.attrs["box_hi"] = [0.0, 0.0, 0.0], [12e-6, 12e-6, 0.0]
            h.attrs["periodic"] = [0, 0, 0]
            for k, deform in (("0", False), ("1", True)):
                pos, body = [sph @ F.T if deform else sph], [-np.ones(len(sph), dtype=int)]
                cs, pp = [], []
                for b in range(3):
                    c = F @ centres[b] if deform else centres[b]
                    q = F @ ps[b] if deform and follow else ps[b]
                    q = q / np.linalg.norm(q)
                    pos.append(c + np.outer(np.arange(-2, 3) * 0.5e-6, q))
                    body.append(np.full(5, b))
                    cs.append(c)
                    pp.append(q)
                x = np.vstack(pos)
                grp = h.create_group(f"frames/{k}")
                grp["id"], grp["position"], grp["body"] = np.arange(len(x)), x, np.concatenate(body)
                grp["radius"] = np.full(len(x), 0.25e-6)
                grp["bodies/index"], grp["bodies/p"], grp["bodies/position"] = np.arange(3), np.array(pp), np.array(cs)
        return v._local_coupling(d)
    # The median of the three: 30 deg turns 5.82, 50 deg 6.13, 70 deg 3.77.
    want_mid = math.degrees(math.atan(math.tan(math.radians(30)) / 0.8)) - 30
    with tempfile.TemporaryDirectory() as d:
        c = frames(d, True)
        if not (c and abs(c["local"] - want_mid) < 1e-9 and abs(c["measured"] - want_mid) < 1e-9
                and abs(c["coupling"] - 1) < 1e-9 and abs(c["ezz"] + 0.2) < 1e-9 and c["n"] == 3):
            bad.append(f"local_coupling, carried along: {c}, want local = measured = {want_mid}, coupling 1")
    with tempfile.TemporaryDirectory() as d:
        c = frames(d, False)
        if not (c and abs(c["local"] - want_mid) < 1e-9 and abs(c["measured"]) < 1e-12 and abs(c["coupling"]) < 1e-12):
            bad.append(f"local_coupling, held still: {c}, want local {want_mid}, measured 0, coupling 0")
except ImportError:
    bad.append("h5py is missing (Debian's python3-h5py)")

# The binder tier's answer: each configuration paired by seed with the scene without binder, and
# the gap closed per seed. Seed 1 off 0.20, on 0.14: closes 0.06 / 0.15 = 0.4; seed 2 off 0.24,
# on 0.15: 0.09 / 0.18 = 0.5. A strength row at 0.05 (below a quarter of 0.22) reaches the paste.
def brun(seed, S, dth, **keys):
    p = {v.SEED: seed, "binder.enabled": True, "binder.tensile_strength": 3e7}
    p.update({k.replace("__", "."): x for k, x in keys.items()})
    return {"params": p, "S": S, "dth": dth, "dphi": 0.1, "folder": "/nonexistent"}
bres = {"base": {"binder.enabled": True, "binder.tensile_strength": 3e7},
        "study_keys": ["binder.enabled", "binder.tensile_strength"],
        "runs": [brun(1, 0.20, 3.0, binder__enabled=False), brun(2, 0.24, 4.0, binder__enabled=False),
                 brun(1, 0.14, 1.0), brun(2, 0.15, 1.5),
                 brun(1, 0.05, 0.5, binder__tensile_strength=3e8), brun(2, 0.05, 0.5, binder__tensile_strength=3e8)]}
bres["base_runs"] = bres["runs"][2:4]
ba = v.binder_answer(bres)
if not ba or len(ba["rows"]) != 3:
    bad.append(f"binder_answer: rows {ba and [r['label'] for r in ba['rows']]}, want off, defaults, strength")
else:
    d = ba["rows"][1]
    if not (abs(d["gap"]["value"] - 0.45) < 1e-12 and abs(d["dS"]["value"] + 0.075) < 1e-12
            and abs(d["ddth"]["value"] + 2.25) < 1e-12 and abs(ba["S_off"]["value"] - 0.22) < 1e-12):
        bad.append(f"binder_answer defaults: gap {d['gap']}, dS {d['dS']}, ddth {d['ddth']}; want 0.45, -0.075, -2.25")
    text = "\n".join(v.binder_lines(ba, [], "f"))
    if "binder.tensile_strength = 3e+08 reaches the paste's S" not in text:
        bad.append("binder_lines: the strength row at S = 0.05 should reach the paste's S (0.055)")
check("binder_answer without binder in the tier", v.binder_answer({**bres, "base": {"binder.enabled": False}}), None)

if bad:
    print("check_validate_rules: FAIL\n  " + "\n  ".join(bad))
    sys.exit(1)
print("check_validate_rules: every rule gives the verdict its numbers call for")
