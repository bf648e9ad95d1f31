"""Black-box helpers for the bvhoptd integration tests (Python 3 standard library only).

Daemon starts a real bvhoptd on 127.0.0.1 port 0 with a temporary data folder, reads the
one JSON line it prints on stdout ({"event":"listening","address":...,"port":N}), waits
for /healthz, and stops it with SIGTERM (drain) or SIGKILL (crash). restart() starts it
again on the same data folder. request() returns a Response (status, headers, body).

Every test file is its own process: `python3 test_x.py BVHOPTD SOURCE_DIR`. The helpers
read those two arguments (run_tests), so the tests themselves stay unittest cases."""
import ctypes
import hashlib
import http.client
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest
import urllib.parse

EXE = None  # path of bvhoptd (argv[1])
SRC = None  # source tree (argv[2])

JOB_ID_RE = re.compile(r"^[0-9a-f]{16}$")
SCENE_ID_RE = re.compile(r"^[0-9a-f]{64}$")
TERMINAL = ("succeeded", "failed", "canceled")
STATES = ("queued", "running", "cancel_requested") + TERMINAL
EXR_MAGIC = b"\x76\x2f\x31\x01"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# A small job: a bundled 20-triangle scene, a tiny image, a short optimizer limit.
SMALL_SCENE = "a_flat_mesh2_shadows"


def small_spec(scene=SMALL_SCENE, width=32, height=24, time_limit=0.2, **extra):
    spec = {"scene": scene, "render": {"width": width, "height": height},
            "limits": {"time_limit": time_limit}}
    for k, v in extra.items():
        spec[k] = v
    return spec


def long_spec(scene=SMALL_SCENE, seconds=30):
    """A job that stays in `optimizing` for `seconds` (convergence stop off)."""
    return {"scene": scene, "render": {"width": 32, "height": 24},
            "bvh": {"converge": 0},
            "limits": {"time_limit": seconds, "wall_seconds": seconds + 60}}


def _die_with_parent():
    """In the child before exec: SIGKILL it when the test process dies (a CTest timeout
    must not leave daemons behind). Linux prctl(PR_SET_PDEATHSIG); best effort elsewhere."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


class Response:
    def __init__(self, status, reason, headers, body):
        self.status = status
        self.reason = reason
        self.header_list = headers  # [(name, value)] as sent
        self.headers = {k.lower(): v for k, v in headers}
        self.body = body

    def header(self, name, default=None):
        return self.headers.get(name.lower(), default)

    @property
    def content_type(self):
        return (self.header("content-type") or "").split(";")[0].strip().lower()

    def json(self):
        try:
            return json.loads(self.body.decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            raise AssertionError(f"body is not JSON ({e}): {self.body[:300]!r}") from None

    def __repr__(self):
        return f"<{self.status} {self.content_type} {self.body[:400]!r}>"


class Daemon:
    """One bvhoptd process (and its restarts) over one data folder."""

    def __init__(self, workers=1, tokens=None, max_queue=None, max_body=None,
                 listen="127.0.0.1:0", extra_args=(), data_dir=None, scenes=True):
        self.tmp = tempfile.mkdtemp(prefix="bvhoptd-test-")
        self.data = data_dir or os.path.join(self.tmp, "data")
        os.makedirs(self.data, exist_ok=True)
        self.args = ["--listen", listen, "--data", self.data, "--workers", str(workers)]
        if tokens is not None:
            path = os.path.join(self.tmp, "tokens")
            with open(path, "w") as f:
                f.write("".join(t + "\n" for t in tokens))
            self.args += ["--tokens", path]
        if max_queue is not None:
            self.args += ["--max-queue", str(max_queue)]
        if max_body is not None:
            self.args += ["--max-body", str(max_body)]
        if scenes:
            self.args += ["--scenes", os.path.join(SRC, "scenes", "files")]
        self.args += list(extra_args)
        self.token = tokens[0] if tokens else None
        self.proc = None
        self.port = None
        self.n_starts = 0

    def set_workers(self, n):
        """--workers for the next start (e.g. 0 to restart with jobs held queued)."""
        i = self.args.index("--workers")
        self.args[i + 1] = str(n)

    # -- life cycle -------------------------------------------------------------------

    def start(self, timeout=20):
        """Starts bvhoptd and waits until /healthz answers 200. On any failure the process
        is killed (and, for a first start, the temporary folder removed) before raising."""
        assert self.proc is None, "already running"
        try:
            return self._start(timeout)
        except BaseException:
            self.kill()
            if self.n_starts == 1:
                self.close()
            raise

    def _start(self, timeout):
        self.n_starts += 1
        self.out_path = os.path.join(self.tmp, f"stdout.{self.n_starts}")
        self.err_path = os.path.join(self.tmp, f"stderr.{self.n_starts}")
        out = open(self.out_path, "wb")
        err = open(self.err_path, "wb")
        self.proc = subprocess.Popen([EXE] + self.args, stdout=out, stderr=err,
                                     stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent)
        out.close()
        err.close()
        deadline = time.monotonic() + timeout
        line = None
        while time.monotonic() < deadline:
            with open(self.out_path, "rb") as f:
                data = f.read()
            if b"\n" in data:
                line = data.split(b"\n", 1)[0]
                break
            if self.proc.poll() is not None:
                raise AssertionError(f"bvhoptd exited with {self.proc.returncode} before "
                                     f"listening; stderr: {self.stderr_tail()}")
            time.sleep(0.02)
        if line is None:
            raise AssertionError(f"bvhoptd printed no listening line in {timeout} s; "
                                 f"stderr: {self.stderr_tail()}")
        ev = json.loads(line)
        if ev.get("event") != "listening" or not isinstance(ev.get("port"), int) \
                or not 0 < ev["port"] < 65536:
            raise AssertionError(f"unexpected first stdout line (want the bound port): {line!r}")
        self.address = ev.get("address", "127.0.0.1")
        self.port = ev["port"]
        while time.monotonic() < deadline:
            try:
                if self.request("GET", "/healthz", timeout=2).status == 200:
                    return self
            except OSError:
                pass
            if self.proc.poll() is not None:
                raise AssertionError(f"bvhoptd exited with {self.proc.returncode}; "
                                     f"stderr: {self.stderr_tail()}")
            time.sleep(0.05)
        raise AssertionError("bvhoptd never answered /healthz with 200")

    def stop(self, timeout=30):
        """SIGTERM (drain) and wait; returns the exit status."""
        if self.proc is None:
            return None
        self.proc.send_signal(signal.SIGTERM)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            self.proc = None
            raise AssertionError(f"bvhoptd did not exit {timeout} s after SIGTERM")
        self.proc = None
        return rc

    def stop_checked(self, timeout=30):
        """stop(), and fail with the end of stderr unless the exit status is 0."""
        rc = self.stop(timeout)
        if rc != 0:
            raise AssertionError(f"bvhoptd exited {rc} after SIGTERM; stderr:\n"
                                 f"{self.stderr_tail(6000)}")

    def shutdown(self):
        """For tearDownClass: stop_checked(), and remove the temporary folder anyway."""
        try:
            self.stop_checked()
        finally:
            self.close()

    def kill(self):
        """SIGKILL: a crash, as far as the data folder can tell."""
        if self.proc is None:
            return
        self.proc.kill()
        self.proc.wait()
        self.proc = None

    def restart(self, crash=False):
        if crash:
            self.kill()
        else:
            rc = self.stop()
            assert rc == 0, f"bvhoptd exited {rc} after SIGTERM; {self.stderr_tail()}"
        return self.start()

    def close(self):
        try:
            if self.proc is not None:
                self.stop()
        finally:
            if os.environ.get("BVHOPTD_KEEP") is None:
                shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self):
        return self.start()

    def __exit__(self, exc_type, *exc):
        if exc_type is None:
            self.shutdown()  # a clean block must end with a clean stop
        else:
            self.close()

    def stderr_tail(self, n=3000):
        try:
            with open(self.err_path, "rb") as f:
                return f.read()[-n:].decode("utf-8", "replace")
        except (OSError, AttributeError):
            return ""

    # -- HTTP -------------------------------------------------------------------------

    def connection(self, timeout=30):
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)

    def request(self, method, path, body=None, headers=None, timeout=30, auth=True):
        """One request on a fresh connection. body: bytes, str or a dict/list (sent as
        JSON with Content-Type application/json unless headers say otherwise)."""
        hdrs = dict(headers or {})
        if isinstance(body, (dict, list)):
            body = json.dumps(body).encode()
            hdrs.setdefault("Content-Type", "application/json")
        elif isinstance(body, str):
            body = body.encode()
        if auth and self.token is not None:
            hdrs.setdefault("Authorization", "Bearer " + self.token)
        conn = self.connection(timeout)
        try:
            conn.request(method, path, body=body, headers=hdrs)
            r = conn.getresponse()
            data = r.read()
            return Response(r.status, r.reason, r.getheaders(), data)
        except OSError:
            self.raise_if_dead(f"{method} {path[:100]}")
            raise
        finally:
            conn.close()

    def raise_if_dead(self, what):
        """A refused or reset connection: say so plainly when the daemon has died (a
        crash, a sanitizer report), with the end of its stderr."""
        if self.proc is not None and self.proc.poll() is not None:
            raise AssertionError(f"{what}: bvhoptd died (exit {self.proc.returncode}); "
                                 f"stderr:\n{self.stderr_tail(6000)}") from None

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    # -- jobs -------------------------------------------------------------------------

    def submit(self, spec, headers=None, expect=202):
        r = self.request("POST", "/v1/jobs", body=spec, headers=headers)
        if expect is not None and r.status != expect:
            raise AssertionError(f"POST /v1/jobs {spec!r}: expected {expect}, got {r!r}")
        return r

    def submit_id(self, spec, headers=None):
        r = self.submit(spec, headers)
        return job_id_of(r)

    def job(self, job_id):
        r = self.get("/v1/jobs/" + job_id)
        if r.status != 200:
            raise AssertionError(f"GET /v1/jobs/{job_id}: expected 200, got {r!r}")
        return r.json()

    def wait_state(self, job_id, states=TERMINAL, timeout=60):
        """Polls (long-poll where the daemon offers it) until the job is in one of
        `states`; returns the job resource."""
        if isinstance(states, str):
            states = (states,)
        deadline = time.monotonic() + timeout
        last = None
        while True:
            r = self.get(f"/v1/jobs/{job_id}?wait=1", timeout=10)
            if r.status != 200:
                raise AssertionError(f"GET /v1/jobs/{job_id}: {r!r}")
            last = r.json()
            if last.get("state") in states:
                return last
            if time.monotonic() > deadline:
                raise AssertionError(f"job {job_id} not in {states} after {timeout} s: "
                                     f"{last!r}")
            if last.get("state") in TERMINAL:
                raise AssertionError(f"job {job_id} ended {last.get('state')} "
                                     f"(wanted {states}): {last!r}")
            time.sleep(0.05)

    def list_all(self, query=""):
        """Every job through keyset pagination; returns (jobs, pages)."""
        jobs, pages, cursor = [], 0, None
        while True:
            q = query
            if cursor:
                q += ("&" if q else "") + "cursor=" + urllib.parse.quote(cursor, safe="")
            r = self.get("/v1/jobs" + ("?" + q if q else ""))
            if r.status != 200:
                raise AssertionError(f"GET /v1/jobs?{q}: {r!r}")
            page = r.json()
            jobs += list_items(page)
            pages += 1
            cursor = page.get("next_cursor")
            if not cursor:
                return jobs, pages
            if pages > 10000:
                raise AssertionError("pagination does not end")


def job_id_of(r):
    """The job id of a 202/200 submission answer: from the body, cross-checked with
    Location when present."""
    body = r.json()
    jid = body.get("id") or body.get("job_id")
    if not isinstance(jid, str) or not JOB_ID_RE.match(jid):
        raise AssertionError(f"submission answer has no well-formed id: {r!r}")
    loc = r.header("location")
    if loc is not None and urllib.parse.urlsplit(loc).path != "/v1/jobs/" + jid:
        raise AssertionError(f"Location {loc!r} does not name job {jid}")
    return jid


def list_items(page):
    for key in ("jobs", "items", "data"):
        if isinstance(page.get(key), list):
            return page[key]
    raise AssertionError(f"job list has no jobs array: {page!r}")


def artifacts_of(obj):
    """{name: {"bytes": n, "sha256": h, ...}} from a job resource or report, whichever
    form (list of objects with name, or object keyed by name) it uses."""
    arts = obj.get("artifacts")
    if isinstance(arts, list):
        return {a["name"]: a for a in arts}
    if isinstance(arts, dict):
        return {k: (v if isinstance(v, dict) else {"bytes": v}) for k, v in arts.items()}
    return None


def is_problem(r):
    return r.content_type == "application/problem+json"


def raw_http(port, data, timeout=10, read_until_close=True):
    """Sends raw bytes on a new socket and returns what comes back (bytes) until the
    server closes or `timeout` passes."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    try:
        s.sendall(data)
        chunks = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                c = s.recv(65536)
            except socket.timeout:
                break
            if not c:
                break
            chunks.append(c)
            if not read_until_close and parse_raw_response(b"".join(chunks)) is not None:
                break
        return b"".join(chunks)
    finally:
        s.close()


def parse_raw_response(data):
    """(status, headers dict, body) of a complete raw HTTP/1.1 response, or None."""
    head, sep, rest = data.partition(b"\r\n\r\n")
    if not sep:
        return None
    lines = head.decode("latin-1").split("\r\n")
    m = re.match(r"HTTP/1\.[01] (\d{3})", lines[0])
    if not m:
        return None
    headers = {}
    for ln in lines[1:]:
        k, _, v = ln.partition(":")
        headers[k.strip().lower()] = v.strip()
    n = headers.get("content-length")
    if n is not None and len(rest) < int(n):
        return None
    return int(m.group(1)), headers, rest


def sha256_file(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def run_tests():
    """Entry point of each test file: argv = BVHOPTD SOURCE_DIR [unittest args]."""
    global EXE, SRC
    if len(sys.argv) < 3:
        sys.exit(f"usage: {sys.argv[0]} PATH/TO/bvhoptd SOURCE_DIR [unittest args]")
    EXE = os.path.abspath(sys.argv[1])
    SRC = os.path.abspath(sys.argv[2])
    if not os.access(EXE, os.X_OK):
        sys.exit(f"{EXE}: not an executable")
    argv = [sys.argv[0]] + sys.argv[3:]
    unittest.main(module="__main__", argv=argv, verbosity=2)


class Threads:
    """Runs fn(i) for i in range(n) on n threads at once; returns results in order and
    re-raises the first exception."""

    def __init__(self, n, fn):
        self.n, self.fn = n, fn

    def run(self):
        results = [None] * self.n
        errors = []
        barrier = threading.Barrier(self.n)

        def body(i):
            try:
                barrier.wait(10)
                results[i] = self.fn(i)
            except BaseException as e:  # noqa: BLE001 - reported below
                errors.append(e)

        ts = [threading.Thread(target=body, args=(i,)) for i in range(self.n)]
        for t in ts:
            t.start()
        for t in ts:
            t.join(120)
        if errors:
            raise errors[0]
        return results
