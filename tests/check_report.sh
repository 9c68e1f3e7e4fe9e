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
# The figures again from the CSVs alone (as for docs/figures/mini/): every PNG, CSVs untouched.
mkdir -p "$W/csv" && cp "$W/out/report/runs.csv" "$W/out/report/points.csv" "$W/csv/" || exit 1
/usr/bin/python3 "$SRC/scripts/report" --from-csv "$W/csv" > "$W/csv.log" 2>&1 || fail "--from-csv failed: $(tail -5 "$W/csv.log")"
for f in fig7_axx fig8_shrinkage fig9_dphi fig10b_dtheta fig11_box; do
  [ -s "$W/csv/$f.png" ] || fail "--from-csv wrote no $f.png"
done
cmp -s "$W/csv/points.csv" "$W/out/report/points.csv" && cmp -s "$W/csv/runs.csv" "$W/out/report/runs.csv" ||
  fail "--from-csv changed the CSVs"
# What the figures show: Figure 7's y axis without an offset ("1e-5+9.999e-1") over every bin's
# values, empty bins named; the maps' dashed lines of constant phi_Pl + phi_Sp, labelled.
/usr/bin/python3 - "$SRC/scripts/report" << 'PY' || fail "the figures' axes or lines are not as they should be"
import importlib.util, importlib.machinery, sys
import numpy as np
loader = importlib.machinery.SourceFileLoader("report", sys.argv[1])
spec = importlib.util.spec_from_loader("report", loader)
report = importlib.util.module_from_spec(spec)
loader.exec_module(report)
t = np.linspace(0, 16e-6, 161)
series = {1: np.full(161, np.nan), 2: 1 - 5e-6 * (t > 8e-6), 3: np.full(161, np.nan), 4: 1 - 5e-5 * (t > 9e-6),
          5: np.full(161, np.nan), 6: np.full(161, 1.0), 7: 1 - 1e-5 * (t > 6e-6)}
fig = report.fig7(t, series, "test")
ax = fig.axes[0]
fig.canvas.draw()
assert ax.yaxis.get_offset_text().get_text() == "", ax.yaxis.get_offset_text().get_text()
labels = [l.get_text() for l in ax.get_yticklabels() if l.get_text()]
assert len(labels) >= 3 and all(l.startswith(("0.9999", "1.0000")) for l in labels), labels
lo, hi = ax.get_ylim()
for b, y in series.items():
    y = y[np.isfinite(y)]
    assert not len(y) or (lo < y.min() and y.max() < hi), (b, lo, hi)
legend = [x.get_text() for x in ax.get_legend().get_texts()]
assert len(legend) == 7 and sum("no platelets" in x for x in legend) == 3, legend
import matplotlib.pyplot as plt
fig, ax = plt.subplots()
stats = {(pl, sp): (0.1, 0.01, 2, 0) for pl in (0.1, 0.2, 0.3) for sp in (0.2, 0.3)}
report.heat(ax, stats, "test", "x")
dashed = [l for l in ax.get_lines() if l.get_linestyle() == "--"]
totals = sorted({round(pl + sp, 10) for pl, sp in stats})
assert len(dashed) == len(totals) == 4, (len(dashed), totals)
for l in dashed:
    x, y = l.get_data()
    assert np.allclose(np.asarray(x) + np.asarray(y), x[0] + y[0])
texts = [x.get_text() for x in ax.texts]
for c in totals:
    assert any(f"={c:g}$" in x for x in texts), (c, texts)
PY
echo "check_report: 5 figures, also from the CSVs alone; runs.csv equals the summaries; 4 failed runs marked;" \
     "Figure 7's axis and Figure 9's lines as they should be"
