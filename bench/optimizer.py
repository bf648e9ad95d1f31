#!/usr/bin/env python3
"""The paper's evaluation, as the original design asks for it: for every scene of
../shared/scenes and from both the spatial-median and the full-sweep SAH start, runs
`bvhopt optimize SCENE --builder B --collapse --trace T.csv --json` and writes
bench/results/optimizer.md and .csv (scene, triangles, cost before and after the
optimizer, reduction, build and optimisation seconds, time to 90% and 99% of the
final reduction) and two plots per scene (collapsed cost over batches and over
seconds, both starts) under bench/results/plots/.

Costs: SAH with C_T = 3, C_I = 2, normalised by the root's area, after the SAH leaf
collapse (at most 8 triangles per leaf), before and after. The optimizer runs with
its defaults (batch 1%, combined measure, random selection after 5 batches without
a new best, converged after 20; with --collapse every move is judged by the collapsed
cost, see bench/results/optimizer_settings.md) and a time limit (--time-limit,
default 60 s).

The render-time column comes from bench/results/objectives.json (the --objectives run
below, objective sah) when that file has the row, else from bench/results/raycaster.json.

--objectives [sah,rays,sah-ep] runs the other mode instead (bench/optimizer_objectives.py):
every scene, both starts, each objective through raycast_bench with its ray sample,
writing bench/results/objectives.md and .json and the objectives plots.

Usage: python3 bench/optimizer.py [--time-limit S] [--only NAME[,NAME...]]
       python3 bench/optimizer.py --objectives [LIST] [--optimize-seconds S]
                                  [--cap NAME=S,...] [--only ...] [--build DIR]
       python3 bench/optimizer.py --objectives --from-json"""
import argparse
import csv
import os
import shutil
import subprocess
import sys

from common import RESULTS, ROOT, machine, release_binary, run_json, scene_name, scenes, shared_dir

STARTS = ["median", "sweep"]


def render_improvements():
    """Render-time improvement % of the optimized over the start tree, per (scene,
    start): from bench/results/objectives.json (objective sah, 8-wide, 2 threads,
    medians of 5) where it has the row, else from bench/results/raycaster.json
    (bench/raycaster.py: the same primary and shadow rays through both trees, 2 threads,
    medians of the runs, the first node width), when those files exist."""
    out = raycaster_improvements()
    path = os.path.join(RESULTS, "objectives.json")
    if os.path.isfile(path):
        import json
        with open(path) as f:
            for r in json.load(f)["rows"]:
                if r["objective"] == "sah":
                    out[(r["scene"], r["start"])] = r["improvement_pct"]
    return out


def job_improvements():
    """What a job gains, per (scene, start): objective rays (the default) and the tree
    the sample chose, from bench/results/objectives.json: (median %, paired %)."""
    path = os.path.join(RESULTS, "objectives.json")
    out = {}
    if os.path.isfile(path):
        import json
        with open(path) as f:
            for r in json.load(f)["rows"]:
                if r["objective"] == "rays":
                    paired = r["paired_improvement_pct"] if r["tree_used"] == "optimized" else 0.0
                    out[(r["scene"], r["start"])] = (r["improvement_used_pct"], paired)
    return out


def job_cells(jobs, key):
    if key not in jobs:
        return "", ""
    return f"{jobs[key][0]:.1f}", f"{jobs[key][1]:.1f}"


def render_source():
    """Which files render_improvements read, for the table's text."""
    have_obj = os.path.isfile(os.path.join(RESULTS, "objectives.json"))
    have_rc = os.path.isfile(os.path.join(RESULTS, "raycaster.json"))
    if have_obj:
        return ("bench/results/objectives.json (`python3 bench/optimizer.py --objectives`, "
                "objective sah: 8-wide nodes, single rays, 2 threads, medians of 5; its "
                "optimizer run has its own time limit, see objectives.md)"
                + (", else bench/results/raycaster.json" if have_rc else ""))
    return ("bench/results/raycaster.json (`python3 bench/raycaster.py --only all`; its "
            "optimizer run may stop at another point than this table's)")


def raycaster_improvements():
    path = os.path.join(RESULTS, "raycaster.json")
    if not os.path.isfile(path):
        return {}
    import json
    out = {}
    with open(path) as f:
        for r in json.load(f):
            n_p, n_s = r["primary_rays"], r["shadow_rays"]
            def improvement(m):
                def frame(kind):
                    return n_p / m[kind]["2"]["primary"] + n_s / m[kind]["2"]["shadow"]
                return 100.0 * (frame("ours_sweep") / frame("ours_optimized") - 1.0)
            out[(r["scene"], "sweep")] = improvement(r["mrays"])
            if "median_start" in r:
                out[(r["scene"], "median")] = improvement(r["median_start"]["mrays"])
    return out


def read_trace(path):
    """The trace rows where the collapsed cost was sampled (every batch when moves are
    judged by it, the default; otherwise every batch at first, then every 5th)."""
    with open(path) as f:
        rows = [{k: (float(v) if v != "" else None) for k, v in row.items()}
                for row in csv.DictReader(f)]
    return [r for r in rows if r["collapsed_cost"] is not None]


def write_plot_data(trace, path):
    with open(path, "w") as f:
        for p in trace:
            f.write(f"{int(p['batch'])},{p['seconds']:.9f},{p['collapsed_cost']:.17g}\n")


def time_to_fraction(trace, frac):
    """Seconds until the collapsed cost first covers `frac` of the whole run's drop."""
    c0, c1 = trace[0]["collapsed_cost"], min(p["collapsed_cost"] for p in trace)
    if c0 <= c1:
        return 0.0
    level = c0 - frac * (c0 - c1)
    for p in trace:
        if p["collapsed_cost"] <= level:
            return p["seconds"]
    return trace[-1]["seconds"]


def read_trace_csv(path):
    """(batch, seconds, cost) rows of a file written by write_plot_data."""
    with open(path) as f:
        return [(int(b), float(t), float(c)) for b, t, c in csv.reader(f)]


def first_batch_seconds(path):
    """When the first batch ended (the first point a log time axis can show), or None."""
    return next((t for b, t, _ in read_trace_csv(path) if b >= 1 and t > 0), None)


def start_cost(path):
    """The start tree's cost (batch 0), or None."""
    return next((c for b, _, c in read_trace_csv(path) if b == 0), None)


def plot_script(name, traces, xcol, png):
    """The gnuplot commands of one plot: cost over "batch" or over "seconds"."""
    cmds = [
        "set terminal pngcairo size 900,540 noenhanced",
        f"set output '{png}'",
        f"set title '{name}: SAH cost after leaf collapse (C_T=3, C_I=2, max 8 per leaf)'",
        f"set xlabel '{xcol}'",
        "set ylabel 'SAH cost'",
        "set grid",
        "set datafile separator ','",
        "set key top right",
    ]
    series = []
    if xcol == "seconds":
        # Log time from the first batch: batch 0 (t = 0) is the start tree, which a log
        # axis cannot place; it is drawn as a dashed level instead of a line from an
        # invented time to the first sample.
        firsts = [first_batch_seconds(path) for _, path in traces]
        firsts = [t for t in firsts if t is not None]
        cmds.append("set logscale x")
        if firsts:
            cmds.append(f"set xrange [{min(firsts):.9g}:*]")
        for i, (start, path) in enumerate(traces):
            series.append(f"'{path}' using ($1 >= 1 ? $2 : NaN):3 with lines lt {i + 1} "
                          f"lw 2 title '{start} start'")
        for i, (start, path) in enumerate(traces):
            c0 = start_cost(path)
            if c0 is not None:
                series.append(f"{c0:.9g} with lines lt {i + 1} dt 2 "
                              f"title '{start} start tree (batch 0)'")
        cmds.append("set offsets 0, 0, graph 0.05, 0")
    else:
        for i, (start, path) in enumerate(traces):
            series.append(f"'{path}' using 1:3 with lines lt {i + 1} lw 2 "
                          f"title '{start} start'")
    cmds.append("plot " + ", ".join(series))
    return cmds


def plot(name, traces, plots_dir):
    """Two PNGs through gnuplot; skipped with a message when gnuplot is missing."""
    gp = shutil.which("gnuplot")
    if not gp:
        print("bench/optimizer.py: gnuplot not found; plots skipped")
        return []
    out = []
    for xcol, suffix in (("batch", "batches"), ("seconds", "seconds")):
        png = os.path.join(plots_dir, f"{name}_{suffix}.png")
        subprocess.run([gp], input="\n".join(plot_script(name, traces, xcol, png)) + "\n",
                       text=True, check=True)
        out.append(os.path.relpath(png, RESULTS))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--only", default="")
    ap.add_argument("--objectives", nargs="?", const="sah,rays,sah-ep", default=None,
                    help="the objectives mode (default list: sah,rays,sah-ep)")
    ap.add_argument("--optimize-seconds", type=float, default=10.0,
                    help="--objectives: the optimizer's time limit per run")
    ap.add_argument("--cap", default="",
                    help="--objectives: per-scene time limits, NAME=S[,NAME=S...]")
    ap.add_argument("--build", default=None,
                    help="--objectives: the Release build folder (default build/release)")
    ap.add_argument("--from-json", action="store_true",
                    help="--objectives: rewrite objectives.md and its plots from "
                         "objectives.json without running anything")
    ap.add_argument("--from-csv", action="store_true",
                    help="rewrite optimizer.md from optimizer.csv (and raycaster.json) "
                         "without running anything; plots are left as they are")
    args = ap.parse_args()
    if args.objectives is not None:
        import optimizer_objectives
        return optimizer_objectives.run(args)
    if args.from_csv:
        return rewrite_from_csv(args)
    shared = shared_dir()
    if not shared:
        print("bench/optimizer.py: ../shared not found (set BVHOPT_SHARED); nothing measured")
        return 0
    exe = release_binary()
    work = os.path.join(ROOT, "bench", "work")
    plots_dir = os.path.join(RESULTS, "plots")
    os.makedirs(work, exist_ok=True)
    os.makedirs(plots_dir, exist_ok=True)
    only = set(filter(None, args.only.split(",")))
    rows = []
    render = render_improvements()
    jobs = job_improvements()
    for path in scenes(shared):
        name = scene_name(path)
        if only and name not in only:
            continue
        traces = []
        for start in STARTS:
            trace_path = os.path.join(work, f"{name}_{start}.csv")
            r = run_json([exe, "optimize", path, "--builder", start, "--collapse",
                          "--max-leaf", "8", "--time-limit", str(args.time_limit),
                          "--trace", trace_path, "--json"])
            tr = read_trace(trace_path)
            row = {
                "scene": name, "triangles": r["triangles"], "start": start,
                "cost_before": r["sah_cost_before"], "cost_after": r["sah_cost_after"],
                "reduction_pct": r["reduction_pct"], "build_s": r["build_seconds"],
                "optimize_s": r["optimize_seconds"], "batches": r["batches"],
                "stop": r["stop_reason"], "t90_s": time_to_fraction(tr, 0.90),
                "t99_s": time_to_fraction(tr, 0.99),
                "render_improvement_pct": (f"{render[(name, start)]:.1f}"
                                           if (name, start) in render else ""),
            }
            row["job_improvement_pct"], row["job_paired_pct"] = job_cells(jobs, (name, start))
            rows.append(row)
            plot_path = os.path.join(work, f"{name}_{start}.plot.csv")
            write_plot_data(tr, plot_path)
            traces.append((start, plot_path))
            print(f"{name:16s} {start:6s} {row['cost_before']:8.2f} -> {row['cost_after']:8.2f} "
                  f"({row['reduction_pct']:.1f}%) in {row['optimize_s']:.2f} s, {row['stop']}, "
                  f"90% at {row['t90_s']:.3f} s, 99% at {row['t99_s']:.3f} s", flush=True)
        plot(name, traces, plots_dir)
    fields = list(rows[0].keys()) if rows else []
    with open(os.path.join(RESULTS, "optimizer.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    write_md(rows, args, machine())
    return 0


def rewrite_from_csv(args):
    with open(os.path.join(RESULTS, "optimizer.csv")) as f:
        rows = list(csv.DictReader(f))
    num = ["cost_before", "cost_after", "reduction_pct", "build_s", "optimize_s", "t90_s", "t99_s"]
    for r in rows:
        for k in num:
            r[k] = float(r[k])
        r["triangles"] = int(r["triangles"])
        r["batches"] = int(r["batches"])
    render = render_improvements()
    jobs = job_improvements()
    for r in rows:
        key = (r["scene"], r["start"])
        r["render_improvement_pct"] = f"{render[key]:.1f}" if key in render else ""
        r["job_improvement_pct"], r["job_paired_pct"] = job_cells(jobs, key)
    with open(os.path.join(RESULTS, "optimizer.md")) as f:
        old_machine = next((l[len("Machine: "):].strip().rstrip(".") for l in f
                            if l.startswith("Machine: ")), "unknown")
    write_md(rows, args, old_machine)
    print(f"rewrote {os.path.join(RESULTS, 'optimizer.md')} from optimizer.csv")
    return 0


def write_md(rows, args, machine_text):
    with open(os.path.join(RESULTS, "optimizer.md"), "w") as f:
        f.write("# Insertion-based optimizer\n\n")
        f.write(f"Machine: {machine_text}.\n\n")
        f.write(f"Command: `python3 bench/optimizer.py --time-limit {args.time_limit:g}` "
                "(Release build, one thread). Each row is one run of `bvhopt optimize SCENE "
                "--builder START --collapse --max-leaf 8 --time-limit "
                f"{args.time_limit:g} --trace T.csv --json` with the optimizer's defaults "
                "(batch 1% of the inner nodes, combined measure passing over settled nodes, "
                "random selection after 5 batches without a new best or after a batch gaining "
                "under 0.3% of the largest one, converged after 20; moves judged by the "
                "collapsed cost). Costs: SAH with C_T = 3, "
                "C_I = 2, normalised by the root's area, after the SAH leaf collapse (at most "
                "8 triangles per leaf), before and after optimizing. 90% / 99% at: seconds "
                "until the collapsed cost covered that share of the run's whole drop "
                "(the time spent computing the collapsed cost for the trace is not counted). "
                "Render-time improvement: how much faster the optimized tree traces the same "
                "1024x768 primary rays plus one shadow ray per hit than the tree it started "
                "from (the sweep-SAH or the spatial-median tree of the row; 2 threads, "
                f"medians of the runs), from {render_source()}; empty for a row those files "
                "do not cover. Job: what a job gets with the default objective (rays: the "
                "checkpoint the job's ray sample prices lowest) and the tree the sample "
                "chose (never-slower rule), from the same objectives.json; the median of "
                "the frame times and the median of the per-run paired ratios.\n\n")
        f.write("| scene | triangles | start | C before | C after | reduction % | build s | "
                "optimize s | batches | stop | 90% at s | 99% at s | render-time improvement % | "
                "job: render-time improvement % | job: paired % |\n"
                "|---|---:|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|\n")
        for r in rows:
            f.write(f"| {r['scene']} | {r['triangles']} | {r['start']} | {r['cost_before']:.2f} | "
                    f"{r['cost_after']:.2f} | {r['reduction_pct']:.1f} | {r['build_s']:.3f} | "
                    f"{r['optimize_s']:.2f} | {r['batches']} | {r['stop']} | {r['t90_s']:.3f} | "
                    f"{r['t99_s']:.3f} | {r['render_improvement_pct']} | "
                    f"{r.get('job_improvement_pct', '')} | {r.get('job_paired_pct', '')} |\n")
        f.write("\nPlots (collapsed cost, both starts): ")
        f.write(", ".join(f"[{n}](plots/{n}_batches.png) / [s](plots/{n}_seconds.png)"
                          for n in sorted({r['scene'] for r in rows})))
        f.write("\n")
    print(f"wrote {os.path.join(RESULTS, 'optimizer.md')}")


if __name__ == "__main__":
    sys.exit(main())
