"""Shared helpers of the benchmark scripts: locating the data and the binary, the
machine description, and running bvhopt with --json."""
import json
import os
import platform
import subprocess
import sys
from datetime import datetime, timezone

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "bench", "results")


def shared_dir():
    """The team data folder, or None (the caller skips with a message)."""
    d = os.environ.get("BVHOPT_SHARED") or os.path.join(ROOT, "..", "shared")
    if not os.path.isfile(os.path.join(d, "scenes", "MANIFEST.md")):
        return None
    return os.path.abspath(d)


def build_dir(arg=None):
    """The build folder a benchmark uses: `arg` (relative to the current folder, else to
    the repository root), else $BVHOPT_BUILD, else build/release."""
    arg = arg or os.environ.get("BVHOPT_BUILD")
    if not arg:
        return os.path.join(ROOT, "build", "release")
    for cand in (os.path.abspath(arg), os.path.join(ROOT, arg)):
        if os.path.isdir(cand):
            return cand
    return os.path.abspath(arg)


def build_type(build):
    """CMAKE_BUILD_TYPE of a configured build folder, or None."""
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            for line in f:
                if line.startswith("CMAKE_BUILD_TYPE:"):
                    return line.split("=", 1)[1].strip()
    except OSError:
        pass
    return None


def release_build(build=None, targets=()):
    """Builds `targets` (default all) of a Release build folder (benchmarks never use a
    debug build) and returns the folder (see build_dir). build/release is configured
    every time; a folder given by --build or $BVHOPT_BUILD only when it has no
    CMakeCache.txt yet (its own options, e.g. BO_WERROR, stay), with a warning when it is
    not a Release build."""
    given = bool(build or os.environ.get("BVHOPT_BUILD"))
    build = build_dir(build)
    if not given or build_type(build) is None:
        subprocess.run(["cmake", "-S", ROOT, "-B", build, "-G", "Ninja",
                        "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    elif build_type(build) != "Release":
        print(f"bench: warning: {build} is a {build_type(build) or 'default'} build, "
              "not Release", file=sys.stderr)
    argv = ["cmake", "--build", build]
    for t in targets:
        argv += ["--target", t]
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    return build


def release_binary(build=None):
    """Builds the Release configuration (see release_build) and returns the path of
    bvhopt."""
    return os.path.join(release_build(build), "bvhopt")


def machine():
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        with open("/proc/meminfo") as f:
            kb = int(f.readline().split()[1])
            mem = f", {kb / 1048576:.0f} GiB"
    except (OSError, ValueError, IndexError):
        pass
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip() or "?"
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (f"{model}, {os.cpu_count()} cores{mem}, {platform.system()} "
            f"{platform.release()}; bvhopt {commit}; {when}")


def run_json(argv):
    """Runs a bvhopt command that prints one JSON object; exits on failure."""
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"bench: {' '.join(argv)} failed ({p.returncode}): {p.stderr.strip()}")
    return json.loads(p.stdout)


def scenes(shared):
    d = os.path.join(shared, "scenes")
    return sorted(os.path.join(d, f) for f in os.listdir(d) if f.endswith(".obj.gz"))


def scene_name(path):
    return os.path.basename(path).split(".")[0]
