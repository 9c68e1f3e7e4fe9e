#!/usr/bin/python3
"""Plot the throughput benchmark: particle-steps/s against particles, one series per
backend/precision (and thread count), log-log, with the LAMMPS reference as a horizontal line.
Points are the median repeat; the bars span the slowest to the fastest repeat.

    /usr/bin/python3 benchmarks/plot_throughput.py run1.json [run2.json ...] --out throughput.png

Each argument is a JSON file written by `throughput --json FILE` (or its stdout).
"""
import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

LAMMPS_REF = 4e6  # particle-steps/s, LAMMPS with 2 MPI ranks on the 2-core machine


def load(paths):
    """Rows (label, particles, median rate, scene, slowest, fastest repeat) from the benchmark
    files; the reference if any."""
    rows, ref = [], None
    for path in paths:
        with open(path) as f:
            doc = json.load(f)
        for r in doc.get("results", []):
            if "error" in r or "particle_steps_per_s" not in r:
                print(f"{path}: {r.get('scene', '?')}: skipped ({r.get('error', 'no rate')})", file=sys.stderr)
                continue
            backend = r.get("backend", doc.get("backend", "?"))
            precision = r.get("precision", doc.get("precision", "?"))
            threads = r.get("threads", doc.get("threads", "?"))
            label = f"{backend} / {precision} / {threads} threads"
            n, steps = r["particles"], r.get("steps", 0)
            walls = r.get("wall_s") or []
            lo = n * steps / max(walls) if walls and steps else r["particle_steps_per_s"]
            hi = n * steps / min(walls) if walls and steps else r["particle_steps_per_s"]
            rows.append((label, n, r["particle_steps_per_s"], r["scene"], lo, hi))
            peer = r.get("peer", {})
            if "lammps_2ranks_particle_steps_per_s" in peer:
                ref = peer["lammps_2ranks_particle_steps_per_s"]
    return rows, ref


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", nargs="+", help="benchmark JSON files")
    ap.add_argument("--out", default="throughput.png", help="PNG to write (default: throughput.png)")
    ap.add_argument("--title", default="drydem throughput, dense Hertz packings (dt = 5 ns, skin = 50 nm)")
    args = ap.parse_args(argv)

    rows, ref = load(args.json)
    if not rows:
        print("plot_throughput: no results to plot", file=sys.stderr)
        return 1
    ref = ref if ref is not None else LAMMPS_REF

    fig, ax = plt.subplots(figsize=(7, 4.8))
    markers = "osD^v<>p*h"
    for k, label in enumerate(sorted({r[0] for r in rows})):
        pts = sorted((n, rate, scene, lo, hi) for lab, n, rate, scene, lo, hi in rows if lab == label)
        xs = [p[0] for p in pts]
        ys = [p[1] for p in pts]
        err = [[p[1] - p[3] for p in pts], [p[4] - p[1] for p in pts]]   # slowest..fastest repeat
        ax.errorbar(xs, ys, yerr=err, marker=markers[k % len(markers)], capsize=3, label=label)
        for n, rate, scene, _, _ in pts:
            ax.annotate(scene, (n, rate), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.axhline(ref, color="gray", linestyle="--", label=f"LAMMPS, 2 MPI ranks ({ref:.2g})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles")
    ax.set_ylabel("particle-steps / s")
    ax.set_title(args.title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"plot_throughput: wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
