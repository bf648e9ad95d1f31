#!/usr/bin/env python3
"""Runs every builder on every scene of ../shared/scenes and writes
bench/results/builders.md (and .csv): triangles, build seconds (median of 5, one
thread), SAH cost after the SAH leaf collapse (max 8 per leaf), C_T = 3, C_I = 2.

With --parallel: the sweep and binned builders on 1 and on --threads threads, side by
side (each round runs both back to back, so a change in the machine's load hits both),
written to bench/results/builders_parallel.md (and .csv): the median build time of each,
their ratio, and how much CPU other processes took meanwhile (the machines are shared,
and a busy second core shows as a lower speed-up; such rounds are run again).

Usage: python3 bench/builders.py [--repeat N] [--only NAME[,NAME...]]
       python3 bench/builders.py --parallel [--threads T] [--rounds R] [--repeat N]
           [--retries K] [--max-other-load C] [--only NAME[,NAME...]] [--build DIR]
           [--commit-note TEXT]"""
import argparse
import csv
import os
import resource
import statistics
import subprocess
import sys
import time

from common import (RESULTS, ROOT, machine, release_binary, run_json, scene_name, scenes,
                    shared_dir)

BUILDERS = ["median", "sweep", "binned"]
PARALLEL_BUILDERS = ["sweep", "binned"]
PARALLEL_SCENES = ["crytek_sponza", "conference", "lego_bulldozer"]


def bench_binary(build):
    """bvhopt of the Release build folder `build` (configured when new; its target built),
    or of build/release (common.release_binary) when None."""
    if not build:
        return release_binary()
    build = os.path.abspath(build)
    if not os.path.isfile(os.path.join(build, "CMakeCache.txt")):
        subprocess.run(["cmake", "-S", ROOT, "-B", build, "-G", "Ninja",
                        "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", build, "--target", "bvhopt"], check=True,
                   stdout=subprocess.DEVNULL)
    return os.path.join(build, "bvhopt")


def busy_cpu_seconds():
    """CPU seconds the whole machine has spent busy (all cores, steal excluded)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    ticks = os.sysconf("SC_CLK_TCK")
    return (v[0] + v[1] + v[2] + v[5] + v[6]) / ticks


def children_cpu_seconds():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed_run(argv):
    """run_json(argv), plus the CPU other processes used meanwhile, in cores (0: the
    machine was ours; 1: another process kept a core busy the whole time)."""
    b0, c0, t0 = busy_cpu_seconds(), children_cpu_seconds(), time.monotonic()
    r = run_json(argv)
    b1, c1, t1 = busy_cpu_seconds(), children_cpu_seconds(), time.monotonic()
    others = max(0.0, (b1 - b0) - (c1 - c0)) / max(t1 - t0, 1e-9)
    return r, others


def parallel_main(args, shared, exe):
    only = set(filter(None, args.only.split(","))) or set(PARALLEL_SCENES)
    paths = [p for p in scenes(shared) if scene_name(p) in only]
    threads = [1, args.threads]
    rows = []
    for path in paths:
        name = scene_name(path)
        for b in PARALLEL_BUILDERS:
            times = {t: [] for t in threads}
            ratios, others = [], []
            shape = {}
            redone = 0
            for rnd in range(args.rounds):
                # A round whose runs shared the machine with another busy process is run
                # again (at most --retries times); the order alternates so that neither
                # thread count always runs first.
                order = threads if rnd % 2 == 0 else threads[::-1]
                for attempt in range(args.retries + 1):
                    got, busy = {}, []
                    for t in order:
                        r, load = timed_run([exe, "build", path, "--builder", b, "--threads",
                                             str(t), "--repeat", str(args.repeat), "--json"])
                        got[t] = r
                        busy.append(load)
                    if max(busy) <= args.max_other_load or attempt == args.retries:
                        break
                    redone += 1
                for t in threads:
                    r = got[t]
                    # The same tree for every thread count: its size and cost agree.
                    key = (r["nodes"], r["depth"], r["sah_cost"])
                    if shape.setdefault("tree", key) != key:
                        sys.exit(f"bench: {name} {b}: {t} threads built a different tree "
                                 f"({key} against {shape['tree']})")
                    times[t] += r["build_seconds_all"]
                ratios.append(got[1]["build_seconds"] / got[args.threads]["build_seconds"])
                others += busy
                print(f"{name:16s} {b:7s} round {rnd + 1}: "
                      f"1 thread {got[1]['build_seconds']:.4f} s, "
                      f"{args.threads} threads {got[args.threads]['build_seconds']:.4f} s, "
                      f"other load {max(busy):.2f} cores", flush=True)
            m1 = statistics.median(times[1])
            mt = statistics.median(times[args.threads])
            rows.append({"scene": name, "builder": b, "triangles": got[1]["triangles"],
                         "builds": len(times[1]), "median_1_s": m1, "median_t_s": mt,
                         "speedup": m1 / mt, "round_speedup": statistics.median(ratios),
                         "min_speedup": min(times[1]) / min(times[args.threads]),
                         "other_load_mean": statistics.mean(others),
                         "other_load_max": max(others), "rounds_redone": redone})
            print(f"{name:16s} {b:7s} 1 thread {m1:.4f} s, {args.threads} threads {mt:.4f} s: "
                  f"x{m1 / mt:.2f}", flush=True)
    write_parallel(args, rows)
    return 0


def write_parallel(args, rows):
    os.makedirs(RESULTS, exist_ok=True)
    fields = ["scene", "builder", "triangles", "builds", "median_1_s", "median_t_s", "speedup",
              "round_speedup", "min_speedup", "other_load_mean", "other_load_max",
              "rounds_redone"]
    with open(os.path.join(RESULTS, "builders_parallel.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    command = "python3 bench/builders.py " + " ".join(
        a if " " not in a else f"'{a}'" for a in sys.argv[1:])
    nice = os.nice(0)
    if nice:
        command = f"nice -n {nice} " + command
    t = args.threads
    with open(os.path.join(RESULTS, "builders_parallel.md"), "w") as f:
        f.write("# Builders on 1 and %d threads\n\n" % t)
        f.write(f"Machine: {machine()}.")
        if args.commit_note:
            f.write(f" Commit note: {args.commit_note}.")
        f.write("\n\n")
        f.write(f"Command: `{command}` (Release build). Each round runs `bvhopt build SCENE "
                f"--builder B --threads N --repeat {args.repeat} --json` for N = 1 and N = {t} "
                f"back to back (the order alternating), {args.rounds} rounds; the times are "
                f"those of bvh_build_mesh (triangle boxes plus the build), no leaf collapse. "
                f"\"1 thread s\" and \"{t} threads s\" are medians over all builds and "
                f"\"speed-up\" their ratio; \"per round\" is the median of the rounds' own "
                f"ratios, \"min\" the ratio of the fastest builds. Other load: CPU other "
                f"processes used during the runs, in cores (mean / max); a round in which it "
                f"exceeded {args.max_other_load} was run again, at most {args.retries} times "
                f"(\"redone\"). Load from outside this virtual machine (other tenants of the "
                f"host, whose memory traffic slows the two-thread runs most) cannot be seen "
                f"here and shows as spread between rounds. The tree is the same for every "
                f"thread count (checked: nodes, depth, SAH cost).\n\n")
        f.write(f"| scene | builder | triangles | builds | 1 thread s | {t} threads s | "
                "speed-up | per round | min | other load | redone |\n"
                "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n")
        for r in rows:
            f.write(f"| {r['scene']} | {r['builder']} | {r['triangles']} | {r['builds']} | "
                    f"{r['median_1_s']:.4f} | {r['median_t_s']:.4f} | {r['speedup']:.2f} | "
                    f"{r['round_speedup']:.2f} | {r['min_speedup']:.2f} | "
                    f"{r['other_load_mean']:.2f} / {r['other_load_max']:.2f} | "
                    f"{r['rounds_redone']} |\n")
    print(f"wrote {os.path.join(RESULTS, 'builders_parallel.md')}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", default="")
    ap.add_argument("--parallel", action="store_true",
                    help="sweep and binned on 1 and --threads threads")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--retries", type=int, default=3,
                    help="times a round is run again when another process was busy")
    ap.add_argument("--max-other-load", type=float, default=0.1,
                    help="cores other processes may use during a round")
    ap.add_argument("--build", default="", help="Release build folder (default build/release)")
    ap.add_argument("--commit-note", default="", help="said after the commit in the results")
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/builders.py: ../shared not found (set BVHOPT_SHARED); nothing measured")
        return 0
    exe = bench_binary(args.build)
    if args.parallel:
        return parallel_main(args, shared, exe)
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
