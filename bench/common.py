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


def release_binary():
    """Builds the Release configuration (benchmarks never use a debug build) and
    returns the path of bvhopt."""
    build = os.path.join(ROOT, "build", "release")
    subprocess.run(["cmake", "-S", ROOT, "-B", build, "-G", "Ninja",
                    "-DCMAKE_BUILD_TYPE=Release"], check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["cmake", "--build", build], check=True, stdout=subprocess.DEVNULL)
    return os.path.join(build, "bvhopt")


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
