"""Time to 90% and 99% of the optimizer's reduction, over repeated runs of one scene.

Runs `bvhopt optimize SCENE --builder sweep --collapse --max-leaf 8 --time-limit 60
--trace T.csv --json` RUNS times (Release build from bench/common.py) and prints each
run's seconds until the collapsed cost covered 90% and 99% of the run's whole drop, and
their medians; the costs are identical from run to run (deterministic for the seed).

Usage: python3 bench/time_to_quality.py SCENE [RUNS [FLAG...]]   (SCENE as in
../shared/scenes; FLAGs are passed on to bvhopt optimize, e.g. --threads 2)"""
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402


def seconds_to(points, frac):
    c0, c1 = points[0][1], min(c for _, c in points)
    level = c0 - frac * (c0 - c1)
    return next(s for s, c in points if c <= level)


def main():
    scene = sys.argv[1]
    runs = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    extra = sys.argv[3:]
    exe = common.release_binary()
    path = os.path.join(common.shared_dir(), "scenes", f"{scene}.obj.gz")
    t90, t99, cost = [], [], None
    with tempfile.TemporaryDirectory() as tmp:
        trace = os.path.join(tmp, "trace.csv")
        for _ in range(runs):
            out = subprocess.run([exe, "optimize", path, "--builder", "sweep", "--collapse",
                                  "--max-leaf", "8", "--time-limit", "60", "--trace", trace,
                                  "--json"] + extra, capture_output=True, text=True, check=True)
            cost = json.loads(out.stdout)["sah_cost_after"]
            with open(trace) as f:
                pts = [(float(r["seconds"]), float(r["collapsed_cost"])) for r in csv.DictReader(f)
                       if r["collapsed_cost"] not in ("", "nan")]
            t90.append(seconds_to(pts, 0.9))
            t99.append(seconds_to(pts, 0.99))
    print(f"{scene}: cost {cost:.2f}; 90% at {' '.join(f'{t:.3f}' for t in t90)} s "
          f"(median {statistics.median(t90):.3f}); 99% at {' '.join(f'{t:.3f}' for t in t99)} s "
          f"(median {statistics.median(t99):.3f}); load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
