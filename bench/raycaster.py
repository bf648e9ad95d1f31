#!/usr/bin/env python3
"""The raycaster against Embree 3: for crytek_sponza, conference and sibenik from
../shared/scenes, runs raycast_bench (bench/raycast/, built when Embree 3 is installed;
from build/release, or --build DIR) and writes raycaster.md and raycaster.json to
bench/results (or --out DIR).

Per scene: our BVH (full-sweep SAH, leaf collapse to at most 8 triangles) as built and
after the insertion optimizer (--optimize-seconds, default 60, then the same collapse),
both flattened at every node width of --widths (default 4,8; a width the raycaster
rejects is skipped with a message); the optimizer runs with a job's default objective
(--objective rays: the checkpoint the job's ray sample prices lowest), and the "job
tree" is the one a job traces: of the two, the one the ray sample prices lower
(raycast_bench's tree_used), at the renderer's width (8 when measured). Embree 3 at build quality medium and high
(--embree-quality), each with rtcIntersect1/rtcOccluded1 and with rtcIntersect8/
rtcOccluded8 under a coherent intersect context (RTC_INTERSECT_CONTEXT_FLAG_COHERENT)
on groups of 8 rays: one row of an 8x8 tile (8x1) and a 4x2 block of it, both by
default (--embree-group). All trace the same rays in the same process, alternating run by
run: 1024x768 primary rays from a pinhole camera at the centre of the scene's box looking
along (1, -0.1, 0.15), and one shadow ray per primary hit towards a point light inside
the box (window [1e-3, dist - 1e-3]). Mrays/s are medians of --runs runs (default 5) on
1 and 2 threads (--threads); threads take chunks of 256 rays from an atomic counter, for
us and for Embree alike. Node visits and triangle tests per ray are counted for ours
(ray_counters); Embree 3 does not expose its counters in release builds.

Two more processes per scene, ours only (skipped with --no-extra): the sweep tree at
node width 2, and the spatial-median start tree with its optimized tree (for
bench/optimizer.py, which reads raycaster.json).

Usage: python3 bench/raycaster.py [--runs N] [--optimize-seconds S] [--only NAME,...|all]
                                  [--widths 4,8] [--threads 1,2]
                                  [--embree-quality both|medium|high]
                                  [--embree-group both|8x1|4x2] [--no-extra]
                                  [--build DIR] [--no-build] [--out DIR]
                                  [--from-json FILE]"""
import argparse
import json
import os
import shlex
import subprocess
import sys
import time

from common import RESULTS, ROOT, build_dir, build_type, machine, shared_dir

SCENES = ["crytek_sponza", "conference", "sibenik"]
# Embree, 2 threads, one camera inside each scene, as measured for the issue.
ISSUE_EMBREE = {"crytek_sponza": (6.7, 17.5), "conference": (13.6, 23.0),
                "sibenik": (12.1, 17.7)}
KINDS = ("primary", "shadow")


def build_bench(arg, no_build=False):
    """Builds raycast_bench in the build folder (build/release is configured as a
    Release build every time; a --build folder only when it has no CMakeCache.txt);
    returns (path or None when it is not built for want of Embree 3, folder). no_build:
    the binary as it is."""
    build = build_dir(arg)
    if no_build:
        exe = os.path.join(build, "bench", "raycast_bench")
        return (exe if os.path.isfile(exe) else None), build
    if not arg and not os.environ.get("BVHOPT_BUILD") or build_type(build) is None:
        subprocess.run(["cmake", "-S", ROOT, "-B", build, "-G", "Ninja",
                        "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    if build_type(build) != "Release":
        print(f"bench/raycaster.py: warning: {build} is a {build_type(build) or 'default'} "
              "build, not Release", file=sys.stderr)
    p = subprocess.run(["cmake", "--build", build, "--target", "raycast_bench"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    exe = os.path.join(build, "bench", "raycast_bench")
    if p.returncode != 0:
        if "unknown target" in p.stdout:
            return None, build
        sys.exit(f"bench/raycaster.py: building raycast_bench failed:\n{p.stdout}")
    return (exe if os.path.isfile(exe) else None), build


def run_scene(exe, path, args, extra=(), optimize_seconds=None):
    argv = [exe, path, "--runs", str(args.runs), "--threads", args.threads,
            "--optimize-seconds", str(args.optimize_seconds if optimize_seconds is None
                                      else optimize_seconds), "--objective", "rays"] + list(extra)
    print("bench/raycaster.py: " + " ".join(argv), flush=True)
    p = subprocess.run(argv, stdout=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"bench/raycaster.py: raycast_bench failed ({p.returncode}) on {path}")
    return json.loads(p.stdout)


# -- reading one scene's results ----------------------------------------------------------

def fmt(x):
    return f"{x:.2f}" if x is not None else "-"


def ratio(a, b):
    return f"{a / b:.2f}x" if a and b else "-"


def threads_of(r):
    return [int(t) for t in next(iter(r["mrays"].values()))]


def mr(r, method, th, kind):
    v = r["mrays"].get(method)
    return v[str(th)][kind] if v else None


def frame_ms(r, method, th):
    """Primary + shadow traversal time of one frame from the median Mrays/s."""
    p, s = mr(r, method, th, "primary"), mr(r, method, th, "shadow")
    if not p or not s:
        return None
    return 1e3 * (r["primary_rays"] / (p * 1e6) + r["shadow_rays"] / (s * 1e6))


def ours(tree, w):
    return f"ours_{tree}_w{w}"


def job_tree(r):
    """The tree a job renders with: the renderer's width (8 when measured, else the widest)
    and, of the sweep and the optimized tree, the one the job's ray sample prices lower
    (raycast_bench's tree_used: the never-slower rule). Returns (method, tree, width)."""
    w = 8 if 8 in r["node_widths"] else max(r["node_widths"])
    tree = "sweep" if r.get("tree_used") == "start" else "optimized"
    return ours(tree, w), tree, w


def job_tree_packets(r):
    """The packet method of the job tree's width and tree, or None."""
    jt, _, _ = job_tree(r)
    return jt + "_pkt" if jt + "_pkt" in r["mrays"] else None


def embree_packet(r, q, th, kind):
    """Embree's best packet rate for quality q: the better of the 8x1 and 4x2 groups
    when both were measured (the label says which)."""
    cands = [(mr(r, f"embree_{q}_8", th, kind), "8x1")]
    if f"embree_{q}_8_4x2" in r["mrays"]:
        cands.append((mr(r, f"embree_{q}_8_4x2", th, kind), "4x2"))
    else:
        cands[0] = (cands[0][0], r["embree"]["packet_group"])
    cands = [c for c in cands if c[0]]
    return max(cands) if cands else (None, "")


def add_aliases(r):
    """The keys bench/optimizer.py reads (mrays ours_sweep / ours_optimized): the first
    node width's trees."""
    w = r["node_widths"][0]
    r["mrays"]["ours_sweep"] = r["mrays"][ours("sweep", w)]
    r["mrays"]["ours_optimized"] = r["mrays"][ours("optimized", w)]


# -- the markdown ------------------------------------------------------------------------

def command_line(args):
    parts = ["python3", "bench/raycaster.py", "--runs", str(args.runs), "--optimize-seconds",
             f"{args.optimize_seconds:g}", "--widths", args.widths, "--threads", args.threads,
             "--embree-quality", args.embree_quality, "--embree-group", args.embree_group]
    if args.only:
        parts += ["--only", args.only]
    if args.no_extra:
        parts.append("--no-extra")
    return shlex.join(parts)


def write_md(results, args, skipped, out_dir, build="build/release"):
    qs = results[0]["embree"]["qualities"] if results else []
    widths = sorted({w for r in results for w in r["node_widths"]})
    skipped_w = sorted({(s["width"], s["message"]) for r in results
                        for s in r.get("widths_skipped", [])})
    both_groups = any(f"embree_{q}_8_4x2" in r["mrays"] for r in results for q in qs)
    ctx = results[0]["embree"]["packet_context"] if results else "coherent"
    L = ["# Raycaster: bvhopt against Embree 3", "",
         f"Machine: {machine()}.", "",
         f"Command: `{command_line(args)}` (Release build; `{build}/bench/raycast_bench`).",
         "",
         "Rays: 1024x768 primary rays from a pinhole camera at the centre of the scene's box "
         "looking along (1, -0.1, 0.15) (70 degrees wide, 8x8 tiles), then one shadow ray "
         "per primary hit to a point light at centre + (0.1, 0.3, 0.05) x extent, window "
         "[1e-3, dist - 1e-3]. Every method traces the same rays in the same process, the "
         f"methods alternating within each run; Mrays/s are medians of {args.runs} "
         f"run{'s' if args.runs != 1 else ''}. "
         "Threads take chunks of 256 rays from an atomic counter (ours: "
         "`ray_bvh_intersect_batch` / `ray_bvh_occluded_batch`; Embree: the same scheme "
         "around rtcIntersect1/rtcOccluded1, or around rtcIntersect8/rtcOccluded8 on groups "
         "of 8 rays of a tile: 8x1 is one row of 8 pixels, 4x2 a block of 4 by 2 pixels; "
         "shadow rays keep the primary rays' order).", "",
         "Ours: full-sweep SAH, leaf collapse (at most 8 triangles), flattened to "
         + ", ".join(f"{w}-wide" for w in widths) + " nodes (double-precision watertight "
         "triangle test); \"optimized\" is the same tree after the insertion optimizer (at "
         f"most {args.optimize_seconds:g} s, collapsed-cost tracking, then the same "
         "collapse; objective rays, a job's default: the tree kept is the optimizer checkpoint "
         "the job's ray sample prices lowest). **Job tree**: the tree a job traces, the one "
         "of the two the ray sample prices lower (raycast_bench's tree_used), at width 8; "
         "the ratios use it.", ""]
    for w, msg in skipped_w:
        L += [f"Node width {w}: skipped, `ray_bvh_create` rejects it in this build "
              f"({msg}).", ""]
    L += ["Embree 3 (" + ", ".join(f"build quality {q}" for q in qs) + "): default scene "
          "flags (not robust), whatever ISA it picks at run time. The packet calls get an "
          f"intersect context with flags = RTC_INTERSECT_CONTEXT_FLAG_{ctx.upper()} "
          "(rtcInitIntersectContext, then the flag), which makes Embree trace the 8 rays "
          "through the tree together; rtcIntersect1/rtcOccluded1 keep the default context "
          "(the flag does nothing for single rays)."
          + (" The packet columns take the better of the 8x1 and 4x2 groups per row "
             "(letter after the number: r = 8x1 row, b = 4x2 block); the A/B is in its own "
             "table below." if both_groups else ""), ""]
    if skipped:
        L += [f"Skipped (not found): {', '.join(skipped)}.", ""]
    if results and all(t in threads_of(r) for r in results for t in (1, 2)):
        def emb_scaling(r):
            q = qs[0]
            return mr(r, f"embree_{q}_1", 2, "primary") / mr(r, f"embree_{q}_1", 1, "primary")
        scaling = ", ".join(f"{r['scene']} {emb_scaling(r):.2f}x" for r in results)
        L += [f"Contention check: Embree's own ({qs[0]}, rtcIntersect1) 2-thread over "
              f"1-thread primary-ray speed-up was {scaling} (about 1.9x when nothing else "
              "runs on the machine; less means other work shared the cores during that "
              "scene, which the alternating order spreads over all methods alike).", ""]

    # Throughput
    ours_cols = [(ours(t, w), f"ours w{w} {t}") for w in widths for t in ("sweep", "optimized")]
    emb1 = [(f"embree_{q}_1", f"Embree {q} Intersect1/Occluded1") for q in qs]
    emb8 = [q for q in qs]
    head = (["scene", "triangles", "threads", "rays"] + [n for _, n in ours_cols] +
            ["ours, job tree", "ours packets, job tree"] + [n for _, n in emb1] +
            [f"Embree {q} Intersect8/Occluded8 ({ctx})" for q in emb8] +
            [f"job / Embree {q} 1" for q in qs] +
            [f"job packets / Embree {q} 8" for q in qs] + ["issue's Embree (2 thr)"])
    L += ["## Throughput (Mrays/s)", "",
          "| " + " | ".join(head) + " |",
          "|---|---:|---:|---|" + "---:|" * (len(head) - 4)]
    for r in results:
        jt, jtree, jw = job_tree(r)
        jp = job_tree_packets(r)
        for th in threads_of(r):
            for kind in KINDS:
                job = mr(r, jt, th, kind)
                job_pkt = mr(r, jp, th, kind) if jp else None
                row = [r["scene"], str(r["triangles"]), str(th), kind]
                row += [fmt(mr(r, m, th, kind)) for m, _ in ours_cols]
                row.append(f"{fmt(job)} ({jtree} w{jw})")
                row.append(fmt(job_pkt))
                e1 = [mr(r, m, th, kind) for m, _ in emb1]
                e8 = [embree_packet(r, q, th, kind) for q in emb8]
                row += [fmt(v) for v in e1]
                row += [fmt(v) + (("r" if g == "8x1" else "b") if both_groups and v else "")
                        for v, g in e8]
                row += [ratio(job, v) for v in e1] + [ratio(job_pkt, v) for v, _ in e8]
                issue = ISSUE_EMBREE.get(r["scene"])
                row.append(fmt(issue[KINDS.index(kind)]) if issue and th == 2 else "")
                L.append("| " + " | ".join(row) + " |")

    # Work per ray
    w2 = any("width2_tree" in r for r in results)
    wcols = [(f"{t}_w{w}", f"ours w{w} {t}") for w in widths for t in ("sweep", "optimized")]
    head = (["scene", "rays"] + [n for _, n in wcols] + (["ours w2 sweep"] if w2 else []) +
            [f"Embree {q}" for q in qs])
    L += ["", "## Work per ray: node visits / triangle tests", "",
          "Per ray, from one single-threaded pass of each tree over the same rays "
          "(`ray_counters`: inner nodes fetched, each testing all its children's boxes; "
          "ray/triangle tests). Embree 3 counts nothing in its release builds (its "
          "statistics counters need an Embree built with EMBREE_STAT_COUNTERS, which the "
          "Debian package is not), so its cells say \"not exposed\".", "",
          "| " + " | ".join(head) + " |", "|---|---|" + "---|" * (len(head) - 2)]
    for r in results:
        for kind in KINDS:
            row = [r["scene"], kind]
            for key, _ in wcols:
                t = r["trees"].get(key)
                row.append(f"{t[kind + '_node_visits']:.1f} / {t[kind + '_tri_tests']:.1f}"
                           if t else "-")
            if w2:
                t = r.get("width2_tree")
                row.append(f"{t[kind + '_node_visits']:.1f} / {t[kind + '_tri_tests']:.1f}"
                           if t else "-")
            row += ["not exposed"] * len(qs)
            L.append("| " + " | ".join(row) + " |")

    # Sweep against optimized
    L += ["", "## Sweep SAH tree against the optimized tree (same rays, ours)", "",
          "Frame = primary + shadow traversal time of one frame (from the median Mrays/s); "
          "improvement = time(sweep) / time(optimized) - 1; job tree = the one the ray sample "
          "prices lower, at width 8.", "",
          "| scene | width | threads | SAH cost sweep | SAH cost optimized | optimize s | "
          "frame ms sweep | frame ms optimized | improvement % | job tree |",
          "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in results:
        jt, jtree, jw = job_tree(r)
        for w in r["node_widths"]:
            for th in threads_of(r):
                a, b = frame_ms(r, ours("sweep", w), th), frame_ms(r, ours("optimized", w), th)
                imp = 100.0 * (a / b - 1.0)
                L.append(f"| {r['scene']} | {w} | {th} | {r['sah_sweep']:.2f} | "
                         f"{r['sah_optimized']:.2f} | {r['optimize_seconds']:.1f} | {a:.1f} | "
                         f"{b:.1f} | {imp:+.1f} | {jtree if w == jw else ''} |")

    # Node widths
    if w2 or len(widths) > 1:
        allw = ([2] if w2 else []) + widths
        L += ["", "## Node width (ours, sweep tree)", "",
              "The same tree flattened to " + ", ".join(f"{w}-wide" for w in allw) +
              " nodes." + (" The binary numbers come from a separate process run right "
                           "after the main one (not interleaved with it)." if w2 else ""), "",
              "| scene | threads | " + " | ".join(f"w{w} primary" for w in allw) + " | " +
              " | ".join(f"w{w} shadow" for w in allw) + " | node visits / primary ray " +
              ", ".join(f"w{w}" for w in allw) + " |",
              "|---|---:|" + "---:|" * (2 * len(allw)) + "---|"]
        for r in results:
            def val(w, th, kind):
                if w == 2:
                    v = r.get("width2_sweep")
                    return v[str(th)][kind] if v else None
                return mr(r, ours("sweep", w), th, kind)

            def visits(w):
                t = r.get("width2_tree") if w == 2 else r["trees"].get(f"sweep_w{w}")
                return f"{t['primary_node_visits']:.1f}" if t else "-"
            for th in threads_of(r):
                L.append(f"| {r['scene']} | {th} | " +
                         " | ".join(fmt(val(w, th, k)) for k in KINDS for w in allw) +
                         " | " + ", ".join(visits(w) for w in allw) + " |")

    # Embree's packets
    L += ["", "## Embree: packets against single rays", "",
          f"rtcIntersect8/rtcOccluded8 with the {ctx} context over rtcIntersect1/"
          "rtcOccluded1, same build" + (", for both groupings of the 8 rays (8x1: one "
                                        "row of a tile; 4x2: a 4 by 2 block)" if both_groups
                                        else "") + "; Embree's build time (rtcCommitScene, "
          "on its own threads).", ""]
    cols = []
    group = results[0]["embree"]["packet_group"] if results else "8x1"
    for q in qs:
        cols.append((q, f"embree_{q}_8", "8x1" if both_groups else group))
        if both_groups:
            cols.append((q, f"embree_{q}_8_4x2", "4x2"))
    L += ["| scene | threads | rays | " +
          " | ".join(f"{q} {g} Mrays/s | {q} {g} / single" for q, _, g in cols) + " | " +
          " | ".join(f"build s {q}" for q in qs) + " |",
          "|---|---:|---|" + "---:|" * (2 * len(cols) + len(qs))]
    for r in results:
        for th in threads_of(r):
            for kind in KINDS:
                cells = []
                for q, m, _ in cols:
                    v = mr(r, m, th, kind)
                    cells += [fmt(v), ratio(v, mr(r, f"embree_{q}_1", th, kind))]
                L.append(f"| {r['scene']} | {th} | {kind} | " + " | ".join(cells) + " | " +
                         " | ".join(f"{r['embree']['build_seconds'][q]:.3f}" for q in qs) + " |")

    # Agreement
    emb_methods = [m for m in (results[0]["methods"] if results else []) if
                   m.startswith("embree_")]
    L += ["", "## Agreement", "",
          "Against our sweep tree at the first width on the same rays: rays where hit/miss "
          "differs, where both hit but different triangles (ties on shared edges, Embree's "
          "non-watertight test), where the same triangle is hit at a t more than 1e-4 "
          "relative apart, and shadow rays whose occlusion differs. Our trees and widths "
          "must agree bit for bit (t, barycentrics, triangle).", "",
          "| scene | primary hits / rays | shadow rays | ours: records differing from the "
          "reference | " + " | ".join(f"{m}: hit / triangle / t / occluded"
                                      for m in emb_methods) + " |",
          "|---|---|---:|---:|" + "---|" * len(emb_methods)]
    for r in results:
        a = r["agreement"]
        ours_diff = sum(v["bitwise_diffs"] + v["occluded_mismatch"] for k, v in a.items()
                        if k.startswith("ours_"))
        q = (lambda e: f"{e['hit_mismatch']} / {e['prim_mismatch']} / {e['t_mismatch']} / "
                       f"{e['occluded_mismatch']}" if e else "-")
        L.append(f"| {r['scene']} | {r['primary_hits']} / {r['primary_rays']} | "
                 f"{r['shadow_rays']} | {ours_diff} | " +
                 " | ".join(q(a.get(m)) for m in emb_methods) + " |")
    L.append("")
    with open(os.path.join(out_dir, "raycaster.md"), "w") as f:
        f.write("\n".join(L))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--optimize-seconds", type=float, default=60.0)
    ap.add_argument("--widths", default="4,8",
                    help="our node widths, comma-separated (default 4,8; a width "
                    "ray_bvh_create rejects is skipped)")
    ap.add_argument("--threads", default="1,2", help="thread counts (default 1,2)")
    ap.add_argument("--embree-quality", choices=["both", "medium", "high"], default="both")
    ap.add_argument("--embree-group", choices=["both", "8x1", "4x2"], default="both",
                    help="which 8 rays make a packet: a row of a tile, a 4x2 block, or "
                    "both (default)")
    ap.add_argument("--only", default="",
                    help="comma-separated scene names, or all (every scene of ../shared)")
    ap.add_argument("--no-extra", action="store_true",
                    help="skip the width-2 and median-start processes")
    ap.add_argument("--build", default="",
                    help="build folder (default build/release, or $BVHOPT_BUILD)")
    ap.add_argument("--no-build", action="store_true",
                    help="use the build folder's raycast_bench as it is (no cmake)")
    ap.add_argument("--out", default=RESULTS, help="folder for raycaster.md/.json "
                    "(default bench/results)")
    ap.add_argument("--from-json", default="",
                    help="rewrite raycaster.md from a raycaster.json of this version of the "
                    "script, running nothing")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    if args.from_json:
        with open(args.from_json) as f:
            saved = json.load(f)
        if any("node_widths" not in r for r in saved):
            sys.exit(f"bench/raycaster.py: {args.from_json} is from an older raycaster.py "
                     "(no node_widths); run the benchmark again")
        write_md(saved, args, [], args.out)
        return 0
    shared = shared_dir()
    if not shared:
        print("bench/raycaster.py: ../shared/scenes not found (set BVHOPT_SHARED); skipped")
        return 0
    exe, build = build_bench(args.build, args.no_build)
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
        names += [n for n in args.only.split(",") if n and n not in SCENES]
    t_start = time.monotonic()
    results, skipped = [], []
    main_args = ["--widths", args.widths, "--embree-quality", args.embree_quality,
                 "--embree-group", args.embree_group, "--embree-context", "coherent"]
    for name in names:
        path = os.path.join(shared, "scenes", name + ".obj.gz")
        if not os.path.isfile(path):
            print(f"bench/raycaster.py: {path} not found; skipped")
            skipped.append(name)
            continue
        load0 = os.getloadavg()[0]
        r = run_scene(exe, path, args, main_args)
        r["scene"] = name
        # Other work on the machine shows up here; the methods alternate within each
        # run, so the ratios suffer less than the absolute numbers.
        r["loadavg_1min"] = [load0, os.getloadavg()[0]]
        first_w = str(r["node_widths"][0])
        if not args.no_extra:
            # The binary layout on the sweep tree, ours only, for the width comparison.
            w2 = run_scene(exe, path, args, ["--widths", "2", "--no-embree"], 0)
            r["width2_sweep"] = w2["mrays"]["ours_sweep_w2"]
            r["width2_tree"] = w2["trees"]["sweep_w2"]
            # The spatial-median start too, ours only: the render-time improvement of the
            # tree optimized from it over the median tree itself (optimizer.md's median
            # rows), at the first width.
            med = run_scene(exe, path, args, ["--start", "median", "--no-embree",
                                              "--widths", first_w])
            r["median_start"] = {
                "mrays": {"ours_sweep": med["mrays"]["ours_sweep_w" + first_w],
                          "ours_optimized": med["mrays"]["ours_optimized_w" + first_w]},
                "sah_start": med["sah_sweep"], "sah_optimized": med["sah_optimized"],
                "optimize_seconds": med["optimize_seconds"]}
        add_aliases(r)
        jt, jtree, jw = job_tree(r)
        r["job_tree"] = {"method": jt, "tree": jtree, "width": jw}
        results.append(r)
    with open(os.path.join(args.out, "raycaster.json"), "w") as f:
        json.dump(results, f, indent=1)
    rel = os.path.relpath(build, ROOT) if build.startswith(ROOT + os.sep) else build
    write_md(results, args, skipped, args.out, rel)
    print(f"bench/raycaster.py: wrote {os.path.join(args.out, 'raycaster.md')} "
          f"({time.monotonic() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
