"""bvhoptd: slow clients cannot lock others out (issue 10, item 6).

- A connection whose request headers are not all in within --header-timeout (default
  10 s) is closed, however steadily it trickles bytes; meanwhile /healthz answers
  within 1 s.
- Conflicting Content-Length headers, or Content-Length with Transfer-Encoding, get 400
  and the connection closed.
- An aborted upload is logged and counted as 499, not 500, and the daemon goes on.

The 64 trickling connections come from 127.0.0.2 and fill its --per-ip quota (64, the
default); the probes come from 127.0.0.1, as another client would.

Usage: python3 test_slow_clients.py PATH/TO/bvhoptd SOURCE_DIR"""
import json
import os
import re
import select
import socket
import struct
import subprocess
import sys
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon  # noqa: E402
from daemon import Daemon, parse_raw_response  # noqa: E402

N_SLOW = 64
SLOW_ADDR = "127.0.0.2"
SHORT = 3  # --header-timeout of the short-deadline daemon
IDLE = 2   # its --timeout, so that its keep-alive case stays short


def metric(d, name, code=None):
    """A sample of GET /metrics (0 when absent)."""
    text = d.get("/metrics").body.decode()
    label = r'\{code="%s"\}' % code if code is not None else ""
    m = re.search(r"^%s%s (\d+)$" % (re.escape(name), label), text, re.M)
    return int(m.group(1)) if m else 0


def log_events(d, event):
    out = []
    with open(d.err_path, "rb") as f:
        for line in f:
            try:
                ev = json.loads(line)
            except ValueError:
                continue
            if ev.get("event") == event:
                out.append(ev)
    return out


def exchange(port, data, timeout=5):
    """Sends data on a new connection; returns (bytes received, True when the server
    closed the connection before `timeout`)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    chunks = []
    try:
        s.sendall(data)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                c = s.recv(65536)
            except socket.timeout:
                return b"".join(chunks), False
            except ConnectionResetError:
                return b"".join(chunks), True
            if not c:
                return b"".join(chunks), True
            chunks.append(c)
        return b"".join(chunks), False
    finally:
        s.close()


class Trickle:
    """n connections from SLOW_ADDR, each sending a request line, then one header line
    every `interval` seconds, never the blank line that ends the headers. closed[i] is
    the time (since start) the server closed connection i, or None."""

    def __init__(self, port, n, interval, prefix=b""):
        self.t0 = time.monotonic()
        self.socks = []
        for _ in range(n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            s.bind((SLOW_ADDR, 0))
            s.connect(("127.0.0.1", port))
            s.sendall(prefix + b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
            self.socks.append(s)
        self.interval = interval
        self.closed = [None] * n
        self.got = [b""] * n

    def elapsed(self):
        return time.monotonic() - self.t0

    def run(self, until):
        """Trickles until every connection is closed or `until` seconds have passed."""
        next_line = self.interval
        while self.elapsed() < until and None in self.closed:
            live = [s for i, s in enumerate(self.socks) if self.closed[i] is None]
            r, _, _ = select.select(live, [], [], max(0.0, min(next_line, until) - self.elapsed()))
            for s in r:
                self._read(self.socks.index(s))
            if self.elapsed() >= next_line:
                next_line += self.interval
                for i, s in enumerate(self.socks):
                    if self.closed[i] is None:
                        try:
                            s.sendall(b"X-Slow: %d\r\n" % i)
                        except OSError:
                            self.closed[i] = self.elapsed()

    def _read(self, i):
        try:
            c = self.socks[i].recv(65536)
        except OSError:
            c = b""
        self.got[i] += c
        if not c:
            self.closed[i] = self.elapsed()

    def close(self):
        for s in self.socks:
            s.close()


class Prober(threading.Thread):
    """GET /healthz from 127.0.0.1 every 0.2 s on a fresh connection; keeps how long
    each took (None: failed)."""

    def __init__(self, d):
        super().__init__(daemon=True)
        self.d, self.times, self.stop = d, [], threading.Event()

    def run(self):
        while not self.stop.is_set():
            t = time.monotonic()
            try:
                ok = self.d.request("GET", "/healthz", timeout=5).status == 200
            except OSError:
                ok = False
            self.times.append(time.monotonic() - t if ok else None)
            self.stop.wait(0.2)

    def finish(self, test):
        self.stop.set()
        self.join(10)
        test.assertGreater(len(self.times), 5, "too few /healthz probes")
        test.assertNotIn(None, self.times, "a /healthz probe failed")
        test.assertLess(max(self.times), 1.0, f"/healthz too slow: {max(self.times):.3f} s")


class DefaultDeadline(unittest.TestCase):
    """The default deadline (10 s) against 64 clients sending a header line every 5 s:
    their bytes keep MHD's idle timeout (30 s) from ever firing, the deadline does not."""

    def test_help_says_default_10(self):
        out = subprocess.run([daemon.EXE, "--help"], capture_output=True, timeout=10).stdout
        m = re.search(rb"--header-timeout .*?\(default (\d+)\)", out, re.S)
        self.assertIsNotNone(m, out)
        self.assertEqual(int(m.group(1)), 10)

    def test_trickling_closed_at_10_s(self):
        with Daemon(workers=0) as d:
            slow = Trickle(d.port, N_SLOW, 5.0)
            probe = Prober(d)
            probe.start()
            try:
                slow.run(until=9.0)
                self.assertEqual(slow.closed, [None] * N_SLOW, "closed before the deadline")
                slow.run(until=12.5)
            finally:
                slow.close()
            probe.finish(self)
            self.assertNotIn(None, slow.closed, "a trickling connection outlived 12.5 s")
            self.assertGreaterEqual(min(slow.closed), 9.5)
            self.assertEqual(metric(d, "bvhoptd_http_header_timeouts_total"), N_SLOW)


class ShortDeadline(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.d = Daemon(workers=0, extra_args=["--header-timeout", str(SHORT),
                                              "--timeout", str(IDLE)]).start()

    @classmethod
    def tearDownClass(cls):
        cls.d.shutdown()

    def test_trickling_closed_after_deadline(self):
        before = metric(self.d, "bvhoptd_http_header_timeouts_total")
        slow = Trickle(self.d.port, N_SLOW, 0.5)  # far more often than --timeout
        probe = Prober(self.d)
        probe.start()
        try:
            slow.run(until=SHORT + 2.0)
        finally:
            slow.close()
        probe.finish(self)
        self.assertNotIn(None, slow.closed, "a trickling connection outlived the deadline")
        self.assertGreaterEqual(min(slow.closed), SHORT - 0.5)
        self.assertEqual(slow.got, [b""] * N_SLOW, "nothing is sent to a late client")
        self.assertEqual(metric(self.d, "bvhoptd_http_header_timeouts_total") - before, N_SLOW)
        peers = {e.get("peer") for e in log_events(self.d, "header_timeout")}
        self.assertIn(SLOW_ADDR, peers)
        # their --per-ip slots are free again
        s = socket.socket()
        s.bind((SLOW_ADDR, 0))
        s.settimeout(5)
        s.connect(("127.0.0.1", self.d.port))
        s.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        data = b""
        while True:
            c = s.recv(65536)
            if not c:
                break
            data += c
        s.close()
        self.assertEqual((parse_raw_response(data) or (None,))[0], 200, data[:200])

    def test_keep_alive_next_request_has_a_deadline_too(self):
        # After a quick first request, the next one is trickled: closed --timeout +
        # --header-timeout after the first answer. An idle keep-alive connection is
        # closed by the idle timeout, and is no header timeout.
        before = metric(self.d, "bvhoptd_http_header_timeouts_total")
        conns = []
        for _ in range(2):
            c = self.d.connection(timeout=10)
            c.request("GET", "/healthz")
            r = c.getresponse()
            r.read()
            self.assertEqual(r.status, 200)
            conns.append(c)
        t0 = time.monotonic()
        slow, idle = conns[0].sock, conns[1].sock
        slow.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        closed = {}
        while time.monotonic() - t0 < IDLE + SHORT + 2.5 and len(closed) < 2:
            live = [s for s in (slow, idle) if s not in closed]
            r, _, _ = select.select(live, [], [], 0.5)
            for s in r:
                try:
                    data = s.recv(100)
                except OSError:
                    data = b""
                if not data:
                    closed[s] = time.monotonic() - t0
            if slow not in closed:
                try:
                    slow.sendall(b"X-Slow: 1\r\n")
                except OSError:
                    closed[slow] = time.monotonic() - t0
        for c in conns:
            c.close()
        self.assertIn(idle, closed, "an idle keep-alive connection outlived --timeout")
        self.assertLess(closed[idle], IDLE + 1.5)
        self.assertIn(slow, closed, "a trickled keep-alive request outlived its deadline")
        self.assertGreaterEqual(closed[slow], IDLE + SHORT - 0.5)
        self.assertEqual(metric(self.d, "bvhoptd_http_header_timeouts_total") - before, 1)

    def raw_refused(self, data, what):
        got, closed = exchange(self.d.port, data)
        parsed = parse_raw_response(got)
        self.assertIsNotNone(parsed, f"{what}: no response: {got[:200]!r}")
        status, headers, body = parsed
        self.assertEqual(status, 400, f"{what}: {got[:300]!r}")
        self.assertTrue(headers.get("content-type", "").startswith("application/problem+json"))
        self.assertEqual(headers.get("connection", "").lower(), "close", what)
        self.assertTrue(closed, f"{what}: the connection stayed open")
        self.assertEqual(self.d.get("/healthz").status, 200)

    def test_conflicting_content_length(self):
        head = b"POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: text/x-povray\r\n"
        self.raw_refused(head + b"Content-Length: 5\r\nContent-Length: 7\r\n\r\nabcdefg",
                         "two Content-Length values")
        self.raw_refused(b"GET /healthz HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n"
                         b"Content-Length: 3\r\n\r\nabc", "two Content-Length values on a GET")
        # the same value twice is one length (RFC 9110 8.6)
        got, _ = exchange(self.d.port, b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: "
                          b"close\r\nContent-Length: 0\r\nContent-Length: 0\r\n\r\n")
        self.assertEqual((parse_raw_response(got) or (None,))[0], 200, got[:200])

    def test_content_length_with_chunked(self):
        head = b"POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: text/x-povray\r\n"
        body = b"5\r\nabcde\r\n0\r\n\r\n"
        self.raw_refused(head + b"Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n" + body,
                         "Content-Length then Transfer-Encoding")
        self.raw_refused(head + b"Transfer-Encoding: chunked\r\nContent-Length: 5\r\n\r\n" + body,
                         "Transfer-Encoding then Content-Length")

    def test_aborted_upload_is_499(self):
        aborted_before = metric(self.d, "bvhoptd_http_requests_total", 499)
        errors_before = metric(self.d, "bvhoptd_http_requests_total", 500)
        head = (b"POST /v1/scenes HTTP/1.1\r\nHost: x\r\nContent-Type: text/x-povray\r\n"
                b"Content-Length: %d\r\n\r\n" % (1 << 20))
        for reset in (False, True):  # a FIN, then a RST
            s = socket.create_connection(("127.0.0.1", self.d.port))
            s.sendall(head + b"// " + b"x" * 10240)
            time.sleep(0.2)
            if reset:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            s.close()

        def logged():
            return [e for e in log_events(self.d, "request")
                    if e.get("path") == "/v1/scenes" and e.get("status") == 499]

        uploads = os.path.join(self.d.data, "uploads")
        deadline = time.monotonic() + 5
        while (metric(self.d, "bvhoptd_http_requests_total", 499) < aborted_before + 2
               or len(logged()) < 2 or os.listdir(uploads)):
            self.assertLess(time.monotonic(), deadline,
                            "aborted uploads not counted and logged as 499, or their "
                            f"temporary files left: {logged()!r} {os.listdir(uploads)!r}")
            time.sleep(0.05)
        self.assertEqual(metric(self.d, "bvhoptd_http_requests_total", 500), errors_before)
        self.assertTrue(all("aborted" in e for e in logged()), logged())
        self.assertEqual(self.d.get("/healthz").status, 200)


if __name__ == "__main__":
    daemon.run_tests()
