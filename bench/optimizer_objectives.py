"""bench/optimizer.py --objectives: the optimizer's objectives (sah, rays, sah-ep; see
bench/raycast/bench_judge.h) judged by the bench's own rays. For every scene of
../shared/scenes, both starts (median, sweep) and every objective, runs

    raycast_bench SCENE --no-embree --widths 8 --threads 2 --runs 5
                  --optimize-seconds S --start B --objective O

and writes bench/results/objectives.md and objectives.json: per row SAH (collapsed) and
sampled ray cost before and after, the measured frame time (primary + shadow rays, 2
threads, medians) before and after, the render-time improvement of the optimized tree
and of the tree the sample would use ("never slower"), and whether the sample ranks the
two trees as the clock does; per objective the mean improvement, the agreement count
and the correlation of the sampled cost ratio with the measured time ratio. Plots per
scene (sweep start): SAH and sampled ray cost over batches and over seconds."""
import json
import math
import os
import shutil
import subprocess
import sys

from common import RESULTS, ROOT, machine, scene_name, scenes, shared_dir

STARTS = ["median", "sweep"]
OBJECTIVES = ["sah", "rays", "sah-ep"]
WIDTH = 8
THREADS = 2
RUNS = 5
C_T, C_I = 3.0, 2.0  # bvh_cost_params_defaults, as the sample prices


def parse_caps(text):
    """"lego_bulldozer=20,conference=8" -> {name: seconds}."""
    caps = {}
    for item in filter(None, text.split(",")):
        name, _, sec = item.partition("=")
        caps[name] = float(sec)
    return caps


def run_bench(exe, path, start, objective, seconds):
    argv = [exe, path, "--no-embree", "--widths", str(WIDTH), "--threads", str(THREADS),
            "--runs", str(RUNS), "--optimize-seconds", f"{seconds:g}", "--start", start,
            "--objective", objective]
    p = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"bench/optimizer.py: {' '.join(argv)} failed ({p.returncode}):\n{p.stderr}")
    return json.loads(p.stdout)


def frame_ms(r, tree):
    m = r["mrays"][f"ours_{tree}_w{WIDTH}"][str(THREADS)]
    return 1e3 * (r["primary_rays"] / (m["primary"] * 1e6) + r["shadow_rays"] / (m["shadow"] * 1e6))


def paired_ratio(r):
    """The median over runs of frame(optimized) / frame(start) within the same run (the
    two trees are traced back to back in each run, so a busy machine's slow spells hit
    both): less noisy than the ratio of the medians."""
    rs = r["run_seconds"]
    a, b = rs[f"ours_sweep_w{WIDTH}"][str(THREADS)], rs[f"ours_optimized_w{WIDTH}"][str(THREADS)]
    v = sorted((b["primary"][k] + b["shadow"][k]) / (a["primary"][k] + a["shadow"][k])
               for k in range(len(a["primary"])))
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def counted_work(r, tree):
    """C_T * node visits + C_I * triangle tests of the whole frame at the traced width
    (the bench's ray_counters): the clock's work without its noise."""
    t = r["trees"][f"{tree}_w{WIDTH}"]
    return (r["primary_rays"] * (C_T * t["primary_node_visits"] + C_I * t["primary_tri_tests"])
            + r["shadow_rays"] * (C_T * t["shadow_node_visits"] + C_I * t["shadow_tri_tests"]))


def rank(before, after):
    """-1: the optimized tree is cheaper, 1: the start tree is, 0: equal."""
    return (after > before) - (after < before)


def make_row(name, start, objective, seconds, r):
    s0, s1 = r["start_tree"]["ray_cost"]["total"], r["optimized_tree"]["ray_cost"]["total"]
    f0, f1 = frame_ms(r, "sweep"), frame_ms(r, "optimized")
    w0, w1 = counted_work(r, "sweep"), counted_work(r, "optimized")
    impr = 100.0 * (f0 / f1 - 1.0)
    used = r["tree_used"]
    same = r.get("kept_checkpoint") == 0 or (
        r["trees"][f"sweep_w{WIDTH}"] == r["trees"][f"optimized_w{WIDTH}"] and s0 == s1)
    # The sample's call, as tree_used makes it (ties: optimized), against the clock's.
    pr = paired_ratio(r)
    agree = None if same else ((s1 <= s0) == (f1 < f0))
    agree_paired = None if same else ((s1 <= s0) == (pr < 1.0))
    agree_counted = None if same else ((s1 <= s0) == (w1 < w0))
    opt = r.get("optimizer") or {}
    return {
        "scene": name, "triangles": r["triangles"], "start": start, "objective": objective,
        "optimize_seconds_cap": seconds, "optimize_seconds": r["optimize_seconds"],
        "batches": opt.get("batches"), "stop": opt.get("stop_reason"),
        "sah_before": r["start_tree"]["sah"], "sah_after": r["optimized_tree"]["sah"],
        "sampled_before": r["start_tree"]["ray_cost"], "sampled_after": r["optimized_tree"]["ray_cost"],
        "frame_ms_before": f0, "frame_ms_after": f1,
        "improvement_pct": impr, "tree_used": used,
        "improvement_used_pct": impr if used == "optimized" else 0.0,
        "paired_improvement_pct": 100.0 * (1.0 / pr - 1.0),
        "kept_checkpoint": r.get("kept_checkpoint"), "same_tree": same, "agree": agree,
        "agree_paired": agree_paired, "agree_counted": agree_counted,
        "sampled_ratio": s1 / s0, "measured_ratio": f1 / f0, "paired_ratio": pr,
        "counted_ratio": w1 / w0,
        "sample": r["sample"], "sample_seconds": r["sample"]["seconds"],
        "checkpoint_seconds": r["checkpoint_seconds"], "checkpoints": r["checkpoints"],
        "trace": r["trace"],
    }


def pearson(x, y):
    n = len(x)
    if n < 3:
        return None
    mx, my = sum(x) / n, sum(y) / n
    sxy = sum((a - mx) * (b - my) for a, b in zip(x, y))
    sxx = sum((a - mx) ** 2 for a in x)
    syy = sum((b - my) ** 2 for b in y)
    return sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else None


def ranks(v):
    order = sorted(range(len(v)), key=lambda i: v[i])
    out = [0.0] * len(v)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and v[order[j + 1]] == v[order[i]]:
            j += 1
        for k in range(i, j + 1):
            out[order[k]] = 0.5 * (i + j) + 1.0  # ties share the mean rank
        i = j + 1
    return out


def spearman(x, y):
    return pearson(ranks(x), ranks(y)) if len(x) >= 3 else None


def summarize(rows):
    out = {}
    for obj in OBJECTIVES:
        rs = [r for r in rows if r["objective"] == obj]
        if not rs:
            continue
        judged = [r for r in rs if r["agree"] is not None]
        sx = [r["sampled_ratio"] for r in judged]
        my = [r["measured_ratio"] for r in judged]
        cw = [r["counted_ratio"] for r in judged]
        pw = [r["paired_ratio"] for r in judged]
        worst = min(rs, key=lambda r: r["improvement_used_pct"])
        worst_opt = min(rs, key=lambda r: r["improvement_pct"])
        out[obj] = {
            "rows": len(rs),
            "mean_improvement_pct": sum(r["improvement_pct"] for r in rs) / len(rs),
            "mean_improvement_used_pct": sum(r["improvement_used_pct"] for r in rs) / len(rs),
            "mean_paired_improvement_pct": sum(r["paired_improvement_pct"] for r in rs) / len(rs),
            "mean_paired_improvement_used_pct": sum(
                r["paired_improvement_pct"] for r in rs if r["tree_used"] == "optimized") / len(rs),
            "worst_optimized": [worst_opt["scene"], worst_opt["start"], worst_opt["improvement_pct"]],
            "worst_used": [worst["scene"], worst["start"], worst["improvement_used_pct"]],
            "same_tree_rows": len(rs) - len(judged),
            "agree": sum(1 for r in judged if r["agree"]), "judged": len(judged),
            "agree_paired": sum(1 for r in judged if r["agree_paired"]),
            "agree_counted": sum(1 for r in judged if r["agree_counted"]),
            "pearson": pearson(sx, my), "spearman": spearman(sx, my),
            "pearson_paired": pearson(sx, pw), "spearman_paired": spearman(sx, pw),
            "pearson_counted": pearson(sx, cw), "spearman_counted": spearman(sx, cw),
            "pearson_counted_paired": pearson(cw, pw),
            "sample_seconds": sum(r["sample_seconds"] for r in rs),
            "checkpoint_seconds": sum(r["checkpoint_seconds"] for r in rs),
        }
    return out


# -- plots -------------------------------------------------------------------------------

def series(row):
    """(sah points, ray points): [(batch, seconds, value)] of the run, SAH (collapsed)
    from the trace where it holds it and from every checkpoint, the sampled ray cost
    (total) from the checkpoints."""
    sah = {}
    for b, s, _cost, coll in row["trace"]:
        if coll is not None and row["objective"] != "sah-ep" or b == 0:
            sah[b] = (b, s, coll if coll is not None else row["sah_before"])
    for c in row["checkpoints"]:
        sah[c["batch"]] = (c["batch"], c["seconds"], c["sah_collapsed"])
    ray = [(c["batch"], c["seconds"], c["ray_cost_total"]) for c in row["checkpoints"]]
    return sorted(sah.values()), sorted(ray)


def plot_scene(name, rows, work, plots_dir):
    gp = shutil.which("gnuplot")
    if not gp:
        print("bench/optimizer.py: gnuplot not found; plots skipped")
        return []
    files, first = [], []
    for r in rows:
        sah, ray = series(r)
        base = os.path.join(work, f"{name}_{r['start']}_{r['objective']}")
        for kind, pts in (("sah", sah), ("ray", ray)):
            with open(f"{base}.{kind}.csv", "w") as f:
                for b, s, v in pts:
                    f.write(f"{b},{s:.9f},{v:.9g}\n")
        files.append((r["objective"], base))
        first += [s for b, s, _ in sah + ray if b >= 1]
    r0 = rows[0]
    out = []
    colors = {"sah": "#1f77b4", "rays": "#2ca02c", "sah-ep": "#d62728"}
    for xcol, xlabel, suffix in ((1, "batch", "batches"), (2, "seconds (checkpoints left out)",
                                                              "seconds")):
        png = os.path.join(plots_dir, f"{name}_objectives_{suffix}.png")
        # Log x from the first batch: batch 0 (t = 0) is the start tree, drawn as the two
        # dashed levels.
        x0 = 1 if xcol == 1 else (min(first) if first else 1e-4)
        cmds = [
            "set terminal pngcairo size 1000,600 noenhanced",
            f"set output '{png}'",
            f"set title '{name}, sweep start: SAH (solid, left), sampled ray cost (dashed, "
            "right)'",
            f"set xlabel '{xlabel}'", "set ylabel 'SAH cost (collapsed)'",
            "set y2label 'sampled ray cost (C_T*nodes + C_I*tris per pixel)'",
            "set ytics nomirror", "set y2tics", "set grid", "set logscale x",
            f"set xrange [{x0:.9g}:*]", "set datafile separator ','", "set key outside right",
        ]
        plots = [f"{r0['sah_before']:.9g} axes x1y1 with lines dt 3 lw 2 lc 'dark-gray' "
                 "title 'start SAH'",
                 f"{r0['sampled_before']['total']:.9g} axes x1y2 with lines dt 2 lc 'black' "
                 "title 'start ray cost'"]
        for obj, base in files:
            c = colors.get(obj, "black")
            plots.append(f"'{base}.sah.csv' using {xcol}:3 axes x1y1 with lines lw 2 "
                         f"lc '{c}' title '{obj}: SAH'")
            plots.append(f"'{base}.ray.csv' using {xcol}:3 axes x1y2 with linespoints dt 2 "
                         f"pt 7 ps 0.6 lw 2 lc '{c}' title '{obj}: ray cost'")
        cmds.append("plot " + ", ".join(plots))
        subprocess.run([gp], input="\n".join(cmds) + "\n", text=True, check=True)
        out.append(os.path.relpath(png, RESULTS))
    return out


# -- the run -----------------------------------------------------------------------------

def command_line(args):
    parts = ["python3", "bench/optimizer.py", "--objectives", args.objectives,
             "--optimize-seconds", f"{args.optimize_seconds:g}"]
    if args.cap:
        parts += ["--cap", args.cap]
    if args.only:
        parts += ["--only", args.only]
    if args.build:
        parts += ["--build", args.build]
    return " ".join(parts)


def run(args):
    if args.from_json:
        return rewrite(args)
    import raycaster  # bench/raycaster.py: builds raycast_bench
    shared = shared_dir()
    if not shared:
        print("bench/optimizer.py: ../shared not found (set BVHOPT_SHARED); nothing measured")
        return 0
    objectives = [o for o in args.objectives.split(",") if o]
    for o in objectives:
        if o not in OBJECTIVES:
            sys.exit(f"bench/optimizer.py: unknown objective {o} (sah, rays, sah-ep)")
    exe, build = raycaster.build_bench(args.build)
    if not exe:
        sys.exit("bench/optimizer.py: raycast_bench is not built (Embree 3 missing)")
    caps = parse_caps(args.cap)
    only = set(filter(None, args.only.split(",")))
    work = os.path.join(ROOT, "bench", "work")
    plots_dir = os.path.join(RESULTS, "plots")
    os.makedirs(work, exist_ok=True)
    os.makedirs(plots_dir, exist_ok=True)
    rows, plots = [], {}
    for path in scenes(shared):
        name = scene_name(path)
        if only and name not in only:
            continue
        seconds = caps.get(name, args.optimize_seconds)
        for start in STARTS:
            for obj in objectives:
                r = run_bench(exe, path, start, obj, seconds)
                row = make_row(name, start, obj, seconds, r)
                rows.append(row)
                with open(os.path.join(work, "objectives_partial.json"), "w") as f:
                    json.dump(rows, f)  # what a run cut short leaves
                print(f"{name:15s} {start:6s} {obj:6s} SAH {row['sah_before']:7.2f} -> "
                      f"{row['sah_after']:7.2f}  sampled {row['sampled_before']['total']:8.2f} -> "
                      f"{row['sampled_after']['total']:8.2f}  frame {row['frame_ms_before']:7.1f} -> "
                      f"{row['frame_ms_after']:7.1f} ms ({row['improvement_pct']:+.1f}%), "
                      f"used {row['tree_used']}, agree {row['agree']}", flush=True)
        sweep_rows = [r for r in rows if r["scene"] == name and r["start"] == "sweep"]
        if sweep_rows:
            plots[name] = plot_scene(name, sweep_rows, work, plots_dir)
    summary = summarize(rows)
    meta = {"machine": machine(), "command": command_line(args), "build": build,
            "optimize_seconds": args.optimize_seconds, "caps": caps, "width": WIDTH,
            "threads": THREADS, "runs": RUNS, "load_average_end": os.getloadavg()}
    with open(os.path.join(RESULTS, "objectives.json"), "w") as f:
        json.dump({"meta": meta, "summary": summary, "rows": rows}, f, indent=1)
        f.write("\n")
    write_md(rows, summary, meta, plots)
    return 0


def pct(x):
    return f"{x:+.1f}"


def fmt(x, d=2):
    return "-" if x is None else f"{x:.{d}f}"


def yes_no(v):
    return "=" if v is None else ("yes" if v else "no")


def noise_text(rows):
    same = [r for r in rows if r["same_tree"]]
    out = []
    if same:
        a = sorted(abs(r["improvement_pct"]) for r in same)
        b = sorted(abs(r["paired_improvement_pct"]) for r in same)
        out.append(f"{len(same)} row{'s' if len(same) != 1 else ''}, |improvement| median "
                   f"{a[len(a) // 2]:.1f}% and max {a[-1]:.1f}% from the medians, median "
                   f"{b[len(b) // 2]:.1f}% and max {b[-1]:.1f}% paired")
    # Rays rows that kept the last checkpoint trace the sah row's tree (the same SAH moves,
    # deterministic): the same pair of trees measured in two processes.
    sah = {(r["scene"], r["start"]): r for r in rows if r["objective"] == "sah"}
    pairs = []
    for r in rows:
        o = sah.get((r["scene"], r["start"]))
        if (r["objective"] == "rays" and o and r["kept_checkpoint"] == r["batches"]
                and r["sampled_after"] == o["sampled_after"]):
            pairs.append((r["scene"], r["start"], o["improvement_pct"], r["improvement_pct"],
                          o["paired_improvement_pct"], r["paired_improvement_pct"]))
    if pairs:
        out.append(("; " if out else "") + "the same two trees measured in two runs (sah, and rays keeping the last "
                   "checkpoint): " + ", ".join(f"{s} {b} {x:+.1f}% vs {y:+.1f}% (paired "
                                               f"{p:+.1f}% vs {q:+.1f}%)"
                                               for s, b, x, y, p, q in pairs))
    return "".join(out) if out else "none in this run"


def rewrite(args):
    """--from-json: objectives.md and the plots again from objectives.json, nothing run."""
    with open(os.path.join(RESULTS, "objectives.json")) as f:
        d = json.load(f)
    rows, meta = d["rows"], d["meta"]
    work = os.path.join(ROOT, "bench", "work")
    plots_dir = os.path.join(RESULTS, "plots")
    os.makedirs(work, exist_ok=True)
    plots = {}
    for name in sorted({r["scene"] for r in rows}):
        sweep_rows = [r for r in rows if r["scene"] == name and r["start"] == "sweep"]
        if sweep_rows:
            plots[name] = plot_scene(name, sweep_rows, work, plots_dir)
    summary = summarize(rows)
    with open(os.path.join(RESULTS, "objectives.json"), "w") as f:
        json.dump({"meta": meta, "summary": summary, "rows": rows}, f, indent=1)
        f.write("\n")
    write_md(rows, summary, meta, plots)
    return 0


def write_md(rows, summary, meta, plots):
    L = ["# Optimizer objectives judged by the bench's rays", "",
         f"Machine: {meta['machine']}.", "",
         f"Command: `{meta['command']}` (Release build, `{os.path.relpath(meta['build'], ROOT)}"
         f"/bench/raycast_bench`). Each row is one run of `raycast_bench SCENE --no-embree "
         f"--widths {WIDTH} --threads {THREADS} --runs {RUNS} --optimize-seconds S --start B "
         "--objective O`; S = "
         f"{meta['optimize_seconds']:g} s"
         + (", capped per scene: " + ", ".join(f"{k} {v:g} s" for k, v in meta["caps"].items())
            if meta["caps"] else "")
         + " (the optimizer's time limit, checkpoints included; most scenes converge first).",
         "",
         "Objectives (bench/raycast/bench_judge.h): **sah** the optimizer as it is (moves "
         "judged by the collapsed SAH); **sah-ep** `BVH_OBJECTIVE_SAH_EP` with the sample's "
         "ray end points (end_point_share 0.1, the default); **rays** SAH moves, the tree kept "
         "is the checkpoint (batches 0-4, 6, 8, 16, 32, ... and the last; batch 0 is the start "
         "tree) whose sampled ray cost is lowest. The **sample** is every 8th pixel in x and y "
         "(12288 of the 1024x768 camera rays the bench traces) and shadow rays from their "
         "hits to the bench's light; it prices a tree (collapsed, max 8 per leaf) on the "
         "renderer's own 8-wide flattened layout as C_T = 3 per node visited + C_I = 2 per "
         "triangle tested, per sampled pixel. **Tree used**: whichever of the start and the optimized tree the sample "
         "prices lower (ties: optimized), what a job's \"never slower\" rule would trace.",
         "",
         f"Frame: the measured time of the 1024x768 primary rays plus one shadow ray per hit "
         f"through the {WIDTH}-wide layout, single-ray kernels, {THREADS} threads, medians of "
         f"{RUNS} runs (the two trees alternate within each run). Improvement % = frame "
         "before / frame after - 1 (positive: faster). Agree: the sample's choice "
         "(optimized when its cost is not higher) is the faster tree by the clock; \"=\" when "
         "the optimized tree is the start tree (rays keeping batch 0), where the measured "
         "difference is pure timing noise; such rows are left out of the agreement count "
         "and the correlations. Counted: the same frame's C_T x node visits + C_I x triangle "
         f"tests as the bench counts them on the {WIDTH}-wide layout (deterministic).", "",
         "Because the machine is shared (2 cores, other builds and tests running), the "
         "clock is noisy: **paired** is the median over the runs of the two trees' frame "
         "ratio within one run (less drift), and **counted** the deterministic work. The "
         "rows where both trees are the same tree (\"=\") show the noise directly: "
         + noise_text(rows) + ".", "",
         "## Summary per objective", "",
         "| objective | rows | mean improvement % (optimized) | mean improvement % (tree used) "
         "| mean paired improvement % (optimized / tree used) | worst row (tree used) | "
         "worst row (optimized) | agrees: clock medians | agrees: paired | agrees: counted "
         "| Pearson / Spearman (sampled, time) | Pearson / Spearman (sampled, paired) | "
         "Pearson / Spearman (sampled, counted) | Pearson (counted, paired) | sample s | "
         "checkpoint s |",
         "|---|---:|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for obj, s in summary.items():
        wu, wo = s["worst_used"], s["worst_optimized"]
        of = f" of {s['judged']}" + (f" ({s['same_tree_rows']} =)" if s["same_tree_rows"] else "")
        L.append(f"| {obj} | {s['rows']} | {pct(s['mean_improvement_pct'])} | "
                 f"{pct(s['mean_improvement_used_pct'])} | "
                 f"{pct(s['mean_paired_improvement_pct'])} / "
                 f"{pct(s['mean_paired_improvement_used_pct'])} | {wu[0]} {wu[1]} {pct(wu[2])} | "
                 f"{wo[0]} {wo[1]} {pct(wo[2])} | {s['agree']}{of} | {s['agree_paired']}{of} | "
                 f"{s['agree_counted']}{of} | {fmt(s['pearson'])} / {fmt(s['spearman'])} | "
                 f"{fmt(s['pearson_paired'])} / {fmt(s['spearman_paired'])} | "
                 f"{fmt(s['pearson_counted'])} / {fmt(s['spearman_counted'])} | "
                 f"{fmt(s['pearson_counted_paired'])} | "
                 f"{s['sample_seconds']:.2f} | {s['checkpoint_seconds']:.2f} |")
    L += ["", "## Rows", "",
          "| scene | start | objective | SAH before | SAH after | sampled before | sampled after "
          "| frame ms before | frame ms after | improvement % (optimized) | tree used | "
          "improvement % (tree used) | agree | paired improvement % | agree (paired) | "
          "counted ratio | agree (counted) | batches | stop | kept |",
          "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---|---:|---|---:|---|---:|---|---:|"]
    for r in rows:
        agree, agree_p, agree_c = (yes_no(r[k]) for k in ("agree", "agree_paired", "agree_counted"))
        kept = "" if r["kept_checkpoint"] is None else str(r["kept_checkpoint"])
        L.append(f"| {r['scene']} | {r['start']} | {r['objective']} | {r['sah_before']:.2f} | "
                 f"{r['sah_after']:.2f} | {r['sampled_before']['total']:.1f} | "
                 f"{r['sampled_after']['total']:.1f} | {r['frame_ms_before']:.1f} | "
                 f"{r['frame_ms_after']:.1f} | {pct(r['improvement_pct'])} | {r['tree_used']} | "
                 f"{pct(r['improvement_used_pct'])} | {agree} | {pct(r['paired_improvement_pct'])} | "
                 f"{agree_p} | {r['counted_ratio']:.3f} | {agree_c} | "
                 f"{r['batches']} | {r['stop']} | {kept} |")
    hits = [(r["sample"]["hits"], r["sample"]["bench_hits"], r["sample"]["shadow_rays"],
             r["sample"]["bench_shadow_rays"]) for r in rows if r["objective"] == rows[0]["objective"]]
    if hits:
        dh = max(abs(a - b) for a, b, _, _ in hits)
        ds = [(c, d) for _, _, c, d in hits]
        L += ["", f"Sample against the bench's own rays at the sampled pixels: camera-ray hits "
              f"differ by at most {dh} per scene and start; shadow rays "
              + ", ".join(f"{c}/{d}" for c, d in ds[::2])
              + " (sample/bench, per scene; the sample sends a shadow ray only to a light on "
              "the hit triangle's lit side, the bench from every hit)."]
    if plots:
        L += ["", "Plots (sweep start; SAH and sampled ray cost over batches and seconds, "
              "log x from the first batch, the start tree as dashed levels; sah and rays make the "
              "same moves, so their lines overlap until the time limit, and only the tree kept "
              "differs): "
              + ", ".join(f"[{n}]({p[0]}) / [s]({p[1]})" for n, p in sorted(plots.items())
                          if len(p) == 2)]
    with open(os.path.join(RESULTS, "objectives.md"), "w") as f:
        f.write("\n".join(L) + "\n")
    print(f"wrote {os.path.join(RESULTS, 'objectives.md')}")
