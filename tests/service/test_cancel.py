"""bvhoptd: DELETE /v1/jobs/{id} in every state.

queued -> 200 and canceled at once; running -> 202, cancel_requested, then canceled
within a few seconds (the worker checks between optimizer batches); terminal -> 409;
a second cancel is answered like the first (idempotent) and changes nothing.

Usage: python3 test_cancel.py PATH/TO/bvhoptd SOURCE_DIR"""
import os
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, is_problem, long_spec, small_spec  # noqa: E402


class Cancel(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=1).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def delete(self, jid):
        return self.d.request("DELETE", "/v1/jobs/" + jid)

    def test_cancel_queued_and_running(self):
        # one worker: the first long job runs, the second waits behind it
        running = self.d.submit_id(long_spec(seconds=30))
        queued = self.d.submit_id(long_spec(seconds=30))
        self.d.wait_state(running, "running", timeout=20)
        self.assertEqual(self.d.job(queued)["state"], "queued")

        r = self.delete(queued)
        self.assertEqual(r.status, 200, r)
        self.assertEqual(r.json()["id"], queued)
        self.assertEqual(r.json()["state"], "canceled")
        self.assertEqual(self.d.job(queued)["state"], "canceled")
        r = self.delete(queued)  # cancel of a canceled (terminal) job
        self.assertEqual(r.status, 409, r)
        self.assertTrue(is_problem(r), r)
        self.assertTrue(r.json()["type"].endswith("state-conflict"), r)
        self.assertIn("canceled", r.json().get("detail", ""))

        t0 = time.monotonic()
        r = self.delete(running)
        self.assertEqual(r.status, 202, r)
        self.assertIn(r.json()["state"], ("cancel_requested", "canceled"))
        r2 = self.delete(running)  # idempotent while the worker has not stopped yet
        if r2.status == 202:
            self.assertIn(r2.json()["state"], ("cancel_requested", "canceled"))
        else:  # the worker was faster than the second request
            self.assertEqual(r2.status, 409, r2)
            self.assertEqual(self.d.job(running)["state"], "canceled")
        job = self.d.wait_state(running, "canceled", timeout=20)
        self.assertLess(time.monotonic() - t0, 10, "running job took > 10 s to stop")
        self.assertEqual(job["attempt"], 1)
        # canceled means no result: no image recorded
        arts = daemon.artifacts_of(job) or {}
        self.assertNotIn("image.exr", arts)
        r = self.delete(running)
        self.assertEqual(r.status, 409, r)
        # the worker is free again: the next job runs and succeeds
        nxt = self.d.submit_id(small_spec())
        self.assertEqual(self.d.wait_state(nxt, daemon.TERMINAL, timeout=60)["state"],
                         "succeeded")

    def test_cancel_twice_queued_same_answer(self):
        blocker = self.d.submit_id(long_spec(seconds=30))
        self.d.wait_state(blocker, "running", timeout=20)
        jid = self.d.submit_id(small_spec())
        v_before = self.d.job(jid)["version"]
        r1 = self.delete(jid)
        self.assertEqual(r1.status, 200, r1)
        v_after = self.d.job(jid)["version"]
        self.assertGreater(v_after, v_before, "cancel did not bump the version")
        r2 = self.delete(jid)
        self.assertEqual(r2.status, 409, r2)
        self.assertEqual(self.d.job(jid)["version"], v_after, "a refused cancel changed the job")
        r = self.delete(blocker)
        self.assertEqual(r.status, 202, r)
        self.d.wait_state(blocker, "canceled", timeout=20)

    def test_cancel_succeeded(self):
        jid = self.d.submit_id(small_spec())
        job = self.d.wait_state(jid, daemon.TERMINAL, timeout=60)
        self.assertEqual(job["state"], "succeeded")
        r = self.delete(jid)
        self.assertEqual(r.status, 409, r)
        self.assertTrue(is_problem(r), r)
        self.assertIn("succeeded", r.json().get("detail", ""))
        self.assertEqual(self.d.job(jid)["state"], "succeeded")
        self.assertEqual(self.d.get(f"/v1/jobs/{jid}/report").status, 200)

    def test_cancel_unknown(self):
        r = self.delete("0123456789abcdef")
        self.assertEqual(r.status, 404, r)
        self.assertTrue(is_problem(r), r)


if __name__ == "__main__":
    daemon.run_tests()
