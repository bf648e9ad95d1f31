#!/usr/bin/env python3
"""The many-seed fidelity run: `bvhopt generate random` with seeds FIRST..LAST, each
rendered at 160x120 against POV-Ray twice, in watertight mode (--reference povray) and
in POV-Ray mode (--intersect povray against the same POV-Ray image), and a Markdown
summary: PASS rate per mode on the raw metric (raw_verdict when the report has it, else
verdict), the explaining verdict when the report has comparison.explained, and one line
per FAIL with its numbers. Standard library only; registered in CTest with label slow.

    python3 bench/fidelity_random.py --build build/release --seeds 1-200 \
        --out bench/results/fidelity.md
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timezone

from common import machine

MODES = ("watertight", "povray")


def render(bvhopt, scene, out, report, mode, reference, threads):
    args = [bvhopt, "render", scene, "-o", out, "--width", "160", "--height", "120",
            "--threads", str(threads), "--reference", reference, "--report", report]
    if mode == "povray":
        args += ["--intersect", "povray"]
    p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with open(report) as f:
            cmp = json.load(f).get("comparison")
    except (OSError, ValueError):
        cmp = None
    if not isinstance(cmp, dict):
        return {"error": (p.stderr.strip() or "no comparison in the report")[:300]}
    return cmp


def run_seed(bvhopt, seed, size, threads, work):
    scene = os.path.join(work, "s%d.pov" % seed)
    g = subprocess.run([bvhopt, "generate", "random", "-o", scene, "--seed", str(seed),
                        "--size", str(size)], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    if g.returncode != 0:
        return {m: {"error": g.stderr.strip()} for m in MODES}, 0
    triangles = int(g.stdout.split(",")[-1].split()[0])
    out = os.path.join(work, "w%d.exr" % seed)
    res = {"watertight": render(bvhopt, scene, out, os.path.join(work, "w.json"),
                                "watertight", "povray", threads)}
    ref = out[:-4] + "_povray.exr"
    res["povray"] = render(bvhopt, scene, os.path.join(work, "p%d.exr" % seed),
                           os.path.join(work, "p.json"), "povray", ref, threads)
    for name in os.listdir(work):
        os.remove(os.path.join(work, name))
    return res, triangles


def raw_verdict(cmp):
    return cmp.get("raw_verdict", cmp.get("verdict", "ERROR"))


def numbers(cmp):
    if "error" in cmp:
        return "error: " + cmp["error"]
    # The mean error's bound is fixed (1e-4, README "render"); the report has no field.
    text = "nfail %s (allowed %s), nwarn %s (allowed %s), mean %.3g (allowed 1e-4)" % (
        cmp.get("nfail"), cmp.get("allowed_fail"), cmp.get("nwarn"), cmp.get("allowed_warn"),
        cmp.get("mean_error", float("nan")))
    ex = cmp.get("explained")
    if isinstance(ex, dict):
        text += "; explained: %d artefacts, %d ties, %d unexplained (%d > 0.004), verdict %s" % (
            ex["artefacts"]["count"], ex["ties"]["count"], ex["unexplained"]["count"],
            ex["nfail"], cmp.get("verdict"))
    return text


def summary(results, args, seconds):
    n = len(results)
    lines = ["# Fidelity: `bvhopt generate random` against POV-Ray", "",
             "- date: %s" % datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
             "- machine: %s" % machine(),
             "- command: `%s`" % " ".join([os.path.basename(sys.argv[0])] + sys.argv[1:]),
             "- scenes: %d (seeds %s, size %d), 160x120, %d render threads" % (
                 n, args.seeds, args.size, args.threads),
             "- wall time: %.0f s (%.1f s per scene, both modes and the POV-Ray render)" % (
                 seconds, seconds / max(n, 1)), ""]
    lines += ["| mode | raw PASS | explained PASS |", "|---|---|---|"]
    for m in MODES:
        raw = sum(1 for r in results if raw_verdict(r[m]) == "PASS")
        has_expl = [r for r in results if isinstance(r[m].get("explained"), dict)]
        expl = sum(1 for r in has_expl if r[m].get("verdict") == "PASS")
        lines.append("| %s | %d/%d (%.1f%%) | %s |" % (
            m, raw, n, 100.0 * raw / max(n, 1),
            "%d/%d" % (expl, len(has_expl)) if has_expl else "no `explained` in the reports"))
    lines += ["", "## FAILs (raw metric)", ""]
    fails = 0
    for r in results:
        for m in MODES:
            if raw_verdict(r[m]) != "PASS":
                fails += 1
                lines.append("- seed %d (%d triangles), %s: %s" % (
                    r["seed"], r["triangles"], m, numbers(r[m])))
    if not fails:
        lines.append("none")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", required=True, help="build folder holding bvhopt")
    ap.add_argument("--seeds", default="1-200", help="FIRST-LAST (default 1-200)")
    ap.add_argument("--size", type=int, default=8, help="random's detail knob (default 8)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", help="the Markdown summary (default: stdout)")
    args = ap.parse_args()
    bvhopt = os.path.join(args.build, "bvhopt")
    first, _, last = args.seeds.partition("-")
    seeds = range(int(first), int(last or first) + 1)
    start = time.monotonic()
    results = []
    with tempfile.TemporaryDirectory(prefix="bvhopt-fidelity-") as work:
        for seed in seeds:
            res, triangles = run_seed(bvhopt, seed, args.size, args.threads, work)
            res.update(seed=seed, triangles=triangles)
            results.append(res)
            print("seed %d: %s" % (seed, ", ".join(
                "%s %s" % (m, raw_verdict(res[m])) for m in MODES)), flush=True)
    text = summary(results, args, time.monotonic() - start)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    # A FAIL is a finding for the summary, not a failure of the run; errors are.
    return 1 if any("error" in r[m] for r in results for m in MODES) else 0


if __name__ == "__main__":
    sys.exit(main())
