#!/usr/bin/env python3
"""The preparation against the render at 1024x768: for every shared scene (converted with
`bvhopt convert`, one mesh, one shadow-casting light) and for one scene of three smooth
meshes side by side (armadillo_86k, lucy_100k and nefertiti with vertex normals: three
objects, so the shadow cache has objects to choose from), `bvhopt render --threads 2`
--runs times; the report's prepare seconds (render_scene_create: the tree flattened for
the raycaster and the shadow-ray keys) and render seconds (tracing and shading), medians,
and their ratio. Target (issue 12): prepare at most 20% of render on every shared scene.

Usage: python3 bench/prepare_render.py [--runs N] [--only NAME[,NAME...]] [--build DIR]
                                       [--out FILE]"""
import argparse
import json
import os
import statistics
import subprocess
import sys

from common import RESULTS, ROOT, machine, release_build, shared_dir

SCENES = ["crytek_sponza", "conference", "sibenik", "armadillo_86k", "bunny_npm",
          "bunny_stanford", "horse", "lego_bulldozer", "lucy_100k", "nefertiti"]
TRIO = [("armadillo_86k", 1.0, "<0, 0, 0>"), ("lucy_100k", 0.0004, "<-1.3, 0, 0>"),
        ("nefertiti", 0.0016, "<1.3, 0, 0>")]
WORK = os.path.join(ROOT, "bench", "work", "prepare_render")


def convert(exe, shared, name, normals):
    out = os.path.join(WORK, name + (".smooth" if normals else "") + ".pov")
    if not os.path.exists(out):
        argv = [exe, "convert", os.path.join(shared, "scenes", name + ".obj.gz"), "-o", out,
                "--width", "1024", "--height", "768"] + (["--normals"] if normals else [])
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    return out


def trio_scene(exe, shared):
    """The three smooth meshes in one scene: the first file's camera moved back, the
    other two meshes scaled to its size and set beside it."""
    out = os.path.join(WORK, "trio_smooth.pov")
    if os.path.exists(out):
        return out
    parts = []
    for i, (name, scale, shift) in enumerate(TRIO):
        text = open(convert(exe, shared, name, True)).read()
        k = text.index("mesh2 {")
        if i == 0:
            head = text[:k]
            start = head.index("location <")
            end = head.index(">", start)
            head = head[:start] + "location <2.6, 2.5, -5.2" + head[end:]
            parts.append(head)
        body = text[k:].rstrip()
        parts.append(body[:-1] + f"  scale {scale} translate {shift}\n}}\n")
    with open(out, "w") as f:
        f.write("\n".join(parts))
    return out


def render_once(exe, pov):
    report = os.path.join(WORK, "report.json")
    subprocess.run([exe, "render", pov, "-o", os.path.join(WORK, "out.exr"), "--width", "1024",
                    "--height", "768", "--threads", "2", "--report", report], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(report) as f:
        r = json.load(f)
    return r["timings"]["prepare"], r["timings"]["render"], r["triangles"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", default="")
    ap.add_argument("--build", default=None)
    ap.add_argument("--out", default=os.path.join(RESULTS, "prepare_render.md"))
    a = ap.parse_args()
    shared = shared_dir()
    if shared is None:
        sys.exit("bench/prepare_render.py: ../shared/scenes is not here (set BVHOPT_SHARED)")
    exe = os.path.join(release_build(a.build, targets=("bvhopt",)), "bvhopt")
    os.makedirs(WORK, exist_ok=True)
    names = a.only.split(",") if a.only else SCENES + ["trio_smooth"]
    rows = []
    for name in names:
        pov = trio_scene(exe, shared) if name == "trio_smooth" else convert(exe, shared, name,
                                                                             False)
        prep, rend, tris = [], [], 0
        for _ in range(a.runs):
            p, r, tris = render_once(exe, pov)
            prep.append(p)
            rend.append(r)
        mp, mr = statistics.median(prep), statistics.median(rend)
        rows.append((name, tris, mp, mr))
        print(f"{name}: prepare {mp:.4f} s, render {mr:.4f} s ({100 * mp / mr:.0f}%)", flush=True)
    lines = ["# Preparation against render, 1024x768", "", f"Machine: {machine()}.", "",
             "Command: `python3 bench/prepare_render.py " + " ".join(sys.argv[1:]) + "` "
             "(Release build; `bvhopt render SCENE.pov --width 1024 --height 768 --threads 2 "
             f"--report R.json`, medians of {a.runs} runs of the report's timings). "
             "trio_smooth: armadillo_86k, lucy_100k and nefertiti converted with "
             "`--normals`, in one scene (three objects). Target: prepare <= 20% of render.",
             "", "| scene | triangles | prepare s | render s | prepare / render | target |",
             "|---|---:|---:|---:|---:|---|"]
    for name, tris, mp, mr in rows:
        ratio = mp / mr
        lines.append(f"| {name} | {tris} | {mp:.4f} | {mr:.4f} | {100 * ratio:.0f}% | "
                     f"{'met' if ratio <= 0.2 else 'missed'} |")
    with open(a.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", a.out)


if __name__ == "__main__":
    main()
