"""bvhoptd crash recovery: jobs keep running across kill -9 and restarts on the same data
folder. 20 jobs (plus a burst submitted while a kill comes) are killed under 3-5 times at
seeded random moments; in the end every accepted job succeeded exactly once, attempts
count the crashes that interrupted each job (and nothing else), every artifact listed is
on disk with its recorded size and SHA-256, and no temporary file is left. A second
daemon under the same node name is refused at start-up, before it could take the first
one's running job.

Usage: python3 test_recovery.py PATH/TO/bvhoptd SOURCE_DIR
Environment: BVHOPT_RECOVERY_SEED (default 20261215)."""
import collections
import fnmatch
import os
import random
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, job_id_of, sha256_file  # noqa: E402

SEED = int(os.environ.get("BVHOPT_RECOVERY_SEED", "20261215"))
MAX_ATTEMPTS = 10


def job_spec(rng, i):
    return {"scene": ("a_flat_mesh2_shadows", "demo_gem_trio", "demo_spiral_stairs")[i % 3],
            "render": {"width": 32 if i % 2 else 64, "height": 24 if i % 2 else 48},
            "bvh": {"converge": 0, "seed": i + 1},
            "limits": {"time_limit": round(rng.uniform(0.2, 1.2), 2)}}


class Recovery(unittest.TestCase):
    def snapshot(self, d):
        jobs, _ = d.list_all("limit=1000")
        return {j["id"]: j for j in jobs}

    def test_kill9_restarts(self):
        rng = random.Random(SEED)
        print(f"seed {SEED}", file=sys.stderr)
        d = Daemon(workers=2, extra_args=["--max-attempts", str(MAX_ATTEMPTS)])
        self.addCleanup(d.close)
        d.start()
        specs, keys, ids = {}, {}, {}
        for i in range(20):
            key = f"rec-{SEED}-{i}"
            spec = job_spec(rng, i)
            jid = job_id_of(d.submit(spec, headers={"Idempotency-Key": key}))
            specs[jid], keys[jid] = spec, key
            ids[key] = jid
        crashes_seen = collections.defaultdict(int)  # kills that found the job running
        n_kills = rng.randint(3, 5)
        burst_kill = rng.randrange(n_kills)
        unknown = {}  # key -> spec of submissions whose answer the kill swallowed
        for k in range(n_kills):
            # past the first image write of the process (it loads the image module, ~1 s)
            time.sleep(rng.uniform(1.0, 3.5))
            burst = None
            if k == burst_kill:
                burst = self.start_burst(d, rng, specs, keys, ids, unknown, k)
                time.sleep(rng.uniform(0.05, 0.3))
            before = self.snapshot(d)
            d.kill()
            if burst is not None:
                burst.join(30)
                self.assertFalse(burst.is_alive())
            d.start()
            after = self.snapshot(d)
            for jid, b in before.items():
                a = after.get(jid)
                self.assertIsNotNone(a, f"job {jid} lost in crash {k}")
                if b["state"] in daemon.TERMINAL:
                    self.assertEqual((a["state"], a["attempt"], a["version"]),
                                     (b["state"], b["attempt"], b["version"]),
                                     f"terminal job {jid} changed by recovery")
                elif b["state"] == "running":
                    # requeued with one more attempt, unless it finished in the gap
                    # between the snapshot and the kill
                    if a["state"] == "succeeded" and a["attempt"] == b["attempt"]:
                        continue
                    self.assertEqual(a["attempt"], b["attempt"] + 1, f"{jid}: {b} -> {a}")
                    crashes_seen[jid] += 1
                else:  # queued: maybe claimed in the gap
                    self.assertIn(a["attempt"], (b["attempt"], b["attempt"] + 1), f"{jid}")
                    if a["attempt"] == b["attempt"] + 1:
                        crashes_seen[jid] += 1
                self.assertNotEqual(a["state"], "failed", f"{jid} failed: {a}")
            for jid, a in after.items():
                if jid not in before:  # submitted between the snapshot and the kill
                    self.assertIn(a["attempt"], (1, 2), a)
                    crashes_seen[jid] += a["attempt"] - 1
            # jobs the burst got a 202 for must be there
            for jid in specs:
                self.assertIn(jid, after, f"accepted job {jid} lost in crash {k}")
            self.assertEqual(len(set(after)), len(after))
        # submissions whose answer was lost: replaying the key gives the job that the
        # daemon committed (200) or queues it now (202); either way one job per key
        for key, spec in unknown.items():
            r = d.submit(spec, headers={"Idempotency-Key": key}, expect=None)
            self.assertIn(r.status, (200, 202), r)
            jid = job_id_of(r)
            specs[jid], keys[jid] = spec, key
        print(f"{n_kills} kills; jobs interrupted: {sum(1 for v in crashes_seen.values() if v)}"
              f" ({sum(crashes_seen.values())} interruptions); answers lost: {len(unknown)}",
              file=sys.stderr)
        # every job ends succeeded
        final = {}
        for jid in specs:
            final[jid] = d.wait_state(jid, daemon.TERMINAL, timeout=120)
        listed = self.snapshot(d)
        self.assertEqual(set(listed), set(specs), "jobs appeared or vanished")
        self.assertEqual(len(listed), len(specs))
        for jid, job in final.items():
            self.assertEqual(job["state"], "succeeded", job)
            self.assertEqual(job["attempt"], 1 + crashes_seen[jid],
                             f"{jid}: attempt {job['attempt']} after {crashes_seen[jid]} crashes")
            self.assertEqual(job["spec"]["limits"]["time_limit"],
                             specs[jid]["limits"]["time_limit"])
            self.assertEqual(job["spec"]["bvh"]["seed"], specs[jid]["bvh"]["seed"])
            self.check_artifacts(d, job)
        # idempotency keys survived every crash: replays name the same jobs, add none
        for jid, key in keys.items():
            r = d.submit(specs[jid], headers={"Idempotency-Key": key}, expect=None)
            self.assertEqual((r.status, job_id_of(r)), (200, jid), r)
        self.assertEqual(len(self.snapshot(d)), len(specs))
        # a clean stop, and nothing temporary left anywhere under the data folder
        d.stop_checked()
        leftovers = [os.path.join(dp, n) for dp, dn, fn in os.walk(d.data) for n in dn + fn
                     if fnmatch.fnmatch(n, "*.tmp") or fnmatch.fnmatch(n, ".tmp-*")
                     or fnmatch.fnmatch(n, "*.tmp.*")]
        self.assertEqual(leftovers, [], "temporary files left after recovery")

    def test_same_node_refused(self):
        """A second bvhoptd on the same queue under the same node name (here both the
        default, the host name) must not start: its recovery would requeue the first
        one's running job. It fails naming the node and --node; the job runs on, attempt
        1; with its own --node a second daemon starts."""
        d = Daemon(workers=1)
        self.addCleanup(d.close)
        d.start()
        jid = job_id_of(d.submit(daemon.long_spec(seconds=30)))
        d.wait_state(jid, "running", timeout=30)
        twin = Daemon(workers=1, data_dir=d.data)
        self.addCleanup(twin.close)
        with self.assertRaises(AssertionError) as refused:
            twin.start()
        self.assertIn("another bvhoptd runs as node", str(refused.exception))
        self.assertIn("--node", str(refused.exception))
        job = d.job(jid)
        self.assertEqual((job["state"], job["attempt"]), ("running", 1), job)
        other = Daemon(workers=0, data_dir=d.data, extra_args=["--node", "other-node"])
        self.addCleanup(other.close)
        other.start()
        other.stop_checked()
        job = d.job(jid)
        self.assertEqual((job["state"], job["attempt"]), ("running", 1), job)
        r = d.request("DELETE", "/v1/jobs/" + jid)
        self.assertEqual(r.status, 202, r)
        d.wait_state(jid, "canceled", timeout=60)

    def check_artifacts(self, d, job):
        arts = daemon.artifacts_of(job)
        self.assertTrue(arts and {"image.exr", "preview.png", "report.json"} <= set(arts), job)
        # a job's first attempt writes into DATA/jobs/ID, a later one (after a crash) into
        # DATA/jobs/ID/attempt-N: a stale run never writes over the files recorded
        run = os.path.join(d.data, "jobs", job["id"])
        if job["attempt"] > 1:
            run = os.path.join(run, f"attempt-{job['attempt']}")
        for name, a in arts.items():
            path = os.path.join(run, name)
            self.assertTrue(os.path.isfile(path), f"{path} listed but not on disk")
            self.assertEqual(os.path.getsize(path), a["bytes"], f"{path}: size")
            self.assertEqual(sha256_file(path), a["sha256"], f"{path}: sha256")
            r = d.get(a["url"])
            self.assertEqual((r.status, len(r.body)), (200, a["bytes"]), f"GET {a['url']}")
        report = d.get(f"/v1/jobs/{job['id']}/report").json()
        self.assertEqual(report["spec"]["bvh"]["seed"], job["spec"]["bvh"]["seed"])

    def start_burst(self, d, rng, specs, keys, ids, unknown, k):
        """Submits 10 jobs from a thread; the kill lands somewhere among them."""
        todo = []
        for j in range(10):
            key = f"burst-{SEED}-{k}-{j}"
            todo.append((key, job_spec(rng, 100 + j)))

        def run():
            for key, spec in todo:
                try:
                    r = d.submit(spec, headers={"Idempotency-Key": key}, expect=None)
                except OSError:
                    unknown[key] = spec
                    continue
                if r.status == 202:
                    jid = job_id_of(r)
                    specs[jid], keys[jid] = spec, key
                else:
                    unknown[key] = spec

        t = threading.Thread(target=run)
        t.start()
        return t


if __name__ == "__main__":
    daemon.run_tests()
