#!/usr/bin/env python3
"""What the job's ray sample costs (issue 13): for each scene, `bvhopt convert` frames it
at 1024x768 and `bvhopt render --collapse --time-limit 20 --render-repeat 5 --objective O`
renders it on 2 threads; from the report, the seconds making the sample against the
render's median trace time, and the checkpoints' count and seconds against the
optimizer's own seconds. Writes bench/results/ray_sample_cost.md.

Usage: python3 bench/ray_sample_cost.py [--only NAME,...] [--build DIR]"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

from common import RESULTS, machine, release_binary, scene_name, scenes, shared_dir

DEFAULT = "crytek_sponza,conference,sibenik,horse"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default=DEFAULT)
    ap.add_argument("--build", default=None)
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/ray_sample_cost.py: ../shared is absent; nothing to measure")
        return 0
    exe = release_binary(args.build)
    only = set(args.only.split(","))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in scenes(shared):
            name = scene_name(path)
            if name not in only:
                continue
            pov = os.path.join(tmp, name + ".pov")
            subprocess.run([exe, "convert", path, "-o", pov, "--width", "1024", "--height",
                            "768"], check=True, stdout=subprocess.DEVNULL)
            for obj in ("sah", "rays"):
                rep = os.path.join(tmp, f"{name}_{obj}.json")
                subprocess.run([exe, "render", pov, "-o", os.path.join(tmp, "x.exr"),
                                "--width", "1024", "--height", "768", "--threads", "2",
                                "--collapse", "--time-limit", "20", "--render-repeat", "5",
                                "--objective", obj, "--report", rep],
                               check=True, stdout=subprocess.DEVNULL)
                r = json.load(open(rep))
                s, tm, o = r["ray_sample"], r["timings"], r["optimize"]
                rows.append((name, obj, s["seconds"], tm["render"], s["checkpoints"],
                             s["checkpoint_seconds"], o["optimize_seconds"]))
                print(f"{name:14s} {obj:5s} sample {s['seconds']:.4f} s = "
                      f"{100 * s['seconds'] / tm['render']:.1f}% of the render; "
                      f"{s['checkpoints']} checkpoints {s['checkpoint_seconds']:.2f} s = "
                      f"{100 * s['checkpoint_seconds'] / o['optimize_seconds']:.0f}% of the "
                      f"optimizer's {o['optimize_seconds']:.2f} s", flush=True)
    with open(os.path.join(RESULTS, "ray_sample_cost.md"), "w") as f:
        f.write("# What the job's ray sample costs\n\n")
        f.write(f"Machine: {machine()}.\n\n")
        f.write(f"Command: `python3 bench/ray_sample_cost.py --only {args.only}` (Release "
                "build). Each scene framed by `bvhopt convert --width 1024 --height 768`, then "
                "`bvhopt render SCENE.pov --width 1024 --height 768 --threads 2 --collapse "
                "--time-limit 20 --render-repeat 5 --objective O --report R`. Sample: "
                "`ray_sample.seconds` (the camera rays of every 8th pixel traced for their "
                "hits, the shadow rays made); render: `timings.render` (median trace time "
                "of the tree kept). Checkpoints: their count and `checkpoint_seconds` (each "
                "copies, collapses, flattens and prices the tree), left out of the "
                "optimizer's seconds but part of the wall time.\n\n")
        f.write("| scene | objective | sample s | render s | sample / render | checkpoints "
                "| checkpoint s | optimizer s | checkpoints / optimizer |\n"
                "|---|---|---:|---:|---:|---:|---:|---:|---:|\n")
        for n, ob, ss, rt, nc, cs, os_ in rows:
            f.write(f"| {n} | {ob} | {ss:.4f} | {rt:.4f} | {100 * ss / rt:.1f}% | {nc} | "
                    f"{cs:.2f} | {os_:.2f} | {100 * cs / os_:.0f}% |\n")
    print(f"wrote {os.path.join(RESULTS, 'ray_sample_cost.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
