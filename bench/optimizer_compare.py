#!/usr/bin/env python3
"""Two bvhopt binaries side by side on the optimizer's benchmark targets: for sibenik,
crytek_sponza and conference, from the sweep-SAH and the spatial-median start, runs

    bvhopt optimize SCENE --builder START --collapse --max-leaf 8 --time-limit S --json

with each binary's defaults and appends a dated section to
bench/results/optimizer_settings.md: the collapsed SAH cost after (C_T = 3, C_I = 2, max 8
per leaf), batches, stop reason, the optimizer's own seconds and the process's CPU
seconds (user + system, import and build included; on a shared machine wall-clock
seconds mean little, CPU seconds less so). Runs that stop by convergence give the same
costs on any machine; a run that hits the time limit does not, and says so.

The targets (sweep start): the final cost no more than 0.1% above conference 78.42,
crytek_sponza 154.07, sibenik 113.46 (the costs of 0fc745b), 90% of the run's drop within
1 s and 99% within 10 s per million triangles; from the median start each result within
2% of the sweep-start one.

90% / 99% at: seconds (and batch) until the collapsed cost covered that share of the
run's own drop, read from the full trace (--trace) as bench/optimizer.py does.

Usage: python3 bench/optimizer_compare.py --before EXE [--after EXE] [--label-before T]
       [--label-after T] [--note TEXT] [--time-limit S] [--only NAME[,NAME...]]
       [--repeat N]
(--after defaults to the Release build of this tree.)"""
import argparse
import json
import os
import resource
import statistics
import subprocess
import sys

from common import RESULTS, ROOT, machine, release_binary, shared_dir
from optimizer import read_trace, time_to_fraction

SCENES = ["sibenik", "crytek_sponza", "conference"]
STARTS = ["sweep", "median"]
# The final costs of 0fc745b (sweep start) plus 0.1%, and the triangle counts for the
# time targets (1 s per million triangles for 90%, 10 s for 99%).
TARGETS = {"conference": 78.42 * 1.001, "crytek_sponza": 154.07 * 1.001, "sibenik": 113.46 * 1.001}
TRIANGLES = {"conference": 331179, "crytek_sponza": 262205, "sibenik": 75284}


def run(exe, path, start, time_limit, trace_path):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run([exe, "optimize", path, "--builder", start, "--collapse", "--max-leaf",
                        "8", "--time-limit", str(time_limit), "--json", "--trace", trace_path],
                       capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"bench: {exe} on {path} failed ({p.returncode}): {p.stderr.strip()}")
    r = json.loads(p.stdout)
    r["cpu_seconds"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    # 90% / 99% at: from the full trace, as bench/optimizer.py reads it (seconds without
    # the sampling of the collapsed cost), with the batch where the level was reached.
    tr = read_trace(trace_path)
    for frac, key in ((0.90, "t90"), (0.99, "t99")):
        t = time_to_fraction(tr, frac)
        b = next((int(q["batch"]) for q in tr if q["seconds"] >= t), 0)
        r[key] = (t, b)
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", required=True)
    ap.add_argument("--after", default="")
    ap.add_argument("--label-before", default="before")
    ap.add_argument("--label-after", default="after")
    ap.add_argument("--note", default="")
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--only", default="")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/optimizer_compare.py: ../shared not found; nothing measured")
        return 0
    after_exe = args.after or release_binary()
    only = set(filter(None, args.only.split(",")))
    work = os.path.join(ROOT, "bench", "work")
    os.makedirs(work, exist_ok=True)
    rows = []
    for name in SCENES:
        if only and name not in only:
            continue
        path = os.path.join(shared, "scenes", f"{name}.obj.gz")
        for start in STARTS:
            runs = {args.label_before: [], args.label_after: []}
            # Alternate the binaries so that both see the same load; --repeat N runs each
            # N times and keeps the medians of the seconds (costs and batches repeat).
            for rep in range(args.repeat):
                for i, (label, exe) in enumerate(((args.label_before, args.before),
                                                  (args.label_after, after_exe))):
                    trace_path = os.path.join(work, f"compare_{name}_{start}_{i}.csv")
                    runs[label].append(run(exe, path, start, args.time_limit, trace_path))
                    r = runs[label][-1]
                    print(f"{name:14s} {start:6s} {label:10s} {r['sah_cost_before']:8.2f} -> "
                          f"{r['sah_cost_after']:8.3f}, {r['batches']} batches, {r['stop_reason']}, "
                          f"optimize {r['optimize_seconds']:.2f} s, CPU {r['cpu_seconds']:.2f} s, "
                          f"90% at {r['t90'][0]:.3f} s (batch {r['t90'][1]}), 99% at "
                          f"{r['t99'][0]:.3f} s (batch {r['t99'][1]})",
                          flush=True)
            res = {label: median_run(rs) for label, rs in runs.items()}
            rows.append((name, start, res))
    write(rows, args)
    return 0


def median_run(rs):
    """The first run with the medians of the timings of all runs (the costs, batches and
    the batch where each level was reached are the same in every run)."""
    out = dict(rs[0])
    for key in ("optimize_seconds", "cpu_seconds"):
        out[key] = statistics.median(r[key] for r in rs)
    for key in ("t90", "t99"):
        out[key] = (statistics.median(r[key][0] for r in rs), rs[0][key][1])
    out["n_runs"] = len(rs)
    return out


def fmt_t(t):
    return f"{t[0]:.3f} ({t[1]})"


def write(rows, args):
    lb, la = args.label_before, args.label_after
    out = []
    out.append(f"\n## {lb} vs {la}: the three target scenes, both starts\n")
    out.append(f"Machine: {machine()}. Load: {os.getloadavg()[0]:.1f} (1-minute average at "
               "the end; the machine is shared, so seconds are noisy).\n")
    if args.note:
        out.append(args.note + "\n")
    out.append(f"Command: `python3 bench/optimizer_compare.py --before {args.before} "
               f"--label-before '{lb}' --label-after '{la}' --time-limit {args.time_limit:g} "
               f"--repeat {args.repeat}`; seconds are medians of {args.repeat} runs each; "
               "each run is `bvhopt optimize SCENE --builder START --collapse --max-leaf 8 "
               f"--time-limit {args.time_limit:g} --json` with the binary's defaults. C after: "
               "SAH cost (C_T = 3, C_I = 2) after the SAH leaf collapse (max 8). opt s: the "
               "optimizer's own seconds (without its periodic sampling of the collapsed cost "
               "where it samples; with accept_collapsed the upkeep of that cost is part of "
               "every move and counted); CPU s: "
               "the whole process (import, build, optimize, collapse, validate). median vs "
               "sweep: the median-start result against the sweep-start one of the same "
               "binary (target: within 2%).\n")
    out.append(f"| scene | start | C before | C after {lb} | C after {la} | change % | "
               f"batches {lb} / {la} | stop {lb} / {la} | opt s {lb} / {la} | "
               f"CPU s {lb} / {la} | 90% at s (batch) {lb} / {la} | "
               f"99% at s (batch) {lb} / {la} | median vs sweep % {lb} / {la} | target |")
    out.append("|---|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---|")
    sweep_cost = {}
    for name, start, res in rows:
        if start == "sweep":
            sweep_cost[name] = {k: v["sah_cost_after"] for k, v in res.items()}
    for name, start, res in rows:
        b, a = res[lb], res[la]
        change = 100.0 * (a["sah_cost_after"] / b["sah_cost_after"] - 1.0)
        rel = ""
        target = ""
        if start == "median" and name in sweep_cost:
            rb = 100.0 * (b["sah_cost_after"] / sweep_cost[name][lb] - 1.0)
            ra = 100.0 * (a["sah_cost_after"] / sweep_cost[name][la] - 1.0)
            rel = f"{rb:+.2f} / {ra:+.2f}"
            target = "<= 2%: " + ("yes" if ra <= 2.0 else "NO")
        elif start == "sweep":
            t = TARGETS[name]
            l90, l99 = TRIANGLES[name] / 1e6, TRIANGLES[name] / 1e5
            target = (f"C <= {t:.2f}: " + ("yes" if a["sah_cost_after"] <= t else "NO") +
                      f"; 90% <= {l90:.3f} s: " + ("yes" if a["t90"][0] <= l90 else "NO") +
                      f"; 99% <= {l99:.2f} s: " + ("yes" if a["t99"][0] <= l99 else "NO"))
        out.append(f"| {name} | {start} | {b['sah_cost_before']:.2f} | {b['sah_cost_after']:.3f} | "
                   f"{a['sah_cost_after']:.3f} | {change:+.2f} | {b['batches']} / {a['batches']} | "
                   f"{b['stop_reason']} / {a['stop_reason']} | {b['optimize_seconds']:.2f} / "
                   f"{a['optimize_seconds']:.2f} | {b['cpu_seconds']:.2f} / {a['cpu_seconds']:.2f} | "
                   f"{fmt_t(b['t90'])} / {fmt_t(a['t90'])} | {fmt_t(b['t99'])} / {fmt_t(a['t99'])} | "
                   f"{rel} | {target} |")
    path = os.path.join(RESULTS, "optimizer_settings.md")
    with open(path, "a") as f:
        f.write("\n".join(out) + "\n")
    print(f"appended to {path}")


if __name__ == "__main__":
    sys.exit(main())
