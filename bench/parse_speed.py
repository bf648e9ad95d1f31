#!/usr/bin/env python3
"""Scene-parser speed: `bvhopt check` on a mesh2 scene of about 100K triangles, with and
without vertex normals, against the file size (MB/s), and POV-Ray's parse of the same
files when povray is installed. Writes bench/results/parser.md.

The scene is ../shared/scenes/lucy_100k.obj.gz written by `bvhopt convert` (the mesh the
issue's POV-Ray figure is for); without ../shared it is `bvhopt generate room --size 224`
(99,916 triangles) put through `bvhopt convert`, so the file has the same mesh2 layout.

Two times per file, each the median of --repeat runs: the wall-clock time of the whole
`bvhopt check FILE --json` process (start-up, reading, parsing, the summary), and the
parser's own time as check reports it (parse_seconds: scene_parse_file, file read
included). The issue's target is >= 50 MB/s on one core.

Usage: python3 bench/parse_speed.py [--repeat N]"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from common import RESULTS, ROOT, machine, release_binary, run_json, shared_dir

TARGET_MBPS = 50.0
WORK = os.path.join(ROOT, "bench", "work", "parse")


def run_ok(argv, env=None):
    p = subprocess.run(argv, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"bench: {' '.join(argv)} failed ({p.returncode}): {p.stderr.strip()}")
    return p


def make_scenes(exe):
    """The (source description, [(label, path)]) of the scenes to time."""
    os.makedirs(WORK, exist_ok=True)
    shared = shared_dir()
    lucy = os.path.join(shared, "scenes", "lucy_100k.obj.gz") if shared else None
    if lucy and os.path.isfile(lucy):
        source, src_desc = lucy, "../shared/scenes/lucy_100k.obj.gz via `bvhopt convert`"
    else:
        source = os.path.join(WORK, "room_224.pov")
        run_ok([exe, "generate", "room", "--size", "224", "-o", source])
        src_desc = ("`bvhopt generate room --size 224` via `bvhopt convert` "
                    "(../shared/scenes/lucy_100k.obj.gz not found)")
    out = []
    for label, extra in (("mesh2, no normals", []), ("mesh2 with normals", ["--normals"])):
        path = os.path.join(WORK, "flat.pov" if not extra else "normals.pov")
        run_ok([exe, "convert", source, "-o", path] + extra)
        out.append((label, path))
    return src_desc, out


def time_check(exe, path, repeat):
    walls, parses, tris = [], [], 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run_json([exe, "check", path, "--json"])
        walls.append(time.perf_counter() - t0)
        parses.append(r["parse_seconds"])
        tris = r["triangles"]
    return statistics.median(walls), statistics.median(parses), tris


def time_startup(exe, repeat):
    """Median wall time of `bvhopt version`: the process start-up (dynamic loading of
    assimp and the rest) that every check run also pays."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run_ok([exe, "version"])
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def time_povray(povray, path, repeat):
    """Median wall time of POV-Ray parsing path and tracing one pixel (reference flags of
    povray-reference.md section 1), or None when a run fails."""
    with tempfile.TemporaryDirectory() as tmp:
        ini = os.path.join(tmp, "empty.ini")
        open(ini, "w").close()
        env = dict(os.environ, POVINI=ini)
        argv = [povray, f"+I{path}", f"+O{os.path.join(tmp, 'out.exr')}", "+FE", "+W1", "+H1",
                "-A", "+Q9", "-UA", "-D", "+WT1", "-GR", "-GS"]
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            p = subprocess.run(argv, capture_output=True, text=True, env=env,
                               cwd=os.path.dirname(path))
            times.append(time.perf_counter() - t0)
            if p.returncode != 0:
                print(f"povray failed on {path}: {p.stderr.strip()[-500:]}")
                return None
        return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    exe = release_binary()
    src_desc, scenes = make_scenes(exe)
    povray = shutil.which("povray")
    startup = time_startup(exe, args.repeat)
    rows = []
    for label, path in scenes:
        mb = os.path.getsize(path) / 1e6
        wall, parse, tris = time_check(exe, path, args.repeat)
        pov = time_povray(povray, path, args.repeat) if povray else None
        rows.append((label, tris, mb, wall, parse, pov))
        print(f"{label:20s} {tris} triangles, {mb:.2f} MB: check {wall:.4f} s "
              f"({mb / wall:.1f} MB/s), parse {parse:.4f} s ({mb / parse:.1f} MB/s)"
              + (f", povray {pov:.3f} s" if pov else ""), flush=True)

    os.makedirs(RESULTS, exist_ok=True)
    with open(os.path.join(RESULTS, "parser.md"), "w") as f:
        f.write("# Scene parser speed\n\n")
        f.write(f"Machine: {machine()}.\n\n")
        f.write(f"Command: `python3 bench/parse_speed.py` (Release build, one thread). Scene: "
                f"{src_desc}, once without and once with `--normals`. Times are the median "
                f"of {args.repeat} runs. *check wall* is the whole `bvhopt check FILE --json` "
                f"process (start-up, reading, parsing, summary); *parse* is the parser's own "
                f"time as check reports it (`parse_seconds`: scene_parse_file, reading the "
                f"file included). MB are 10^6 bytes. Target: >= {TARGET_MBPS:.0f} MB/s.\n\n")
        f.write("| scene | triangles | MB | check wall s | MB/s | parse s | MB/s | "
                "POV-Ray s | POV-Ray MB/s |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n")
        for label, tris, mb, wall, parse, pov in rows:
            pov_s = f"{pov:.3f}" if pov else "not measured"
            pov_r = f"{mb / pov:.1f}" if pov else "-"
            f.write(f"| {label} | {tris} | {mb:.2f} | {wall:.4f} | {mb / wall:.1f} | "
                    f"{parse:.4f} | {mb / parse:.1f} | {pov_s} | {pov_r} |\n")
        f.write("\n")
        worst = min(mb / parse for _, _, mb, _, parse, _ in rows)
        worst_wall = min(mb / wall for _, _, mb, wall, _, _ in rows)
        verdict = "meets" if worst >= TARGET_MBPS else "misses"
        f.write(f"The parser's slower figure is {worst:.1f} MB/s, which {verdict} the "
                f"{TARGET_MBPS:.0f} MB/s target. The whole check process runs at "
                f"{worst_wall:.1f} MB/s or more; it also pays a fixed start-up of "
                f"{startup * 1000:.0f} ms (`bvhopt version`, median of {args.repeat}), "
                f"which matters less the larger the file.\n\n")
        if povray:
            f.write("POV-Ray: `POVINI=<empty file> povray +I<scene> +O<tmp>.exr +FE +W1 +H1 -A "
                    "+Q9 -UA -D +WT1 -GR -GS`, run in the scene's folder: parsing plus start-up "
                    "and one traced pixel (the wall time of the whole process).\n")
        else:
            f.write("POV-Ray: not measured (povray is not installed on this machine). For "
                    "reference, povray-reference.md section 1 gives about 0.35 s for POV-Ray "
                    "3.7 to parse a 99,458-triangle mesh2 of 3.4 MB (about 10 MB/s), measured "
                    "on another machine.\n")
    print(f"wrote {os.path.join(RESULTS, 'parser.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
