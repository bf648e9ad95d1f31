#!/usr/bin/env python3
"""bvhoptd load benchmark: submission throughput with --sync full and --sync normal, GET
latency under load (wrk), and the service's overhead on a small job. Writes
bench/results/service.md.

The daemon runs on one CPU (`taskset -c A`) and every client, wrk and the Python
submitters alike, on another (`taskset -c B`, and this process pins itself to B), so that
the numbers are the daemon's and not the client's. A and B are the first two CPUs of this
process's affinity; with fewer than two, nothing is pinned (a note is printed and written).

1. Submissions: bvhoptd --workers 0 (jobs stay queued), no queue cap, a fresh data folder
   per measurement. --jobs small JSON submissions sequentially (a new connection each, as
   curl would), then --jobs more from 8 threads on keep-alive connections. Done with
   `--sync full` and `--sync normal` in every one of --repeat rounds, the order of the two
   alternating from round to round; medians. FULL's cost per submission is
   1/rate_full - 1/rate_normal. The file system of the data folder (df -T) and the time of
   a 4 KiB append + fdatasync on it are written down, since that is what FULL adds.
2. Latency: a daemon (--sync full, the default) holding --stored jobs; `wrk -c{10,50,200}
   --latency` (keep-alive) for --duration s on GET /v1/jobs/<id> (a job in the middle of
   the table), /healthz and GET /v1/jobs?limit=100; requests/s, p50 and p99 are medians of
   --repeat runs, the runs interleaved. CPU time of the daemon and of wrk, and how busy
   each of the two CPUs was (/proc/stat), are recorded per run. Target: p99 <= 5 ms on the
   job resource.
3. Overhead (skipped with --skip-overhead): a fresh bvhoptd with one worker runs the same
   small job --runs times (median); end-to-end time (POST until a long-poll sees
   `succeeded`) against the job's own `total_seconds` from its report, and the
   `bvhopt render` command's wall time for the same settings (on the daemon's CPU).
   Target: overhead <= 5% of a small job's time.

With --backends sqlite,postgresql, parts 1-3 are not run; instead the job store's back
ends are compared (submissions, claims, small jobs on 1-3 daemons sharing one PostgreSQL
queue; see bench/service_backends.py), written to bench/results/service_backends.md.

Usage: python3 bench/service.py [--build DIR] [--jobs N] [--stored N] [--repeat N]
                                [--duration S] [--runs N] [--skip-overhead]
                                [--data-root DIR] [--out FILE]
       python3 bench/service.py --backends sqlite,postgresql [--build DIR] [--repeat N]
                                [--backend-jobs N] [--small-jobs N] [--data-root DIR]
                                [--backends-out FILE]"""
import argparse
import http.client
import json
import os
import re
import resource
import shlex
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
CONNECTIONS = (10, 50, 200)
SUBMIT_THREADS = 8
LOAD_ARGS = ["--max-queue", "0", "--max-connections", "1024", "--per-ip", "1024"]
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
med = statistics.median


# -- pinning and the daemon -------------------------------------------------------------

class Pinning:
    """Which CPU the daemon gets and which the clients get (None: not pinned)."""

    def __init__(self):
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) >= 2:
            self.daemon_cpu, self.client_cpu = cpus[0], cpus[1]
            self.note = None
        else:
            self.daemon_cpu = self.client_cpu = None
            self.note = (f"only {len(cpus)} CPU(s) in this process's affinity "
                         f"({cpus}): daemon and clients are NOT pinned and share it")
            print(f"bench/service.py: note: {self.note}", file=sys.stderr)

    @property
    def on(self):
        return self.daemon_cpu is not None

    def pin_self(self):
        """This process (and so the submission threads and every child it starts) on the
        client CPU. Called before any thread is started."""
        if self.on:
            os.sched_setaffinity(0, {self.client_cpu})

    def daemon_prefix(self):
        return ["taskset", "-c", str(self.daemon_cpu)] if self.on else []

    def client_prefix(self):
        return ["taskset", "-c", str(self.client_cpu)] if self.on else []

    def wrk_threads(self):
        return 1 if self.on else min(2, os.cpu_count() or 1)


def make_daemon(exe, pin, workers, extra_args=(), data_root=None):
    """A daemon.Daemon running `taskset -c A bvhoptd ...` (taskset execs, so the pid is
    bvhoptd's). data_root: where its data folder goes (default: the system temp dir)."""
    data_dir = tempfile.mkdtemp(prefix="bvhoptd-bench-", dir=data_root) if data_root else None
    daemon.EXE = shutil.which("taskset") if pin.on else exe
    d = daemon.Daemon(workers=workers, extra_args=extra_args, data_dir=data_dir)
    d.bench_data_root = data_dir
    if pin.on:
        d.args[:0] = ["-c", str(pin.daemon_cpu), exe]
    return d


def close_daemon(d):
    try:
        d.stop()
    finally:
        d.close()
        if d.bench_data_root:
            shutil.rmtree(d.bench_data_root, ignore_errors=True)


def cpus_allowed(pid):
    with open(f"/proc/{pid}/status") as f:
        m = re.search(r"^Cpus_allowed_list:\s+(\S+)", f.read(), re.M)
    return m.group(1) if m else "?"


def cpu_seconds(pid):
    """(user, system) CPU seconds of a process so far (all its threads)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    tck = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tck, int(fields[12]) / tck


def cpu_ticks():
    """{cpu index: (busy ticks, total ticks)} from /proc/stat (busy: not idle or iowait)."""
    out = {}
    with open("/proc/stat") as f:
        for line in f:
            m = re.match(r"cpu([0-9]+)\s+(.*)", line)
            if m:
                v = [int(x) for x in m.group(2).split()]
                total = sum(v[:8])
                out[int(m.group(1))] = (total - v[3] - v[4], total)
    return out


def loadavg():
    with open("/proc/loadavg") as f:
        return [float(x) for x in f.read().split()[:3]]


def data_fs(path):
    """'ext4 on /dev/vda, mounted at /' for the file system holding path."""
    p = subprocess.run(["df", "-T", path], capture_output=True, text=True)
    rows = p.stdout.strip().splitlines()
    if p.returncode != 0 or len(rows) < 2:
        return "unknown (df -T failed)"
    f = rows[-1].split()
    return f"{f[1]} on {f[0]}, mounted at {f[-1]}"


def fdatasync_ms(root, n=200):
    """Median ms of a 4 KiB append + fdatasync in a fresh file under root: roughly what
    one synchronous=FULL commit adds in WAL mode (SQLite syncs the log once per commit)."""
    d = tempfile.mkdtemp(prefix="bvhoptd-fsync-", dir=root)
    try:
        fd = os.open(os.path.join(d, "probe"), os.O_WRONLY | os.O_CREAT | os.O_APPEND)
        buf = b"\0" * 4096
        times = []
        for _ in range(n):
            t0 = time.perf_counter()
            os.write(fd, buf)
            os.fdatasync(fd)
            times.append(time.perf_counter() - t0)
        os.close(fd)
        return 1000 * med(times)
    finally:
        shutil.rmtree(d, ignore_errors=True)


# -- submissions ------------------------------------------------------------------------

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


def submit_concurrent(port, n, seed0, threads=SUBMIT_THREADS):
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


def queued_count(d):
    r = d.get("/metrics")
    m = re.search(r'^bvhoptd_jobs\{state="queued"\} ([0-9.e+]+)$', r.body.decode(), re.M)
    return int(float(m.group(1))) if m else None


def with_cpu(pid, fn, *a):
    """fn(*a), and the CPU seconds the daemon (pid) and this process (the client, all its
    threads) used meanwhile."""
    d0, c0 = sum(cpu_seconds(pid)), resource.getrusage(resource.RUSAGE_SELF)
    r = fn(*a)
    d1, c1 = sum(cpu_seconds(pid)), resource.getrusage(resource.RUSAGE_SELF)
    return r, (d1 - d0, (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime))


def bench_submissions(exe, pin, args):
    """{mode: {"seq": [jobs/s per round], "conc": [...]}}, and the order of each round."""
    rates = {m: {"seq": [], "conc": []} for m in ("full", "normal")}
    cpu = {m: {"seq": [], "conc": []} for m in ("full", "normal")}
    orders = []
    seed = 1
    for rnd in range(args.repeat):
        order = ("full", "normal") if rnd % 2 == 0 else ("normal", "full")
        orders.append(order)
        for mode in order:
            d = make_daemon(exe, pin, 0, LOAD_ARGS + ["--sync", mode], args.data_root)
            try:
                d.start()
                pid = d.proc.pid
                (seq_s, ids), cpu_seq = with_cpu(pid, submit_sequential, d.port, args.jobs,
                                                 seed)
                (conc_s, ids2), cpu_conc = with_cpu(pid, submit_concurrent, d.port,
                                                    args.jobs, seed + args.jobs)
                seed += 2 * args.jobs
                n = queued_count(d)
                if len(set(ids + ids2)) != 2 * args.jobs or n != 2 * args.jobs:
                    sys.exit(f"bench: --sync {mode}: {len(set(ids + ids2))} distinct ids, "
                             f"{n} queued, {2 * args.jobs} submitted")
            finally:
                close_daemon(d)
            rates[mode]["seq"].append(args.jobs / seq_s)
            rates[mode]["conc"].append(args.jobs / conc_s)
            for key, (dt, dcpu, ccpu) in (("seq", (seq_s,) + cpu_seq),
                                          ("conc", (conc_s,) + cpu_conc)):
                cpu[mode][key].append({"daemon_us": 1e6 * dcpu / args.jobs,
                                       "daemon_pct": 100 * dcpu / dt,
                                       "client_us": 1e6 * ccpu / args.jobs,
                                       "client_pct": 100 * ccpu / dt})
            print(f"bench: round {rnd + 1} --sync {mode}: sequential "
                  f"{args.jobs / seq_s:.0f}/s, {SUBMIT_THREADS} threads "
                  f"{args.jobs / conc_s:.0f}/s", file=sys.stderr, flush=True)
    return rates, cpu, orders


# -- wrk --------------------------------------------------------------------------------

UNIT = {"us": 1e-3, "ms": 1.0, "s": 1e3, "m": 6e4, "h": 3.6e6}


def to_ms(text):
    m = re.match(r"([0-9.]+)(us|ms|s|m|h)$", text)
    return float(m.group(1)) * UNIT[m.group(2)]


def run_wrk(pin, url, duration, connections, pid):
    """wrk's numbers (keep-alive, --latency), the daemon's and wrk's CPU time per request,
    and how busy the daemon's and the client's CPUs were in total (/proc/stat)."""
    argv = pin.client_prefix() + ["wrk", f"-t{min(pin.wrk_threads(), connections)}",
                                  f"-c{connections}", f"-d{duration}s", "--latency", url]
    d0 = cpu_seconds(pid)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    s0 = cpu_ticks()
    p = subprocess.run(argv, capture_output=True, text=True, timeout=duration + 60)
    s1 = cpu_ticks()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    d1 = cpu_seconds(pid)
    if p.returncode != 0:
        sys.exit(f"bench: {' '.join(argv)} failed: {p.stderr}")
    out = p.stdout
    lat = dict(re.findall(r"^\s+(50|75|90|99)%\s+(\S+)\s*$", out, re.M))
    total = re.search(r"^\s+([0-9]+) requests in ([0-9.]+[a-z]+),", out, re.M)
    rps = re.search(r"Requests/sec:\s+([0-9.]+)", out)
    if len(lat) != 4 or not total or not rps:
        sys.exit(f"bench: cannot read the output of {' '.join(argv)}:\n{out}")
    non2xx = re.search(r"Non-2xx or 3xx responses:\s+([0-9]+)", out)
    sock = re.search(r"Socket errors:(.*)$", out, re.M)
    n_req = max(1, int(total.group(1)))
    elapsed = to_ms(total.group(2)) / 1000.0
    wrk_cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)

    def busy(cpu):
        if cpu is None or cpu not in s0:
            return None
        b, t = (s1[cpu][0] - s0[cpu][0]), (s1[cpu][1] - s0[cpu][1])
        return 100.0 * b / t if t else None

    return {"argv": argv, "connections": connections,
            "p50": to_ms(lat["50"]), "p90": to_ms(lat["90"]), "p99": to_ms(lat["99"]),
            "mean_ms": to_ms(re.search(r"^\s+Latency\s+(\S+)", out, re.M).group(1)),
            "rps": float(rps.group(1)), "requests": n_req, "elapsed": elapsed,
            "non2xx": int(non2xx.group(1)) if non2xx else 0,
            "socket_errors": sock.group(1).strip() if sock else "none",
            "daemon_us": 1e6 * (sum(d1) - sum(d0)) / n_req,
            "daemon_pct": 100.0 * (sum(d1) - sum(d0)) / elapsed,
            "wrk_us": 1e6 * wrk_cpu / n_req, "wrk_pct": 100.0 * wrk_cpu / elapsed,
            "daemon_cpu_busy": busy(pin.daemon_cpu), "client_cpu_busy": busy(pin.client_cpu),
            "load1": loadavg()[0], "raw": out}


def bench_latency(exe, pin, args):
    d = make_daemon(exe, pin, 0, LOAD_ARGS, args.data_root)
    try:
        d.start()
        allowed = cpus_allowed(d.proc.pid)
        ids = []
        while len(ids) < args.stored:
            _, more = submit_concurrent(d.port, min(5000, args.stored - len(ids)),
                                        10_000_000 + len(ids))
            ids += more
        n_queued = queued_count(d)
        mid = ids[len(ids) // 2]
        base = f"http://127.0.0.1:{d.port}"
        urls = [("/v1/jobs/{id}", f"{base}/v1/jobs/{mid}"), ("/healthz", f"{base}/healthz"),
                ("/v1/jobs?limit=100", f"{base}/v1/jobs?limit=100")]
        pid = d.proc.pid
        for _, url in urls:  # warm-up: caches, pages of the database, thread stacks
            run_wrk(pin, url, 1, 50, pid)
        runs = {(name, c): [] for name, _ in urls for c in CONNECTIONS}
        for rep in range(args.repeat):
            for name, url in urls:
                for c in CONNECTIONS:
                    w = run_wrk(pin, url, args.duration, c, pid)
                    runs[(name, c)].append(w)
                    print(f"bench: wrk {rep + 1}/{args.repeat} {name} -c{c}: "
                          f"{w['rps']:.0f}/s p50 {w['p50']:.2f} p99 {w['p99']:.2f} ms",
                          file=sys.stderr, flush=True)
        with open(f"/proc/{pid}/status") as f:
            m = re.search(r"^VmRSS:\s+([0-9]+) kB", f.read(), re.M)
        rss_kb = int(m.group(1)) if m else None
    finally:
        close_daemon(d)
    return {"urls": [n for n, _ in urls], "runs": runs, "n_queued": n_queued,
            "n_stored": len(ids), "rss_kb": rss_kb, "allowed": allowed}


# -- overhead ---------------------------------------------------------------------------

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


def bench_overhead(exe, cli, pin, args):
    over = []
    with tempfile.TemporaryDirectory() as tmp:
        d = make_daemon(exe, pin, 1, (), args.data_root)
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
                scene = os.path.join(ROOT, "scenes", "files", cli_args[0] + ".pov")
                argv = pin.daemon_prefix() + [cli, "render", scene, "-o",
                                              os.path.join(tmp, "o.exr")] + cli_args[1:]
                for _ in range(args.runs):
                    t0 = time.monotonic()
                    subprocess.run(argv, check=True, capture_output=True)
                    cli_wall.append(time.monotonic() - t0)
                over.append({"label": label, "e2e": med(e2e), "total": med(totals),
                             "cli_wall": med(cli_wall),
                             # medians of the per-run differences and ratios
                             "overhead_s": med([a - b for a, b in zip(e2e, totals)]),
                             "overhead_pct": med([100.0 * (a - b) / a
                                                  for a, b in zip(e2e, totals)]),
                             "inside_s": med([s - b for s, b in zip(stored, totals)]),
                             "http_s": med([a - s for a, s in zip(e2e, stored)]),
                             "e2e_all": e2e, "total_all": totals})
        finally:
            close_daemon(d)
    return over


# -- report -----------------------------------------------------------------------------

def pct(v):
    return "?" if v is None else f"{v:.0f}%"


def report(args, ctx, subs, orders, lat, over):
    """The Markdown text of bench/results/service.md."""
    pin = ctx["pin"]
    L = []
    lb, la = ctx["load_before"], ctx["load_after"]
    L += ["# bvhoptd load benchmark", "",
          f"Machine: {ctx['machine']}. Build: `{ctx['build']}` ({ctx['build_type']}).", "",
          f"Command (from the repository root): `{ctx['command']}`; "
          f"{ctx['seconds'] / 60:.1f} min.", "",
          f"Load average (1, 5, 15 min) just before the run: "
          f"{', '.join(f'{x:.2f}' for x in lb)}; after: "
          f"{', '.join(f'{x:.2f}' for x in la)}. The benchmark itself keeps about two "
          "threads runnable while wrk runs, so the load during the run says little about "
          "other work; the per-run CPU busy figures below do (what a CPU did beyond the "
          "daemon's or wrk's own share is other processes and interrupts).", ""]
    if pin.on:
        L += [f"Pinning: the daemon runs as `taskset -c {pin.daemon_cpu} bvhoptd ...` (its "
              f"`Cpus_allowed_list` read back: {lat['allowed'] if lat else '?'}); wrk as "
              f"`taskset -c {pin.client_cpu} wrk ...`, and the Python submission clients "
              f"in this process, pinned with `os.sched_setaffinity(0, {{{pin.client_cpu}}})`"
              f". Each side has one CPU; other work on the machine is not kept off "
              "either.", ""]
    else:
        L += [f"Pinning: NONE ({pin.note}).", ""]

    # submissions
    L += ["## Submissions: `--sync full` against `--sync normal`", "",
          f"`bvhoptd --listen 127.0.0.1:0 --data DIR --workers 0 {' '.join(LOAD_ARGS)} "
          "--scenes scenes/files --sync full|normal`, a fresh data folder for each "
          f"measurement, in {ctx['fs']}. Each round starts one daemon per mode; the "
          f"order alternates ({'; '.join(' then '.join(o) for o in orders)}). Per daemon: "
          f"{args.jobs:,} `POST /v1/jobs` sequentially, a new connection each, then "
          f"{args.jobs:,} from {SUBMIT_THREADS} threads on keep-alive connections; each "
          f"job `{json.dumps(dict(SMALL, bvh={'seed': 1}))}` (distinct seeds). Jobs "
          f"stay queued (checked on /metrics). Medians of {args.repeat} rounds; all "
          "rounds in brackets.", "",
          "| pattern | `--sync full` jobs/s | `--sync normal` jobs/s | full / normal | "
          "FULL's cost per submission ms (1/full - 1/normal) |",
          "|---|---:|---:|---:|---:|"]
    costs = {}
    for key, label in (("seq", "sequential, new connection per POST"),
                       ("conc", f"{SUBMIT_THREADS} threads, keep-alive")):
        f, n = med(subs["full"][key]), med(subs["normal"][key])
        costs[key] = 1000 * (1 / f - 1 / n)
        L.append(f"| {label} | {f:.0f} [{', '.join(f'{x:.0f}' for x in subs['full'][key])}]"
                 f" | {n:.0f} [{', '.join(f'{x:.0f}' for x in subs['normal'][key])}] | "
                 f"{f / n:.2f} | {costs[key]:.3f} |")
    L += ["", "CPU per submission (medians over the rounds): the daemon's CPU time and the "
          "share of its CPU it used, and the same for the Python client (this process, "
          "all threads, on the client CPU).", "",
          "| pattern | `--sync` | daemon µs/job | daemon CPU used | client µs/job | "
          "client CPU used |", "|---|---|---:|---:|---:|---:|"]
    for key, label in (("seq", "sequential"), ("conc", f"{SUBMIT_THREADS} threads")):
        for mode in ("full", "normal"):
            c = ctx["subs_cpu"][mode][key]
            L.append(f"| {label} | {mode} | {med([x['daemon_us'] for x in c]):.0f} | "
                     f"{med([x['daemon_pct'] for x in c]):.0f}% | "
                     f"{med([x['client_us'] for x in c]):.0f} | "
                     f"{med([x['client_pct'] for x in c]):.0f}% |")
    fs_ms = ctx["fsync_ms"]
    seq_full = med(subs["full"]["seq"])
    L += ["", f"A 4 KiB append + `fdatasync` on the same file system, timed from Python: "
          f"{fs_ms:.3f} ms (median of 200). Target 1,000 accepted in <= 10 s: "
          f"{1000 / seq_full:.2f} s sequentially with `--sync full`, "
          f"{'met' if 1000 / seq_full <= 10 else 'NOT met'}.", ""]

    # latency
    if lat:
        L += ["## GET latency under load", "",
              f"One daemon (`--workers 0 {' '.join(LOAD_ARGS)}`, `--sync full`) holding "
              f"{lat['n_stored']:,} queued jobs ({lat['n_queued']:,} on /metrics); RSS "
              f"after the runs {lat['rss_kb'] / 1024:.0f} MiB. `wrk -t{pin.wrk_threads()} "
              f"-cN -d{args.duration}s --latency URL` (keep-alive; -t is at most N), "
              f"after a 1 s warm-up per URL; {args.repeat} runs of each, interleaved; "
              "medians of requests/s, p50 and p99 over the runs (min-max of requests/s "
              "in brackets). CPU columns are medians too: the daemon's and wrk's CPU time "
              "per request, and for the daemon's and the client's CPU, the share the "
              "process used / the share the CPU was busy in total.", "",
              "| URL | connections | requests/s | p50 ms | p99 ms | daemon µs/req | "
              f"daemon CPU ({pin.daemon_cpu}): daemon / all | wrk µs/req | client CPU "
              f"({pin.client_cpu}): wrk / all | non-2xx, socket errors |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
        for name in lat["urls"]:
            for c in CONNECTIONS:
                ws = lat["runs"][(name, c)]

                def m(k, ws=ws):
                    vals = [w[k] for w in ws if w[k] is not None]
                    return med(vals) if vals else None
                errs = sum(w["non2xx"] for w in ws)
                sock = "; ".join(sorted({w["socket_errors"] for w in ws}))
                L.append(f"| `{name}` | {c} | {m('rps'):,.0f} [{min(w['rps'] for w in ws):,.0f}"
                         f"-{max(w['rps'] for w in ws):,.0f}] | {m('p50'):.2f} | "
                         f"{m('p99'):.2f} | {m('daemon_us'):.1f} | {pct(m('daemon_pct'))} / "
                         f"{pct(m('daemon_cpu_busy'))} | {m('wrk_us'):.1f} | "
                         f"{pct(m('wrk_pct'))} / {pct(m('client_cpu_busy'))} | {errs}, "
                         f"{sock} |")
        L += ["", "All runs (requests/s, p50 ms, p99 ms):", ""]
        for name in lat["urls"]:
            for c in CONNECTIONS:
                ws = lat["runs"][(name, c)]
                L.append(f"- `{name}` -c{c}: " + "; ".join(
                    f"{w['rps']:.0f}, {w['p50']:.2f}, {w['p99']:.2f}" for w in ws))
        L.append("")

    # overhead
    if over:
        L += ["## Service overhead on a small job", "",
              f"`bvhoptd --workers 1` (pinned like the rest); each job submitted "
              f"{args.runs} times after one warm-up; medians (of the per-run differences "
              "for the overhead columns). End-to-end: from sending the POST until a "
              "long-poll (`?wait=30` with `If-None-Match`) answers `succeeded`. "
              "`total_seconds`: the pipeline's own time in the report. Overhead = "
              "end-to-end - total_seconds (HTTP, queueing, claim, store updates, wake-up). "
              "`bvhopt render`: the same settings through the command line on the daemon's "
              "CPU (a new process each time, which also loads the image module).", "",
              "| job | end-to-end s | report total_seconds | overhead ms | overhead % | "
              "of which in the daemon ms | of which HTTP ms | `bvhopt render` wall s |",
              "|---|---:|---:|---:|---:|---:|---:|---:|"]
        for o in over:
            L.append(f"| {o['label']} | {o['e2e']:.4f} | {o['total']:.4f} | "
                     f"{1000 * o['overhead_s']:.1f} | {o['overhead_pct']:.1f} | "
                     f"{1000 * o['inside_s']:.1f} | {1000 * o['http_s']:.1f} | "
                     f"{o['cli_wall']:.3f} |")
        L += ["", "In the daemon: the store's updated_at - created_at (ms clock) minus "
              "total_seconds, i.e. waiting for the claim, progress and artifact records, "
              "the final state change. HTTP: the rest (the POST round trip and the "
              "long-poll wake-up after the last change).", "",
              "Runs (end-to-end / total_seconds, s):", ""]
        for o in over:
            pairs = ", ".join(f"{a:.4f}/{b:.4f}" for a, b in zip(o["e2e_all"], o["total_all"]))
            L.append(f"- {o['label']}: {pairs}")
        L.append("")

    L += ["## What the numbers say", ""] + interpretation(args, ctx, subs, costs, lat, over)
    if lat:
        w = lat["runs"][("/v1/jobs/{id}", CONNECTIONS[-1])][0]
        L += ["", f"## Raw wrk output (`/v1/jobs/{{id}}`, -c{CONNECTIONS[-1]}, first run)",
              "", "```", w["raw"].rstrip(), "```"]
    return "\n".join(L) + "\n"


def interpretation(args, ctx, subs, costs, lat, over):
    """Sentences computed from the measurements only."""
    out = []
    pin = ctx["pin"]
    if lat:
        job = {c: lat["runs"][("/v1/jobs/{id}", c)] for c in CONNECTIONS}
        top = job[CONNECTIONS[-1]]
        rps, p50, p99 = (med([w[k] for w in top]) for k in ("rps", "p50", "p99"))
        dpct, wpct = med([w["daemon_pct"] for w in top]), med([w["wrk_pct"] for w in top])
        s = (f"- Job resource at {CONNECTIONS[-1]} connections: {rps:,.0f} requests/s, "
             f"p50 {p50:.2f} ms, p99 {p99:.2f} ms; the target p99 <= 5 ms is "
             f"{'met' if p99 <= 5 else 'NOT met'}. ")
        if pin.on:
            dus, wus = med([w["daemon_us"] for w in top]), med([w["wrk_us"] for w in top])
            s += (f"The daemon used {dpct:.0f}% of its CPU and wrk {wpct:.0f}% of its own; "
                  f"per request the daemon needs {dus:.1f} µs of CPU and wrk {wus:.1f} µs, "
                  f"so one CPU serves at most about {1e6 / dus:,.0f} requests/s and drives "
                  f"at most about {1e6 / wus:,.0f}. ")
            if dus > wus:
                s += (f"The daemon is the tighter bound (wrk could drive "
                      f"{100 * (dus / wus - 1):.0f}% more): these rates measure the daemon.")
            else:
                s += ("wrk is the tighter bound: these rates are limited by the client, not "
                      "the daemon.")
            if dpct < 90:
                s += (" The daemon did not fill its CPU (other work took the rest, see the "
                      "table), so the rate is below that bound.")
        out.append(s)
        little = [f"{c}: {1000 * c / med([w['rps'] for w in job[c]]):.2f} ms "
                  f"(p50 {med([w['p50'] for w in job[c]]):.2f})" for c in CONNECTIONS]
        out.append("- wrk is a closed loop (each connection sends its next request when the "
                   "answer arrives), so the mean latency is connections / throughput "
                   "(Little's law): at a given throughput it grows in proportion to the "
                   "connection count. Connections / throughput on the job resource: "
                   + ", ".join(little) + f". A p99 <= 5 ms at {CONNECTIONS[-1]} connections "
                   f"needs a mean below 5 ms, i.e. more than {CONNECTIONS[-1] * 200:,} "
                   "requests/s.")
        h = med([w["rps"] for w in lat["runs"][("/healthz", CONNECTIONS[-1])]])
        lst = med([w["rps"] for w in lat["runs"][("/v1/jobs?limit=100", CONNECTIONS[-1])]])
        hd = med([w["daemon_us"] for w in lat["runs"][("/healthz", CONNECTIONS[-1])]])
        jd = med([w["daemon_us"] for w in top])
        ld = med([w["daemon_us"] for w in lat["runs"][("/v1/jobs?limit=100",
                                                        CONNECTIONS[-1])]])
        full = [f"`{n}` -c{c}" for n in lat["urls"] for c in CONNECTIONS
                if med([w["wrk_pct"] for w in lat["runs"][(n, c)]]) >= 90]
        if full:
            out.append("- wrk's own CPU was full (>= 90%) on " + ", ".join(full)
                       + ": those rates are bounded by the client as much as by the daemon.")
        out.append(f"- Per request the daemon spends {hd:.1f} µs of CPU on `/healthz` (no "
                   f"database), {jd:.1f} µs on the job resource and {ld:.0f} µs on a page "
                   f"of 100 jobs ({h:,.0f}, {rps:,.0f} and {lst:,.0f} requests/s at "
                   f"{CONNECTIONS[-1]} connections).")
    fs, fn = med(subs["full"]["seq"]), med(subs["normal"]["seq"])
    cf, cn = med(subs["full"]["conc"]), med(subs["normal"]["conc"])
    out.append(f"- `synchronous=FULL` costs {costs['seq']:.3f} ms per sequential submission "
               f"({fs:.0f} against {fn:.0f} jobs/s, {100 * (1 - fs / fn):.0f}% fewer) and "
               f"{costs['conc']:.3f} ms per submission with {SUBMIT_THREADS} concurrent "
               f"clients ({cf:.0f} against {cn:.0f} jobs/s), with the data folder in "
               f"{ctx['fs']}, where one 4 KiB append + fdatasync takes "
               f"{ctx['fsync_ms']:.3f} ms. The fsync time depends on the device and its "
               "cache settings, so this cost is this machine's, not a constant.")
    sc = ctx["subs_cpu"]
    for key, label in (("seq", "sequential"), ("conc", f"{SUBMIT_THREADS}-thread")):
        busy = [(who, mode) for mode in ("full", "normal") for who in ("daemon", "client")
                if med([x[who + "_pct"] for x in sc[mode][key]]) >= 90]
        if busy:
            out.append(f"- In the {label} submissions, "
                       + ", ".join(f"the {who}'s CPU was full with --sync {mode}"
                                   for who, mode in busy)
                       + ": there the rate is bounded by that CPU.")
    if over:
        worst = max(over, key=lambda o: o["overhead_pct"])
        out.append(f"- Service overhead on a small job: {1000 * med([o['overhead_s'] for o in over]):.1f} "
                   f"ms (median over the three jobs); the largest share is "
                   f"{worst['overhead_pct']:.1f}% on '{worst['label']}', against a target of "
                   "<= 5% of a small job's time.")
    if max(ctx["load_before"][0], ctx["load_after"][0]) > 1.0:
        out.append(f"- Other work was running (load average {ctx['load_before'][0]:.2f} "
                   f"before, {ctx['load_after'][0]:.2f} after): rates are lower and tails "
                   "longer than on an idle machine; the CPU-per-request columns depend on "
                   "it less.")
    return out


# -- main -------------------------------------------------------------------------------

def find_build(arg):
    """The build folder: --build (relative to the current folder, else to the repository
    root), or build/release configured and built by common.release_binary()."""
    if not arg:
        return os.path.dirname(release_binary())
    for cand in (os.path.abspath(arg), os.path.join(ROOT, arg)):
        if os.access(os.path.join(cand, "bvhoptd"), os.X_OK):
            return cand
    sys.exit(f"bench/service.py: no bvhoptd in {arg} (build it first: cmake --build {arg})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", help="an existing build folder, e.g. build/h7 (default: "
                    "configure and build build/release)")
    ap.add_argument("--jobs", type=int, default=2000,
                    help="submissions per pattern, mode and round (default 2000)")
    ap.add_argument("--stored", type=int, default=10000,
                    help="jobs held by the daemon during the wrk runs (default 10000)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds of submissions and runs of each wrk setting (default 3)")
    ap.add_argument("--duration", type=int, default=10,
                    help="seconds per wrk run (default 10)")
    ap.add_argument("--runs", type=int, default=5, help="runs of each overhead job")
    ap.add_argument("--skip-overhead", action="store_true", help="skip part 3")
    ap.add_argument("--data-root", help="folder for the daemons' data folders (default: "
                    "the system temp folder); its file system decides the fsync cost")
    ap.add_argument("--out", default=os.path.join(RESULTS, "service.md"))
    ap.add_argument("--backends", help="instead of parts 1-3: compare the job store's "
                    "back ends, e.g. sqlite,postgresql (bench/service_backends.py)")
    ap.add_argument("--backend-jobs", type=int, default=1000,
                    help="--backends: submissions per pattern and jobs claimed per run "
                    "(default 1000)")
    ap.add_argument("--small-jobs", type=int, default=200,
                    help="--backends: small jobs per end-to-end run (default 200)")
    ap.add_argument("--backends-out", default=os.path.join(RESULTS, "service_backends.md"))
    args = ap.parse_args()
    if args.backends is not None:
        args.backends = [b.strip() for b in args.backends.split(",") if b.strip()]
        bad = [b for b in args.backends if b not in ("sqlite", "postgresql")]
        if bad or not args.backends:
            sys.exit(f"bench/service.py: --backends takes sqlite and/or postgresql, not {bad}")
    elif not shutil.which("wrk"):
        sys.exit("bench/service.py: wrk not installed (Debian package wrk)")
    t_start = time.monotonic()
    build = find_build(args.build)
    exe, cli = os.path.join(build, "bvhoptd"), os.path.join(build, "bvhopt")
    daemon.SRC = ROOT
    build_type = "?"
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            build_type = re.search(r"^CMAKE_BUILD_TYPE:STRING=(.*)$", f.read(), re.M).group(1)
    except (OSError, AttributeError):
        pass
    if build_type != "Release":
        print(f"bench/service.py: warning: {build} is a {build_type} build", file=sys.stderr)
    pin = Pinning()
    if pin.on and not shutil.which("taskset"):
        sys.exit("bench/service.py: taskset not installed (Debian package util-linux)")
    all_cpus = os.sched_getaffinity(0)
    pin.pin_self()
    when = machine()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"],
                           capture_output=True, text=True).stdout.strip()
    if dirty:
        when += " (working tree with uncommitted changes)"
    root = args.data_root or tempfile.gettempdir()
    ctx = {"pin": pin, "machine": when, "build": os.path.relpath(build, ROOT)
           if build.startswith(ROOT + os.sep) else build, "build_type": build_type,
           "command": "python3 " + shlex.join(sys.argv),
           "load_before": loadavg(), "fs": f"`{root}` ({data_fs(root)})",
           "fsync_ms": fdatasync_ms(root)}
    if args.backends is not None:
        import service_backends  # noqa: E402  (only here: it needs tests/harness)
        ctx.update(t_start=t_start, all_cpus=all_cpus)
        text = service_backends.run(args, exe, build, pin, ctx)
        with open(args.backends_out, "w") as f:
            f.write(text)
        print(text)
        return 0

    subs, subs_cpu, orders = bench_submissions(exe, pin, args)
    lat = bench_latency(exe, pin, args)
    over = None if args.skip_overhead else bench_overhead(exe, cli, pin, args)
    ctx["load_after"] = loadavg()
    ctx["seconds"] = time.monotonic() - t_start
    ctx["subs_cpu"] = subs_cpu
    text = report(args, ctx, subs, orders, lat, over)
    with open(args.out, "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
