#!/bin/bash
# scripts/report on a small sweep: every figure is written, runs.csv holds the numbers of each
# run's summary.json, and a failed run is listed with its message.
# Usage: check_report.sh DRYDEM WORKDIR
set -u
BIN=$1
W=$2
SRC=$(cd "$(dirname "$0")/.." && pwd)
fail() { echo "check_report: FAIL: $*"; exit 1; }
rm -rf "$W" && mkdir -p "$W" || exit 1
cat > "$W/s.toml" << EOF2
base = "$SRC/configs/demo.toml"
jobs = 2
[grid]
filament.phi_platelets = [0.1, 0.2]
filament.phi_spheres = [0.2, 0.3]
material.poisson_ratio = [0.25, 0.7]
[set]
run.max_steps = 20
output.frame_interval = 0
EOF2
"$BIN" sweep "$W/s.toml" --out "$W/out" > "$W/sweep.log" 2>&1
[ $? -eq 6 ] || fail "the sweep with a bad poisson_ratio should end with exit code 6: $(tail -3 "$W/sweep.log")"
/usr/bin/python3 "$SRC/scripts/report" "$W/out" > "$W/report.log" 2>&1 || fail "report failed: $(tail -5 "$W/report.log")"
for f in fig7_axx fig8_shrinkage fig9_dphi fig10b_dtheta fig11_box; do
  [ -s "$W/out/report/$f.png" ] || fail "no $f.png"
done
/usr/bin/python3 - "$W/out" << 'PY' || fail "runs.csv differs from the summaries"
import csv, json, math, os, sys
d = sys.argv[1]
rows = {r["name"]: r for r in csv.DictReader(open(os.path.join(d, "report", "runs.csv")))}
index = json.load(open(os.path.join(d, "sweep.json")))
assert len(rows) == len(index["runs"]) == 8, len(rows)
bad = 0
for r in index["runs"]:
    row = rows[r["name"]]
    s = json.load(open(os.path.join(r["folder"], "summary.json")))
    if r["status"] == "failed":
        bad += 1
        assert row["status"] == "failed" and "poisson_ratio" in row["message"], row
        assert math.isnan(float(row["S"]))
        continue
    dg = s["diagnostics"]
    assert float(row["S"]) == dg["shrinkage"], (row["S"], dg["shrinkage"])
    assert float(row["dphi"]) == dg["delta_phi"]
    assert float(row["dtheta_outer_median"]) == dg["delta_theta_deg"]["outer"]["median"]
    assert float(row["phi_pl"]) == float(r["params"]["filament.phi_platelets"])
assert bad == 4, bad
pts = list(csv.DictReader(open(os.path.join(d, "report", "points.csv"))))
assert {p["figure"] for p in pts} >= {"fig7", "fig8", "fig9", "fig10b", "fig11"}
PY
grep -q "failed: .*poisson_ratio" "$W/report.log" || fail "the report does not list the failed runs"
echo "check_report: 5 figures; runs.csv equals the summaries; 4 failed runs marked"
