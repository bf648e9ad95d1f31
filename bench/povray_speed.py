#!/usr/bin/env python3
"""bvhopt render against POV-Ray 3.7 on the same image: for crytek_sponza, conference
and sibenik (../shared/scenes, converted with `bvhopt convert`, which frames the mesh
and adds one shadow-casting light), renders 1024x768 with both programs on all cores
and writes bench/results/povray_speed.md: wall time of the whole process (median of
--runs), and bvhopt's own phases from its report. Both images are compared with the
section 9 metric so that the speed is for the same picture.

Usage: python3 bench/povray_speed.py [--runs N] [--only NAME[,NAME...]]"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time

from common import RESULTS, ROOT, machine, release_binary, shared_dir

SCENES = ["crytek_sponza", "conference", "sibenik"]
W, H = 1024, 768


def povray_include_dir():
    d = "/usr/share/povray-3.7/include"
    return d if os.path.isdir(d) else None


def time_cmd(argv, cwd, env=None):
    t0 = time.monotonic()
    p = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    dt = time.monotonic() - t0
    if p.returncode != 0:
        sys.exit(f"bench: {' '.join(argv)} failed ({p.returncode}): {p.stderr.strip()[-500:]}")
    return dt


def image_module_load_seconds(exe, runs):
    """Seconds to load the image module (libbvhopt_imageio.so, OpenImageIO and what it
    links) in a fresh process, as `bvhopt render` does before writing its EXR; median of
    runs. None when the module is not beside the binary."""
    so = os.path.join(os.path.dirname(exe), "libbvhopt_imageio.so")
    if not os.path.exists(so):
        return None, 0
    code = ("import ctypes, os, sys, time; t = time.perf_counter(); "
            "ctypes.CDLL(sys.argv[1], mode=os.RTLD_NOW | os.RTLD_LOCAL); "
            "print(time.perf_counter() - t)")
    times = [float(subprocess.run([sys.executable, "-c", code, so], capture_output=True,
                                  text=True, check=True).stdout) for _ in range(runs)]
    libs = subprocess.run(["ldd", so], capture_output=True, text=True).stdout.count("=>")
    return statistics.median(times), libs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--only", default="")
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/povray_speed.py: ../shared not found; nothing measured")
        return 0
    if not shutil.which("povray"):
        print("bench/povray_speed.py: povray not installed; nothing measured")
        return 0
    exe = release_binary()
    work = os.path.join(ROOT, "bench", "work", "povray_speed")
    os.makedirs(work, exist_ok=True)
    ini = os.path.join(work, "empty.ini")
    open(ini, "w").close()
    threads = os.cpu_count() or 1
    only = set(filter(None, args.only.split(",")))
    rows = []
    load_start = os.getloadavg()
    for name in SCENES:
        if only and name not in only:
            continue
        pov = os.path.join(work, f"{name}.pov")
        subprocess.run([exe, "convert", os.path.join(shared, "scenes", f"{name}.obj.gz"),
                        "-o", pov, "--width", str(W), "--height", str(H)], check=True,
                       capture_output=True)
        ours_wall, pov_wall, reports = [], [], []
        for _ in range(args.runs):
            rep = os.path.join(work, f"{name}.json")
            ours_wall.append(time_cmd([exe, "render", pov, "-o", os.path.join(work, f"{name}.exr"),
                                       "--width", str(W), "--height", str(H), "--threads",
                                       str(threads), "--report", rep], work))
            with open(rep) as f:
                reports.append(json.load(f))
            argv = ["povray", f"+I{name}.pov", f"+O{name}_povray.exr", "+FE", f"+W{W}", f"+H{H}",
                    "-A", "+Q9", "-UA", "-D", f"+WT{threads}", "-GR", "-GS"]
            inc = povray_include_dir()
            if inc:
                argv.append(f"+L{inc}")
            pov_wall.append(time_cmd(argv, work, dict(os.environ, POVINI=ini)))
        # The same picture: compare our image with POV-Ray's (section 9 metric).
        cmp_rep = os.path.join(work, f"{name}_cmp.json")
        p = subprocess.run([exe, "render", pov, "-o", os.path.join(work, f"{name}.exr"),
                            "--width", str(W), "--height", str(H), "--reference",
                            os.path.join(work, f"{name}_povray.exr"), "--report", cmp_rep],
                           cwd=work, capture_output=True, text=True)
        with open(cmp_rep) as f:
            cmp = json.load(f).get("comparison", {})
        r = reports[-1]
        row = {
            "scene": name, "triangles": r["triangles"],
            "ours_s": statistics.median(ours_wall), "povray_s": statistics.median(pov_wall),
            "render_s": statistics.median(x["timings"]["render"] for x in reports),
            "parse_s": statistics.median(x["timings"]["parse"] for x in reports),
            "build_s": statistics.median(x["timings"]["build"] for x in reports),
            "prepare_s": statistics.median(x["timings"]["prepare"] for x in reports),
            "write_s": statistics.median(x["timings"]["write"] for x in reports),
            "builder": r["tree"]["builder"],
            "verdict": cmp.get("verdict", "?"), "nfail": cmp.get("nfail", "?"),
            "status": p.returncode,
        }
        row["speedup"] = row["povray_s"] / row["ours_s"]
        rows.append(row)
        print(f"{name:14s} ours {row['ours_s']:.2f} s (render {row['render_s']:.3f} s), "
              f"POV-Ray {row['povray_s']:.2f} s: {row['speedup']:.1f}x; "
              f"compare {row['verdict']} (nfail {row['nfail']})", flush=True)
    module_s, module_libs = image_module_load_seconds(exe, max(3, args.runs))
    load_end = os.getloadavg()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    builders = sorted({r["builder"] for r in rows}) or ["?"]
    with open(os.path.join(RESULTS, "povray_speed.md"), "w") as f:
        f.write("# bvhopt render against POV-Ray 3.7\n\n")
        f.write(f"Machine: {machine()}{' (with uncommitted changes)' if dirty else ''}; "
                f"load average (1 min) {load_start[0]:.1f} at the start, {load_end[0]:.1f} at "
                "the end (other jobs share the machine: the timings are only comparable "
                "within one run).\n\n")
        f.write(f"Command: `python3 bench/povray_speed.py --runs {args.runs}` (Release build). "
                f"Scenes from `bvhopt convert SCENE.obj.gz --width {W} --height {H}` (the mesh "
                "framed from outside, one shadow-casting light). Both programs render the "
                f"same {W}x{H} image on {threads} threads: `bvhopt render SCENE.pov -o OUT.exr "
                f"--threads {threads}` (its default tree without optimization: "
                f"{' and '.join(builders)} SAH) and `povray +FE -A +Q9 "
                f"-UA -D +WT{threads} -GR -GS` with an empty POVINI; wall time of the whole "
                "process (parse, build, render, EXR write), median of the runs. bvhopt's "
                "phases are from its report (medians): prepare is render_scene_create "
                "(flattening the tree for the raycaster), write the EXR and PNG writes, "
                "which include loading the image module when its background load has not "
                "finished. The images are compared with the section 9 metric (verdict "
                "below).\n\n")
        f.write("| scene | triangles | bvhopt s | of which parse / build / prepare / render / "
                "write s | POV-Ray s | POV-Ray / bvhopt | images |\n"
                "|---|---:|---:|---|---:|---:|---|\n")
        for r in rows:
            f.write(f"| {r['scene']} | {r['triangles']} | {r['ours_s']:.2f} | {r['parse_s']:.3f} / "
                    f"{r['build_s']:.3f} / {r['prepare_s']:.3f} / {r['render_s']:.3f} / "
                    f"{r['write_s']:.3f} | {r['povray_s']:.2f} | "
                    f"{r['speedup']:.1f}x | {r['verdict']} (nfail {r['nfail']}) |\n")
        if module_s is not None and rows:
            f.write(f"\nImage module: loading libbvhopt_imageio.so (OpenImageIO and the "
                    f"{module_libs} shared libraries it links) takes {module_s:.3f} s in a "
                    f"fresh process (median of {max(3, args.runs)}; `dlopen` with RTLD_NOW "
                    "from Python's ctypes, measured in this run). `bvhopt render` starts that "
                    "load on a second thread at start-up and waits for it before the EXR "
                    "write, so it overlaps parse, build and prepare but competes with them "
                    "and with the render for the two cores. For the 10x target: ")
            f.write("; ".join(f"{r['scene']} needs {r['povray_s'] / 10:.3f} s in all"
                              for r in rows))
            f.write(".\n")
    print(f"wrote {os.path.join(RESULTS, 'povray_speed.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
