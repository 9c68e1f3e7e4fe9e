#!/bin/bash
# benchmarks/accuracy.py --quick: the files are written, the reference's errors are zero, every
# error equals a recomputation from the run folders, and the head-on impact converges (a five
# times larger step gives a larger error in the restitution).
# Usage: check_accuracy.sh DRYDEM WORKDIR
set -u
BIN=$1
W=$2
SRC=$(cd "$(dirname "$0")/.." && pwd)
fail() { echo "check_accuracy: FAIL: $*"; exit 1; }
rm -rf "$W" && mkdir -p "$W" || exit 1
/usr/bin/python3 "$SRC/benchmarks/accuracy.py" --quick --drydem "$BIN" --out "$W" --threads 2 > "$W/stdout.json" 2> "$W/log" ||
  fail "accuracy.py failed: $(tail -5 "$W/log")"
for f in accuracy.json accuracy.md accuracy.png; do [ -s "$W/$f" ] || fail "no $f"; done
/usr/bin/python3 - "$W" << 'PY' || exit 1
import json, os, sys
import h5py, numpy as np
w = sys.argv[1]
res = json.load(open(os.path.join(w, "accuracy.json")))
assert json.load(open(os.path.join(w, "stdout.json"))) == res, "stdout and accuracy.json differ"
rows = {r["name"]: r for r in res["rows"]}
bad = []
def check(ok, msg):
    if not ok: bad.append(msg)
ref = rows["reference"]
check(all(v == 0 for v in ref["error"].values()), "the reference's errors are not zero: %s" % ref["error"])
check(ref["dt_bound_steps"]["contact"] == ref["steps"], "the reference's step is not set by the contact bound throughout")
def last_frame(d):
    h = h5py.File(os.path.join(w, "runs", d, "run.h5"), "r")
    k = sorted(h["frames"].keys(), key=int)
    return h, h["frames"][k[0]], h["frames"][k[-1]]
def theta(g):
    return np.degrees(np.arccos(np.minimum(1, np.abs(g["bodies"]["pz"][:]))))
def dtheta(d):
    h, f0, f1 = last_frame(d)
    with h: return theta(f1) - theta(f0)
def e(d):
    h, f0, f1 = last_frame(d + "-head-on")
    with h:
        v = dict(zip(f1["id"][:], f1["vx"][:])); v0 = dict(zip(f0["id"][:], f0["vx"][:]))
        return (v[1] - v[0]) / (v0[0] - v0[1])
t_ref, e_ref = dtheta("reference"), e("reference")
for name, r in rows.items():
    s = json.load(open(os.path.join(w, "runs", name, "summary.json")))
    s_ref = json.load(open(os.path.join(w, "runs", "reference", "summary.json")))
    check(abs(r["error"]["S"] - abs(s["diagnostics"]["shrinkage"] - s_ref["diagnostics"]["shrinkage"])) < 1e-15, name + ": S error")
    check(abs(r["error"]["delta_phi"] - abs(s["diagnostics"]["delta_phi"] - s_ref["diagnostics"]["delta_phi"])) < 1e-15, name + ": delta phi error")
    check(abs(r["error"]["restitution"] - abs(e(name) - e_ref)) < 1e-12, name + ": restitution error")
    rms = float(np.sqrt(np.mean((dtheta(name) - t_ref) ** 2))) if len(t_ref) else 0.0
    check(abs(r["error"]["delta_theta_rms_deg"] - rms) < 1e-9, name + ": delta theta error")
    check(r["wall_s"] == s["wall_time_s"], name + ": wall time")
check(len(t_ref) > 0, "the scene has no platelets")
check(0.5 < e_ref < 1, "restitution %g outside (0.5, 1)" % e_ref)
e1, e5 = rows["safety-0.02"]["error"]["restitution"], rows["safety-0.1"]["error"]["restitution"]
check(0 < e1 and e5 > 2 * e1, "the head-on error does not fall with the step: %g at safety 0.1, %g at 0.02" % (e5, e1))
if bad:
    print("check_accuracy: FAIL:\n  " + "\n  ".join(bad)); sys.exit(1)
print("check_accuracy: all checks passed (e_ref = %.5f, errors %.2g and %.2g)" % (e_ref, e5, e1))
PY
