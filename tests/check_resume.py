#!/usr/bin/python3
"""Compares the output of an uninterrupted run (A) with one stopped and resumed (B), bitwise:
the same frames with the same fields, the same series, the same final state.
Usage: check_resume.py DIR_A DIR_B  (exit 0 when equal)."""
import json
import sys

import h5py


def main(a_dir, b_dir):
    fails = []
    sa = json.load(open(f"{a_dir}/summary.json"))
    sb = json.load(open(f"{b_dir}/summary.json"))
    if not sb.get("resumed"):
        fails.append("B was not resumed (summary.json: resumed is false): the kill came too late")
    for key in ("status", "steps", "sim_time_s", "frames", "neighbor_rebuilds"):
        if sa[key] != sb[key]:
            fails.append(f"summary {key}: {sa[key]} != {sb[key]}")
    with h5py.File(f"{a_dir}/run.h5", "r") as fa, h5py.File(f"{b_dir}/run.h5", "r") as fb:
        if fa.attrs["complete"] != 1 or fb.attrs["complete"] != 1:
            fails.append("a run.h5 is not complete")
        ka, kb = sorted(fa["frames"], key=int), sorted(fb["frames"], key=int)
        if ka != kb:
            fails.append(f"frames {ka} != {kb}")
        for k in ka:
            if k not in fb["frames"]:
                continue
            ga, gb = fa["frames"][k], fb["frames"][k]
            if ga.attrs["time"] != gb.attrs["time"]:
                fails.append(f"frame {k} time {ga.attrs['time']} != {gb.attrs['time']}")
            for name, ds in ga.items():
                if isinstance(ds, h5py.Group):
                    for bn, bds in ds.items():
                        if bds[()].tobytes() != gb[name][bn][()].tobytes():
                            fails.append(f"frame {k} {name}/{bn} differs")
                elif ds[()].tobytes() != gb[name][()].tobytes():
                    fails.append(f"frame {k} {name} differs")
        for name in fa["series"]:
            if fa["series"][name][()].tobytes() != fb["series"][name][()].tobytes():
                fails.append(f"series {name} differs (lengths {len(fa['series'][name])}, {len(fb['series'][name])})")
        nseries = len(fa["series"])
    for f in fails:
        print("check_resume:", f)
    if not fails:
        print(f"check_resume: {len(ka)} frames and {nseries} series bitwise equal")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
