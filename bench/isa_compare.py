#!/usr/bin/env python3
"""The 8-wide kernels' instruction sets against each other: for each scene, rounds of
`raycast_bench --widths 8 --isa ISA --runs 1 --no-embree` (sweep SAH tree, no optimizer),
the instruction sets alternating within each round so that whatever else runs on the
machine falls on all of them alike; the median Mrays/s of the rounds per set, and each
set's ratio to AVX2. Decides which set `RAY_ISA_AUTO` should pick (core/src/raycast.c,
ray__isa_best) and records it in bench/results/isa_compare.md.

Usage: python3 bench/isa_compare.py [--rounds N] [--only NAME[,NAME...]] [--threads T]
                                    [--build DIR] [--out FILE]"""
import argparse
import json
import os
import statistics
import subprocess
import sys

from common import RESULTS, machine, release_build, shared_dir

ISAS = ["avx512", "avx2", "sse2"]
SCENES = ["crytek_sponza", "conference", "sibenik", "armadillo_86k", "bunny_npm",
          "bunny_stanford", "horse", "lego_bulldozer", "lucy_100k", "nefertiti"]


def run_one(exe, scene_path, isa, threads):
    out = subprocess.run([exe, scene_path, "--widths", "8", "--isa", isa, "--runs", "1",
                          "--optimize-seconds", "0", "--no-embree", "--threads", str(threads)],
                         check=True, capture_output=True, text=True).stdout
    d = json.loads(out)
    if d["node_isas"] != [isa]:
        sys.exit(f"bench/isa_compare.py: asked for {isa}, the kernels ran {d['node_isas']} "
                 "(the CPU lacks it)")
    m = d["mrays"]["ours_sweep_w8"][str(threads)]
    return m["primary"], m["shadow"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--only", default="")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--build", default=None)
    ap.add_argument("--out", default=os.path.join(RESULTS, "isa_compare.md"))
    a = ap.parse_args()
    shared = shared_dir()
    if shared is None:
        sys.exit("bench/isa_compare.py: ../shared/scenes is not here (set BVHOPT_SHARED)")
    build = release_build(a.build, targets=("raycast_bench",))
    exe = os.path.join(build, "bench", "raycast_bench")
    scenes = a.only.split(",") if a.only else SCENES
    rows = []
    for name in scenes:
        path = os.path.join(shared, "scenes", name + ".obj.gz")
        if not os.path.exists(path):
            print(f"skip {name}: {path} not found", file=sys.stderr)
            continue
        got = {isa: ([], []) for isa in ISAS}
        for _ in range(a.rounds):
            for isa in ISAS:
                p, s = run_one(exe, path, isa, a.threads)
                got[isa][0].append(p)
                got[isa][1].append(s)
        med = {isa: (statistics.median(v[0]), statistics.median(v[1])) for isa, v in got.items()}
        rows.append((name, med))
        print(name, {k: (round(v[0], 2), round(v[1], 2)) for k, v in med.items()}, flush=True)
    lines = ["# 8-wide kernels: AVX-512 against AVX2 and SSE2", "",
             f"Machine: {machine()}.", "",
             "Command: `python3 bench/isa_compare.py " + " ".join(sys.argv[1:]) + "` "
             f"(Release build, {a.threads} threads, 1024x768 primary rays and their shadow "
             "rays as in bench/raycaster.py, sweep SAH tree with leaf collapse, median of "
             f"{a.rounds} rounds, the sets alternating within each round).", "",
             "| scene | rays | " + " | ".join(f"{i} Mrays/s" for i in ISAS) +
             " | avx512 / avx2 | sse2 / avx2 |", "|---|---|" + "---:|" * (len(ISAS) + 2)]
    ratios = []
    for name, med in rows:
        for k, kind in enumerate(["primary", "shadow"]):
            r512 = med["avx512"][k] / med["avx2"][k]
            rsse = med["sse2"][k] / med["avx2"][k]
            ratios.append(r512)
            lines.append(f"| {name} | {kind} | " +
                         " | ".join(f"{med[i][k]:.2f}" for i in ISAS) +
                         f" | {r512:.2f}x | {rsse:.2f}x |")
    if ratios:
        lines += ["", f"Median AVX-512 / AVX2 over all rows: {statistics.median(ratios):.3f}x."]
    with open(a.out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("wrote", a.out)


if __name__ == "__main__":
    main()
