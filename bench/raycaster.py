#!/usr/bin/env python3
"""The raycaster against Embree 3: for crytek_sponza, conference and sibenik from
../shared/scenes, runs build/release/bench/raycast_bench (bench/raycast/, built when
Embree 3 is installed) and writes bench/results/raycaster.md and raycaster.json.

Per scene: our BVH (full-sweep SAH, leaf collapse to at most 8 triangles) as built and
after the insertion optimizer (--optimize-seconds, default 60, then the same collapse),
both flattened to the 4-wide layout; Embree 3 (build quality medium, the default) with
rtcIntersect1/rtcOccluded1 and with the 8-wide packet calls. All trace the same rays in
the same process, alternating run by run: 1024x768 primary rays from a pinhole camera at
the centre of the scene's box looking along (1, -0.1, 0.15), and one shadow ray per
primary hit towards a point light inside the box (window [1e-3, dist - 1e-3]). Mrays/s
are medians of --runs runs (default 5) on 1 and 2 threads; threads take chunks of 256
rays from an atomic counter, for us and for Embree alike.

Usage: python3 bench/raycaster.py [--runs N] [--optimize-seconds S] [--only NAME,...|all]
                                  [--embree-quality medium|high] [--from-json FILE]"""
import argparse
import json
import os
import subprocess
import sys

from common import RESULTS, ROOT, machine, shared_dir

SCENES = ["crytek_sponza", "conference", "sibenik"]
# Embree, 2 threads, one camera inside each scene, as measured for the issue.
ISSUE_EMBREE = {"crytek_sponza": (6.7, 17.5), "conference": (13.6, 23.0),
                "sibenik": (12.1, 17.7)}
METHODS = [("ours_sweep", "ours, sweep SAH"), ("ours_optimized", "ours, optimized"),
           ("embree_1", "Embree rtcIntersect1/Occluded1"),
           ("embree_8", "Embree rtcIntersect8/Occluded8")]


def build_bench():
    """Configures the Release build (benchmarks never use a debug build) and builds only
    raycast_bench; returns its path, or None when it is not built (no Embree 3)."""
    build = os.path.join(ROOT, "build", "release")
    subprocess.run(["cmake", "-S", ROOT, "-B", build, "-G", "Ninja",
                    "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    p = subprocess.run(["cmake", "--build", build, "--target", "raycast_bench"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    exe = os.path.join(build, "bench", "raycast_bench")
    if p.returncode != 0:
        if "unknown target" in p.stdout:
            return None
        sys.exit(f"bench/raycaster.py: building raycast_bench failed:\n{p.stdout}")
    return exe if os.path.isfile(exe) else None


def run_scene(exe, path, args, extra=()):
    argv = [exe, path, "--runs", str(args.runs), "--threads", "1,2",
            "--optimize-seconds", str(args.optimize_seconds),
            "--embree-quality", args.embree_quality] + list(extra)
    print("bench/raycaster.py: " + " ".join(argv), flush=True)
    p = subprocess.run(argv, stdout=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"bench/raycaster.py: raycast_bench failed ({p.returncode}) on {path}")
    return json.loads(p.stdout)


def fmt(x):
    return f"{x:.2f}"


def write_md(results, args, skipped):
    m = lambda r, mth, th, kind: r["mrays"][mth][str(th)][kind]
    lines = ["# Raycaster: bvhopt against Embree 3", "",
             f"Machine: {machine()}.", "",
             f"Command: `python3 bench/raycaster.py --runs {args.runs} --optimize-seconds "
             f"{args.optimize_seconds:g} --embree-quality {args.embree_quality}"
             f"{' --only ' + args.only if args.only else ''}` "
             "(Release build; `build/release/bench/raycast_bench`).", "",
             "Rays: 1024x768 primary rays from a pinhole camera at the centre of the "
             "scene's box looking along (1, -0.1, 0.15) (70 degrees wide, 8x8 tiles), "
             "then one shadow ray per primary hit to a point light at centre + (0.1, 0.3, "
             "0.05) x extent, window [1e-3, dist - 1e-3]. Every method traces the same "
             "rays in the same process, the methods alternating within each run; Mrays/s "
             f"are medians of {args.runs} runs. Threads take chunks of 256 rays from an "
             "atomic counter (ours: `ray_bvh_intersect_batch` / `ray_bvh_occluded_batch`; "
             "Embree: the same scheme around rtcIntersect1/rtcOccluded1, or the 8-wide "
             "calls on each group of 8 consecutive rays, one row of a tile).", "",
             "Ours: full-sweep SAH, leaf collapse (at most 8 triangles), flattened to the "
             "4-wide layout (SSE2 box tests, double-precision watertight triangle test); "
             f"\"optimized\" is the same tree after the insertion optimizer (at most "
             f"{args.optimize_seconds:g} s, collapsed-cost tracking, then the same "
             f"collapse). Embree 3: build quality {args.embree_quality}, default scene "
             "flags (not robust), whatever ISA it picks at run time.", ""]
    if skipped:
        lines += [f"Skipped (not found): {', '.join(skipped)}.", ""]
    scaling = ", ".join(
        f"{r['scene']} {m(r, 'embree_1', 2, 'primary') / m(r, 'embree_1', 1, 'primary'):.2f}x"
        for r in results)
    lines += ["Contention check: Embree's own 2-thread over 1-thread primary-ray speed-up was "
              f"{scaling} (about 1.9x when nothing else runs on the machine; less means "
              "other work shared the cores during that scene, which the alternating order "
              "spreads over all methods alike).", ""]
    lines += ["## Throughput (Mrays/s)", "",
              "| scene | triangles | threads | rays | " +
              " | ".join(name for _, name in METHODS) +
              " | ours opt / Embree 1 | issue's Embree (2 thr) |",
              "|---|---:|---:|---|" + "---:|" * len(METHODS) + "---:|---:|"]
    for r in results:
        for th in (1, 2):
            for kind, label in (("primary", "primary"), ("shadow", "shadow")):
                vals = [m(r, mth, th, kind) for mth, _ in METHODS]
                ratio = vals[1] / vals[2] if vals[2] > 0 else 0.0
                issue = ISSUE_EMBREE.get(r["scene"])
                ref = fmt(issue[0 if kind == "primary" else 1]) if issue and th == 2 else ""
                lines.append(f"| {r['scene']} | {r['triangles']} | {th} | {label} | " +
                             " | ".join(fmt(v) for v in vals) + f" | {ratio:.2f}x | {ref} |")
    lines += ["", "## Sweep SAH tree against the optimized tree (same rays, ours)", "",
              "Render time = primary + shadow traversal time of one frame (from the "
              "median Mrays/s); improvement = time(sweep) / time(optimized) - 1.", "",
              "| scene | threads | SAH cost sweep | SAH cost optimized | optimize s | "
              "frame ms sweep | frame ms optimized | improvement % | node visits / ray "
              "(primary, shadow) sweep | optimized | triangle tests / ray sweep | optimized |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|---|"]
    for r in results:
        for th in (1, 2):
            ms = {}
            for mth in ("ours_sweep", "ours_optimized"):
                ms[mth] = 1e3 * (r["primary_rays"] / (m(r, mth, th, "primary") * 1e6) +
                                 r["shadow_rays"] / (m(r, mth, th, "shadow") * 1e6))
            imp = 100.0 * (ms["ours_sweep"] / ms["ours_optimized"] - 1.0)
            ts, to = r["tree_sweep"], r["tree_optimized"]
            lines.append(
                f"| {r['scene']} | {th} | {r['sah_sweep']:.2f} | {r['sah_optimized']:.2f} | "
                f"{r['optimize_seconds']:.1f} | {ms['ours_sweep']:.1f} | "
                f"{ms['ours_optimized']:.1f} | {imp:+.1f} | "
                f"{ts['primary_node_visits']:.1f}, {ts['shadow_node_visits']:.1f} | "
                f"{to['primary_node_visits']:.1f}, {to['shadow_node_visits']:.1f} | "
                f"{ts['primary_tri_tests']:.1f}, {ts['shadow_tri_tests']:.1f} | "
                f"{to['primary_tri_tests']:.1f}, {to['shadow_tri_tests']:.1f} |")
    lines += ["", "## Node width: binary against 4-wide (ours, sweep tree)", "",
              "The same tree flattened to binary nodes (both child boxes in one 64-byte "
              "node, SSE2 two boxes at a time) and to 4-wide nodes (128 bytes, SSE2 four "
              "boxes at a time). The binary numbers come from a separate process run right "
              "after the main one (not interleaved with it).", "",
              "| scene | threads | binary primary | 4-wide primary | binary shadow | "
              "4-wide shadow | node visits / primary ray binary, 4-wide |",
              "|---|---:|---:|---:|---:|---:|---|"]
    for r in results:
        for th in (1, 2):
            b, w = r["width2_sweep"][str(th)], r["mrays"]["ours_sweep"][str(th)]
            lines.append(f"| {r['scene']} | {th} | {fmt(b['primary'])} | {fmt(w['primary'])} | "
                         f"{fmt(b['shadow'])} | {fmt(w['shadow'])} | "
                         f"{r['width2_tree']['primary_node_visits']:.1f}, "
                         f"{r['tree_sweep']['primary_node_visits']:.1f} |")
    lines += ["", "## Agreement", "",
              "Against our sweep-tree results on the same rays: rays where hit/miss differs, "
              "where both hit but different triangles (ties on shared edges, Embree's "
              "non-watertight test), where the same triangle is hit at a t more than 1e-4 "
              "relative apart, and shadow rays whose occlusion differs. Our two trees must "
              "agree bit for bit (t, barycentrics, triangle).", "",
              "| scene | primary hits / rays | shadow rays | sweep vs optimized: differing "
              "records | Embree 1: hit / triangle / t / occluded | Embree 8: hit / "
              "triangle / t / occluded |",
              "|---|---|---:|---:|---|---|"]
    for r in results:
        a = r["agreement"]
        e1, e8 = a["embree_1"], a["embree_8"]
        q = lambda e: (f"{e['hit_mismatch']} / {e['prim_mismatch']} / {e['t_mismatch']} / "
                       f"{e['occluded_mismatch']}")
        lines.append(f"| {r['scene']} | {r['primary_hits']} / {r['primary_rays']} | "
                     f"{r['shadow_rays']} | {a['ours_sweep_vs_optimized_bitwise_diffs']} | "
                     f"{q(e1)} | {q(e8)} |")
    lines.append("")
    with open(os.path.join(RESULTS, "raycaster.md"), "w") as f:
        f.write("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--optimize-seconds", type=float, default=60.0)
    ap.add_argument("--embree-quality", choices=["medium", "high"], default="medium")
    ap.add_argument("--only", default="",
                    help="comma-separated scene names, or all (every scene of ../shared)")
    ap.add_argument("--from-json", default="",
                    help="rewrite raycaster.md from a saved raycaster.json, running nothing")
    args = ap.parse_args()
    if args.from_json:
        with open(args.from_json) as f:
            write_md(json.load(f), args, [])
        return 0
    shared = shared_dir()
    if not shared:
        print("bench/raycaster.py: ../shared/scenes not found (set BVHOPT_SHARED); skipped")
        return 0
    exe = build_bench()
    if not exe:
        print("bench/raycaster.py: raycast_bench was not built (Embree 3 not found: "
              "apt-get install libembree-dev); skipped")
        return 0
    if args.only == "all":  # every mesh of ../shared/scenes, the three above first
        more = sorted(f[:-len(".obj.gz")] for f in os.listdir(os.path.join(shared, "scenes"))
                      if f.endswith(".obj.gz") and f[:-len(".obj.gz")] not in SCENES)
        names = SCENES + more
    else:
        names = [n for n in SCENES if not args.only or n in args.only.split(",")]
    results, skipped = [], []
    for name in names:
        path = os.path.join(shared, "scenes", name + ".obj.gz")
        if not os.path.isfile(path):
            print(f"bench/raycaster.py: {path} not found; skipped")
            skipped.append(name)
            continue
        load0 = os.getloadavg()[0]
        r = run_scene(exe, path, args)
        r["scene"] = name
        # Other work on the machine shows up here; the methods alternate within each
        # run, so the ratios suffer less than the absolute numbers.
        r["loadavg_1min"] = [load0, os.getloadavg()[0]]
        # The binary layout on the sweep tree, ours only, for the width comparison.
        w2 = run_scene(exe, path, argparse.Namespace(**{**vars(args), "optimize_seconds": 0}),
                       ["--node-width", "2", "--no-embree"])
        r["width2_sweep"] = w2["mrays"]["ours_sweep"]
        r["width2_tree"] = w2["tree_sweep"]
        # The spatial-median start too, ours only: the render-time improvement of the
        # tree optimized from it over the median tree itself (optimizer.md's median rows).
        med = run_scene(exe, path, args, ["--start", "median", "--no-embree"])
        r["median_start"] = {"mrays": {k: med["mrays"][k] for k in ("ours_sweep",
                                                                   "ours_optimized")},
                             "sah_start": med["sah_sweep"], "sah_optimized": med["sah_optimized"],
                             "optimize_seconds": med["optimize_seconds"]}
        results.append(r)
    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "raycaster.json"), "w") as f:
        json.dump(results, f, indent=1)
    write_md(results, args, skipped)
    print(f"bench/raycaster.py: wrote {os.path.join(RESULTS, 'raycaster.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
