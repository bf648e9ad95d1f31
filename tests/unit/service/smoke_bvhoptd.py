#!/usr/bin/env python3
"""Smoke test of the real bvhoptd: start it on 127.0.0.1 port 0 with a temporary data
folder, upload a scene, submit a small job, poll it to success, fetch the report and the
image, and stop the daemon with SIGTERM (exit status 0).

usage: smoke_bvhoptd.py BVHOPTD SOURCE_DIR
Standard library only."""
import http.client
import json
import os
import signal
import subprocess
import sys
import tempfile
import time


def fail(msg):
    print("FAIL: " + msg, file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


class Client:
    def __init__(self, port):
        self.port = port

    def request(self, method, path, body=None, headers=None):
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=30)
        conn.request(method, path, body=body, headers=headers or {})
        resp = conn.getresponse()
        data = resp.read()
        conn.close()
        return resp.status, dict((k.lower(), v) for k, v in resp.getheaders()), data

    def json(self, method, path, body=None, headers=None):
        status, hdrs, data = self.request(method, path, body, headers)
        try:
            doc = json.loads(data) if data else None
        except ValueError:
            fail("%s %s: answer is not JSON: %r" % (method, path, data[:200]))
        return status, hdrs, doc


def start(binary, data_dir, scenes_dir):
    proc = subprocess.Popen(
        [binary, "--listen", "127.0.0.1:0", "--data", data_dir, "--scenes", scenes_dir,
         "--workers", "1"],
        stdout=subprocess.PIPE, stderr=open(os.path.join(os.path.dirname(data_dir), "stderr.log"), "w"))
    line = proc.stdout.readline()
    check(line, "bvhoptd printed no listening line (exit %s)" % proc.poll())
    ev = json.loads(line)
    check(ev.get("event") == "listening" and ev.get("address") == "127.0.0.1",
          "unexpected listening line %r" % line)
    check(isinstance(ev.get("port"), int) and ev["port"] > 0, "no port in %r" % line)
    return proc, ev["port"]


def run(binary, source_dir, tmp):
    data_dir = os.path.join(tmp, "data")
    proc, port = start(binary, data_dir, os.path.join(source_dir, "scenes", "files"))
    c = Client(port)
    try:
        status, _, doc = c.json("GET", "/healthz")
        check(status == 200 and doc == {"status": "ok"}, "healthz: %s %r" % (status, doc))

        with open(os.path.join(source_dir, "scenes", "files", "a_flat_mesh2_shadows.pov"), "rb") as f:
            pov = f.read()
        status, _, scene = c.json("POST", "/v1/scenes", pov, {"Content-Type": "text/x-povray"})
        check(status == 201, "upload: %s %r" % (status, scene))
        check(len(scene["scene_id"]) == 64 and scene["files"] == 1, "upload body %r" % scene)
        status, _, again = c.json("POST", "/v1/scenes", pov, {"Content-Type": "text/x-povray"})
        check(status == 200 and again["scene_id"] == scene["scene_id"], "re-upload %s" % status)

        spec = {"scene": scene["scene_id"], "render": {"width": 64, "height": 48},
                "limits": {"time_limit": 1}}
        status, hdrs, job = c.json("POST", "/v1/jobs", json.dumps(spec),
                                   {"Content-Type": "application/json"})
        check(status == 202, "submit: %s %r" % (status, job))
        check(hdrs.get("location") == "/v1/jobs/" + job["id"], "Location %r" % hdrs)
        check(job["state"] in ("queued", "running", "succeeded"), "state after submit %r" % job["state"])

        deadline = time.time() + 60
        while True:
            status, hdrs, job = c.json("GET", "/v1/jobs/%s?wait=5" % job["id"])
            check(status == 200, "poll: %s" % status)
            check(hdrs.get("etag") == '"%d"' % job["version"], "ETag %r" % hdrs.get("etag"))
            if job["state"] in ("succeeded", "failed", "canceled"):
                break
            check("retry-after" in hdrs, "no Retry-After while %s" % job["state"])
            check(time.time() < deadline, "job did not finish in 60 s: %r" % job)
        check(job["state"] == "succeeded", "job ended %s (%s)" % (job["state"], job.get("reason")))
        names = sorted(a["name"] for a in job["artifacts"])
        check("image.exr" in names and "report.json" in names, "artifacts %r" % names)

        status, _, _ = c.request("GET", "/v1/jobs/" + job["id"],
                                 headers={"If-None-Match": '"%d"' % job["version"]})
        check(status == 304, "If-None-Match: %s" % status)

        status, hdrs, report = c.json("GET", "/v1/jobs/%s/report" % job["id"])
        check(status == 200 and hdrs.get("content-type") == "application/json",
              "report: %s %r" % (status, hdrs.get("content-type")))
        check(report["scene"]["triangles"] == 20, "report triangles %r" % report.get("scene"))

        status, hdrs, exr = c.request("GET", "/v1/jobs/%s/artifacts/image.exr" % job["id"])
        check(status == 200 and hdrs.get("content-type") == "image/x-exr", "image: %s" % status)
        check(exr[:4] == b"\x76\x2f\x31\x01", "image.exr does not start with the EXR magic")

        status, hdrs, prob = c.json("GET", "/v1/jobs/0123456789abcdef")
        check(status == 404 and hdrs.get("content-type") == "application/problem+json",
              "unknown job: %s %r" % (status, hdrs.get("content-type")))
        check(prob["status"] == 404 and prob["type"].endswith("not-found"), "problem %r" % prob)

        status, _, metrics = c.request("GET", "/metrics")
        check(status == 200 and b'bvhoptd_jobs{state="succeeded"} 1' in metrics,
              "metrics: %s %r" % (status, metrics[:300]))
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    try:
        rc = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        fail("bvhoptd did not stop within 30 s of SIGTERM")
    check(rc == 0, "bvhoptd exited with %s after SIGTERM" % rc)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bvhoptd-smoke-") as tmp:
        try:
            run(sys.argv[1], sys.argv[2], tmp)
        except SystemExit:
            with open(os.path.join(tmp, "stderr.log")) as f:
                sys.stderr.write("--- bvhoptd stderr (last 40 lines) ---\n")
                sys.stderr.writelines(f.readlines()[-40:])
            raise
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
