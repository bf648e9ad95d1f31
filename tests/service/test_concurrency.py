"""bvhoptd under concurrent clients: 50 submissions at once get 50 distinct jobs that all
run; Idempotency-Key replays (sequential and concurrent) map to one job; a key reused
with another body is 422.

Usage: python3 test_concurrency.py PATH/TO/bvhoptd SOURCE_DIR"""
import os
import sys
import unittest
import uuid

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, Threads, is_problem, job_id_of, small_spec  # noqa: E402

N = 50


class Concurrency(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=2).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def test_50_concurrent_submissions(self):
        scenes = ["a_flat_mesh2_shadows", "demo_gem_trio", "render_no_shadow_lights"]

        def submit(i):
            spec = small_spec(scene=scenes[i % 3], time_limit=0.05 + 0.01 * (i % 5))
            spec["bvh"] = {"seed": i + 1}
            r = self.d.submit(spec)
            return job_id_of(r), r.json()["spec"]["bvh"]["seed"]

        results = Threads(N, submit).run()
        ids = [jid for jid, _ in results]
        self.assertEqual(len(set(ids)), N, "duplicate job ids")
        self.assertEqual(sorted(seed for _, seed in results), list(range(1, N + 1)),
                         "a submission answered with another submission's spec")
        listed, _ = self.d.list_all("limit=7")
        listed_ids = [j["id"] for j in listed]
        self.assertEqual(len(listed_ids), len(set(listed_ids)), "listed twice")
        for jid in ids:
            self.assertIn(jid, listed_ids)
        for jid, seed in results:
            job = self.d.wait_state(jid, daemon.TERMINAL, timeout=120)
            self.assertEqual(job["state"], "succeeded", job)
            self.assertEqual(job["attempt"], 1)
            self.assertEqual(job["spec"]["bvh"]["seed"], seed)
            self.assertIn("image.exr", daemon.artifacts_of(job))
        done, _ = self.d.list_all("state=succeeded&limit=1000")
        self.assertTrue(set(ids) <= {j["id"] for j in done})

    def test_concurrent_reads_while_submitting(self):
        jid = self.d.submit_id(small_spec())

        def work(i):
            if i % 2:
                return self.d.get("/v1/jobs/" + jid).status
            return self.d.get("/v1/jobs?limit=5").status

        self.assertEqual(set(Threads(30, work).run()), {200})
        self.d.wait_state(jid, daemon.TERMINAL, timeout=60)

    def test_idempotency_sequential(self):
        key = {"Idempotency-Key": "seq-" + uuid.uuid4().hex}
        spec = small_spec(time_limit=0.1)
        r1 = self.d.submit(spec, headers=key)
        first = job_id_of(r1)
        r2 = self.d.submit(spec, headers=key, expect=None)
        self.assertEqual(r2.status, 200, r2)
        self.assertEqual(r2.header("idempotent-replayed"), "true")
        self.assertEqual(job_id_of(r2), first)
        # the same spec written differently (member order, defaults spelled out) is the
        # same canonical spec, hence the same job
        same = {"limits": {"time_limit": 0.1}, "render": {"height": 24, "width": 32},
                "scene": "a_flat_mesh2_shadows", "priority": 50}
        r3 = self.d.submit(same, headers=key, expect=None)
        self.assertEqual((r3.status, job_id_of(r3)), (200, first), r3)
        # same key, another body: 422, and no new job
        before = len(self.d.list_all()[0])
        r4 = self.d.submit(small_spec(time_limit=0.2), headers=key, expect=None)
        self.assertEqual(r4.status, 422, r4)
        self.assertTrue(is_problem(r4), r4)
        self.assertTrue(r4.json()["type"].endswith("idempotency-key-reused"), r4)
        self.assertEqual(len(self.d.list_all()[0]), before)
        # no key: two jobs
        a = self.d.submit_id(spec)
        b = self.d.submit_id(spec)
        self.assertNotEqual(a, b)
        for jid in (first, a, b):
            self.assertEqual(self.d.wait_state(jid, daemon.TERMINAL)["state"], "succeeded")

    def test_idempotency_concurrent(self):
        key = {"Idempotency-Key": "conc-" + uuid.uuid4().hex}
        spec = small_spec(time_limit=0.15)
        before = {j["id"] for j in self.d.list_all()[0]}

        def submit(_):
            r = self.d.submit(spec, headers=key, expect=None)
            return r.status, job_id_of(r)

        results = Threads(20, submit).run()
        self.assertEqual(len({jid for _, jid in results}), 1, f"several jobs: {results}")
        statuses = sorted(s for s, _ in results)
        self.assertEqual(statuses, [200] * 19 + [202], statuses)
        after = {j["id"] for j in self.d.list_all()[0]}
        self.assertEqual(after - before, {results[0][1]})
        # concurrent: same key, different bodies -> one job, the others 422
        key2 = {"Idempotency-Key": "conc2-" + uuid.uuid4().hex}

        def submit_varied(i):
            r = self.d.submit(small_spec(time_limit=0.1 + 0.01 * i), headers=key2, expect=None)
            return r.status

        statuses = Threads(10, submit_varied).run()
        self.assertEqual(statuses.count(202), 1, statuses)
        self.assertEqual(statuses.count(422), 9, statuses)
        jid = results[0][1]
        self.assertEqual(self.d.wait_state(jid, daemon.TERMINAL)["state"], "succeeded")

    def test_bad_idempotency_keys(self):
        for k in ("", "x" * 201, "bad\x7fkey"):
            r = self.d.submit(small_spec(), headers={"Idempotency-Key": k}, expect=None)
            self.assertEqual(r.status, 400, f"Idempotency-Key {k[:20]!r}: {r!r}")


if __name__ == "__main__":
    daemon.run_tests()
