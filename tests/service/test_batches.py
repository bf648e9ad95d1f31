#!/usr/bin/env python3
"""POST /v1/batches is one transaction with Idempotency-Key: a retried request answers
the batch it made (200, Idempotent-Replayed), a reused key with another body is refused,
a batch that does not fit the queue leaves nothing queued, an accepted batch survives a
kill -9, and batches written as files by earlier versions are still served."""
import json
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, is_problem, small_spec  # noqa: E402


def batch_body(n=2, time_limit=0.2):
    return {"jobs": [{"name": f"job{i}", "spec": small_spec(time_limit=time_limit + 0.01 * i)}
                     for i in range(n)],
            "thresholds": {"cost_fail_pct": 2}}


def post_batch(d, body, key=None):
    headers = {"Content-Type": "application/json"}
    if key is not None:
        headers["Idempotency-Key"] = key
    text = body if isinstance(body, (bytes, str)) else json.dumps(body)
    return d.request("POST", "/v1/batches", body=text, headers=headers)


def job_ids(r):
    return [j["id"] for j in r.json()["jobs"]]


class Batches(unittest.TestCase):
    def test_idempotency_key(self):
        with Daemon(workers=0) as d:
            body = batch_body(3)
            first = post_batch(d, body, key="nightly-2026-12-20")
            self.assertEqual(first.status, 202, first)
            self.assertIsNone(first.header("idempotent-replayed"))
            bid = first.json()["id"]
            self.assertEqual(first.header("location"), "/v1/batches/" + bid)
            self.assertEqual([j["name"] for j in first.json()["jobs"]], ["job0", "job1", "job2"])
            # the same request again, spaced differently and with members reordered
            text = json.dumps({"thresholds": body["thresholds"], "jobs": body["jobs"]}, indent=3)
            again = post_batch(d, text, key="nightly-2026-12-20")
            self.assertEqual(again.status, 200, again)
            self.assertEqual(again.header("idempotent-replayed"), "true")
            self.assertEqual(again.json()["id"], bid)
            self.assertEqual(job_ids(again), job_ids(first))
            self.assertEqual(len(d.list_all()[0]), 3, "a replay queued jobs")
            # the key with another body
            other = post_batch(d, batch_body(2), key="nightly-2026-12-20")
            self.assertEqual(other.status, 422, other)
            self.assertTrue(is_problem(other) and
                            other.json()["type"].endswith(":idempotency-key-reused"), other)
            self.assertEqual(len(d.list_all()[0]), 3)
            # keys of batches and of jobs do not collide
            r = d.submit(small_spec(), headers={"Idempotency-Key": "nightly-2026-12-20"})
            self.assertEqual(r.status, 202, r)
            for bad in ("", "x" * 201, "caf\u00e9".encode().decode("latin-1")):
                r = post_batch(d, batch_body(1), key=bad)
                self.assertEqual(r.status, 400, f"key {bad!r}: {r!r}")
            self.assertEqual(len(d.list_all()[0]), 4)
            # the jobs of a batch list in batch order
            listed = [j["id"] for j in d.list_all()[0]]
            self.assertEqual(listed[:3], job_ids(first))

    def test_all_or_nothing_under_the_queue_cap(self):
        with Daemon(workers=0, max_queue=4) as d:
            d.submit_id(small_spec())
            r = post_batch(d, batch_body(4))
            self.assertEqual(r.status, 429, r)
            self.assertTrue(r.json()["type"].endswith(":queue-full"), r)
            self.assertEqual(len(d.list_all()[0]), 1, "part of a refused batch stayed queued")
            r = post_batch(d, batch_body(3))
            self.assertEqual(r.status, 202, r)
            self.assertEqual(len(d.list_all()[0]), 4)

    def test_survives_kill_and_runs(self):
        with Daemon(workers=0) as d:
            r = post_batch(d, batch_body(2), key="k")
            self.assertEqual(r.status, 202, r)
            bid, ids = r.json()["id"], job_ids(r)
            d.kill()
            d.set_workers(1)
            d.start()
            r = d.get("/v1/batches/" + bid)
            self.assertEqual(r.status, 200, r)
            self.assertEqual(job_ids(r), ids)
            replay = post_batch(d, batch_body(2), key="k")
            self.assertEqual((replay.status, replay.json()["id"]), (200, bid), replay)
            for jid in ids:
                job = d.wait_state(jid, daemon.TERMINAL, timeout=60)
                self.assertEqual(job["state"], "succeeded", job)
            r = d.get(f"/v1/batches/{bid}")
            self.assertEqual(r.json()["state"], "finished", r)
            r = d.get(f"/v1/batches/{bid}/report")
            self.assertEqual(r.status, 200, r)

    def test_batch_files_of_earlier_versions(self):
        with Daemon(workers=1) as d:
            jid = d.submit_id(small_spec())
            d.wait_state(jid, daemon.TERMINAL, timeout=60)
            legacy = "00112233aabbccdd"
            with open(os.path.join(d.data, "batches", legacy + ".json"), "w") as f:
                json.dump({"id": legacy, "created_at": 1797766448528,
                           "jobs": [{"name": "old", "id": jid}],
                           "thresholds": {"cost_fail_pct": 2}}, f)
            r = d.get("/v1/batches/" + legacy)
            self.assertEqual(r.status, 200, r)
            self.assertEqual([(j["name"], j["id"], j["state"]) for j in r.json()["jobs"]],
                             [("old", jid, "succeeded")])
            self.assertEqual(d.get(f"/v1/batches/{legacy}/report").status, 200)
            self.assertEqual(d.get("/v1/batches/0000000000000000").status, 404)


if __name__ == "__main__":
    daemon.run_tests()
