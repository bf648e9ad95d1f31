#!/usr/bin/env python3
"""`bvhopt batch --slurm` against a throw-away single-node Slurm (tests/harness/slurm_cluster.sh).

1. Three small bundled scenes, once in-process and once with --slurm, with the same options:
   the same exit status, the same JSON report except for timings and `ran_on` (verdicts,
   triangle counts and SAH costs before and after compared exactly: with --time-limit 0 and
   --max-batches the optimizer is deterministic, which two in-process runs confirm first),
   the same headline on stdout, every --slurm row's ran_on "slurm:HOST/JOB_TASK" with one job
   and the task ids in scene order, the artifacts of each scene in OUT/<scene>/ (the same
   files as in-process, plus the row file) and each task's Slurm output in OUT/.slurm/.
2. A scene that fails in the pipeline (it does not parse) next to them, and a task whose row
   vanishes (an sbatch wrapper deletes its row file once the job is done, as if the task had
   been killed before writing it): exit 1 in both modes; the broken scene's row is the same
   failed row in both; the lost one fails with fail_reason "slurm" and an error naming its
   task and Slurm output file; the others are as in-process. Both runs are judged against
   the in-process baseline of step 1 (timing thresholds off: the machine may be loaded).
3. `--slurm` without sbatch on PATH is refused (exit 1) naming sbatch, before running anything.

Exit 77 (skipped) when Slurm is not installed, unless CI=true (the harness decides). The cluster
is stopped in a `finally`, whatever happens.
"""

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

SKIP = 77
SCENES = ["a_flat_mesh2_shadows.pov", "demo_gem_trio.pov", "demo_spiral_stairs.pov"]
# Small and deterministic: no wall-clock limit on the optimizer, a batch cap instead.
JOB_OPTIONS = ["--width", "32", "--height", "24", "--time-limit", "0", "--max-batches", "100",
               "--reference", "none", "--threshold-render-min", "100000"]
TIMING = {"total_seconds", "render_seconds"}
RUN_TIMEOUT_S = 150
# Everything, cluster start-up included, ends by then, so that the `finally` stopping the cluster
# runs before CTest's TIMEOUT (300) kills this script and would leave the daemons running.
DEADLINE_S = 240
START = time.monotonic()

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL: " + what, file=sys.stderr)
    return cond


def run(argv, env=None, timeout=RUN_TIMEOUT_S):
    """argv in a session of its own; on a timeout that whole session (bvhopt and the sbatch it
    waits on) is killed and the run counts as failed."""
    t0 = time.monotonic()
    timeout = max(1.0, min(timeout, START + DEADLINE_S - t0))
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        check(False, "%s timed out after %.0f s" % (" ".join(argv[:3]), timeout))
    res = subprocess.CompletedProcess(argv, proc.returncode, out, err)
    res.seconds = time.monotonic() - t0
    return res


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def without_timing(doc):
    """The report with timing members and ran_on dropped, for an exact comparison."""
    doc = json.loads(json.dumps(doc))
    for row in doc.get("scenes", []):
        for k in TIMING | {"ran_on"}:
            row.pop(k, None)
    doc.get("summary", {}).pop("total_seconds", None)
    return doc


def headline(stdout):
    """The Markdown's first two lines without the seconds of the second."""
    lines = stdout.splitlines()[:3]
    return [re.sub(r"; [0-9.]+ s in all\.$", "", line) for line in lines]


class Batch:
    def __init__(self, args, work, env):
        self.bvhopt = args.bvhopt
        self.work = work
        self.env = env

    def run(self, scenes, name, extra=(), env=None):
        """bvhopt batch SCENES --out WORK/NAME ... ; returns (result, report dict)."""
        out = os.path.join(self.work, name)
        report = os.path.join(self.work, name + ".json")
        argv = [self.bvhopt, "batch", scenes, "--out", out, "--json", report,
                "--junit", os.path.join(self.work, name + ".xml")] + JOB_OPTIONS + list(extra)
        res = run(argv, env=env or self.env)
        print("%-22s exit %d in %.2f s" % (name, res.returncode, res.seconds), file=sys.stderr)
        if res.stderr:
            print("  stderr: " + res.stderr.strip(), file=sys.stderr)
        doc = load(report) if os.path.exists(report) else {}
        return res, doc


def check_slurm_rows(doc, n):
    rows = doc.get("scenes", [])
    jobs = set()
    for k, row in enumerate(rows):
        m = re.fullmatch(r"slurm:([^/]+)/(\d+)_(\d+)", row.get("ran_on", ""))
        if check(m is not None, "row %s: ran_on %r is not slurm:HOST/JOB_TASK"
                 % (row.get("name"), row.get("ran_on"))):
            jobs.add(m.group(2))
            check(int(m.group(3)) == k, "row %d ran as task %s" % (k, m.group(3)))
    check(len(rows) == n, "%d rows, expected %d" % (len(rows), n))
    check(len(jobs) == 1, "rows from one job, got %s" % sorted(jobs))
    return jobs.pop() if len(jobs) == 1 else None


def check_artifacts(work, local, slurm, job):
    for scene in SCENES:
        stem = scene[:-4]
        a = os.path.join(work, local, stem)
        b = os.path.join(work, slurm, stem)
        files_a = set(os.listdir(a)) if os.path.isdir(a) else set()
        files_b = set(os.listdir(b)) if os.path.isdir(b) else set()
        check("report.json" in files_a, "%s: no report.json in-process" % stem)
        check(files_b == files_a | {"batch_row.json"},
              "%s: --slurm artifacts %s, in-process %s" % (stem, sorted(files_b), sorted(files_a)))
    for k in range(len(SCENES)):
        path = os.path.join(work, slurm, ".slurm", "task-%s_%d.out" % (job, k))
        check(os.path.exists(path), "no Slurm output %s" % path)


def step_same_results(b, scenes):
    r1, d1 = b.run(scenes, "local1", ["--write-baseline", os.path.join(b.work, "base.json")])
    r2, d2 = b.run(scenes, "local2")
    check(r1.returncode == 0 and r2.returncode == 0, "in-process exits %d, %d"
          % (r1.returncode, r2.returncode))
    check(without_timing(d1) == without_timing(d2),
          "two in-process runs differ: the comparison below would be meaningless")
    rs, ds = b.run(scenes, "slurm1", ["--slurm"])
    check(rs.returncode == r1.returncode, "exit %d with --slurm, %d in-process"
          % (rs.returncode, r1.returncode))
    check(without_timing(ds) == without_timing(d1),
          "--slurm report differs:\n%s\nin-process:\n%s"
          % (json.dumps(without_timing(ds), indent=1), json.dumps(without_timing(d1), indent=1)))
    check(headline(rs.stdout) == headline(r1.stdout), "stdout headline %r vs %r"
          % (headline(rs.stdout), headline(r1.stdout)))
    check("| ran on |" in rs.stdout, "no 'ran on' column in the --slurm summary")
    check(all(s.get("status") == "ok" for s in ds.get("scenes", [])), "a scene failed")
    job = check_slurm_rows(ds, len(SCENES))
    check_artifacts(b.work, "local1", "slurm1", job)
    for name in ("local1", "slurm1"):
        check(os.path.exists(os.path.join(b.work, name + ".xml")), "no JUnit file for " + name)


def step_failures(b, scenes):
    with open(os.path.join(scenes, "zz_broken.pov"), "w", encoding="utf-8") as f:
        f.write("camera { location <0, 0, -5> look_at 0\n")  # never closed: a parse error
    victim = "demo_gem_trio"
    wrapper = os.path.join(b.work, "sbatch-losing-a-row")
    with open(wrapper, "w", encoding="utf-8") as f:
        f.write('#!/bin/sh\n# the real sbatch, then the row of one task is lost\n'
                'sbatch "$@"\nrc=$?\nrm -f "$LOSE_ROW"\nexit $rc\n')
    os.chmod(wrapper, 0o755)
    base = ["--baseline", os.path.join(b.work, "base.json")]
    rl, dl = b.run(scenes, "local3", base)
    env = dict(b.env, LOSE_ROW=os.path.join(b.work, "slurm3", victim, "batch_row.json"))
    rs, ds = b.run(scenes, "slurm3", base + ["--slurm", "--sbatch", wrapper], env=env)
    check(rl.returncode == 1 and rs.returncode == 1, "exits %d in-process, %d with --slurm, "
          "expected 1 and 1" % (rl.returncode, rs.returncode))
    rows_l = {r["name"]: r for r in without_timing(dl).get("scenes", [])}
    rows_s = {r["name"]: r for r in without_timing(ds).get("scenes", [])}
    check(list(rows_s) == list(rows_l), "rows %s vs %s" % (list(rows_s), list(rows_l)))
    broken_l, broken_s = rows_l.get("zz_broken", {}), rows_s.get("zz_broken", {})
    check(broken_l.get("fail_reason") == "parse_error", "broken scene: %r" % broken_l)
    check(broken_s == broken_l, "broken scene with --slurm %r, in-process %r"
          % (broken_s, broken_l))
    lost = rows_s.get(victim, {})
    job = None
    raw = {r["name"]: r for r in ds.get("scenes", [])}
    m = re.fullmatch(r"slurm:([^/]*)/(\d+)_(\d+)", raw.get(victim, {}).get("ran_on", ""))
    if check(m is not None, "lost row's ran_on %r" % raw.get(victim, {}).get("ran_on")):
        job = m.group(2)
    task = "%s_%d" % (job, sorted(SCENES + ["zz_broken.pov"]).index(victim + ".pov"))
    check(lost.get("status") == "failed" and lost.get("fail_reason") == "slurm",
          "lost row: %r" % lost)
    check(lost.get("verdict") == "fail", "lost row's verdict %r" % lost.get("verdict"))
    err = lost.get("error") or ""
    check("slurm task %s wrote no row" % task in err, "lost row's error %r names no task" % err)
    check(".slurm/task-%s.out" % task in err, "lost row's error %r names no output file" % err)
    for name, row in rows_l.items():
        if name not in (victim, "zz_broken"):
            check(rows_s.get(name) == row, "%s: --slurm %r, in-process %r"
                  % (name, rows_s.get(name), row))
    check(ds.get("summary", {}).get("fail") == 2, "summary %r" % ds.get("summary"))


def step_no_sbatch(b, scenes):
    env = dict(b.env, PATH="/nonexistent")
    out = os.path.join(b.work, "never")
    res = run([b.bvhopt, "batch", scenes, "--out", out, "--slurm"], env=env)
    check(res.returncode == 1, "no sbatch: exit %d" % res.returncode)
    check("sbatch is not on PATH" in res.stderr, "no sbatch: stderr %r" % res.stderr)
    check(not os.path.exists(out), "no sbatch: OUT was made anyway")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bvhopt", required=True)
    ap.add_argument("--cluster", required=True, help="tests/harness/slurm_cluster.sh")
    ap.add_argument("--scenes", required=True, help="scenes/files")
    args = ap.parse_args()
    # A SIGTERM (ctest interrupted) still stops the cluster: the `finally` below runs.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    work = tempfile.mkdtemp(prefix="bvhopt-slurm-")
    cluster = os.path.join(work, "cluster")  # short: munged's socket path has a limit
    t0 = START
    try:
        res = run(["bash", args.cluster, "start", cluster], timeout=90)
        if res.returncode == SKIP:
            print(res.stderr.strip() or "skipped: no Slurm", file=sys.stderr)
            return SKIP
        if res.returncode != 0:
            print("cannot start the cluster (exit %d): %s" % (res.returncode, res.stderr),
                  file=sys.stderr)
            return 1
        print("cluster up in %.2f s" % (time.monotonic() - t0), file=sys.stderr)
        env = dict(os.environ)
        with open(os.path.join(cluster, "env"), encoding="utf-8") as f:
            m = re.fullmatch(r"export SLURM_CONF=(\S+)\n?", f.read())
        env["SLURM_CONF"] = m.group(1)
        scenes = os.path.join(work, "scenes")
        os.mkdir(scenes)
        for s in SCENES:
            shutil.copy(os.path.join(args.scenes, s), os.path.join(scenes, s))
        b = Batch(args, work, env)
        step_same_results(b, scenes)
        step_failures(b, scenes)
        step_no_sbatch(b, scenes)
    finally:
        stop = subprocess.run(["bash", args.cluster, "stop", cluster], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, timeout=50, check=False)
        if stop.returncode != 0:
            failures.append("stopping the cluster: " + stop.stderr.strip())
            print(stop.stderr, file=sys.stderr)
        if not failures:
            shutil.rmtree(work, ignore_errors=True)
        else:
            print("files kept in " + work, file=sys.stderr)
    print("%s in %.2f s" % ("FAIL" if failures else "ok", time.monotonic() - t0), file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
