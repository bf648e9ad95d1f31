"""bvhoptd: long-poll (GET /v1/jobs/{id}?wait=N) and the events of a job (JSON and SSE).

Usage: python3 test_longpoll.py PATH/TO/bvhoptd SOURCE_DIR"""
import json
import os
import signal
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, Threads, is_problem, long_spec, small_spec  # noqa: E402


def timed_get(d, path, headers=None, timeout=40):
    t0 = time.monotonic()
    r = d.get(path, headers=headers, timeout=timeout)
    return r, time.monotonic() - t0


class LongPoll(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # one worker, kept busy by a long job: jobs submitted after it stay queued
        cls.d = Daemon(workers=1).start()
        cls.blocker = cls.d.submit_id(long_spec(seconds=60))
        cls.d.wait_state(cls.blocker, "running", timeout=20)

    @classmethod
    def tearDownClass(cls):
        cls.d.request("DELETE", "/v1/jobs/" + cls.blocker)
        cls.d.shutdown()

    def later(self, seconds, fn):
        t = threading.Timer(seconds, fn)
        t.start()
        self.addCleanup(t.cancel)
        return t

    def test_wakes_on_change_of_queued_job(self):
        jid = self.d.submit_id(small_spec())
        self.assertEqual(self.d.job(jid)["state"], "queued")
        self.later(0.5, lambda: self.d.request("DELETE", "/v1/jobs/" + jid))
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=10")
        self.assertEqual(r.status, 200, r)
        self.assertEqual(r.json()["state"], "canceled")
        self.assertGreater(took, 0.3, "answered before the change: did it wait at all?")
        self.assertLess(took, 3.0, f"long-poll answered {took:.2f} s after a change at 0.5 s")

    def test_wakes_with_if_none_match(self):
        jid = self.d.submit_id(small_spec())
        etag = self.d.get("/v1/jobs/" + jid).header("etag")
        self.later(0.5, lambda: self.d.request("DELETE", "/v1/jobs/" + jid))
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=10", headers={"If-None-Match": etag})
        self.assertEqual(r.status, 200, r)
        self.assertNotEqual(r.header("etag"), etag)
        self.assertLess(took, 3.0)
        # If-None-Match naming an older version: the answer is immediate
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=10", headers={"If-None-Match": etag})
        self.assertEqual(r.status, 200)
        self.assertLess(took, 1.0)

    def test_wakes_on_running_job(self):
        etag = self.d.get("/v1/jobs/" + self.blocker).header("etag")
        r, took = timed_get(self.d, f"/v1/jobs/{self.blocker}?wait=2",
                            headers={"If-None-Match": etag})
        # a running job changes (progress) or not; either way the answer is consistent
        if r.status == 304:
            self.assertGreater(took, 1.9)
            self.assertEqual(r.header("etag"), etag)
        else:
            self.assertEqual(r.status, 200, r)
            self.assertNotEqual(r.header("etag"), etag)

    def test_terminal_job_answers_at_once(self):
        jid = self.d.submit_id(small_spec())
        self.d.request("DELETE", "/v1/jobs/" + jid)
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=10")
        self.assertEqual((r.status, r.json()["state"]), (200, "canceled"))
        self.assertLess(took, 1.0, f"terminal job long-polled {took:.2f} s")
        etag = r.header("etag")
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=10", headers={"If-None-Match": etag})
        self.assertEqual(r.status, 304, r)
        self.assertLess(took, 1.0, f"terminal job long-polled {took:.2f} s with If-None-Match")

    def test_no_change_times_out_with_same_etag(self):
        jid = self.d.submit_id(small_spec())
        etag = self.d.get("/v1/jobs/" + jid).header("etag")
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=1")
        self.assertEqual(r.status, 200, r)
        self.assertEqual(r.header("etag"), etag)
        self.assertEqual(r.json()["state"], "queued")
        self.assertGreater(took, 0.9)
        self.assertLess(took, 2.5)
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=1", headers={"If-None-Match": etag})
        self.assertEqual(r.status, 304, r)
        self.assertEqual(r.header("etag"), etag)
        self.assertGreater(took, 0.9)
        self.assertLess(took, 2.5)
        r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=0")
        self.assertEqual(r.status, 200)
        self.assertLess(took, 1.0)
        self.d.request("DELETE", "/v1/jobs/" + jid)

    def test_bad_wait(self):
        jid = self.d.submit_id(small_spec())
        for w in ("31", "-1", "abc", "1.5", ""):
            r = self.d.get(f"/v1/jobs/{jid}?wait={w}")
            self.assertEqual(r.status, 400, f"wait={w!r}: {r!r}")
            self.assertTrue(is_problem(r))
        self.d.request("DELETE", "/v1/jobs/" + jid)

    def test_many_waiters_all_wake(self):
        jid = self.d.submit_id(small_spec())
        self.later(1.0, lambda: self.d.request("DELETE", "/v1/jobs/" + jid))

        def wait(_):
            r, took = timed_get(self.d, f"/v1/jobs/{jid}?wait=15")
            return r.status, r.json()["state"], took

        results = Threads(24, wait).run()
        for status, state, took in results:
            self.assertEqual((status, state), (200, "canceled"))
            self.assertLess(took, 4.0, f"a waiter woke after {took:.2f} s")
        # the daemon still answers at once afterwards (no thread left blocked)
        r, took = timed_get(self.d, "/healthz")
        self.assertLess(took, 1.0)


class Events(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=1).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def check_events(self, events, jid, final="succeeded"):
        types = [e["type"] for e in events]
        self.assertIn("phase", types)
        self.assertIn("sample", types)
        self.assertEqual(events[-1]["type"], "state", events[-3:])
        self.assertEqual(events[-1]["state"], final)
        report = self.d.get(f"/v1/jobs/{jid}/report").json()
        lowest = min(p[3] for p in report["optimizer"]["series"])
        last_t, best = -1.0, float("inf")
        phases = []
        for e in events:
            self.assertGreaterEqual(e["t"], last_t - 1e-9, "events out of order")
            last_t = e["t"]
            if e["type"] == "sample":
                self.assertLessEqual(e["best_cost"], best + 1e-12, "best cost rose")
                self.assertLessEqual(e["best_cost"], e["cost"] + 1e-12)
                # the lowest cost so far can't be below the lowest the optimizer reached
                self.assertGreaterEqual(e["best_cost"], lowest - 1e-9,
                                        f"sample best_cost {e['best_cost']} below the run's "
                                        f"lowest cost {lowest}: {e}")
                best = e["best_cost"]
            elif e["type"] == "phase":
                self.assertTrue(0 <= e["progress"] <= 1, e)
                phases.append(e["phase"])
        for p in ("parsing", "building", "optimizing", "rendering"):
            self.assertIn(p, phases)
        self.assertLess(phases.index("parsing"), phases.index("rendering"))

    def test_events_json_after_the_job(self):
        spec = small_spec(time_limit=0.3)
        spec["bvh"] = {"converge": 0}  # run the whole 0.3 s: many samples
        jid = self.d.submit_id(spec)
        self.d.wait_state(jid, daemon.TERMINAL, timeout=60)
        r = self.d.get(f"/v1/jobs/{jid}/events")
        self.assertEqual(r.status, 200, r)
        self.assertEqual(r.content_type, "application/json")
        events = r.json()
        self.check_events(events, jid)
        # decimation as documented: every sample until 2048 are kept, then the stride
        # doubles every 2048 kept, at most 16384 in all
        samples = [e for e in events if e["type"] == "sample"]
        batches = self.d.get(f"/v1/jobs/{jid}/report").json()["optimizer"]["batches"]
        self.assertLessEqual(len(samples), min(batches, 16384))
        self.assertGreaterEqual(len(samples), min(batches, 2048))
        self.assertEqual([e["batch"] for e in samples[:2048]],
                         list(range(1, min(batches, 2048) + 1)))
        if batches > 4096:
            self.assertEqual(samples[2049]["batch"] - samples[2048]["batch"], 2,
                             "stride 2 after 2048 kept samples")

    def test_sse_stream_until_terminal(self):
        spec = small_spec(time_limit=0.5)
        spec["bvh"] = {"converge": 0}
        jid = self.d.submit_id(spec)
        conn = self.d.connection(timeout=60)
        conn.request("GET", f"/v1/jobs/{jid}/events", headers={"Accept": "text/event-stream"})
        resp = conn.getresponse()
        self.assertEqual(resp.status, 200)
        self.assertEqual(resp.getheader("content-type", "").split(";")[0], "text/event-stream")
        t0 = time.monotonic()
        events, cur = [], {}
        while time.monotonic() - t0 < 60:
            line = resp.readline()
            if not line:
                break  # the stream ended (after the terminal state event)
            line = line.decode("utf-8").rstrip("\r\n")
            if line == "":
                if "data" in cur:
                    ev = json.loads(cur["data"])
                    self.assertEqual(ev["type"], cur.get("event", ev["type"]))
                    events.append(ev)
                cur = {}
            elif line.startswith(":"):
                continue
            else:
                k, _, v = line.partition(":")
                v = v[1:] if v.startswith(" ") else v
                cur[k] = cur[k] + "\n" + v if k in cur and k == "data" else v
        conn.close()
        self.assertTrue(events, "no events streamed")
        self.check_events(events, jid)
        self.assertEqual(self.d.job(jid)["state"], "succeeded")


class EventsAfterRestart(unittest.TestCase):
    """A job's events outlive the daemon's in-memory log: after a restart they are rebuilt
    from the job's report.json and convergence.json."""

    def read_sse(self, d, jid):
        conn = d.connection(timeout=30)
        conn.request("GET", f"/v1/jobs/{jid}/events", headers={"Accept": "text/event-stream"})
        resp = conn.getresponse()
        self.assertEqual(resp.status, 200)
        events, data = [], None
        for raw in resp:  # ends when the daemon ends the stream
            line = raw.decode("utf-8").rstrip("\r\n")
            if line.startswith("data: "):
                data = line[6:]
            elif line == "" and data is not None:
                events.append(json.loads(data))
                data = None
        conn.close()
        return events

    def test_events_rebuilt_after_restart(self):
        d = Daemon(workers=1)
        try:
            d.start()
            spec = small_spec(time_limit=0.3)
            spec["bvh"] = {"converge": 0}
            jid = d.submit_id(spec)
            d.wait_state(jid, daemon.TERMINAL, timeout=60)
            live = d.get(f"/v1/jobs/{jid}/events").json()
            conv = json.loads(d.get(f"/v1/jobs/{jid}/artifacts/convergence.json").body)
            report = d.get(f"/v1/jobs/{jid}/report").json()
            d.restart()
            for stored in (d.get(f"/v1/jobs/{jid}/events").json(), self.read_sse(d, jid)):
                self.assertEqual(stored[-1], {"type": "state", "t": 0.0, "state": "succeeded",
                                              "reason": None})
                phases = [e["phase"] for e in stored if e["type"] == "phase"]
                self.assertEqual(phases, [e["phase"] for e in live if e["type"] == "phase"])
                self.assertEqual(phases, [p["name"] for p in report["phases"]
                                          if p["status"] == "run"])
                cols = conv["columns"]
                samples = [e for e in stored if e["type"] == "sample"]
                points = conv["points"]
                self.assertEqual([e["batch"] for e in samples],
                                 [p[cols.index("batch")] for p in points])
                for e, p in zip(samples, points):  # the daemon prints 12 digits
                    self.assertAlmostEqual(e["cost"], p[cols.index("cost")], delta=1e-9 * e["cost"])
                    self.assertAlmostEqual(e["best_cost"], p[cols.index("best_cost")],
                                           delta=1e-9 * e["cost"])
                self.assertGreater(len(samples), 10)
                ts = [e["t"] for e in stored[:-1]]
                self.assertEqual(ts, sorted(ts), "events out of order")
                opt = next(e for e in stored if e.get("phase") == "optimizing")
                self.assertGreaterEqual(samples[0]["t"], opt["t"])
                for e in stored:
                    if e["type"] == "phase":
                        self.assertTrue(0 <= e["progress"] <= 1, e)
        finally:
            d.close()


class StopWithWaiters(unittest.TestCase):
    def test_sigterm_resumes_suspended_long_polls(self):
        d = Daemon(workers=1)
        try:
            d.start()
            blocker = d.submit_id(long_spec(seconds=60))
            d.wait_state(blocker, "running", timeout=20)
            jid = d.submit_id(small_spec())
            done = []

            def poll():
                try:
                    r = d.get(f"/v1/jobs/{jid}?wait=30", timeout=40)
                    done.append(r.status)
                except OSError as e:
                    done.append(repr(e))

            t = threading.Thread(target=poll)
            t.start()
            time.sleep(0.5)
            t0 = time.monotonic()
            d.proc.send_signal(signal.SIGTERM)
            rc = d.proc.wait(20)
            d.proc = None
            t.join(20)
            self.assertEqual(rc, 0, d.stderr_tail())
            self.assertLess(time.monotonic() - t0, 10, "suspended long-poll held up the stop")
            self.assertFalse(t.is_alive(), "long-poll client still waiting after the stop")
            self.assertEqual(len(done), 1)
        finally:
            d.close()


if __name__ == "__main__":
    daemon.run_tests()
