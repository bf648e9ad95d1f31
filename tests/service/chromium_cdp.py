"""A page of a real headless Chromium driven over the DevTools protocol, for the tests
that must watch a page change (test_ui.py: a job followed live). Python 3 standard
library only: a minimal WebSocket client (text frames, client-masked, no extensions).
Chromium binds its DevTools port on 127.0.0.1 (port 0: it writes the port it got to
DevToolsActivePort in its profile folder), and is started on a fresh profile with its
background networking off."""
import base64
import http.client
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import tempfile
import time


class Cdp:
    """A page of a headless Chromium driven over the DevTools protocol (a minimal
    WebSocket client: text frames, client-masked, no extensions)."""

    def __init__(self, chromium, timeout=30, preexec_fn=None):
        self.profile = tempfile.mkdtemp(prefix="bvhopt-ui-cdp-")
        self.proc = subprocess.Popen(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
             "--remote-debugging-port=0",
             f"--user-data-dir={self.profile}", "--no-first-run", "--no-default-browser-check",
             "--disable-background-networking", "--disable-component-update",
             "--disable-extensions", "--disable-sync", "--window-size=1280,900", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
            preexec_fn=preexec_fn, start_new_session=True)
        self.next_id = 0
        try:
            port = self._port(timeout)
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
            conn.request("GET", "/json/list")
            pages = [t for t in json.loads(conn.getresponse().read()) if t["type"] == "page"]
            conn.close()
            ws = pages[0]["webSocketDebuggerUrl"]
            path = ws.split(str(port), 1)[1]
            self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
            key = base64.b64encode(os.urandom(16)).decode()
            self.sock.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
                               "Upgrade: websocket\r\nConnection: Upgrade\r\n"
                               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
            head = b""
            while b"\r\n\r\n" not in head:
                c = self.sock.recv(1)
                if not c:
                    raise AssertionError("DevTools closed the WebSocket handshake")
                head += c
            if b" 101 " not in head.split(b"\r\n", 1)[0]:
                raise AssertionError(f"DevTools refused the WebSocket: {head[:200]!r}")
        except BaseException:
            self.close()
            raise

    def _port(self, timeout):
        f = os.path.join(self.profile, "DevToolsActivePort")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                with open(f) as fh:
                    line = fh.readline().strip()
                if line:
                    return int(line)
            except (OSError, ValueError):
                pass
            if self.proc.poll() is not None:
                raise AssertionError(f"chromium exited {self.proc.returncode}")
            time.sleep(0.05)
        raise AssertionError("chromium opened no DevTools port")

    def _send(self, text):
        data = text.encode()
        n = len(data)
        head = bytes([0x81])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 65536:
            head += bytes([0x80 | 126]) + struct.pack(">H", n)
        else:
            head += bytes([0x80 | 127]) + struct.pack(">Q", n)
        mask = os.urandom(4)
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def _exact(self, n):
        buf = b""
        while len(buf) < n:
            c = self.sock.recv(n - len(buf))
            if not c:
                raise AssertionError("DevTools closed the WebSocket")
            buf += c
        return buf

    def _recv(self):
        msg = b""
        while True:
            b0, b1 = self._exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._exact(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._exact(8))[0]
            payload = self._exact(n)
            op = b0 & 0x0F
            if op == 8:
                raise AssertionError("DevTools closed the WebSocket")
            if op in (0, 1, 2):
                msg += payload
                if b0 & 0x80:
                    return json.loads(msg)
            # ping/pong: ignored (Chromium sends none unprompted)

    def call(self, method, **params):
        self.next_id += 1
        mid = self.next_id
        self._send(json.dumps({"id": mid, "method": method, "params": params}))
        while True:
            m = self._recv()
            if m.get("id") == mid:
                if "error" in m:
                    raise AssertionError(f"{method}: {m['error']}")
                return m.get("result", {})

    def navigate(self, url):
        self.call("Page.navigate", url=url)

    def eval(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise AssertionError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_for(self, expr, timeout=20):
        deadline = time.monotonic() + timeout
        last = None
        while time.monotonic() < deadline:
            try:
                last = self.eval(expr)
            except AssertionError as e:
                last = e
            if last is True:
                return
            time.sleep(0.1)
        raise AssertionError(f"not true after {timeout} s: {expr} (last: {last!r})")

    def screenshot(self, path):
        """Saves the page as a PNG."""
        data = base64.b64decode(self.call("Page.captureScreenshot", format="png")["data"])
        with open(path, "wb") as f:
            f.write(data)

    def close(self):
        """Ends this Chromium: its process group (its own session: the browser and the
        helpers it forked), then removes the profile."""
        try:
            if getattr(self, "sock", None):
                self.sock.close()
        finally:
            if self.proc.poll() is None:
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except OSError:
                    self.proc.kill()
            self.proc.wait()
            shutil.rmtree(self.profile, ignore_errors=True)
