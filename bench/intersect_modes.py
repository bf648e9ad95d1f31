#!/usr/bin/env python3
"""The two triangle tests side by side (bvhopt render --intersect watertight|povray):
render time (the report's timings.render, median of --runs runs per mode, the modes
alternating so that both see the same machine state) and fidelity against one POV-Ray
reference per scene (raw failing and warning pixels of each mode, and the explaining
verdict of the watertight render: artefacts, ties, unexplained). Scenes: the bundled
test scenes, generated stiff scenes and, when ../shared is present, converted scanned
meshes. Writes Markdown to --out.

    python3 bench/intersect_modes.py --out bench/results/intersect_modes.md
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from common import ROOT, machine, release_binary, shared_dir

FILES = ["a_flat_mesh2_shadows", "b_smooth_triangles", "c_two_lights_transforms",
         "demo_spiral_stairs"]
GENERATED = [("far", 1, 64), ("far6", 1, 32), ("hairball", 1, 20000), ("room", 1, 48),
             ("sharedvert", 1, 48), ("coplanarcolor", 1, 60)]
CONVERTED = ["lucy_100k", "crytek_sponza"]


def render(bvhopt, scene, out, mode, threads, size, reference=None):
    report = out + ".json"
    args = [bvhopt, "render", scene, "-o", out, "--width", str(size[0]), "--height",
            str(size[1]), "--threads", str(threads), "--intersect", mode, "--report", report]
    if reference:
        args += ["--reference", reference]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode not in (0, 1) or not os.path.exists(report):
        sys.exit(f"bench: {' '.join(args)} failed ({p.returncode}): {p.stderr.strip()}")
    with open(report) as f:
        return json.load(f)


def scene_list(bvhopt, tmp):
    out = [(n, os.path.join(ROOT, "scenes", "files", n + ".pov")) for n in FILES]
    for kind, seed, size in GENERATED:
        path = os.path.join(tmp, f"{kind}_{seed}_{size}.pov")
        subprocess.run([bvhopt, "generate", kind, "--seed", str(seed), "--size", str(size),
                        "-o", path], check=True, stdout=subprocess.DEVNULL)
        out.append((f"generate {kind} --seed {seed} --size {size}", path))
    shared = shared_dir()
    if shared is None:
        print("bench: ../shared is absent: converted meshes skipped", file=sys.stderr)
        return out
    for name in CONVERTED:
        mesh = os.path.join(shared, "scenes", name + ".obj.gz")
        if os.path.exists(mesh):
            path = os.path.join(tmp, name + ".pov")
            subprocess.run([bvhopt, "convert", mesh, "-o", path], check=True,
                           stdout=subprocess.DEVNULL)
            out.append((name, path))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--out", default=os.path.join(ROOT, "bench", "results",
                                                  "intersect_modes.md"))
    a = ap.parse_args()
    bvhopt = release_binary()
    size = (a.width, a.height)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, scene in scene_list(bvhopt, tmp):
            out = os.path.join(tmp, "w.exr")
            first = render(bvhopt, scene, out, "watertight", a.threads, size, "povray")
            ref = os.path.join(tmp, "w_povray.exr")
            pov = render(bvhopt, scene, os.path.join(tmp, "p.exr"), "povray", a.threads,
                         size, ref)
            times = {"watertight": [], "povray": []}
            for _ in range(a.runs):
                for mode in ("watertight", "povray"):
                    r = render(bvhopt, scene, os.path.join(tmp, "t.exr"), mode, a.threads,
                               size)
                    times[mode].append(r["timings"]["render"])
            wt = statistics.median(times["watertight"])
            pv = statistics.median(times["povray"])
            c, e = first["comparison"], first["comparison"]["explained"]
            pc = pov["comparison"]
            rows.append((name, first["triangles"], wt, pv, pv / wt, c["nfail"], c["nwarn"],
                         e["artefacts"]["count"], e["ties"]["count"],
                         e["unexplained"]["count"], c["verdict"], pc["nfail"], pc["nwarn"],
                         pc["raw_verdict"]))
            print(f"{name}: watertight {wt:.4f} s, povray {pv:.4f} s", file=sys.stderr)
    with open(a.out, "w") as f:
        f.write("# Triangle tests: watertight against POV-Ray's own\n\n")
        f.write(f"Machine: {machine()}.\n\n")
        f.write(f"Command: `python3 bench/intersect_modes.py --runs {a.runs} --threads "
                f"{a.threads} --width {a.width} --height {a.height}` (Release build). Render "
                f"time is the report's `timings.render` (tracing and shading only), median of "
                f"{a.runs} runs per mode, the modes alternating. Fidelity: both modes against "
                f"the same POV-Ray 3.7 reference at {a.width}x{a.height}; nfail / nwarn are "
                "the raw counts (error > 0.004 / > 0.001); the watertight render's differing "
                "pixels are explained by re-tracing them with POV-Ray's test (artefacts), "
                "ties at equal depth, and the rest (unexplained).\n\n")
        f.write("| scene | triangles | watertight s | povray s | povray / watertight | "
                "watertight nfail / nwarn | artefacts | ties | unexplained | verdict | "
                "povray nfail / nwarn | povray raw verdict |\n")
        f.write("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---|\n")
        for r in rows:
            f.write(f"| {r[0]} | {r[1]} | {r[2]:.4f} | {r[3]:.4f} | {r[4]:.2f} | "
                    f"{r[5]} / {r[6]} | {r[7]} | {r[8]} | {r[9]} | {r[10]} | {r[11]} / {r[12]} "
                    f"| {r[13]} |\n")
        ratios = [r[4] for r in rows]
        f.write(f"\nMedian povray / watertight render time over these scenes: "
                f"{statistics.median(ratios):.2f}.\n")


if __name__ == "__main__":
    main()
