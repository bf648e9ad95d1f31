#!/usr/bin/env python3
"""Why the optimizer's defaults are what they are: runs `bvhopt optimize` on the three
classic scenes from the sweep SAH start with a few settings side by side and writes
bench/results/optimizer_settings.md:

- the convergence window (--converge 10, 20, 50), with the switch to random
  selection after 5 batches without a new best (the default);
- no switch (--random-after 0): selection by the combined measure only;
- random selection from the first batch (--select random --random-after 0);
- the batch size (--batch 0.005 and 0.02 against the default 0.01).

The file's first section is rewritten; dated sections appended after it (by hand or by
bench/optimizer_compare.py, which compares two binaries) are kept.

Costs: SAH with C_T = 3, C_I = 2 after the SAH leaf collapse (max 8 per leaf);
every run stops by convergence, so costs do not depend on the machine's speed
(seconds do).

Usage: python3 bench/optimizer_settings.py [--only NAME[,NAME...]]"""
import argparse
import os
import sys

from common import RESULTS, machine, release_binary, run_json, shared_dir

SCENES = ["sibenik", "crytek_sponza", "conference"]
SETTINGS = [
    ("combined, random after 5, converge 10", ["--converge", "10"]),
    ("combined, random after 5, converge 20 (default)", []),
    ("combined, random after 5, converge 50", ["--converge", "50"]),
    ("combined only (no switch), converge 20", ["--random-after", "0"]),
    ("random from the start, converge 20", ["--select", "random", "--random-after", "0"]),
    ("random from the start, converge 50", ["--select", "random", "--random-after", "0",
                                            "--converge", "50"]),
    ("batch 0.5%", ["--batch", "0.005"]),
    ("batch 2%", ["--batch", "0.02"]),
]


def appended_sections(path):
    """The dated sections after the generated table ("## ..." headings), to keep."""
    if not os.path.isfile(path):
        return ""
    with open(path) as f:
        text = f.read()
    at = text.find("\n## ")
    return text[at:] if at >= 0 else ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/optimizer_settings.py: ../shared not found; nothing measured")
        return 0
    exe = release_binary()
    only = set(filter(None, args.only.split(",")))
    rows = []
    for name in SCENES:
        if only and name not in only:
            continue
        path = os.path.join(shared, "scenes", f"{name}.obj.gz")
        for label, extra in SETTINGS:
            r = run_json([exe, "optimize", path, "--builder", "sweep", "--collapse", "--json"]
                         + extra)
            t90 = t99 = None
            pts = [p for p in r["trace"] if p.get("collapsed_cost") is not None]
            c0, c1 = r["sah_cost_before"], r["sah_cost_after"]
            for p in pts:
                if t90 is None and p["collapsed_cost"] <= c0 - 0.9 * (c0 - c1):
                    t90 = p["seconds"]
                if t99 is None and p["collapsed_cost"] <= c0 - 0.99 * (c0 - c1):
                    t99 = p["seconds"]
            rows.append((name, label, c0, c1, r["reduction_pct"], r["batches"],
                         r["optimize_seconds"], t90, t99))
            print(f"{name:14s} {label:50s} {c0:8.2f} -> {c1:8.3f} in {r['optimize_seconds']:.2f} s "
                  f"({r['batches']} batches)", flush=True)
    out_path = os.path.join(RESULTS, "optimizer_settings.md")
    kept = appended_sections(out_path)
    with open(out_path, "w") as f:
        f.write("# Optimizer settings compared\n\n")
        f.write(f"Machine: {machine()}.\n\n")
        f.write("Command: `python3 bench/optimizer_settings.py` (Release build, one thread). "
                "Each row is `bvhopt optimize SCENE --builder sweep --collapse --json` plus the "
                "flags named; SAH cost with C_T = 3, C_I = 2 after the SAH leaf collapse "
                "(max 8). Runs stop by convergence, so the costs are exact repeats on any "
                "machine; seconds are this machine's (optimizing time, without the sampling "
                "of the collapsed cost). 90%/99% at: seconds until that share of the run's "
                "drop, read from the decimated trace of the JSON report.\n\n")
        f.write("| scene | setting | C before | C after | reduction % | batches | optimize s | "
                "90% at s | 99% at s |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n")
        for (name, label, c0, c1, red, nb, sec, t90, t99) in rows:
            fmt = lambda v: "" if v is None else f"{v:.3f}"
            f.write(f"| {name} | {label} | {c0:.2f} | {c1:.3f} | {red:.2f} | {nb} | {sec:.2f} | "
                    f"{fmt(t90)} | {fmt(t99)} |\n")
        f.write(kept)
    print(f"wrote {os.path.join(RESULTS, 'optimizer_settings.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
