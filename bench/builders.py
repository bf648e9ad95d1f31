#!/usr/bin/env python3
"""Runs every builder on every scene of ../shared/scenes and writes
bench/results/builders.md (and .csv): triangles, build seconds (median of 5, one
thread), SAH cost after the SAH leaf collapse (max 8 per leaf), C_T = 3, C_I = 2.

Usage: python3 bench/builders.py [--repeat N] [--only NAME[,NAME...]]"""
import argparse
import csv
import os
import sys

from common import RESULTS, machine, release_binary, run_json, scene_name, scenes, shared_dir

BUILDERS = ["median", "sweep", "binned"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/builders.py: ../shared not found (set BVHOPT_SHARED); nothing measured")
        return 0
    exe = release_binary()
    only = set(filter(None, args.only.split(",")))
    rows = []
    for path in scenes(shared):
        name = scene_name(path)
        if only and name not in only:
            continue
        row = {"scene": name}
        for b in BUILDERS:
            r = run_json([exe, "build", path, "--builder", b, "--collapse", "--max-leaf", "8",
                          "--repeat", str(args.repeat), "--json"])
            row["triangles"] = r["triangles"]
            row[f"{b}_s"] = r["build_seconds"]
            row[f"{b}_cost"] = r["sah_cost"]
            print(f"{name:16s} {b:7s} {r['build_seconds']:.4f} s  cost {r['sah_cost']:.2f}",
                  flush=True)
        rows.append(row)
    os.makedirs(RESULTS, exist_ok=True)
    fields = ["scene", "triangles"] + [f"{b}_{k}" for b in BUILDERS for k in ("s", "cost")]
    with open(os.path.join(RESULTS, "builders.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(RESULTS, "builders.md"), "w") as f:
        f.write("# Builders\n\n")
        f.write(f"Machine: {machine()}.\n\n")
        f.write(f"Command: `python3 bench/builders.py` (Release build, one thread; build "
                f"seconds are the median of {args.repeat} builds of `bvhopt build SCENE "
                f"--builder B --collapse --max-leaf 8 --repeat {args.repeat} --json`, "
                f"timing bvh_build_mesh: triangle boxes plus the build). SAH cost with C_T = 3, C_I = 2, normalised by the "
                f"root's area, after the SAH leaf collapse (at most 8 triangles per leaf). "
                f"Binned SAH uses 32 bins.\n\n")
        f.write("| scene | triangles | median s | sweep s | binned s | median cost | "
                "sweep cost | binned cost |\n|---|---:|---:|---:|---:|---:|---:|---:|\n")
        for r in rows:
            f.write(f"| {r['scene']} | {r['triangles']} | {r['median_s']:.4f} | "
                    f"{r['sweep_s']:.4f} | {r['binned_s']:.4f} | {r['median_cost']:.2f} | "
                    f"{r['sweep_cost']:.2f} | {r['binned_cost']:.2f} |\n")
    print(f"wrote {os.path.join(RESULTS, 'builders.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
