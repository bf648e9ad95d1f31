#!/usr/bin/env python3
"""Retention: DELETE /v1/jobs/{id}?purge=true removes an ended job's files now;
--retain-days removes ended jobs' files and unused uploads past that age; --max-disk
removes ended jobs' files oldest first until DATA fits. The job rows stay, marked
artifacts_expired, and their files answer 410."""
import os
import sqlite3
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, small_spec  # noqa: E402

DAY_MS = 86400 * 1000

POV = (b"#version 3.7;\n"
       b"camera { location <0, 1, -5> look_at <0, 0, 0> }\n"
       b"light_source { <2, 4, -3> color rgb 1 }\n"
       b"mesh2 { vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n"
       b"  face_indices { 1, <0,1,2> } pigment { color rgb <1, 0, 0> } }\n")


def disk_bytes(root):
    """What the sweeper counts: blocks on disk of the regular files under root."""
    total = 0
    for dirpath, _, files in os.walk(root):
        for f in files:
            st = os.lstat(os.path.join(dirpath, f))
            total += st.st_blocks * 512
    return total


def upload(d, body):
    r = d.request("POST", "/v1/scenes", body=body, headers={"Content-Type": "text/x-povray"})
    assert r.status in (200, 201), r
    return r.json()["scene_id"]


def run_jobs(d, specs):
    ids = [d.submit_id(s) for s in specs]
    for jid in ids:
        job = d.wait_state(jid, daemon.TERMINAL, timeout=60)
        assert job["state"] == "succeeded", job
    return ids


def wait_expired(d, ids, timeout=20):
    deadline = time.time() + timeout
    while True:
        jobs = {j: d.job(j) for j in ids}
        if all(j["artifacts_expired"] for j in jobs.values()):
            return jobs
        if time.time() > deadline:
            raise AssertionError(f"not expired in {timeout} s: {jobs}")
        time.sleep(0.1)


class Purge(unittest.TestCase):
    def test_purge(self):
        with Daemon(workers=1) as d:
            jid, = run_jobs(d, [small_spec()])
            folder = os.path.join(d.data, "jobs", jid)
            job = d.job(jid)
            self.assertFalse(job["artifacts_expired"])
            names = [a["name"] for a in job["artifacts"]]
            self.assertIn("report.json", names)
            self.assertEqual(d.request("DELETE", f"/v1/jobs/{jid}?purge=maybe").status, 400)
            r = d.request("DELETE", f"/v1/jobs/{jid}?purge=true")
            self.assertEqual(r.status, 200, r)
            self.assertTrue(r.json()["artifacts_expired"], r)
            self.assertEqual(r.json()["state"], "succeeded", "a purge keeps the job's outcome")
            self.assertEqual(r.json()["artifacts"], [])
            self.assertFalse(os.path.exists(folder), "the job's folder is still there")
            for path in (f"/v1/jobs/{jid}/report", f"/v1/jobs/{jid}/artifacts/{names[0]}"):
                r = d.get(path)
                self.assertEqual(r.status, 410, f"{path}: {r!r}")
                self.assertTrue(r.json()["type"].endswith(":artifacts-expired"), r)
            self.assertEqual(d.request("DELETE", f"/v1/jobs/{jid}?purge=true").status, 200)
            self.assertEqual(d.request("DELETE", "/v1/jobs/0123456789abcdef?purge=true").status,
                             404)
            listed = {j["id"]: j for j in d.list_all()[0]}
            self.assertTrue(listed[jid]["artifacts_expired"])

    def test_purge_refuses_a_job_that_has_not_ended(self):
        with Daemon(workers=0) as d:
            jid = d.submit_id(small_spec())
            r = d.request("DELETE", f"/v1/jobs/{jid}?purge=true")
            self.assertEqual(r.status, 409, r)
            self.assertEqual(d.job(jid)["state"], "queued")
            self.assertFalse(d.job(jid)["artifacts_expired"])


class RetainDays(unittest.TestCase):
    def test_age(self):
        with Daemon(workers=1) as d:
            kept_scene = upload(d, POV)
            old_unused = upload(d, POV.replace(b"rgb 1", b"rgb 0.5"))
            new_unused = upload(d, POV.replace(b"rgb 1", b"rgb 0.25"))
            old1, old2, recent = run_jobs(d, [small_spec(), small_spec(time_limit=0.21),
                                              small_spec(scene=kept_scene)])
            d.stop_checked()
            # two jobs ended three days ago; two uploads are three days old
            db = sqlite3.connect(os.path.join(d.data, "jobs.db"))
            then = int(time.time() * 1000) - 3 * DAY_MS
            db.execute("UPDATE jobs SET updated_at = ? WHERE id IN (?, ?)", (then, old1, old2))
            db.commit()
            db.close()
            for sid in (kept_scene, old_unused):
                os.utime(os.path.join(d.data, "scenes", sid), (then / 1000, then / 1000))
            d.args += ["--retain-days", "2"]
            d.start()
            wait_expired(d, [old1, old2])
            self.assertFalse(d.job(recent)["artifacts_expired"])
            self.assertEqual(d.get(f"/v1/jobs/{recent}/report").status, 200)
            for jid in (old1, old2):
                self.assertFalse(os.path.exists(os.path.join(d.data, "jobs", jid)))
                self.assertEqual(d.get(f"/v1/jobs/{jid}/report").status, 410)
            scenes = os.path.join(d.data, "scenes")
            deadline = time.time() + 10
            while os.path.exists(os.path.join(scenes, old_unused)) and time.time() < deadline:
                time.sleep(0.1)
            self.assertFalse(os.path.exists(os.path.join(scenes, old_unused)),
                             "an old upload no job uses is still there")
            self.assertTrue(os.path.isdir(os.path.join(scenes, kept_scene)),
                            "an upload a kept job uses was removed")
            self.assertTrue(os.path.isdir(os.path.join(scenes, new_unused)),
                            "a recent upload was removed")
            # re-uploading a stored scene renews it
            self.assertEqual(upload(d, POV), kept_scene)
            self.assertGreater(os.stat(os.path.join(scenes, kept_scene)).st_mtime,
                               time.time() - 60)


class MaxDisk(unittest.TestCase):
    def test_oldest_first(self):
        with Daemon(workers=1, extra_args=["--sweep-interval", "1"]) as d:
            ids = run_jobs(d, [small_spec(time_limit=0.2 + 0.01 * i) for i in range(4)])
            d.stop_checked()
            sizes = [disk_bytes(os.path.join(d.data, "jobs", j)) for j in ids]
            total = disk_bytes(os.path.join(d.data, "jobs")) + \
                disk_bytes(os.path.join(d.data, "scenes"))
            self.assertTrue(all(s > 0 for s in sizes), sizes)
            # room for all but about one and a half jobs: the two oldest must go
            cap = total - sizes[0] - sizes[1] // 2
            d.args += ["--max-disk", str(cap)]
            d.start()
            wait_expired(d, ids[:2])
            time.sleep(1.5)  # a sweep or two more: nothing else goes
            for jid in ids[2:]:
                self.assertFalse(d.job(jid)["artifacts_expired"], jid)
                self.assertTrue(os.path.isdir(os.path.join(d.data, "jobs", jid)))
            used = disk_bytes(os.path.join(d.data, "jobs")) + \
                disk_bytes(os.path.join(d.data, "scenes"))
            self.assertLessEqual(used, cap)
            # a new job past the cap: the oldest ended job goes next, not the new one
            new, = run_jobs(d, [small_spec(width=64, height=48)])
            wait_expired(d, [ids[2]], timeout=10)
            self.assertFalse(d.job(new)["artifacts_expired"])


if __name__ == "__main__":
    daemon.run_tests()
