"""bvhoptd: every bad input is refused with the documented status and a problem+json
body, nothing escapes the data folder, and the jobs accepted before still finish.

Usage: python3 test_bad_input.py PATH/TO/bvhoptd SOURCE_DIR"""
import gzip
import io
import os
import signal
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
import unittest
import uuid

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import (Daemon, is_problem, job_id_of, parse_raw_response, raw_http,  # noqa: E402
                    small_spec)

MAX_BODY = 1 << 20

BROKEN_POV = (b"#version 3.7;\n"
              b"camera { location <0, 1, -5> look_at <0, 0, 0> }\n"
              b"light_source { <2, 4, -3> color rgb 1 }\n"
              b"mesh2 {\n"
              b"  vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n"
              b"  face_indices { 1, <0,1,2> }\n"
              b"  pigment { color rgb <1, 0, 0 }\n"
              b"}\n")
GOOD_POV = BROKEN_POV.replace(b"<1, 0, 0 }", b"<1, 0, 0> }")
BROKEN_AT = (7, 32)  # `bvhopt check`: expected ',' or '>' to close the vector, found '}'

MAIN_POV = (b"#version 3.7;\n"
            b"camera { location <0, 1, -5> look_at <0, 0, 0> }\n"
            b"light_source { <2, 4, -3> color rgb 1 }\n"
            b"#include \"parts/tri.inc\"\n")
TRI_INC = (b"mesh2 {\n  vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }\n"
           b"  face_indices { 1, <0,1,2> }\n  pigment { color rgb <1, 0, 0> }\n}\n")


def problem_type(r):
    return r.json().get("type", "").rsplit(":", 1)[-1]


def tar_bytes(entries, gz=False):
    """entries: (name, kind, payload): kind 'file' (payload bytes), 'symlink' or 'hardlink'
    (payload = target), 'dir'."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.GNU_FORMAT) as tf:
        for name, kind, payload in entries:
            ti = tarfile.TarInfo(name)
            ti.mtime = 1700000000
            if kind == "file":
                ti.size = len(payload)
                tf.addfile(ti, io.BytesIO(payload))
            elif kind == "dir":
                ti.type = tarfile.DIRTYPE
                tf.addfile(ti)
            else:
                ti.type = tarfile.SYMTYPE if kind == "symlink" else tarfile.LNKTYPE
                ti.linkname = payload
                tf.addfile(ti)
    data = buf.getvalue()
    return gzip.compress(data) if gz else data


def walk_files(root):
    for dirpath, dirnames, filenames in os.walk(root):
        for n in dirnames + filenames:
            yield os.path.join(dirpath, n)


class BadInput(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=1, max_body=MAX_BODY).start()
        # accepted before the bad requests: must still be there and finish at the end
        cls.accepted = [cls.d.submit_id(small_spec(time_limit=0.3)),
                        cls.d.submit_id(small_spec(scene="demo_gem_trio", time_limit=0.2))]

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def assertProblem(self, r, statuses, slug=None, msg=""):
        if isinstance(statuses, int):
            statuses = (statuses,)
        self.assertIn(r.status, statuses, f"{msg}: {r!r}")
        self.assertTrue(is_problem(r), f"{msg}: not problem+json: {r!r}")
        p = r.json()
        self.assertEqual(p.get("status"), r.status, f"{msg}: problem status")
        self.assertTrue(p.get("title"), f"{msg}: problem without title")
        self.assertTrue(p.get("type", "").startswith("urn:bvhopt:problem:"), f"{msg}: {p}")
        if slug is not None:
            self.assertEqual(problem_type(r), slug, f"{msg}: {p}")
        return p

    def upload(self, body, ctype):
        return self.d.request("POST", "/v1/scenes", body=body, headers={"Content-Type": ctype})

    # -- scenes and specs -------------------------------------------------------------

    def test_broken_pov_is_refused_with_location(self):
        r = self.upload(BROKEN_POV, "text/x-povray")
        self.assertEqual(r.status, 201, f"uploading is not parsing: {r!r}")
        scene_id = r.json()["scene_id"]
        before = len(self.d.list_all()[0])
        # a JSON submit of the uploaded scene and the one-shot form both parse the scene
        # before answering
        for r in (self.d.submit(small_spec(scene=scene_id), expect=None),
                  self.d.request("POST", "/v1/jobs?width=32&height=24", body=BROKEN_POV,
                                 headers={"Content-Type": "text/x-povray"})):
            p = self.assertProblem(r, 422, "invalid-scene", "broken scene")
            self.assertEqual(len(p["errors"]), 1, p)
            e = p["errors"][0]
            self.assertEqual(e["file"], "scene.pov", e)  # relative to the scene's folder
            self.assertEqual((e["line"], e["column"]), BROKEN_AT, e)
            self.assertIn("expected", e["message"])
            self.assertNotIn(self.d.data, r.body.decode(), "a server path in the answer")
        self.assertEqual(len(self.d.list_all()[0]), before, "no job was made")

    def test_bad_specs(self):
        cases = [
            (b'{"scene": "a_flat_mesh2_shadows", ', 400, "invalid-request", None),
            (b'not json at all', 400, "invalid-request", None),
            (b'{"scene": "a_flat_mesh2_shadows", "colour": 1}', 422, "invalid-spec", "colour"),
            (b'{"scene": "a_flat_mesh2_shadows", "render": {"depth": 3}}', 422, "invalid-spec",
             "render.depth"),
            (b'{"scene": "a_flat_mesh2_shadows", "render": {"width": "big"}}', 422,
             "invalid-spec", "render.width"),
            (b'{"scene": "a_flat_mesh2_shadows", "render": {"width": 0}}', 422, "invalid-spec",
             "render.width"),
            (b'{"scene": "a_flat_mesh2_shadows", "bvh": {"builder": "octree"}}', 422,
             "invalid-spec", "bvh.builder"),
            (b'{"scene": "a_flat_mesh2_shadows", "priority": 101}', 422, "invalid-spec",
             "priority"),
            (b'{"render": {"width": 32}}', 422, "invalid-spec", "scene"),
            (b'{"scene": "../../etc/passwd"}', 422, "invalid-spec", "scene"),
            (b'{"scene": "no_such_scene_anywhere"}', 422, "unknown-scene", None),
            (b'{"scene": "' + b"ab" * 32 + b'"}', 422, "unknown-scene", None),
        ]
        for body, status, slug, member in cases:
            r = self.d.request("POST", "/v1/jobs", body=body,
                               headers={"Content-Type": "application/json"})
            p = self.assertProblem(r, status, slug, body.decode())
            if member is not None:
                self.assertIn(member, p.get("detail", ""), f"{body!r}: detail names the member")
        r = self.d.request("POST", "/v1/jobs", body=b"[1, 2]",
                           headers={"Content-Type": "application/json"})
        self.assertProblem(r, (400, 422), None, "a JSON array")

    def test_wrong_content_type(self):
        spec = b'{"scene": "a_flat_mesh2_shadows"}'
        for path, ctype in (("/v1/jobs", "text/plain"), ("/v1/jobs", "application/xml"),
                            ("/v1/scenes", "application/json"), ("/v1/scenes", "image/png")):
            r = self.d.request("POST", path, body=spec, headers={"Content-Type": ctype})
            self.assertProblem(r, 415, "unsupported-media-type", f"POST {path} as {ctype}")
        # no Content-Type at all
        conn = self.d.connection()
        conn.putrequest("POST", "/v1/jobs", skip_accept_encoding=True)
        conn.putheader("Content-Length", str(len(spec)))
        conn.endheaders(spec)
        resp = conn.getresponse()
        self.assertIn(resp.status, (400, 415))
        conn.close()

    # -- ids and names ----------------------------------------------------------------

    def test_unknown_job_id(self):
        jid = "0123456789abcdef"
        for suffix in ("", "/report", "/events", "/artifacts/image.exr"):
            r = self.d.get(f"/v1/jobs/{jid}{suffix}")
            self.assertProblem(r, 404, "not-found", f"GET unknown job{suffix}")
        self.assertProblem(self.d.request("DELETE", "/v1/jobs/" + jid), 404, "not-found", "DELETE")

    def test_malformed_ids_never_serve_files(self):
        bad = ["../../etc/passwd", "%2e%2e%2f%2e%2e%2fetc%2fpasswd", "%2e%2e", "..",
               "..%2f..%2fjobs.db", "ABCDEF0123456789", "0123456789abcdef0", "0123456789abcde",
               "0123456789abcdeg", "0123456789abcde%00", "%00", "x" * 4000,
               "0123456789abcdef%2f..%2f..%2fjobs.db"]
        for b in bad:
            for suffix in ("", "/report", "/artifacts/image.exr"):
                path = f"/v1/jobs/{b}{suffix}"
                r = self.d.get(path)
                self.assertIn(r.status, (400, 404), f"GET {path[:80]}: {r!r}")
                self.assertTrue(is_problem(r), f"GET {path[:80]}: {r!r}")
                self.assertNotIn(b"root:", r.body)
                self.assertNotIn(b"SQLite format 3", r.body)

    def test_artifact_names_never_escape(self):
        jid = self.accepted[0]
        self.d.wait_state(jid, daemon.TERMINAL, timeout=60)
        for name in ("../../jobs.db", "..%2f..%2fjobs.db", "%2e%2e%2f%2e%2e%2fjobs.db",
                     "../../../../../../etc/passwd", ".hidden", "jobs.db", "report.json%00.png",
                     "image.exr/../../../jobs.db", "%2fetc%2fpasswd", "a" * 300):
            path = f"/v1/jobs/{jid}/artifacts/{name}"
            r = self.d.get(path)
            self.assertIn(r.status, (400, 404), f"GET {path[:100]}: {r!r}")
            self.assertTrue(is_problem(r), f"GET {path[:100]}: {r!r}")
            self.assertNotIn(b"SQLite format 3", r.body)
            self.assertNotIn(b"root:", r.body)
        # the raw socket form, with no client-side normalization of the dots
        raw = raw_http(self.d.port, (f"GET /v1/jobs/{jid}/artifacts/../../jobs.db HTTP/1.1\r\n"
                                     f"Host: 127.0.0.1\r\nConnection: close\r\n\r\n").encode())
        parsed = parse_raw_response(raw)
        self.assertIsNotNone(parsed, raw[:200])
        self.assertIn(parsed[0], (400, 404))
        self.assertNotIn(b"SQLite format 3", raw)
        # the real one is served
        self.assertEqual(self.d.get(f"/v1/jobs/{jid}/artifacts/image.exr").status, 200)

    # -- sizes ------------------------------------------------------------------------

    def test_declared_2gb_is_refused_before_the_body(self):
        for path, ctype in (("/v1/scenes", "text/x-povray"), ("/v1/jobs", "application/json"),
                            ("/v1/jobs?width=32", "text/x-povray")):
            head = (f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: {ctype}\r\n"
                    f"Content-Length: 2147483648\r\n\r\n").encode()
            t0 = time.monotonic()
            raw = raw_http(self.d.port, head, timeout=5, read_until_close=False)
            took = time.monotonic() - t0
            parsed = parse_raw_response(raw)
            self.assertIsNotNone(parsed, f"POST {path}: no answer without the body: {raw[:200]!r}")
            status, headers, body = parsed
            self.assertEqual(status, 413, f"POST {path}: {raw[:300]!r}")
            self.assertTrue(headers.get("content-type", "").startswith("application/problem+json"))
            self.assertLess(took, 2.0, f"413 took {took:.2f} s")

    def send_chunked(self, path, ctype, total, chunk=64 * 1024):
        """Streams `total` bytes chunked; returns the parsed response (the server may
        answer and close before the body ends)."""
        import socket
        s = socket.create_connection(("127.0.0.1", self.d.port), timeout=10)
        try:
            s.sendall((f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: {ctype}\r\n"
                       f"Transfer-Encoding: chunked\r\n\r\n").encode())
            payload = (b"// padding\n" * (chunk // 11 + 1))[:chunk]
            sent = 0
            try:
                while sent < total:
                    s.sendall(b"%x\r\n" % len(payload) + payload + b"\r\n")
                    sent += len(payload)
                s.sendall(b"0\r\n\r\n")
            except (BrokenPipeError, ConnectionResetError):
                pass
            data = b""
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and parse_raw_response(data) is None:
                try:
                    c = s.recv(65536)
                except (ConnectionResetError, socket.timeout):
                    break
                if not c:
                    break
                data += c
            return parse_raw_response(data), data
        finally:
            s.close()

    def test_chunked_over_max_body(self):
        parsed, raw = self.send_chunked("/v1/scenes", "text/x-povray", 3 * MAX_BODY)
        self.assertIsNotNone(parsed, f"no answer to an oversized chunked upload: {raw[:200]!r}")
        self.assertEqual(parsed[0], 413, raw[:300])
        self.assertTrue(parsed[1].get("content-type", "").startswith("application/problem+json"))
        parsed, raw = self.send_chunked("/v1/jobs?width=32", "text/x-povray", 2 * MAX_BODY)
        self.assertIsNotNone(parsed, raw[:200])
        self.assertEqual(parsed[0], 413, raw[:300])
        # under the cap the same way of sending works (a comment-only .pov is stored)
        parsed, raw = self.send_chunked("/v1/scenes", "text/x-povray", MAX_BODY // 4)
        self.assertIsNotNone(parsed, raw[:200])
        self.assertEqual(parsed[0], 201, raw[:300])
        # nothing of the refused uploads stays behind
        for p in walk_files(self.d.data):
            if os.path.isfile(p) and not p.endswith((".db", ".db-wal", ".db-shm")):
                self.assertLessEqual(os.path.getsize(p), MAX_BODY, f"{p}: left over from an "
                                     "upload over --max-body")

    # -- tar uploads ------------------------------------------------------------------

    def test_unsafe_tars(self):
        tag = uuid.uuid4().hex[:12]
        outside = os.path.join(tempfile.gettempdir(), f"bvhopt-evil-{tag}.pov")
        ok = ("scene.pov", "file", MAIN_POV.replace(b'#include "parts/tri.inc"\n', TRI_INC))
        cases = {
            "dotdot": [ok, (f"../evil-{tag}.pov", "file", b"evil")],
            "dotdot-nested": [ok, (f"parts/../../evil-{tag}.pov", "file", b"evil")],
            "absolute": [ok, (outside, "file", b"evil")],
            "symlink-out": [ok, ("link", "symlink", "/etc")],
            "symlink-main": [("scene.pov", "symlink", "/etc/passwd")],
            "symlink-relative": [ok, ("up", "symlink", "../../../../../..")],
            "hardlink-out": [ok, ("pw", "hardlink", "/etc/passwd")],
            "symlink-then-write": [ok, ("d", "symlink", os.path.dirname(outside)),
                                   (f"d/evil-{tag}-2.pov", "file", b"evil")],
        }
        for name, entries in cases.items():
            for gz in (False, True):
                body = tar_bytes(entries, gz=gz)
                ctype = "application/gzip" if gz else "application/x-tar"
                r = self.upload(body, ctype)
                self.assertProblem(r, (400, 422), None, f"tar {name} gz={gz}")
                # the one-shot submission refuses it too
                r = self.d.request("POST", "/v1/jobs?width=32&height=24", body=body,
                                   headers={"Content-Type": ctype})
                self.assertProblem(r, (400, 422), None, f"one-shot tar {name} gz={gz}")
        self.assertFalse(os.path.exists(outside), "absolute tar entry was written")
        self.assertFalse(os.path.exists(os.path.join(os.path.dirname(outside),
                                                     f"evil-{tag}-2.pov")))
        for p in walk_files(os.path.dirname(self.d.data)):
            self.assertNotIn("evil", os.path.basename(p), f"extracted: {p}")
        for p in walk_files(self.d.data):
            self.assertFalse(os.path.islink(p), f"a link was extracted: {p}")
        for root in (os.path.dirname(daemon.SRC), tempfile.gettempdir()):
            self.assertFalse(os.path.exists(os.path.join(root, f"evil-{tag}.pov")))

    def test_good_tar_with_include(self):
        body = tar_bytes([("main.pov", "file", MAIN_POV), ("parts", "dir", None),
                          ("parts/tri.inc", "file", TRI_INC)], gz=True)
        r = self.upload(body, "application/gzip")
        self.assertEqual(r.status, 201, r)
        self.assertEqual((r.json()["files"], r.json()["main_file"]), (2, "main.pov"))
        job = self.d.wait_state(self.d.submit_id(small_spec(scene=r.json()["scene_id"])),
                                daemon.TERMINAL, timeout=60)
        self.assertEqual(job["state"], "succeeded", job)
        # a tar with no main .pov is refused, listing what it found
        r = self.upload(tar_bytes([("a.pov", "file", MAIN_POV), ("b.pov", "file", MAIN_POV)]),
                        "application/x-tar")
        p = self.assertProblem(r, 422, "invalid-scene", "two top-level .pov")
        self.assertIn("a.pov", p.get("detail", ""))
        r = self.upload(b"this is not a tar file at all" * 40, "application/x-tar")
        self.assertProblem(r, (400, 422), None, "garbage as tar")

    # -- at the end: nothing above disturbed the accepted jobs ------------------------

    def test_zz_accepted_jobs_finish(self):
        for jid in self.accepted:
            job = self.d.wait_state(jid, daemon.TERMINAL, timeout=60)
            self.assertEqual(job["state"], "succeeded", job)
            self.assertEqual(job["attempt"], 1)
        jobs, _ = self.d.list_all()
        ids = [j["id"] for j in jobs]
        for jid in self.accepted:
            self.assertEqual(ids.count(jid), 1)
        self.assertEqual(self.d.get("/healthz").status, 200)


class QueueFull(unittest.TestCase):
    def test_429_retry_after(self):
        with Daemon(workers=0, max_queue=2) as d:
            key = {"Idempotency-Key": "first-job"}
            first = d.submit_id(small_spec(), headers=key)
            d.submit_id(small_spec(time_limit=0.3))
            r = d.submit(small_spec(time_limit=0.4), expect=None)
            self.assertEqual(r.status, 429, r)
            self.assertTrue(is_problem(r), r)
            self.assertTrue(r.json()["type"].endswith("queue-full"), r)
            self.assertRegex(r.header("retry-after") or "", r"^[1-9][0-9]*$")
            # a replay is answered even when the queue is full
            r = d.submit(small_spec(), headers=key, expect=None)
            self.assertEqual(r.status, 200, r)
            self.assertEqual(job_id_of(r), first)
            # the one-shot form counts against the same cap
            r = d.request("POST", "/v1/jobs?width=32", body=GOOD_POV,
                          headers={"Content-Type": "text/x-povray"})
            self.assertEqual(r.status, 429, r)
            # room again after a cancel
            self.assertEqual(d.request("DELETE", "/v1/jobs/" + first).status, 200)
            d.submit(small_spec(time_limit=0.4))
            self.assertEqual(len(d.list_all("state=queued")[0]), 2)


class Auth(unittest.TestCase):
    def test_bearer_tokens(self):
        tokens = ["tok-" + uuid.uuid4().hex, "second-" + uuid.uuid4().hex]
        with Daemon(workers=1, tokens=tokens) as d:
            spec = small_spec()
            for hdr in ({}, {"Authorization": "Bearer wrong"},
                        {"Authorization": "Bearer " + tokens[0][:-1]},
                        {"Authorization": "Bearer " + tokens[0] + "x"},
                        {"Authorization": tokens[0]},
                        {"Authorization": "Basic " + tokens[0]}):
                r = d.request("POST", "/v1/jobs", body=spec, headers=hdr, auth=False)
                self.assertEqual(r.status, 401, f"{hdr}: {r!r}")
                self.assertTrue(is_problem(r), r)
                self.assertTrue((r.header("www-authenticate") or "").startswith("Bearer"), r)
                r = d.request("GET", "/v1/jobs", headers=hdr, auth=False)
                self.assertEqual(r.status, 401, f"GET /v1/jobs {hdr}: {r!r}")
            self.assertEqual(d.request("GET", "/metrics", auth=False).status, 401)
            self.assertEqual(d.request("GET", "/healthz", auth=False).status, 200)
            self.assertEqual(d.request("GET", "/readyz", auth=False).status, 200)
            r = d.request("POST", "/v1/jobs", body=spec,
                          headers={"Authorization": "Bearer " + tokens[0]}, auth=False)
            self.assertEqual(r.status, 202, r)
            jid = job_id_of(r)
            r = d.request("GET", "/v1/jobs/" + jid,
                          headers={"Authorization": "Bearer " + tokens[1]}, auth=False)
            self.assertEqual(r.status, 200, r)
            self.assertEqual(d.request("GET", "/v1/jobs/" + jid, auth=False).status, 401)
            self.assertEqual(d.wait_state(jid, daemon.TERMINAL)["state"], "succeeded")

    def test_non_loopback_needs_tokens(self):
        with tempfile.TemporaryDirectory() as tmp:
            for listen in ("0.0.0.0:0", "[::]:0"):
                p = subprocess.run([daemon.EXE, "--listen", listen, "--data", tmp,
                                    "--workers", "1"], capture_output=True, timeout=20)
                self.assertNotEqual(p.returncode, 0, f"{listen} without tokens started")
                self.assertIn(b"token", p.stderr.lower(), p.stderr)
                self.assertNotIn(b'"listening"', p.stdout)
        # with tokens the same address is accepted (reached here only through loopback)
        d = Daemon(workers=1, tokens=["t-" + uuid.uuid4().hex], listen="0.0.0.0:0")
        try:
            d.start()
            self.assertEqual(d.get("/v1/jobs").status, 200)
        finally:
            d.close()


class Drain(unittest.TestCase):
    def test_sigterm_drains(self):
        """A job is rendering a big image (not interruptible mid-render) when SIGTERM
        comes: while the daemon drains, submissions are 503 + Retry-After and /readyz is
        503; it exits 0, and after a restart the job is queued again with the same
        attempt, and every job a 202 accepted is there."""
        d = Daemon(workers=1)
        try:
            d.start()
            big = {"scene": "demo_smooth_torus", "render": {"width": 2048, "height": 1536},
                   "bvh": {"optimize": False}}
            jid = d.submit_id(big)
            deadline = time.monotonic() + 30
            while d.job(jid).get("phase") != "rendering":
                self.assertLess(time.monotonic(), deadline, "never reached rendering")
                time.sleep(0.02)
            answers, accepted = [], []
            stop = threading.Event()

            def hammer():
                while not stop.is_set():
                    try:
                        r = d.submit(small_spec(), expect=None)
                        ready = d.get("/readyz", timeout=5)
                    except OSError:
                        break  # the listener is gone
                    answers.append((r.status, r.header("retry-after"), ready.status,
                                    is_problem(r)))
                    if r.status == 202:
                        accepted.append(job_id_of(r))
                    time.sleep(0.01)

            d.proc.send_signal(signal.SIGTERM)
            t = threading.Thread(target=hammer)
            t.start()
            try:
                rc = d.proc.wait(30)
            finally:
                stop.set()
                t.join(10)
            d.proc = None
            self.assertEqual(rc, 0, d.stderr_tail())
            draining = [a for a in answers if a[0] == 503]
            print(f"during the drain: {len(answers)} answers, {len(draining)} x 503, "
                  f"{len(accepted)} x 202", file=sys.stderr)
            if not answers:
                self.skipTest("the daemon stopped before any request reached it")
            first_503 = next((i for i, a in enumerate(answers) if a[0] == 503), len(answers))
            self.assertTrue(all(a[0] == 202 for a in answers[:first_503]), answers)
            for status, retry, ready, problem in draining:
                self.assertRegex(retry or "", r"^[1-9][0-9]*$", "503 without Retry-After")
                self.assertTrue(problem)
                self.assertEqual(ready, 503, "/readyz not 503 while draining")
            self.assertTrue(draining, f"no 503 during a drain of a render: {answers}")
            self.assertLessEqual(len(accepted), 2, f"submissions accepted after SIGTERM: {answers}")

            d.set_workers(0)  # the requeued job stays queued where we can see it
            d.start()
            job = d.job(jid)
            self.assertEqual(job["state"], "queued", job)
            self.assertEqual(job["attempt"], 1, "a graceful stop counted an attempt")
            for a in accepted:
                self.assertEqual(d.job(a)["id"], a)
            self.assertEqual(d.request("DELETE", "/v1/jobs/" + jid).status, 200)
            self.assertEqual(d.job(jid)["state"], "canceled")
            d.stop_checked()
        finally:
            d.close()


if __name__ == "__main__":
    daemon.run_tests()
