"""bench/service.py --backends: the job store's back ends compared (SQLite, PostgreSQL).
Writes bench/results/service_backends.md (--backends-out).

1. Submissions: as part 1 of bench/service.py (a daemon with --workers 0, a fresh queue
   per measurement, --backend-jobs POSTs sequentially on new connections, then as many
   from 8 threads on keep-alive connections, --sync full and normal), once per back end.
   The daemon is pinned to CPU A and the clients to CPU B as there; the PostgreSQL server
   (postmaster and every backend process) is pinned to CPU A too, so that on both back
   ends the store's work shares the daemon's CPU.
2. Claims: bench/store/store_bench (a C driver linking bvhopt_jobs: job_store_claim, then
   job_store_finish_with_artifacts with four artifact records, as a worker ends a job) on
   --backend-jobs queued jobs, with 1 and 4 claiming connections; unpinned.
3. Small jobs end to end: --small-jobs small jobs submitted round-robin through the APIs
   of 1, 2 and 3 daemons (--workers 1 each, one --data folder, --store on one PostgreSQL
   database), from POST of the first until all have succeeded; and for reference one
   daemon with 3 workers on the same queue, and one on SQLite. Unpinned.

PostgreSQL: a throw-away cluster (tests/harness/pg_cluster.py) in the temp folder,
switched to durable settings for the run (fsync, synchronous_commit and
full_page_writes on: the harness turns them off for tests), so that --sync full means a
flushed commit on both back ends; --sync normal turns synchronous_commit off for the
daemon's connections (SQLite: synchronous=NORMAL). Every measurement gets a new
database (CREATE DATABASE) or SQLite file and data folder. Medians of --repeat rounds."""
import http.client
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import service as svc
from common import ROOT

sys.path.insert(0, os.path.join(ROOT, "tests", "harness"))
import pg_cluster  # noqa: E402  (the tests' throw-away cluster)

daemon = svc.daemon
med = statistics.median
BACKENDS = ("sqlite", "postgresql")
DURABLE = ("fsync", "synchronous_commit", "full_page_writes")


class Cluster:
    """The throw-away cluster, one fresh database per measurement."""

    def __init__(self, root):
        self.dir = tempfile.mkdtemp(prefix="bvhopt-bench-pg-", dir=root)
        self.url = pg_cluster.start(self.dir)
        self.n_dbs = 0
        for name in DURABLE:
            self.psql(f"ALTER SYSTEM SET {name} = on")
        self.psql("SELECT pg_reload_conf()")
        time.sleep(0.5)  # the reload is asynchronous
        self.settings = {n: self.psql(f"SHOW {n}").strip() for n in DURABLE}
        self.version = self.psql("SHOW server_version").strip()
        if any(v != "on" for v in self.settings.values()):
            sys.exit(f"bench: the cluster did not take the durable settings: {self.settings}")

    def psql(self, sql, url=None):
        p = subprocess.run(["psql", url or self.url, "-X", "-q", "-t", "-A",
                            "-v", "ON_ERROR_STOP=1", "-c", sql],
                           capture_output=True, text=True, timeout=120)
        if p.returncode != 0:
            sys.exit(f"bench: psql {sql!r}: {p.stderr.strip()}")
        return p.stdout

    def fresh(self):
        self.n_dbs += 1
        name = f"bench_{self.n_dbs}"
        self.psql(f"CREATE DATABASE {name}")
        head, sep, query = self.url.partition("?")
        return head[:head.rindex("/") + 1] + name + sep + query

    def pids(self):
        """The postmaster and its children (the backends and helper processes)."""
        with open(os.path.join(self.dir, pg_cluster.STATE_FILE)) as f:
            data = json.load(f)["data"]
        with open(os.path.join(data, "postmaster.pid")) as f:
            pm = int(f.readline())
        out = [pm]
        for e in os.listdir("/proc"):
            if e.isdigit():
                try:
                    with open(f"/proc/{e}/stat") as f:
                        if int(f.read().rsplit(")", 1)[1].split()[1]) == pm:
                            out.append(int(e))
                except (OSError, ValueError, IndexError):
                    pass
        return out

    def pin(self, cpus):
        """Every server process on cpus (new backends inherit the postmaster's)."""
        for pid in self.pids():
            try:
                os.sched_setaffinity(pid, cpus)
            except OSError:
                pass  # a backend that just exited

    def close(self):
        pg_cluster.stop(self.dir)
        shutil.rmtree(self.dir, ignore_errors=True)


def store_location(backend, cluster, tmp):
    """A new, empty queue: an SQLite file in tmp (None: the daemon's default
    DATA/jobs.db) or a new PostgreSQL database."""
    if backend == "postgresql":
        return cluster.fresh()
    return None if tmp is None else os.path.join(tempfile.mkdtemp(dir=tmp), "jobs.db")


# -- 1. submissions ---------------------------------------------------------------------

def bench_submissions(exe, pin, cluster, args):
    """{(backend, mode): {"seq": [jobs/s], "conc": [jobs/s]}}."""
    if pin.on and cluster is not None:
        cluster.pin({pin.daemon_cpu})
    rates = {(b, m): {"seq": [], "conc": []} for b in args.backends for m in ("full", "normal")}
    seed = 1
    try:
        for rnd in range(args.repeat):
            order = [(b, m) for b in args.backends for m in ("full", "normal")]
            if rnd % 2:
                order.reverse()
            for backend, mode in order:
                extra = list(svc.LOAD_ARGS) + ["--sync", mode]
                loc = store_location(backend, cluster, None)
                if loc:
                    extra += ["--store", loc]
                d = svc.make_daemon(exe, pin, 0, extra, args.data_root)
                try:
                    d.start()
                    seq_s, ids = svc.submit_sequential(d.port, args.backend_jobs, seed)
                    conc_s, ids2 = svc.submit_concurrent(d.port, args.backend_jobs,
                                                         seed + args.backend_jobs)
                    seed += 2 * args.backend_jobs
                    n = svc.queued_count(d)
                    if len(set(ids + ids2)) != 2 * args.backend_jobs or \
                            n != 2 * args.backend_jobs:
                        sys.exit(f"bench: {backend} --sync {mode}: {len(set(ids + ids2))} "
                                 f"ids, {n} queued, {2 * args.backend_jobs} submitted")
                finally:
                    svc.close_daemon(d)
                r = rates[(backend, mode)]
                r["seq"].append(args.backend_jobs / seq_s)
                r["conc"].append(args.backend_jobs / conc_s)
                print(f"bench: round {rnd + 1} {backend} --sync {mode}: sequential "
                      f"{r['seq'][-1]:.0f}/s, {svc.SUBMIT_THREADS} threads "
                      f"{r['conc'][-1]:.0f}/s", file=sys.stderr, flush=True)
    finally:
        if cluster is not None:
            cluster.pin(args.all_cpus)
    return rates


# -- 2. claims --------------------------------------------------------------------------

CLAIM_THREADS = (1, 4)


def bench_claims(store_bench, cluster, args, tmp):
    """{(backend, threads): [claims/s]} from store_bench."""
    out = {(b, t): [] for b in args.backends for t in CLAIM_THREADS}
    for rnd in range(args.repeat):
        for backend in args.backends:
            for t in CLAIM_THREADS:
                loc = store_location(backend, cluster, tmp)
                argv = [store_bench, loc, "--jobs", str(args.backend_jobs), "--threads", str(t)]
                p = subprocess.run(argv, capture_output=True, text=True, timeout=600)
                if p.returncode != 0:
                    sys.exit(f"bench: {' '.join(argv)}: {p.stderr.strip()}")
                res = json.loads(p.stdout)
                if res["backend"] != backend or res["finished"] != args.backend_jobs:
                    sys.exit(f"bench: store_bench answered {res}")
                out[(backend, t)].append(res["claim_finish_per_s"])
                print(f"bench: round {rnd + 1} store_bench {backend} {t} thread(s): "
                      f"{res['claim_finish_per_s']:.0f} claims/s", file=sys.stderr, flush=True)
    return out


# -- 3. small jobs end to end -----------------------------------------------------------

SMALL_CONFIGS = [  # (label, back end, daemons, workers per daemon)
    ("1 daemon, 1 worker", "postgresql", 1, 1),
    ("2 daemons, 1 worker each", "postgresql", 2, 1),
    ("3 daemons, 1 worker each", "postgresql", 3, 1),
    ("1 daemon, 3 workers", "postgresql", 1, 3),
    ("1 daemon, 1 worker", "sqlite", 1, 1),
]


def count_state(d, state):
    r = d.get("/metrics")
    for line in r.body.decode().splitlines():
        if line.startswith(f'bvhoptd_jobs{{state="{state}"}} '):
            return int(float(line.split()[1]))
    return None


def run_small(exe, backend, n_daemons, workers, cluster, args, tmp):
    """Seconds from the first POST until all --small-jobs jobs succeeded."""
    data = tempfile.mkdtemp(prefix="bvhoptd-bench-data-", dir=tmp)
    loc = store_location(backend, cluster, None)
    daemon.EXE = exe
    ds = []
    try:
        for k in range(n_daemons):
            extra = ["--node", f"b{k + 1}"] + (["--store", loc] if loc else [])
            ds.append(daemon.Daemon(workers=workers, data_dir=data, extra_args=extra))
        for d in ds:
            d.start()
        n = args.small_jobs
        errors = []

        def submit(k):
            conn = http.client.HTTPConnection("127.0.0.1", ds[k].port, timeout=30)
            try:
                for i in range(k, n, len(ds)):
                    svc.post_job(conn, json.dumps(dict(svc.SMALL, bvh={"seed": i + 1})).encode())
            except Exception as e:  # noqa: BLE001 - reported after the join
                errors.append(e)
            finally:
                conn.close()

        c0 = svc.cpu_ticks()
        t0 = time.monotonic()
        ts = [threading.Thread(target=submit, args=(k,)) for k in range(len(ds))]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        if errors:
            sys.exit(f"bench: submitting small jobs: {errors[0]}")
        deadline = t0 + 600
        while count_state(ds[0], "succeeded") != n:
            if time.monotonic() > deadline or count_state(ds[0], "failed"):
                sys.exit(f"bench: small jobs did not all succeed ({backend}, {n_daemons} "
                         "daemons)")
            time.sleep(0.02)
        dt = time.monotonic() - t0
        c1 = svc.cpu_ticks()
        busy = sum(c1[c][0] - c0[c][0] for c in c1 if c in c0)
        total = sum(c1[c][1] - c0[c][1] for c in c1 if c in c0)
        per = {"_busy": 100.0 * busy / total if total else None}
        for j in ds[0].list_all("limit=1000")[0]:
            node = (j.get("ran_on") or "?").split("/")[0]
            per[node] = per.get(node, 0) + 1
        return dt, per
    finally:
        for d in ds:
            try:
                d.stop()
            finally:
                d.close()
        shutil.rmtree(data, ignore_errors=True)


def bench_small(exe, cluster, args, tmp):
    out = {c: [] for c in SMALL_CONFIGS if c[1] in args.backends}
    shares = {c: [] for c in out}
    for rnd in range(args.repeat):
        for c in out:
            dt, per = run_small(exe, c[1], c[2], c[3], cluster, args, tmp)
            out[c].append(args.small_jobs / dt)
            shares[c].append(per)
            print(f"bench: round {rnd + 1} {c[1]} {c[0]}: {args.small_jobs / dt:.1f} jobs/s "
                  f"{per}", file=sys.stderr, flush=True)
    return out, shares


# -- report -----------------------------------------------------------------------------

def fmt_runs(xs, digits=0):
    return ", ".join(f"{x:.{digits}f}" for x in xs)


def report(args, ctx, subs, claims, small, shares):
    pin = ctx["pin"]
    L = ["# bvhoptd job store back ends: SQLite and PostgreSQL", "",
         f"Machine: {ctx['machine']}. Build: `{ctx['build']}` ({ctx['build_type']}).", "",
         f"Command (from the repository root): `{ctx['command']}`; "
         f"{ctx['seconds'] / 60:.1f} min.", "",
         f"PostgreSQL {ctx['pg_version']}: a throw-away cluster "
         "(`tests/harness/pg_cluster.py`, Unix socket only) in "
         f"{ctx['fs']}, set to {', '.join(f'{k}={v}' for k, v in ctx['pg_settings'].items())}"
         " for the run (the test harness turns them off), so that a `--sync full` commit "
         "is flushed on both back ends. SQLite files and data folders on the same file "
         f"system; a 4 KiB append + fdatasync there takes {ctx['fsync_ms']:.3f} ms "
         "(median of 200). Every measurement has a new database or SQLite file.", "",
         f"Load average (1, 5, 15 min) before the run: "
         f"{', '.join(f'{x:.2f}' for x in ctx['load_before'])}; after: "
         f"{', '.join(f'{x:.2f}' for x in ctx['load_after'])}. Medians of {args.repeat} "
         "rounds; all rounds in brackets.", ""]
    if "note" in ctx:
        L += [ctx["note"], ""]
    # 1
    L += ["## Submissions (HTTP, `POST /v1/jobs`)", "",
          f"`bvhoptd --workers 0 {' '.join(svc.LOAD_ARGS)} --sync full|normal "
          "[--store postgresql://...]`; "
          f"{args.backend_jobs:,} POSTs sequentially (a new connection each), then "
          f"{args.backend_jobs:,} from {svc.SUBMIT_THREADS} threads on keep-alive "
          "connections; jobs stay queued (checked on /metrics). "]
    if pin.on:
        L[-1] += (f"The daemon and the PostgreSQL server on CPU {pin.daemon_cpu}, the "
                  f"clients on CPU {pin.client_cpu}.")
    else:
        L[-1] += f"Nothing pinned ({pin.note})."
    L += ["", "| back end | `--sync` | sequential jobs/s | "
          f"{svc.SUBMIT_THREADS} threads jobs/s |", "|---|---|---:|---:|"]
    for (b, m), r in subs.items():
        L.append(f"| {b} | {m} | {med(r['seq']):.0f} [{fmt_runs(r['seq'])}] | "
                 f"{med(r['conc']):.0f} [{fmt_runs(r['conc'])}] |")
    # 2
    L += ["", "## Claims (`bench/store/store_bench`, the store API without HTTP)", "",
          f"{args.backend_jobs:,} jobs queued on one connection, then claimed by N "
          "connections (one thread each) until the queue is empty: `job_store_claim`, then "
          "`job_store_finish_with_artifacts` with four artifact records (what a worker does "
          "at the start and the end of a job; a real job adds about nine progress updates "
          "and its heartbeats). `--sync full` (the default). Not pinned.", "",
          "| back end | claiming connections | claims + finishes /s |", "|---|---:|---:|"]
    for (b, t), r in claims.items():
        L.append(f"| {b} | {t} | {med(r):.0f} [{fmt_runs(r)}] |")
    # 3
    L += ["", "## Small jobs end to end, 1 to 3 daemons on one queue", "",
          f"{args.small_jobs} jobs `{json.dumps(svc.SMALL)}` (distinct seeds; about "
          "25 ms of pipeline each), POSTed round-robin through every daemon's API from one "
          "thread per daemon; timed from the first POST until /metrics counts all "
          "succeeded. Daemons: `bvhoptd --workers W --node bN --data SHARED "
          "--store postgresql://...` (the same database and data folder for all of a "
          "measurement), `--sync full`. Not pinned.", "",
          "| back end | daemons and workers | jobs/s | CPUs busy (all of them, any "
          "process) | jobs run per daemon (first round) |",
          "|---|---|---:|---:|---|"]
    for c, r in small.items():
        per = shares[c][0]
        busy = [p["_busy"] for p in shares[c] if p.get("_busy") is not None]
        L.append(f"| {c[1]} | {c[0]} | {med(r):.1f} [{fmt_runs(r, 1)}] | "
                 f"{svc.pct(med(busy)) if busy else '?'} | "
                 f"{', '.join(f'{k}: {v}' for k, v in sorted(per.items()) if k[0] != '_')} |")
    L += ["", f"**This machine has {os.cpu_count()} cores.** Three single-worker daemons "
          "there compete for two CPUs with each other, with the PostgreSQL server and with "
          "the client, so the 1/2/3-daemon ratio shows the coordination overhead of a "
          "shared queue (claims skipping locked rows, leases, heartbeats, more processes "
          "and connections), not the scaling: more daemons only help where each has CPUs "
          "of its own.", ""]
    L += ["## What the numbers say", ""] + interpretation(subs, claims, small, shares)
    return "\n".join(L) + "\n"


def interpretation(subs, claims, small, shares):
    out = []
    for m in ("full", "normal"):
        if ("sqlite", m) in subs and ("postgresql", m) in subs:
            s, p = subs[("sqlite", m)], subs[("postgresql", m)]
            out.append(f"- Submissions, `--sync {m}`: PostgreSQL takes "
                       f"{med(p['seq']):.0f} sequential and {med(p['conc']):.0f} concurrent "
                       f"jobs/s, SQLite {med(s['seq']):.0f} and {med(s['conc']):.0f} "
                       f"({med(p['seq']) / med(s['seq']):.2f}x and "
                       f"{med(p['conc']) / med(s['conc']):.2f}x).")
    for t in CLAIM_THREADS:
        if ("sqlite", t) in claims and ("postgresql", t) in claims:
            s, p = med(claims[("sqlite", t)]), med(claims[("postgresql", t)])
            out.append(f"- Claims with {t} connection(s): PostgreSQL {p:.0f}/s, SQLite "
                       f"{s:.0f}/s ({p / s:.2f}x); "
                       f"{1000 / p:.2f} ms and {1000 / s:.2f} ms per claim + finish.")
    pg = {c[2]: med(r) for c, r in small.items() if c[1] == "postgresql" and c[3] == 1}
    if 1 in pg:
        rel = ", ".join(f"{k} daemons {v / pg[1]:.2f}" for k, v in sorted(pg.items()) if k > 1)
        out.append(f"- Small jobs on PostgreSQL: {pg[1]:.1f} jobs/s with one daemon; relative "
                   f"to it: {rel}.")
    one3 = [med(r) for c, r in small.items() if c[1] == "postgresql" and c[2] == 1
            and c[3] == 3]
    if one3 and 3 in pg:
        out.append(f"- Three workers in one daemon: {one3[0]:.1f} jobs/s, against "
                   f"{pg[3]:.1f} for three daemons of one worker: the same worker count, so "
                   "the difference is what separate processes cost (connections, leases, "
                   "pollers), not the queue.")
    busy = {c: med([p["_busy"] for p in shares[c] if p.get("_busy") is not None] or [0])
            for c in small}
    one = [c for c in small if c[1] == "postgresql" and c[2] == 1 and c[3] == 1]
    if one and busy[one[0]] < 75 and 2 in pg:
        s = (f"- With one worker the CPUs were {busy[one[0]]:.0f}% busy (other processes "
             "included): a small job waits (fsyncs of its artifacts and of the store's "
             "commits, round trips to the server) about as much as it computes, so a "
             f"second worker overlaps those waits ({pg[2] / pg[1]:.2f}x with 2 daemons)")
        if 3 in pg:
            s += (f"; a third on these two cores adds {100 * (pg[3] / pg[2] - 1):.0f}% "
                  f"(CPUs {busy[[c for c in small if c[1] == 'postgresql' and c[2] == 3][0]]:.0f}"
                  "% busy)")
        out.append(s + ". The cost of the coordination itself is the gap between 3 daemons "
                   "of 1 worker and 1 daemon of 3 workers.")
    sq = [med(r) for c, r in small.items() if c[1] == "sqlite"]
    if sq and 1 in pg:
        out.append(f"- One daemon, one worker: SQLite {sq[0]:.1f} jobs/s, PostgreSQL "
                   f"{pg[1]:.1f} ({pg[1] / sq[0]:.2f}x).")
    return out


def run(args, exe, build, pin, ctx):
    """The comparison; returns the Markdown text."""
    store_bench = os.path.join(build, "bench", "store_bench")
    if not os.access(store_bench, os.X_OK):
        sys.exit(f"bench/service.py: no {store_bench} (build it: cmake --build {build} "
                 "--target store_bench)")
    if shutil.which("psql") is None:
        sys.exit("bench/service.py: psql (the PostgreSQL client) is missing")
    root = args.data_root or tempfile.gettempdir()
    tmp = tempfile.mkdtemp(prefix="bvhopt-bench-backends-", dir=root)
    cluster = None
    args.all_cpus = ctx["all_cpus"]
    ctx.setdefault("pg_version", "(not used)")
    ctx.setdefault("pg_settings", {})
    try:
        if "postgresql" in args.backends:
            try:
                cluster = Cluster(root)
            except pg_cluster.PgUnavailable as e:
                sys.exit(f"bench/service.py: PostgreSQL: {e}")
            ctx["pg_version"], ctx["pg_settings"] = cluster.version, cluster.settings
        subs = bench_submissions(exe, pin, cluster, args)
        # parts 2 and 3 unpinned: this process (and so every child) on all CPUs again
        os.sched_setaffinity(0, args.all_cpus)
        claims = bench_claims(store_bench, cluster, args, tmp)
        small, shares = bench_small(exe, cluster, args, tmp)
    finally:
        if cluster is not None:
            cluster.close()
        shutil.rmtree(tmp, ignore_errors=True)
    ctx["load_after"] = svc.loadavg()
    ctx["seconds"] = time.monotonic() - ctx["t_start"]
    return report(args, ctx, subs, claims, small, shares)
