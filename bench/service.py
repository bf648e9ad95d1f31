#!/usr/bin/env python3
"""bvhoptd load benchmark: submission throughput, GET latency under load (wrk), and the
service's overhead on a small job. Writes bench/results/service.md.

1. Submissions: bvhoptd with --workers 0 (jobs stay queued) and no queue cap; 1,000 small
   JSON submissions sequentially (a new connection each, as curl would), then 1,000 from 8
   threads on keep-alive connections, then the rest up to --jobs (default 10,000) the same
   way. Target: 1,000 accepted in <= 10 s.
2. Latency: with those jobs stored, `wrk -t2 -c200 -d15s --latency` on GET /v1/jobs/<id>
   (a job in the middle of the table), and on /healthz and GET /v1/jobs?limit=100 for
   comparison. Target: p99 <= 5 ms on the job resource.
3. Overhead: a fresh bvhoptd with one worker runs the same small job --runs times (median);
   end-to-end time (POST until a long-poll sees `succeeded`) against the job's own
   `total_seconds` from its report, and the `bvhopt render` command's wall time for the same
   settings. Target: overhead <= 5% of a small job's time.

Usage: python3 bench/service.py [--build DIR] [--jobs N] [--runs N] [--duration S]"""
import argparse
import http.client
import json
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

from common import RESULTS, ROOT, machine, release_binary

sys.path.insert(0, os.path.join(ROOT, "tests", "service"))
import daemon  # noqa: E402  (the integration tests' helper: start, stop, request)

SMALL = {"scene": "a_flat_mesh2_shadows", "render": {"width": 32, "height": 24},
         "limits": {"time_limit": 0.2}}
# The jobs timed for the overhead: (label, spec, equivalent `bvhopt render` arguments)
OVERHEAD_JOBS = [
    ("tiny: a_flat_mesh2_shadows 64x48, defaults",
     {"scene": "a_flat_mesh2_shadows", "render": {"width": 64, "height": 48}},
     ["a_flat_mesh2_shadows", "--width", "64", "--height", "48"]),
    ("small: demo_smooth_torus 320x240, defaults",
     {"scene": "demo_smooth_torus", "render": {"width": 320, "height": 240}},
     ["demo_smooth_torus", "--width", "320", "--height", "240"]),
    ("small: b_smooth_triangles 640x480, defaults",
     {"scene": "b_smooth_triangles", "render": {"width": 640, "height": 480}},
     ["b_smooth_triangles", "--width", "640", "--height", "480"]),
]


def post_job(conn, spec_bytes):
    conn.request("POST", "/v1/jobs", body=spec_bytes,
                 headers={"Content-Type": "application/json"})
    r = conn.getresponse()
    body = r.read()
    if r.status != 202:
        raise RuntimeError(f"POST /v1/jobs: {r.status} {body[:200]!r}")
    return json.loads(body)["id"]


def submit_sequential(port, n, seed0):
    """n POSTs, one new connection each; returns (seconds, ids)."""
    ids = []
    t0 = time.monotonic()
    for i in range(n):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        spec = dict(SMALL, bvh={"seed": seed0 + i})
        ids.append(post_job(conn, json.dumps(spec).encode()))
        conn.close()
    return time.monotonic() - t0, ids


def submit_concurrent(port, n, seed0, threads=8):
    """n POSTs from `threads` threads, each on one keep-alive connection."""
    ids = [None] * n
    errors = []

    def work(k):
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        try:
            for i in range(k, n, threads):
                spec = dict(SMALL, bvh={"seed": seed0 + i})
                ids[i] = post_job(conn, json.dumps(spec).encode())
        except Exception as e:  # noqa: BLE001 - reported after the join
            errors.append(e)
        finally:
            conn.close()

    t0 = time.monotonic()
    ts = [threading.Thread(target=work, args=(k,)) for k in range(threads)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    dt = time.monotonic() - t0
    if errors:
        raise errors[0]
    return dt, ids


UNIT = {"us": 1e-3, "ms": 1.0, "s": 1e3, "m": 6e4}


def to_ms(text):
    m = re.match(r"([0-9.]+)(us|ms|s|m)$", text)
    return float(m.group(1)) * UNIT[m.group(2)]


def cpu_seconds(pid):
    """(user, system) CPU seconds of a process so far (all its threads)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    tck = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tck, int(fields[12]) / tck


def run_wrk(url, duration, threads=2, connections=200, pid=None):
    """wrk's numbers, plus the CPU time per request of the daemon (pid) and of wrk: with
    both on the same cores, 1 / (their sum) bounds the throughput on an idle machine."""
    argv = ["wrk", f"-t{threads}", f"-c{connections}", f"-d{duration}s", "--latency", url]
    d0 = cpu_seconds(pid) if pid else None
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run(argv, capture_output=True, text=True, timeout=duration + 60)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    d1 = cpu_seconds(pid) if pid else None
    if p.returncode != 0:
        sys.exit(f"bench: {' '.join(argv)} failed: {p.stderr}")
    out = p.stdout
    lat = dict(re.findall(r"^\s+(50|75|90|99)%\s+(\S+)\s*$", out, re.M))
    if len(lat) != 4:
        sys.exit(f"bench: cannot read the latency distribution of {' '.join(argv)}:\n{out}")
    rps = re.search(r"Requests/sec:\s+([0-9.]+)", out)
    total = re.search(r"^\s+([0-9]+) requests in", out, re.M)
    non2xx = re.search(r"Non-2xx or 3xx responses:\s+([0-9]+)", out)
    sock = re.search(r"Socket errors:(.*)$", out, re.M)
    n_req = max(1, int(total.group(1)))
    wrk_cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"argv": argv, "p50": to_ms(lat["50"]), "p75": to_ms(lat["75"]),
            "daemon_us": 1e6 * (sum(d1) - sum(d0)) / n_req if pid else None,
            "daemon_user_us": 1e6 * (d1[0] - d0[0]) / n_req if pid else None,
            "daemon_sys_us": 1e6 * (d1[1] - d0[1]) / n_req if pid else None,
            "mean_ms": to_ms(re.search(r"^\s+Latency\s+(\S+)", out, re.M).group(1)),
            "wrk_us": 1e6 * wrk_cpu / n_req,
            "p90": to_ms(lat["90"]), "p99": to_ms(lat["99"]), "rps": float(rps.group(1)),
            "requests": int(total.group(1)), "non2xx": int(non2xx.group(1)) if non2xx else 0,
            "socket_errors": sock.group(1).strip() if sock else "none", "raw": out}


def end_to_end(d, spec):
    """Seconds from the POST until a long-poll answer says succeeded; and the job."""
    t0 = time.monotonic()
    r = d.request("POST", "/v1/jobs", body=spec)
    if r.status != 202:
        sys.exit(f"bench: POST /v1/jobs: {r!r}")
    jid = r.json()["id"]
    etag = r.header("etag")
    while True:
        hdrs = {"If-None-Match": etag} if etag else {}
        r = d.get(f"/v1/jobs/{jid}?wait=30", headers=hdrs, timeout=60)
        if r.status == 200:
            etag = r.header("etag")
            state = r.json()["state"]
            if state == "succeeded":
                return time.monotonic() - t0, r.json()
            if state in ("failed", "canceled"):
                sys.exit(f"bench: job {jid} ended {state}: {r.json()}")
        elif r.status != 304:
            sys.exit(f"bench: GET job: {r!r}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", help="an existing build folder (default: build/release)")
    ap.add_argument("--jobs", type=int, default=10000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--duration", type=int, default=15)
    ap.add_argument("--out", default=os.path.join(RESULTS, "service.md"))
    args = ap.parse_args()
    if not shutil.which("wrk"):
        sys.exit("bench/service.py: wrk not installed (Debian package wrk)")
    build = os.path.abspath(args.build) if args.build else os.path.dirname(release_binary())
    daemon.EXE = os.path.join(build, "bvhoptd")
    daemon.SRC = ROOT
    cli = os.path.join(build, "bvhopt")
    build_type = "?"
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            build_type = re.search(r"^CMAKE_BUILD_TYPE:STRING=(.*)$", f.read(), re.M).group(1)
    except (OSError, AttributeError):
        pass
    when = machine()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    if dirty:
        when += " (working tree with uncommitted changes)"
    load_before = open("/proc/loadavg").read().split()[:3]
    lines = []

    # 1 + 2: submissions and latency, jobs kept queued
    load_args = ["--max-queue", "0", "--max-connections", "1024", "--per-ip", "1024"]
    d = daemon.Daemon(workers=0, extra_args=load_args)
    mode = "--workers 0"
    try:
        d.start()
    except AssertionError as e:
        # a daemon that refuses --workers 0: one worker kept busy by a long job instead
        print(f"bench: --workers 0 refused ({str(e)[-120:]!r}); using --workers 1 and a "
              "blocking job", file=sys.stderr)
        d.close()
        d = daemon.Daemon(workers=1, extra_args=load_args)
        d.start()
        d.submit({"scene": "a_flat_mesh2_shadows", "render": {"width": 32, "height": 24},
                  "bvh": {"converge": 0}, "limits": {"time_limit": 3600, "wall_seconds": 4000}})
        mode = ("--workers 1 (the daemon refused --workers 0), with one job optimizing for "
                "the whole run on one core so that the others stay queued")
    try:
        seq_s, ids = submit_sequential(d.port, 1000, 1)
        conc_s, ids2 = submit_concurrent(d.port, 1000, 100001)
        rest = max(0, args.jobs - 2000)
        rest_s, ids3 = submit_concurrent(d.port, rest, 200001) if rest else (0.0, [])
        all_ids = ids + ids2 + ids3
        assert len(set(all_ids)) == len(all_ids), "duplicate ids"
        r = d.get("/metrics")
        queued = re.search(r'^bvhoptd_jobs\{state="queued"\} ([0-9.e+]+)$',
                           r.body.decode(), re.M)
        n_queued = int(float(queued.group(1))) if queued else None
        mid = all_ids[len(all_ids) // 2]
        base = f"http://127.0.0.1:{d.port}"
        pid = d.proc.pid
        w_job = run_wrk(f"{base}/v1/jobs/{mid}", args.duration, pid=pid)
        w_health = run_wrk(f"{base}/healthz", args.duration, pid=pid)
        w_list = run_wrk(f"{base}/v1/jobs?limit=100", args.duration, pid=pid)
        w_job10 = run_wrk(f"{base}/v1/jobs/{mid}", args.duration, connections=10, pid=pid)
        rss_kb = None
        with open(f"/proc/{d.proc.pid}/status") as f:
            m = re.search(r"^VmRSS:\s+([0-9]+) kB", f.read(), re.M)
            rss_kb = int(m.group(1)) if m else None
    finally:
        d.stop()
        d.close()

    # 3: overhead on a small job
    over = []
    with tempfile.TemporaryDirectory() as tmp:
        d = daemon.Daemon(workers=1)
        d.start()
        try:
            for label, spec, cli_args in OVERHEAD_JOBS:
                end_to_end(d, spec)  # warm-up (image module loaded, caches)
                e2e, totals, stored = [], [], []
                for _ in range(args.runs):
                    dt, job = end_to_end(d, spec)
                    rep = d.get(f"/v1/jobs/{job['id']}/report").json()
                    e2e.append(dt)
                    totals.append(rep["total_seconds"])
                    # created_at -> updated_at (succeeded), as the store recorded them
                    stored.append((job["updated_at"] - job["created_at"]) / 1000.0)
                cli_wall = []
                for _ in range(args.runs):
                    scene = os.path.join(ROOT, "scenes", "files", cli_args[0] + ".pov")
                    argv = [cli, "render", scene, "-o", os.path.join(tmp, "o.exr")] + cli_args[1:]
                    t0 = time.monotonic()
                    subprocess.run(argv, check=True, capture_output=True)
                    cli_wall.append(time.monotonic() - t0)
                med = statistics.median
                over.append({"label": label, "spec": spec, "cli": argv, "e2e": med(e2e),
                             "total": med(totals), "cli_wall": med(cli_wall),
                             # medians of the per-run differences and ratios
                             "overhead_s": med([a - b for a, b in zip(e2e, totals)]),
                             "overhead_pct": med([100.0 * (a - b) / a
                                                  for a, b in zip(e2e, totals)]),
                             "inside_s": med([s - b for s, b in zip(stored, totals)]),
                             "http_s": med([a - s for a, s in zip(e2e, stored)]),
                             "e2e_all": e2e, "total_all": totals})
        finally:
            d.stop()
            d.close()

    # report
    def ms(v):
        return f"{v:.2f}"

    load_after = open("/proc/loadavg").read().split()[:3]
    lines += ["# bvhoptd load benchmark", "",
              f"Machine: {when}. Build: `{build}` ({build_type}); "
              f"`nproc` = {os.cpu_count()}. Load average (1, 5, 15 min) before the run: "
              f"{', '.join(load_before)}; after: {', '.join(load_after)} (other work shared "
              "the machine when these are above ~1).", "",
              f"Command: `python3 bench/service.py"
              f"{' --build ' + args.build if args.build else ''} --jobs {args.jobs} "
              f"--runs {args.runs} --duration {args.duration}`. The load client (Python, "
              "wrk) runs on the same 2 cores as the daemon.", "",
              "## Submissions", "",
              f"`bvhoptd --listen 127.0.0.1:0 --data TMP {mode.split(' (')[0]} "
              f"{' '.join(load_args)} --scenes scenes/files`; mode: {mode}. Jobs stay queued. "
              "Each job is "
              f"`POST /v1/jobs` with `{json.dumps(dict(SMALL, bvh={'seed': 1}))}` "
              "(distinct seeds).", "",
              "| what | jobs | seconds | jobs/s | target |", "|---|---:|---:|---:|---|",
              f"| sequential, new connection per POST | 1,000 | {seq_s:.2f} | {1000 / seq_s:.0f} "
              f"| 1,000 in <= 10 s: {'met' if seq_s <= 10 else 'NOT met'} |",
              f"| 8 threads, keep-alive | 1,000 | {conc_s:.2f} | {1000 / conc_s:.0f} "
              f"| {'met' if conc_s <= 10 else 'NOT met'} |"]
    if rest:
        lines.append(f"| 8 threads, keep-alive (the rest) | {rest:,} | {rest_s:.2f} | "
                     f"{rest / rest_s:.0f} | |")
    lines += ["", f"Queued afterwards (`bvhoptd_jobs{{state=\"queued\"}}` from /metrics): "
              f"{n_queued:,}" if n_queued is not None else "", ""]
    lines += ["## GET latency under load", "",
              f"With the {len(all_ids):,} queued jobs stored; daemon RSS after the runs: "
              f"{rss_kb / 1024:.0f} MiB." if rss_kb else "", "",
              "| URL | command | requests | req/s | p50 ms | p75 ms | p90 ms | p99 ms | "
              "non-2xx | socket errors | daemon CPU µs/req (user + system) | "
              "wrk CPU µs/req |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|"]
    for name, w in (("/v1/jobs/{id}", w_job), ("/healthz", w_health),
                    ("/v1/jobs?limit=100", w_list), ("/v1/jobs/{id}", w_job10)):
        cmd = " ".join(w["argv"][:-1]) + " URL"
        lines.append(f"| `{name}` | `{cmd}` | {w['requests']:,} | {w['rps']:.0f} | "
                     f"{ms(w['p50'])} | {ms(w['p75'])} | {ms(w['p90'])} | {ms(w['p99'])} | "
                     f"{w['non2xx']} | {w['socket_errors']} | {w['daemon_us']:.1f} "
                     f"({w['daemon_user_us']:.1f} + {w['daemon_sys_us']:.1f}) | "
                     f"{w['wrk_us']:.1f} |")
    lines += ["", f"Target p99 <= 5 ms on `/v1/jobs/{{id}}` at 200 connections: "
              f"{'met' if w_job['p99'] <= 5 else 'NOT met'} ({ms(w_job['p99'])} ms). "
              "wrk keeps all 200 connections busy, so the mean latency is 200 / throughput "
              "(Little's law): even a mean of 5 ms takes 40,000 requests/s, against "
              f"{w_job['rps']:.0f}/s measured on this route and {w_health['rps']:.0f}/s on "
              "`/healthz`, which touches no database, with wrk on the same two cores. "
              "The CPU columns do not depend on the machine's load as much as the rates do: "
              "with the daemon and wrk alone on the two cores, throughput is at most "
              "2 s / (daemon + wrk CPU per request), "
              f"{2e6 / (w_job['daemon_us'] + w_job['wrk_us']):,.0f}/s on this route and "
              f"{2e6 / (w_health['daemon_us'] + w_health['wrk_us']):,.0f}/s on `/healthz` "
              "here. A floor that no change in the daemon's own code can lower: its system "
              f"time on `/healthz` ({w_health['daemon_sys_us']:.1f} µs/req: the kernel's "
              "receive, send and epoll for one request on loopback) plus wrk's CPU bound the "
              f"throughput at {2e6 / (w_health['daemon_sys_us'] + w_health['wrk_us']):,.0f}/s "
              "even with no user-space work in the daemon at all, a mean latency of "
              f"{200e3 / (2e6 / (w_health['daemon_sys_us'] + w_health['wrk_us'])):.2f} ms at "
              "200 connections, and with the p99 / mean ratio measured on this route "
              f"({w_job['p99'] / w_job['mean_ms']:.2f}) a p99 of about "
              f"{w_job['p99'] / w_job['mean_ms'] * 200e3 / (2e6 / (w_health['daemon_sys_us'] + w_health['wrk_us'])):.1f} ms. "
              "The target needs the load client on cores of its own.", ""]
    lines += ["## Service overhead on a small job", "",
              f"`bvhoptd --workers 1`; each job submitted {args.runs} times after one "
              "warm-up; medians (of the per-run differences for the overhead columns). "
              "End-to-end: from sending the POST until a long-poll "
              "(`?wait=30` with `If-None-Match`) answers `succeeded`. `total_seconds`: the "
              "pipeline's own time in the report. Overhead = end-to-end - total_seconds "
              "(HTTP, queueing, claim, store updates, wake-up). `bvhopt render`: the same "
              "settings through the command line (a new process each time, which also loads "
              "the image module).", "",
              "| job | end-to-end s | report total_seconds | overhead ms | overhead % | "
              "of which in the daemon ms | of which HTTP ms | `bvhopt render` wall s |",
              "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for o in over:
        lines.append(f"| {o['label']} | {o['e2e']:.4f} | {o['total']:.4f} | "
                     f"{1000 * o['overhead_s']:.1f} | {o['overhead_pct']:.1f} | "
                     f"{1000 * o['inside_s']:.1f} | {1000 * o['http_s']:.1f} | "
                     f"{o['cli_wall']:.3f} |")
    lines += ["", "In the daemon: the store's updated_at - created_at (ms clock) minus "
              "total_seconds, i.e. waiting for the claim, progress and artifact records, "
              "the final state change. HTTP: the rest (the POST round trip and the long-poll "
              "wake-up after the last change)."]
    lines += ["", "Runs (end-to-end / total_seconds, s):", ""]
    for o in over:
        pairs = ", ".join(f"{a:.4f}/{b:.4f}" for a, b in zip(o["e2e_all"], o["total_all"]))
        lines.append(f"- {o['label']}: {pairs}")
    lines += ["", "## Raw wrk output (`/v1/jobs/{id}`)", "", "```", w_job["raw"].rstrip(),
              "```", ""]
    text = "\n".join(lines)
    with open(args.out, "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
