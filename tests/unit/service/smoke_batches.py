#!/usr/bin/env python3
"""Smoke test of bvhoptd batches: a batch of two small jobs runs to the end, its report
passes, the report works as the baseline of a second batch, and a bad batch queues
nothing.

usage: smoke_batches.py BVHOPTD SOURCE_DIR
Standard library only."""
import json
import os
import signal
import sys
import tempfile
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from smoke_bvhoptd import Client, check, start  # noqa: E402

JSON = {"Content-Type": "application/json"}


def small(scene):
    return {"scene": scene, "render": {"width": 32, "height": 24}, "limits": {"time_limit": 0.5}}


def wait_finished(c, bid):
    deadline = time.time() + 90
    while True:
        status, hdrs, b = c.json("GET", "/v1/batches/" + bid)
        check(status == 200, "GET batch: %s" % status)
        if b["state"] == "finished":
            return b
        check("retry-after" in hdrs, "no Retry-After on a running batch")
        check(time.time() < deadline, "batch did not finish: %r" % b)
        time.sleep(0.2)


def run(binary, source_dir, tmp):
    proc, port = start(binary, os.path.join(tmp, "data"),
                       os.path.join(source_dir, "scenes", "files"))
    c = Client(port)
    try:
        body = {"jobs": [small("a_flat_mesh2_shadows"),
                         {"name": "torus", "spec": small("demo_smooth_torus")}],
                "thresholds": {"cost_fail_pct": 2}}
        status, hdrs, b = c.json("POST", "/v1/batches", json.dumps(body), JSON)
        check(status == 202, "POST batch: %s %r" % (status, b))
        check(hdrs.get("location") == "/v1/batches/" + b["id"], "Location %r" % hdrs)
        check([j["name"] for j in b["jobs"]] == ["a_flat_mesh2_shadows", "torus"], "names %r" % b)
        b = wait_finished(c, b["id"])
        check(b["counts"]["succeeded"] == 2, "counts %r" % b["counts"])
        status, _, rep = c.json("GET", "/v1/batches/%s/report" % b["id"])
        check(status == 200 and rep["summary"]["verdict"] == "pass", "report %s %r" % (status, rep))

        # Render times are noise (sanitizers, a busy machine): only costs decide here.
        body2 = {"jobs": body["jobs"], "baseline": rep,
                 "thresholds": {"render_warn_min_seconds": 1000}}
        status, _, b2 = c.json("POST", "/v1/batches", json.dumps(body2), JSON)
        check(status == 202, "POST batch with baseline: %s %r" % (status, b2))
        wait_finished(c, b2["id"])
        status, hdrs, md = c.request("GET", "/v1/batches/%s/report?format=markdown" % b2["id"])
        check(status == 200 and b"| torus | pass |" in md, "markdown: %s %r" % (status, md[:400]))
        status, hdrs, _ = c.request("GET", "/v1/batches/%s/report?format=junit" % b2["id"])
        check(status == 200 and hdrs.get("content-type") == "application/xml", "junit %s" % status)

        _, _, before = c.json("GET", "/v1/jobs?limit=1000")
        bad = {"jobs": [small("a_flat_mesh2_shadows"), small("no_such_scene")]}
        status, _, prob = c.json("POST", "/v1/batches", json.dumps(bad), JSON)
        check(status == 422 and "jobs[1]" in prob["detail"], "bad batch: %s %r" % (status, prob))
        _, _, after = c.json("GET", "/v1/jobs?limit=1000")
        check(len(after["jobs"]) == len(before["jobs"]), "a refused batch queued jobs")
        status, _, _ = c.json("GET", "/v1/batches/0123456789abcdef")
        check(status == 404, "unknown batch: %s" % status)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
    rc = proc.wait(timeout=30)
    check(rc == 0, "bvhoptd exited with %s after SIGTERM" % rc)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bvhoptd-batch-") as tmp:
        try:
            run(sys.argv[1], sys.argv[2], tmp)
        except SystemExit:
            with open(os.path.join(tmp, "stderr.log")) as f:
                sys.stderr.writelines(f.readlines()[-40:])
            raise
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
