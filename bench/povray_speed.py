#!/usr/bin/env python3
"""bvhopt render against POV-Ray 3.7 on the same image: for crytek_sponza, conference
and sibenik (../shared/scenes, converted with `bvhopt convert`, which frames the mesh
and adds one shadow-casting light), renders 1024x768 with both programs on all cores
and writes bench/results/povray_speed.md: wall time of the whole process (median of
--runs), and bvhopt's own phases from its report. Both images are compared with the
section 9 metric so that the speed is for the same picture.

Whole job in a warm daemon (skipped with --no-daemon): one bvhoptd (--workers 1, its
--scenes folder the converted .pov files) started before the first scene; per scene one
warm-up job, then --runs jobs (binned SAH as `bvhopt render` uses, no optimizer, no
reference render), interleaved with the CLI and POV-Ray runs; the job's total_seconds
from its report (median) against POV-Ray's process wall time for the same image.
Targets: `bvhopt render` >= 5x faster than POV-Ray, a warm daemon job >= 10x.

Usage: python3 bench/povray_speed.py [--runs N] [--only NAME[,NAME...]] [--no-daemon]
                                     [--build DIR] [--no-build] [--out FILE]"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time

from common import RESULTS, ROOT, build_dir, build_type, machine, release_build, shared_dir

sys.path.insert(0, os.path.join(ROOT, "tests", "service"))
import daemon  # noqa: E402  (the service tests' helper: start, stop, request)

SCENES = ["crytek_sponza", "conference", "sibenik"]
W, H = 1024, 768
CLI_TARGET, JOB_TARGET = 5.0, 10.0
# The job's phases shown in the table (the others are skipped for these jobs).
JOB_PHASES = ["parsing", "building", "collapsing", "rendering", "encoding", "reporting"]


def job_spec(name):
    """The job for the daemon comparison: the image of `bvhopt render` (binned SAH, no
    optimizer), nothing else; collapse stays the job default (on)."""
    return {"scene": name, "render": {"width": W, "height": H},
            "bvh": {"builder": "binned", "optimize": False}, "reference": "none"}


def run_job(d, spec):
    """Submits spec and long-polls until it ends; returns (seconds from the POST until
    the answer that says succeeded, the job's report)."""
    t0 = time.monotonic()
    r = d.request("POST", "/v1/jobs", body=spec)
    if r.status != 202:
        sys.exit(f"bench/povray_speed.py: POST /v1/jobs: {r!r}")
    jid = r.json()["id"]
    etag = r.header("etag")
    while True:
        r = d.get(f"/v1/jobs/{jid}?wait=30", headers={"If-None-Match": etag} if etag else {},
                  timeout=60)
        if r.status == 200:
            etag = r.header("etag")
            state = r.json()["state"]
            if state == "succeeded":
                e2e = time.monotonic() - t0
                break
            if state in ("failed", "canceled"):
                sys.exit(f"bench/povray_speed.py: job {jid} ended {state}: {r.json()}")
        elif r.status != 304:
            sys.exit(f"bench/povray_speed.py: GET /v1/jobs/{jid}: {r!r}")
    rep = d.get(f"/v1/jobs/{jid}/report")
    if rep.status != 200:
        sys.exit(f"bench/povray_speed.py: GET /v1/jobs/{jid}/report: {rep!r}")
    return e2e, rep.json()


def phase_seconds(report, name):
    for p in report.get("phases", []):
        if p.get("name") == name:
            return p.get("seconds", 0.0) if p.get("status") == "run" else 0.0
    return 0.0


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
    ap.add_argument("--no-daemon", action="store_true",
                    help="skip the warm-daemon job comparison")
    ap.add_argument("--build", default="",
                    help="build folder (default build/release, or $BVHOPT_BUILD)")
    ap.add_argument("--no-build", action="store_true",
                    help="use the build folder's binaries as they are (no cmake)")
    ap.add_argument("--out", default=os.path.join(RESULTS, "povray_speed.md"))
    args = ap.parse_args()
    shared = shared_dir()
    if not shared:
        print("bench/povray_speed.py: ../shared not found; nothing measured")
        return 0
    if not shutil.which("povray"):
        print("bench/povray_speed.py: povray not installed; nothing measured")
        return 0
    build = build_dir(args.build or None) if args.no_build else release_build(args.build or None)
    exe = os.path.join(build, "bvhopt")
    work = os.path.join(ROOT, "bench", "work", "povray_speed")
    os.makedirs(work, exist_ok=True)
    ini = os.path.join(work, "empty.ini")
    open(ini, "w").close()
    threads = os.cpu_count() or 1
    only = set(filter(None, args.only.split(",")))
    rows = []
    load_start = os.getloadavg()
    t_start = time.monotonic()
    names = [n for n in SCENES if not only or n in only]
    for name in names:  # the daemon reads the scenes from work/ by name
        subprocess.run([exe, "convert", os.path.join(shared, "scenes", f"{name}.obj.gz"),
                        "-o", os.path.join(work, f"{name}.pov"), "--width", str(W),
                        "--height", str(H)], check=True, capture_output=True)
    d = None
    if not args.no_daemon:
        daemon.EXE = os.path.join(build, "bvhoptd")
        daemon.SRC = ROOT
        d = daemon.Daemon(workers=1, scenes=False, extra_args=["--scenes", work])
        d.start()
    try:
        for name in names:
            rows.append(measure_scene(name, exe, work, ini, threads, args, d))
    finally:
        if d is not None:
            try:
                d.stop()
            finally:
                d.close()
    module_s, module_libs = image_module_load_seconds(exe, max(3, args.runs))
    load_end = os.getloadavg()
    write_md(args, rows, threads, load_start, load_end, module_s, module_libs, build)
    with open(os.path.splitext(args.out)[0] + ".json", "w") as f:
        json.dump(rows, f, indent=1)
    print(f"wrote {args.out} ({time.monotonic() - t_start:.0f} s)")
    return 0


def measure_scene(name, exe, work, ini, threads, args, d):
    """--runs of `bvhopt render`, POV-Ray and (with a daemon d) a job, interleaved; the
    image comparison; one row of medians."""
    pov = os.path.join(work, f"{name}.pov")
    ours_wall, pov_wall, reports = [], [], []
    job_e2e, job_reports = [], []
    if d is not None:
        run_job(d, job_spec(name))  # warm-up: page cache, allocator, this scene's file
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
        if d is not None:
            e2e, rep_job = run_job(d, job_spec(name))
            job_e2e.append(e2e)
            job_reports.append(rep_job)
    # The same picture: compare our image with POV-Ray's (section 9 metric).
    cmp_rep = os.path.join(work, f"{name}_cmp.json")
    p = subprocess.run([exe, "render", pov, "-o", os.path.join(work, f"{name}.exr"),
                        "--width", str(W), "--height", str(H), "--reference",
                        os.path.join(work, f"{name}_povray.exr"), "--report", cmp_rep],
                       cwd=work, capture_output=True, text=True)
    with open(cmp_rep) as f:
        cmp = json.load(f).get("comparison", {})
    r = reports[-1]
    med = statistics.median
    row = {
        "scene": name, "triangles": r["triangles"],
        "ours_s": med(ours_wall), "povray_s": med(pov_wall),
        "ours_all_s": ours_wall, "povray_all_s": pov_wall,
        "render_s": med(x["timings"]["render"] for x in reports),
        "parse_s": med(x["timings"]["parse"] for x in reports),
        "build_s": med(x["timings"]["build"] for x in reports),
        "prepare_s": med(x["timings"]["prepare"] for x in reports),
        "write_s": med(x["timings"]["write"] for x in reports),
        "builder": r["tree"]["builder"],
        "verdict": cmp.get("verdict", "?"), "nfail": cmp.get("nfail", "?"),
        "status": p.returncode,
    }
    row["speedup"] = row["povray_s"] / row["ours_s"]
    if job_reports:
        row["job_s"] = med(x["total_seconds"] for x in job_reports)
        row["job_all_s"] = [x["total_seconds"] for x in job_reports]
        row["job_e2e_s"] = med(job_e2e)
        row["job_phases"] = {ph: med(phase_seconds(x, ph) for x in job_reports)
                             for ph in JOB_PHASES}
        row["job_builder"] = job_reports[-1].get("spec", {}).get("bvh", {}).get("builder", "?")
        row["job_speedup"] = row["povray_s"] / row["job_s"]
    print(f"{name:14s} ours {row['ours_s']:.2f} s (render {row['render_s']:.3f} s), "
          f"POV-Ray {row['povray_s']:.2f} s: {row['speedup']:.1f}x; "
          f"compare {row['verdict']} (nfail {row['nfail']})" +
          (f"; warm daemon job {row['job_s']:.3f} s: {row['job_speedup']:.1f}x"
           if job_reports else ""), flush=True)
    return row


def write_md(args, rows, threads, load_start, load_end, module_s, module_libs, build):
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    builders = sorted({r["builder"] for r in rows}) or ["?"]
    rel = os.path.relpath(build, ROOT) if build.startswith(ROOT + os.sep) else build
    cmd = f"python3 bench/povray_speed.py --runs {args.runs}" + \
        (f" --only {args.only}" if args.only else "") + (" --no-daemon" if args.no_daemon else "")
    with open(args.out, "w") as f:
        f.write("# bvhopt render against POV-Ray 3.7\n\n")
        f.write(f"Machine: {machine()}{' (with uncommitted changes)' if dirty else ''}; "
                f"load average (1 min) {load_start[0]:.1f} at the start, {load_end[0]:.1f} at "
                "the end (other jobs share the machine: the timings are only comparable "
                "within one run).\n\n")
        f.write(f"Command: `{cmd}` ({build_type(build) or '?'} build `{rel}`). "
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
                f"below). Target: bvhopt render at least {CLI_TARGET:g}x faster than "
                "POV-Ray.\n\n")
        f.write("| scene | triangles | bvhopt s | of which parse / build / prepare / render / "
                f"write s | POV-Ray s | POV-Ray / bvhopt | >= {CLI_TARGET:g}x | images |\n"
                "|---|---:|---:|---|---:|---:|---|---|\n")
        for r in rows:
            f.write(f"| {r['scene']} | {r['triangles']} | {r['ours_s']:.2f} | {r['parse_s']:.3f} / "
                    f"{r['build_s']:.3f} / {r['prepare_s']:.3f} / {r['render_s']:.3f} / "
                    f"{r['write_s']:.3f} | {r['povray_s']:.2f} | "
                    f"{r['speedup']:.1f}x | {'yes' if r['speedup'] >= CLI_TARGET else 'no'} | "
                    f"{r['verdict']} (nfail {r['nfail']}) |\n")
        if module_s is not None and rows:
            f.write(f"\nImage module: loading libbvhopt_imageio.so (OpenImageIO and the "
                    f"{module_libs} shared libraries it links) takes {module_s:.3f} s in a "
                    f"fresh process (median of {max(3, args.runs)}; `dlopen` with RTLD_NOW "
                    "from Python's ctypes, measured in this run). `bvhopt render` starts that "
                    "load on a second thread at start-up and waits for it before the EXR "
                    "write, so it overlaps parse, build and prepare but competes with them "
                    "and with the render for the two cores. A warm daemon has it loaded.\n")
        jobs = [r for r in rows if "job_s" in r]
        if jobs:
            spec = json.dumps(job_spec("SCENE"))
            f.write("\n## Whole job in a warm daemon\n\n"
                    "One `bvhoptd --workers 1 --scenes bench/work/povray_speed` started before "
                    "the first scene and kept running; per scene one warm-up job, then "
                    f"{args.runs} job{'s' if args.runs != 1 else ''} `{spec}` (the image of `bvhopt render` above: binned "
                    "SAH, no optimizer, no reference render; collapse is the job default, on), "
                    "each run right after that run's `bvhopt render` and POV-Ray, one at a "
                    "time. Job s: `total_seconds` of the job's report (parse to report, "
                    "the EXR and PNG written; median); phases from the report (medians); "
                    "end-to-end: from the POST until the long-poll answer that says "
                    "succeeded, HTTP and queueing included. POV-Ray s: its process wall time "
                    "for the same image, from the table above. Target: the job at least "
                    f"{JOB_TARGET:g}x faster than POV-Ray.\n\n")
            f.write("| scene | job s | of which " + " / ".join(JOB_PHASES) + " s | "
                    "end-to-end s | POV-Ray s | POV-Ray / job | POV-Ray / end-to-end | "
                    f">= {JOB_TARGET:g}x |\n"
                    "|---|---:|---|---:|---:|---:|---:|---|\n")
            for r in jobs:
                ph = " / ".join(f"{r['job_phases'][p]:.3f}" for p in JOB_PHASES)
                f.write(f"| {r['scene']} | {r['job_s']:.3f} | {ph} | {r['job_e2e_s']:.3f} | "
                        f"{r['povray_s']:.2f} | {r['povray_s'] / r['job_s']:.1f}x | "
                        f"{r['povray_s'] / r['job_e2e_s']:.1f}x | "
                        f"{'yes' if r['job_speedup'] >= JOB_TARGET else 'no'} |\n")
            f.write("\nRuns (job total_seconds, s): " + "; ".join(
                f"{r['scene']} " + ", ".join(f"{x:.3f}" for x in r["job_all_s"]) for r in jobs)
                + ".\n")
        if rows:
            f.write(f"\nFor the {JOB_TARGET:g}x target the whole job must take at most: " +
                    "; ".join(f"{r['scene']} {r['povray_s'] / JOB_TARGET:.3f} s" for r in rows)
                    + f"; for {CLI_TARGET:g}x the process: " +
                    "; ".join(f"{r['scene']} {r['povray_s'] / CLI_TARGET:.3f} s" for r in rows)
                    + ".\n")


if __name__ == "__main__":
    sys.exit(main())
