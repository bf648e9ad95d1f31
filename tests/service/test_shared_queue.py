#!/usr/bin/env python3
"""Several bvhoptd sharing one queue (--store postgresql://..., one --data folder).

ThreeDaemons: three daemons (--node d1/d2/d3, --lease-seconds 8, one worker each) take
300 jobs submitted through all three APIs; one daemon is SIGKILLed while it runs a job and
stays dead. Every job ends succeeded, exactly once (counted in the three daemons' JSON
logs), the interrupted job is re-run by a survivor with attempt 2, and every job's
resource, report and artifacts read the same (and hash as recorded) through each
survivor.
TwoDaemonsBatch: a batch run by two daemons has the same report through either, every
row says where it ran, and both nodes appear.
LeaseLost: a daemon SIGSTOPped past its lease loses the job to the other daemon; after
SIGCONT it records nothing for it (the job succeeded once, its log says lease_lost).
LeaseLost.test_stopped_while_encoding pins a known bug (expectedFailure, see there): a run
stopped past its last cancel check writes into the job folder the new owner uses.

A throw-away PostgreSQL cluster (tests/harness/pg_cluster.py) serves the whole file, with
a fresh database per test. Exits 77 (skipped) when PostgreSQL is not installed, unless
CI=true (then it fails).

Usage: python3 test_shared_queue.py PATH/TO/bvhoptd SOURCE_DIR [unittest args]"""
import collections
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "harness"))
import daemon  # noqa: E402
import pg_cluster  # noqa: E402
from daemon import Daemon, job_id_of, small_spec  # noqa: E402

LEASE_SECONDS = 3
# ThreeDaemons asserts that no job but the killed daemon's ran twice, so its survivors'
# leases must outlast any stall of a heartbeat (one every lease/3) on a loaded 2-core CI
# machine. With 3 s the test failed once in 11 runs while a build ran beside it (its
# message was not kept); a survivor's lost lease is the one load-dependent cause found.
THREE_DAEMONS_LEASE_SECONDS = 8
N_JOBS = 300
LONG_EVERY = 20  # every 20th job of ThreeDaemons optimizes for LONG_SECONDS
LONG_SECONDS = 1.0
BATCH_SCENES = ("a_flat_mesh2_shadows", "b_smooth_triangles", "c_two_lights_transforms",
                "demo_gem_trio", "demo_smooth_torus", "demo_spiral_stairs",
                "render_no_shadow_lights")

PG_URL = None  # the cluster's URI (set in main)
_n_dbs = 0


def fresh_store():
    """A new, empty database on the cluster; returns its libpq URI."""
    global _n_dbs
    _n_dbs += 1
    name = f"shared_queue_{os.getpid()}_{_n_dbs}"
    p = subprocess.run(["psql", PG_URL, "-v", "ON_ERROR_STOP=1", "-q", "-c",
                        f"CREATE DATABASE {name}"], capture_output=True, text=True, timeout=60)
    if p.returncode != 0:
        raise AssertionError(f"CREATE DATABASE {name}: {p.stdout}{p.stderr}")
    # postgresql:///bvhopt?host=... -> postgresql:///NAME?host=... (urlunsplit would drop
    # the empty authority, and "postgresql:/NAME" is no libpq URI)
    head, sep, query = PG_URL.partition("?")
    return head[:head.rindex("/") + 1] + name + sep + query


def long_job(seconds, seed):
    """Stays in `optimizing` for `seconds` (convergence stop off)."""
    return {"scene": daemon.SMALL_SCENE, "render": {"width": 32, "height": 24},
            "bvh": {"converge": 0, "seed": seed},
            "limits": {"time_limit": seconds, "wall_seconds": seconds + 60}}


def node_of(ran_on):
    """'d2' of 'd2/1f0c...' (ran_on is NODE/INSTANCE)."""
    return ran_on.split("/", 1)[0] if isinstance(ran_on, str) else None


class Group:
    """Daemons over one store and one data folder, each with its own --node."""

    def __init__(self, test, store, nodes, workers=1, lease_seconds=LEASE_SECONDS):
        self.tmp = tempfile.mkdtemp(prefix="bvhoptd-shared-")
        self.data = os.path.join(self.tmp, "data")
        os.makedirs(self.data)
        if os.environ.get("BVHOPTD_KEEP") is None:
            test.addCleanup(shutil.rmtree, self.tmp, True)
        self.d = {}
        for n in nodes:
            d = Daemon(workers=workers, data_dir=self.data,
                       extra_args=["--store", store, "--node", n,
                                   "--lease-seconds", str(lease_seconds)])
            test.addCleanup(d.close)
            self.d[n] = d
        for d in self.d.values():
            d.start()

    def log(self, node):
        """The JSON lines of a daemon's stderr (every start)."""
        d = self.d[node]
        out = []
        for k in range(1, d.n_starts + 1):
            path = os.path.join(d.tmp, f"stderr.{k}")
            with open(path, "rb") as f:
                for line in f:
                    try:
                        out.append(json.loads(line))
                    except ValueError:
                        pass  # a sanitizer report or the like: not a log line
        return out

    def events(self, node, name):
        return [e for e in self.log(node) if e.get("event") == name]

    def finishes(self):
        """{job id: [(node, state)]} of every job_finished line of every daemon."""
        out = collections.defaultdict(list)
        for n in self.d:
            for e in self.events(n, "job_finished"):
                out[e["job_id"]].append((n, e["state"]))
        return out

    def running(self, via):
        jobs, _ = self.d[via].list_all("state=running&limit=1000")
        return jobs


def same_resource(test, group, nodes, job_id):
    """The job resource through each of `nodes`; asserts they are equal, returns it."""
    bodies = {n: group.d[n].job(job_id) for n in nodes}
    first = bodies[nodes[0]]
    for n in nodes[1:]:
        test.assertEqual(bodies[n], first, f"job {job_id} differs between {nodes[0]} and {n}")
    return first


def check_artifacts(test, group, nodes, job):
    """Every artifact of job through each daemon of `nodes`: 200, the recorded size and
    SHA-256; the report route the same through each and equal to report.json."""
    arts = daemon.artifacts_of(job)
    test.assertTrue(arts and {"image.exr", "preview.png", "report.json"} <= set(arts), job)
    reports = []
    for n in nodes:
        d = group.d[n]
        for name, a in sorted(arts.items()):
            r = d.get(a["url"])
            test.assertEqual(r.status, 200, f"{n}: GET {a['url']}: {r!r}")
            test.assertEqual(len(r.body), a["bytes"], f"{n}: {a['url']}: size")
            test.assertEqual(hashlib.sha256(r.body).hexdigest(), a["sha256"],
                             f"{n}: {a['url']}: bytes do not hash to the recorded sha256")
            if name == "report.json":
                report_artifact = json.loads(r.body)
        r = d.get(f"/v1/jobs/{job['id']}/report")
        test.assertEqual(r.status, 200, f"{n}: report of {job['id']}: {r!r}")
        reports.append(r.json())
        test.assertEqual(reports[-1], report_artifact, f"{n}: report route != report.json")
    for rep in reports[1:]:
        test.assertEqual(rep, reports[0], f"report of {job['id']} differs between daemons")


class ThreeDaemons(unittest.TestCase):
    def test_kill_one_of_three(self):
        t0 = time.monotonic()
        g = Group(self, fresh_store(), ("d1", "d2", "d3"),
                  lease_seconds=THREE_DAEMONS_LEASE_SECONDS)
        nodes = list(g.d)
        # 300 jobs, a third through each API, each with its Idempotency-Key
        specs = [long_job(LONG_SECONDS, i + 1) if i % LONG_EVERY == LONG_EVERY // 2
                 else small_spec(bvh={"seed": i + 1}) for i in range(N_JOBS)]
        ids = [None] * N_JOBS
        long_ids = set()

        def submit(k):
            d = g.d[nodes[k]]
            for i in range(k, N_JOBS, len(nodes)):
                ids[i] = job_id_of(d.submit(specs[i],
                                            headers={"Idempotency-Key": f"sq-{i}"}))
        daemon.Threads(len(nodes), submit).run()
        for i, jid in enumerate(ids):
            if specs[i]["bvh"].get("converge") == 0:
                long_ids.add(jid)
        self.assertEqual(len(set(ids)), N_JOBS)
        # a key is the queue's, not one daemon's: a replay through another daemon
        for i in (0, 1, 2, 151):
            other = g.d[nodes[(i + 1) % len(nodes)]]
            r = other.submit(specs[i], headers={"Idempotency-Key": f"sq-{i}"}, expect=None)
            self.assertEqual((r.status, job_id_of(r)), (200, ids[i]), r)
        # a third done, and a long job that began less than 0.4 s ago running somewhere
        victim, victim_node, seen = None, None, {}
        deadline = time.monotonic() + 120
        while victim is None:
            self.assertLess(time.monotonic(), deadline, "no moment to kill found")
            done = len(g.d["d1"].list_all("state=succeeded&limit=1000")[0])
            now = time.monotonic()
            for j in g.running("d1"):
                if j["id"] in long_ids:
                    seen.setdefault(j["id"], now)
                    if done >= N_JOBS // 3 and now - seen[j["id"]] < 0.4 \
                            and node_of(j["ran_on"]) in nodes:
                        victim, victim_node = j["id"], node_of(j["ran_on"])
                        break
            time.sleep(0.05)
        g.d[victim_node].kill()
        survivors = [n for n in nodes if n != victim_node]
        # what the killed daemon was running at the kill: still `running` under its name
        # (its lease lasts THREE_DAEMONS_LEASE_SECONDS more)
        interrupted = {j["id"] for j in g.running(survivors[0])
                       if node_of(j["ran_on"]) == victim_node}
        print(f"killed {victim_node} running {sorted(interrupted)} after "
              f"{done} of {N_JOBS} succeeded ({time.monotonic() - t0:.1f} s in)",
              file=sys.stderr)
        self.assertEqual(interrupted, {victim}, "with one worker a daemon runs one job")
        # every job ends succeeded
        deadline = time.monotonic() + 180
        while True:
            jobs, _ = g.d[survivors[0]].list_all("limit=1000")
            states = collections.Counter(j["state"] for j in jobs)
            if sum(states[s] for s in daemon.TERMINAL) == N_JOBS:
                break
            self.assertLess(time.monotonic(), deadline, f"jobs not terminal: {states}")
            time.sleep(0.2)
        self.assertEqual(len(jobs), N_JOBS, "jobs appeared or vanished")
        self.assertEqual(states["succeeded"], N_JOBS, states)
        # exactly one succeeded finish per job, in the log of the daemon it names
        fin = g.finishes()
        for jid in ids:
            ok = [n for n, s in fin[jid] if s == "succeeded"]
            self.assertEqual(len(ok), 1, f"{jid}: job_finished lines {fin[jid]}")
        self.assertEqual(len(fin[victim]), 1, f"the killed run of {victim} logged a "
                         f"finish: {fin[victim]}")
        self.assertIn(fin[victim][0][0], survivors, fin[victim])
        # the interrupted job: started on the killed daemon (attempt 1), re-run on a
        # survivor (attempt 2)
        starts = sorted(((e["attempt"], n) for n in nodes for e in g.events(n, "job_started")
                         if e["job_id"] == victim))
        self.assertEqual(starts, [(1, victim_node), (2, fin[victim][0][0])], starts)
        # the resource, report and artifacts of every job through each survivor
        per_node = collections.Counter()
        for i, jid in enumerate(ids):
            job = same_resource(self, g, survivors, jid)
            self.assertEqual(job["state"], "succeeded", job)
            node = node_of(job.get("ran_on"))
            self.assertIn(node, nodes, job)
            per_node[node] += 1
            self.assertEqual([n for n, s in fin[jid] if s == "succeeded"], [node],
                             f"{jid}: ran_on {job['ran_on']} but finished by {fin[jid]}")
            if jid == victim:
                self.assertEqual(job["attempt"], 2, job)
                self.assertIn(node, survivors, job)
            else:
                self.assertEqual(job["attempt"], 1, f"{jid} was interrupted: {job}")
            self.assertEqual(job["spec"]["bvh"]["seed"], i + 1)
            check_artifacts(self, g, survivors, job)
            # nothing in the run's folder but what the record lists (no temp file of the
            # killed run either); a re-run writes into a folder of its own, so the killed
            # run's leftovers never mix with the files recorded
            folder = os.path.join(g.data, "jobs", jid)
            if job["attempt"] > 1:
                folder = os.path.join(folder, f"attempt-{job['attempt']}")
            self.assertEqual(sorted(os.listdir(folder)),
                             sorted(daemon.artifacts_of(job)), f"job folder of {jid}")
        print(f"jobs per node {dict(per_node)}; {time.monotonic() - t0:.1f} s",
              file=sys.stderr)
        for n in nodes:
            self.assertGreater(per_node[n], 0, f"{n} ran no job: {dict(per_node)}")
        for n in survivors:
            g.d[n].stop_checked()


def post_batch(d, scenes, seconds):
    body = {"jobs": [{"name": s, "spec": long_job(seconds, k + 1)}
                     for k, s in enumerate(scenes)]}
    r = d.request("POST", "/v1/batches", body=body)
    if r.status != 202:
        raise AssertionError(f"POST /v1/batches: {r!r}")
    return r.json()


class TwoDaemonsBatch(unittest.TestCase):
    def test_report_through_either(self):
        g = Group(self, fresh_store(), ("d1", "d2"))
        scenes = list(BATCH_SCENES[:6])
        for attempt in range(3):
            # jobs of 0.4 s: the daemon not asked polls the queue within 1 s
            b = post_batch(g.d["d1"], scenes, 0.4)
            for j in b["jobs"]:
                g.d["d2"].wait_state(j["id"], daemon.TERMINAL, timeout=60)
            r1 = g.d["d1"].get(f"/v1/batches/{b['id']}/report")
            r2 = g.d["d2"].get(f"/v1/batches/{b['id']}/report")
            self.assertEqual(r1.status, 200, r1)
            self.assertEqual(r2.status, 200, r2)
            self.assertEqual(r1.body, r2.body, "the batch report differs between daemons")
            rep = r1.json()
            self.assertEqual([row["name"] for row in rep["scenes"]], scenes, rep)
            for row in rep["scenes"]:
                self.assertEqual(row["status"], "ok", row)
                self.assertIn(node_of(row.get("ran_on")), g.d, row)
            for fmt in ("markdown", "junit"):
                m1 = g.d["d1"].get(f"/v1/batches/{b['id']}/report?format={fmt}")
                m2 = g.d["d2"].get(f"/v1/batches/{b['id']}/report?format={fmt}")
                self.assertEqual((m1.status, m1.body), (m2.status, m2.body), fmt)
            self.assertEqual(g.d["d1"].get(f"/v1/batches/{b['id']}").json(),
                             g.d["d2"].get(f"/v1/batches/{b['id']}").json())
            # the job resources agree with the rows
            for j, row in zip(b["jobs"], rep["scenes"]):
                self.assertEqual(g.d["d2"].job(j["id"])["ran_on"], row["ran_on"])
            used = {node_of(row["ran_on"]) for row in rep["scenes"]}
            if used == set(g.d):
                break
            print(f"batch {attempt + 1}: every row ran on {used}; again with more scenes",
                  file=sys.stderr)
            scenes = list(BATCH_SCENES)
        self.assertEqual(used, set(g.d), "one daemon took every job of three batches")
        for d in g.d.values():
            d.stop_checked()


class LeaseLost(unittest.TestCase):
    """A daemon stopped (SIGSTOP) for longer than its lease while it runs a job."""

    def run_stopped(self, spec, stop_in, resume_after_rerun):
        """Runs spec on one of two daemons, SIGSTOPs that daemon as soon as the job is in
        phase `stop_in`, and SIGCONTs it once the other daemon has taken the job over
        (or, resume_after_rerun, finished it)."""
        g = Group(self, fresh_store(), ("d1", "d2"))
        jid = g.d["d1"].submit_id(spec, headers={"Idempotency-Key": "lease"})
        job = g.d["d1"].wait_state(jid, "running", timeout=30)
        first = node_of(job["ran_on"])
        other = "d2" if first == "d1" else "d1"
        deadline = time.monotonic() + 60
        while job["phase"] != stop_in:
            self.assertEqual(job["state"], "running", f"missed phase {stop_in}: {job}")
            self.assertLess(time.monotonic(), deadline, job)
            time.sleep(0.005)
            job = g.d[other].job(jid)
        stopped = g.d[first].proc
        stopped.send_signal(signal.SIGSTOP)
        t_stop = time.monotonic()
        try:
            # the lease runs out; the other daemon requeues and claims the job
            deadline = time.monotonic() + 30
            while True:
                job = g.d[other].job(jid)
                if job["state"] != "queued" and node_of(job["ran_on"]) == other:
                    break
                self.assertLess(time.monotonic(), deadline, f"never taken over: {job}")
                time.sleep(0.05)
            self.assertEqual(job["attempt"], 2, job)
            self.assertGreaterEqual(time.monotonic() - t_stop, LEASE_SECONDS - 0.5,
                                    "taken over before the lease ran out")
            before = None
            if resume_after_rerun:
                before = g.d[other].wait_state(jid, daemon.TERMINAL, timeout=60)
                self.assertEqual(before["state"], "succeeded", before)
        finally:
            stopped.send_signal(signal.SIGCONT)
        # the resumed daemon gives the job up: a job_finished line in its log
        deadline = time.monotonic() + 30
        while not [e for e in g.events(first, "job_finished") if e["job_id"] == jid]:
            self.assertLess(time.monotonic(), deadline, "the resumed daemon never gave up "
                            f"the job; its log:\n{g.d[first].stderr_tail()}")
            time.sleep(0.05)
        final = g.d[other].wait_state(jid, daemon.TERMINAL, timeout=60)
        if before is not None:
            # it wrote nothing for the job: no new version, the same artifacts
            self.assertEqual(final, before, "the resumed daemon changed the finished job")
        self.assertEqual((final["state"], final["attempt"], node_of(final["ran_on"])),
                         ("succeeded", 2, other), final)
        fin = g.finishes()
        self.assertEqual(sorted(fin[jid]), sorted([(first, "lease_lost"),
                                                   (other, "succeeded")]), fin[jid])
        lost = [e for e in g.events(first, "lease_lost") if e.get("job_id") == jid]
        self.assertTrue(lost, g.d[first].stderr_tail())
        same_resource(self, g, ["d1", "d2"], jid)
        check_artifacts(self, g, ["d1", "d2"], final)
        # the re-run wrote into a folder of its own (attempt-2) holding exactly what the
        # record lists; whatever the stalled run wrote stays in the first run's folder,
        # and the recorded files are whole (check_artifacts compared their sha256)
        run = os.path.join(g.data, "jobs", jid, "attempt-2")
        self.assertEqual(sorted(os.listdir(run)), sorted(daemon.artifacts_of(final)),
                         "files the record does not list")
        # the resumed daemon works on: it runs the next job
        nxt = g.d[first].submit_id(small_spec())
        self.assertEqual(g.d[other].wait_state(nxt, daemon.TERMINAL, 30)["state"], "succeeded")
        for d in g.d.values():
            d.stop_checked()

    def test_resumed_while_the_other_runs_it(self):
        self.run_stopped(long_job(3.0, 7), "optimizing", resume_after_rerun=False)

    def test_resumed_after_the_other_finished_it(self):
        self.run_stopped(long_job(3.0, 7), "optimizing", resume_after_rerun=True)

    # A run past its last cancel check (encoding) when it loses its lease: it writes on
    # in its own run folder, checks its lease before it records anything, and gives the
    # job up (lease_lost) without touching the re-run's files or record.
    def test_stopped_while_encoding(self):
        spec = {"scene": daemon.SMALL_SCENE, "render": {"width": 2048, "height": 2048},
                "limits": {"time_limit": 0.2}}
        self.run_stopped(spec, "encoding", resume_after_rerun=True)


def main():
    global PG_URL
    if len(sys.argv) < 3:
        sys.exit(f"usage: {sys.argv[0]} PATH/TO/bvhoptd SOURCE_DIR [unittest args]")
    # Next to the binary, so that a run killed by a timeout is cleaned up by the next.
    cluster = os.path.join(os.path.dirname(os.path.abspath(sys.argv[1])),
                           "test_shared_queue.pg")
    try:
        PG_URL = pg_cluster.start(cluster)
    except pg_cluster.PgUnavailable as e:
        if os.environ.get("CI") == "true":
            sys.exit(f"test_shared_queue: {e} (CI=true: failing instead of skipping)")
        print(f"SKIP: {e}")
        sys.exit(pg_cluster.SKIP)
    if shutil.which("psql") is None:
        pg_cluster.stop(cluster)
        sys.exit("test_shared_queue: psql (the PostgreSQL client) is missing")
    try:
        daemon.run_tests()
    finally:
        pg_cluster.stop(cluster)


if __name__ == "__main__":
    main()
