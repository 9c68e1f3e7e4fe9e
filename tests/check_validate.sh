#!/bin/bash
# scripts/validate --tier quick end to end: the runs, validation.json's contract, the report and
# the figures; a second call runs nothing and reports the same; the full tier writes its Slurm
# arrays; the verdict rules on numbers with known verdicts (check_validate_rules.py).
# Usage: check_validate.sh DRYDEM WORKDIR
set -u
BIN=$1
W=$2
SRC=$(cd "$(dirname "$0")/.." && pwd)
fail() { echo "check_validate: FAIL: $*"; exit 1; }
rm -rf "$W" && mkdir -p "$W" || exit 1
/usr/bin/python3 "$SRC/tests/check_validate_rules.py" || fail "the verdict rules"
/usr/bin/python3 "$SRC/scripts/validate" --tier quick --out "$W/quick" --drydem "$BIN" > "$W/quick.log" 2>&1 \
  || fail "the quick tier: $(tail -5 "$W/quick.log")"
cp "$W/quick/validation.json" "$W/first.json"
/usr/bin/python3 "$SRC/scripts/validate" --tier quick --out "$W/quick" --drydem "$BIN" > "$W/again.log" 2>&1 \
  || fail "the quick tier again: $(tail -5 "$W/again.log")"
grep -q "ran now" "$W/again.log" && grep "ran now" "$W/again.log" | grep -qv "(0 ran now)" \
  && fail "the second call ran runs again: $(grep 'ran now' "$W/again.log" | head -3)"
/usr/bin/python3 - "$W" "$SRC" << 'PY' || fail "validation.json"
import glob, json, math, os, sys
import h5py, numpy as np
w, src = sys.argv[1], sys.argv[2]
d = json.load(open(os.path.join(w, "quick", "validation.json")))
first = json.load(open(os.path.join(w, "first.json")))
for k in ("tier", "commit", "findings", "sensitivity", "runs", "wall_s"):
    assert k in d, f"no {k}"
assert d["tier"] == "quick" and isinstance(d["commit"], str) and d["commit"]
folders = [f for f in glob.glob(os.path.join(w, "quick", "runs", "*", "*")) if os.path.isdir(f)]
assert d["runs"] == len(folders) == 16, (d["runs"], len(folders))
assert d["not_converged_runs"] == 0 and d["failed_runs"] == 0, d
assert [g["group"] for g in d["groups"]] == sorted(os.path.basename(f)[:-5] for f in
        glob.glob(os.path.join(src, "configs", "validation", "quick", "[0-9]*.toml"))), d["groups"]
assert all(g["finished"] == g["runs"] for g in d["groups"]) and sum(g["runs"] for g in d["groups"]) == 16
ids = [f["id"] for f in d["findings"]]
assert ids == ["F1", "F2", "F3", "F4"], ids
for f in d["findings"]:
    assert isinstance(f["paper"], str) and any(c.isdigit() for c in f["paper"]), f["paper"]
    assert set(f["drydem"]) == {"value", "spread", "n"}, f["drydem"]
    assert f["verdict"] in ("reproduced", "not reproduced", "inconclusive"), f["verdict"]
    # Two seeds: the rules may not assert a physics finding at this scale.
    assert f["verdict"] == "inconclusive", (f["id"], f["verdict"], f["why"])
    assert isinstance(f["why"], str) and f["why"]
# The numbers are the runs' own: F1's value is the mean S over the base-and-height runs.
S = []
for fo in folders:
    s = json.load(open(os.path.join(fo, "summary.json")))
    cfg = open(os.path.join(fo, "config.toml")).read()
    if ("/01-composition/" in fo and "phi_platelets-0.2_aspect_ratio-5" in fo) or "/02-height/" in fo:
        S.append(s["diagnostics"]["shrinkage"])
assert len(S) == 4 and abs(np.mean(S) - d["findings"][0]["drydem"]["value"]) < 1e-12, (S, d["findings"][0])
assert abs(np.std(S, ddof=1) - d["findings"][0]["drydem"]["spread"]) < 1e-12
keys = {r["key"] for r in d["sensitivity"]}
for k in ("filament.lz", "run.stop_speed", "bridge.pairs", "platelet.spin"):
    assert k in keys, (k, keys)
for r in d["sensitivity"]:
    for m in ("S", "dS", "dphi", "ddphi", "dth", "ddth"):
        assert set(r[m]) == {"value", "spread", "n"}, (r["key"], m)
# The stop criterion 10 times tighter leaves S, delta phi and delta theta alone.
conv = [r for r in d["sensitivity"] if r["key"] == "run.stop_speed"][0]
for m in ("dS", "ddphi"):
    assert abs(conv[m]["value"]) < 0.01, (m, conv[m])
# A second call reports the same findings.
assert [f["drydem"] for f in first["findings"]] == [f["drydem"] for f in d["findings"]]
# The bridged-partner count against all pairs by brute force.
sys.path.insert(0, src)
import importlib.machinery, importlib.util
loader = importlib.machinery.SourceFileLoader("validate", os.path.join(src, "scripts", "validate"))
spec = importlib.util.spec_from_loader("validate", loader); v = importlib.util.module_from_spec(spec)
loader.exec_module(v)
run = [f for f in folders if "phi_platelets-0.2_aspect_ratio-5_seed-1" in f][0]
got = v.bridged_partners(run, -1, 1e-20)
with h5py.File(os.path.join(run, "run.h5"), "r") as h:
    g = h["frames"][sorted(h["frames"].keys(), key=int)[-1]]
    x, r_, b = g["position"][:], g["radius"][:], g["body"][:]
    L = np.array(h.attrs["box_hi"]) - np.array(h.attrs["box_lo"])
n, c = len(r_), 0
for i in range(n):
    dd = x - x[i]
    dd[:, :2] -= L[:2] * np.round(dd[:, :2] / L[:2])
    gap = np.sqrt((dd ** 2).sum(1)) - r_ - r_[i]
    ok = (gap <= 1e-20 ** (1 / 3)) & ((b != b[i]) | (b < 0))
    ok[i] = False
    c += ok.sum()
assert abs(got - c / n) < 1e-12, (got, c / n)
md = open(os.path.join(w, "quick", "validation.md")).read()
for f in d["findings"]:
    assert f"**{f['id']}: {f['verdict']}.**" in md
for png in ("f1_f4_height", "f2_dphi", "f3_dtheta", "sensitivity"):
    p = os.path.join(w, "quick", "figures", png + ".png")
    assert os.path.getsize(p) > 10000, p
    assert f"figures/{png}.png" in md
print(f"validation.json: 16 runs, 4 findings, {len(d['sensitivity'])} sensitivity rows, partners {got:.2f}")
PY
# The archive: the runs carried to an empty folder (without run.h5) report the same; the sweeps
# there run nothing; a damaged archive is refused naming the line.
/usr/bin/python3 "$SRC/scripts/validate" --tier quick --out "$W/quick" --analyse-only --archive "$W/runs.jsonl" \
  > "$W/archive.log" 2>&1 || fail "--archive: $(tail -3 "$W/archive.log")"
[ "$(wc -l < "$W/runs.jsonl")" = 16 ] || fail "the archive does not hold the 16 runs"
/usr/bin/python3 "$SRC/scripts/validate" --tier quick --out "$W/carried" --drydem "$BIN" --restore "$W/runs.jsonl" \
  > "$W/restore.log" 2>&1 || fail "--restore: $(tail -5 "$W/restore.log")"
grep -q "16 runs restored" "$W/restore.log" || fail "--restore: $(head -3 "$W/restore.log")"
grep "ran now" "$W/restore.log" | grep -qv "(0 ran now)" && fail "the restored runs ran again"
ls "$W"/carried/runs/*/*/run.h5 > /dev/null 2>&1 && fail "a restored run has a run.h5"
/usr/bin/python3 - "$W" << 'PY' || fail "the restored study differs"
import json, sys
w = sys.argv[1]
a, b = json.load(open(f"{w}/quick/validation.json")), json.load(open(f"{w}/carried/validation.json"))
for k in ("findings", "sensitivity", "paper_cross_section", "collapse", "groups", "runs", "run_wall_s"):
    assert a[k] == b[k], (k, str(a[k])[:200], str(b[k])[:200])
md = open(f"{w}/carried/validation.md").read()
assert "16 runs from" in md and "runs.jsonl" in md, md[:800]
print("restored: the same findings, sensitivity and collapse rows")
PY
sed '3s/"run": "/"run": "..\/x/' "$W/runs.jsonl" > "$W/bad.jsonl"
/usr/bin/python3 "$SRC/scripts/validate" --tier quick --out "$W/bad" --restore "$W/bad.jsonl" --analyse-only \
  > "$W/bad.log" 2>&1 && fail "a damaged archive was accepted"
grep -q "bad.jsonl line 3 is not a run record" "$W/bad.log" || fail "the damaged archive's message: $(tail -2 "$W/bad.log")"
/usr/bin/python3 "$SRC/scripts/validate" --tier full --out "$W/full" --drydem "$BIN" > "$W/full.log" 2>&1 \
  || fail "the full tier's scripts: $(tail -3 "$W/full.log")"
for g in "$SRC"/configs/validation/full/[0-9]*.toml; do
  n=$(basename "$g" .toml)
  grep -q "^#SBATCH --array=0-" "$W/full/runs/$n/sweep.slurm" 2>/dev/null || fail "no Slurm array for $n"
done
[ "$(ls "$W/full/runs/01-composition" | grep -c seed-)" = 126 ] || fail "the full composition grid is not 126 runs"
ls "$W"/full/runs/*/*/summary.json > /dev/null 2>&1 && fail "the full tier ran something here"
echo "check_validate: quick tier, contract, resume, archive, rules and full-tier scripts pass"
